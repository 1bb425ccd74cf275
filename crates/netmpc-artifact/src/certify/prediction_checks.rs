//! Re-checks of the prediction-error bound (`docs/theory.md` §7, "Delay compensation: the
//! prediction-error bound"; formulas in [`super::prediction`]): the nominal model, the
//! containment `S_j ⊆ E(D)`, `gamma`, `D_p = gamma^2 D`, every stored `rho_{k,j}` and the
//! certified predictive margin of each family. Every stored number is recomputed from
//! the stored matrices and must agree (relative tolerance `consistency_rtol`), so an edit
//! of any of them is a violation; the margin is certified only when
//! [`super::prediction_proof`] proves it with rounding-error bounds.
use super::containment::prove_zonotopes_in_ellipsoid;
use super::coords::Scaled;
use super::eig::{chol, psd_margin, rel_diff, sym};
use super::prediction::{family_pred_radii, gamma, predictive_margin, step_gauges, vertex_mean};
use super::prediction_proof::{prove_predictive_margin, step_terms, MarginData, MarginProof};
use super::radii::max_zonotope_gauge_sq;
use super::report::{CertifySettings, Check};
use super::rigorous::Bounded;
use super::sequence::{prove_input, BoundedScaled, FamilyScaled};
use crate::artifact::{DesignArtifact, FamilyRecord, PredictionRecord};
use crate::matrix::Mat;
use crate::model::InputSet;

/// The largest `a_max` (samples) the re-check evaluates.
const MAX_AGE: u32 = 100_000;

/// All prediction claims (none when the artifact carries no bound and no family claims
/// one).
pub fn check_prediction(
    a: &DesignArtifact,
    fams: [&FamilyScaled; 2],
    sc: &Scaled,
    st: &CertifySettings,
) -> Vec<Check> {
    let Some(pr) = &a.prediction else {
        return fams
            .iter()
            .filter_map(|fs| {
                let f = a.family(fs.id);
                (!f.pred_radii.is_empty() || f.certified_predictive_margin > 0).then(|| {
                    Check::certified(
                        format!("{}.predictive_margin", fs.id.as_str()),
                        false,
                        -1.0,
                        "the family stores prediction radii or a predictive margin but the design has no prediction record".into(),
                    )
                })
            })
            .collect();
    };
    let rtol = st.consistency_rtol;
    let mut out = vec![check_nominal(a, pr, rtol)];
    // Recompute at the a_max the network implies (the stored one is checked above), and
    // refuse absurd ages instead of looping over them.
    let a_max = a
        .model
        .network
        .mati
        .saturating_add(a.model.network.tau_c_max);
    if a_max > MAX_AGE {
        out.push(Check::certified(
            "prediction.gamma",
            false,
            -1.0,
            format!("a_max = mati + tau_c_max = {a_max} exceeds {MAX_AGE} samples: not checked"),
        ));
        return out;
    }
    let d_hat = sym(&sc.cov(&pr.d_shape));
    let a_nom_hat = sc.state_map(&pr.a_nom);
    out.push(check_containment(pr, &d_hat, &a_nom_hat, sc, st));
    // gamma from D and A_nom (scale-invariant; evaluated in scaled coordinates).
    let g = gamma(&a_nom_hat, &d_hat, a_max).unwrap_or(f64::NAN);
    let dg = (pr.gamma - g).abs() / g.abs().max(f64::MIN_POSITIVE);
    out.push(Check::certified(
        "prediction.gamma",
        rtol - dg >= 0.0 && pr.gamma >= 1.0 - rtol,
        rtol - dg,
        format!(
            "stored gamma = {:.9} against max_{{p < a_max = {a_max}}} ||D^(-1/2) A_nom^p D^(1/2)||_2 = {g:.9} recomputed (Cholesky of D, eigenvalues); margin = rtol - relative difference",
            pr.gamma
        ),
    ));
    let dd = rel_diff(&pr.d_p, &(&pr.d_shape * (pr.gamma * pr.gamma)));
    out.push(Check::certified(
        "prediction.d_p",
        rtol - dd >= 0.0,
        rtol - dd,
        "d_p = gamma^2 d_shape (relative Frobenius difference; margin = rtol - difference)".into(),
    ));
    let d_p_hat = sym(&sc.cov(&pr.d_p));
    for fs in fams {
        out.extend(check_family(a, a_max, fs, sc, &d_p_hat, st));
    }
    out
}

/// `nominal = "vertex_mean"`, `a_nom`, `b_nom` are the vertex means, and
/// `a_max = mati + tau_c_max`.
fn check_nominal(a: &DesignArtifact, pr: &PredictionRecord, rtol: f64) -> Check {
    let net = &a.model.network;
    let a_max = net.mati.saturating_add(net.tau_c_max);
    let (da, db) = match vertex_mean(&a.model.vertices) {
        Some((am, bm)) => (rel_diff(&pr.a_nom, &am), rel_diff(&pr.b_nom, &bm)),
        None => (f64::INFINITY, f64::INFINITY),
    };
    let m = rtol - da.max(db);
    Check::certified(
        "prediction.nominal",
        pr.nominal == "vertex_mean" && pr.a_max == a_max && m >= 0.0,
        if pr.a_max == a_max { m } else { -1.0 },
        format!(
            "nominal = {:?} (expected \"vertex_mean\"), a_nom and b_nom = mean of the vertices (relative differences {da:.1e}, {db:.1e}), a_max = {} (expected mati + tau_c_max = {a_max})",
            pr.nominal, pr.a_max
        ),
    )
}

/// Every extreme point of every `S_j = (Phi_j - A_nom) X_op + (G_j - B_nom) U` lies in
/// `E(D)` (scaled coordinates; a ball U is replaced by its bounding box, which is sound).
fn check_containment(
    pr: &PredictionRecord,
    d_hat: &Mat,
    a_nom_hat: &Mat,
    sc: &Scaled,
    st: &CertifySettings,
) -> Check {
    let name = "prediction.contains";
    let Some(ld) = chol(d_hat) else {
        return Check::certified(
            name,
            false,
            psd_margin(d_hat),
            "d_shape is not positive definite".into(),
        );
    };
    let b_nom_hat = Mat::from_fn(sc.n, sc.m, |r, c| pr.b_nom[(r, c)] / sc.s[r]);
    let maps: Vec<(Mat, Mat)> = (0..sc.a.len())
        .map(|j| (&sc.a[j] - a_nom_hat, &sc.b[j] - &b_nom_hat))
        .collect();
    let (u_box, ball) = match &sc.input {
        InputSet::Box { u_max } => (u_max.clone(), false),
        InputSet::Ball { u_radius } => (vec![*u_radius; sc.m], true),
    };
    let m = 1.0 - max_zonotope_gauge_sq(&ld, &maps, &sc.xbar, &u_box);
    // rigorous: D - v v' > 0 at every vertex, with the formation errors (scaled D and
    // A_nom_hat: two roundings and the symmetrisation / the vertex mean; B_nom_hat one)
    let proved = m > 0.0 && {
        let a_nom_b = Bounded::rounded(a_nom_hat.clone(), 2);
        let b_nom_b = Bounded::rounded(b_nom_hat.clone(), 1);
        let bmaps: Vec<(Bounded, Bounded)> = (0..sc.a.len())
            .map(|j| {
                (
                    Bounded::rounded(sc.a[j].clone(), 2).sub(&a_nom_b),
                    Bounded::rounded(sc.b[j].clone(), 1).sub(&b_nom_b),
                )
            })
            .collect();
        prove_zonotopes_in_ellipsoid(
            &Bounded::rounded(d_hat.clone(), 3),
            &bmaps,
            &sc.xbar,
            &u_box,
        )
    };
    Check::proved(
        name,
        proved,
        m,
        st.tol,
        format!(
            "E(D) contains (Phi_j - A_nom) X_op + (G_j - B_nom) U for all j: every vertex of X_op x {} enumerated ({} x {}); {}; margin = 1 - max gauge^2",
            if ball { "the bounding box of the ball U (sound, conservative)" } else { "U" },
            1usize << sc.n,
            1usize << sc.m,
            if proved { "proved as D - v v' > 0 at every vertex v with a rounding-error bound" } else { "NOT proved with a rounding-error bound (holds within the tolerance at most)" }
        ),
    )
}

/// `F.pred_radii` (stored against recomputed) and `F.predictive_margin`.
fn check_family(
    a: &DesignArtifact,
    a_max: u32,
    fs: &FamilyScaled,
    sc: &Scaled,
    d_p_hat: &Mat,
    st: &CertifySettings,
) -> Vec<Check> {
    let fam = fs.id.as_str();
    let f = a.family(fs.id);
    let rtol = st.consistency_rtol;
    let rho = family_pred_radii(fs, sc, d_p_hat);
    let mut worst = (f64::NEG_INFINITY, 0usize, 0usize, 0.0, 0.0);
    let present = f.pred_radii.len() == rho.len();
    if present {
        for (k, (sk, rk)) in f.pred_radii.iter().zip(&rho).enumerate() {
            for (j, (s, r)) in sk.iter().zip(rk).enumerate() {
                let d = (s - r).abs() / r.abs().max(1e-12);
                if d > worst.0 || d.is_nan() {
                    worst = (d, k, j, *s, *r);
                }
            }
        }
    }
    let (lo, hi) = rho
        .iter()
        .flatten()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
            (l.min(*v), h.max(*v))
        });
    let mut out = vec![Check::certified(
        format!("{fam}.pred_radii"),
        present && rtol - worst.0 >= 0.0,
        if present { rtol - worst.0 } else { -1.0 },
        if present {
            format!(
                "stored rho_{{k,j}} = ||L_k' Phi_j D_p^(1/2)|| + ||L_k' D_p^(1/2)|| recomputed from P_k and d_p (range {lo:.4e} .. {hi:.4e}); worst set {} vertex {} (stored {:.9e}, recomputed {:.9e}); margin = rtol - relative difference",
                worst.1, worst.2, worst.3, worst.4
            )
        } else {
            format!(
                "pred_radii has {} lists, expected one per set ({})",
                f.pred_radii.len(),
                rho.len()
            )
        },
    )];
    let (g, input_ok) = step_gauges(fs, sc, st.tol);
    let pm = predictive_margin(&g, &rho, a_max, input_ok);
    let proof = prove_family_margin(f, fs, sc, d_p_hat, &g, pm.margin);
    let stored = f.certified_predictive_margin;
    let maximal = if pm.margin == a_max {
        format!("a = a_max = {a_max}")
    } else {
        format!("a + 1 = {} fails", pm.margin + 1)
    };
    let proved = proof.proved == Some(pm.margin);
    let rigour = match (proof.proved, proof.limiting) {
        _ if proved => format!(
            "proved for a = {} with rounding-error bounds (every g, rho term bounded by a positive definite matrix, the sum by gamma_k)",
            pm.margin
        ),
        (Some(p), l) => format!(
            "NOT proved with rounding-error bounds at a = {} (proved only for a <= {p}; limiting step/vertex {l:?}): holds within rounding at most",
            pm.margin
        ),
        (None, l) => format!(
            "NOT proved with rounding-error bounds for any age (limiting step/vertex {l:?}, or K_k E(P_k) inside U unproved)"
        ),
    };
    let detail = format!(
            "stored certified_predictive_margin = {stored}, recomputed {}: largest a <= a_max = {} with ||L_{{k-1}}'(Phi_j + G_j K_k) W_k^(1/2)|| + a rho_{{k-1,j}} <= 1 for every step k and vertex j, and K_k E(P_k) inside U ({}); {maximal}; binding step/vertex {:?}; {rigour}; margin = slack at a",
            pm.margin,
            a_max,
            if input_ok { "holds" } else { "FAILS" },
            pm.binding
        );
    let name = format!("{fam}.predictive_margin");
    // Certified only when proved with rounding-error bounds (`prediction_proof`), marginal
    // when it holds in floating point only. Margin 0 with a step failing at a = 0 claims
    // nothing.
    out.push(match (stored == pm.margin, pm.holds_at_zero) {
        (false, _) => Check::certified(name, false, -1.0, detail),
        (true, true) => Check::proved(name, proved, pm.slack, st.tol, detail),
        (true, false) => Check::vacuous(
            name,
            pm.margin == 0,
            0.0,
            format!("{detail}; a = 0 already fails: no predictive margin is claimed"),
        ),
    });
    out
}

/// The rigorous proof of the float margin `target` ([`prove_predictive_margin`]) from
/// the stored sets, gains, vertices and `d_p` (formation errors as in
/// `prediction.contains`: `D_p_hat` three roundings, the rest [`BoundedScaled`]).
fn prove_family_margin(
    f: &FamilyRecord,
    fs: &FamilyScaled,
    sc: &Scaled,
    d_p_hat: &Mat,
    gauges: &[Vec<f64>],
    target: u32,
) -> MarginProof {
    let bs = BoundedScaled::new(f, sc);
    let inputs = (1..fs.p.len()).all(|k| fs.copy[k] || prove_input(&bs.p[k], &bs.k[k], sc));
    let d_p = Bounded::rounded(d_p_hat.clone(), 3);
    let data = MarginData {
        p: &bs.p,
        k: &bs.k,
        a: &bs.a,
        b: &bs.b,
        d_p: &d_p,
    };
    let terms = step_terms(&fs.l, &sc.a, d_p_hat, gauges);
    prove_predictive_margin(&data, &terms, target, &|k| fs.repeated_step(k), inputs)
}
