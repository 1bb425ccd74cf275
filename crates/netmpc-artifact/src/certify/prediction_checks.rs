//! Re-checks of the prediction-error bound (`docs/theory.md` §7, "Delay compensation: the
//! prediction-error bound"; formulas in [`super::prediction`]): the nominal model, the
//! containment `S_j ⊆ E(D)`, `gamma`, `D_p = gamma^2 D`, every stored `rho_{k,j}` and the
//! certified predictive margin of each family. Every stored number is recomputed from
//! the stored matrices and must agree (relative tolerance `consistency_rtol`), so an edit
//! of any of them is a violation; a claim is certified only when what soundness needs is
//! proved with rounding-error bounds ([`super::prediction_proof`]): the stored `gamma`,
//! `rho_{k,j}` are upper bounds of the exact norms, `D_p - gamma^2 D` is positive
//! semidefinite, `a_nom`, `b_nom` are the vertex means within the rounding of a mean, the
//! margin holds for the exact data. Agreement within the tolerance alone is `marginal`.
use super::containment::prove_zonotopes_in_ellipsoid;
use super::coords::Scaled;
use super::eig::{chol, psd_margin, rel_diff, sym};
use super::prediction::{
    family_pred_radii, gamma_float, gamma_outward, pred_radius_terms, predictive_margin,
    step_gauges, vertex_mean,
};
use super::prediction_proof::{
    mean_error_bound, prove_dominates, prove_gamma, prove_pred_radius, prove_predictive_margin,
    step_terms, MarginData, MarginProof,
};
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
    let (g_proved, gamma_check) = check_gamma(pr, &d_hat, &a_nom_hat, a_max, rtol);
    out.push(gamma_check);
    out.push(check_d_p(pr, sc, &d_hat, g_proved, rtol));
    let d_p_hat = sym(&sc.cov(&pr.d_p));
    for fs in fams {
        out.extend(check_family(a, a_max, fs, sc, &d_p_hat, st));
    }
    out
}

/// `nominal = "vertex_mean"`, `a_max = mati + tau_c_max`, and the stored `a_nom`, `b_nom`
/// are the vertex means within the a-priori rounding bound of a mean of `l` terms
/// ([`mean_error_bound`]): certified when `|stored - fl(mean)| <= gamma_l mean_j |.|`
/// entrywise (so `|stored - mean| <= 2 gamma_l mean_j |.|` exactly), marginal when
/// only within `rtol`, else violated (the bound is proved for the stored matrices
/// whatever they are; this claim states what they are).
fn check_nominal(a: &DesignArtifact, pr: &PredictionRecord, rtol: f64) -> Check {
    let net = &a.model.network;
    let a_max = net.mati.saturating_add(net.tau_c_max);
    let vs = &a.model.vertices;
    let within = |stored: &Mat, mean: &Mat, terms: Vec<&Mat>| {
        mean_error_bound(&terms).is_some_and(|b| {
            stored.shape() == mean.shape()
                && stored
                    .iter()
                    .zip(mean.iter())
                    .zip(b.iter())
                    .all(|((s, m), e)| (s - m).abs() <= *e)
        })
    };
    let (da, db, exact) = match vertex_mean(vs) {
        Some((am, bm)) => (
            rel_diff(&pr.a_nom, &am),
            rel_diff(&pr.b_nom, &bm),
            within(&pr.a_nom, &am, vs.iter().map(|v| &v.phi).collect())
                && within(&pr.b_nom, &bm, vs.iter().map(|v| &v.g).collect()),
        ),
        None => (f64::INFINITY, f64::INFINITY, false),
    };
    let structural = pr.nominal == "vertex_mean" && pr.a_max == a_max;
    let m = if structural { rtol - da.max(db) } else { -1.0 };
    consistency_check(
        "prediction.nominal",
        structural && exact,
        m,
        format!(
            "nominal = {:?} (expected \"vertex_mean\"), a_max = {} (expected mati + tau_c_max = {a_max}), a_nom and b_nom = mean of the {} vertices (relative differences {da:.1e}, {db:.1e}; {}); margin = rtol - relative difference",
            pr.nominal,
            pr.a_max,
            vs.len(),
            if exact { "within the a-priori rounding bound gamma_l mean_j |.| of the float mean, hence within twice it of the exact mean" } else { "NOT within the a-priori rounding bound of a mean: holds within the tolerance at most" }
        ),
    )
}

/// `prediction.gamma`: every `||D^(-1/2) A_nom^p D^(1/2)||_2`, `p < a_max`, is proved
/// `<= gamma_c` ([`prove_gamma`]) for the first `gamma_c` of `(1 + f/10)` float max
/// (`f` in [`GAMMA_OUTWARD`]) or the stored value that is `<=` the stored `gamma` and
/// proves, so the stored `gamma >= gamma_c` bounds the exact max; the stored value
/// must also agree with the float max within `rtol` (else violated). Returns the proved
/// `gamma_c` (`None` when unproved) for `prediction.d_p`.
fn check_gamma(
    pr: &PredictionRecord,
    d_hat: &Mat,
    a_nom_hat: &Mat,
    a_max: u32,
    rtol: f64,
) -> (Option<f64>, Check) {
    let g = gamma_float(a_nom_hat, d_hat, a_max).unwrap_or(f64::NAN);
    let (ab, db) = (
        Bounded::rounded(a_nom_hat.clone(), 2),
        Bounded::rounded(d_hat.clone(), 3),
    );
    // the design's outward rounding (the stored value and the bound it proved); a float
    // value is consistent too
    let (g_out, design_bound) = if g.is_finite() {
        gamma_outward(&ab, &db, a_max, g)
    } else {
        (f64::NAN, None)
    };
    let rel = |x: f64| (pr.gamma - x).abs() / g.abs().max(f64::MIN_POSITIVE);
    let dg = rel(g).min(rel(g_out));
    // the design's proved bound when it does not exceed the stored gamma (the smaller
    // candidates of the ladder did not prove), else the stored value itself
    let found = design_bound.filter(|c| *c <= pr.gamma).or_else(|| {
        (pr.gamma.is_finite() && prove_gamma(&ab, &db, a_max, pr.gamma)).then_some(pr.gamma)
    });
    let proved = found.is_some();
    let g_c = found.unwrap_or(pr.gamma);
    let consistent = pr.gamma >= 1.0 - rtol;
    let check = consistency_check(
        "prediction.gamma",
        proved,
        if consistent { rtol - dg } else { -1.0 },
        format!(
            "stored gamma = {:.12} against max_{{p < a_max = {a_max}}} ||D^(-1/2) A_nom^p D^(1/2)||_2 = {g:.12} recomputed (floating point; rounded outward as the design stores it: {g_out:.12}); {}; margin = rtol - relative difference to the nearer of the two",
            pr.gamma,
            if proved {
                format!("every norm proved <= {g_c:.12} <= stored gamma (g^2 D - A^p D A^p' > 0 with a rounding-error bound)")
            } else {
                format!("NOT proved that the stored gamma bounds the exact norms (tried {g_c:.12}): holds within the tolerance at most")
            }
        ),
    );
    (proved.then_some(g_c), check)
}

/// `prediction.d_p`: `D_p - g^2 D` proved positive semidefinite ([`prove_dominates`])
/// with `g` the proved `gamma_c` of [`check_gamma`] (the stored `gamma` when unproved),
/// so `E(D_p)` contains `A_nom^p E(D)` for every `p < a_max`; `d_p` must also agree
/// with `gamma^2 d_shape` within `rtol` (else violated).
fn check_d_p(
    pr: &PredictionRecord,
    sc: &Scaled,
    d_hat: &Mat,
    g_proved: Option<f64>,
    rtol: f64,
) -> Check {
    let dd = rel_diff(&pr.d_p, &(&pr.d_shape * (pr.gamma * pr.gamma)));
    let g = g_proved.unwrap_or(pr.gamma);
    let proved = prove_dominates(
        &Bounded::rounded(sym(&sc.cov(&pr.d_p)), 3),
        &Bounded::rounded(d_hat.clone(), 3),
        g,
        pr.d_p == pr.d_shape,
    );
    consistency_check(
        "prediction.d_p",
        proved,
        rtol - dd,
        format!(
            "d_p = gamma^2 d_shape (relative Frobenius difference {dd:.1e}); {}; margin = rtol - difference",
            if proved {
                format!("d_p - g^2 d_shape proved positive semidefinite with a rounding-error bound for g = {g:.12} ({})", if g_proved.is_some() { "the proved bound of gamma" } else { "the stored gamma" })
            } else {
                format!("NOT proved that d_p - g^2 d_shape is positive semidefinite (g = {g:.12}): holds within the tolerance at most")
            }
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
    let up = if present {
        prove_stored_radii(f, fs, sc, d_p_hat)
    } else {
        RadiiProof::default()
    };
    let mut out = vec![consistency_check(
        format!("{fam}.pred_radii"),
        present && up.unproved == 0,
        if present { rtol - worst.0 } else { -1.0 },
        if present {
            format!(
                "stored rho_{{k,j}} against ||L_k' Phi_j D_p^(1/2)|| + ||L_k' D_p^(1/2)|| recomputed from P_k and d_p (range {lo:.4e} .. {hi:.4e}; worst set {} vertex {}: stored {:.12e}, recomputed {:.12e}); {}; margin = rtol - relative difference",
                worst.1,
                worst.2,
                worst.3,
                worst.4,
                if up.unproved == 0 {
                    "every stored rho_{k,j} proved an upper bound of the exact sum of norms (each norm <= c as a positive definite matrix with a rounding-error bound)".to_string()
                } else {
                    format!(
                        "NOT proved an upper bound for {} of {} (k, j); worst relative shortfall {:.1e} at set {} vertex {} (stored minus float sum over the float sum; holds within the tolerance at most)",
                        up.unproved, up.total, -up.shortfall.0, up.shortfall.1, up.shortfall.2
                    )
                }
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
    let used = if present { &f.pred_radii } else { &rho };
    let proof = prove_family_margin(f, fs, sc, used, &g, pm.margin);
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

/// A stored number recomputed and proved: `Certified` when `proved` and the stored value
/// agrees with the recomputed one (`margin = rtol - relative difference >= 0`), `Marginal`
/// when it only agrees, `Violated` otherwise.
fn consistency_check(name: impl Into<String>, proved: bool, margin: f64, detail: String) -> Check {
    Check::proved(name, proved && margin >= 0.0, margin, 0.0, detail)
}

/// Outcome of [`prove_stored_radii`].
#[derive(Default)]
struct RadiiProof {
    /// Entries `(k, j)` checked and not proved.
    total: usize,
    unproved: usize,
    /// The smallest relative float slack `(stored - (image + own)) / (image + own)` over the
    /// unproved entries, with its set and vertex.
    shortfall: (f64, usize, usize),
}

/// Prove every stored `rho_{k,j}` an upper bound of the exact
/// `||L_k' Phi_j D_p^(1/2)|| + ||L_k' D_p^(1/2)||` ([`prove_pred_radius`]; formation errors
/// as in [`prove_family_margin`]). A set that is not positive definite is unproved.
fn prove_stored_radii(
    f: &FamilyRecord,
    fs: &FamilyScaled,
    sc: &Scaled,
    d_p_hat: &Mat,
) -> RadiiProof {
    let bs = BoundedScaled::new(f, sc);
    let d_p = Bounded::rounded(d_p_hat.clone(), 3);
    let mut out = RadiiProof {
        shortfall: (f64::INFINITY, 0, 0),
        ..RadiiProof::default()
    };
    for (k, stored) in f.pred_radii.iter().enumerate() {
        let (images, own) = match &fs.l[k] {
            Some(l) => pred_radius_terms(l, &sc.a, d_p_hat),
            None => (vec![f64::NAN; sc.a.len()], f64::NAN),
        };
        for (j, (&s, &image)) in stored.iter().zip(&images).enumerate() {
            out.total += 1;
            if prove_pred_radius(&bs.p[k], &bs.a[j], &d_p, s, image, own) {
                continue;
            }
            out.unproved += 1;
            let t = image + own;
            let rel = (s - t) / t.abs().max(f64::MIN_POSITIVE);
            if rel.is_nan() || rel < out.shortfall.0 {
                out.shortfall = (if rel.is_nan() { f64::NEG_INFINITY } else { rel }, k, j);
            }
        }
    }
    out
}

/// The rigorous proof of the float margin `target` ([`prove_predictive_margin`]) from
/// the stored sets, gains, vertices ([`BoundedScaled`]) and the radii `rho` the controller
/// uses (the stored ones; the recomputed ones when none are stored).
fn prove_family_margin(
    f: &FamilyRecord,
    fs: &FamilyScaled,
    sc: &Scaled,
    rho: &[Vec<f64>],
    gauges: &[Vec<f64>],
    target: u32,
) -> MarginProof {
    let bs = BoundedScaled::new(f, sc);
    let inputs = (1..fs.p.len()).all(|k| fs.copy[k] || prove_input(&bs.p[k], &bs.k[k], sc));
    let data = MarginData {
        p: &bs.p,
        k: &bs.k,
        a: &bs.a,
        b: &bs.b,
    };
    let terms = step_terms(gauges, rho);
    prove_predictive_margin(&data, &terms, target, &|k| fs.repeated_step(k), inputs)
}
