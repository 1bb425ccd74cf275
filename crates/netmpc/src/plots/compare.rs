//! Figures of `netmpc compare`, like the paper's Figs. 4 and 5, each as PNG and SVG, drawn
//! from the in-memory traces:
//! - `compare_states`: every controlled state of every scheme over time (reference 0),
//!   data-loss samples shaded, and a network panel (the ages `tau_sc`, `tau_ca`);
//! - `compare_inputs`: the inputs of every scheme with the bounds of U;
//! - `compare_band` (with `--runs K > 1`): `||x(t)||` of each scheme over the K seeds,
//!   the median and the min-max band.
use super::common::colours::*;
use super::common::{decimate, intervals, perr, range, Figure};
use crate::render_both;
use anyhow::Context;
use netmpc_design::model::InputSet;
use netmpc_sim::ndc::compare::Trace;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// One scheme's trace with its legend label.
pub type Run<'a> = (&'a str, &'a Trace);

/// Line colours in scheme order (paper NCS-MPC, predictive NCS-MPC, MPC-NDC).
const COLOURS: [RGBColor; 3] = [C_GREY, C_BLUE, C_ORANGE];

/// Horizontal resolution of the decimation (plot width in pixels).
const BINS: usize = 1000;

/// What the comparison figures show besides the traces.
pub struct CompareSpec<'a> {
    pub state_names: &'a [String],
    pub input_names: &'a [String],
    pub input: &'a InputSet,
    /// `mati - tau_c_max`: a measurement this old (in samples) is a data loss.
    pub data_loss_age: i64,
    pub sampling_time: f64,
    /// Per scheme (in run order), `||x(t)||_2` of every seed: the multi-seed band.
    pub norms: &'a [Vec<Vec<f64>>],
}

/// Draw the figures into `dir`; returns them in report order.
pub fn draw_compare(dir: &Path, runs: &[Run], spec: &CompareSpec) -> anyhow::Result<Vec<Figure>> {
    let n = spec.state_names.len() as u32;
    let m = spec.input_names.len() as u32;
    let mut out = vec![
        render_both!(
            dir,
            "compare_states",
            (1000, 170 * (n + 1) + 70),
            draw_states(runs, spec)
        )
        .context("compare_states figure")?,
        render_both!(
            dir,
            "compare_inputs",
            (1000, 200 * m + 70),
            draw_inputs(runs, spec)
        )
        .context("compare_inputs figure")?,
    ];
    if spec.norms.iter().any(|s| s.len() > 1) {
        out.push(
            render_both!(dir, "compare_band", (1000, 480), draw_band(runs, spec))
                .context("compare_band figure")?,
        );
    }
    Ok(out)
}

fn series(tr: &Trace, k: usize, inputs: bool) -> Vec<(f64, f64)> {
    let v = if inputs { &tr.u } else { &tr.x };
    let y: Vec<f64> = v.iter().map(|x| x[k]).collect();
    decimate(&tr.time, &y, BINS)
}

/// Data-loss spans of a trace: no measurement yet, or one at least `age` samples old.
fn loss_spans(tr: &Trace, age: i64, tc: f64) -> Vec<(f64, f64)> {
    let f: Vec<bool> = tr.tau_sc.iter().map(|a| *a < 0 || *a >= age).collect();
    let t_hi = tr.time.last().copied().unwrap_or(1.0);
    intervals(&tr.time, &f, tc, t_hi / BINS as f64)
}

/// What one panel shows: component `k` of the states (or inputs), with an optional
/// symmetric bound drawn dashed.
struct PanelSpec<'a> {
    k: usize,
    inputs: bool,
    name: &'a str,
    bound: Option<f64>,
    legend: bool,
    spans: &'a [(f64, f64)],
}

fn t_end(runs: &[Run]) -> f64 {
    runs.first()
        .and_then(|(_, tr)| tr.time.last().copied())
        .unwrap_or(1.0)
        .max(1e-9)
}

fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    runs: &[Run],
    spec: PanelSpec,
) -> anyhow::Result<()> {
    let PanelSpec {
        k,
        inputs,
        name,
        bound,
        legend,
        spans,
    } = spec;
    let data: Vec<Vec<(f64, f64)>> = runs.iter().map(|(_, tr)| series(tr, k, inputs)).collect();
    let t_hi = t_end(runs);
    let extra: Vec<f64> = match bound {
        Some(r) => vec![-r * 1.05, r * 1.05],
        None => vec![0.0],
    };
    let (lo, hi) = range(data.iter().flatten().map(|p| p.1).chain(extra));
    let mut c = ChartBuilder::on(area)
        .margin(6)
        .x_label_area_size(18)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..t_hi, lo..hi)
        .map_err(perr)?;
    c.configure_mesh()
        .y_desc(name)
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(perr)?;
    let s = c
        .draw_series(
            spans
                .iter()
                .map(|(a, b)| Rectangle::new([(*a, lo), (*b, hi)], C_SHADE.filled())),
        )
        .map_err(perr)?;
    if legend && !spans.is_empty() {
        s.label("data loss (shaded)")
            .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 18, y + 5)], C_SHADE.filled()));
    }
    let refs: Vec<f64> = match bound {
        Some(r) => vec![-r, r],
        None => vec![0.0],
    };
    for y in refs {
        c.draw_series(LineSeries::new(
            [(0.0, y), (t_hi, y)],
            BLACK.mix(0.5).stroke_width(1),
        ))
        .map_err(perr)?;
    }
    for (i, ((label, _), pts)) in runs.iter().zip(data).enumerate().rev() {
        let col = COLOURS[i % COLOURS.len()];
        c.draw_series(LineSeries::new(pts, col.stroke_width(2)))
            .map_err(perr)?
            .label(*label)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], col.stroke_width(2)));
    }
    if legend {
        c.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(perr)?;
    }
    Ok(())
}

fn draw_states<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    runs: &[Run],
    spec: &CompareSpec,
) -> anyhow::Result<()> {
    let names = spec.state_names;
    let (title, rest) = root.split_vertically(40);
    title
        .titled(
            "States of each scheme on identical channel tapes; reference 0 grey; network below",
            ("sans-serif", 20),
        )
        .map_err(perr)?;
    let spans = runs
        .first()
        .map(|(_, tr)| loss_spans(tr, spec.data_loss_age, spec.sampling_time))
        .unwrap_or_default();
    let panels = rest.split_evenly((names.len() + 1, 1));
    for (i, area) in panels.iter().take(names.len()).enumerate() {
        let p = PanelSpec {
            k: i,
            inputs: false,
            name: &names[i],
            bound: None,
            legend: i == 0,
            spans: &spans,
        };
        panel(area, runs, p)?;
    }
    network_panel(&panels[names.len()], runs, spec)
}

/// A series with its legend label and colour.
type Labelled = (String, RGBColor, Vec<(f64, f64)>);

/// The ages of the first scheme's measurements and of every scheme's commands.
fn network_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    runs: &[Run],
    spec: &CompareSpec,
) -> anyhow::Result<()> {
    let t_hi = t_end(runs);
    let age = |tr: &Trace, sc: bool| -> Vec<(f64, f64)> {
        let v = if sc { &tr.tau_sc } else { &tr.tau_ca };
        let (t, a): (Vec<f64>, Vec<f64>) = tr
            .time
            .iter()
            .zip(v)
            .filter(|(_, a)| **a >= 0)
            .map(|(t, a)| (*t, *a as f64))
            .unzip();
        decimate(&t, &a, BINS)
    };
    let mut all: Vec<Labelled> = Vec::new();
    if let Some((_, tr)) = runs.first() {
        all.push(("tau_sc (measurement age)".into(), BLACK, age(tr, true)));
    }
    for (i, (label, tr)) in runs.iter().enumerate() {
        all.push((format!("tau_ca, {label}"), COLOURS[i % 3], age(tr, false)));
    }
    let (_, hi) = range(
        all.iter()
            .flat_map(|s| s.2.iter().map(|p| p.1))
            .chain([spec.data_loss_age as f64]),
    );
    let mut c = ChartBuilder::on(area)
        .margin(6)
        .x_label_area_size(30)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..t_hi, -0.5..hi.max(1.0))
        .map_err(perr)?;
    c.configure_mesh()
        .y_desc("age (samples)")
        .x_desc("t (s)")
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(perr)?;
    let y = spec.data_loss_age as f64;
    c.draw_series(LineSeries::new(
        [(0.0, y), (t_hi, y)],
        C_RED.stroke_width(2),
    ))
    .map_err(perr)?
    .label(format!("data loss from tau_sc = {y}"))
    .legend(|(x, yy)| PathElement::new([(x, yy), (x + 18, yy)], C_RED.stroke_width(2)));
    for (label, col, pts) in all {
        c.draw_series(LineSeries::new(pts, col.stroke_width(1)))
            .map_err(perr)?
            .label(label)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], col.stroke_width(2)));
    }
    c.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(perr)?;
    Ok(())
}

fn draw_inputs<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    runs: &[Run],
    spec: &CompareSpec,
) -> anyhow::Result<()> {
    let names = spec.input_names;
    let (title, rest) = root.split_vertically(40);
    title
        .titled(
            "Inputs of each scheme; bounds of U black",
            ("sans-serif", 20),
        )
        .map_err(perr)?;
    let panels = rest.split_evenly((names.len(), 1));
    for (i, area) in panels.iter().enumerate() {
        let bound = match spec.input {
            InputSet::Box { u_max } => u_max.get(i).copied(),
            InputSet::Ball { u_radius } => Some(*u_radius),
        };
        let p = PanelSpec {
            k: i,
            inputs: true,
            name: &names[i],
            bound,
            legend: i == 0,
            spans: &[],
        };
        panel(area, runs, p)?;
    }
    Ok(())
}

fn draw_band<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    runs: &[Run],
    spec: &CompareSpec,
) -> anyhow::Result<()> {
    let seeds = spec.norms.first().map_or(0, Vec::len);
    let len = spec.norms.iter().flatten().map(Vec::len).min().unwrap_or(0);
    let tc = spec.sampling_time;
    let bins = 500usize.min(len.max(1));
    let per = len.div_ceil(bins).max(1);
    // Per scheme: (t, min, median, max) of ||x|| over the seeds, per bin of samples.
    let stats: Vec<Vec<(f64, f64, f64, f64)>> = spec
        .norms
        .iter()
        .map(|per_seed| {
            (0..len)
                .step_by(per)
                .map(|s| {
                    let e = (s + per).min(len);
                    let mut v: Vec<f64> = per_seed
                        .iter()
                        .map(|r| r[s..e].iter().sum::<f64>() / (e - s) as f64)
                        .collect();
                    v.sort_by(f64::total_cmp);
                    let med = v[v.len() / 2];
                    (0.5 * (s + e - 1) as f64 * tc, v[0], med, v[v.len() - 1])
                })
                .collect()
        })
        .collect();
    let (lo, hi) = range(stats.iter().flatten().flat_map(|s| [s.1, s.3]));
    let t_hi = (len.max(1) as f64) * tc;
    let mut c = ChartBuilder::on(root)
        .caption(
            format!("||x(t)|| over {seeds} seeds: median line, min-max band (bin mean of {per} samples)"),
            ("sans-serif", 18),
        )
        .margin(8)
        .x_label_area_size(30)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..t_hi, lo.min(0.0)..hi)
        .map_err(perr)?;
    c.configure_mesh()
        .x_desc("t (s)")
        .y_desc("||x|| (state units)")
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(perr)?;
    for (i, ((label, _), st)) in runs.iter().zip(&stats).enumerate() {
        let col = COLOURS[i % 3];
        let band: Vec<(f64, f64)> = st
            .iter()
            .map(|s| (s.0, s.3))
            .chain(st.iter().rev().map(|s| (s.0, s.1)))
            .collect();
        c.draw_series([Polygon::new(band, col.mix(0.18).filled())])
            .map_err(perr)?;
        c.draw_series(LineSeries::new(
            st.iter().map(|s| (s.0, s.2)),
            col.stroke_width(2),
        ))
        .map_err(perr)?
        .label(*label)
        .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], col.stroke_width(2)));
    }
    c.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(perr)?;
    Ok(())
}
