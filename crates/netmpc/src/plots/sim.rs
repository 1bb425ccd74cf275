//! Simulation figures, drawn from the in-memory trace of the run
//! ([`netmpc_sim::output::TraceData`], not by reading `trace.csv` back), each written as
//! PNG and SVG into the run directory:
//! - `states`: the controlled (error) states over time against the reference 0, with the
//!   bounds `+-x_max` of `X_op` and the data-loss samples shaded (paper Fig. 4);
//! - `path` (robot): the x-y path of the robot and of the reference (paper Fig. 3);
//! - `inputs`: the inputs with their bounds (paper Fig. 5), as the min-max envelope and the
//!   mean per time bin (readable when they chatter), with a saturation strip;
//! - `network`: the ages `tau_sc`, `tau_ca` with the design's thresholds, and the loss
//!   timeline;
//! - `set_index`: the index of the selected set over time, by family;
//! - `sets`: 2-D projections of both ellipsoid families (`T_0`, `T_N`, `T_sup`, the box
//!   `X_op`) with the trajectory coloured by certified / uncertified command. The
//!   projection of `E(P)` onto coordinates `(a, b)` is the ellipse with shape
//!   `inv([W]_{ab,ab})`, `W = inv(P)`; its boundary is `C [cos s, sin s]'` with
//!   `C C' = [W]_{ab,ab}`.
//!
//! Every series is decimated for drawing ([`super::common::decimate`],
//! [`super::common::thin_2d`]): the picture is the same, the SVG much smaller.
use super::common::colours::*;
use super::common::{
    decimate, intervals, labels, perr, range, split_at_jumps, split_series, thin_2d, Figure, Labels,
};
use crate::render_both;
use anyhow::Context;
use netmpc_design::artifact::{DesignArtifact, FamilyId};
use netmpc_design::model::InputSet;
use netmpc_sim::output::TraceData;
use netmpc_sim::plant::robot::PathPoint;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::f64::consts::PI;
use std::path::Path;

/// Horizontal resolution the time series are decimated to (the plot width in pixels).
const BINS: usize = 1000;

/// Draw every figure of a run into `dir` from its in-memory trace (and the robot's path).
/// Returns the figures written, in report order.
pub fn draw_run(
    dir: &Path,
    design: &DesignArtifact,
    tr: &TraceData,
    path: Option<&[PathPoint]>,
) -> anyhow::Result<Vec<Figure>> {
    let n = tr.n;
    let m = tr.m;
    let lab = labels(design);
    let tc = design.model.sampling_time;
    let t = tr.times();
    let t_hi = t.last().copied().unwrap_or(1.0).max(tc);
    let spans = intervals(&t, &tr.data_loss, tc * tr.every as f64, t_hi / BINS as f64);
    let cx = Ctx {
        tr,
        t: &t,
        t_hi,
        spans: &spans,
        lab: &lab,
        design,
    };
    let mut out = Vec::new();
    if let Some(p) = path.filter(|p| !p.is_empty()) {
        out.push(render_both!(dir, "path", (900, 800), draw_path(p)).context("path figure")?);
    }
    out.push(
        render_both!(dir, "states", (1000, 180 * n as u32 + 90), draw_states(&cx))
            .context("states figure")?,
    );
    out.push(
        render_both!(
            dir,
            "inputs",
            (1000, 230 * m as u32 + 90),
            draw_inputs(&cx, &design.model.input)
        )
        .context("inputs figure")?,
    );
    out.push(
        render_both!(dir, "network", (1000, 560), draw_network(&cx)).context("network figure")?,
    );
    out.push(
        render_both!(dir, "set_index", (1000, 360), draw_index(&cx)).context("set index figure")?,
    );
    let pairs: Vec<(usize, usize)> = if n >= 4 {
        vec![(0, 1), (n - 2, n - 1)]
    } else if n >= 2 {
        vec![(0, 1)]
    } else {
        vec![]
    };
    if !pairs.is_empty() {
        let w = 600 * pairs.len() as u32;
        out.push(
            render_both!(dir, "sets", (w, 1060), draw_sets(&cx, &pairs)).context("sets figure")?,
        );
    }
    Ok(out)
}

/// What every panel of a run's figures needs.
struct Ctx<'a> {
    tr: &'a TraceData,
    t: &'a [f64],
    t_hi: f64,
    spans: &'a [(f64, f64)],
    lab: &'a Labels,
    design: &'a DesignArtifact,
}

fn shade_losses<DB: DrawingBackend, X, Y>(
    chart: &mut ChartContext<DB, Cartesian2d<X, Y>>,
    spans: &[(f64, f64)],
    y: (f64, f64),
    legend: bool,
) -> anyhow::Result<()>
where
    X: plotters::coord::ranged1d::Ranged<ValueType = f64>,
    Y: plotters::coord::ranged1d::Ranged<ValueType = f64>,
{
    let a = chart
        .draw_series(
            spans
                .iter()
                .map(|(a, b)| Rectangle::new([(*a, y.0), (*b, y.1)], C_SHADE.filled())),
        )
        .map_err(perr)?;
    if legend {
        a.label("data loss (shaded)")
            .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 18, y + 5)], C_SHADE.filled()));
    }
    Ok(())
}

fn legend_box<'a, DB: DrawingBackend + 'a, X, Y>(
    c: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    pos: SeriesLabelPosition,
) -> anyhow::Result<()>
where
    X: plotters::coord::ranged1d::Ranged,
    Y: plotters::coord::ranged1d::Ranged,
{
    c.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .position(pos)
        .draw()
        .map_err(perr)
}

fn draw_states<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, cx: &Ctx) -> anyhow::Result<()> {
    let names = &cx.lab.states;
    let (title, rest) = root.split_vertically(40);
    title
        .titled(
            "States (error) against the reference 0, bounds of X_op red",
            ("sans-serif", 20),
        )
        .map_err(perr)?;
    let panels = rest.split_evenly((names.len(), 1));
    for (i, area) in panels.iter().enumerate() {
        let x = cx.tr.state(i);
        let bound = cx
            .design
            .model
            .x_max
            .get(i)
            .copied()
            .filter(|b| b.is_finite());
        let amax = x.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        // Draw the bound inside the frame unless it would flatten the trajectory.
        let show = bound.filter(|b| *b <= 5.0 * amax.max(1e-12));
        let extra: Vec<f64> = match show {
            Some(b) => vec![-b, b, 0.0],
            None => vec![0.0],
        };
        let (lo, hi) = range(x.iter().copied().chain(extra));
        let last = i + 1 == names.len();
        let ydesc = match (bound, show) {
            (Some(b), None) => format!("{} (|x| <= {b} off scale)", names[i]),
            _ => names[i].clone(),
        };
        let mut c = ChartBuilder::on(area)
            .margin(6)
            .x_label_area_size(if last { 30 } else { 18 })
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..cx.t_hi, lo..hi)
            .map_err(perr)?;
        c.configure_mesh()
            .y_desc(ydesc.as_str())
            .x_desc(if last { "t (s)" } else { "" })
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(perr)?;
        shade_losses(&mut c, cx.spans, (lo, hi), i == 0)?;
        c.draw_series(LineSeries::new(
            [(0.0, 0.0), (cx.t_hi, 0.0)],
            BLACK.mix(0.5).stroke_width(1),
        ))
        .map_err(perr)?;
        if let Some(b) = show {
            for s in [-b, b] {
                let a = c
                    .draw_series(LineSeries::new(
                        [(0.0, s), (cx.t_hi, s)],
                        C_RED.stroke_width(2),
                    ))
                    .map_err(perr)?;
                if s > 0.0 && i == 0 {
                    a.label("bound +-x_max (X_op)").legend(|(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], C_RED.stroke_width(2))
                    });
                }
            }
        }
        let pts = decimate(cx.t, &x, BINS);
        let segs = if cx.lab.angle.get(i).copied().unwrap_or(false) {
            split_series(&pts, PI)
        } else {
            vec![pts]
        };
        for (k, seg) in segs.into_iter().enumerate() {
            let a = c
                .draw_series(LineSeries::new(seg, C_BLUE.stroke_width(2)))
                .map_err(perr)?;
            if i == 0 && k == 0 {
                a.label("state").legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], C_BLUE.stroke_width(2))
                });
            }
        }
        if i == 0 {
            legend_box(&mut c, SeriesLabelPosition::UpperRight)?;
        }
    }
    Ok(())
}

/// The bound of input `k` (`ubar_k`, or the ball radius).
fn input_bound(input: &InputSet, k: usize) -> f64 {
    match input {
        InputSet::Box { u_max } => u_max.get(k).copied().unwrap_or(1.0),
        InputSet::Ball { u_radius } => *u_radius,
    }
}

/// Whether row `i`'s input lies on the boundary of U (ratio >= 1 - 1e-6).
fn saturated(tr: &TraceData, input: &InputSet, i: usize) -> bool {
    let u = &tr.u[i * tr.m..(i + 1) * tr.m];
    let r = match input {
        InputSet::Box { u_max } => u
            .iter()
            .zip(u_max)
            .map(|(v, b)| v.abs() / b)
            .fold(0.0, f64::max),
        InputSet::Ball { u_radius } => u.iter().map(|v| v * v).sum::<f64>().sqrt() / u_radius,
    };
    r >= 1.0 - 1e-6
}

fn draw_inputs<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    cx: &Ctx,
    input: &InputSet,
) -> anyhow::Result<()> {
    let names = &cx.lab.inputs;
    let (title, rest) = root.split_vertically(40);
    let what = match input {
        InputSet::Box { .. } => "bounds |u_k| <= ubar_k red",
        InputSet::Ball { .. } => "||u|| <= r: bound on each component red",
    };
    title
        .titled(
            &format!("Inputs applied by the actuator ({what})"),
            ("sans-serif", 20),
        )
        .map_err(perr)?;
    let len = cx.tr.len();
    // Bins of ~2 px: the min-max envelope and the mean of each.
    let bins = 500usize.min(len.max(1));
    let per = len.div_ceil(bins).max(1);
    let sat: Vec<bool> = (0..len).map(|i| saturated(cx.tr, input, i)).collect();
    let panels = rest.split_evenly((names.len(), 1));
    for (k, area) in panels.iter().enumerate() {
        let (main, strip) = area.split_vertically(area.dim_in_pixel().1 as i32 - 50);
        let u = cx.tr.input(k);
        let b = input_bound(input, k);
        let (lo, hi) = range(u.iter().copied().chain([-b, b]));
        let mut c = ChartBuilder::on(&main)
            .margin(6)
            .margin_bottom(0)
            .x_label_area_size(0)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..cx.t_hi, lo..hi)
            .map_err(perr)?;
        c.configure_mesh()
            .y_desc(names[k].as_str())
            .x_labels(0)
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(perr)?;
        for s in [-b, b] {
            let a = c
                .draw_series(LineSeries::new(
                    [(0.0, s), (cx.t_hi, s)],
                    C_RED.stroke_width(2),
                ))
                .map_err(perr)?;
            if s > 0.0 && k == 0 {
                a.label("bound of U").legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], C_RED.stroke_width(2))
                });
            }
        }
        let mut upper = Vec::new();
        let mut lower = Vec::new();
        let mut mean = Vec::new();
        for s in (0..len).step_by(per) {
            let e = (s + per).min(len);
            let w = &u[s..e];
            let (mn, mx) = w
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                    (a.min(*v), b.max(*v))
                });
            let tm = 0.5 * (cx.t[s] + cx.t[e - 1]);
            upper.push((tm, mx));
            lower.push((tm, mn));
            mean.push((tm, w.iter().sum::<f64>() / w.len() as f64));
        }
        let band: Vec<(f64, f64)> = upper.iter().chain(lower.iter().rev()).copied().collect();
        let a = c
            .draw_series([Polygon::new(band, C_LIGHT_BLUE.filled())])
            .map_err(perr)?;
        if k == 0 {
            a.label(format!(
                "min-max per {:.3} s",
                per as f64 * cx.design.model.sampling_time * cx.tr.every as f64
            ))
            .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 18, y + 5)], C_LIGHT_BLUE.filled()));
        }
        let a = c
            .draw_series(LineSeries::new(mean, C_BLUE.stroke_width(1)))
            .map_err(perr)?;
        if k == 0 {
            a.label("mean per bin").legend(|(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], C_BLUE.stroke_width(1))
            });
            legend_box(&mut c, SeriesLabelPosition::UpperRight)?;
        }
        // Saturation strip: the share of samples on the boundary of U in each bin.
        let mut s = ChartBuilder::on(&strip)
            .margin_left(6)
            .margin_right(6)
            .x_label_area_size(30)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..cx.t_hi, 0.0..1.0)
            .map_err(perr)?;
        s.configure_mesh()
            .disable_x_mesh()
            .disable_y_mesh()
            .y_labels(0)
            .y_desc("sat.")
            .axis_desc_style(("sans-serif", 11))
            .x_desc(if k + 1 == names.len() {
                "t (s); sat.: share of samples on the bound of U"
            } else {
                ""
            })
            .draw()
            .map_err(perr)?;
        // Adjacent bins with the same share (in steps of 5 %) drawn as one rectangle.
        let mut rects: Vec<(f64, f64, f64)> = Vec::new();
        for s0 in (0..len).step_by(per) {
            let e = (s0 + per).min(len);
            let f = sat[s0..e].iter().filter(|v| **v).count() as f64 / (e - s0) as f64;
            let f = (f * 20.0).ceil() / 20.0;
            let t1 = if e < len { cx.t[e] } else { cx.t_hi };
            match rects.last_mut() {
                Some(r) if r.2 == f => r.1 = t1,
                _ => rects.push((cx.t[s0], t1, f)),
            }
        }
        let rects: Vec<_> = rects
            .into_iter()
            .filter(|r| r.2 > 0.0)
            .map(|(a, b, f)| {
                Rectangle::new([(a, 0.0), (b, 1.0)], C_RED.mix(0.15 + 0.85 * f).filled())
            })
            .collect();
        s.draw_series(rects).map_err(perr)?;
    }
    Ok(())
}

/// `(t, age)` of the samples with an age (none before the first packet).
fn ages(t: &[f64], a: &[Option<u32>]) -> (Vec<f64>, Vec<f64>) {
    t.iter()
        .zip(a)
        .filter_map(|(t, a)| a.map(|a| (*t, a as f64)))
        .unzip()
}

fn draw_network<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, cx: &Ctx) -> anyhow::Result<()> {
    let net = &cx.design.model.network;
    let (mati, tau_c_max, tau_max) = (net.mati, net.tau_c_max, cx.design.tau_max);
    let tc = cx.design.model.sampling_time * cx.tr.every as f64;
    let (title, rest) = root.split_vertically(40);
    title
        .titled(
            "Network: information ages (samples) and losses",
            ("sans-serif", 20),
        )
        .map_err(perr)?;
    let (top, rest) = rest.split_vertically(210);
    let (mid, bot) = rest.split_vertically(210);
    let lost_age = mati.saturating_sub(tau_c_max) as f64;
    for (area, data, name, lines) in [
        (
            &top,
            ages(cx.t, &cx.tr.tau_sc),
            "tau_sc = tau_m",
            vec![
                (lost_age, C_RED, "data loss from here"),
                (
                    tau_max.saturating_sub(tau_c_max) as f64,
                    C_ORANGE,
                    "DD bound",
                ),
            ],
        ),
        (
            &mid,
            ages(cx.t, &cx.tr.tau_ca),
            "tau_ca = tau_c",
            vec![(tau_c_max as f64, C_RED, "tau_c_max")],
        ),
    ] {
        let (_, hi) = range(
            data.1
                .iter()
                .copied()
                .chain(lines.iter().map(|l| l.0))
                .chain([0.0]),
        );
        let mut c = ChartBuilder::on(area)
            .margin(6)
            .x_label_area_size(18)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..cx.t_hi, -0.5..hi.max(1.0))
            .map_err(perr)?;
        c.configure_mesh()
            .y_desc(name)
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(perr)?;
        c.draw_series(LineSeries::new(
            decimate(&data.0, &data.1, BINS),
            C_BLUE.stroke_width(1),
        ))
        .map_err(perr)?
        .label("age (samples)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], C_BLUE.stroke_width(1)));
        for (y, col, label) in lines {
            c.draw_series(LineSeries::new(
                [(0.0, y), (cx.t_hi, y)],
                col.stroke_width(2),
            ))
            .map_err(perr)?
            .label(format!("{label} ({y})"))
            .legend(move |(x, yy)| {
                PathElement::new(vec![(x, yy), (x + 20, yy)], col.stroke_width(2))
            });
        }
        legend_box(&mut c, SeriesLabelPosition::UpperLeft)?;
    }
    let gap = cx.t_hi / BINS as f64;
    let fl = intervals(cx.t, &cx.tr.feedback_loss, tc, gap);
    let unc: Vec<bool> = cx.tr.certified.iter().map(|c| !c).collect();
    let un = intervals(cx.t, &unc, tc, gap);
    let mut c = ChartBuilder::on(&bot)
        .margin(6)
        .x_label_area_size(30)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..cx.t_hi, 0.0..3.0)
        .map_err(perr)?;
    c.configure_mesh()
        .disable_y_mesh()
        .y_labels(0)
        .x_desc("t (s)")
        .y_desc("events")
        .draw()
        .map_err(perr)?;
    for (row, spans, col, label) in [
        (2.0, cx.spans, C_RED, "data loss"),
        (1.0, &fl[..], C_ORANGE, "feedback loss"),
        (0.0, &un[..], C_GREY, "uncertified command"),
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
    legend_box(&mut c, SeriesLabelPosition::UpperRight)?;
    Ok(())
}

fn draw_index<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, cx: &Ctx) -> anyhow::Result<()> {
    let nsets = cx.design.dd.sets.len().max(cx.design.iod.sets.len());
    let mut c = ChartBuilder::on(root)
        .caption(
            "Selected set index i(t) by family (none: no set contains the estimate, drawn at -1)",
            ("sans-serif", 18),
        )
        .margin(8)
        .x_label_area_size(30)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..cx.t_hi, -2.0..(nsets as f64 + 1.0))
        .map_err(perr)?;
    c.configure_mesh()
        .x_desc("t (s)")
        .y_desc("set index")
        .draw()
        .map_err(perr)?;
    let fam = &cx.tr.family;
    let idx = &cx.tr.set_index;
    let y = |i: usize| idx[i].map_or(-1.0, f64::from);
    for (name, col) in [(Some("dd"), C_BLUE), (Some("iod"), C_GREEN), (None, C_GREY)] {
        // One point per pixel column and set index (the same dot drawn once).
        let px_t = cx.t_hi / 800.0;
        let mut seen = std::collections::HashSet::new();
        let mut pts: Vec<(f64, f64)> = Vec::new();
        for k in (0..cx.tr.len()).filter(|&k| fam[k] == name) {
            if seen.insert(((cx.t[k] / px_t) as i64, idx[k])) {
                pts.push((cx.t[k], y(k)));
            }
        }
        c.draw_series(pts.iter().map(|p| Circle::new(*p, 2, col.filled())))
            .map_err(perr)?
            .label(format!(
                "{} ({} samples)",
                name.unwrap_or("none"),
                fam.iter().filter(|f| **f == name).count()
            ))
            .legend(move |(x, y)| Circle::new((x + 10, y), 4, col.filled()));
    }
    legend_box(&mut c, SeriesLabelPosition::UpperRight)?;
    Ok(())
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
            let s = 2.0 * PI * i as f64 / k as f64;
            let (c, sn) = (s.cos(), s.sin());
            (l11 * c, l21 * c + l22 * sn)
        })
        .collect()
}

fn draw_sets<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    cx: &Ctx,
    pairs: &[(usize, usize)],
) -> anyhow::Result<()> {
    let d = cx.design;
    let names = &cx.lab.states;
    let (title, rest) = root.split_vertically(60);
    title
        .titled(
            "Sets projected on pairs of states, with the trajectory: orange where the command was uncertified, black where certified",
            ("sans-serif", 16),
        )
        .map_err(perr)?;
    let cols = rest.split_evenly((2, pairs.len()));
    for (fi, (fam, fid, col, fname)) in [
        (&d.dd, FamilyId::Dd, C_BLUE, "DD"),
        (&d.iod, FamilyId::Iod, C_GREEN, "IOD"),
    ]
    .iter()
    .enumerate()
    {
        for (pi, &(a, b)) in pairs.iter().enumerate() {
            let area = &cols[fi * pairs.len() + pi];
            let xa = cx.tr.state(a);
            let xb = cx.tr.state(b);
            let nsets = fam.sets.len();
            let step = (nsets / 10).max(1);
            let mut chosen: Vec<usize> = (0..nsets).step_by(step).collect();
            if chosen.last() != Some(&(nsets - 1)) {
                chosen.push(nsets - 1);
            }
            let ells: Vec<(usize, Vec<(f64, f64)>)> = chosen
                .iter()
                .map(|&i| (i, projected_ellipse(&fam.sets[i], a, b, 120)))
                .collect();
            let sup = (d.t_sup.family == *fid && d.t_sup.index < nsets)
                .then(|| projected_ellipse(&fam.sets[d.t_sup.index], a, b, 120));
            let xop = (
                d.model.x_max.get(a).copied().unwrap_or(f64::NAN),
                d.model.x_max.get(b).copied().unwrap_or(f64::NAN),
            );
            let (xlo, xhi) = range(
                ells.iter()
                    .flat_map(|(_, e)| e.iter().map(|p| p.0))
                    .chain(xa.iter().copied())
                    .chain([-xop.0, xop.0]),
            );
            let (ylo, yhi) = range(
                ells.iter()
                    .flat_map(|(_, e)| e.iter().map(|p| p.1))
                    .chain(xb.iter().copied())
                    .chain([-xop.1, xop.1]),
            );
            let mut c = ChartBuilder::on(area)
                .caption(
                    format!(
                        "{fname} family: T_0..T_{} (every {step}th drawn)",
                        nsets - 1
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
            if xop.0.is_finite() && xop.1.is_finite() {
                c.draw_series([Rectangle::new(
                    [(-xop.0, -xop.1), (xop.0, xop.1)],
                    C_GREY.stroke_width(2),
                )])
                .map_err(perr)?
                .label("X_op (|x| <= x_max)")
                .legend(|(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 18, y + 5)], C_GREY.stroke_width(2))
                });
            }
            let mut inner_labelled = false;
            for (i, e) in &ells {
                let (style, label) = if *i == 0 {
                    (
                        C_RED.stroke_width(2),
                        Some("T_0 (terminal set)".to_string()),
                    )
                } else if *i == nsets - 1 {
                    (
                        col.stroke_width(3),
                        Some(format!("T_N = T_{i} (outermost)")),
                    )
                } else if !inner_labelled {
                    inner_labelled = true;
                    (
                        col.mix(0.6).stroke_width(1),
                        Some("T_i, 0 < i < N".to_string()),
                    )
                } else {
                    (col.mix(0.6).stroke_width(1), None)
                };
                let s = c
                    .draw_series(LineSeries::new(e.iter().copied(), style))
                    .map_err(perr)?;
                if let Some(l) = label {
                    s.label(l)
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style));
                }
            }
            if let Some(e) = sup {
                c.draw_series(DashedLineSeries::new(e, 6, 4, C_PURPLE.stroke_width(2)))
                    .map_err(perr)?
                    .label(format!("T_sup = T_{}", d.t_sup.index))
                    .legend(|(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], C_PURPLE.stroke_width(2))
                    });
            }
            // The trajectory: thinned to about a pixel, broken at wraps of an angle and
            // coloured by whether the command of the sample was certified.
            // About one pixel of the ~530 px plot area.
            let (dx, dy) = ((xhi - xlo) / 530.0, (yhi - ylo) / 460.0);
            let jx = if cx.lab.angle[a] { PI } else { f64::INFINITY };
            let jy = if cx.lab.angle[b] { PI } else { f64::INFINITY };
            // One polyline for the whole trajectory (orange: uncertified), the runs of
            // certified commands drawn over it in black.
            let all: Vec<(f64, f64)> = xa.iter().copied().zip(xb.iter().copied()).collect();
            for (k, seg) in split_at_jumps(&thin_2d(&all, dx, dy), jx, jy)
                .into_iter()
                .enumerate()
            {
                let s = c
                    .draw_series(LineSeries::new(seg, C_ORANGE.stroke_width(1)))
                    .map_err(perr)?;
                if k == 0 {
                    s.label("trajectory (uncertified command)")
                        .legend(|(x, y)| {
                            PathElement::new(vec![(x, y), (x + 18, y)], C_ORANGE.stroke_width(2))
                        });
                }
            }
            let mut labelled = false;
            let mut k = 0;
            while k < all.len() {
                if !cx.tr.certified[k] {
                    k += 1;
                    continue;
                }
                let start = k;
                while k < all.len() && cx.tr.certified[k] {
                    k += 1;
                }
                if k - start < 2 {
                    continue;
                }
                for seg in split_at_jumps(&thin_2d(&all[start..k], dx, dy), jx, jy) {
                    let s = c
                        .draw_series(LineSeries::new(seg, BLACK.stroke_width(1)))
                        .map_err(perr)?;
                    if !labelled {
                        labelled = true;
                        s.label("certified command").legend(|(x, y)| {
                            PathElement::new(vec![(x, y), (x + 18, y)], BLACK.stroke_width(2))
                        });
                    }
                }
            }
            if let (Some(x0), Some(y0)) = (xa.first(), xb.first()) {
                c.draw_series([Circle::new((*x0, *y0), 5, BLACK.filled())])
                    .map_err(perr)?
                    .label("x(0)")
                    .legend(|(x, y)| Circle::new((x + 9, y), 4, BLACK.filled()));
            }
            legend_box(&mut c, SeriesLabelPosition::UpperRight)?;
        }
    }
    Ok(())
}

fn draw_path<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    p: &[PathPoint],
) -> anyhow::Result<()> {
    let (mut xlo, mut xhi) = range(p.iter().flat_map(|q| [q.x, q.x_ref]));
    let (mut ylo, mut yhi) = range(p.iter().flat_map(|q| [q.y, q.y_ref]));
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
    let px = (xhi - xlo) / 900.0;
    let robot = thin_2d(&p.iter().map(|q| (q.x, q.y)).collect::<Vec<_>>(), px, px);
    let reference = thin_2d(
        &p.iter().map(|q| (q.x_ref, q.y_ref)).collect::<Vec<_>>(),
        px,
        px,
    );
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
    c.draw_series(LineSeries::new(reference, C_GREY.stroke_width(3)))
        .map_err(perr)?
        .label("reference")
        .legend(|(a, b)| PathElement::new(vec![(a, b), (a + 20, b)], C_GREY.stroke_width(3)));
    c.draw_series(LineSeries::new(robot, C_BLUE.stroke_width(2)))
        .map_err(perr)?
        .label("robot")
        .legend(|(a, b)| PathElement::new(vec![(a, b), (a + 20, b)], C_BLUE.stroke_width(2)));
    if let Some(q) = p.first() {
        c.draw_series([Circle::new((q.x, q.y), 5, C_BLUE.filled())])
            .map_err(perr)?
            .label("start")
            .legend(|(a, b)| Circle::new((a + 10, b), 4, C_BLUE.filled()));
    }
    legend_box(&mut c, SeriesLabelPosition::UpperRight)?;
    Ok(())
}
