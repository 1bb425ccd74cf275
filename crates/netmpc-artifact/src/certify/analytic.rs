//! A small design whose every certificate is known in closed form, used by the
//! certificate tests, the `verify` CLI tests and as the example of
//! `docs/design-format.md`. It is **not** produced by the synthesis.
//!
//! Plant: `n = 2`, `m = 1`, two vertices `Phi_j = a_j I` with `a = (0.2, 0.3)`,
//! `G_j = [0; 0.1]`, `|u| <= 1`, `X_op = [-10, 10]^2`, scaling `S = diag(10, 10)`,
//! `mati = 5`, `tau_c_max = 1`, `tau_max = 2`. All gains are zero, so every set is a
//! disc `E(I / w_i)` and every margin is a ratio of radii:
//! - DD terminal: descriptor LK certificate at `h = 2`, `eps = 1`, `Q = I`,
//!   `Pb = 1.75 I`, `Sb = 0.5 I`, `Rb = 0.01 I`, `S12b = 0`, `Y = 0` (scaled);
//!   `T_0 = E(P + h S)`; global increment model with `D = 130 I`, `h_d = 1`, so
//!   `r_{k,j} = a_j sqrt(130 / w_k)`.
//! - IOD terminal: Razumikhin certificate `lambda = alpha = 0.5`, `Q = 0.01 I` (scaled),
//!   so `T_0 = E(I)`; free increment model, `h_d = 1`, so `r_{k,j} = a_j (1 - a_j)`.
//! - Each next set is the largest disc the step allows, `w_{k+1} = min_j (c_j/a_j)^2 w_k`,
//!   shrunk by `1e-6`, and capped at `X_op` (`w <= 100 (1 - 1e-6)`): like a max-det
//!   synthesis, every set is tight on one constraint, so tampering breaks a check.
use crate::artifact::*;
use crate::matrix::Mat;
use crate::model::{IncrementModel, InputSet, Vertex};

const A: [f64; 2] = [0.2, 0.3];
const SHRINK: f64 = 1e-6;
const RADIUS_PAD: f64 = 1e-7;
const W_CAP: f64 = 100.0 * (1.0 - SHRINK);

fn eye(s: f64) -> Mat {
    Mat::identity(2, 2) * s
}

/// Discs `w_0..w_N` and radii of a sequence, from `w_0` and the per-vertex radius rule.
fn sequence(
    w0: f64,
    n_steps: usize,
    radius: impl Fn(f64, f64) -> f64,
) -> (Vec<f64>, Vec<Vec<f64>>) {
    let mut w = vec![w0];
    let mut radii = Vec::new();
    for k in 0..=n_steps {
        let r: Vec<f64> = A.iter().map(|&a| radius(a, w[k]) + RADIUS_PAD).collect();
        if k < n_steps {
            let growth = A
                .iter()
                .zip(&r)
                .map(|(a, r)| ((1.0 - r) / a).powi(2))
                .fold(f64::INFINITY, f64::min);
            w.push((growth * w[k] * (1.0 - SHRINK)).min(W_CAP));
        }
        radii.push(r);
    }
    (w, radii)
}

fn family(
    w: Vec<f64>,
    radii: Vec<Vec<f64>>,
    delay_bound: u32,
    increment_model: IncrementModel,
    increment_shape: Option<Mat>,
    terminal: TerminalRecord,
) -> FamilyRecord {
    let zero = Mat::zeros(1, 2);
    FamilyRecord {
        gain: zero.clone(),
        sets: w.iter().map(|w| eye(1.0 / w)).collect(),
        gains: vec![zero; w.len()],
        radii,
        delay_bound,
        certified_delay_margin: 1,
        increment_model,
        increment_shape,
        synthesis_margin: SHRINK,
        terminal,
        pred_radii: Vec::new(),
        certified_predictive_margin: 0,
        copies: Vec::new(),
        window: None,
    }
}

/// The analytic design with `n_steps` sets per family after the terminal one
/// (`n_steps >= 3`). Its `claims` are filled by [`super::certify`].
pub fn analytic_design(n_steps: usize) -> DesignArtifact {
    let vertices = A
        .iter()
        .map(|&a| Vertex {
            phi: eye(a),
            g: Mat::from_row_slice(2, 1, &[0.0, 0.1]),
        })
        .collect();
    // DD: descriptor certificate in scaled coordinates, S = 10 I.
    let (h, s2) = (2u32, 100.0);
    let (pb, sb, rb) = (1.75, 0.5, 0.01);
    let lk_p = eye(pb / s2);
    let lk_s = eye(sb / s2);
    let t0 = &lk_p + &lk_s * h as f64;
    let d = 130.0;
    let (w_dd, r_dd) = sequence(1.0 / t0[(0, 0)], n_steps, |a, w| a * (d / w).sqrt());
    let dd_term = TerminalRecord {
        construction: "dd-descriptor-lk".into(),
        delay: h,
        lk_p: Some(lk_p),
        lk_s: Some(lk_s),
        lk_r: Some(eye(rb / s2)),
        eps: Some(1.0),
        t0_choice: "P + h S".into(),
        certificate: TerminalCertificate::DescriptorLk {
            h,
            eps: 1.0,
            q: eye(1.0),
            pb: eye(pb),
            sb: eye(sb),
            rb: eye(rb),
            s12b: Mat::zeros(2, 2),
            y: Mat::zeros(1, 2),
        },
    };
    // IOD: Razumikhin, P_0 = I (original) = 100 I (scaled), Q = 0.01 I.
    let (w_iod, r_iod) = sequence(1.0, n_steps, |a, _| a * (1.0 - a));
    let iod_term = TerminalRecord {
        construction: "iod-razumikhin".into(),
        delay: 4,
        lk_p: None,
        lk_s: None,
        lk_r: None,
        eps: None,
        t0_choice: "inv(Q)".into(),
        certificate: TerminalCertificate::Razumikhin {
            lambda: 0.5,
            alpha: 0.5,
            q: eye(0.01),
            y: Mat::zeros(1, 2),
        },
    };
    // T_sup: smallest IOD set containing a_max^2 max(w_0^DD, w_0^IOD).
    let need = 0.09 * w_dd[0].max(w_iod[0]);
    let tsup = w_iod.iter().position(|w| *w >= need).unwrap_or(n_steps);
    let mut art = DesignArtifact {
        schema: SCHEMA.into(),
        model: ModelRecord {
            name: "analytic".into(),
            vertices,
            input: InputSet::Box { u_max: vec![1.0] },
            x_max: vec![10.0, 10.0],
            network: NetworkRecord {
                mati: 5,
                tau_c_max: 1,
            },
            sampling_time: 0.1,
            robot: None,
            state_scaling: vec![10.0, 10.0],
            signals: Default::default(),
        },
        tau_max: 2,
        dd: family(w_dd, r_dd, 2, IncrementModel::Global, Some(eye(d)), dd_term),
        iod: family(w_iod, r_iod, 4, IncrementModel::Free, None, iod_term),
        t_sup: TSup {
            family: FamilyId::Iod,
            index: tsup,
        },
        prediction: None,
        performance: None,
        claims: Vec::new(),
        solves: Vec::new(),
        generator: "netmpc-design certify::analytic".into(),
    };
    art.dd.copies = art.dd.detect_copies();
    art.iod.copies = art.iod.detect_copies();
    art.claims =
        super::certify(&art, &super::CertifySettings::default().with_samples(200)).to_claims();
    art
}
