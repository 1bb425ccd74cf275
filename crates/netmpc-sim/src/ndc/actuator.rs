//! The buffering actuator of MPC-NDC (docs/theory.md §9, "MPC-NDC baseline"; choices in [`crate::ndc`]).
use crate::roles::Tick;

/// Which rule produced the applied input.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ActuatorBranch {
    /// Element `k = s - t_start` of the stored sequence.
    Element(usize),
    /// `s < t_start` (early delivery with `delta_ca > 0`): element 0.
    Early,
    /// `s - t_start >= Nc`: the sequence is exhausted; zero applied.
    Exhausted,
    /// No sequence received yet; zero applied.
    Empty,
}

impl ActuatorBranch {
    /// Branch label for [`crate::roles::ActuatorReport`].
    pub fn label(self) -> &'static str {
        match self {
            Self::Element(_) => "ndc.element",
            Self::Early => "ndc.early",
            Self::Exhausted => "ndc.fallback",
            Self::Empty => "ndc.empty",
        }
    }
}

/// Newest-sequence buffer: `Nc m` scalars and a stamp.
#[derive(Clone, Debug, PartialEq)]
pub struct NdcActuator {
    m: usize,
    seq: Vec<f64>,
    t_start: Option<Tick>,
}

impl NdcActuator {
    pub fn new(m: usize, nc: usize) -> Self {
        Self {
            m,
            seq: vec![0.0; m * nc],
            t_start: None,
        }
    }

    /// Stamp of the stored sequence.
    pub fn stamp(&self) -> Option<Tick> {
        self.t_start
    }

    /// Bytes of actuator state: the sequence (f64) and its stamp.
    pub fn state_bytes(&self) -> usize {
        self.seq.len() * std::mem::size_of::<f64>() + std::mem::size_of::<Option<Tick>>()
    }

    /// Offer a sequence with stamp `t_start`; kept only if strictly newer. Returns whether
    /// it was kept. A sequence of the wrong length is refused.
    pub fn offer(&mut self, t_start: Tick, seq: &[f64]) -> bool {
        if seq.len() != self.seq.len() || self.t_start.is_some_and(|s| t_start <= s) {
            return false;
        }
        self.seq.copy_from_slice(seq);
        self.t_start = Some(t_start);
        true
    }

    /// The input to apply at time `s`, into `u` (length m).
    pub fn input(&self, s: Tick, u: &mut [f64]) -> ActuatorBranch {
        let m = self.m;
        let nc = self.seq.len() / m;
        let Some(t0) = self.t_start else {
            u.iter_mut().for_each(|v| *v = 0.0);
            return ActuatorBranch::Empty;
        };
        if s < t0 {
            u.copy_from_slice(&self.seq[..m]);
            return ActuatorBranch::Early;
        }
        let k = (s - t0) as usize;
        if k < nc {
            u.copy_from_slice(&self.seq[k * m..(k + 1) * m]);
            ActuatorBranch::Element(k)
        } else {
            u.iter_mut().for_each(|v| *v = 0.0);
            ActuatorBranch::Exhausted
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn element_by_age_and_fallbacks() {
        let mut a = NdcActuator::new(2, 3);
        let mut u = [9.0; 2];
        assert_eq!(a.input(0, &mut u), ActuatorBranch::Empty);
        assert_eq!(u, [0.0, 0.0]);
        let s = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        assert!(a.offer(10, &s));
        assert_eq!(a.input(9, &mut u), ActuatorBranch::Early);
        assert_eq!(u, [1.0, 2.0]);
        assert_eq!(a.input(11, &mut u), ActuatorBranch::Element(1));
        assert_eq!(u, [3.0, 4.0]);
        assert_eq!(a.input(12, &mut u), ActuatorBranch::Element(2));
        assert_eq!(u, [5.0, 6.0]);
        assert_eq!(a.input(13, &mut u), ActuatorBranch::Exhausted);
        assert_eq!(u, [0.0, 0.0]);
        // Older or equal stamps are refused; newer kept.
        assert!(!a.offer(10, &[0.0; 6]));
        assert!(!a.offer(8, &[0.0; 6]));
        assert!(!a.offer(12, &[0.0; 5]));
        assert!(a.offer(12, &[7.0; 6]));
        assert_eq!(a.input(12, &mut u), ActuatorBranch::Element(0));
        assert_eq!(u, [7.0, 7.0]);
        assert_eq!(a.state_bytes(), 6 * 8 + 16);
    }
}
