//! `[design] sequence = "lk"`: the LK window sequence of the DD family built by
//! `netmpc design` (docs/theory.md §12, "LK window sequences").
//!
//! 1. the fixed-gain window terminal `M_0` at `h = lk_delay` with the family's `K_0`
//!    ([`super::terminal_window`]); a failure is a design error naming `design.lk_delay`;
//! 2. LK steps `M_1..M_N` with gains `K_i` ([`super::sequence_lk::lk_step`]), each
//!    re-checked at once by the solver-free gauges
//!    ([`crate::certify::window::lk_step_gauges`]). A step whose solve fails, or whose
//!    gauges fail, ends the sequence there; the reason is stored in
//!    `WindowSequenceRecord::stopped` (like `growth_end`), not raised as an error.
//!
//! What certifies the stored sequence is `verify`
//! ([`crate::certify::window_sequence`]), not this module.
use super::linalg::inv_spd;
use super::scaling::Scaled;
use super::sdp::Kkt;
use super::sequence_lk::{lk_step, LkSequenceSpec, LkStep};
use super::terminal_window::{solve_window_terminal, WindowTerminalSpec};
use crate::artifact::SolveRecord;
use crate::matrix::Mat;
use crate::model::Model;
use crate::window_record::WindowSequenceRecord;

/// Strictness of the window terminal's decrease, `rho <= 1 - delta`, tried in this order
/// until the solver-free window check passes: at fast sampling the best contraction of
/// the terminal gain is about `4e-4` per step (a `2e-3` strictness made the robot's
/// window terminal infeasible at `h = 1`), and a strictness below the solver's error
/// (about `1e-6` there) returns a matrix that fails the check.
pub const WT_DELTAS: [f64; 4] = [2e-3, 1e-4, 2e-5, 5e-6];
/// Decrease level `lambda = 1 - LK_SLACK` of every step; input and X_op rows at
/// `1 - LK_SLACK` for the terminal and at `1 - LK_SLACK (N + 1 - i) / (N + 1)` for step
/// `i` (the sound rounding and its room ladder, docs/theory.md §12 "LK window sequences").
pub const LK_SLACK: f64 = 1e-4;

/// Relaxation of the nesting `M_i <= (1 + NESTING_RELAX) M_{i-1}`. Measured on the
/// double integrator at `h = 4`: exact nesting stops with a numerical error at step 3,
/// `1e-5` builds every requested step (the nesting is not needed by the countdown).
pub const NESTING_RELAX: f64 = 1e-5;

/// Outcome of [`build`]: the record (original coordinates) and the solves, or the reason
/// the window terminal failed.
pub type WindowBuild = Result<(WindowSequenceRecord, Vec<SolveRecord>), (String, Vec<SolveRecord>)>;

/// `D^-1 M_hat D^-1` with `D = blockdiag(S)` (exactly symmetric for a symmetric input).
fn window_to_orig(sc: &Scaled, m_hat: &Mat) -> Mat {
    let n = sc.n();
    Mat::from_fn(m_hat.nrows(), m_hat.ncols(), |r, c| {
        m_hat[(r, c)] / (sc.s[r % n] * sc.s[c % n])
    })
}

/// The certify-side scaled data matching `sc` (for the solver-free gauges).
fn cert_scaled(model: &Model, sc: &Scaled) -> crate::certify::coords::Scaled {
    crate::certify::coords::Scaled {
        n: sc.n(),
        m: sc.m(),
        s: sc.s.clone(),
        a: sc.a.clone(),
        b: sc.b.clone(),
        xbar: sc.xbar.clone(),
        input: model.input.clone(),
    }
}

/// Build the window sequence at delay `h` with `steps` LK steps from the DD terminal
/// gain `k0_hat` and its constant-history shape `c_start` (both scaled). `note` gets
/// one progress line per stage (time, gauges).
pub fn build(
    model: &Model,
    sc: &Scaled,
    k0_hat: &Mat,
    c_start: &Mat,
    h: usize,
    steps: usize,
    note: &dyn Fn(String),
) -> WindowBuild {
    let t0 = std::time::Instant::now();
    let tol = &model.options.solver;
    let csc = cert_scaled(model, sc);
    let mut solves = Vec::new();
    let mut last_why = String::new();
    let mut found = None;
    // The strictest decrease first: a larger slack absorbs more solver error, a smaller
    // one is feasible for gains that barely contract (fast sampling).
    for delta in WT_DELTAS {
        let term = solve_window_terminal(&WindowTerminalSpec {
            sc,
            input: &model.input,
            k: k0_hat,
            h,
            delta,
            shrink: 1.0 - LK_SLACK,
            xop_fraction: 1.0 - LK_SLACK,
            c_start,
            iterations: 2,
            tol,
        });
        let term = match term {
            Ok(t) => t,
            Err((st, rec)) => {
                solves.push(rec);
                last_why = format!("the fixed-gain window terminal SDP with the terminal gain K_0 (decrease strictness {delta:e}) ended with status {st}");
                continue;
            }
        };
        solves.extend(term.records.clone());
        let wa = crate::certify::window::analyse(&term.m, &sc.a, &sc.b, k0_hat, &csc, h, 0.0);
        if wa.as_ref().and_then(|w| w.delay_margin) == Some(h) {
            found = Some((term, wa.unwrap()));
            break;
        }
        last_why = format!(
            "the fixed-gain window terminal (decrease strictness {delta:e}) fails the solver-free window check (window margin {:?} of h = {h}; max decrease per tau {:?}, input gauges {:?})",
            wa.as_ref().and_then(|w| w.delay_margin),
            wa.as_ref().map(|w| &w.decrease),
            wa.as_ref().map(|w| &w.input_gauge)
        );
    }
    let Some((term, wa)) = found else {
        return Err((last_why, solves));
    };
    let logvol = |c: &Mat| {
        let n = sc.n();
        let si = Mat::from_fn(n, n, |r, q| if r == q { 1.0 / sc.s[r] } else { 0.0 });
        -0.5 * super::linalg::logdet_spd(&(&si * c * &si))
    };
    note(format!(
        "lk window terminal h = {h}: {:.1} s, max decrease {:.6}, log-volume of E(1'M_0 1) {:.4}",
        t0.elapsed().as_secs_f64(),
        wa.decrease.iter().copied().fold(0.0, f64::max),
        logvol(&term.c)
    ));
    let spec = LkSequenceSpec {
        sc,
        input: &model.input,
        h,
        lambda: 1.0 - LK_SLACK,
        delta: 1e-9,
        shrink: 1.0 - LK_SLACK,
        xop_fraction: 1.0 - LK_SLACK,
        iterations: 1,
        steps,
        tol,
        nesting: Some(NESTING_RELAX),
        accept_iterate: true,
        kkt: Kkt::Auto,
    };
    let mut sets = vec![term.m.clone()];
    let mut gains = vec![k0_hat.clone()];
    let mut stopped = None;
    for i in 1..=steps {
        let ts = std::time::Instant::now();
        let prev = sets.last().unwrap().clone();
        let gauges = |m: &Mat, k: &Mat| {
            crate::certify::window::lk_step_gauges(&prev, m, k, &sc.a, &sc.b, &csc, h)
        };
        let pass = |g: &StepGauges| g.0 < 1.0 && g.1 <= 1.0 && g.2 <= 1.0;
        // The step SDP with Clarabel's KKT choice, then with each factorisation forced
        // (the same SDP; near the limit one may solve where the other stalls), then the
        // blend of a failed iterate toward the previous step (docs/theory.md §13, "Growth
        // and saturated directions", paragraph "Blend"): every gauge is convex in (M, K).
        let mut failed: Vec<LkStep> = Vec::new();
        let mut last = String::new();
        let mut chosen = None;
        // Room ladder: step i imposes the input and box rows at `1 - LK_SLACK (N + 1 - i) /
        // (N + 1)` of their bounds, so `M_{i-1}` (built with more room) is strictly inside
        // them; with one level for every step the rows `M_{i-1}` touches have no interior
        // under the nesting (docs/theory.md §12, "LK window sequences", "Sound rounding").
        let room = LK_SLACK * (steps + 1 - i) as f64 / (steps + 1) as f64;
        for kkt in [Kkt::Auto, Kkt::Faer, Kkt::Qdldl] {
            let sp = LkSequenceSpec {
                kkt,
                shrink: 1.0 - room,
                xop_fraction: 1.0 - room,
                ..spec.clone()
            };
            match lk_step(&sp, &prev) {
                Ok(st) => {
                    solves.extend(st.records.clone());
                    let g = gauges(&st.m, &st.k);
                    if g.as_ref().is_some_and(pass) {
                        chosen = Some((st, kkt, None));
                        break;
                    }
                    last = format!("the solver's step fails the solver-free gauges {g:?} (decrease < 1, input <= 1, X_op <= 1)");
                    failed.push(st);
                }
                Err((status, rec)) => {
                    solves.push(rec);
                    last = format!("the step SDP ended with status {status}");
                }
            }
        }
        if chosen.is_none() {
            let k_prev = gains.last().unwrap();
            chosen = failed
                .into_iter()
                .filter_map(|mut st| {
                    let (m, k, theta) = blend_window(&gauges, &prev, k_prev, &st.m, &st.k)?;
                    st.c = super::sequence_lk::const_history(&m, sc.n(), h);
                    st.m = m;
                    st.k = k;
                    Some((st, Kkt::Auto, Some(theta)))
                })
                .min_by(|a, b| a.0.c.determinant().total_cmp(&b.0.c.determinant()));
        }
        let Some((st, kkt, blended)) = chosen else {
            stopped = Some(format!(
                "step {i}: {last} with every KKT factorisation, and no blend with the previous step grows the set"
            ));
            break;
        };
        let Some((dec, inp, xop, _)) = gauges(&st.m, &st.k).filter(pass) else {
            stopped = Some(format!("step {i}: the blended step fails the gauges"));
            break;
        };
        let retry = if kkt == Kkt::Auto {
            String::new()
        } else {
            format!(" (KKT factorisation {kkt:?} forced)")
        };
        let status = match (blended, st.status.is_ok()) {
            (Some(theta), _) => format!(
                " (solver status {}: its last iterate failed the gauges; blended toward M_{}: theta = {theta:.3e})",
                st.status,
                i - 1
            ),
            (None, true) => String::new(),
            (None, false) => format!(
                " (solver status {}: its last iterate passed the gauges)",
                st.status
            ),
        };
        note(format!(
            "lk window step {i}/{steps}{status}{retry}: {:.1} s, decrease gauge {dec:.6}, input gauge^2 {inp:.6}, X_op gauge^2 {xop:.6}, log-volume of E(1'M_{i} 1) {:.4}",
            ts.elapsed().as_secs_f64(),
            logvol(&st.c)
        ));
        sets.push((&st.m + st.m.transpose()) * 0.5);
        gains.push(st.k);
    }
    if let Some(s) = &stopped {
        note(format!("lk window sequence stopped: {s}"));
    }
    // K_0 must equal the family gain bit for bit: the caller stores its own K_0.
    let record = WindowSequenceRecord {
        h: h as u32,
        sets: sets.iter().map(|m| window_to_orig(sc, m)).collect(),
        gains: gains.iter().map(|k| sc.k_to_orig(k)).collect(),
        lambda: 1.0 - LK_SLACK,
        shrink: 1.0 - LK_SLACK,
        requested_steps: steps,
        stopped,
        seconds: t0.elapsed().as_secs_f64(),
    };
    Ok((record, solves))
}

/// `(decrease, input, X_op, nesting)` of [`crate::certify::window::lk_step_gauges`].
type StepGauges = (f64, f64, f64, f64);

/// Blend of a failed LK window step (docs/theory.md §13, "Growth and saturated
/// directions", paragraph "Blend"): the largest `theta` with
/// `(M, K) = (M_prev, K_prev) + theta ((M*, K*) - (M_prev, K_prev))` inside the gauges. Each
/// gauge is convex in `(M, K)` (Schur complements of LMIs affine in `(M, K)` for the fixed
/// `M_{i-1}`), so the passing `theta` form an interval from 0. Each gauge keeps the room
/// `LK_SLACK` of a solved step, or half the previous step's where that is less. `None`
/// when the previous step does not pass or the blend does not grow `E(1'M 1)`.
fn blend_window(
    gauges: &dyn Fn(&Mat, &Mat) -> Option<StepGauges>,
    m_prev: &Mat,
    k_prev: &Mat,
    m_star: &Mat,
    k_star: &Mat,
) -> Option<(Mat, Mat, f64)> {
    let at = |t: f64| {
        let m = m_prev + (m_star - m_prev) * t;
        ((&m + m.transpose()) * 0.5, k_prev + (k_star - k_prev) * t)
    };
    let g0 = gauges(m_prev, k_prev)?;
    let room = |g: f64| (1.0 - g).min(2.0 * LK_SLACK) * 0.5;
    let (rd, ri, rx) = (room(g0.0), room(g0.1), room(g0.2));
    if rd <= 0.0 || ri < 0.0 || rx < 0.0 {
        return None;
    }
    let ok = |t: f64| {
        let (m, k) = at(t);
        gauges(&m, &k).is_some_and(|g| g.0 <= 1.0 - rd && g.1 <= 1.0 - ri && g.2 <= 1.0 - rx)
    };
    let theta = super::blend::largest_theta(ok);
    if theta == 0.0 {
        return None;
    }
    let (m, k) = at(theta);
    // Growth of the constant-history set: det(1'M 1) smaller than before.
    let n = k.ncols();
    let h = m.nrows() / n - 1;
    let c = |m: &Mat| super::sequence_lk::const_history(m, n, h).determinant();
    (c(&m) < c(m_prev) * (1.0 - 1e-9)).then_some((m, k, theta))
}

/// `C_start = inv(W_0)` of a terminal (scaled): the starting point of the volume
/// linearisation.
pub fn c_start_of(w0: &Mat) -> Option<Mat> {
    inv_spd(w0)
}
