//! The predictive (delay-compensated) controller step, [`Compensation::Predict`]
//! (`docs/theory.md` §8, "Delay compensation").
//!
//! Every sample `t`:
//! 1. a measurement newer than `x_{-1}` replaces it (with its applied-input report); an
//!    older or equal one is ignored (counted as in the paper mode);
//! 2. `delta` is the playback delay `d`, or the last C->A lag the sensor reported;
//!    the prediction age is `a = t + delta - t_{x_{-1}}`;
//! 3. if `a` exceeds [`PredictionSettings::max_age`] or the command record
//!    ([`RING`]` - 1`): resend `u_{-1}^C` ([`Branch::P_Hold`], uncertified,
//!    [`Reason::PredictionBeyondHorizon`]);
//! 4. otherwise `x_hat = predict(x_{-1})` ([`crate::predict::predict`]), then the paper's
//!    selection rule on `x_hat`: IOD first, then DD, then outside every set; the command is
//!    `K_0 x_hat` in `T_0` (or a share of the performance gain, below) and the SOCP
//!    (26)-(27) with target `T_{i-1}` otherwise
//!    ([`Branch::P_Fresh`] when a newer measurement arrived, [`Branch::P_Predict`] on a data
//!    loss, which predicts further from the newest measurement, past the MATI too);
//! 5. the command is recorded with its issue time `t`, and stored as `u_{-1}^C`.
//!
//! # Certification
//!
//! A predictive command is certified iff `x_hat` is in a stored set, the SOCP returned its
//! optimum, and
//! - `a = 0`: the paper's checks for age 0 (the terminal law's delay bound for `i = 0`,
//!   the sequence's one-step condition for `i > 0`);
//! - `a > 0`: the design carries a prediction-error bound for the family, the nominal
//!   model is the vertex mean it was computed for, the actuator plays back at a fixed delay
//!   (applied inputs known), `a <= a_max` of the bound, and at the command `u` the
//!   one-step condition tightened for the age holds:
//!   `||L_k'(Phi_j x_hat + G_j u)|| + a rho_{k,j} <= 1` for every vertex, with target
//!   `k = max(i - 1, 0)`. The tightening keeps the true next state and the next prediction
//!   inside `T_k`. Each failure is a [`Reason`].
//!
//! # The performance gain in `T_0`
//!
//! A design with `[design.performance]` carries an LQ gain `K_p` of the nominal model
//! ([`CoreDesign::performance_input`]). In `T_0` the command is then
//! `K_0 x_hat + theta (K_p x_hat - K_0 x_hat)` with the largest `theta` in `[0, 1]` (in
//! closed form, [`largest_step`]) whose command is in U and meets the one-step condition
//! into `T_0` tightened for the age, `||L_0'(Phi_j x_hat + G_j u)|| + a rho_{0,j} <= 1`
//! for every vertex; that check is made once per blended command and its verdict certifies
//! it. The
//! terminal law's delay certificate is not used for it, at age 0 either. When `K_0 x_hat`
//! fails that condition too, `K_0 x_hat` stays at age 0 (the terminal law certifies it),
//! and past age 0 `K_p x_hat` is sent (uncertified, as `K_0 x_hat` would be). The share is
//! [`ControllerOutcome::performance`]. `K_0` keeps the terminal set invariant; `K_p`
//! decides how fast the state converges inside it (docs/theory.md §8, "Delay
//! compensation", paragraph "The performance gain in T_0").
use super::{Buffer, Controller};
use crate::codec::{stamp_age, stamp_newer, Command, Measurement};
use crate::design::{CoreDesign, Family, SetRef};
use crate::lookup::{locate, Membership};
use crate::outcome::{Branch, ControllerOutcome, LossCause, Reason, Reasons, Selection};
use crate::predict::{predict, Compensation, Delivery, NominalModel, PredictionSettings, RING};
use crate::socp::{evaluate, largest_step, Tightening};
use num_traits::Float;

impl<T: Float, const NX: usize, const NU: usize, const NV: usize> Controller<T, NX, NU, NV> {
    /// One predictive sample (module docs).
    pub(super) fn predictive<const NS: usize>(
        &mut self,
        d: &CoreDesign<T, NX, NU, NV, NS>,
        t: u32,
        newest: Option<Measurement<T, NX>>,
        o: &mut ControllerOutcome<T, NU>,
    ) {
        debug_assert_eq!(self.settings.compensation, Compensation::Predict);
        let ps: PredictionSettings = self.settings.prediction;
        // 1. A newer measurement replaces x_{-1}.
        let mut fresh = false;
        if let Some(meas) = newest {
            let newer = self
                .buffer
                .as_ref()
                .is_none_or(|b| stamp_newer(meas.stamp, b.stamp));
            if newer {
                let mut xs = [T::zero(); NX];
                xs[..self.n].copy_from_slice(meas.x());
                let u = self.buffer.map_or([T::zero(); NU], |b| b.u);
                self.buffer = Some(Buffer {
                    x: xs,
                    stamp: meas.stamp,
                    u,
                    family: None,
                    certified_to_age: None,
                    applied: meas.applied,
                });
                o.buffer_updated = true;
                self.counters.buffer_updates += 1;
                fresh = true;
                // The lag of the command in force at t_x - 1.
                if let Some(s) = meas.applied {
                    if let Some(lag) = stamp_age(meas.stamp.wrapping_sub(1), s) {
                        self.lag = lag;
                    }
                }
            } else {
                self.counters.buffer_refusals += 1;
            }
        }
        let Some(b) = self.buffer else {
            o.branch = Branch::S1_2_Idle;
            o.loss = Some(LossCause::NoPacket);
            return;
        };
        if !fresh {
            o.loss = Some(LossCause::NoPacket);
        }
        // 2. The instant the new command takes effect, and the prediction age.
        let (delta, schedule_holds) = match ps.delivery {
            Delivery::Playback(dd) => (dd.max(self.lag), self.lag <= dd),
            Delivery::LastSeen => (self.lag, false),
        };
        let a = stamp_age(t, b.stamp).unwrap_or(0).saturating_add(delta);
        o.age = Some(a);
        // 3. Beyond the horizon: resend u_{-1}^C.
        let limit = ps.max_age.unwrap_or(u32::MAX).min(RING as u32 - 1);
        if a > limit {
            o.branch = Branch::P_Hold;
            o.reasons = Reasons::from(Reason::PredictionBeyondHorizon);
            o.command = Command::new(b.stamp, &b.u[..self.m]).ok();
            self.ring.record(t, &b.u);
            return;
        }
        // 4. Predict, select, compute.
        let xh = predict(
            &self.nominal,
            &self.ring,
            &b.x,
            b.stamp,
            b.applied,
            delta,
            a,
        );
        let x = &xh[..self.n];
        o.branch = if fresh {
            Branch::P_Fresh
        } else {
            Branch::P_Predict
        };
        let loc = locate(d, x);
        let selected = match (loc.iod, loc.dd) {
            (Membership::In(i), _) => Some((Family::Iod, i)),
            (Membership::Outside, Membership::In(i)) => Some((Family::Dd, i)),
            (Membership::Outside, Membership::Outside) => None,
        };
        let (u, reasons) = match selected {
            Some((family, i)) => {
                o.selection = Selection::In(SetRef { family, index: i });
                let (mut u, socp, mut reasons) = self.solve_in(d, family, i, x);
                o.socp = socp;
                // In T_0: the performance gain where the one-step condition allows it.
                let mut blended = None;
                if i == 0 {
                    if let Some((v, theta, one_step)) = performance(d, family, a, x, &u) {
                        if theta > T::zero() {
                            u = v;
                            blended = Some(one_step);
                        }
                        o.performance = Some(theta);
                    }
                }
                reasons = reasons.union(certify(d, &ps, family, i, a, x, &u, blended));
                if a > 0 && !schedule_holds {
                    reasons.insert(Reason::AppliedInputsUnknown);
                }
                (u, reasons)
            }
            None => {
                o.selection = Selection::Outside;
                let c = self.outside(d, x);
                o.socp = c.socp;
                (c.u, c.reasons)
            }
        };
        o.reasons = reasons;
        o.command = Command::new(b.stamp, &u[..self.m]).ok();
        // 5. Record the command and store it as u_{-1}^C.
        self.ring.record(t, &u);
        self.buffer = Some(Buffer {
            u,
            family: selected.map(|(f, _)| f),
            certified_to_age: reasons.is_empty().then_some(a),
            ..b
        });
    }
}

/// Bisection steps on the share `theta` of the performance gain (`theta` to `2^-12`), the
/// fallback when round-off makes the closed-form share fail its re-check.
pub const PERFORMANCE_BISECTIONS: usize = 12;

/// The command in `T_0` with the performance gain (module docs, "The performance gain in
/// `T_0`"): `u(theta) = u0 + theta (K_p x - u0)` with the largest `theta` in `[0, 1]` for
/// which `u(theta)` is in U and meets the one-step condition into `T_0` tightened for the
/// age `a`. Both conditions are convex in `u`, so the `theta` that pass form an interval
/// from 0 when `u0 = K_0 x` passes; its end is a root of one quadratic per vertex
/// ([`largest_step`]). The command is re-checked as the SOCP's is; should round-off make
/// it fail, a share smaller by `2^-16` of itself, then a bisection, takes its place. When
/// `u0` fails too: at age 0 `u0` stays (the terminal law certifies it); past age 0 the
/// command is uncertified whichever is sent, and `K_p x` is sent if it is in U (on the
/// robot this cut the median IAE from 3.92 to 3.68). `None` without a performance gain;
/// else the command, its share `theta` and whether the command met the one-step condition
/// into `T_0` for age `a` and U (evaluated here, so [`certify`] does not evaluate it again).
fn performance<T: Float, const NX: usize, const NU: usize, const NV: usize, const NS: usize>(
    d: &CoreDesign<T, NX, NU, NV, NS>,
    family: Family,
    a: u32,
    x: &[T],
    u0: &[T; NU],
) -> Option<([T; NU], T, bool)> {
    let up = d.performance_input(x)?;
    let m = d.m();
    let age = T::from(a).unwrap_or_else(T::infinity);
    let tightening = Tightening::Predicted(age);
    let passes = |u: &[T; NU]| {
        d.input_ratio(&u[..m]) <= T::one()
            && matches!(
                evaluate(d, family, 0, tightening, x, &u[..m]),
                Some((_, slack)) if slack >= T::zero()
            )
    };
    let mut du = [T::zero(); NU];
    for k in 0..m {
        du[k] = up[k] - u0[k];
    }
    let blend = |theta: T| {
        let mut v = *u0;
        for k in 0..m {
            v[k] = u0[k] + theta * du[k];
        }
        v
    };
    if passes(&up) {
        return Some((up, T::one(), true));
    }
    if !passes(u0) {
        // At age 0 `K_0 x` is certified by the terminal law whatever the one-step check
        // says; past age 0 it is uncertified too, and `K_p x` is sent if it is in U.
        if a > 0 && d.input_ratio(&up[..m]) <= T::one() {
            return Some((up, T::one(), false));
        }
        return Some((*u0, T::zero(), false));
    }
    if let Some(theta) = largest_step(d, family, 0, tightening, x, u0, &du) {
        let back = T::one() - T::from(1.0 / 65536.0).unwrap_or_else(T::zero);
        for t in [theta, theta * back] {
            let v = blend(t);
            if passes(&v) {
                return Some((v, t, true));
            }
        }
    }
    let half = T::from(0.5).unwrap_or_else(T::one);
    let (mut lo, mut hi) = (T::zero(), T::one());
    for _ in 0..PERFORMANCE_BISECTIONS {
        let mid = (lo + hi) * half;
        if passes(&blend(mid)) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    // `blend(lo)` passed (or is `u0`, which passed).
    Some((blend(lo), lo, true))
}

/// The certification checks of a predictive command (module docs). `performance`: the
/// command in `T_0` is not `K_0 x` but a share of the performance gain, which only the
/// one-step condition into `T_0` for age `a` certifies, at age 0 too; [`performance`]
/// evaluated that condition on this command, and `Some(holds)` carries its verdict.
#[allow(clippy::too_many_arguments)]
fn certify<T: Float, const NX: usize, const NU: usize, const NV: usize, const NS: usize>(
    d: &CoreDesign<T, NX, NU, NV, NS>,
    ps: &PredictionSettings,
    family: Family,
    i: usize,
    a: u32,
    x: &[T],
    u: &[T; NU],
    performance: Option<bool>,
) -> Reasons {
    debug_assert!(
        performance.is_none() || i == 0,
        "a performance command outside T_0"
    );
    let fam = d.family(family);
    let mut r = Reasons::NONE;
    if a == 0 && performance.is_none() {
        // The exact current state: the paper's certificates hold at age 0 (the terminal
        // law's delay bound and the sequence's margin are both >= 0).
        return r;
    }
    if a == 0 {
        // A performance command at age 0: the one-step condition into T_0, untightened.
        if performance != Some(true) {
            r.insert(Reason::PredictionTightening);
        }
        return r;
    }
    if !fam.has_prediction_bound {
        r.insert(Reason::NoPredictionBound);
    }
    if ps.model != NominalModel::VertexMean {
        r.insert(Reason::PredictionModelUncertified);
    }
    if !matches!(ps.delivery, Delivery::Playback(_)) {
        r.insert(Reason::AppliedInputsUnknown);
    }
    if a > d.mati.saturating_add(d.tau_c_max) {
        r.insert(Reason::PredictionBeyondHorizon);
    }
    // A performance command (only in T_0, so the target is T_0 as here): its verdict.
    let holds = performance.unwrap_or_else(|| {
        let k = i.saturating_sub(1);
        let age = T::from(a).unwrap_or_else(T::infinity);
        matches!(
            evaluate(d, family, k, Tightening::Predicted(age), x, &u[..d.m()]),
            Some((_, slack)) if slack >= T::zero()
        )
    });
    if !holds {
        r.insert(Reason::PredictionTightening);
    }
    r
}
