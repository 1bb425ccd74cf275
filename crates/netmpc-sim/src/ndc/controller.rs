//! The MPC-NDC controller logic, transport-free (docs/theory.md §9, "MPC-NDC baseline"; module docs of
//! [`crate::ndc`] for every choice).
use crate::ndc::qp::{BoxQp, QpStatus};
use crate::ndc::{NdcDesign, NdcError};
use crate::roles::Tick;

/// What happened to an offered measurement.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Offer {
    /// Newer than every measurement so far: now the newest.
    Newer,
    /// Same stamp as the newest (duplicate): ignored.
    Duplicate,
    /// Older than the newest (reordered): ignored.
    Stale,
    /// Stamp later than the controller's clock: ignored.
    Future,
    /// Wrong length or a non-finite value: ignored.
    Malformed,
}

/// Counters of the controller (for summaries and the comparison).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct NdcStats {
    pub measurements: u64,
    pub duplicates: u64,
    pub stale: u64,
    pub future: u64,
    pub malformed: u64,
    /// QP solves attempted.
    pub solves: u64,
    /// Solves that did not end `Solved` (the shifted previous sequence was sent).
    pub infeasible_solves: u64,
    /// Samples with no usable measurement (none yet, or older than the record).
    pub idle: u64,
    /// Sum of solver iterations.
    pub iterations: u64,
}

/// The outcome of one controller sample that produced a sequence.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutcome {
    /// Time element 0 of the new sequence is meant to act.
    pub t_start: Tick,
    pub status: QpStatus,
    pub iterations: u32,
    /// Age `t - t_s` of the measurement used.
    pub age: Tick,
}

/// The NDC controller: newest measurement, record of applied inputs, QP workspace.
pub struct NdcController {
    design: NdcDesign,
    qp: BoxQp,
    newest_t: Option<Tick>,
    newest_x: Vec<f64>,
    /// Ring of the inputs the controller believes the actuator applied: `hist_t[r % H] == r`
    /// marks a valid entry for time `r`, whose input is `hist_u[(r % H) m ..]`.
    hist_t: Vec<Tick>,
    hist_u: Vec<f64>,
    /// The last sequence sent, and its `t_start`.
    seq: Vec<f64>,
    seq_start: Option<Tick>,
    // workspace
    warm: Vec<f64>,
    g: Vec<f64>,
    xp: Vec<f64>,
    tmp: Vec<f64>,
    ubuf: Vec<f64>,
    sol: Vec<f64>,
    stats: NdcStats,
}

impl NdcController {
    pub fn new(design: NdcDesign) -> Result<Self, NdcError> {
        let qp = BoxQp::new(&design.qp.h, &design.qp.ubar, design.settings.qp.clone())?;
        let (n, m, d) = (design.n(), design.m(), design.qp.dim());
        let h = design.settings.history;
        Ok(Self {
            qp,
            newest_t: None,
            newest_x: vec![0.0; n],
            hist_t: vec![Tick::MAX; h],
            hist_u: vec![0.0; h * m],
            seq: vec![0.0; d],
            seq_start: None,
            warm: vec![0.0; d],
            g: vec![0.0; d],
            xp: vec![0.0; n],
            tmp: vec![0.0; n],
            ubuf: vec![0.0; m],
            sol: vec![0.0; d],
            stats: NdcStats::default(),
            design,
        })
    }

    pub fn design(&self) -> &NdcDesign {
        &self.design
    }
    pub fn stats(&self) -> &NdcStats {
        &self.stats
    }
    /// The last sequence sent (`Nc m` scalars, element-major) and its `t_start`.
    pub fn sequence(&self) -> (&[f64], Option<Tick>) {
        (&self.seq, self.seq_start)
    }
    /// Stamp of the newest measurement.
    pub fn newest_stamp(&self) -> Option<Tick> {
        self.newest_t
    }

    /// Bytes of controller state: condensed `H` and `F`, the input record, the sequence,
    /// the measurement, the workspace and the active-set solver's data (dense data only; a
    /// Clarabel solver object, when used, is extra and not counted).
    pub fn state_bytes(&self) -> usize {
        let f = std::mem::size_of::<f64>();
        let d = self.design.qp.dim();
        let n = self.design.n();
        (d * d + d * n) * f
            + self.hist_t.len() * std::mem::size_of::<Tick>()
            + self.hist_u.len() * f
            + (self.seq.len() + self.warm.len() + self.g.len() + self.sol.len()) * f
            + (self.newest_x.len() + self.xp.len() + self.tmp.len() + self.ubuf.len()) * f
            + 2 * std::mem::size_of::<Option<Tick>>()
            + self.qp.solver_bytes()
    }

    /// Offer a received measurement `(stamp, x)` at controller time `now`.
    pub fn offer(&mut self, now: Tick, stamp: Tick, x: &[f64]) -> Offer {
        let r = if x.len() != self.newest_x.len() || x.iter().any(|v| !v.is_finite()) {
            Offer::Malformed
        } else if stamp > now {
            Offer::Future
        } else {
            match self.newest_t {
                Some(s) if stamp == s => Offer::Duplicate,
                Some(s) if stamp < s => Offer::Stale,
                _ => {
                    self.newest_t = Some(stamp);
                    self.newest_x.copy_from_slice(x);
                    Offer::Newer
                }
            }
        };
        match r {
            Offer::Newer => self.stats.measurements += 1,
            Offer::Duplicate => self.stats.duplicates += 1,
            Offer::Stale => self.stats.stale += 1,
            Offer::Future => self.stats.future += 1,
            Offer::Malformed => self.stats.malformed += 1,
        }
        r
    }

    /// The input the controller believes the actuator applied at `r` (zero when its
    /// record has no sequence covering `r`: the actuator fallback), into `u`.
    fn applied(hist_t: &[Tick], hist_u: &[f64], r: Tick, u: &mut [f64]) {
        let m = u.len();
        let i = (r % hist_t.len() as Tick) as usize;
        if hist_t[i] == r {
            u.copy_from_slice(&hist_u[i * m..(i + 1) * m]);
        } else {
            u.iter_mut().for_each(|v| *v = 0.0);
        }
    }

    /// One sample at time `t`: predict the newest measurement to `t_start = t + delta_ca`,
    /// solve the condensed QP and record the new sequence. `None` when there is no usable
    /// measurement (none yet, or too old for the record).
    pub fn compute(&mut self, t: Tick) -> Option<StepOutcome> {
        let Some(ts) = self.newest_t else {
            self.stats.idle += 1;
            return None;
        };
        let nc = self.design.settings.horizon;
        let m = self.design.m();
        let t_start = t + self.design.settings.delta_ca as Tick;
        if t_start + nc as Tick - ts >= self.hist_t.len() as Tick {
            self.stats.idle += 1;
            return None;
        }
        // Forward prediction with the nominal model and the record (docs/theory.md §9, "MPC-NDC baseline").
        self.xp.copy_from_slice(&self.newest_x);
        for r in ts..t_start {
            Self::applied(&self.hist_t, &self.hist_u, r, &mut self.ubuf);
            self.design
                .model
                .step(&mut self.xp, &self.ubuf, &mut self.tmp);
        }
        // Warm start / fallback: the previous sequence shifted to t_start, zero-padded.
        let shift = self.seq_start.map(|s| t_start.saturating_sub(s) as usize);
        for k in 0..nc {
            let src = shift.map(|sh| k + sh).filter(|&j| j < nc);
            for i in 0..m {
                self.warm[k * m + i] = src.map_or(0.0, |j| self.seq[j * m + i]);
            }
        }
        self.design.qp.linear_term(&self.xp, &mut self.g);
        self.sol.copy_from_slice(&self.warm);
        let out = self.qp.solve(&self.g, &mut self.sol);
        self.stats.solves += 1;
        self.stats.iterations += out.iterations as u64;
        if out.status == QpStatus::Solved {
            self.seq.copy_from_slice(&self.sol);
        } else {
            self.stats.infeasible_solves += 1;
            self.seq.copy_from_slice(&self.warm);
        }
        self.seq_start = Some(t_start);
        // Record: from t_start on, the actuator plays this sequence.
        let h = self.hist_t.len() as Tick;
        for k in 0..nc {
            let r = t_start + k as Tick;
            let i = (r % h) as usize;
            self.hist_t[i] = r;
            self.hist_u[i * m..(i + 1) * m].copy_from_slice(&self.seq[k * m..(k + 1) * m]);
        }
        // Entries past the end can only be older (wrapped) ones, which never match their
        // time tag, so the record reads the zero fallback there.
        Some(StepOutcome {
            t_start,
            status: out.status,
            iterations: out.iterations,
            age: t - ts,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ndc::{NdcSettings, NominalModel};
    use nalgebra::DMatrix;
    use netmpc_artifact::model::InputSet;

    fn design(nc: usize) -> NdcDesign {
        let model = NominalModel::new(
            DMatrix::from_row_slice(2, 2, &[1.0, 0.1, 0.0, 1.0]),
            DMatrix::from_row_slice(2, 1, &[0.005, 0.1]),
        )
        .unwrap();
        NdcDesign::new(
            model,
            &InputSet::Box { u_max: vec![1.0] },
            NdcSettings::default().horizon(nc),
        )
        .unwrap()
    }

    #[test]
    fn measurement_bookkeeping() {
        let mut c = NdcController::new(design(10)).unwrap();
        assert_eq!(c.compute(0), None);
        assert_eq!(c.offer(5, 3, &[1.0, 0.0]), Offer::Newer);
        assert_eq!(c.offer(5, 3, &[1.0, 0.0]), Offer::Duplicate);
        assert_eq!(c.offer(5, 2, &[1.0, 0.0]), Offer::Stale);
        assert_eq!(c.offer(5, 9, &[1.0, 0.0]), Offer::Future);
        assert_eq!(c.offer(5, 4, &[1.0]), Offer::Malformed);
        assert_eq!(c.offer(5, 4, &[f64::NAN, 0.0]), Offer::Malformed);
        let s = c.stats();
        assert_eq!(
            (
                s.measurements,
                s.duplicates,
                s.stale,
                s.future,
                s.malformed,
                s.idle
            ),
            (1, 1, 1, 1, 2, 1)
        );
    }

    /// The prediction uses the controller's own record: with a delayed measurement, the
    /// sequence computed equals the one computed from the exactly predicted state.
    #[test]
    fn prediction_uses_the_sent_inputs() {
        let d = design(10);
        let model = d.model.clone();
        let qp = d.qp.clone();
        let mut c = NdcController::new(d).unwrap();
        let x0 = [1.0, -0.5];
        c.offer(0, 0, &x0);
        c.compute(0).unwrap();
        let (s0, _) = c.sequence();
        let s0 = s0.to_vec();
        // At t = 3 the newest measurement is still x(0): the controller must predict x(3)
        // with u(0), u(1), u(2) = s0[0..3].
        let o = c.compute(3).unwrap();
        assert_eq!((o.t_start, o.age), (3, 3));
        let mut x = x0.to_vec();
        let mut tmp = [0.0; 2];
        for k in 0..3 {
            model.step(&mut x, &s0[k..k + 1], &mut tmp);
        }
        let mut fresh = NdcController::new(design(10)).unwrap();
        fresh.offer(3, 3, &x);
        fresh.compute(3).unwrap();
        let (a, _) = c.sequence();
        let (b, _) = fresh.sequence();
        let ja = qp.cost(&x, a);
        let jb = qp.cost(&x, b);
        assert!((ja - jb).abs() < 1e-6 * jb.abs().max(1.0), "{ja} vs {jb}");
        assert!(a.iter().all(|v| v.abs() <= 1.0 + 1e-12));
    }

    /// A too-old measurement (beyond the record) is not used.
    #[test]
    fn too_old_measurement_idles() {
        let mut c = NdcController::new(design(10)).unwrap();
        c.offer(0, 0, &[0.1, 0.0]);
        assert!(c.compute(0).is_some());
        assert!(c.compute(300).is_none());
        assert_eq!(c.stats().idle, 1);
    }
}
