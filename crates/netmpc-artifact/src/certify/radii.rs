//! Delay tightening of the sequences (Proposition 1; docs/theory.md §3, "One-step controllable sequences"): the stored radii
//! must be at least `r_{k,j} = h_d ||P_k^(1/2) A_j D^(1/2)||_2`, and for the `global`
//! increment model `E(D)` must contain every increment `(A_j - I) X_op + B_j U`.
use super::containment::{prove_ball_triangle, prove_zonotopes_in_ellipsoid};
use super::coords::Scaled;
use super::eig::{chol, lambda_max, psd_margin, solve_lower, spec_norm_sq, sym};
use super::report::{CertifySettings, Check};
use super::rigorous::{prove_pd, Bounded};
use super::sequence::{BoundedScaled, FamilyScaled};
use crate::artifact::{ClaimStatus, FamilyRecord};
use crate::matrix::Mat;
use crate::model::{IncrementModel, InputSet};
use rand::rngs::StdRng;
use rand::SeedableRng;

/// Radii checks, the global increment containment, and the delay-robustness claim.
pub fn check_radii(
    f: &FamilyRecord,
    fs: &FamilyScaled,
    sc: &Scaled,
    st: &CertifySettings,
) -> Vec<Check> {
    let fam = fs.id.as_str();
    let tol = st.tol;
    let n = sc.n;
    let hd = f.certified_delay_margin as f64;
    let mut out = Vec::new();
    let mut sound = true;
    let mut proved = true;
    let mut min_margin = f64::INFINITY;
    // Global: D in scaled coordinates.
    let d_hat = match (f.increment_model, &f.increment_shape) {
        (IncrementModel::Global, Some(d)) if d.nrows() == n && d.ncols() == n => {
            Some(sym(&sc.cov(d)))
        }
        (IncrementModel::Global, _) => {
            out.push(Check::certified(
                format!("{fam}.increment.contains"),
                false,
                -1.0,
                format!("global increment model but increment_shape is missing or not {n}x{n}"),
            ));
            sound = false;
            None
        }
        (IncrementModel::Free, _) => None,
    };
    if let Some(d) = &d_hat {
        let (c, status) = increment_containment(fam, d, sc, st);
        sound &= status != Containment::Violated;
        proved &= status == Containment::Proved;
        min_margin = min_margin.min(c.margin);
        out.push(c);
    }
    let bs = BoundedScaled::new(f, sc);
    let d_b = d_hat.as_ref().map(|d| Bounded::rounded(d.clone(), 2));
    for i in 1..fs.p.len() {
        let k = i - 1;
        if fs.repeated_step(i) {
            continue;
        }
        let Some(lk) = &fs.l[k] else { continue };
        let mut proved = true;
        let mut worst = (f64::INFINITY, 0usize, 0.0, 0.0);
        for j in 0..sc.a.len() {
            // ||L_k' A_j D_j^(1/2)||^2 = lambda_max(L_k' A_j D_j A_j' L_k).
            let dj = match &d_hat {
                Some(d) => d.clone(),
                None => match &fs.w[k] {
                    Some(w) => {
                        let am = &sc.a[j] - Mat::identity(n, n);
                        sym(&(&am * w * am.transpose()))
                    }
                    None => Mat::from_element(n, n, f64::NAN),
                },
            };
            let g = lk.transpose() * &sc.a[j];
            let req = hd * lambda_max(&(&g * &dj * g.transpose())).max(0.0).sqrt();
            let stored = fs.radii[k][j];
            if hd > 0.0 {
                let global = f.increment_model == IncrementModel::Global;
                proved = proved
                    && (!global || d_b.is_some())
                    && prove_radius(&bs.p[k], &bs.a[j], d_b.as_ref(), stored, hd);
            }
            let mj = stored - req;
            if mj < worst.0 || mj.is_nan() {
                worst = (mj, j, stored, req);
            }
        }
        min_margin = min_margin.min(worst.0);
        let holds = worst.0 >= -tol;
        sound &= holds;
        let name = format!("{fam}.radii.step{i}");
        if f.certified_delay_margin == 0 {
            // Required radius 0: `r >= 0` states nothing (no delay is charged).
            out.push(Check::vacuous(
                name,
                fs.radii[k].iter().all(|r| *r >= 0.0),
                worst.0,
                "h_d = 0: the required radius is 0, the stored radii are >= 0; nothing is claimed"
                    .into(),
            ));
            continue;
        }
        out.push(Check::proved(
            name,
            proved,
            worst.0,
            tol,
            format!(
                "stored r_{{{k},j}} >= h_d ||P_{k}^(1/2) A_j D^(1/2)||_2 with h_d = {}, {} D, all j; worst vertex {} (stored {:.6}, required {:.6})",
                f.certified_delay_margin,
                match f.increment_model { IncrementModel::Global => "global", IncrementModel::Free => "free" },
                worst.1, worst.2, worst.3
            ),
        ));
    }
    let m = if min_margin.is_finite() {
        min_margin
    } else {
        0.0
    };
    let name = format!("{fam}.delay_robust");
    if f.certified_delay_margin == 0 {
        out.push(Check::vacuous(
            name,
            sound,
            m,
            "h_d = 0: the sequence charges no delay and claims no delay robustness".into(),
        ));
    } else {
        match f.increment_model {
            IncrementModel::Global if proved || !sound => out.push(Check::certified(
                name,
                sound,
                m,
                format!("one-step feasibility holds for measurement ages <= h_d = {} (global increment model: sound while the state stays in X_op, which every set is checked to lie in)", f.certified_delay_margin),
            )),
            IncrementModel::Global => out.push(Check::empirical(
                name,
                sound,
                m,
                format!("global increment model with h_d = {}, but the containment of the increments in E(D) was only sampled (ball U): not a guarantee", f.certified_delay_margin),
            )),
            IncrementModel::Free => out.push(Check::empirical(
                name,
                sound,
                m,
                format!("free increment model (heuristic, docs/theory.md, One-step controllable sequences): radii charge h_d = {} but assume the states of the delay window lie in the target set; not a guarantee", f.certified_delay_margin),
            )),
        }
    }
    out
}

/// The increment maps `(A_hat_j - I, B_hat_j)` of every vertex with their formation errors
/// (`A_hat` two roundings, `B_hat` one), for the rigorous containment proofs of
/// `increment.contains`.
fn bounded_increment_maps(sc: &Scaled) -> Vec<(Bounded, Bounded)> {
    let id = Bounded::identity(sc.n);
    (0..sc.a.len())
        .map(|j| {
            (
                Bounded::rounded(sc.a[j].clone(), 2).sub(&id),
                Bounded::rounded(sc.b[j].clone(), 1),
            )
        })
        .collect()
}

/// `r >= h ||L_k' A D^(1/2)||_2` proved as `[[c P_k, P_k A D]; [D A' P_k, D]] > 0` with
/// `c = (r / h)^2` (global `D`, Schur complement and the congruence by `P_k`), or, for the
/// free model `D = Z W_k Z'` (`Z = A - I`), as `[[c P_k, P_k A Z]; [Z'A' P_k, P_k]] > 0`.
pub(super) fn prove_radius(p: &Bounded, a: &Bounded, d: Option<&Bounded>, r: f64, h: f64) -> bool {
    let c = (r / h) * (r / h);
    let ec = c.abs() * 4.0 * f64::EPSILON;
    let cp = p.scale_bounded(c, ec);
    let m = match d {
        Some(d) => Bounded::block2(&cp, &p.mul(a).mul(d), d),
        None => {
            let z = a.sub(&Bounded::identity(a.v.nrows()));
            Bounded::block2(&cp, &p.mul(&a.mul(&z)), p)
        }
    };
    prove_pd(&m).proved
}

#[derive(PartialEq)]
enum Containment {
    /// Proved with a rounding-error bound.
    Proved,
    /// Holds within the tolerance, or only on samples: not a proof.
    Unproved,
    Violated,
}

/// `E(D) ⊇ (A_j - I) X_op + B_j U` for every vertex (scaled coordinates). The gauge of
/// an increment `v` is `||L_D^-1 v||^2`; the maximum of this convex function over the
/// box (times the box or ball U) is attained at extreme points, so the box vertices are
/// enumerated. For a ball U the triangle bound `(||L_D^-1 c|| + r ||L_D^-1 B||_2)^2`
/// is used (sound, proved with rounding-error bounds by [`prove_ball_triangle`]); if it
/// fails, the sphere is sampled and the result is only empirical.
fn increment_containment(
    fam: &str,
    d: &Mat,
    sc: &Scaled,
    st: &CertifySettings,
) -> (Check, Containment) {
    let name = format!("{fam}.increment.contains");
    let n = sc.n;
    let ld = match chol(d) {
        Some(l) => l,
        None => {
            return (
                Check::certified(
                    name,
                    false,
                    psd_margin(d),
                    "increment_shape D is not positive definite".into(),
                ),
                Containment::Violated,
            )
        }
    };
    let inv = |v: &Mat| {
        solve_lower(&ld, v).unwrap_or_else(|| Mat::from_element(v.nrows(), v.ncols(), f64::NAN))
    };
    let x_vertices = box_vertices(&sc.xbar);
    let mut gmax = f64::NEG_INFINITY;
    // A ball in one dimension is the interval [-r, r]: enumerate it exactly like a box.
    let input = match &sc.input {
        InputSet::Ball { u_radius } if sc.m == 1 => InputSet::Box {
            u_max: vec![*u_radius],
        },
        other => other.clone(),
    };
    match &input {
        InputSet::Box { u_max } => {
            let u_vertices = box_vertices(u_max);
            let maps: Vec<(Mat, Mat)> = (0..sc.a.len())
                .map(|j| (&sc.a[j] - Mat::identity(n, n), sc.b[j].clone()))
                .collect();
            let gmax = max_zonotope_gauge_sq(&ld, &maps, &sc.xbar, u_max);
            let m = 1.0 - gmax;
            // rigorous: D - v v' > 0 at every vertex v, with the formation errors
            // (scaled D: two roundings and the symmetrisation; A_hat two, B_hat one)
            let proved = m > 0.0 && {
                prove_zonotopes_in_ellipsoid(
                    &Bounded::rounded(d.clone(), 3),
                    &bounded_increment_maps(sc),
                    &sc.xbar,
                    u_max,
                )
            };
            let c = Check::proved(name, proved, m, st.tol, format!("E(D) contains (A_j - I) X_op + B_j U for all j: every vertex of X_op x U enumerated ({} x {}); {}; margin = 1 - max gauge^2", x_vertices.len(), u_vertices.len(), if proved { "proved as D - v v' > 0 at every vertex v with a rounding-error bound" } else { "NOT proved with a rounding-error bound (holds within the tolerance at most)" }));
            let status = match c.status {
                ClaimStatus::Certified => Containment::Proved,
                ClaimStatus::Violated => Containment::Violated,
                _ => Containment::Unproved,
            };
            (c, status)
        }
        InputSet::Ball { u_radius } => {
            let mut bound = f64::NEG_INFINITY;
            for j in 0..sc.a.len() {
                let am = inv(&(&sc.a[j] - Mat::identity(n, n)));
                let bn = u_radius * spec_norm_sq(&inv(&sc.b[j])).sqrt();
                for x in &x_vertices {
                    let c = (&am * x).norm();
                    bound = bound.max((c + bn).powi(2));
                }
            }
            // rigorous: each norm of the triangle bound proved as a positive definite matrix
            // and the sum bounded (`prove_ball_triangle`); marginal when only the float bound
            // holds within the tolerance
            let proved = 1.0 - bound > 0.0 && {
                prove_ball_triangle(
                    &Bounded::rounded(d.clone(), 3),
                    &ld,
                    &bounded_increment_maps(sc),
                    &sc.xbar,
                    *u_radius,
                )
            };
            if proved || 1.0 - bound >= -st.tol {
                let c = Check::proved(name, proved, 1.0 - bound, st.tol, format!("E(D) contains (A_j - I) X_op + B_j U for all j (ball U: sound triangle bound (||L_D^-1 c|| + r ||L_D^-1 B||_2)^2 over every vertex c of (A_j - I) X_op); {}", if proved { "proved with a rounding-error bound (each norm as a positive definite matrix, the sum by gamma_k)" } else { "NOT proved with a rounding-error bound (holds within the tolerance at most)" }));
                let status = if proved {
                    Containment::Proved
                } else {
                    Containment::Unproved
                };
                return (c, status);
            }
            let mut rng = StdRng::seed_from_u64(st.seed);
            for j in 0..sc.a.len() {
                let am = inv(&(&sc.a[j] - Mat::identity(n, n)));
                let bm = inv(&sc.b[j]);
                for x in &x_vertices {
                    let c = &am * x;
                    for _ in 0..st.boundary_samples.max(1) {
                        let u = super::sampling::unit_sphere(&mut rng, sc.m) * *u_radius;
                        gmax = gmax.max((&c + &bm * u).norm_squared());
                    }
                }
            }
            let m = 1.0 - gmax;
            let ok = m >= -st.tol;
            (
                Check::empirical(name, ok, m, format!("ball U: triangle bound fails ({bound:.4}), sampled the sphere ({} points per X_op vertex and vertex): containment only measured", st.boundary_samples)),
                if ok { Containment::Unproved } else { Containment::Violated },
            )
        }
    }
}

/// `max ||L_D^-1 (M_j x + N_j u)||^2` over every vertex `x` of the box `|x_k| <= xbar_k`,
/// every vertex `u` of the box `|u_k| <= u_box_k` and every pair `(M_j, N_j)`: the largest
/// squared gauge in `E(D)`, `D = L_D L_D'`, of the zonotopes `M_j X_op + N_j U_box` (a
/// convex function attains its maximum over a polytope at a vertex). `NaN` if a solve
/// fails.
pub(super) fn max_zonotope_gauge_sq(
    ld: &Mat,
    maps: &[(Mat, Mat)],
    xbar: &[f64],
    u_box: &[f64],
) -> f64 {
    let inv = |v: &Mat| {
        solve_lower(ld, v).unwrap_or_else(|| Mat::from_element(v.nrows(), v.ncols(), f64::NAN))
    };
    let x_vertices = box_vertices(xbar);
    let u_vertices = box_vertices(u_box);
    let mut gmax = f64::NEG_INFINITY;
    for (mj, nj) in maps {
        let am = inv(mj);
        let bm = inv(nj);
        let cx: Vec<Mat> = x_vertices.iter().map(|x| &am * x).collect();
        let cu: Vec<Mat> = u_vertices.iter().map(|u| &bm * u).collect();
        for a in &cx {
            for b in &cu {
                let g = (a + b).norm_squared();
                if g.is_nan() {
                    return f64::NAN;
                }
                gmax = gmax.max(g);
            }
        }
    }
    gmax
}

/// The `2^n` vertices of the box `|x_k| <= b_k`, as column vectors.
pub(super) fn box_vertices(b: &[f64]) -> Vec<Mat> {
    let n = b.len();
    (0..1usize << n)
        .map(|mask| Mat::from_fn(n, 1, |k, _| if mask >> k & 1 == 1 { b[k] } else { -b[k] }))
        .collect()
}
