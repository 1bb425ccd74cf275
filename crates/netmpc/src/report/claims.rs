//! The claims table of a report: every claim of the design with its status, margin and
//! what was checked. The status is shown as the artifact writes it (any status string,
//! `certified`, `empirical`, `violated` or a newer one), never re-interpreted.
use super::html::escape;
use netmpc_design::artifact::DesignArtifact;
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// The status string of a claim as serialized in the artifact.
fn status_of(c: &netmpc_design::artifact::Claim) -> String {
    match serde_json::to_value(c.status) {
        Ok(serde_json::Value::String(s)) => s,
        Ok(v) => v.to_string(),
        Err(_) => format!("{:?}", c.status),
    }
}

/// A CSS class from a status string (letters only).
fn class(s: &str) -> String {
    s.chars().filter(|c| c.is_ascii_alphanumeric()).collect()
}

/// The claims section: counts by status, then the full table (collapsed when long).
pub fn claims_section(d: &DesignArtifact) -> String {
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    for c in &d.claims {
        *counts.entry(status_of(c)).or_default() += 1;
    }
    let mut s = String::new();
    let _ = writeln!(s, "<h2>Claims of the design</h2>");
    let _ = writeln!(
        s,
        "<p>Every claim is recorded as the design artifact states it: <code>certified</code> \
         (re-checked without the solver), <code>empirical</code> (sampled or simulated, not \
         proved) or <code>violated</code> (checked and found false). {} claims.</p>",
        d.claims.len()
    );
    let _ = writeln!(
        s,
        "<table class=\"grid\" id=\"claim-counts\"><tr><th>status</th><th>claims</th></tr>"
    );
    for (k, v) in &counts {
        let _ = writeln!(
            s,
            "<tr><td class=\"{}\">{}</td><td class=\"num\">{v}</td></tr>",
            class(k),
            escape(k)
        );
    }
    s.push_str("</table>\n");
    let open = if d.claims.len() <= 40 { " open" } else { "" };
    let _ = writeln!(
        s,
        "<details{open}><summary>All {} claims</summary>\n<table class=\"grid\" id=\"claims\">\
         <tr><th>claim</th><th>status</th><th>margin</th><th>what was checked</th></tr>",
        d.claims.len()
    );
    for c in &d.claims {
        let st = status_of(c);
        let _ = writeln!(
            s,
            "<tr><td><code>{}</code></td><td class=\"{}\">{}</td><td class=\"num\">{:.3e}</td><td>{}</td></tr>",
            escape(&c.name),
            class(&st),
            escape(&st),
            c.margin,
            escape(&c.detail)
        );
    }
    s.push_str("</table></details>\n");
    s
}
