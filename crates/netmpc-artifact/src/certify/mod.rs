//! Solver-free certificates: re-check every claim of a design (`netmpc verify`).
//!
//! "Certify, don't trust": every LMI of the offline phase is rebuilt here from the numbers
//! stored in the artifact, with plain nalgebra (symmetric eigenvalues, Cholesky), without
//! an SDP solver and without the synthesis code. Margins are evaluated in the scaled
//! coordinates the SDPs were solved in ([`coords`]) and normalised so that they are
//! comparable. Claim names and statuses are documented in `docs/design-format.md`.
//!
//! What is checked:
//! - terminal laws (docs/theory.md §2, "Terminal laws"): [`terminal`];
//! - one-step controllable sequences (paper 3.2, docs/theory.md §3, "One-step controllable sequences"): [`sequence`];
//! - delay tightening, Proposition 1: [`radii`];
//! - conditions (21)-(24) and `T_sup` (docs/theory.md §6, "Online phase"): [`conditions`];
//! - the prediction-error bound and the predictive margins (`docs/theory.md` §8, "Delay
//!   compensation"): [`prediction`] (formulas), [`prediction_checks`], [`prediction_proof`]
//!   (the rigorous proof of the margin);
//! - the terminal window check (decrease and window input rows on `z = [x(t); ..; x(t-h)]`,
//!   docs/theory.md §11, "The terminal window check"): [`window`];
//! - the LK window sequence of a family (`sequence = "lk"`, docs/theory.md §12, "LK window
//!   sequences"): [`window_sequence`];
//! - sampled one-step feasibility and terminal simulations (empirical): [`sampling`].
pub mod analytic;
pub mod conditions;
pub mod containment;
pub mod coords;
pub mod eig;
pub mod prediction;
pub mod prediction_checks;
pub mod prediction_proof;
pub mod radii;
pub mod report;
pub mod rigorous;
pub mod sampling;
pub mod sequence;
pub mod structure;
pub mod terminal;
pub mod window;
pub mod window_sequence;

pub use report::{CertReport, CertifySettings, Check, ClaimMismatch};

use crate::artifact::{DesignArtifact, FamilyId};
use crate::model::InputSet;
use coords::Scaled;
use sequence::FamilyScaled;

/// Re-check a design. Never panics on a malformed artifact: structural problems are
/// reported as a violated `structure` check.
pub fn certify(a: &DesignArtifact, s: &CertifySettings) -> CertReport {
    let mut checks = Vec::new();
    if let Err(msg) = a
        .check_structure()
        .and_then(|_| check_input(a))
        .and_then(|_| structure::check_scalars(a))
    {
        checks.push(Check::certified("structure", false, -1.0, msg));
        return CertReport { checks };
    }
    let (sc, scaling) = Scaled::new(a);
    if let Err(msg) = scaling {
        checks.push(Check::certified("structure", false, -1.0, msg));
        return CertReport { checks };
    }
    let dd = FamilyScaled::new(FamilyId::Dd, &a.dd, &sc);
    let iod = FamilyScaled::new(FamilyId::Iod, &a.iod, &sc);
    for fs in [&dd, &iod] {
        let f = a.family(fs.id);
        let (tc, lyap) = terminal::check_terminal(a, fs.id, &sc, s);
        checks.extend(tc);
        if let Some(l) = lyap {
            checks.push(sampling::check_terminal_sim(a, fs.id, &l, s));
        }
        checks.extend(sequence::check_sequence(f, fs, &sc, s));
        checks.extend(radii::check_radii(f, fs, &sc, s));
        checks.extend(sampling::check_boundary(fs, &sc, s));
        checks.extend(window_sequence::check_window_sequence(a, fs.id, &sc, s));
    }
    checks.extend(conditions::check_conditions(a, &dd, &iod, &sc, s));
    checks.extend(prediction_checks::check_prediction(a, [&dd, &iod], &sc, s));
    checks.extend(check_performance(a));
    CertReport { checks }
}

/// Largest relative difference between the stored performance gain and the recomputed one.
pub const PERFORMANCE_GAIN_TOL: f64 = 1e-8;

/// `performance.gain`: the stored `K_p` is the LQ gain of the model's vertex mean with the
/// stored weights, recomputed here (docs/theory.md §8, "Delay compensation", paragraph
/// "The performance gain in T_0"). What the gain does online is certified per command.
fn check_performance(a: &DesignArtifact) -> Option<Check> {
    let pf = a.performance.as_ref()?;
    let w = crate::model::CostWeights {
        qc: pf.qc.clone(),
        rc: pf.rc.clone(),
    };
    Some(
        match crate::dare::performance_gain(&a.model.vertices, a.model.sampling_time, &w) {
            Ok(r) if r.gain.shape() == pf.gain.shape() => {
                let rel = (&r.gain - &pf.gain).norm() / r.gain.norm().max(1e-300);
                Check::certified(
                    "performance.gain",
                    rel <= PERFORMANCE_GAIN_TOL,
                    PERFORMANCE_GAIN_TOL - rel,
                    format!(
                        "K_p is the LQ gain of the vertex-mean model with T_c diag(qc), T_c diag(rc): relative difference {rel:.2e} to the recomputed gain (at most {PERFORMANCE_GAIN_TOL:.0e})"
                    ),
                )
            }
            Ok(r) => Check::certified(
                "performance.gain",
                false,
                -1.0,
                format!(
                    "K_p is {}x{}, the recomputed LQ gain {}x{}",
                    pf.gain.nrows(),
                    pf.gain.ncols(),
                    r.gain.nrows(),
                    r.gain.ncols()
                ),
            ),
            Err(e) => Check::certified(
                "performance.gain",
                false,
                -1.0,
                format!("the LQ gain cannot be recomputed: {e}"),
            ),
        },
    )
}

/// The input set must match the input dimension and be positive.
fn check_input(a: &DesignArtifact) -> Result<(), String> {
    let m = a.model.vertices[0].g.ncols();
    match &a.model.input {
        InputSet::Box { u_max } => {
            if u_max.len() != m {
                return Err(format!(
                    "model.input.u_max has {} entries, expected {m}",
                    u_max.len()
                ));
            }
            if u_max.iter().any(|v| !v.is_finite() || *v <= 0.0) {
                return Err("model.input.u_max must be finite and positive".into());
            }
        }
        InputSet::Ball { u_radius } => {
            if !u_radius.is_finite() || *u_radius <= 0.0 {
                return Err("model.input.u_radius must be finite and positive".into());
            }
        }
    }
    if a.model.x_max.iter().any(|v| !v.is_finite() || *v <= 0.0) {
        return Err("model.x_max must be finite and positive".into());
    }
    Ok(())
}
