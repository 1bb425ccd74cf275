//! Per-step increment models `D` (docs/theory.md §3, "One-step controllable sequences", Proposition 1 made well posed).
//!
//! The delay is charged as a displacement `d = x(t) - x(t - a)`, `a <= h_d`. One sample
//! moves the state by `(A_j - I) x + B_j u`; the **global** model bounds this by the
//! smallest-trace ellipsoid `E_D = {d : d' D^-1 d <= 1}` containing
//! `(A_j - I) X_op + B_j U` for every vertex `j` (sound while the state stays in X_op).
//! The **free** model `D_j = (A_j - I) W_k (A_j - I)'` is the paper's reading (heuristic).
//!
//! [`covering_ellipsoid`] is the general machinery (any zonotopes `M_j X_op + N_j U`); the
//! prediction-error bound of the delay-compensated mode uses it too (`super::prediction`).
use super::linalg::inv_spd;
use super::scaling::Scaled;
use super::sdp::{Affine, MatExpr, Problem, SolveStatus};
use crate::artifact::SolveRecord;
use crate::matrix::Mat;
use crate::model::{InputSet, SolverTolerances};

/// A smallest-trace ellipsoid `E_D = {d : d' D^-1 d <= 1}` covering a union of symmetric
/// zonotopes `M_j X_op + N_j U`, in scaled coordinates ([`covering_ellipsoid`]).
#[derive(Clone, Debug)]
pub struct CoveringEllipsoid {
    /// `D_hat` (scaled coordinates).
    pub d_hat: Mat,
    /// Number of extreme points the final ellipsoid was checked against.
    pub points: usize,
    /// `true` when U is a ball and its bounding box was used (sound, conservative).
    pub ball_boxed: bool,
    pub solves: Vec<SolveRecord>,
}

/// The global increment ellipsoid is a [`CoveringEllipsoid`] of `(A_j - I) X_op + B_j U`.
pub type GlobalIncrement = CoveringEllipsoid;

/// Why a covering ellipsoid could not be computed.
#[derive(Clone, Debug)]
pub struct IncrementFailure {
    pub status: SolveStatus,
    pub step: String,
}

/// The zonotopes `M_j X_op + N_j U` to cover: one `(M_j, N_j)` pair per vertex (scaled
/// coordinates, `M_j` n-by-n, `N_j` n-by-m), and the label of the solve records.
#[derive(Clone, Debug)]
pub struct Zonotopes<'a> {
    pub maps: Vec<(Mat, Mat)>,
    /// X_op half-widths (scaled).
    pub xbar: &'a [f64],
    pub input: &'a InputSet,
    /// e.g. `"global increment ellipsoid"`; each solve is recorded as `"{label}, round r"`.
    pub label: &'a str,
    /// Lower bound `D >= floor I` imposed in the SDP (`0`: none). A positive floor keeps
    /// `D` invertible when the zonotopes do not span the state space.
    pub floor: f64,
}

/// All extreme-point candidates `M_j x_v + N_j u_v` (one of each `+-` pair), scaled
/// coordinates.
fn candidate_points(z: &Zonotopes, u_box: &[f64]) -> Vec<Vec<f64>> {
    let n = z.xbar.len();
    let m = u_box.len();
    let mut pts = Vec::new();
    for (mj, nj) in &z.maps {
        for xm in 0..(1u64 << n) {
            let x: Vec<f64> = (0..n)
                .map(|k| {
                    if xm & (1 << k) != 0 {
                        z.xbar[k]
                    } else {
                        -z.xbar[k]
                    }
                })
                .collect();
            // Only half of the box vertices of u are needed jointly with x: the set is
            // symmetric, so (x, u) and (-x, -u) give opposite points; keep u's last
            // sign free and x's first sign fixed.
            if x[0] < 0.0 {
                continue;
            }
            for um in 0..(1u64 << m) {
                let u: Vec<f64> = (0..m)
                    .map(|k| {
                        if um & (1 << k) != 0 {
                            u_box[k]
                        } else {
                            -u_box[k]
                        }
                    })
                    .collect();
                let mut p = vec![0.0; n];
                for (r, pr) in p.iter_mut().enumerate() {
                    let mut acc = 0.0;
                    for c in 0..n {
                        acc += mj[(r, c)] * x[c];
                    }
                    #[allow(clippy::needless_range_loop)]
                    for c in 0..m {
                        acc += nj[(r, c)] * u[c];
                    }
                    *pr = acc;
                }
                pts.push(p);
            }
        }
    }
    pts
}

/// The box `|u_k| <= b_k` containing U (for a ball, the bounding box).
pub fn input_box(input: &InputSet, m: usize) -> (Vec<f64>, bool) {
    match input {
        InputSet::Box { u_max } => (u_max.clone(), false),
        InputSet::Ball { u_radius } => (vec![*u_radius; m], true),
    }
}

/// The global increment model: the covering ellipsoid of `(A_j - I) X_op + B_j U`.
pub fn global_increment(
    sc: &Scaled,
    input: &InputSet,
    tol: &SolverTolerances,
) -> Result<GlobalIncrement, IncrementFailure> {
    let eye = Mat::identity(sc.n(), sc.n());
    let z = Zonotopes {
        maps: (0..sc.l())
            .map(|j| (&sc.a[j] - &eye, sc.b[j].clone()))
            .collect(),
        xbar: &sc.xbar,
        input,
        label: "global increment ellipsoid",
        floor: 0.0,
    };
    covering_ellipsoid(&z, tol)
}

/// Smallest-trace `D` (with `D >= floor I`) such that `[D, v; v', 1] >= 0` for every
/// extreme point `v` of the zonotopes, by constraint generation: solve on a working set,
/// add the most violated points, repeat until every candidate satisfies
/// `v' D^-1 v <= 1 + 1e-9`. A ball U is replaced by its bounding box (sound).
pub fn covering_ellipsoid(
    z: &Zonotopes,
    tol: &SolverTolerances,
) -> Result<CoveringEllipsoid, IncrementFailure> {
    let n = z.xbar.len();
    let m = z.maps.first().map(|p| p.1.ncols()).unwrap_or(0);
    let (ub, ball_boxed) = input_box(z.input, m);
    let pts = candidate_points(z, &ub);
    // Start with the points of largest norm per coordinate direction.
    let mut work: Vec<usize> = Vec::new();
    for k in 0..n {
        if let Some((i, _)) = pts
            .iter()
            .enumerate()
            .max_by(|a, b| a.1[k].abs().total_cmp(&b.1[k].abs()))
        {
            if !work.contains(&i) {
                work.push(i);
            }
        }
    }
    let mut solves = Vec::new();
    for round in 0..50 {
        let mut p = Problem::new();
        let d = p.sym_var(n);
        for &i in &work {
            let v = Mat::from_column_slice(n, 1, &pts[i]);
            let ve = MatExpr::constant(&v);
            let vt = ve.transpose();
            let one = MatExpr::identity(1, 1.0);
            p.psd(
                &MatExpr::blocks(&[vec![Some(&d), Some(&ve)], vec![Some(&vt), Some(&one)]]),
                format!("increment.point{i}"),
            );
        }
        if z.floor > 0.0 {
            p.psd(&d.sub(&MatExpr::identity(n, z.floor)), "increment.floor");
        }
        let mut tr = Affine::default();
        for k in 0..n {
            tr = tr.add(d.get(k, k));
        }
        p.minimize(&tr);
        let s = p.solve(tol);
        let step = format!("{}, round {round}", z.label);
        solves.push(s.record(step.clone()));
        if !s.status.is_ok() {
            return Err(IncrementFailure {
                status: s.status,
                step,
            });
        }
        let dv = s.mat(&d);
        // Inflate by a hair so that the certificate holds with a positive margin.
        let dv = (&dv + dv.transpose()) * 0.5 * (1.0 + 1e-7);
        let di = match inv_spd(&dv) {
            Some(x) => x,
            None => {
                return Err(IncrementFailure {
                    status: SolveStatus::NumericalError,
                    step,
                })
            }
        };
        let mut viol: Vec<(usize, f64)> = pts
            .iter()
            .enumerate()
            .map(|(i, v)| {
                let vv = Mat::from_column_slice(n, 1, v);
                (i, (vv.transpose() * &di * &vv)[(0, 0)])
            })
            .filter(|(_, q)| *q > 1.0 + 1e-9)
            .collect();
        if viol.is_empty() {
            return Ok(CoveringEllipsoid {
                d_hat: dv,
                points: pts.len(),
                ball_boxed,
                solves,
            });
        }
        viol.sort_by(|a, b| b.1.total_cmp(&a.1));
        work.extend(viol.iter().take(4 * n).map(|v| v.0));
    }
    Err(IncrementFailure {
        status: SolveStatus::MaxIter,
        step: format!("{}: constraint generation did not converge", z.label),
    })
}

/// Radii `r_j = h_d * || P^(1/2) A_j D_j^(1/2) ||_2` for one target `P` (scaled), with
/// `D_j` the increment shape for vertex `j` (docs/theory.md §3, "One-step controllable sequences"). Computed as
/// `h_d * sqrt(lambda_max(L' A_j D_j A_j' L))` with `P = L L'`.
pub fn radii(sc: &Scaled, p_hat: &Mat, d_j: &[Mat], h_d: u32) -> Vec<f64> {
    let s = (p_hat + p_hat.transpose()) * 0.5;
    let l = match s.clone().cholesky() {
        Some(c) => c.l(),
        None => return vec![f64::INFINITY; sc.l()],
    };
    (0..sc.l())
        .map(|j| {
            let ad = &sc.a[j] * &d_j[j] * sc.a[j].transpose();
            let m = l.transpose() * ad * &l;
            h_d as f64 * super::linalg::max_eig(&m).max(0.0).sqrt() * (1.0 + RADIUS_SLACK)
        })
        .collect()
}

/// Relative slack added to every delay radius, so that `verify` can prove
/// `r >= h_d ||P^(1/2) A_j D^(1/2)||` with a rounding-error bound (docs/theory.md §5,
/// "Rigorous certificates") instead of finding it tight to the last bit.
pub const RADIUS_SLACK: f64 = 1e-9;

/// The free-model shapes `D_j = (A_j - I) W (A_j - I)'` for a target `W` (scaled).
pub fn free_shapes(sc: &Scaled, w_hat: &Mat) -> Vec<Mat> {
    let n = sc.n();
    let eye = Mat::identity(n, n);
    sc.a.iter()
        .map(|a| {
            let aj = a - &eye;
            &aj * w_hat * aj.transpose()
        })
        .collect()
}
