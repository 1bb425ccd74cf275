//! IOD terminal law (paper (14)-(15); docs/theory.md §2, "Terminal laws"). As printed, (14) forces a
//! singular `P`; the classical delay-independent Razumikhin/Halanay condition
//! `[lam(1-al) Q, 0, Q A_j'; 0, lam al Q, Y'B_j'; A_j Q, B_j Y, Q] >= 0` is used where it
//! is feasible. It implies that every `A_j` is Schur, so it is skipped (with the reason
//! recorded) when some `A_j` has spectral radius `>= 1`; the pipeline then uses the DD
//! synthesis at `h = mati - 1`.
use super::lmi::{input_rows, xop_rows};
use super::logdet::add_logdet;
use super::scaling::Scaled;
use super::sdp::{MatExpr, Problem};
use crate::artifact::SolveRecord;
use crate::matrix::Mat;
use crate::model::{InputSet, SolverTolerances};

/// A feasible Razumikhin design (scaled coordinates).
#[derive(Clone, Debug)]
pub struct RazSolution {
    pub lambda: f64,
    pub alpha: f64,
    pub q: Mat,
    pub y: Mat,
    pub margin: f64,
}

/// Largest spectral radius over the vertices and the vertex attaining it.
pub fn max_spectral_radius(sc: &Scaled) -> (f64, usize) {
    sc.a.iter()
        .enumerate()
        .map(|(j, a)| (super::linalg::spectral_radius(a), j))
        .fold((0.0, 0), |acc, x| if x.0 > acc.0 { x } else { acc })
}

/// Try the Razumikhin/Halanay grid; `Err(reason)` when skipped or infeasible.
pub fn razumikhin(
    sc: &Scaled,
    input: &InputSet,
    delta: f64,
    tol: &SolverTolerances,
    solves: &mut Vec<SolveRecord>,
) -> Result<RazSolution, String> {
    let (rho, j) = max_spectral_radius(sc);
    if rho >= 1.0 - 1e-9 {
        return Err(format!(
            "skipped: vertex {j} has spectral radius {rho:.6} >= 1 (e.g. integrators), and the \
             classical delay-independent condition implies every A_j is Schur"
        ));
    }
    let (n, m) = (sc.n(), sc.m());
    let mut best: Option<(f64, RazSolution)> = None;
    for &lam in &[0.9, 0.99, 0.999] {
        for &al in &[0.2, 0.5, 0.8] {
            let mut p = Problem::new();
            let q = p.sym_var(n);
            let y = p.full_var(m, n);
            for jj in 0..sc.l() {
                let aq = q.lmul(&sc.a[jj]);
                let by = y.lmul(&sc.b[jj]);
                let (aqt, byt) = (aq.transpose(), by.transpose());
                let q1 = q.scale(lam * (1.0 - al));
                let q2 = q.scale(lam * al);
                let blk = MatExpr::blocks(&[
                    vec![Some(&q1), None, Some(&aqt)],
                    vec![None, Some(&q2), Some(&byt)],
                    vec![Some(&aq), Some(&by), Some(&q)],
                ]);
                let k = blk.rows;
                p.psd(
                    &blk.sub(&MatExpr::identity(k, delta)),
                    format!("iod.razumikhin.vertex{jj}"),
                );
            }
            input_rows(&mut p, input, &y, &q, "iod.razumikhin", 1.0 - 1e-6);
            xop_rows(&mut p, &q, &sc.xbar, "iod.razumikhin");
            let obj = add_logdet(&mut p, &q, "iod.razumikhin");
            p.maximize(&obj);
            let s = p.solve(tol);
            solves.push(s.record(format!("iod razumikhin lam={lam} al={al}")));
            if s.status.is_ok() {
                let val = -s.objective;
                let margin = p
                    .psd_margins(&s.x)
                    .iter()
                    .filter(|(l, _)| !l.ends_with("logdet"))
                    .map(|x| x.1)
                    .fold(f64::INFINITY, f64::min);
                let qv = s.mat(&q);
                let sol = RazSolution {
                    lambda: lam,
                    alpha: al,
                    q: (&qv + qv.transpose()) * 0.5,
                    y: s.mat(&y),
                    margin,
                };
                if !matches!(best.as_ref(), Some(b) if b.0 >= val) {
                    best = Some((val, sol));
                }
            }
        }
    }
    best.map(|b| b.1)
        .ok_or_else(|| "infeasible on the whole (lambda, alpha) grid".to_string())
}
