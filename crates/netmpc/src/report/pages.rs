//! The headline numbers of each command's report.
use netmpc_sim::campaign::Aggregate;
use netmpc_sim::output::Summary;

fn pct(k: u64, of: u64) -> String {
    if of == 0 {
        "0".into()
    } else {
        format!("{k} ({:.1} % of samples)", 100.0 * k as f64 / of as f64)
    }
}

/// Headline numbers of one simulated (or UDP) run.
pub fn summary_rows(s: &Summary, tc: f64) -> Vec<(String, String)> {
    let mut r = vec![
        ("scheme".to_string(), s.scheme.clone()),
        (
            "samples".into(),
            format!("{} ({:.2} s at T_c = {tc} s)", s.steps, s.steps as f64 * tc),
        ),
        ("IAE = sum T_c ||x||".into(), format!("{:.4}", s.iae)),
        ("ISE = sum T_c x'x".into(), format!("{:.4}", s.ise)),
        (
            "settling time (5 % of ||x(0)||)".into(),
            s.settling_time
                .map_or("not settled".into(), |t| format!("{t} s")),
        ),
        (
            "escapes (true state outside T_N^DD and T_N^IOD)".into(),
            pct(s.escapes, s.steps),
        ),
        (
            "input violations".into(),
            format!(
                "{} (max |u|/bound {:.3})",
                s.input_violations, s.max_input_ratio
            ),
        ),
        (
            "uncertified commands".into(),
            pct(s.uncertified_steps, s.steps),
        ),
        ("data-loss samples".into(), pct(s.data_loss_steps, s.steps)),
        (
            "feedback-loss samples".into(),
            pct(s.feedback_loss_steps, s.steps),
        ),
        ("solver fallbacks".into(), s.infeasible_steps.to_string()),
        (
            "saturated samples".into(),
            format!("{:.1} %", 100.0 * s.saturated_fraction),
        ),
        (
            "controller step p50 / p99 / max".into(),
            format!(
                "{} / {} / {} ns",
                s.controller_step_ns.p50, s.controller_step_ns.p99, s.controller_step_ns.max
            ),
        ),
        (
            "bits per sample to the actuator".into(),
            format!("{:.1}", s.bits_per_step),
        ),
    ];
    if let Some(p) = s.pldi_validity_violations {
        r.push(("PLDI validity violations (robot)".into(), pct(p, s.steps)));
    }
    if let Some(c) = &s.compensation {
        r.push(("delay compensation".into(), c.clone()));
    }
    if let Some(d) = &s.design_check {
        r.push((
            "design load check".into(),
            format!(
                "{} ({} checks, {} certified{})",
                if d.verified {
                    "verified"
                } else {
                    "NOT verified"
                },
                d.checks_run,
                d.checks_certified,
                if d.failed.is_empty() {
                    String::new()
                } else {
                    format!(", failed: {}", d.failed.join(", "))
                }
            ),
        ));
    }
    r
}

/// Headline numbers of a campaign.
pub fn campaign_rows(a: &Aggregate) -> Vec<(String, String)> {
    vec![
        ("runs".to_string(), a.runs.to_string()),
        ("samples (all runs)".into(), a.steps.to_string()),
        (
            "failing runs (input violation or escape)".into(),
            a.failed_runs.to_string(),
        ),
        (
            "runs starting inside T_N (of them failing)".into(),
            format!(
                "{} ({})",
                a.runs_started_inside, a.failed_runs_started_inside
            ),
        ),
        ("escapes (all runs)".into(), a.escapes.to_string()),
        (
            "input violations (all runs)".into(),
            a.input_violations.to_string(),
        ),
        (
            "runs with uncertified commands".into(),
            a.runs_with_uncertified_steps.to_string(),
        ),
        ("runs settled (5 % band)".into(), a.runs_settled.to_string()),
        (
            "mean IAE / ISE".into(),
            format!("{:.4} / {:.4}", a.mean_iae, a.mean_ise),
        ),
        (
            "worst IAE (seed)".into(),
            format!("{:.4} ({})", a.worst_iae.value, a.worst_iae.seed),
        ),
        (
            "worst escapes (seed)".into(),
            format!("{} ({})", a.worst_escapes.value, a.worst_escapes.seed),
        ),
        (
            "worst controller step (seed)".into(),
            format!(
                "{} ns ({})",
                a.worst_controller_step_ns.value, a.worst_controller_step_ns.seed
            ),
        ),
        (
            "PLDI validity violations (all runs)".into(),
            a.pldi_validity_violations
                .map_or("not applicable".into(), |v| v.to_string()),
        ),
        (
            "failing seeds".into(),
            if a.failing_seeds.is_empty() {
                "none".into()
            } else {
                a.failing_seeds
                    .iter()
                    .take(20)
                    .map(u64::to_string)
                    .collect::<Vec<_>>()
                    .join(", ")
            },
        ),
    ]
}
