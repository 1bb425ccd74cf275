//! Settings, individual checks, the certificate report, and the comparison of a fresh
//! re-check with the claims stored in a `DESIGN.json`.
use crate::artifact::{Claim, ClaimCounts, ClaimStatus};
use serde::{Deserialize, Serialize};

/// Settings of [`super::certify`]. Build with [`CertifySettings::default`] and the
/// `with_*` methods.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CertifySettings {
    /// Points sampled on the boundary of every set for the sampled one-step feasibility
    /// checks, and initial points for the terminal closed-loop simulations (default 2000).
    pub boundary_samples: usize,
    /// Seed of the deterministic `StdRng` used by every sampled check (default 1).
    pub seed: u64,
    /// Floating-point allowance of the checks themselves (default `1e-9`). Margins are
    /// normalised (eigenvalue / largest eigenvalue magnitude, `1 - gauge^2`, relative
    /// differences), so `tol` is relative. A non-strict condition (`>= 0`, `⊆`) holds
    /// when its margin is `>= -tol`; a strict one (`< 0`, positive definiteness) when
    /// its margin is `> tol`.
    pub tol: f64,
    /// Relative tolerance of consistency checks between stored numbers that must agree
    /// (e.g. `gain` against `Y Q^-1`, `lk_p` against `Q^-T Pb Q^-1`; default `1e-6`).
    pub consistency_rtol: f64,
    /// Length (samples) of each terminal closed-loop simulation (default 200).
    pub sim_steps: usize,
}

impl Default for CertifySettings {
    fn default() -> Self {
        Self {
            boundary_samples: 2000,
            seed: 1,
            tol: 1e-9,
            consistency_rtol: 1e-6,
            sim_steps: 200,
        }
    }
}

impl CertifySettings {
    pub fn with_samples(mut self, k: usize) -> Self {
        self.boundary_samples = k;
        self
    }
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }
    pub fn with_tol(mut self, tol: f64) -> Self {
        self.tol = tol;
        self
    }
    pub fn with_sim_steps(mut self, steps: usize) -> Self {
        self.sim_steps = steps;
        self
    }
}

/// One re-checked property.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Check {
    /// Stable name, e.g. `dd.seq.step12` (see `docs/design-format.md`).
    pub name: String,
    /// `Certified`: proved by this check; `Empirical`: measured (sampling / simulation),
    /// no counterexample found; `Violated`: found false (for an empirical check: a
    /// counterexample was found, which *is* a proof of failure).
    pub status: ClaimStatus,
    /// Normalised margin, `> 0` (or `>= -tol` for non-strict conditions) when it holds.
    pub margin: f64,
    pub detail: String,
}

impl Check {
    /// A certified condition: `Certified` when it holds, else `Violated`.
    pub fn certified(name: impl Into<String>, holds: bool, margin: f64, detail: String) -> Self {
        let (holds, margin) = sanitize(holds, margin);
        Self {
            name: name.into(),
            status: if holds {
                ClaimStatus::Certified
            } else {
                ClaimStatus::Violated
            },
            margin,
            detail,
        }
    }

    /// A floating-point inequality: `Certified` when `proved` (a rigorous proof with a
    /// rounding-error bound, [`super::rigorous`]), `Marginal` when it only holds within
    /// the tolerance (`margin >= -tol`), else `Violated`.
    pub fn proved(
        name: impl Into<String>,
        proved: bool,
        margin: f64,
        tol: f64,
        detail: String,
    ) -> Self {
        let (ok, margin) = sanitize(true, margin);
        Self {
            name: name.into(),
            status: if ok && proved {
                ClaimStatus::Certified
            } else if ok && margin >= -tol {
                ClaimStatus::Marginal
            } else {
                ClaimStatus::Violated
            },
            margin,
            detail,
        }
    }

    /// A condition that holds trivially because nothing is claimed (margin exactly 0,
    /// e.g. radii `>= 0` with `h_d = 0`): `Vacuous` when it holds, else `Violated`.
    pub fn vacuous(name: impl Into<String>, holds: bool, margin: f64, detail: String) -> Self {
        let (holds, margin) = sanitize(holds, margin);
        Self {
            name: name.into(),
            status: if holds {
                ClaimStatus::Vacuous
            } else {
                ClaimStatus::Violated
            },
            margin,
            detail,
        }
    }

    /// A measured property: `Empirical` when no counterexample was found, else `Violated`.
    pub fn empirical(
        name: impl Into<String>,
        no_counterexample: bool,
        margin: f64,
        detail: String,
    ) -> Self {
        let (no_counterexample, margin) = sanitize(no_counterexample, margin);
        Self {
            name: name.into(),
            status: if no_counterexample {
                ClaimStatus::Empirical
            } else {
                ClaimStatus::Violated
            },
            margin,
            detail,
        }
    }

    pub fn holds(&self) -> bool {
        self.status != ClaimStatus::Violated
    }
}

/// JSON cannot hold non-finite numbers: a `NaN` margin (a failed computation) becomes a
/// violation with margin `-f64::MAX`; infinities are clamped to `±f64::MAX`.
fn sanitize(holds: bool, margin: f64) -> (bool, f64) {
    if margin.is_nan() {
        (false, -f64::MAX)
    } else {
        (holds, margin.clamp(-f64::MAX, f64::MAX))
    }
}

/// Everything [`super::certify`] re-checked.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CertReport {
    pub checks: Vec<Check>,
}

impl CertReport {
    /// True when no check is `Violated`.
    pub fn all_hold(&self) -> bool {
        self.checks.iter().all(Check::holds)
    }

    /// The violated checks.
    pub fn failures(&self) -> Vec<&Check> {
        self.checks.iter().filter(|c| !c.holds()).collect()
    }

    /// Number of checks with the given status.
    pub fn count(&self, s: ClaimStatus) -> usize {
        self.checks.iter().filter(|c| c.status == s).count()
    }

    /// Counts by status (the headline is [`ClaimCounts::substantive`]).
    pub fn counts(&self) -> ClaimCounts {
        ClaimCounts::of(self.checks.iter().map(|c| &c.status))
    }

    pub fn get(&self, name: &str) -> Option<&Check> {
        self.checks.iter().find(|c| c.name == name)
    }

    /// The checks as artifact claims (what `netmpc design` stores in `claims`).
    pub fn to_claims(&self) -> Vec<Claim> {
        self.checks
            .iter()
            .map(|c| Claim {
                name: c.name.clone(),
                status: c.status,
                margin: c.margin,
                detail: c.detail.clone(),
            })
            .collect()
    }

    /// Compare with the claims stored in an artifact. A stored claim marked
    /// `certified`, `marginal` or `vacuous` whose re-check has another status, or whose
    /// recorded margin differs
    /// from the re-checked one (beyond `MARGIN_ATOL + MARGIN_RTOL |margin|`: certified
    /// margins are deterministic), or any stored claim the re-check does not produce,
    /// is a [`ClaimMismatch`]. The margin comparison catches edits that leave a design
    /// valid but make its recorded certificate false (e.g. shrinking a set no constraint
    /// is tight on).
    pub fn compare_with_stored(&self, stored: &[Claim]) -> Vec<ClaimMismatch> {
        let mut out = Vec::new();
        for c in stored {
            match self.get(&c.name) {
                None => out.push(ClaimMismatch {
                    name: c.name.clone(),
                    stored: c.status,
                    rechecked: None,
                    problem: "stored claim is not produced by the re-check".into(),
                }),
                Some(r) if deterministic(c.status) && r.status != c.status => {
                    out.push(ClaimMismatch {
                        name: c.name.clone(),
                        stored: c.status,
                        rechecked: Some(r.status),
                        problem: format!(
                            "stored as {}, re-check is {}",
                            c.status.as_str(),
                            r.status.as_str()
                        ),
                    })
                }
                Some(r)
                    if deterministic(c.status)
                        && (c.margin - r.margin).abs() > MARGIN_ATOL + MARGIN_RTOL * r.margin.abs() =>
                {
                    out.push(ClaimMismatch {
                        name: c.name.clone(),
                        stored: c.status,
                        rechecked: Some(r.status),
                        problem: format!(
                            "recorded margin {:.9e} differs from the re-checked {:.9e}: the file was altered after certification",
                            c.margin, r.margin
                        ),
                    })
                }
                Some(_) => {}
            }
        }
        out
    }
}

/// Statuses a re-check reproduces exactly (not sampled): a stored claim with one of them
/// must re-check with the same status and margin.
fn deterministic(s: ClaimStatus) -> bool {
    matches!(
        s,
        ClaimStatus::Certified | ClaimStatus::Marginal | ClaimStatus::Vacuous
    )
}

/// Absolute tolerance of the recorded-margin comparison.
pub const MARGIN_ATOL: f64 = 1e-9;
/// Relative tolerance of the recorded-margin comparison.
pub const MARGIN_RTOL: f64 = 1e-6;

/// A stored claim that the re-check does not support.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClaimMismatch {
    pub name: String,
    pub stored: ClaimStatus,
    pub rechecked: Option<ClaimStatus>,
    pub problem: String,
}
