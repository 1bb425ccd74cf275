//! Turning a terminal synthesis into the family's terminal record and `T_0` (scaled
//! `W_0`, gain `K_0`), docs/theory.md §2, "Terminal laws" "What is invariant".
use super::linalg::inv_spd;
use super::scaling::Scaled;
use super::terminal_dd::DdSolution;
use super::terminal_iod::RazSolution;
use crate::artifact::{TerminalCertificate, TerminalRecord};
use crate::matrix::Mat;

/// A terminal law ready for the sequence.
#[derive(Clone, Debug)]
pub struct Terminal {
    /// `W_0` (scaled) of `T_0`.
    pub w0: Mat,
    /// `K_0` (scaled).
    pub k0: Mat,
    pub record: TerminalRecord,
    /// Smallest LMI margin of the terminal SDP (solver-independent re-evaluation).
    pub margin: f64,
    /// Delay `h` of the synthesis.
    pub h: u32,
    /// `eps` of a descriptor synthesis.
    pub eps: Option<f64>,
    pub dd: Option<DdSolution>,
}

/// Relative shrink of `T_0` inside the certified level set (`W_0` times `1 - T0_SHRINK`),
/// so that `verify` proves `T_0 ⊆ {V <= 1}` with a rounding-error bound instead of
/// finding the two equal to the last bit (docs/theory.md §5, "Rigorous certificates").
pub const T0_SHRINK: f64 = 1e-9;

/// DD construction: `T_0 = E(P + h S)`, the LK level set `{V <= 1}` of a constant history
/// (shrunk by [`T0_SHRINK`]).
pub fn from_dd(sc: &Scaled, sol: &DdSolution, construction: &str) -> Option<Terminal> {
    let lk0 = &sol.p + &sol.s * (sol.h as f64);
    let w0 = inv_spd(&lk0)? * (1.0 - T0_SHRINK);
    let record = TerminalRecord {
        construction: construction.into(),
        delay: sol.h,
        lk_p: Some(sc.p_to_orig(&sol.p)),
        lk_s: Some(sc.p_to_orig(&sol.s)),
        lk_r: Some(sc.p_to_orig(&sol.r)),
        eps: Some(sol.eps),
        t0_choice: format!(
            "P + h S (h = {}), shrunk by 1e-9 relative: E(P + h S) is the level set {{V <= 1}} of the descriptor LK \
             functional for a constant initial history, which the functional keeps invariant \
             (V non-increasing for every delay in [0, h] and every vertex). Invariance is \
             certified for the LK functional, not for the state ellipsoid: the claim that the \
             state stays in T_0 is certified for constant-history entry and empirical otherwise.",
            sol.h
        ),
        certificate: TerminalCertificate::DescriptorLk {
            h: sol.h,
            eps: sol.eps,
            q: sol.q.clone(),
            pb: sol.pb.clone(),
            sb: sol.sb.clone(),
            rb: sol.rb.clone(),
            s12b: sol.s12b.clone(),
            y: sol.y.clone(),
        },
    };
    Some(Terminal {
        w0,
        k0: sol.k.clone(),
        record,
        margin: sol.margin,
        h: sol.h,
        eps: Some(sol.eps),
        dd: Some(sol.clone()),
    })
}

/// Razumikhin construction: `T_0 = E(Q^-1)`.
pub fn from_razumikhin(sc: &Scaled, sol: &RazSolution, h: u32) -> Option<Terminal> {
    let qi = inv_spd(&sol.q)?;
    let k0 = &sol.y * &qi;
    let record = TerminalRecord {
        construction: "iod-razumikhin".into(),
        delay: h,
        lk_p: None,
        lk_s: None,
        lk_r: None,
        eps: None,
        t0_choice: format!(
            "Q^-1 (shrunk by 1e-9 relative): E(Q^-1) is invariant under u = K x(t - tau) for every delay (Razumikhin/Halanay, \
             lambda = {}, alpha = {})",
            sol.lambda, sol.alpha
        ),
        certificate: TerminalCertificate::Razumikhin {
            lambda: sol.lambda,
            alpha: sol.alpha,
            q: sol.q.clone(),
            y: sol.y.clone(),
        },
    };
    let _ = sc;
    Some(Terminal {
        w0: &sol.q * (1.0 - T0_SHRINK),
        k0,
        record,
        margin: sol.margin,
        h,
        eps: None,
        dd: None,
    })
}
