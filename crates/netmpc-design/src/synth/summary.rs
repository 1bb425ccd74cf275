//! The readable design summary (also written as JSON by `netmpc design --summary-json`).
use crate::artifact::{Claim, FamilyId, SolveRecord};
use serde::{Deserialize, Serialize};

/// The coordinates `idx` of the state by name, each with its `x_max` entry:
/// `e_v (x_max[2] = 0.3, a PLDI bound)` (`[[state]]` names, else the default `x0..`). For
/// the generated robot PLDI the entries that set its parameter box
/// ([`crate::robot::PLDI_BOUNDS`]) are marked: widening one of them widens the polytope too
/// (docs/model-format.md, "Top level", paragraph "The roles of `x_max`").
pub fn bound_names(model: &crate::model::Model, idx: &[usize]) -> Vec<String> {
    let n = model.x_max.len();
    let names = model.signals.resolved(n, model.m());
    let pldi = |i: usize| model.robot.is_some() && crate::robot::PLDI_BOUNDS.contains(&i);
    idx.iter()
        .filter(|i| **i < n)
        .map(|&i| {
            format!(
                "{} (x_max[{i}] = {}{})",
                names.states[i].name,
                model.x_max[i],
                if pldi(i) { ", a PLDI bound" } else { "" }
            )
        })
        .collect()
}

/// Aggregate of the SDPs of one stage.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StageStats {
    pub stage: String,
    pub solves: usize,
    pub iterations: u64,
    pub seconds: f64,
    pub max_seconds: f64,
}

/// One family's figures.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FamilySummary {
    pub family: FamilyId,
    pub construction: String,
    /// DD: `tau_max`; IOD: `mati - 1`.
    pub delay_bound: u32,
    /// Budget requested (given, or the family's automatic choice).
    pub requested_budget: u32,
    /// `h_d` actually charged.
    pub certified_delay_margin: u32,
    /// Loud message when the certified margin falls short of the request.
    pub shortfall: Option<String>,
    pub horizon: usize,
    /// Sets built (`N` reached).
    pub n_reached: usize,
    /// `log(vol E(P) / vol(unit ball))` of `T_0` and `T_N`, original coordinates.
    pub log_volume_t0: f64,
    pub log_volume_tn: f64,
    /// Log-volume of every set, to show the growth.
    pub log_volumes: Vec<f64>,
    /// First index after which the sets stop growing (log-volume gain < 1e-6), if any.
    pub stalled_from: Option<usize>,
    /// Log-volume gain of every step `T_{k-1} -> T_k`, `k = 1..N`.
    #[serde(default)]
    pub growth: Vec<f64>,
    /// Steps that enlarge the set (gain >= 1e-6).
    #[serde(default)]
    pub growing_steps: usize,
    /// Why growth ended before `T_N` (the box, the invariance limit or numerics), if it did
    /// (docs/theory.md §13, "Growth and saturated directions").
    #[serde(default)]
    pub growth_end: Option<String>,
    /// Coordinates of `T_N` that touch X_op (frozen directions).
    #[serde(default)]
    pub frozen_at_end: usize,
    /// Those coordinates by name (`[[state]]` names, else `x0..`), each with its bound,
    /// e.g. `e_omega (x_max[4] = 5)` (see [`bound_names`]): the entries of `x_max` that bound `T_N`
    /// (docs/tuning.md, "Which bound of x_max binds").
    #[serde(default)]
    pub frozen_names: Vec<String>,
    pub cond_p0: f64,
    pub cond_pn: f64,
    /// Smallest LMI eigenvalue margin of the terminal SDP (scaled problem).
    pub terminal_margin: f64,
    /// Smallest LMI eigenvalue margin over the sequence SDPs (scaled problem).
    pub min_sequence_margin: f64,
    /// `"verify"` when the two margins above are the re-checked ones of `netmpc verify`
    /// (`F.terminal.lmi` and the minimum of `F.seq.stepI`, see
    /// [`DesignSummary::use_verify_margins`]); `"synthesis"` (the SDPs' own eigenvalue
    /// margins) when the design was not certified.
    #[serde(default)]
    pub margin_source: String,
    /// Window delay margin `h_w` of the terminal law and its `h` (docs/theory.md §11, "The
    /// terminal window check"): from any window with `V <= 1`, delays in `[0, h_w]` keep
    /// the window in `{V <= 1}` and `u` in U. `None` for a Razumikhin terminal or an
    /// uncertified design.
    #[serde(default)]
    pub terminal_window_margin: Option<(u32, u32)>,
}

/// The prediction-error bound and the certified predictive margins
/// (`docs/theory.md` §7, "Delay compensation: the prediction-error bound").
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PredictionSummary {
    pub gamma: f64,
    pub a_max: u32,
    /// `trace(D)`, original and scaled coordinates.
    pub trace_d: f64,
    pub trace_d_scaled: f64,
    /// The regularisation `eps / (trace(D_0) / n)` chosen for `D = D_0 + eps I`.
    pub eps_rel: f64,
    /// `(min, max)` of `rho_{k,j}` over the sets and vertices of DD, IOD.
    pub rho_range: [(f64, f64); 2],
    /// Certified predictive margins of DD, IOD (samples).
    pub margins: [u32; 2],
    /// Binding step `k` and vertex `j` of each margin.
    pub binding: [Option<(usize, usize)>; 2],
    /// Wall time of the whole stage (SDP and radii).
    pub seconds: f64,
}

/// The whole summary.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DesignSummary {
    pub model: String,
    pub tau_max: u32,
    /// `"given"` or `"computed"`.
    pub tau_max_source: String,
    pub families: Vec<FamilySummary>,
    /// `(name, holds, margin, detail)` of (21)-(24) as evaluated by the synthesis.
    pub conditions: Vec<ConditionSummary>,
    pub t_sup: String,
    pub stages: Vec<StageStats>,
    pub notes: Vec<String>,
    pub total_seconds: f64,
    pub total_solves: usize,
    /// Claim counts after certification: certified / empirical / violated.
    pub claims: [usize; 3],
    /// All counts by status, with the substantive (headline) total.
    #[serde(default)]
    pub claim_counts: crate::artifact::ClaimCounts,
    /// The prediction-error bound, when computed.
    #[serde(default)]
    pub prediction: Option<PredictionSummary>,
    /// Why the bound is absent, when its computation failed.
    #[serde(default)]
    pub prediction_failure: Option<String>,
    /// Coverage of the points of `[design] cover` and `--cover` (docs/theory.md §14,
    /// "Coverage").
    #[serde(default)]
    pub coverage: Vec<super::coverage::PointCoverage>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConditionSummary {
    pub name: String,
    pub holds: bool,
    pub margin: f64,
    pub detail: String,
}

/// Group solve records by stage: the text before " at ", " step ", " eps=", " lam=" or
/// " round ".
pub fn stage_stats(solves: &[SolveRecord]) -> Vec<StageStats> {
    let mut out: Vec<StageStats> = Vec::new();
    for s in solves {
        let stage = stage_of(&s.step);
        match out.iter_mut().find(|x| x.stage == stage) {
            Some(x) => {
                x.solves += 1;
                x.iterations += s.iterations as u64;
                x.seconds += s.seconds;
                x.max_seconds = x.max_seconds.max(s.seconds);
            }
            None => out.push(StageStats {
                stage,
                solves: 1,
                iterations: s.iterations as u64,
                seconds: s.seconds,
                max_seconds: s.seconds,
            }),
        }
    }
    out
}

fn stage_of(step: &str) -> String {
    let mut end = step.len();
    for pat in [" at ", " step ", " eps=", " lam=", ", round "] {
        if let Some(i) = step.find(pat) {
            end = end.min(i);
        }
    }
    step[..end].to_string()
}

impl DesignSummary {
    /// Report the margins `netmpc verify` reports (`F.terminal.lmi`, min over
    /// `F.seq.stepI`) instead of the synthesis' own, so that both tools show one number.
    pub fn use_verify_margins(&mut self, claims: &[Claim]) {
        for f in &mut self.families {
            let fam = f.family.as_str();
            let term = format!("{fam}.terminal.lmi");
            let step = format!("{fam}.seq.step");
            let t = claims.iter().find(|c| c.name == term).map(|c| c.margin);
            let s = claims
                .iter()
                .filter(|c| {
                    c.name
                        .strip_prefix(&step)
                        .is_some_and(|r| r.parse::<usize>().is_ok())
                })
                .map(|c| c.margin)
                .reduce(f64::min);
            if let (Some(t), Some(s)) = (t, s) {
                f.terminal_margin = t;
                f.min_sequence_margin = s;
                f.margin_source = "verify".into();
            }
        }
    }

    /// Human-readable multi-line text.
    pub fn to_text(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "design of {:?}: tau_max = {} ({})",
            self.model, self.tau_max, self.tau_max_source
        );
        for f in &self.families {
            let _ = writeln!(s, "\n[{}] terminal: {}", f.family.as_str(), f.construction);
            let _ = writeln!(s, "  delay bound              {}", f.delay_bound);
            let _ = writeln!(
                s,
                "  certified delay margin   {} (requested {})",
                f.certified_delay_margin, f.requested_budget
            );
            if let Some(m) = &f.shortfall {
                let _ = writeln!(s, "  !! {m}");
            }
            let _ = writeln!(
                s,
                "  sets                     N = {} of {}",
                f.n_reached, f.horizon
            );
            let _ = writeln!(
                s,
                "  log-volume T_0 / T_N     {:.4} / {:.4}  (gain {:.4})",
                f.log_volume_t0,
                f.log_volume_tn,
                f.log_volume_tn - f.log_volume_t0
            );
            if !f.growth.is_empty() {
                let _ = writeln!(
                    s,
                    "  growing steps            {} of {} (log-volume gain >= 1e-6; last gain {:.3e}; {} coordinate(s) of T_N touch X_op{})",
                    f.growing_steps,
                    f.growth.len(),
                    f.growth.last().copied().unwrap_or(0.0),
                    f.frozen_at_end,
                    if f.frozen_names.is_empty() {
                        String::new()
                    } else {
                        format!(": {}", f.frozen_names.join(", "))
                    }
                );
            }
            if let Some(k) = f.stalled_from {
                let _ = writeln!(
                    s,
                    "  !! the sets stop growing from T_{k} on (log-volume gain < 1e-6 per step)"
                );
            }
            if let Some(why) = &f.growth_end {
                let _ = writeln!(s, "  !! growth ended at {why}");
            }
            let _ = writeln!(
                s,
                "  cond(P_0) / cond(P_N)    {:.3e} / {:.3e}",
                f.cond_p0, f.cond_pn
            );
            if let Some((hw, h)) = f.terminal_window_margin {
                let _ = writeln!(
                    s,
                    "  terminal window margin   h_w = {hw} of h = {h} (entry with an arbitrary history in {{V <= 1}}; {}.terminal.window.input)",
                    f.family.as_str()
                );
            }
            if f.margin_source == "verify" {
                let fam = f.family.as_str();
                let _ = writeln!(
                    s,
                    "  min margin (as verify)   terminal {:.3e} ({fam}.terminal.lmi), sequence {:.3e} (min {fam}.seq.stepI)",
                    f.terminal_margin, f.min_sequence_margin
                );
            } else {
                let _ = writeln!(
                    s,
                    "  min LMI margin (synth.)  terminal {:.3e}, sequence {:.3e}",
                    f.terminal_margin, f.min_sequence_margin
                );
            }
        }
        let _ = writeln!(s, "\nconditions:");
        for c in &self.conditions {
            let _ = writeln!(
                s,
                "  {:<8} {:<9} margin {:+.3e}  {}",
                c.name,
                if c.holds { "holds" } else { "VIOLATED" },
                c.margin,
                c.detail
            );
        }
        let _ = writeln!(s, "  T_sup    {}", self.t_sup);
        match (&self.prediction, &self.prediction_failure) {
            (Some(p), _) => {
                let _ = writeln!(
                    s,
                    "\ncertified predictive margin: DD {}, IOD {} samples (prediction error bound gamma = {:.6}, a_max = {}, trace D = {:.4e})",
                    p.margins[0], p.margins[1], p.gamma, p.a_max, p.trace_d
                );
                let _ = writeln!(
                    s,
                    "  rho in [{:.3e}, {:.3e}] (DD), [{:.3e}, {:.3e}] (IOD); D = D_0 + eps I, eps = {:.0e} trace(D_0)/n (scaled); {:.3} s",
                    p.rho_range[0].0,
                    p.rho_range[0].1,
                    p.rho_range[1].0,
                    p.rho_range[1].1,
                    p.eps_rel,
                    p.seconds
                );
            }
            (None, Some(why)) => {
                let _ = writeln!(
                    s,
                    "\ncertified predictive margin: none (no prediction error bound: {why})"
                );
            }
            (None, None) => {}
        }
        if !self.coverage.is_empty() {
            let _ = writeln!(
                s,
                "\ncoverage (largest t with t x in T_N, and in the terminal set T_0; t >= 1: x is in the certified region):"
            );
            for c in &self.coverage {
                let pt: Vec<String> = c.point.iter().map(|v| format!("{v}")).collect();
                let _ = writeln!(
                    s,
                    "  x = [{}]   DD t = {:.4} (T_0 {:.4})   IOD t = {:.4} (T_0 {:.4})",
                    pt.join(", "),
                    c.t[0],
                    c.t_terminal[0],
                    c.t[1],
                    c.t_terminal[1]
                );
            }
        }
        let _ = writeln!(
            s,
            "\nSDPs ({} solves, {:.2} s wall total):",
            self.total_solves, self.total_seconds
        );
        let _ = writeln!(
            s,
            "  {:<44} {:>6} {:>7} {:>9} {:>8}",
            "stage", "solves", "iters", "seconds", "max"
        );
        for st in &self.stages {
            let _ = writeln!(
                s,
                "  {:<44} {:>6} {:>7} {:>9.3} {:>8.3}",
                st.stage, st.solves, st.iterations, st.seconds, st.max_seconds
            );
        }
        let _ = writeln!(s, "claims: {}", self.claim_counts);
        for n in &self.notes {
            let _ = writeln!(s, "note: {n}");
        }
        s
    }
}
