//! Loading a design **for use** (`simulate`, `campaign`, `compare`, `run`, the UDP nodes,
//! `bench-online`, `relay --design`): the one place that reads a `DESIGN.json`, checks its
//! content hash and re-runs the fast solver-free certificate checks before anything is
//! built from it (`docs/guarantees.md`, "What is checked at load").
//!
//! - **Content hash** ([`content_hash`]): BLAKE3 of the canonical serialization of the
//!   whole JSON document except the top-level `content_hash` field (object keys sorted,
//!   compact, numbers as written). `DesignArtifact::save` (hence `netmpc design`) writes
//!   it; a missing or different hash is a load failure.
//! - **Fast checks** ([`fast_check`]): every `certified` check of [`crate::certify`]
//!   (LMIs, containments, nesting, radii, (21)-(24), `T_sup`, structure), compared with the
//!   stored claims as `netmpc verify` does. The sampled checks (boundary sampling and the
//!   terminal simulations) are not re-run: they take ~97 % of `verify`'s time on the
//!   robot design and can only ever be `empirical`. Stored empirical claims are therefore
//!   not required to be reproduced.
//!
//! [`LoadPolicy::Verified`] refuses a design on any failure; [`LoadPolicy::Unverified`]
//! (the CLI's `--unverified`) uses it anyway and records the failures in [`LoadRecord`],
//! which every result file carries. A design that does not parse or whose `structure`
//! check fails (wrong dimensions, non-finite numbers, non-positive sampling time, absurd
//! network constants) is refused under both policies: nothing sound can be built from it.
use crate::artifact::{ArtifactError, ClaimStatus, DesignArtifact};
use crate::certify::{certify, CertReport, CertifySettings, ClaimMismatch};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::path::Path;
use std::time::Instant;

/// Top-level JSON field holding the content hash (lowercase hex BLAKE3, 64 digits).
pub const HASH_FIELD: &str = "content_hash";

/// What to do with a design that fails a load check.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LoadPolicy {
    /// Refuse it (the default of every command).
    Verified,
    /// Use it anyway (`--unverified`); the failures are recorded.
    Unverified,
}

/// Outcome of the content-hash check.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum HashCheck {
    /// The stored hash equals the recomputed one.
    Ok,
    /// The file has no `content_hash` (written by an older netmpc, or removed).
    Missing,
    /// The stored hash differs: the file was edited after `netmpc design` wrote it.
    Mismatch,
}

/// What was checked when a design was loaded; recorded in `summary.json`,
/// `campaign.json`, `comparison.json` and the UDP run summary as `design`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LoadRecord {
    /// The design file as given on the command line.
    pub path: String,
    /// The hash recomputed from the file (what results are attributed to).
    pub content_hash: String,
    /// The hash stored in the file, if any.
    pub stored_hash: Option<String>,
    pub hash_check: HashCheck,
    /// Which checks ran: `"fast"` (every certified check, no sampling).
    pub checks: String,
    /// Number of checks re-run and how many of them are certified.
    pub checks_run: usize,
    pub checks_certified: usize,
    /// True when the hash matched and no check failed.
    pub verified: bool,
    /// True when the command ran with `--unverified`.
    pub unverified_flag: bool,
    /// Names of the failed checks (`content_hash`, claim names), empty when verified.
    pub failed: Vec<String>,
    /// Wall time of the load checks (s).
    pub seconds: f64,
}

/// A design that passed the load checks (or was accepted under `--unverified`).
#[derive(Clone, Debug)]
pub struct LoadedDesign {
    pub artifact: DesignArtifact,
    pub record: LoadRecord,
}

/// Why a design was not loaded.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    #[error(transparent)]
    Artifact(#[from] ArtifactError),
    #[error(
        "{path}: unusable design (check `structure` failed, refused even with --unverified): {msg}"
    )]
    Structure { path: String, msg: String },
    #[error("{path}: design refused: {} load check(s) failed: {}; run `netmpc verify {path}` for the full report, re-run `netmpc design`, or pass --unverified to use it anyway (recorded in the results)", failed.len(), details.join("; "))]
    Rejected {
        path: String,
        failed: Vec<String>,
        details: Vec<String>,
    },
}

/// Canonical serialization: object keys sorted at every level, compact, numbers printed
/// as parsed; the top-level [`HASH_FIELD`] is left out.
pub fn canonical_json(v: &Value) -> String {
    let mut out = String::new();
    write_canonical(v, true, &mut out);
    out
}

fn write_canonical(v: &Value, top: bool, out: &mut String) {
    match v {
        Value::Object(map) => {
            let mut keys: Vec<&String> = map
                .keys()
                .filter(|k| !(top && k.as_str() == HASH_FIELD))
                .collect();
            keys.sort();
            out.push('{');
            for (i, k) in keys.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                out.push_str(&Value::String((*k).clone()).to_string());
                out.push(':');
                write_canonical(&map[k.as_str()], false, out);
            }
            out.push('}');
        }
        Value::Array(a) => {
            out.push('[');
            for (i, x) in a.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                write_canonical(x, false, out);
            }
            out.push(']');
        }
        other => out.push_str(&other.to_string()),
    }
}

/// BLAKE3 (lowercase hex) of [`canonical_json`].
pub fn content_hash(v: &Value) -> String {
    blake3::hash(canonical_json(v).as_bytes())
        .to_hex()
        .to_string()
}

/// Pretty JSON of an artifact with its content hash as the first field. The hash is
/// computed from the text as it will be parsed back, so that `load` recomputes exactly
/// the same number whatever the float parser does.
pub fn to_json_with_hash(a: &DesignArtifact) -> Result<String, serde_json::Error> {
    let mut v = serde_json::to_value(a)?;
    if let Value::Object(m) = &mut v {
        m.remove(HASH_FIELD);
    }
    let text = serde_json::to_string_pretty(&v)?;
    let parsed: Value = serde_json::from_str(&text)?;
    let h = content_hash(&parsed);
    // `text` is a pretty-printed object: "{\n  ...". Insert the hash as its first field.
    let rest = text.strip_prefix('{').unwrap_or(&text);
    let sep = if rest.trim() == "}" { "" } else { "," };
    Ok(format!("{{\n  \"{HASH_FIELD}\": \"{h}\"{sep}{rest}"))
}

/// The content-hash check of a design file's text: `(outcome, recomputed, stored)`.
/// `Err` when the text is not JSON or the stored hash is not a string.
pub fn check_hash(text: &str) -> Result<(HashCheck, String, Option<String>), String> {
    let value: Value = serde_json::from_str(text).map_err(|e| e.to_string())?;
    let computed = content_hash(&value);
    let stored = match value.get(HASH_FIELD) {
        None => None,
        Some(Value::String(s)) => Some(s.clone()),
        Some(_) => return Err(format!("field `{HASH_FIELD}` must be a string")),
    };
    let check = match &stored {
        None => HashCheck::Missing,
        Some(s) if s.eq_ignore_ascii_case(&computed) => HashCheck::Ok,
        Some(_) => HashCheck::Mismatch,
    };
    Ok((check, computed, stored))
}

/// The fast check: every certified check, no sampling (module docs). Returns the
/// report, the unsupported stored claims and the failed check names.
pub fn fast_check(a: &DesignArtifact) -> (CertReport, Vec<ClaimMismatch>, Vec<String>) {
    let settings = CertifySettings::default().with_samples(0).with_sim_steps(0);
    let report = certify(a, &settings);
    // Stored empirical claims are sampled ones, not re-run here.
    let mismatches: Vec<ClaimMismatch> = report
        .compare_with_stored(&a.claims)
        .into_iter()
        .filter(|m| !(m.stored == ClaimStatus::Empirical && m.rechecked.is_none()))
        .collect();
    let mut failed: Vec<String> = report.failures().iter().map(|c| c.name.clone()).collect();
    for m in &mismatches {
        if !failed.contains(&m.name) {
            failed.push(m.name.clone());
        }
    }
    (report, mismatches, failed)
}

/// Read `path`, check structure, content hash and the fast certificates (module docs).
pub fn load_verified(path: &Path, policy: LoadPolicy) -> Result<LoadedDesign, LoadError> {
    let p = path.display().to_string();
    let start = Instant::now();
    let text = std::fs::read_to_string(path).map_err(|source| ArtifactError::Io {
        path: p.clone(),
        source,
    })?;
    let artifact = DesignArtifact::from_json(&text).map_err(|e| at_path(e, &p))?;
    let (hash_check, computed, stored) = check_hash(&text).map_err(|msg| LoadError::Structure {
        path: p.clone(),
        msg,
    })?;
    let (report, mismatches, mut failed) = fast_check(&artifact);
    if let Some(c) = report.get("structure").filter(|c| !c.holds()) {
        return Err(LoadError::Structure {
            path: p,
            msg: c.detail.clone(),
        });
    }
    let mut details: Vec<String> = Vec::new();
    match hash_check {
        HashCheck::Ok => {}
        HashCheck::Missing => details.push(format!(
            "content_hash: the file has no `{HASH_FIELD}` (not written by this netmpc's `design`)"
        )),
        HashCheck::Mismatch => details.push(format!(
            "content_hash: stored {} but the content hashes to {computed}: the file was edited after `netmpc design` wrote it",
            stored.as_deref().unwrap_or("")
        )),
    }
    if hash_check != HashCheck::Ok {
        failed.insert(0, HASH_FIELD.to_string());
    }
    for c in report.failures() {
        details.push(format!("{} ({})", c.name, c.detail));
    }
    for m in &mismatches {
        if report.get(&m.name).is_none_or(|c| c.holds()) {
            details.push(format!("{} ({})", m.name, m.problem));
        }
    }
    let record = LoadRecord {
        path: p.clone(),
        content_hash: computed,
        stored_hash: stored,
        hash_check,
        checks: "fast".into(),
        checks_run: report.checks.len(),
        checks_certified: report.count(ClaimStatus::Certified),
        verified: failed.is_empty(),
        unverified_flag: policy == LoadPolicy::Unverified,
        failed: failed.clone(),
        seconds: start.elapsed().as_secs_f64(),
    };
    if !failed.is_empty() && policy == LoadPolicy::Verified {
        const SHOWN: usize = 8;
        if details.len() > SHOWN {
            let more = details.len() - SHOWN;
            details.truncate(SHOWN);
            details.push(format!("... and {more} more"));
        }
        return Err(LoadError::Rejected {
            path: p,
            failed,
            details,
        });
    }
    Ok(LoadedDesign { artifact, record })
}

/// Put the real path into an error of [`DesignArtifact::from_json`].
fn at_path(e: ArtifactError, p: &str) -> ArtifactError {
    let path = p.to_string();
    match e {
        ArtifactError::Parse { msg, .. } => ArtifactError::Parse { path, msg },
        ArtifactError::Schema { found, .. } => ArtifactError::Schema { path, found },
        ArtifactError::Inconsistent { msg, .. } => ArtifactError::Inconsistent { path, msg },
        other => other,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::certify::analytic::analytic_design;

    fn tmp(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("netmpc-load-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d.join(name)
    }

    #[test]
    fn canonical_form_ignores_key_order_and_the_hash() {
        let a: Value =
            serde_json::from_str(r#"{"b": [1, 2.5], "a": {"y": 1, "x": null}}"#).unwrap();
        let b: Value = serde_json::from_str(
            r#"{"content_hash": "zz", "a": {"x": null, "y": 1}, "b": [1, 2.5]}"#,
        )
        .unwrap();
        assert_eq!(canonical_json(&a), r#"{"a":{"x":null,"y":1},"b":[1,2.5]}"#);
        assert_eq!(content_hash(&a), content_hash(&b));
    }

    #[test]
    fn saved_design_loads_verified_and_an_edit_is_refused() {
        let p = tmp("ok.json");
        analytic_design(3).save(&p).unwrap();
        let d = load_verified(&p, LoadPolicy::Verified).unwrap();
        assert_eq!(d.record.hash_check, HashCheck::Ok);
        assert!(d.record.verified && d.record.failed.is_empty());
        assert_eq!(
            d.record.stored_hash.as_deref(),
            Some(&*d.record.content_hash)
        );
        // A harmless-looking edit (the generator string) breaks only the hash.
        let text = std::fs::read_to_string(&p).unwrap();
        let edited = text.replacen("\"generator\": \"", "\"generator\": \"x", 1);
        assert_ne!(text, edited);
        std::fs::write(&p, edited).unwrap();
        let e = load_verified(&p, LoadPolicy::Verified)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("content_hash") && e.contains("--unverified"),
            "{e}"
        );
        let d = load_verified(&p, LoadPolicy::Unverified).unwrap();
        assert_eq!(d.record.hash_check, HashCheck::Mismatch);
        assert_eq!(d.record.failed, vec!["content_hash".to_string()]);
        assert!(d.record.unverified_flag && !d.record.verified);
    }

    #[test]
    fn violated_claims_are_named() {
        let mut a = analytic_design(3);
        a.dd.sets[1] *= 1.05;
        let p = tmp("tampered.json");
        a.save(&p).unwrap(); // a fresh hash: only the certificates catch it
        let e = load_verified(&p, LoadPolicy::Verified)
            .unwrap_err()
            .to_string();
        assert!(e.contains("dd.seq"), "{e}");
        let d = load_verified(&p, LoadPolicy::Unverified).unwrap();
        assert!(d.record.failed.iter().any(|f| f.starts_with("dd.seq")));
    }

    #[test]
    fn structure_failures_are_refused_even_unverified() {
        let mut a = analytic_design(3);
        a.model.sampling_time = -0.1;
        let p = tmp("neg_tc.json");
        a.save(&p).unwrap();
        let e = load_verified(&p, LoadPolicy::Unverified)
            .unwrap_err()
            .to_string();
        assert!(e.contains("sampling_time"), "{e}");
    }
}
