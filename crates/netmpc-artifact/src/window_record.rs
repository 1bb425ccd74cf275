//! The optional LK window sequence of a family (`families.dd.window` in `DESIGN.json`,
//! docs/design-format.md, "Window sequence"; docs/theory.md §12, "LK window sequences").
//!
//! Written only by a design with `[design] sequence = "lk"`; absent otherwise, so older
//! designs and their content hashes are unchanged. Every matrix is in the **original**
//! coordinates; `verify` scales them by `model.state_scaling` before it checks them.
use crate::matrix::Mat;
use serde::{Deserialize, Serialize};

/// Window level sets `{z : z'M_i z <= 1}` on `z = [x(t); x(t-1); ...; x(t-h)]` with
/// gains `K_i` acting on a sample `x(t - tau)`, `tau <= h`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WindowSequenceRecord {
    /// Window length / largest delay `h` (samples) the sequence is built for.
    pub h: u32,
    /// `M_0..M_N` (symmetric, `n(h+1)` square). `M_0` is the fixed-gain window terminal
    /// (docs/theory.md §11.1, "Fixed-gain window terminal"), `M_i` the LK step `i`.
    #[serde(with = "crate::matrix::rows_vec")]
    pub sets: Vec<Mat>,
    /// `K_0..K_N` (m by n); `K_0` is the family's terminal gain.
    #[serde(with = "crate::matrix::rows_vec")]
    pub gains: Vec<Mat>,
    /// Decrease level `lambda < 1` the steps were synthesised for (the sound rounding:
    /// `1 - lambda` absorbs the solver's error).
    pub lambda: f64,
    /// Input and X_op rows of the window terminal were imposed at this fraction of their
    /// bounds (`< 1`); step `i` at `1 - (1 - shrink) (N + 1 - i) / (N + 1)`, the room ladder
    /// of docs/theory.md §12, "LK window sequences" (informative: the certificate checks
    /// the bounds themselves).
    pub shrink: f64,
    /// Number of LK steps requested (`[design] lk_steps`); `sets.len() - 1` were built.
    pub requested_steps: usize,
    /// Why the sequence stopped before `requested_steps` (a numerical failure of the
    /// solver, recorded like `growth_end`); `None` when every step was built.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stopped: Option<String>,
    /// Wall-clock seconds of the window terminal and the steps (informative).
    #[serde(default)]
    pub seconds: f64,
}

impl WindowSequenceRecord {
    /// Structural check: sizes, finiteness, exact symmetry of every `M_i`, one gain per
    /// set, `K_0` equal to the family gain, levels in `(0, 1)`.
    pub fn check(&self, name: &str, n: usize, m: usize, gain: &Mat) -> Result<(), String> {
        let w = format!("{name}.window");
        let nn = n * (self.h as usize + 1);
        if self.h == 0 {
            return Err(format!("{w}.h is 0 (a window sequence needs h >= 1)"));
        }
        if self.sets.is_empty() || self.gains.len() != self.sets.len() {
            return Err(format!(
                "{w}: {} sets and {} gains (need one gain per set, at least M_0)",
                self.sets.len(),
                self.gains.len()
            ));
        }
        for (i, (s, k)) in self.sets.iter().zip(&self.gains).enumerate() {
            super::artifact::check_mat(s, nn, nn, &format!("{w}.sets[{i}]"))?;
            super::artifact::check_mat(k, m, n, &format!("{w}.gains[{i}]"))?;
            if s != &s.transpose() {
                return Err(format!("{w}.sets[{i}] is not symmetric"));
            }
        }
        if &self.gains[0] != gain {
            return Err(format!("{w}.gains[0] differs from {name}.gain"));
        }
        for (key, v) in [("lambda", self.lambda), ("shrink", self.shrink)] {
            if !(v.is_finite() && v > 0.0 && v < 1.0) {
                return Err(format!("{w}.{key} = {v}, outside (0, 1)"));
            }
        }
        Ok(())
    }
}
