//! Overlay figures of `netmpc compare`, like the paper's Figs. 4 and 5, each as PNG and
//! SVG: `compare_states` (every controlled state of every scheme over time, reference 0)
//! and `compare_inputs` (the inputs of every scheme with the bounds of U).
use super::common::{perr, range};
use crate::render_both;
use anyhow::Context;
use netmpc_design::model::InputSet;
use netmpc_sim::ndc::compare::Trace;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

const BLUE_: RGBColor = RGBColor(31, 119, 180);
const ORANGE_: RGBColor = RGBColor(255, 127, 14);
const GREY_: RGBColor = RGBColor(150, 150, 150);

/// One scheme's trace with its legend label.
pub type Run<'a> = (&'a str, &'a Trace);

/// Line colours in scheme order (paper NCS-MPC, predictive NCS-MPC, MPC-NDC).
const COLOURS: [RGBColor; 3] = [GREY_, BLUE_, ORANGE_];

/// Decimate long traces for drawing (at most ~4000 points per series).
fn stride(len: usize) -> usize {
    (len / 4000).max(1)
}

/// Draw both figures into `dir`; returns the stems written.
pub fn draw_compare(
    dir: &Path,
    runs: &[Run],
    state_names: &[String],
    input_names: &[String],
    input: &InputSet,
) -> anyhow::Result<Vec<String>> {
    let n = state_names.len() as u32;
    let m = input_names.len() as u32;
    render_both!(
        dir,
        "compare_states",
        (1000, 170 * n + 70),
        draw_states(runs, state_names)
    )
    .context("compare_states figure")?;
    render_both!(
        dir,
        "compare_inputs",
        (1000, 200 * m + 70),
        draw_inputs(runs, input_names, input)
    )
    .context("compare_inputs figure")?;
    Ok(vec!["compare_states".into(), "compare_inputs".into()])
}

fn series(tr: &Trace, k: usize, inputs: bool) -> Vec<(f64, f64)> {
    let s = stride(tr.time.len());
    let v = if inputs { &tr.u } else { &tr.x };
    tr.time
        .iter()
        .zip(v)
        .step_by(s)
        .map(|(t, x)| (*t, x[k]))
        .collect()
}

/// What one panel shows: component `k` of the states (or inputs), with an optional
/// symmetric bound drawn dashed.
struct PanelSpec<'a> {
    k: usize,
    inputs: bool,
    name: &'a str,
    last: bool,
    bound: Option<f64>,
    legend: bool,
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
        last,
        bound,
        legend,
    } = spec;
    let data: Vec<Vec<(f64, f64)>> = runs.iter().map(|(_, tr)| series(tr, k, inputs)).collect();
    let t_hi = runs
        .first()
        .and_then(|(_, tr)| tr.time.last().copied())
        .unwrap_or(1.0)
        .max(1e-9);
    let extra: Vec<f64> = match bound {
        Some(r) => vec![-r * 1.05, r * 1.05],
        None => vec![0.0],
    };
    let (lo, hi) = range(data.iter().flatten().map(|p| p.1).chain(extra));
    let mut c = ChartBuilder::on(area)
        .margin(6)
        .x_label_area_size(if last { 30 } else { 18 })
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..t_hi, lo..hi)
        .map_err(perr)?;
    c.configure_mesh()
        .y_desc(name)
        .x_desc(if last { "t (s)" } else { "" })
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(perr)?;
    let refs: Vec<f64> = match bound {
        Some(r) => vec![-r, r],
        None => vec![0.0],
    };
    for y in refs {
        c.draw_series(DashedLineSeries::new(
            [(0.0, y), (t_hi, y)],
            6,
            4,
            BLACK.stroke_width(1),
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
            .background_style(WHITE.mix(0.8))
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
    names: &[String],
) -> anyhow::Result<()> {
    let (title, rest) = root.split_vertically(40);
    title
        .titled(
            "States of each scheme on identical channel tapes; reference 0 dashed",
            ("sans-serif", 20),
        )
        .map_err(perr)?;
    let panels = rest.split_evenly((names.len(), 1));
    for (i, area) in panels.iter().enumerate() {
        let spec = PanelSpec {
            k: i,
            inputs: false,
            name: &names[i],
            last: i + 1 == names.len(),
            bound: None,
            legend: i == 0,
        };
        panel(area, runs, spec)?;
    }
    Ok(())
}

fn draw_inputs<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    runs: &[Run],
    names: &[String],
    input: &InputSet,
) -> anyhow::Result<()> {
    let (title, rest) = root.split_vertically(40);
    title
        .titled(
            "Inputs of each scheme; bounds of U dashed",
            ("sans-serif", 20),
        )
        .map_err(perr)?;
    let panels = rest.split_evenly((names.len(), 1));
    for (i, area) in panels.iter().enumerate() {
        let bound = match input {
            InputSet::Box { u_max } => u_max.get(i).copied(),
            InputSet::Ball { u_radius } => Some(*u_radius),
        };
        let spec = PanelSpec {
            k: i,
            inputs: true,
            name: &names[i],
            last: i + 1 == names.len(),
            bound,
            legend: i == 0,
        };
        panel(area, runs, spec)?;
    }
    Ok(())
}
