//! Figures of a design (for `netmpc design --report`), drawn from the artifact:
//! - `design_volume`: `log10 vol E(T_i)` per step `i` of each family, up to the constant
//!   of the unit ball: `vol E(P) = c_n det(P)^(-1/2)`, so `-0.5 log10 det P` (computed
//!   from a Cholesky factor), with `T_sup` marked;
//! - `design_extents`: the half-width of each set along each state axis,
//!   `sqrt([P^-1]_ii)` (the support function of `E(P)` in direction `e_i`), as a share of
//!   that state's bound `x_max_i`, per step and family.
use super::common::colours::*;
use super::common::{labels, perr, range, Figure};
use crate::render_svg;
use netmpc_design::artifact::{DesignArtifact, FamilyId};
use netmpc_design::matrix::Mat;
use plotters::coord::Shift;
use plotters::prelude::*;

/// `-0.5 log10 det P`, or `None` when `P` is not positive definite.
pub fn log10_volume(p: &Mat) -> Option<f64> {
    let c = nalgebra::Cholesky::new(p.clone())?;
    let ln_det: f64 = 2.0 * c.l().diagonal().iter().map(|d| d.ln()).sum::<f64>();
    Some(-0.5 * ln_det / std::f64::consts::LN_10)
}

/// `sqrt([P^-1]_ii)` for every `i`.
pub fn extents(p: &Mat) -> Vec<f64> {
    match p.clone().try_inverse() {
        Some(w) => (0..p.nrows()).map(|i| w[(i, i)].max(0.0).sqrt()).collect(),
        None => vec![f64::NAN; p.nrows()],
    }
}

/// Both design figures as SVG text.
pub fn draw_design(d: &DesignArtifact) -> anyhow::Result<Vec<Figure>> {
    let n = d.model.vertices[0].phi.nrows() as u32;
    Ok(vec![
        Figure {
            stem: "design_volume".into(),
            svg: render_svg!((1000, 420), draw_volume(d))?,
        },
        Figure {
            stem: "design_extents".into(),
            svg: render_svg!((1000, 440 + 10 * n), draw_extents(d))?,
        },
    ])
}

fn draw_volume<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    d: &DesignArtifact,
) -> anyhow::Result<()> {
    let fams = [
        (&d.dd, FamilyId::Dd, C_BLUE, "DD"),
        (&d.iod, FamilyId::Iod, C_GREEN, "IOD"),
    ];
    let series: Vec<Vec<(f64, f64)>> = fams
        .iter()
        .map(|(f, ..)| {
            f.sets
                .iter()
                .enumerate()
                .filter_map(|(i, p)| log10_volume(p).map(|v| (i as f64, v)))
                .collect()
        })
        .collect();
    let nmax = d.dd.sets.len().max(d.iod.sets.len()) as f64;
    let (lo, hi) = range(series.iter().flatten().map(|p| p.1));
    let mut c = ChartBuilder::on(root)
        .caption(
            "Volume of the one-step sets T_i: log10 vol E(P_i) = -0.5 log10 det P_i + const",
            ("sans-serif", 17),
        )
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(-0.5..nmax - 0.5, lo..hi)
        .map_err(perr)?;
    c.configure_mesh()
        .x_desc("step i (T_0: terminal set)")
        .y_desc("log10 volume")
        .draw()
        .map_err(perr)?;
    for ((_, fid, col, name), s) in fams.iter().zip(&series) {
        let col = *col;
        c.draw_series(LineSeries::new(s.iter().copied(), col.stroke_width(2)))
            .map_err(perr)?
            .label(format!("{name} family"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], col.stroke_width(2)));
        if d.t_sup.family == *fid {
            if let Some(p) = s.iter().find(|p| p.0 as usize == d.t_sup.index) {
                c.draw_series([Circle::new(*p, 6, C_PURPLE.filled())])
                    .map_err(perr)?
                    .label(format!("T_sup = {name} T_{}", d.t_sup.index))
                    .legend(|(x, y)| Circle::new((x + 9, y), 5, C_PURPLE.filled()));
            }
        }
    }
    c.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::LowerRight)
        .draw()
        .map_err(perr)?;
    Ok(())
}

const STATE_COLOURS: [RGBColor; 6] = [C_BLUE, C_ORANGE, C_GREEN, C_RED, C_PURPLE, C_GREY];

fn draw_extents<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    d: &DesignArtifact,
) -> anyhow::Result<()> {
    let lab = labels(d);
    let (title, rest) = root.split_vertically(36);
    title
        .titled(
            "Half-width of each set along each state, sqrt([P_i^-1]_jj) / x_max_j (1: the bound of X_op)",
            ("sans-serif", 16),
        )
        .map_err(perr)?;
    let panels = rest.split_evenly((1, 2));
    for (area, (fam, name)) in panels.iter().zip([(&d.dd, "DD"), (&d.iod, "IOD")]) {
        let ext: Vec<Vec<f64>> = fam.sets.iter().map(extents).collect();
        let n = ext.first().map_or(0, Vec::len);
        let share = |i: usize, j: usize| ext[i][j] / d.model.x_max.get(j).copied().unwrap_or(1.0);
        let (_, hi) = range(
            (0..ext.len())
                .flat_map(|i| (0..n).map(move |j| (i, j)))
                .map(|(i, j)| share(i, j))
                .chain([0.0, 1.0]),
        );
        let mut c = ChartBuilder::on(area)
            .caption(format!("{name} family"), ("sans-serif", 15))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(50)
            .build_cartesian_2d(-0.5..ext.len() as f64 - 0.5, 0.0..hi)
            .map_err(perr)?;
        c.configure_mesh()
            .x_desc("step i")
            .y_desc("half-width / x_max")
            .draw()
            .map_err(perr)?;
        c.draw_series(LineSeries::new(
            [(-0.5, 1.0), (ext.len() as f64 - 0.5, 1.0)],
            BLACK.mix(0.5).stroke_width(1),
        ))
        .map_err(perr)?;
        for j in 0..n {
            let col = STATE_COLOURS[j % STATE_COLOURS.len()];
            c.draw_series(LineSeries::new(
                (0..ext.len()).map(|i| (i as f64, share(i, j))),
                col.stroke_width(2),
            ))
            .map_err(perr)?
            .label(
                lab.states
                    .get(j)
                    .cloned()
                    .unwrap_or_else(|| format!("x{j}")),
            )
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], col.stroke_width(2)));
        }
        c.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(perr)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn volume_and_extents_of_a_diagonal_ellipsoid() {
        // E(P) with P = diag(1/4, 1/9): half-axes 2 and 3, area pi * 6.
        let p = Mat::from_diagonal(&nalgebra::DVector::from_vec(vec![0.25, 1.0 / 9.0]));
        let v = log10_volume(&p).unwrap();
        assert!((v - 6f64.log10()).abs() < 1e-12, "{v}");
        let e = extents(&p);
        assert!((e[0] - 2.0).abs() < 1e-12 && (e[1] - 3.0).abs() < 1e-12);
        let bad = Mat::from_diagonal(&nalgebra::DVector::from_vec(vec![1.0, -1.0]));
        assert!(log10_volume(&bad).is_none());
    }
}
