//! The stabilising solution of the discrete algebraic Riccati equation (DARE) of a nominal
//! model: the terminal cost `Pf` of the MPC-NDC baseline (docs/theory.md §9, "MPC-NDC
//! baseline") and the performance gain inside `T_0` (docs/theory.md §8, "Delay
//! compensation", paragraph "The performance gain in T_0"),
//!
//! `P = Q + A'PA - A'PB (R + B'PB)^{-1} B'PA`,
//!
//! computed by the structured doubling algorithm (SDA, quadratic convergence) and checked
//! by its residual; [`dare_iterate`] is the plain Riccati recursion, kept as an
//! independent cross-check. Solver-free: it runs in the design, in the baseline and in
//! `verify`.
use nalgebra::DMatrix;

/// Why a DARE has no solution here.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DareError {
    /// Inconsistent sizes, or `R` not positive definite.
    #[error("dimension mismatch: {0}")]
    Dimension(String),
    /// No converged stabilising solution.
    #[error("DARE: {0}")]
    NoSolution(String),
}

/// A solved DARE.
#[derive(Clone, Debug, PartialEq)]
pub struct Dare {
    /// Stabilising solution `P`.
    pub p: DMatrix<f64>,
    /// LQ gain `K = (R + B'PB)^{-1} B'PA` (the law is `u = -K x`).
    pub k: DMatrix<f64>,
    /// Iterations used.
    pub iterations: usize,
    /// Relative residual `||P - Ric(P)||_F / ||P||_F`.
    pub residual: f64,
}

fn ric(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> Option<(DMatrix<f64>, DMatrix<f64>)> {
    let bp = b.transpose() * p;
    let s = r + &bp * b;
    let k = s.cholesky()?.solve(&(&bp * a));
    let next = q + a.transpose() * p * a - a.transpose() * p * b * &k;
    Some((symm(next), k))
}

fn symm(m: DMatrix<f64>) -> DMatrix<f64> {
    let t = m.transpose();
    (m + t) * 0.5
}

fn check(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<(), DareError> {
    let n = a.nrows();
    let m = b.ncols();
    if a.shape() != (n, n) || b.nrows() != n || q.shape() != (n, n) || r.shape() != (m, m) {
        return Err(DareError::Dimension("DARE: inconsistent A, B, Q, R".into()));
    }
    if r.clone().cholesky().is_none() {
        return Err(DareError::Dimension(
            "DARE: R must be positive definite".into(),
        ));
    }
    Ok(())
}

fn finish(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: DMatrix<f64>,
    iterations: usize,
) -> Result<Dare, DareError> {
    let (next, k) = ric(a, b, q, r, &p).ok_or(DareError::NoSolution(
        "R + B'PB not positive definite".into(),
    ))?;
    let residual = (&next - &p).norm() / p.norm().max(1e-300);
    if !residual.is_finite() || residual > 1e-8 {
        return Err(DareError::NoSolution(format!(
            "no converged stabilising solution (relative residual {residual:.3e} after {iterations} iterations); is (A, B) stabilisable?"
        )));
    }
    Ok(Dare {
        p,
        k,
        iterations,
        residual,
    })
}

/// DARE by the structured doubling algorithm (Chu, Fan, Lin 2005):
/// `A_{k+1} = A_k W^{-1} A_k`, `G_{k+1} = G_k + A_k W^{-1} G_k A_k'`,
/// `H_{k+1} = H_k + A_k' H_k W^{-1} A_k`, `W = I + G_k H_k`, from `A_0 = A`,
/// `G_0 = B R^{-1} B'`, `H_0 = Q`; `H_k -> P`.
pub fn dare(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<Dare, DareError> {
    check(a, b, q, r)?;
    let n = a.nrows();
    let rinv_bt = r.clone().cholesky().expect("checked").solve(&b.transpose());
    let mut ak = a.clone();
    let mut gk = symm(b * rinv_bt);
    let mut hk = q.clone();
    let eye = DMatrix::<f64>::identity(n, n);
    for it in 1..=200 {
        let w = &eye + &gk * &hk;
        let lu = w.lu();
        let winv_a = lu
            .solve(&ak)
            .ok_or(DareError::NoSolution("singular I + G H".into()))?;
        let winv_g = lu
            .solve(&gk)
            .ok_or(DareError::NoSolution("singular I + G H".into()))?;
        let h_next = symm(&hk + ak.transpose() * &hk * &winv_a);
        let g_next = symm(&gk + &ak * winv_g * ak.transpose());
        let a_next = &ak * winv_a;
        let change = (&h_next - &hk).norm() / h_next.norm().max(1e-300);
        hk = h_next;
        gk = g_next;
        ak = a_next;
        if !change.is_finite() {
            break;
        }
        if change < 1e-15 || ak.norm() < 1e-300 {
            return finish(a, b, q, r, hk, it);
        }
    }
    finish(a, b, q, r, hk, 200)
}

/// DARE by iterating the Riccati recursion `P <- Ric(P)` from `P = Q` until the relative
/// change is below `tol` (at most `max_iter` iterations). Linear convergence; used to
/// cross-check [`dare`].
pub fn dare_iterate(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    tol: f64,
    max_iter: usize,
) -> Result<Dare, DareError> {
    check(a, b, q, r)?;
    let mut p = q.clone();
    for it in 1..=max_iter {
        let (next, _) = ric(a, b, q, r, &p).ok_or(DareError::NoSolution(
            "R + B'PB not positive definite".into(),
        ))?;
        let change = (&next - &p).norm() / next.norm().max(1e-300);
        p = next;
        if change < tol {
            return finish(a, b, q, r, p, it);
        }
    }
    finish(a, b, q, r, p, max_iter)
}

/// The performance gain of `[design.performance]` (docs/theory.md §8, "Delay
/// compensation", paragraph "The performance gain in T_0"): `K_p = -K` of the LQ problem
/// of the vertex-mean model with `Q = T_c diag(qc)`, `R = T_c diag(rc)` (the weights read
/// as rates, as `[design.cost]`). The design and `verify` both call it.
pub fn performance_gain(
    vertices: &[crate::model::Vertex],
    sampling_time: f64,
    w: &crate::model::CostWeights,
) -> Result<crate::artifact::PerformanceRecord, DareError> {
    let (a, b) = crate::certify::prediction::vertex_mean(vertices)
        .ok_or_else(|| DareError::Dimension("the model has no vertices".into()))?;
    let (n, m) = (a.nrows(), b.ncols());
    if w.qc.len() != n || w.rc.len() != m {
        return Err(DareError::Dimension(format!(
            "performance weights: {} qc for {n} states, {} rc for {m} inputs",
            w.qc.len(),
            w.rc.len()
        )));
    }
    let q = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(w.qc.clone())) * sampling_time;
    let r = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(w.rc.clone())) * sampling_time;
    let d = dare(&a, &b, &q, &r)?;
    Ok(crate::artifact::PerformanceRecord {
        qc: w.qc.clone(),
        rc: w.rc.clone(),
        gain: -d.k,
        riccati_residual: d.residual,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Scalar DARE `b^2 p^2 + (r(1 - a^2) - q b^2) p - q r = 0`, positive root.
    fn scalar_closed_form(a: f64, b: f64, q: f64, r: f64) -> f64 {
        let c1 = r * (1.0 - a * a) - q * b * b;
        (-c1 + (c1 * c1 + 4.0 * b * b * q * r).sqrt()) / (2.0 * b * b)
    }

    #[test]
    fn scalar_dare_matches_closed_form() {
        for &(a, b, q, r) in &[
            (0.5, 1.0, 1.0, 1.0),
            (1.0, 0.01, 1.0, 1.0),
            (1.3, 0.2, 2.0, 0.5),
            (-2.0, 1.0, 1.0, 3.0),
        ] {
            let m = |v: f64| DMatrix::from_element(1, 1, v);
            let d = dare(&m(a), &m(b), &m(q), &m(r)).unwrap();
            let exact = scalar_closed_form(a, b, q, r);
            assert!(
                (d.p[(0, 0)] - exact).abs() < 1e-9 * exact,
                "{a} {b}: {} vs {exact}",
                d.p[(0, 0)]
            );
            // The closed loop a - b k is stable.
            assert!((a - b * d.k[(0, 0)]).abs() < 1.0);
        }
    }

    #[test]
    fn doubling_matches_riccati_iteration_on_double_integrator() {
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.01, 0.0, 1.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.00005, 0.01]);
        let q = DMatrix::identity(2, 2);
        let r = DMatrix::identity(1, 1);
        let d1 = dare(&a, &b, &q, &r).unwrap();
        let d2 = dare_iterate(&a, &b, &q, &r, 1e-14, 2_000_000).unwrap();
        let rel = (&d1.p - &d2.p).norm() / d1.p.norm();
        assert!(rel < 1e-7, "rel {rel}");
        assert!(d1.iterations < 60, "SDA took {}", d1.iterations);
        // Closed loop is Schur.
        let acl = &a - &b * &d1.k;
        let rho = acl
            .complex_eigenvalues()
            .iter()
            .map(|z| z.norm())
            .fold(0.0, f64::max);
        assert!(rho < 1.0, "rho {rho}");
    }

    #[test]
    fn unstabilisable_pair_is_an_error() {
        // Unstable mode not reachable from B.
        let a = DMatrix::from_row_slice(2, 2, &[2.0, 0.0, 0.0, 0.5]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let e = dare(&a, &b, &DMatrix::identity(2, 2), &DMatrix::identity(1, 1));
        assert!(e.is_err(), "{e:?}");
        assert!(dare(
            &a,
            &b,
            &DMatrix::identity(2, 2),
            &DMatrix::from_element(1, 1, -1.0)
        )
        .is_err());
    }
}
