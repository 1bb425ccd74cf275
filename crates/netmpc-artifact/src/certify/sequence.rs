//! One-step controllable sequences (paper 3.2, Proposition 1; docs/theory.md §3, "One-step controllable sequences"): every
//! set positive definite, `K_i E_i ⊆ U`, `E_i ⊆ X_op`, nesting, and the step condition
//! `(A_j + B_j K_i) E(P_i) ⊆ (1 - r_{i-1,j}) E(P_{i-1})` for every vertex.
use super::coords::Scaled;
use super::eig::{asymmetry, chol, cond, image_gauge_sq, inv_from_chol, psd_margin, sym};
use super::report::{CertifySettings, Check};
use super::rigorous::{prove_pd, Bounded};
use crate::artifact::{FamilyId, FamilyRecord};
use crate::matrix::Mat;
use crate::model::InputSet;

/// One family in scaled coordinates, with the factorisations every check reuses.
pub struct FamilyScaled {
    pub id: FamilyId,
    /// `P_hat_i = S P_i S` (symmetrised).
    pub p: Vec<Mat>,
    /// Lower Cholesky factors `P_hat_i = L_i L_i'` (`None`: not positive definite).
    pub l: Vec<Option<Mat>>,
    /// `W_hat_i = P_hat_i^-1`.
    pub w: Vec<Option<Mat>>,
    /// `K_hat_i = K_i S`.
    pub k: Vec<Mat>,
    /// Radii as stored.
    pub radii: Vec<Vec<f64>>,
    /// `copy[i]`: set `i` is a stored copy of an earlier set (`FamilyRecord::copies`).
    pub copy: Vec<bool>,
}

impl FamilyScaled {
    pub fn new(id: FamilyId, f: &FamilyRecord, sc: &Scaled) -> Self {
        let p: Vec<Mat> = f.sets.iter().map(|p| sym(&sc.shape(p))).collect();
        let l: Vec<Option<Mat>> = p.iter().map(chol).collect();
        let w = l
            .iter()
            .map(|l| l.as_ref().and_then(inv_from_chol))
            .collect();
        Self {
            id,
            p,
            l,
            w,
            k: f.gains.iter().map(|k| sc.gain(k)).collect(),
            radii: f.radii.clone(),
            copy: (0..f.sets.len())
                .map(|i| f.copy_root(i).is_some())
                .collect(),
        }
    }

    /// Step `i` (target `T_{i-1}`) repeats step `i - 1` verbatim: both ends are copies.
    pub fn repeated_step(&self, i: usize) -> bool {
        i >= 1 && self.copy[i] && self.copy[i - 1]
    }

    /// Number of steps `N` (sets minus one).
    pub fn steps(&self) -> usize {
        self.p.len() - 1
    }
}

/// Bounded versions of the scaled data of a set (rigorous proofs, [`rigorous`]).
pub struct BoundedScaled {
    /// `P_hat_i = S P_i S` (two roundings per entry).
    pub p: Vec<Bounded>,
    /// `K_hat_i = K_i S` (one rounding).
    pub k: Vec<Bounded>,
    /// `A_hat_j = S^-1 A_j S` (two roundings), `B_hat_j = S^-1 B_j` (one).
    pub a: Vec<Bounded>,
    pub b: Vec<Bounded>,
}

impl BoundedScaled {
    pub fn new(f: &FamilyRecord, sc: &Scaled) -> Self {
        Self {
            p: f.sets
                .iter()
                .map(|p| Bounded::rounded(sc.shape(p), 2))
                .collect(),
            k: f.gains
                .iter()
                .map(|k| Bounded::rounded(sc.gain(k), 1))
                .collect(),
            a: sc
                .a
                .iter()
                .map(|a| Bounded::rounded(a.clone(), 2))
                .collect(),
            b: sc
                .b
                .iter()
                .map(|b| Bounded::rounded(b.clone(), 1))
                .collect(),
        }
    }
}

/// `1 / x^2` for an `x` known to relative error `rel`: value and absolute error bound.
pub fn inv_sq(x: f64, rel: f64) -> (f64, f64) {
    let v = 1.0 / (x * x);
    // (1 + rel)^-2 and three roundings.
    let r = 2.0 * rel + 3.0 * f64::EPSILON;
    (v, v.abs() * r * 1.01)
}

/// `c^2` with `c = 1 - r`, for a stored (exact) `r`: value and absolute error bound.
pub fn target_sq(r: f64) -> (f64, f64) {
    let c = 1.0 - r;
    let ec = c.abs() * f64::EPSILON;
    let v = c * c;
    (v, (2.0 * c.abs() * ec + ec * ec + v * f64::EPSILON) * 1.01)
}

/// Proof that `P_hat - sum_l w_l g_l' g_l >= 0` for row vectors `g_l` of `g` with weights
/// `w_l = 1 / bound_l^2`: the ellipsoid `E(P)` maps into the slab or ball of the rows.
/// `rows_separately`: every row on its own (a box); otherwise `P - G'G / bound^2` (a ball).
pub fn prove_rows_inside(
    p: &Bounded,
    g: &Bounded,
    bounds: &[(f64, f64)],
    rows_separately: bool,
) -> bool {
    if rows_separately {
        (0..g.v.nrows()).all(|l| {
            let gl = Bounded {
                v: g.v.rows(l, 1).into_owned(),
                e: g.e.rows(l, 1).into_owned(),
            };
            let (w, we) = bounds[l];
            let outer = gl.transpose().mul(&gl).scale_bounded(w, we);
            prove_pd(&p.sub(&outer)).proved
        })
    } else {
        let (w, we) = bounds[0];
        let outer = g.transpose().mul(g).scale_bounded(w, we);
        prove_pd(&p.sub(&outer)).proved
    }
}

/// Input weights `1 / ubar_l^2` (box) or `1 / r^2` (ball) with their error bounds, and
/// whether the rows are separate.
pub fn input_weights(sc: &Scaled) -> (Vec<(f64, f64)>, bool) {
    match &sc.input {
        InputSet::Box { u_max } => (u_max.iter().map(|u| inv_sq(*u, 0.0)).collect(), true),
        InputSet::Ball { u_radius } => (vec![inv_sq(*u_radius, 0.0)], false),
    }
}

/// `K E(P) ⊆ U` proved as `P - k_l' k_l / ubar_l^2 >= 0` per row (box) or
/// `P - K'K / r^2 >= 0` (ball).
pub fn prove_input(p: &Bounded, k: &Bounded, sc: &Scaled) -> bool {
    let (w, sep) = input_weights(sc);
    prove_rows_inside(p, k, &w, sep)
}

/// `E(P) ⊆ X_op` proved as `P - e_k e_k' / xbar_k^2 >= 0` for every `k`.
pub fn prove_xop(p: &Bounded, sc: &Scaled) -> bool {
    let n = sc.n;
    let w: Vec<(f64, f64)> = sc.xbar.iter().map(|x| inv_sq(*x, f64::EPSILON)).collect();
    prove_rows_inside(p, &Bounded::identity(n), &w, true)
}

/// `(A + B K) E(P_from) ⊆ c E(P_to)` proved as `c^2 P_from - A_cl' P_to A_cl >= 0`.
pub fn prove_step(
    p_from: &Bounded,
    p_to: &Bounded,
    a: &Bounded,
    b: &Bounded,
    k: &Bounded,
    r: f64,
) -> bool {
    let acl = a.add(&b.mul(k));
    let (c2, ec2) = target_sq(r);
    let m = p_from
        .scale_bounded(c2, ec2)
        .sub(&acl.transpose().mul(p_to).mul(&acl));
    prove_pd(&m).proved
}

/// Per-set and per-step checks of a family. Sets that are copies of an earlier set
/// (`FamilyRecord::copies`) get one `F.seq.copies` claim instead of their own claims.
pub fn check_sequence(
    f: &FamilyRecord,
    fs: &FamilyScaled,
    sc: &Scaled,
    st: &CertifySettings,
) -> Vec<Check> {
    let pre = format!("{}.seq", fs.id.as_str());
    let tol = st.tol;
    let mut out = Vec::new();
    let n = sc.n;
    let bs = BoundedScaled::new(f, sc);
    let detected = f.detect_copies();
    if !detected.is_empty() || !f.copies.is_empty() {
        let ok = detected == f.copies;
        let count: usize = f.copies.iter().map(|r| r[1] + 1 - r[0]).sum();
        let runs: Vec<String> = f
            .copies
            .iter()
            .map(|r| format!("T_{}..T_{} = T_{}", r[0], r[1], r[0] - 1))
            .collect();
        out.push(Check::certified(
            format!("{pre}.copies"),
            ok,
            if ok { count as f64 } else { -1.0 },
            if ok {
                format!(
                    "{} ({count} sets): bit-identical copies (P, K, radii) of the set before each run; every claim of that set and of its first step holds for them verbatim, so they carry no claims of their own (margin = number of copies)",
                    runs.join(", ")
                )
            } else {
                format!("stored copies {:?} differ from the bit-identical runs {:?}", f.copies, detected)
            },
        ));
    }
    // A copy's claims are those of its root (exact data); a step i whose both ends are
    // copies (i - 1 a copy too) repeats the first step of the run.
    let copy = |i: usize| f.copy_root(i).is_some();
    for i in 0..fs.p.len() {
        if copy(i) {
            continue;
        }
        // Positive definiteness (Cholesky) and conditioning.
        let asym = asymmetry(&sc.shape(&f.sets[i]));
        let pm = if fs.l[i].is_some() {
            psd_margin(&fs.p[i])
        } else {
            -1.0
        };
        let proved = asym <= 1e-8 && prove_pd(&bs.p[i]).proved;
        out.push(Check::proved(
            format!("{pre}.pd.set{i}"),
            proved,
            if asym <= 1e-8 && pm > 0.0 { pm } else { pm.min(-1.0) },
            0.0,
            format!(
                "P_{i} symmetric (relative asymmetry {asym:.1e}) positive definite (Cholesky {}); condition number {:.3e} scaled, {:.3e} original",
                if fs.l[i].is_some() { "succeeds" } else { "fails" },
                cond(&fs.p[i]),
                cond(&f.sets[i])
            ),
        ));
        let Some(w) = &fs.w[i] else { continue };
        // K_i E(P_i) in U.
        let k = &fs.k[i];
        let im = 1.0 - sc.input_gauge_sq(&(k * w * k.transpose()));
        out.push(Check::proved(
            format!("{pre}.input.set{i}"),
            prove_input(&bs.p[i], &bs.k[i], sc),
            im,
            tol,
            format!("K_{i} E(P_{i}) inside U: 1 - max gauge^2 (box: max_l k_l W k_l' / ubar_l^2; ball: lambda_max(K W K') / r^2); proved as P_{i} - k_l' k_l / ubar_l^2 > 0"),
        ));
        // E(P_i) in X_op.
        let (xg, kw) = (0..n)
            .map(|kk| (w[(kk, kk)] / (sc.xbar[kk] * sc.xbar[kk]), kk))
            .fold((f64::NEG_INFINITY, 0), |a, b| if b.0 > a.0 { b } else { a });
        out.push(Check::proved(
            format!("{pre}.xop.set{i}"),
            prove_xop(&bs.p[i], sc),
            1.0 - xg,
            tol,
            format!("E(P_{i}) inside X_op: e_k' W e_k <= xbar_k^2 for every k (tightest k = {kw}); proved as P_{i} - e_k e_k' / xbar_k^2 > 0"),
        ));
    }
    for i in 1..fs.p.len() {
        if copy(i) && copy(i - 1) {
            continue;
        }
        let (Some(lp), Some(li)) = (&fs.l[i - 1], &fs.l[i]) else {
            out.push(Check::certified(
                format!("{pre}.step{i}"),
                false,
                -1.0,
                format!("P_{} or P_{i} is not positive definite", i - 1),
            ));
            continue;
        };
        // Step condition, every vertex.
        let mut worst = (f64::INFINITY, 0usize, 0.0);
        let mut proved = true;
        for j in 0..sc.a.len() {
            let c = 1.0 - fs.radii[i - 1][j];
            let acl = &sc.a[j] + &sc.b[j] * &fs.k[i];
            let g = image_gauge_sq(lp, &acl, li).unwrap_or(f64::NAN);
            let mj = 1.0 - g / (c * c);
            if mj < worst.0 || mj.is_nan() {
                worst = (mj, j, g.sqrt());
            }
            proved = proved
                && prove_step(
                    &bs.p[i],
                    &bs.p[i - 1],
                    &bs.a[j],
                    &bs.b[j],
                    &bs.k[i],
                    fs.radii[i - 1][j],
                );
        }
        out.push(Check::proved(
            format!("{pre}.step{i}"),
            proved,
            worst.0,
            tol,
            format!(
                "(A_j + B_j K_{i}) E(P_{i}) inside (1 - r_{{{},j}}) E(P_{}) for all j, i.e. [c_j^2 W_{}, A_j W_{i} + B_j Y_{i}; *, W_{i}] >= 0; margin = 1 - gauge^2/c_j^2, worst vertex {} (gauge {:.6}){}",
                i - 1, i - 1, i - 1, worst.1, worst.2,
                if copy(i) { format!("; T_{i} is a copy of T_{}: this is its invariance under K_{}", i - 1, i - 1) } else { String::new() }
            ),
        ));
        if copy(i) {
            // Nesting of identical sets holds trivially: covered by the copies claim.
            continue;
        }
        // Nesting E(P_{i-1}) inside E(P_i).
        let g = image_gauge_sq(li, &Mat::identity(n, n), lp).unwrap_or(f64::NAN);
        out.push(Check::proved(
            format!("{pre}.nesting.step{i}"),
            prove_pd(&bs.p[i - 1].sub(&bs.p[i])).proved,
            1.0 - g,
            tol,
            format!("E(P_{}) inside E(P_{i}) (P_{} - P_{i} >= 0): 1 - lambda_max(L_{}^-1 P_{i} L_{}^-T)", i - 1, i - 1, i - 1, i - 1),
        ));
    }
    out
}
