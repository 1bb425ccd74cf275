//! The terminal window check (docs/theory.md §11, "The terminal window check"): the
//! descriptor LK functional of a DD terminal written as one quadratic form `V = z'Mz` on
//! the window `z(t) = [x(t); x(t-1); ...; x(t-h)]`, and re-checked exactly on the window
//! closed loop, without a solver.
//!
//! For vertex `j` and delay `tau in 0..=h`, `z(t+1) = A_{j,tau}(K) z(t)`: the top block
//! row is `A_j E_0 + B_j K E_tau`, the rows below shift the window. Two properties are
//! evaluated on the level set `{z : z'Mz <= 1}` (an arbitrary history, not only a
//! constant one):
//!
//! - **decrease**: `rho_{j,tau} = max z'A'MAz / z'Mz = ||L' A_{j,tau} L^-T||^2` with
//!   `M = L L'`; `rho <= 1` for every vertex and delay keeps `V` non-increasing along
//!   every time-varying vertex and delay sequence (the map `A -> A'MA` is matrix-convex,
//!   so vertex checks cover the polytope for each fixed delay);
//! - **window input rows**: `g_tau^2 = max_{z'Mz <= 1} gauge^2(K x(t - tau))`, from
//!   `K (M^-1)_{tau,tau} K'` (box: largest diagonal entry over `ubar_l^2`, ball: largest
//!   eigenvalue over `r^2`).
//!
//! The certified *window delay margin* `h_w` is the largest `t <= h` with `rho_tau <= 1`
//! and `g_tau <= 1` for every `tau <= t`: from any window in `{V <= 1}` and any delay
//! sequence in `[0, h_w]`, the window stays in `{V <= 1}` and every input lies in U.
use super::coords::Scaled;
use super::eig::{chol, image_gauge_sq, inv_from_chol};
use super::report::Check;
use crate::matrix::Mat;

/// `E_k`: the `n x n(h+1)` selector of block `k` (`x(t - k)`) of the window.
pub fn selector(n: usize, h: usize, k: usize) -> Mat {
    let mut e = Mat::zeros(n, n * (h + 1));
    e.view_mut((0, k * n), (n, n)).fill_with_identity();
    e
}

/// The descriptor LK functional `V = x'Px + sum_{m=1..h} x(t-m)'S x(t-m)
/// + h sum_{m=1..h} (h - m + 1) y(t-m)'R y(t-m)`, `y(t-m) = x(t-m+1) - x(t-m)`, as the
/// window matrix `M` (`V = z'Mz`, size `n(h+1)`).
pub fn lk_window_matrix(p: &Mat, s: &Mat, r: &Mat, h: usize) -> Mat {
    let n = p.nrows();
    let e0 = selector(n, h, 0);
    let mut m = e0.transpose() * p * &e0;
    for k in 1..=h {
        let ek = selector(n, h, k);
        let d = selector(n, h, k - 1) - &ek;
        m += ek.transpose() * s * &ek;
        m += d.transpose() * r * &d * ((h * (h - k + 1)) as f64);
    }
    (&m + m.transpose()) * 0.5
}

/// The window closed-loop map `A_{j,tau}(K)` of `x(t+1) = A x(t) + B K x(t - tau)`.
pub fn window_map(a: &Mat, b: &Mat, k: &Mat, h: usize, tau: usize) -> Mat {
    let n = a.nrows();
    let nn = n * (h + 1);
    let mut w = Mat::zeros(nn, nn);
    w.view_mut((0, 0), (n, n)).copy_from(a);
    let bk = b * k;
    let mut top = w.view_mut((0, tau * n), (n, n));
    top += &bk;
    for blk in 1..=h {
        w.view_mut((blk * n, (blk - 1) * n), (n, n))
            .fill_with_identity();
    }
    w
}

/// Exact window quantities of one terminal law, per delay `tau = 0..=h`.
#[derive(Clone, Debug, PartialEq)]
pub struct WindowAnalysis {
    pub h: usize,
    /// `max_j rho_{j,tau}` (the one-step growth factor of `V`; `<= 1`: decrease).
    pub decrease: Vec<f64>,
    /// `g_tau = max over {V <= 1} of the input gauge of K x(t - tau)` (`<= 1`: in U).
    pub input_gauge: Vec<f64>,
    /// Largest `t` with decrease and input rows holding (within `tol`) for every
    /// `tau <= t`; `None` when even `tau = 0` fails.
    pub delay_margin: Option<usize>,
}

/// Evaluate `M` on the window closed loop of the vertices `(a, b)` (scaled coordinates
/// of `sc`) with the gain `k`. `None` when `M` is not positive definite.
pub fn analyse(
    m: &Mat,
    a: &[Mat],
    b: &[Mat],
    k: &Mat,
    sc: &Scaled,
    h: usize,
    tol: f64,
) -> Option<WindowAnalysis> {
    let n = sc.n;
    if m.nrows() != n * (h + 1) || m.ncols() != m.nrows() {
        return None;
    }
    let l = chol(m)?;
    let mi = inv_from_chol(&l)?;
    let mut decrease = Vec::with_capacity(h + 1);
    let mut input_gauge = Vec::with_capacity(h + 1);
    for tau in 0..=h {
        let mut worst = f64::NEG_INFINITY;
        for (aj, bj) in a.iter().zip(b) {
            let g = image_gauge_sq(&l, &window_map(aj, bj, k, h, tau), &l).unwrap_or(f64::NAN);
            worst = if g.is_nan() { f64::NAN } else { worst.max(g) };
        }
        decrease.push(worst);
        let wt = mi.view((tau * n, tau * n), (n, n)).into_owned();
        input_gauge.push(sc.input_gauge_sq(&(k * wt * k.transpose())).max(0.0).sqrt());
    }
    let mut delay_margin = None;
    for tau in 0..=h {
        if decrease[tau] <= 1.0 + tol && input_gauge[tau] * input_gauge[tau] <= 1.0 + tol {
            delay_margin = Some(tau);
        } else {
            break;
        }
    }
    Some(WindowAnalysis {
        h,
        decrease,
        input_gauge,
        delay_margin,
    })
}

fn list(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:.4}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The window claims of one terminal (`pre` = `dd.terminal` / `iod.terminal`).
///
/// - `{pre}.window.decrease` (certified or violated): `V` non-increasing on every window
///   map, for every delay `<= h`; entry condition: any window with `V <= 1`.
/// - `{pre}.window.input` (certified statement about `h_w`): inputs in U for delays
///   `<= h_w`, from any window with `V <= 1`; violated only if `h_w` does not exist.
pub fn window_checks(pre: &str, w: Option<&WindowAnalysis>, tol: f64) -> Vec<Check> {
    let Some(w) = w else {
        return vec![Check::certified(
            format!("{pre}.window"),
            false,
            -1.0,
            "window LK matrix is not positive definite or has the wrong size".into(),
        )];
    };
    let h = w.h;
    let rho = w.decrease.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let dm = 1.0 - rho;
    let mut out = vec![Check::certified(
        format!("{pre}.window.decrease"),
        dm >= -tol,
        dm,
        format!(
            "entry: any window z = [x(t); ...; x(t-{h})] with V = z'Mz <= 1 (arbitrary history). \
             V(z(t+1)) <= rho V(z(t)) on every window map A_(j,tau)(K), every vertex j, tau = 0..{h}; \
             max_j rho per tau: [{}]; margin = 1 - max rho",
            list(&w.decrease)
        ),
    )];
    let gauges = list(&w.input_gauge);
    match w.delay_margin {
        Some(hw) => {
            let g = w.input_gauge[..=hw]
                .iter()
                .fold(0.0f64, |a, v| a.max(*v * *v));
            let beyond = if hw < h {
                format!(
                    "; NOT certified for tau = {}..{h}: a window in {{V <= 1}} handed over with a non-constant history can put K x(t - tau) outside U",
                    hw + 1
                )
            } else {
                String::new()
            };
            out.push(Check::certified(
                format!("{pre}.window.input"),
                true,
                1.0 - g,
                format!(
                    "window delay margin h_w = {hw} of h = {h}: entry: any window with V <= 1; for every delay sequence in [0, {hw}] the window stays in {{V <= 1}} and u = K x(t - tau) lies in U (window input rows sup over {{V <= 1}} of gauge(K x(t - tau)) <= 1 for tau <= {hw}); gauges for tau = 0..{h}: [{gauges}]{beyond}; margin = 1 - max gauge^2 over tau <= h_w"
                ),
            ));
        }
        None => out.push(Check::certified(
            format!("{pre}.window.input"),
            false,
            1.0 - w.input_gauge[0] * w.input_gauge[0],
            format!("window input row fails at tau = 0 (or decrease fails at tau = 0): gauges [{gauges}]"),
        )),
    }
    out
}

/// The window analysis of family `id`'s terminal from the matrices stored in the
/// artifact (`terminal.lk_p`, `lk_s`, `lk_r`, `gain`, the model's vertices), in original
/// coordinates; `None` for a terminal without LK matrices (Razumikhin) or unusable data.
pub fn analyse_artifact(
    art: &crate::artifact::DesignArtifact,
    id: crate::artifact::FamilyId,
    tol: f64,
) -> Option<WindowAnalysis> {
    let f = art.family(id);
    let t = &f.terminal;
    let (p, s, r) = (t.lk_p.as_ref()?, t.lk_s.as_ref()?, t.lk_r.as_ref()?);
    let (mut sc, _) = Scaled::new(art);
    sc.s = vec![1.0; sc.n];
    let h = t.delay as usize;
    let a: Vec<Mat> = art.model.vertices.iter().map(|v| v.phi.clone()).collect();
    let b: Vec<Mat> = art.model.vertices.iter().map(|v| v.g.clone()).collect();
    analyse(&lk_window_matrix(p, s, r, h), &a, &b, &f.gain, &sc, h, tol)
}

/// Solver-free check of one step `{V_i <= 1} -> {V_{i-1} <= 1}` of an LK window
/// sequence (docs/theory.md §12, "LK window sequences"): returns
/// `(max gauge^2 of A_{j,tau}(K_i) {V_i <= 1} in {V_{i-1} <= 1}, max input gauge^2 over
/// tau, max X_op gauge^2 of every window sample, nesting margin psd_margin(M_{i-1} - M_i))`.
/// The step `{V_i <= 1} -> {V_{i-1} <= 1}` is certified when the first three are `<= 1`;
/// nesting (`>= 0`) is needed only by the lookup, not by the countdown. `None` for a
/// matrix that is not positive definite.
pub fn lk_step_gauges(
    m_prev: &Mat,
    m_i: &Mat,
    k_i: &Mat,
    a: &[Mat],
    b: &[Mat],
    sc: &Scaled,
    h: usize,
) -> Option<(f64, f64, f64, f64)> {
    let n = sc.n;
    let lp = chol(m_prev)?;
    let li = chol(m_i)?;
    let mi = inv_from_chol(&li)?;
    let mut dec = f64::NEG_INFINITY;
    let mut inp = f64::NEG_INFINITY;
    for tau in 0..=h {
        for (aj, bj) in a.iter().zip(b) {
            dec = dec.max(image_gauge_sq(&lp, &window_map(aj, bj, k_i, h, tau), &li)?);
        }
        let wt = mi.view((tau * n, tau * n), (n, n)).into_owned();
        inp = inp.max(sc.input_gauge_sq(&(k_i * wt * k_i.transpose())));
    }
    let xop = (0..n * (h + 1))
        .map(|r| mi[(r, r)] / (sc.xbar[r % n] * sc.xbar[r % n]))
        .fold(f64::NEG_INFINITY, f64::max);
    let nest = super::eig::psd_margin(&(m_prev - m_i));
    Some((dec, inp, xop, nest))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Scalar plant, `h = 1`: `V = p x0^2 + s x1^2 + r (x0 - x1)^2`, so
    /// `M = [p + r, -r; -r, s + r]` and `sup |k x1| over {V <= 1} = |k| sqrt((p + r) / det M)`.
    #[test]
    fn scalar_window_matches_closed_form() {
        let (p, s, r, k, a, b) = (2.0, 0.5, 0.25, -0.8, 1.0, 0.5);
        let m1 = |v: f64| Mat::from_element(1, 1, v);
        let m = lk_window_matrix(&m1(p), &m1(s), &m1(r), 1);
        let want = Mat::from_row_slice(2, 2, &[p + r, -r, -r, s + r]);
        assert!((&m - &want).norm() < 1e-15);
        let w1 = window_map(&m1(a), &m1(b), &m1(k), 1, 1);
        assert_eq!(w1, Mat::from_row_slice(2, 2, &[a, b * k, 1.0, 0.0]));
        let w0 = window_map(&m1(a), &m1(b), &m1(k), 1, 0);
        assert_eq!(w0, Mat::from_row_slice(2, 2, &[a + b * k, 0.0, 1.0, 0.0]));
        let mut art = crate::certify::analytic::analytic_design(3);
        art.model.input = crate::model::InputSet::Ball { u_radius: 0.5 };
        art.model.state_scaling.clear();
        let (mut sc, _) = Scaled::new(&art);
        sc.n = 1;
        let an = analyse(&m, &[m1(a)], &[m1(b)], &m1(k), &sc, 1, 1e-12).unwrap();
        let det = (p + r) * (s + r) - r * r;
        let g1 = k.abs() * ((p + r) / det).sqrt() / 0.5;
        let g0 = k.abs() * ((s + r) / det).sqrt() / 0.5;
        assert!((an.input_gauge[1] - g1).abs() < 1e-12, "{an:?} {g1}");
        assert!((an.input_gauge[0] - g0).abs() < 1e-12);
        // rho = largest generalized eigenvalue of (A'MA, M), from the 2x2 characteristic
        // polynomial det(A'MA - l M) = 0.
        for (tau, w) in [(0, &w0), (1, &w1)] {
            let n_ = w.transpose() * &m * w;
            let (a2, b2, c2) = (
                m.determinant(),
                -(n_[(0, 0)] * m[(1, 1)] + n_[(1, 1)] * m[(0, 0)] - 2.0 * n_[(0, 1)] * m[(0, 1)]),
                n_.determinant(),
            );
            let lmax = (-b2 + (b2 * b2 - 4.0 * a2 * c2).sqrt()) / (2.0 * a2);
            assert!(
                (an.decrease[tau] - lmax).abs() < 1e-10,
                "tau {tau}: {} vs {lmax}",
                an.decrease[tau]
            );
        }
        let expect_margin = if an.decrease[0] <= 1.0 && g0 <= 1.0 {
            if an.decrease[1] <= 1.0 && g1 <= 1.0 {
                Some(1)
            } else {
                Some(0)
            }
        } else {
            None
        };
        assert_eq!(an.delay_margin, expect_margin);
    }
}
