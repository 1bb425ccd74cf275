//! One-step controllable sequences (paper 3.2, Proposition 1; docs/theory.md, "One-step controllable sequences"): every
//! set positive definite, `K_i E_i ⊆ U`, `E_i ⊆ X_op`, nesting, and the step condition
//! `(A_j + B_j K_i) E(P_i) ⊆ (1 - r_{i-1,j}) E(P_{i-1})` for every vertex.
use super::coords::Scaled;
use super::eig::{asymmetry, chol, cond, image_gauge_sq, inv_from_chol, psd_margin, sym};
use super::report::{CertifySettings, Check};
use crate::artifact::{FamilyId, FamilyRecord};
use crate::matrix::Mat;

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
        }
    }

    /// Number of steps `N` (sets minus one).
    pub fn steps(&self) -> usize {
        self.p.len() - 1
    }
}

/// Per-set and per-step checks of a family.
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
    for i in 0..fs.p.len() {
        // Positive definiteness (Cholesky) and conditioning.
        let asym = asymmetry(&sc.shape(&f.sets[i]));
        let pm = if fs.l[i].is_some() {
            psd_margin(&fs.p[i])
        } else {
            -1.0
        };
        out.push(Check::certified(
            format!("{pre}.pd.set{i}"),
            fs.l[i].is_some() && pm > tol && asym <= 1e-8,
            pm,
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
        out.push(Check::certified(
            format!("{pre}.input.set{i}"),
            im >= -tol,
            im,
            format!("K_{i} E(P_{i}) inside U: 1 - max gauge^2 (box: max_l k_l W k_l' / ubar_l^2; ball: lambda_max(K W K') / r^2)"),
        ));
        // E(P_i) in X_op.
        let (xg, kw) = (0..n)
            .map(|kk| (w[(kk, kk)] / (sc.xbar[kk] * sc.xbar[kk]), kk))
            .fold((f64::NEG_INFINITY, 0), |a, b| if b.0 > a.0 { b } else { a });
        out.push(Check::certified(
            format!("{pre}.xop.set{i}"),
            1.0 - xg >= -tol,
            1.0 - xg,
            format!("E(P_{i}) inside X_op: e_k' W e_k <= xbar_k^2 for every k (tightest k = {kw})"),
        ));
    }
    for i in 1..fs.p.len() {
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
        for j in 0..sc.a.len() {
            let c = 1.0 - fs.radii[i - 1][j];
            let acl = &sc.a[j] + &sc.b[j] * &fs.k[i];
            let g = image_gauge_sq(lp, &acl, li).unwrap_or(f64::NAN);
            let mj = 1.0 - g / (c * c);
            if mj < worst.0 || mj.is_nan() {
                worst = (mj, j, g.sqrt());
            }
        }
        out.push(Check::certified(
            format!("{pre}.step{i}"),
            worst.0 >= -tol,
            worst.0,
            format!(
                "(A_j + B_j K_{i}) E(P_{i}) inside (1 - r_{{{},j}}) E(P_{}) for all j, i.e. [c_j^2 W_{}, A_j W_{i} + B_j Y_{i}; *, W_{i}] >= 0; margin = 1 - gauge^2/c_j^2, worst vertex {} (gauge {:.6})",
                i - 1, i - 1, i - 1, worst.1, worst.2
            ),
        ));
        // Nesting E(P_{i-1}) inside E(P_i).
        let g = image_gauge_sq(li, &Mat::identity(n, n), lp).unwrap_or(f64::NAN);
        out.push(Check::certified(
            format!("{pre}.nesting.step{i}"),
            1.0 - g >= -tol,
            1.0 - g,
            format!("E(P_{}) inside E(P_{i}) (P_{} - P_{i} >= 0): 1 - lambda_max(L_{}^-1 P_{i} L_{}^-T)", i - 1, i - 1, i - 1, i - 1),
        ));
    }
    out
}
