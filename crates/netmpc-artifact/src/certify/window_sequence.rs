//! Solver-free certificate of a stored LK window sequence (`families.dd.window`,
//! docs/theory.md §12, "LK window sequences"). Every property is *proved* for the stored
//! numbers with the rigorous machinery of [`super::rigorous`] (no eigenvalue at a
//! tolerance decides a claim); the floating-point gauges of
//! [`super::window::lk_step_gauges`] are only reported as margins.
//!
//! For the window `z = [x(t); ...; x(t-h)]`, `E_b z = x(t-b)`, the scaled data
//! `M_hat_i = D M_i D`, `D = blockdiag(S)`, `K_hat_i = K_i S`, and every vertex `j` and
//! delay `tau <= h`, with `A = A_{j,tau}(K_i)` (window map, [`super::window::window_map`]):
//!
//! - **decrease** (step `i >= 1`): `M_i - A'M_{i-1}A > 0`, so `z'M_i z <= 1` implies
//!   `V_{i-1}(A z) < 1`; step `0` (the terminal): `M_0 - A(K_0)'M_0 A(K_0) > 0`, so
//!   `{V_0 <= 1}` is invariant. Vertex mixes are covered by matrix convexity
//!   (docs/theory.md §11, "The terminal window check", "Decrease");
//! - **input**: `M_i - (K_i E_tau)'(K_i E_tau) / ubar_l^2 > 0` per row (box) or with
//!   `r^2` (ball): `K_i x(t - tau) in U` on `{V_i <= 1}`;
//! - **X_op**: `M_i - E_b'e_k e_k'E_b / xbar_k^2 > 0` for every sample `b` and state `k`.
//!
//! The family's **certified window delay margin** is the largest `t <= h` such that the
//! terminal and every stored step pass all three for every `tau <= t`.
use super::coords::Scaled;
use super::report::{CertifySettings, Check};
use super::rigorous::{prove_pd, Bounded};
use super::sequence::{input_weights, inv_sq, prove_rows_inside};
use crate::artifact::{DesignArtifact, FamilyId};
use crate::matrix::Mat;
use crate::window_record::WindowSequenceRecord;

/// Per step `i` (0 = terminal): which delays pass every proof, and the float gauges.
#[derive(Clone, Debug, PartialEq)]
pub struct StepProof {
    /// `decrease[tau]`: the decrease proved for every vertex at delay `tau`.
    pub decrease: Vec<bool>,
    /// `input[tau]`: the window input rows proved at `tau`.
    pub input: Vec<bool>,
    /// X_op rows proved (delay-independent).
    pub xop: bool,
    /// Largest `z'A'M_{i-1}Az / z'M_i z` over vertices and delays (float).
    pub decrease_gauge: f64,
    /// Largest squared input gauge over delays (float).
    pub input_gauge_sq: f64,
    /// Largest squared X_op gauge of a window sample (float).
    pub xop_gauge_sq: f64,
}

impl StepProof {
    /// Largest `t` with every `tau <= t` passing (and X_op); `None` when `tau = 0` fails.
    pub fn margin(&self) -> Option<usize> {
        if !self.xop {
            return None;
        }
        self.decrease
            .iter()
            .zip(&self.input)
            .take_while(|(d, i)| **d && **i)
            .count()
            .checked_sub(1)
    }
}

/// The whole sequence: one [`StepProof`] per stored set and the certified margin.
#[derive(Clone, Debug, PartialEq)]
pub struct WindowSequenceProof {
    pub h: usize,
    pub steps: Vec<StepProof>,
    /// Largest `t` such that the terminal and every step pass for every `tau <= t`.
    pub delay_margin: Option<usize>,
}

/// `D M D` with `D = blockdiag(S, ..., S)` (two roundings per entry).
fn window_shape(sc: &Scaled, m: &Mat) -> Bounded {
    let n = sc.n;
    let v = Mat::from_fn(m.nrows(), m.ncols(), |r, c| {
        m[(r, c)] * sc.s[r % n] * sc.s[c % n]
    });
    Bounded::rounded(v, 2)
}

/// The window map `A_{j,tau}(K)` from bounded `A_hat_j` and `B_hat_j K_hat` (the
/// shift rows are exact identities).
fn window_map_bounded(a: &Bounded, bk: &Bounded, h: usize, tau: usize) -> Bounded {
    let n = a.v.nrows();
    let nn = n * (h + 1);
    let mut v = Mat::zeros(nn, nn);
    let mut e = Mat::zeros(nn, nn);
    let (d0, dt) = if tau == 0 {
        (a.add(bk), None)
    } else {
        (a.clone(), Some(bk))
    };
    v.view_mut((0, 0), (n, n)).copy_from(&d0.v);
    e.view_mut((0, 0), (n, n)).copy_from(&d0.e);
    if let Some(bk) = dt {
        v.view_mut((0, tau * n), (n, n)).copy_from(&bk.v);
        e.view_mut((0, tau * n), (n, n)).copy_from(&bk.e);
    }
    for blk in 1..=h {
        v.view_mut((blk * n, (blk - 1) * n), (n, n))
            .fill_with_identity();
    }
    Bounded { v, e }
}

/// The selector `E_b` as exact data.
fn selector_b(n: usize, h: usize, b: usize) -> Bounded {
    Bounded::exact(&super::window::selector(n, h, b))
}

/// Prove step `i` (`m_prev = M_{i-1}`, or `M_0` itself for the terminal).
fn prove_step(
    sc: &Scaled,
    a: &[Bounded],
    b: &[Bounded],
    m_prev: &Mat,
    m_i: &Mat,
    k_i: &Mat,
    h: usize,
) -> StepProof {
    let n = sc.n;
    let (mp, mi) = (window_shape(sc, m_prev), window_shape(sc, m_i));
    let k = Bounded::rounded(sc.gain(k_i), 1);
    let (w, sep) = input_weights(sc);
    let (mut decrease, mut input) = (Vec::with_capacity(h + 1), Vec::with_capacity(h + 1));
    for tau in 0..=h {
        let dec = a.iter().zip(b).all(|(aj, bj)| {
            let am = window_map_bounded(aj, &bj.mul(&k), h, tau);
            prove_pd(&mi.sub(&am.transpose().mul(&mp).mul(&am))).proved
        });
        let ke = k.mul(&selector_b(n, h, tau));
        decrease.push(dec);
        input.push(prove_rows_inside(&mi, &ke, &w, sep));
    }
    let xw: Vec<(f64, f64)> = sc.xbar.iter().map(|x| inv_sq(*x, f64::EPSILON)).collect();
    let xop = (0..=h).all(|blk| prove_rows_inside(&mi, &selector_b(n, h, blk), &xw, true));
    let (av, bv): (Vec<Mat>, Vec<Mat>) = (sc.a.clone(), sc.b.clone());
    let (dec, inp, xg) = super::window::lk_step_gauges(&mp.v, &mi.v, &k.v, &av, &bv, sc, h)
        .map_or((f64::NAN, f64::NAN, f64::NAN), |g| (g.0, g.1, g.2));
    StepProof {
        decrease,
        input,
        xop,
        decrease_gauge: dec,
        input_gauge_sq: inp,
        xop_gauge_sq: xg,
    }
}

/// Prove every stored step of `w` (structure already checked).
pub fn prove_sequence(w: &WindowSequenceRecord, sc: &Scaled) -> WindowSequenceProof {
    let h = w.h as usize;
    let a: Vec<Bounded> =
        sc.a.iter()
            .map(|a| Bounded::rounded(a.clone(), 2))
            .collect();
    let b: Vec<Bounded> =
        sc.b.iter()
            .map(|b| Bounded::rounded(b.clone(), 1))
            .collect();
    let mut steps = Vec::with_capacity(w.sets.len());
    for i in 0..w.sets.len() {
        let prev = &w.sets[i.saturating_sub(1)];
        steps.push(prove_step(sc, &a, &b, prev, &w.sets[i], &w.gains[i], h));
    }
    let delay_margin = steps
        .iter()
        .map(StepProof::margin)
        .try_fold(h, |acc, m| m.map(|m| acc.min(m)));
    WindowSequenceProof {
        h,
        steps,
        delay_margin,
    }
}

/// The claims of family `id`'s window sequence (none when it has none):
/// `F.window.step{i}.decrease`, `.input`, `.xop` for `i = 0..N` (0: the window terminal)
/// and `F.window.margin`, the certified window delay margin.
pub fn check_window_sequence(
    a: &DesignArtifact,
    id: FamilyId,
    sc: &Scaled,
    _s: &CertifySettings,
) -> Vec<Check> {
    let Some(w) = a.family(id).window.as_ref() else {
        return Vec::new();
    };
    let pre = format!("{}.window", id.as_str());
    let proof = prove_sequence(w, sc);
    let h = proof.h;
    let mut out = Vec::new();
    for (i, st) in proof.steps.iter().enumerate() {
        let (what, entry) = if i == 0 {
            (
                "M_0 - A_(j,tau)(K_0)' M_0 A_(j,tau)(K_0) > 0: {V_0 <= 1} is invariant".to_string(),
                "any window with V_0 <= 1".to_string(),
            )
        } else {
            (
                format!("M_{i} - A_(j,tau)(K_{i})' M_{} A_(j,tau)(K_{i}) > 0: one step maps {{V_{i} <= 1}} into {{V_{} < 1}}", i - 1, i - 1),
                format!("any window with V_{i} <= 1"),
            )
        };
        let per_tau = |v: &[bool]| {
            v.iter()
                .enumerate()
                .map(|(t, p)| format!("{t}:{}", if *p { "proved" } else { "FAILED" }))
                .collect::<Vec<_>>()
                .join(", ")
        };
        out.push(Check::certified(
            format!("{pre}.step{i}.decrease"),
            st.decrease.iter().all(|p| *p),
            1.0 - st.decrease_gauge,
            format!(
                "entry: {entry}; {what}, every vertex j and delay tau = 0..{h} (rigorous Cholesky proof per tau: [{}]); float gauge {:.7}, margin = 1 - gauge",
                per_tau(&st.decrease),
                st.decrease_gauge
            ),
        ));
        out.push(Check::certified(
            format!("{pre}.step{i}.input"),
            st.input.iter().all(|p| *p),
            1.0 - st.input_gauge_sq,
            format!(
                "entry: {entry}; K_{i} x(t - tau) in U for every tau = 0..{h} (window input rows M_{i} - (K_{i} E_tau)'(K_{i} E_tau)/ubar^2 > 0, rigorous per tau: [{}]); margin = 1 - max gauge^2",
                per_tau(&st.input)
            ),
        ));
        out.push(Check::certified(
            format!("{pre}.step{i}.xop"),
            st.xop,
            1.0 - st.xop_gauge_sq,
            format!(
                "every window sample x(t - b), b = 0..{h}, of {{V_{i} <= 1}} lies in X_op (rigorous); margin = 1 - max gauge^2"
            ),
        ));
    }
    let n_steps = proof.steps.len() - 1;
    let stopped = w
        .stopped
        .as_ref()
        .map(|s| {
            format!(
                "; the sequence stopped after {n_steps} of {} steps: {s}",
                w.requested_steps
            )
        })
        .unwrap_or_default();
    out.push(match proof.delay_margin {
        Some(hm) => Check::certified(
            format!("{pre}.margin"),
            true,
            hm as f64,
            format!(
                "certified window delay margin {hm} of h = {h} (margin field = the margin in samples): from any window with V_i <= 1, i <= {n_steps}, and any delays in [0, {hm}] and vertex mix, the countdown V_i -> V_(i-1) -> ... -> V_0 holds, every input lies in U and every sample in X_op{stopped}"
            ),
        ),
        None => Check::certified(
            format!("{pre}.margin"),
            false,
            -1.0,
            format!("no delay margin: some stored step fails at tau = 0 (see {pre}.step*){stopped}"),
        ),
    });
    out
}
