//! Simulation figures, each written as PNG and SVG into the run directory:
//! - `states`: the controlled (error) states over time against the reference 0, data-loss
//!   periods shaded (paper Fig. 4);
//! - `path` (robot): the x-y path of the robot and of the reference (paper Fig. 3);
//! - `inputs`: the inputs with their bounds (paper Fig. 5);
//! - `network`: the ages `tau_sc`, `tau_ca` with the design's thresholds, and the loss
//!   timeline;
//! - `set_index`: the index of the selected set over time, by family;
//! - `sets`: 2-D projections of both ellipsoid families with the trajectory. The
//!   projection of `E(P)` onto coordinates `(a, b)` is the ellipse with shape
//!   `inv([W]_{ab,ab})`, `W = inv(P)`; its boundary is `C [cos s, sin s]'` with
//!   `C C' = [W]_{ab,ab}`.
use super::common::{intervals, perr, range, Table};
use crate::render_both;
use anyhow::Context;
use netmpc_design::artifact::DesignArtifact;
use netmpc_design::model::InputSet;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

const BLUE_: RGBColor = RGBColor(31, 119, 180);
const ORANGE_: RGBColor = RGBColor(255, 127, 14);
const GREEN_: RGBColor = RGBColor(44, 160, 44);
const RED_: RGBColor = RGBColor(214, 39, 40);
const GREY_: RGBColor = RGBColor(127, 127, 127);
const SHADE: RGBColor = RGBColor(255, 220, 220);

/// Draw every figure of a run directory (reads `trace.csv` and, if present,
/// `robot_path.csv`). Returns the stems written.
pub fn draw_run(dir: &Path, design: &DesignArtifact) -> anyhow::Result<Vec<String>> {
    let tr = Table::read(&dir.join("trace.csv"))?;
    let n = design.model.vertices[0].phi.nrows();
    let m = design.model.vertices[0].g.ncols();
    let robot = design.model.robot.is_some();
    let (names, unames) = crate::plots::common::axis_labels(design);
    let tc = design.model.sampling_time;
    let mut out = Vec::new();
    render_both!(
        dir,
        "states",
        (1000, 180 * n as u32 + 60),
        draw_states(&tr, &names, tc)
    )
    .context("states figure")?;
    out.push("states".to_string());
    render_both!(
        dir,
        "inputs",
        (1000, 200 * m as u32 + 60),
        draw_inputs(&tr, &unames, &design.model.input, tc)
    )
    .context("inputs figure")?;
    out.push("inputs".to_string());
    let net = &design.model.network;
    render_both!(
        dir,
        "network",
        (1000, 560),
        draw_network(&tr, net.mati, net.tau_c_max, design.tau_max, tc)
    )
    .context("network figure")?;
    out.push("network".to_string());
    let nsets = design.dd.len().max(design.iod.len());
    render_both!(dir, "set_index", (1000, 360), draw_index(&tr, nsets))
        .context("set index figure")?;
    out.push("set_index".to_string());
    let pairs: Vec<(usize, usize)> = if n >= 4 {
        vec![(0, 1), (n - 2, n - 1)]
    } else if n >= 2 {
        vec![(0, 1)]
    } else {
        vec![]
    };
    if !pairs.is_empty() {
        let w = 560 * pairs.len() as u32;
        render_both!(
            dir,
            "sets",
            (w, 1000),
            draw_sets(&tr, design, &pairs, &names)
        )
        .context("sets figure")?;
        out.push("sets".to_string());
    }
    let pp = dir.join("robot_path.csv");
    if robot && pp.exists() {
        let path = Table::read(&pp)?;
        render_both!(dir, "path", (900, 800), draw_path(&path)).context("path figure")?;
        out.push("path".to_string());
    }
    Ok(out)
}

fn shade_losses<DB: DrawingBackend, X, Y>(
    chart: &mut ChartContext<DB, Cartesian2d<X, Y>>,
    spans: &[(f64, f64)],
    y: (f64, f64),
) -> anyhow::Result<()>
where
    X: plotters::coord::ranged1d::Ranged<ValueType = f64>,
    Y: plotters::coord::ranged1d::Ranged<ValueType = f64>,
{
    chart
        .draw_series(
            spans
                .iter()
                .map(|(a, b)| Rectangle::new([(*a, y.0), (*b, y.1)], SHADE.filled())),
        )
        .map_err(perr)?;
    Ok(())
}

fn draw_states<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    tr: &Table,
    names: &[String],
    tc: f64,
) -> anyhow::Result<()> {
    let t = tr.col("t")?;
    let t_hi = t.last().copied().unwrap_or(1.0).max(tc);
    let spans = intervals(t, tr.col("data_loss")?, tc);
    let (title, rest) = root.split_vertically(40);
    title
        .titled(
            "States (error) against the reference 0; data-loss samples shaded",
            ("sans-serif", 20),
        )
        .map_err(perr)?;
    let panels = rest.split_evenly((names.len(), 1));
    for (i, area) in panels.iter().enumerate() {
        let x = tr.col(&format!("x{i}"))?;
        let (lo, hi) = range(x.iter().copied().chain([0.0]));
        let mut c = ChartBuilder::on(area)
            .margin(6)
            .x_label_area_size(if i + 1 == names.len() { 30 } else { 18 })
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..t_hi, lo..hi)
            .map_err(perr)?;
        c.configure_mesh()
            .y_desc(names[i].as_str())
            .x_desc(if i + 1 == names.len() { "t (s)" } else { "" })
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(perr)?;
        shade_losses(&mut c, &spans, (lo, hi))?;
        c.draw_series(DashedLineSeries::new(
            [(0.0, 0.0), (t_hi, 0.0)],
            6,
            4,
            BLACK.stroke_width(1),
        ))
        .map_err(perr)?;
        c.draw_series(LineSeries::new(
            t.iter().copied().zip(x.iter().copied()),
            BLUE_.stroke_width(2),
        ))
        .map_err(perr)?;
    }
    Ok(())
}

fn draw_inputs<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    tr: &Table,
    names: &[String],
    input: &InputSet,
    tc: f64,
) -> anyhow::Result<()> {
    let t = tr.col("t")?;
    let t_hi = t.last().copied().unwrap_or(1.0).max(tc);
    let (title, rest) = root.split_vertically(40);
    let what = match input {
        InputSet::Box { .. } => "bounds |u_k| <= ubar_k dashed",
        InputSet::Ball { .. } => "||u|| <= r: bound on each component dashed",
    };
    title
        .titled(
            &format!("Inputs applied by the actuator ({what})"),
            ("sans-serif", 20),
        )
        .map_err(perr)?;
    let panels = rest.split_evenly((names.len(), 1));
    for (k, area) in panels.iter().enumerate() {
        let u = tr.col(&format!("u{k}"))?;
        let b = match input {
            InputSet::Box { u_max } => u_max.get(k).copied().unwrap_or(1.0),
            InputSet::Ball { u_radius } => *u_radius,
        };
        let (lo, hi) = range(u.iter().copied().chain([-b, b]));
        let mut c = ChartBuilder::on(area)
            .margin(6)
            .x_label_area_size(30)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..t_hi, lo..hi)
            .map_err(perr)?;
        c.configure_mesh()
            .y_desc(names[k].as_str())
            .x_desc("t (s)")
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(perr)?;
        for s in [-b, b] {
            c.draw_series(DashedLineSeries::new(
                [(0.0, s), (t_hi, s)],
                8,
                4,
                RED_.stroke_width(2),
            ))
            .map_err(perr)?;
        }
        c.draw_series(LineSeries::new(
            t.iter().copied().zip(u.iter().copied()),
            BLUE_.stroke_width(1),
        ))
        .map_err(perr)?;
    }
    Ok(())
}

fn draw_network<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    tr: &Table,
    mati: u32,
    tau_c_max: u32,
    tau_max: u32,
    tc: f64,
) -> anyhow::Result<()> {
    let t = tr.col("t")?;
    let t_hi = t.last().copied().unwrap_or(1.0).max(tc);
    let (title, rest) = root.split_vertically(40);
    title
        .titled(
            "Network: information ages (samples) and losses",
            ("sans-serif", 20),
        )
        .map_err(perr)?;
    let (top, rest) = rest.split_vertically(210);
    let (mid, bot) = rest.split_vertically(210);
    let sc = tr.col("tau_sc")?;
    let ca = tr.col("tau_ca")?;
    let lost_age = mati.saturating_sub(tau_c_max) as f64;
    for (area, data, name, lines) in [
        (
            &top,
            sc,
            "tau_sc = tau_m",
            vec![
                (lost_age, RED_, "data loss from here"),
                (
                    tau_max.saturating_sub(tau_c_max) as f64,
                    ORANGE_,
                    "DD bound",
                ),
            ],
        ),
        (
            &mid,
            ca,
            "tau_ca = tau_c",
            vec![(tau_c_max as f64, RED_, "tau_c_max")],
        ),
    ] {
        let (_, hi) = range(
            data.iter()
                .copied()
                .chain(lines.iter().map(|l| l.0))
                .chain([0.0]),
        );
        let mut c = ChartBuilder::on(area)
            .margin(6)
            .x_label_area_size(18)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..t_hi, -1.5..hi.max(1.0))
            .map_err(perr)?;
        c.configure_mesh()
            .y_desc(name)
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(perr)?;
        c.draw_series(LineSeries::new(
            t.iter().copied().zip(data.iter().copied()),
            BLUE_.stroke_width(1),
        ))
        .map_err(perr)?;
        for (y, col, label) in lines {
            c.draw_series(DashedLineSeries::new(
                [(0.0, y), (t_hi, y)],
                8,
                4,
                col.stroke_width(2),
            ))
            .map_err(perr)?
            .label(format!("{label} ({y})"))
            .legend(move |(x, yy)| {
                PathElement::new(vec![(x, yy), (x + 20, yy)], col.stroke_width(2))
            });
        }
        c.configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(perr)?;
    }
    let dl = intervals(t, tr.col("data_loss")?, tc);
    let fl = intervals(t, tr.col("feedback_loss")?, tc);
    let unc: Vec<f64> = tr.col("certified")?.iter().map(|c| 1.0 - c).collect();
    let un = intervals(t, &unc, tc);
    let mut c = ChartBuilder::on(&bot)
        .margin(6)
        .x_label_area_size(30)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_hi, 0.0..3.0)
        .map_err(perr)?;
    c.configure_mesh()
        .disable_y_mesh()
        .y_labels(0)
        .x_desc("t (s)")
        .y_desc("events")
        .draw()
        .map_err(perr)?;
    for (row, spans, col, label) in [
        (2.0, &dl, RED_, "data loss"),
        (1.0, &fl, ORANGE_, "feedback loss"),
        (0.0, &un, GREY_, "uncertified"),
    ] {
        c.draw_series(
            spans
                .iter()
                .map(|(a, b)| Rectangle::new([(*a, row + 0.15), (*b, row + 0.85)], col.filled())),
        )
        .map_err(perr)?
        .label(label)
        .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], col.filled()));
    }
    c.configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(perr)?;
    Ok(())
}

fn draw_index<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    tr: &Table,
    nsets: usize,
) -> anyhow::Result<()> {
    let t = tr.col("t")?;
    let idx = tr.col("index")?;
    let fam = tr.text_col("family")?;
    let t_hi = t.last().copied().unwrap_or(1.0).max(1e-3);
    let mut c = ChartBuilder::on(root)
        .caption(
            "Selected set index i(t) by family (-1: none / outside)",
            ("sans-serif", 20),
        )
        .margin(8)
        .x_label_area_size(30)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..t_hi, -2.0..(nsets as f64 + 1.0))
        .map_err(perr)?;
    c.configure_mesh()
        .x_desc("t (s)")
        .y_desc("index")
        .draw()
        .map_err(perr)?;
    for (name, col) in [("dd", BLUE_), ("iod", GREEN_), ("none", GREY_)] {
        let pts: Vec<(f64, f64)> = t
            .iter()
            .zip(idx)
            .zip(fam)
            .enumerate()
            // Keep every change of (family, index) and every 10th sample (smaller SVGs).
            .filter(|(k, ((_, i), f))| {
                f.as_str() == name
                    && (k % 10 == 0 || *k == 0 || idx[k - 1] != **i || fam[k - 1] != **f)
            })
            .map(|(_, v)| v)
            .map(|((a, b), _)| (*a, *b))
            .collect();
        c.draw_series(pts.iter().map(|p| Circle::new(*p, 2, col.filled())))
            .map_err(perr)?
            .label(format!(
                "{name} ({} samples)",
                fam.iter().filter(|f| f.as_str() == name).count()
            ))
            .legend(move |(x, y)| Circle::new((x + 10, y), 4, col.filled()));
    }
    c.configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(perr)?;
    Ok(())
}

/// Split a polyline where a step jumps by more than `jx` in x or `jy` in y.
pub fn split_at_jumps(p: &[(f64, f64)], jx: f64, jy: f64) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for q in p {
        if let Some(last) = cur.last() {
            if (q.0 - last.0).abs() > jx || (q.1 - last.1).abs() > jy {
                out.push(std::mem::take(&mut cur));
            }
        }
        cur.push(*q);
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// Boundary points of the projection of `E(P)` on `(a, b)`.
pub fn projected_ellipse(
    p: &netmpc_design::matrix::Mat,
    a: usize,
    b: usize,
    k: usize,
) -> Vec<(f64, f64)> {
    let w = match p.clone().try_inverse() {
        Some(w) => w,
        None => return vec![],
    };
    let (waa, wab, wbb) = (w[(a, a)], w[(a, b)], w[(b, b)]);
    // Cholesky of the 2x2 block [waa wab; wab wbb].
    if waa <= 0.0 {
        return vec![];
    }
    let l11 = waa.sqrt();
    let l21 = wab / l11;
    let d = wbb - l21 * l21;
    if d <= 0.0 {
        return vec![];
    }
    let l22 = d.sqrt();
    (0..=k)
        .map(|i| {
            let s = 2.0 * std::f64::consts::PI * i as f64 / k as f64;
            let (c, sn) = (s.cos(), s.sin());
            (l11 * c, l21 * c + l22 * sn)
        })
        .collect()
}

fn draw_sets<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    tr: &Table,
    d: &DesignArtifact,
    pairs: &[(usize, usize)],
    names: &[String],
) -> anyhow::Result<()> {
    let cols = root.split_evenly((2, pairs.len()));
    for (fi, (fam, col, fname)) in [(&d.dd, BLUE_, "DD"), (&d.iod, GREEN_, "IOD")]
        .iter()
        .enumerate()
    {
        for (pi, &(a, b)) in pairs.iter().enumerate() {
            let area = &cols[fi * pairs.len() + pi];
            let xa = tr.col(&format!("x{a}"))?;
            let xb = tr.col(&format!("x{b}"))?;
            let nsets = fam.sets.len();
            let step = (nsets / 10).max(1);
            let mut chosen: Vec<usize> = (0..nsets).step_by(step).collect();
            if chosen.last() != Some(&(nsets - 1)) {
                chosen.push(nsets - 1);
            }
            let ells: Vec<(usize, Vec<(f64, f64)>)> = chosen
                .iter()
                .map(|&i| (i, projected_ellipse(&fam.sets[i], a, b, 200)))
                .collect();
            let (xlo, xhi) = range(
                ells.iter()
                    .flat_map(|(_, e)| e.iter().map(|p| p.0))
                    .chain(xa.iter().copied()),
            );
            let (ylo, yhi) = range(
                ells.iter()
                    .flat_map(|(_, e)| e.iter().map(|p| p.1))
                    .chain(xb.iter().copied()),
            );
            let mut c = ChartBuilder::on(area)
                .caption(
                    format!(
                        "{fname} sets T_0..T_{} (step {step}), projection on ({}, {})",
                        nsets - 1,
                        names[a],
                        names[b]
                    ),
                    ("sans-serif", 15),
                )
                .margin(8)
                .x_label_area_size(30)
                .y_label_area_size(55)
                .build_cartesian_2d(xlo..xhi, ylo..yhi)
                .map_err(perr)?;
            c.configure_mesh()
                .x_desc(names[a].as_str())
                .y_desc(names[b].as_str())
                .light_line_style(WHITE.mix(0.0))
                .draw()
                .map_err(perr)?;
            for (i, e) in &ells {
                let w = if *i == 0 || *i == nsets - 1 { 2 } else { 1 };
                let style = if *i == 0 {
                    RED_.stroke_width(w)
                } else {
                    col.mix(0.8).stroke_width(w)
                };
                c.draw_series(LineSeries::new(e.iter().copied(), style))
                    .map_err(perr)?;
            }
            // Break the trajectory at jumps (e.g. the heading error wrapping at +-pi).
            let pts: Vec<(f64, f64)> = xa.iter().copied().zip(xb.iter().copied()).collect();
            for seg in split_at_jumps(&pts, 0.5 * (xhi - xlo), 0.5 * (yhi - ylo)) {
                c.draw_series(LineSeries::new(seg, BLACK.stroke_width(1)))
                    .map_err(perr)?;
            }
            if let (Some(x0), Some(y0)) = (xa.first(), xb.first()) {
                c.draw_series([Circle::new((*x0, *y0), 5, BLACK.filled())])
                    .map_err(perr)?;
            }
        }
    }
    Ok(())
}

fn draw_path<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, p: &Table) -> anyhow::Result<()> {
    let (x, y, xr, yr) = (p.col("x")?, p.col("y")?, p.col("x_ref")?, p.col("y_ref")?);
    let (mut xlo, mut xhi) = range(x.iter().chain(xr).copied());
    let (mut ylo, mut yhi) = range(y.iter().chain(yr).copied());
    // Equal aspect ratio (approximately, for the plotting area).
    let (dx, dy) = (xhi - xlo, yhi - ylo);
    if dx > dy {
        let c = (ylo + yhi) / 2.0;
        ylo = c - dx / 2.0;
        yhi = c + dx / 2.0;
    } else {
        let c = (xlo + xhi) / 2.0;
        xlo = c - dy / 2.0;
        xhi = c + dy / 2.0;
    }
    let mut c = ChartBuilder::on(root)
        .caption(
            "Robot path (x, y) and the reference path",
            ("sans-serif", 20),
        )
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(55)
        .build_cartesian_2d(xlo..xhi, ylo..yhi)
        .map_err(perr)?;
    c.configure_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .draw()
        .map_err(perr)?;
    c.draw_series(DashedLineSeries::new(
        xr.iter().copied().zip(yr.iter().copied()),
        8,
        4,
        BLACK.stroke_width(2),
    ))
    .map_err(perr)?
    .label("reference")
    .legend(|(a, b)| PathElement::new(vec![(a, b), (a + 20, b)], BLACK.stroke_width(2)));
    c.draw_series(LineSeries::new(
        x.iter().copied().zip(y.iter().copied()),
        BLUE_.stroke_width(2),
    ))
    .map_err(perr)?
    .label("robot")
    .legend(|(a, b)| PathElement::new(vec![(a, b), (a + 20, b)], BLUE_.stroke_width(2)));
    if let (Some(a), Some(b)) = (x.first(), y.first()) {
        c.draw_series([Circle::new((*a, *b), 5, BLUE_.filled())])
            .map_err(perr)?;
    }
    c.configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(perr)?;
    Ok(())
}
