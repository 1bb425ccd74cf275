//! The figure of `netmpc campaign`, drawn from the in-memory rows: `campaign` (PNG and
//! SVG), the empirical distribution functions over the runs of the IAE, of the escapes
//! and of the settling time (runs that did not settle are counted and named in the
//! panel, never drawn at a sentinel value).
use super::common::colours::*;
use super::common::{perr, range, Figure};
use crate::render_both;
use netmpc_sim::campaign::RunRow;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Draw the campaign figure into `dir`.
pub fn draw_campaign(dir: &Path, rows: &[RunRow]) -> anyhow::Result<Vec<Figure>> {
    Ok(vec![render_both!(
        dir,
        "campaign",
        (1200, 420),
        draw(rows)
    )?])
}

/// The ECDF steps of `v`: `(value, share of runs <= value)`.
pub fn ecdf(mut v: Vec<f64>) -> Vec<(f64, f64)> {
    v.sort_by(f64::total_cmp);
    let k = v.len() as f64;
    let mut out = Vec::with_capacity(2 * v.len());
    for (i, x) in v.iter().enumerate() {
        out.push((*x, i as f64 / k));
        out.push((*x, (i + 1) as f64 / k));
    }
    out
}

fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    xdesc: &str,
    vals: Vec<f64>,
    runs: usize,
    col: RGBColor,
) -> anyhow::Result<()> {
    let pts = ecdf(vals);
    let (lo, hi) = range(pts.iter().map(|p| p.0));
    let mut c = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 15))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(55)
        .build_cartesian_2d(lo..hi, 0.0..1.02)
        .map_err(perr)?;
    c.configure_mesh()
        .x_desc(xdesc)
        .y_desc(format!("share of the {runs} runs <= x"))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(perr)?;
    // Extend the last step to the right edge so the ECDF reaches its final level.
    let mut line = pts.clone();
    if let Some(l) = pts.last() {
        line.push((hi, l.1));
    }
    c.draw_series(LineSeries::new(line, col.stroke_width(2)))
        .map_err(perr)?;
    Ok(())
}

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, rows: &[RunRow]) -> anyhow::Result<()> {
    let (title, rest) = root.split_vertically(36);
    title
        .titled(
            &format!(
                "Campaign of {} runs: empirical distribution functions",
                rows.len()
            ),
            ("sans-serif", 20),
        )
        .map_err(perr)?;
    let p = rest.split_evenly((1, 3));
    let k = rows.len();
    panel(
        &p[0],
        "IAE",
        "IAE = sum T_c ||x|| (state units x s)",
        rows.iter().map(|r| r.iae).collect(),
        k,
        C_BLUE,
    )?;
    panel(
        &p[1],
        "Escapes per run",
        "samples with the true state outside T_N",
        rows.iter().map(|r| r.escapes as f64).collect(),
        k,
        C_RED,
    )?;
    let settled: Vec<f64> = rows.iter().filter_map(|r| r.settling_time).collect();
    let ns = k - settled.len();
    let t = if ns > 0 {
        format!("Settling time ({ns} of {k} runs did not settle: ECDF tops out below 1)")
    } else {
        "Settling time (every run settled)".to_string()
    };
    // Runs that did not settle stay out of the values but in the denominator.
    let mut pts = ecdf(settled.clone());
    let scale = settled.len() as f64 / k.max(1) as f64;
    pts.iter_mut().for_each(|p| p.1 *= scale);
    let (lo, hi) = range(settled.iter().copied());
    let mut c = ChartBuilder::on(&p[2])
        .caption(t, ("sans-serif", 13))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(55)
        .build_cartesian_2d(lo..hi, 0.0..1.02)
        .map_err(perr)?;
    c.configure_mesh()
        .x_desc("settling time, 5 % of ||x(0)|| (s)")
        .y_desc(format!("share of the {k} runs <= x"))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(perr)?;
    if let Some(l) = pts.last().copied() {
        pts.push((hi, l.1));
    }
    c.draw_series(LineSeries::new(pts, C_GREEN.stroke_width(2)))
        .map_err(perr)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn ecdf_steps_reach_one() {
        let e = super::ecdf(vec![3.0, 1.0, 2.0, 2.0]);
        assert_eq!(e.first(), Some(&(1.0, 0.0)));
        assert_eq!(e.last(), Some(&(3.0, 1.0)));
        // Two runs at 2.0: the ECDF at 2.0 is 3/4.
        assert!(e.contains(&(2.0, 0.75)));
    }
}
