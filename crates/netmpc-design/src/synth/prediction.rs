//! The prediction-error bound of the delay-compensated mode (`docs/theory.md` §7, "Delay
//! compensation: the prediction-error bound").
//!
//! The controller predicts `x_hat` from a measurement of age `a` with the nominal model
//! `A_nom = mean_j Phi_j`, `B_nom = mean_j G_j` and the inputs it knows were applied. The
//! error `e = x - x_hat` obeys `e(k+1) = A_nom e(k) + w(k)` with
//! `w(k) = (A(alpha) - A_nom) x(k) + (B(alpha) - B_nom) u(k)` in `conv_j S_j`,
//! `S_j = (Phi_j - A_nom) X_op + (G_j - B_nom) U`, while `x(k) ∈ X_op`, `u(k) ∈ U`, the
//! applied inputs are exactly known and the PLDI holds. If `E(D)` contains every `S_j`,
//! `e_a = sum_{p<a} A_nom^p w(p) ∈ a conv(U_{p<a} A_nom^p E(D)) ⊆ a E(D_p)` with
//! `D_p = gamma^2 D`, `gamma = max_{p < a_max} ||D^(-1/2) A_nom^p D^(1/2)||_2`, for every
//! age `a <= a_max = mati + tau_c_max`.
//!
//! 1. `D`: the smallest-trace covering ellipsoid of the `S_j` ([`covering_ellipsoid`], the
//!    machinery of the global increment model; a ball U is covered through its bounding
//!    box). The `S_j` often do not span the state space (e.g. only the input gain is
//!    uncertain), so the SDP imposes `D >= 1e-9 s I` (`s` the squared size of the largest
//!    point), and candidates `D_0 + eps I` (a grid of `eps`, scaled coordinates) are
//!    offered: a flat `D` makes `gamma` huge, since `A_nom` turns the error out of the
//!    flat directions. Every candidate contains the `S_j`, so the choice is free.
//! 2. [`attach`]: per candidate, `gamma`, `D_p`, every `rho_{k,j}` and the certified
//!    predictive margin of each family, computed from the stored matrices with the
//!    solver-free formulas of `certify::prediction` (so the stored numbers are exactly
//!    what `netmpc verify` recomputes); the candidate with the largest margins, then the
//!    smallest largest `rho`, is stored.
use super::increment::{covering_ellipsoid, input_box, IncrementFailure, Zonotopes};
use super::scaling::Scaled;
use crate::artifact::{DesignArtifact, FamilyId, PredictionRecord, SolveRecord};
use crate::certify::coords::Scaled as CertScaled;
use crate::certify::eig::sym;
use crate::certify::prediction::{
    family_pred_radii, gamma, predictive_margin, step_gauges, vertex_mean, PredictiveMargin,
};
use crate::certify::sequence::FamilyScaled;
use crate::matrix::Mat;
use crate::model::Model;

/// Relative regularisations `eps / (trace(D_0) / n)` tried for `D = D_0 + eps I`.
const EPS_GRID: [f64; 11] = [
    0.0, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1.0, 10.0,
];

/// The offline bound before it is attached to an artifact.
#[derive(Clone, Debug)]
pub struct PredictionBound {
    /// `nominal`, `a_nom`, `b_nom`, `a_max` (original coordinates); `d_shape`, `gamma`
    /// and `d_p` are filled by [`attach`].
    pub record: PredictionRecord,
    /// `(eps_rel, D_0 + eps I)` for every relative regularisation of the grid (original
    /// coordinates; `eps = eps_rel trace(D_0_hat) / n` in scaled coordinates).
    pub candidates: Vec<(f64, Mat)>,
    /// `true` when U is a ball and its bounding box was covered.
    pub ball_boxed: bool,
    pub solves: Vec<SolveRecord>,
}

/// Why no bound was computed (the design is written without it).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PredictionFailure {
    #[error("{step}: SDP ended with status {status}")]
    Sdp { step: String, status: String },
    #[error("gamma or some rho_{{k,j}} is not finite for every regularisation of D (D or a stored set not positive definite)")]
    Gamma,
    #[error("the model has no vertices")]
    NoVertices,
}

/// Step 1: the nominal model, `D` and `a_max` (module doc).
pub fn prediction_bound(
    model: &Model,
    sc: &Scaled,
) -> Result<PredictionBound, (PredictionFailure, Vec<SolveRecord>)> {
    let (a_nom, b_nom) =
        vertex_mean(&model.vertices).ok_or((PredictionFailure::NoVertices, Vec::new()))?;
    let a_max = model.network.mati.saturating_add(model.network.tau_c_max);
    let l = sc.l() as f64;
    let a_hat = sc.a.iter().fold(Mat::zeros(sc.n(), sc.n()), |s, a| s + a) / l;
    let b_hat = sc.b.iter().fold(Mat::zeros(sc.n(), sc.m()), |s, b| s + b) / l;
    let maps: Vec<(Mat, Mat)> = (0..sc.l())
        .map(|j| (&sc.a[j] - &a_hat, &sc.b[j] - &b_hat))
        .collect();
    let (u_box, ball_boxed) = input_box(&model.input, sc.m());
    // Squared size of the largest point: a bound per coordinate, summed.
    let size: f64 = maps
        .iter()
        .map(|(mj, nj)| {
            (0..sc.n())
                .map(|r| {
                    let row: f64 = (0..sc.n())
                        .map(|c| mj[(r, c)].abs() * sc.xbar[c])
                        .sum::<f64>()
                        + (0..sc.m())
                            .map(|c| nj[(r, c)].abs() * u_box[c])
                            .sum::<f64>();
                    row * row
                })
                .sum::<f64>()
        })
        .fold(0.0, f64::max);
    let z = Zonotopes {
        maps,
        xbar: &sc.xbar,
        input: &model.input,
        label: "prediction error ellipsoid",
        floor: 1e-9 * size.max(1e-12),
    };
    let cov = covering_ellipsoid(&z, &model.options.solver).map_err(
        |IncrementFailure { status, step }| {
            (
                PredictionFailure::Sdp {
                    step,
                    status: status.as_str().into(),
                },
                Vec::new(),
            )
        },
    )?;
    let n = sc.n();
    let unit = cov.d_hat.trace() / n as f64;
    let candidates: Vec<(f64, Mat)> = EPS_GRID
        .iter()
        .map(|&e| {
            (
                e,
                sc.w_to_orig(&(&cov.d_hat + Mat::identity(n, n) * (e * unit))),
            )
        })
        .collect();
    Ok(PredictionBound {
        record: PredictionRecord {
            nominal: "vertex_mean".into(),
            a_nom,
            b_nom,
            d_shape: candidates[0].1.clone(),
            gamma: f64::NAN,
            a_max,
            d_p: Mat::zeros(n, n),
        },
        candidates,
        ball_boxed,
        solves: cov.solves,
    })
}

/// What [`attach`] chose and found.
#[derive(Clone, Debug)]
pub struct Attached {
    /// The relative regularisation chosen.
    pub eps_rel: f64,
    /// DD, IOD.
    pub margins: [PredictiveMargin; 2],
}

/// One evaluated regularisation of `D` in [`attach`].
struct Candidate {
    /// Sum of the two margins.
    score: u32,
    /// Largest `rho` of both families.
    worst: f64,
    eps_rel: f64,
    rec: PredictionRecord,
    rho: [Vec<Vec<f64>>; 2],
    margins: [PredictiveMargin; 2],
}

/// Step 2: attach the bound to a finished artifact. For every candidate `D`: `gamma` and
/// `D_p` from `D` and the stored `a_nom`, then each family's `rho_{k,j}` and certified
/// predictive margin; the candidate with the largest sum of margins, then the smallest
/// largest `rho`, is stored. [`PredictionFailure::Gamma`] when no candidate can be
/// evaluated (the artifact is then left without a bound).
pub fn attach(
    a: &mut DesignArtifact,
    b: &PredictionBound,
    tol: f64,
) -> Result<Attached, PredictionFailure> {
    let (sc, _) = CertScaled::new(a);
    let fams = [FamilyId::Dd, FamilyId::Iod].map(|id| FamilyScaled::new(id, a.family(id), &sc));
    let gauges = fams.each_ref().map(|fs| step_gauges(fs, &sc, tol));
    let a_nom_hat = sc.state_map(&b.record.a_nom);
    let mut best: Option<Candidate> = None;
    for (eps_rel, d_shape) in &b.candidates {
        let d_hat = sym(&sc.cov(d_shape));
        let Some(g) = gamma(&a_nom_hat, &d_hat, b.record.a_max).filter(|g| g.is_finite()) else {
            continue;
        };
        let mut rec = b.record.clone();
        rec.d_shape = d_shape.clone();
        rec.gamma = g;
        rec.d_p = d_shape * (g * g);
        let d_p_hat = sym(&sc.cov(&rec.d_p));
        let rho = fams
            .each_ref()
            .map(|fs| family_pred_radii(fs, &sc, &d_p_hat));
        let worst = rho.iter().flatten().flatten().fold(0.0f64, |m, r| {
            if r.is_finite() {
                m.max(*r)
            } else {
                f64::INFINITY
            }
        });
        if !worst.is_finite() {
            continue;
        }
        let pm = [0, 1].map(|i| predictive_margin(&gauges[i].0, &rho[i], rec.a_max, gauges[i].1));
        let score = pm[0].margin + pm[1].margin;
        let better = match &best {
            None => true,
            Some(c) => score > c.score || (score == c.score && worst < c.worst),
        };
        if better {
            best = Some(Candidate {
                score,
                worst,
                eps_rel: *eps_rel,
                rec,
                rho,
                margins: pm,
            });
        }
    }
    let Some(Candidate {
        eps_rel,
        rec,
        rho: [rho_dd, rho_iod],
        margins,
        ..
    }) = best
    else {
        return Err(PredictionFailure::Gamma);
    };
    a.dd.pred_radii = rho_dd;
    a.dd.certified_predictive_margin = margins[0].margin;
    a.iod.pred_radii = rho_iod;
    a.iod.certified_predictive_margin = margins[1].margin;
    a.prediction = Some(rec);
    Ok(Attached { eps_rel, margins })
}
