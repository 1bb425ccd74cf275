//! The prediction-error bound of the delay-compensated mode (`docs/theory.md`, "Delay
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
//!    point) and a regularisation `D + eps I` is then chosen on a grid to minimise
//!    `trace(D_p) = gamma^2 trace(D)` (a flat `D` can make `gamma` huge).
//! 2. [`attach`]: `gamma`, `D_p`, every `rho_{k,j}` and the certified predictive margin of
//!    each family, computed from the stored matrices with the solver-free formulas of
//!    `certify::prediction`, so the stored numbers are exactly what `netmpc verify`
//!    recomputes.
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
const EPS_GRID: [f64; 10] = [0.0, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1.0];

/// The offline bound before it is attached to an artifact.
#[derive(Clone, Debug)]
pub struct PredictionBound {
    /// `nominal`, `a_nom`, `b_nom`, `d_shape`, `a_max` (original coordinates); `gamma`
    /// and `d_p` are filled by [`attach`].
    pub record: PredictionRecord,
    /// The relative regularisation chosen from the grid.
    pub eps_rel: f64,
    /// `true` when U is a ball and its bounding box was covered.
    pub ball_boxed: bool,
    pub solves: Vec<SolveRecord>,
}

/// Why no bound was computed (the design is written without it).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PredictionFailure {
    #[error("{step}: SDP ended with status {status}")]
    Sdp { step: String, status: String },
    #[error("gamma is not finite for every regularisation of D (D not positive definite)")]
    Gamma,
    #[error("a stored set is not positive definite: some rho_{{k,j}} is not finite")]
    Radii,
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
    let a_max = model.network.mati + model.network.tau_c_max;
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
    let best = EPS_GRID
        .iter()
        .filter_map(|&e| {
            let d = &cov.d_hat + Mat::identity(n, n) * (e * unit);
            let g = gamma(&a_hat, &d, a_max)?;
            Some((g * g * d.trace(), e, d))
        })
        .min_by(|x, y| x.0.total_cmp(&y.0));
    let Some((_, eps_rel, d_hat)) = best else {
        return Err((PredictionFailure::Gamma, cov.solves));
    };
    Ok(PredictionBound {
        record: PredictionRecord {
            nominal: "vertex_mean".into(),
            a_nom,
            b_nom,
            d_shape: sc.w_to_orig(&d_hat),
            gamma: f64::NAN,
            a_max,
            d_p: Mat::zeros(n, n),
        },
        eps_rel,
        ball_boxed,
        solves: cov.solves,
    })
}

/// Step 2: attach the bound to a finished artifact: `gamma` and `D_p` from the stored
/// `d_shape` and `a_nom`, then each family's `pred_radii` and
/// `certified_predictive_margin`. Returns the two margins (DD, IOD), or
/// [`PredictionFailure::Gamma`] (the artifact is then left without a bound).
pub fn attach(
    a: &mut DesignArtifact,
    mut rec: PredictionRecord,
    tol: f64,
) -> Result<[PredictiveMargin; 2], PredictionFailure> {
    let (sc, _) = CertScaled::new(a);
    let d_hat = sym(&sc.cov(&rec.d_shape));
    let g = gamma(&sc.state_map(&rec.a_nom), &d_hat, rec.a_max)
        .filter(|g| g.is_finite())
        .ok_or(PredictionFailure::Gamma)?;
    rec.gamma = g;
    rec.d_p = &rec.d_shape * (g * g);
    let d_p_hat = sym(&sc.cov(&rec.d_p));
    let margins = [FamilyId::Dd, FamilyId::Iod].map(|id| {
        let fs = FamilyScaled::new(id, a.family(id), &sc);
        let rho = family_pred_radii(&fs, &sc, &d_p_hat);
        let (gauges, input_ok) = step_gauges(&fs, &sc, tol);
        let pm = predictive_margin(&gauges, &rho, rec.a_max, input_ok);
        (rho, pm)
    });
    let [(rho_dd, m_dd), (rho_iod, m_iod)] = margins;
    if rho_dd
        .iter()
        .chain(&rho_iod)
        .flatten()
        .any(|r| !r.is_finite())
    {
        return Err(PredictionFailure::Radii);
    }
    a.dd.pred_radii = rho_dd;
    a.dd.certified_predictive_margin = m_dd.margin;
    a.iod.pred_radii = rho_iod;
    a.iod.certified_predictive_margin = m_iod.margin;
    a.prediction = Some(rec);
    Ok([m_dd, m_iod])
}
