//! Memory and time estimate of a design's SDPs **before** they run (docs/guarantees.md,
//! "Which limits apply").
//!
//! The cost is dominated by Clarabel's PSD cones: a cone of order `k` has `d = k(k+1)/2`
//! scaled entries and a dense `d x d` block in the KKT system, factorised at every
//! interior-point iteration (`~d^3` flops). The largest LMIs of a design are:
//!
//! - the DD terminal synthesis (`synth::terminal_dd`): one LMI of order `5n + m` per
//!   vertex, solved for several `(h, eps)` candidates;
//! - the one-step sequence SDPs (`synth::sequence`): one LMI of order `2n` per vertex, for
//!   each of the `2N` steps (both families).
//!
//! So `memory ~ BASE + C_MEM * 8 * l * d_dd^2` bytes and
//! `time ~ C_TIME * l * (d_dd^3 + SEQ_WEIGHT * 2N d_seq^3)` seconds. The constants were
//! calibrated (release build, one OpenBLAS thread, the 2-core project machine) against
//! `netmpc design` on the textbook and robot models and on chains of `n` = 3, 5, 8, 10
//! states (`m = 1`, `l = 2`): see docs/guarantees.md for the table.
use crate::model::Model;

/// Resident memory of the tool without the SDPs (bytes).
pub const BASE_BYTES: f64 = 16e6;
/// Bytes per dense KKT entry of the largest cone, relative to 8 bytes (factor and copies).
pub const C_MEM: f64 = 4.0;
/// Seconds per `d^3` of the DD terminal cones (all candidates of one design).
pub const C_TIME: f64 = 2e-8;
/// Weight of one sequence SDP relative to the DD terminal search.
pub const SEQ_WEIGHT: f64 = 0.05;

/// Default refusal limits (override with `netmpc design --force`).
pub const MAX_BYTES: f64 = 4.0 * 1024.0 * 1024.0 * 1024.0;
pub const MAX_SECONDS: f64 = 3600.0;

/// The estimate for one design.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// Order of the largest LMI (`5n + m`) and its number of scaled entries.
    pub largest_lmi: usize,
    pub largest_svec: usize,
    /// Number of such LMIs per SDP (the vertices `l`).
    pub vertices: usize,
    pub bytes: f64,
    pub seconds: f64,
}

impl Estimate {
    /// Estimate from the dimensions: `n` states, `m` inputs, `l` vertices, horizon `N`.
    pub fn from_dims(n: usize, m: usize, l: usize, horizon: usize) -> Self {
        let k = 5 * n + m;
        let d = (k * (k + 1) / 2) as f64;
        let ks = 2 * n;
        let ds = (ks * (ks + 1) / 2) as f64;
        let lf = l as f64;
        Self {
            largest_lmi: k,
            largest_svec: d as usize,
            vertices: l,
            bytes: BASE_BYTES + C_MEM * 8.0 * lf * d * d,
            seconds: C_TIME * lf * (d.powi(3) + SEQ_WEIGHT * 2.0 * horizon as f64 * ds.powi(3)),
        }
    }

    /// Estimate for a loaded model.
    pub fn for_model(model: &Model) -> Self {
        Self::from_dims(
            model.n(),
            model.m(),
            model.vertices.len(),
            model.options.horizon,
        )
    }

    /// `Err(reason)` when beyond [`MAX_BYTES`] or [`MAX_SECONDS`].
    pub fn check(&self) -> Result<(), String> {
        let mut why = Vec::new();
        if self.bytes > MAX_BYTES {
            why.push(format!(
                "memory ~{} > limit {}",
                human_bytes(self.bytes),
                human_bytes(MAX_BYTES)
            ));
        }
        if self.seconds > MAX_SECONDS {
            why.push(format!(
                "time ~{} > limit {}",
                human_seconds(self.seconds),
                human_seconds(MAX_SECONDS)
            ));
        }
        if why.is_empty() {
            Ok(())
        } else {
            Err(why.join(", "))
        }
    }

    /// One line for the terminal.
    pub fn describe(&self) -> String {
        format!(
            "largest LMI {k}x{k} ({d} entries) x {l} vertices: estimated memory ~{}, time ~{}",
            human_bytes(self.bytes),
            human_seconds(self.seconds),
            k = self.largest_lmi,
            d = self.largest_svec,
            l = self.vertices,
        )
    }
}

/// `1.5 GB`, `300 MB`.
pub fn human_bytes(b: f64) -> String {
    if b >= 1e12 {
        format!("{:.1} TB", b / 1e12)
    } else if b >= 1e9 {
        format!("{:.1} GB", b / 1e9)
    } else {
        format!("{:.0} MB", b / 1e6)
    }
}

/// `12 s`, `4.2 min`, `3.1 h`.
pub fn human_seconds(s: f64) -> String {
    if s >= 86400.0 * 2.0 {
        format!("{:.1e} days", s / 86400.0)
    } else if s >= 3600.0 {
        format!("{:.1} h", s / 3600.0)
    } else if s >= 120.0 {
        format!("{:.1} min", s / 60.0)
    } else {
        format!("{s:.0} s")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn calibrated_sizes_pass_and_big_ones_are_refused() {
        // robot (n=5, m=2, l=16, N=20) and textbook (n=2, m=1, l=2, N=20) pass.
        for (n, m, l) in [(5, 2, 16), (2, 1, 2), (10, 1, 2)] {
            let e = Estimate::from_dims(n, m, l, 20);
            assert!(e.check().is_ok(), "{}", e.describe());
        }
        let robot = Estimate::from_dims(5, 2, 16, 20);
        assert!(
            robot.seconds > 3.0 && robot.seconds < 60.0,
            "{}",
            robot.describe()
        );
        // 20, 30 and 200 states: refused (time, memory).
        for n in [20, 30, 200] {
            let e = Estimate::from_dims(n, 1, 2, 5);
            assert!(e.check().is_err(), "{}", e.describe());
        }
        let e = Estimate::from_dims(200, 1, 2, 5);
        assert!(e.check().unwrap_err().contains("memory"));
    }
}
