//! Shared by the tamper tests: the certify settings, and "this edit breaks a check that
//! held before".
use netmpc_design::artifact::DesignArtifact;
use netmpc_design::certify::{certify, CertifySettings};

pub fn settings() -> CertifySettings {
    CertifySettings::default()
        .with_samples(200)
        .with_sim_steps(50)
}

/// Names of the checks that fail on `a` but not on `base` (for a valid base: every
/// failure). A synthesised fixture may itself fail some checks (solver accuracy); the
/// tampering must then break something *new*.
pub fn new_failures(base: &DesignArtifact, a: &DesignArtifact) -> Vec<String> {
    let old: Vec<String> = certify(base, &settings())
        .failures()
        .iter()
        .map(|c| c.name.clone())
        .collect();
    certify(a, &settings())
        .failures()
        .iter()
        .map(|c| c.name.clone())
        .filter(|n| !old.contains(n))
        .collect()
}

/// The edit `a` of `base` breaks a new check whose name starts with one of `expect_prefix`.
pub fn assert_fails(base: &DesignArtifact, a: &DesignArtifact, what: &str, expect_prefix: &[&str]) {
    let f = new_failures(base, a);
    assert!(!f.is_empty(), "{what}: certify reported no new failure");
    assert!(
        f.iter()
            .any(|c| expect_prefix.iter().any(|p| c.starts_with(p))),
        "{what}: new failures {f:?} do not include {expect_prefix:?}"
    );
}
