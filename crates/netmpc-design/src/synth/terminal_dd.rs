//! DD terminal law: the discrete descriptor Lyapunov–Krasovskii synthesis of paper
//! (10)-(11) made solvable (docs/theory.md §2, "Terminal laws"; Fridman 2014), in scaled coordinates.
//!
//! Variables `Q` (full), `Pb, Sb, Rb` (symmetric), `S12b` (full), `Y` (m x n), `sigma`,
//! with `P3 = eps P2`, `Q = P2^-1`, `Y = K Q`. Per vertex `j`, with `Aj = A_j - I`, the
//! 4n x 4n matrix `M_j` of docs/theory.md §2, "Terminal laws" plus the guaranteed-cost rows
//! `[M_j, C'; C, -I] <= -delta I`, `C = [Qc^(1/2) Q, 0, 0, 0; 0, 0, 0, Rc^(1/2) Y]`
//! (one LMI of size `4n + n + m`); `[Rb S12b; S12b' Rb] >= 0`; `Pb, Sb, Rb >= delta I`;
//! input rows `[ubar_k^2, y_k; y_k', Pb] >= 0`; the volume proxy
//! `Pb + sigma I <= Q + Q'`, `sigma <= 1e3`, maximised; and containment of the LK level
//! set of a constant history, `E(P + h S) = {x : x' Q^-T (Pb + h Sb) Q^-1 x <= 1}`, in an
//! outer ellipsoid `E(W_out^-1)` via `[W_out, Q; Q', Pb + h Sb] >= 0` (X_op uses its
//! diagonal form, one row per coordinate; condition (21) uses `W_out = W_N^IOD`).
use super::lmi::input_rows;
use super::scaling::Scaled;
use super::sdp::{Affine, MatExpr, Problem, SolveStatus};
use crate::artifact::SolveRecord;
use crate::matrix::Mat;
use crate::model::{CostWeights, InputSet, SolverTolerances};

/// One DD synthesis problem.
#[derive(Clone, Debug)]
pub struct DdSpec<'a> {
    pub sc: &'a Scaled,
    pub input: &'a InputSet,
    pub cost: &'a CostWeights,
    /// Sampling time `T_c` (s), scales the cost weights.
    pub tc: f64,
    pub h: u32,
    pub eps: f64,
    /// Strictness `delta` of the `< 0` LMIs (scaled problem).
    pub delta: f64,
    /// Extra containments `E(P + h S)` inside `E(W_out^-1)` (scaled `W_out`), e.g.
    /// `W_N^IOD` for (21) and `A_j^-1 W_N^IOD A_j^-T` so that `A_j T_0^DD ⊆ T_N^IOD` (22).
    pub contain_in: &'a [Mat],
    /// `E(P + h S)` is kept inside `xop_fraction * X_op` (< 1 leaves room for the
    /// zero-input images `A_j T_0` of condition (22) inside X_op).
    pub xop_fraction: f64,
    pub tol: &'a SolverTolerances,
    pub label: &'a str,
}

/// Raw and recovered solution (scaled coordinates).
#[derive(Clone, Debug)]
pub struct DdSolution {
    pub h: u32,
    pub eps: f64,
    pub q: Mat,
    pub pb: Mat,
    pub sb: Mat,
    pub rb: Mat,
    pub s12b: Mat,
    pub y: Mat,
    pub sigma: f64,
    /// `K_hat = Y Q^-1`.
    pub k: Mat,
    /// `P_hat = Q^-T Pb Q^-1`, likewise `S_hat`, `R_hat`.
    pub p: Mat,
    pub s: Mat,
    pub r: Mat,
    /// Smallest eigenvalue over all LMIs at the returned point (with `delta` removed,
    /// i.e. the margin of the strict inequalities).
    pub margin: f64,
    pub record: SolveRecord,
}

/// The per-vertex LK matrix `[M_j, C'; C, -I]` (size `4n + n + m`) as an expression;
/// shared with tests that rebuild it with plain nalgebra.
#[allow(clippy::too_many_arguments)]
pub fn lk_block(
    aj: &Mat,
    bj: &Mat,
    h: u32,
    eps: f64,
    qc_half: &Mat,
    rc_half: &Mat,
    q: &MatExpr,
    pb: &MatExpr,
    sb: &MatExpr,
    rb: &MatExpr,
    s12b: &MatExpr,
    y: &MatExpr,
) -> MatExpr {
    let n = aj.nrows();
    let m = bj.ncols();
    let ajq = q.lmul(aj);
    let qt = q.transpose();
    let by = y.lmul(bj);
    let h2 = (h as f64) * (h as f64);
    let m11 = ajq.add(&ajq.transpose()).add(sb).sub(rb);
    let m12 = pb.sub(q).add(&ajq.transpose().scale(eps));
    let m13 = s12b.clone();
    let m14 = rb.sub(s12b).add(&by);
    let m22 = q.add(&qt).scale(-eps).add(pb).add(&rb.scale(h2));
    let m24 = by.scale(eps);
    let m33 = sb.add(rb).scale(-1.0);
    let m34 = rb.sub(&s12b.transpose());
    let m44 = rb.scale(-2.0).add(s12b).add(&s12b.transpose());
    let c1 = q.lmul(qc_half);
    let c4 = y.lmul(rc_half);
    let z = MatExpr::zeros(n, n);
    let neg_n = MatExpr::identity(n, -1.0);
    let neg_m = MatExpr::identity(m, -1.0);
    let (m12t, m13t, m14t, m24t, m34t) = (
        m12.transpose(),
        m13.transpose(),
        m14.transpose(),
        m24.transpose(),
        m34.transpose(),
    );
    let (c1t, c4t) = (c1.transpose(), c4.transpose());
    let zcn = MatExpr::zeros(n, m);
    let zmn = MatExpr::zeros(m, n);
    let znn = MatExpr::zeros(n, n);
    MatExpr::blocks(&[
        vec![
            Some(&m11),
            Some(&m12),
            Some(&m13),
            Some(&m14),
            Some(&c1t),
            Some(&zcn),
        ],
        vec![
            Some(&m12t),
            Some(&m22),
            Some(&z),
            Some(&m24),
            Some(&znn),
            Some(&zcn),
        ],
        vec![
            Some(&m13t),
            Some(&z),
            Some(&m33),
            Some(&m34),
            Some(&znn),
            Some(&zcn),
        ],
        vec![
            Some(&m14t),
            Some(&m24t),
            Some(&m34t),
            Some(&m44),
            Some(&znn),
            Some(&c4t),
        ],
        vec![
            Some(&c1),
            Some(&znn),
            Some(&znn),
            Some(&znn),
            Some(&neg_n),
            Some(&zcn),
        ],
        vec![
            Some(&zmn),
            Some(&zmn),
            Some(&zmn),
            Some(&c4),
            Some(&zmn),
            Some(&neg_m),
        ],
    ])
}

/// `Qc^(1/2)` and `Rc^(1/2)` in scaled coordinates: `x = S x_hat`, so the state weight
/// becomes `S Qc S` (diagonal), the input weight is unchanged. The weights are read as
/// continuous-time rates: the discrete decrease is `dV <= -T_c (x'Qc x + u'Rc u)`, so
/// that the summed cost approximates the integral at any sampling time (at `T_c = 0.01`
/// unit weights per sample would force a tiny set, and were numerically infeasible).
pub fn cost_halves(sc: &Scaled, cost: &CostWeights, tc: f64) -> (Mat, Mat) {
    let f = tc.max(0.0).sqrt();
    let n = sc.n();
    let m = sc.m();
    let qh = Mat::from_fn(n, n, |i, j| {
        if i == j {
            f * cost.qc.get(i).copied().unwrap_or(0.0).max(0.0).sqrt() * sc.s[i]
        } else {
            0.0
        }
    });
    let rh = Mat::from_fn(m, m, |i, j| {
        if i == j {
            f * cost.rc.get(i).copied().unwrap_or(0.0).max(0.0).sqrt()
        } else {
            0.0
        }
    });
    (qh, rh)
}

/// Marks the solve record of a DD solution that [`solve_dd`] rejected because an LMI of
/// its certificate fails the solver-free re-evaluation.
pub const REJECTED: &str = "rejected by the LMI re-check";

/// Solve one DD synthesis. The status is returned on failure, with its record; a solution
/// that fails the re-evaluation of its certificate LMIs is a failure ([`REJECTED`],
/// status `NumericalError`).
pub fn solve_dd(spec: &DdSpec) -> Result<DdSolution, (SolveStatus, SolveRecord)> {
    let sc = spec.sc;
    let (n, m) = (sc.n(), sc.m());
    let mut p = Problem::new();
    let q = p.full_var(n, n);
    let pb = p.sym_var(n);
    let sb = p.sym_var(n);
    let rb = p.sym_var(n);
    let s12b = p.full_var(n, n);
    let y = p.full_var(m, n);
    let sigma = p.var();
    let (qh, rh) = cost_halves(sc, spec.cost, spec.tc);
    let eye = Mat::identity(n, n);
    let d = spec.delta;
    let lbl = spec.label;
    for j in 0..sc.l() {
        let aj = &sc.a[j] - &eye;
        let blk = lk_block(
            &aj, &sc.b[j], spec.h, spec.eps, &qh, &rh, &q, &pb, &sb, &rb, &s12b, &y,
        );
        let k = blk.rows;
        // -blk - delta I >= 0
        p.psd(
            &blk.scale(-1.0).sub(&MatExpr::identity(k, d)),
            format!("{lbl}.lk.vertex{j}"),
        );
    }
    let s12t = s12b.transpose();
    p.psd(
        &MatExpr::blocks(&[vec![Some(&rb), Some(&s12b)], vec![Some(&s12t), Some(&rb)]]),
        format!("{lbl}.rs12"),
    );
    for (name, v) in [("pb", &pb), ("sb", &sb), ("rb", &rb)] {
        p.psd(&v.sub(&MatExpr::identity(n, d)), format!("{lbl}.{name}.pd"));
    }
    input_rows(&mut p, spec.input, &y, &pb, lbl, 1.0 - 1e-6);
    // Volume proxy Q + Q' - Pb - sigma I >= 0.
    let mut vol = q.add(&q.transpose()).sub(&pb);
    for i in 0..n {
        let e = vol.get(i, i).sub(&sigma);
        vol.set(i, i, e);
    }
    p.psd(&vol, format!("{lbl}.volume"));
    p.le(&sigma, &Affine::constant(1e3), format!("{lbl}.sigma_cap"));
    // Containment of E(P + h S) in X_op: [xbar_k^2, e_k'Q; Q'e_k, Pb + h Sb] >= 0.
    let lk0 = pb.add(&sb.scale(spec.h as f64));
    for k in 0..n {
        let qk = MatExpr::from_fn(1, n, |_, c| q.get(k, c).clone());
        let qkt = qk.transpose();
        let xb = sc.xbar[k] * spec.xop_fraction;
        let c = MatExpr::identity(1, xb * xb);
        p.psd(
            &MatExpr::blocks(&[vec![Some(&c), Some(&qk)], vec![Some(&qkt), Some(&lk0)]]),
            format!("{lbl}.xop{k}"),
        );
    }
    for (i, wout) in spec.contain_in.iter().enumerate() {
        let wo = MatExpr::constant(wout);
        let qt = q.transpose();
        p.psd(
            &MatExpr::blocks(&[vec![Some(&wo), Some(&q)], vec![Some(&qt), Some(&lk0)]]),
            format!("{lbl}.contain{i}"),
        );
    }
    p.maximize(&sigma);
    let s = p.solve(spec.tol);
    let record = s.record(format!(
        "{lbl} terminal synthesis at h={} eps={}",
        spec.h, spec.eps
    ));
    if !s.status.is_ok() {
        return Err((s.status, record));
    }
    let qv = s.mat(&q);
    let sym = |e: &MatExpr| {
        let v = s.mat(e);
        (&v + v.transpose()) * 0.5
    };
    let (pbv, sbv, rbv) = (sym(&pb), sym(&sb), sym(&rb));
    let s12v = s.mat(&s12b);
    let yv = s.mat(&y);
    let Some(qi) = qv.clone().try_inverse() else {
        return Err((SolveStatus::NumericalError, record));
    };
    let cong = |x: &Mat| {
        let v = qi.transpose() * x * &qi;
        (&v + v.transpose()) * 0.5
    };
    // The strict LMIs, imposed with the room `delta` (added back to their margins).
    let strict = |l: &str| l.contains(".lk.") || l.ends_with(".pd");
    let margins: Vec<(String, f64)> = p
        .psd_margins(&s.x)
        .into_iter()
        .map(|(l, v)| if strict(&l) { (l, v + d) } else { (l, v) })
        .collect();
    let margin = margins
        .iter()
        .map(|(_, v)| *v)
        .fold(f64::INFINITY, f64::min);
    // Certify, don't trust: a solution that misses one of the strict LMIs of the
    // certificate (the vertex LK blocks and `Pb, Sb, Rb > 0`, imposed with the room
    // `delta`, which the margins above add back) is not a terminal law, whatever the
    // solver's status (docs/theory.md §2, "Terminal laws", paragraph "Re-checked
    // solutions"). The input, X_op and containment rows carry their own slack (the bound
    // shrunk by 1e-6) and are left to `verify`, as is the volume proxy (the objective).
    // A non-finite point is rejected first: the eigenvalue folds skip NaN.
    let worst = if s.x.iter().any(|v| !v.is_finite()) {
        Some((
            "the returned point (non-finite entries)".to_string(),
            f64::NAN,
        ))
    } else {
        margins
            .iter()
            .filter(|(l, _)| strict(l))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .filter(|(_, v)| *v < 0.0)
            .cloned()
    };
    if let Some((label, v)) = worst {
        let mut record = record;
        record.status = format!("{} ({REJECTED}: {label} has margin {v:.2e})", record.status);
        return Err((SolveStatus::NumericalError, record));
    }
    Ok(DdSolution {
        h: spec.h,
        eps: spec.eps,
        k: &yv * &qi,
        p: cong(&pbv),
        s: cong(&sbv),
        r: cong(&rbv),
        q: qv,
        pb: pbv,
        sb: sbv,
        rb: rbv,
        s12b: s12v,
        y: yv,
        sigma: s.value(&sigma),
        margin,
        record,
    })
}
