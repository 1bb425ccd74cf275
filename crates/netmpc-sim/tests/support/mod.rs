//! Shared by the simulator's integration tests: the Kothare design fixture, a scenario on
//! its polytope with adversarial `alpha`, and a fresh temporary directory.
use netmpc_design::artifact::DesignArtifact;
use netmpc_sim::scenario::{parse_scenario, Scenario};
use std::path::{Path, PathBuf};

/// `tests/fixtures/kothare.json` (written by `netmpc design
/// examples/textbook/kothare_antenna.toml`).
pub fn kothare() -> DesignArtifact {
    DesignArtifact::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/kothare.json"))
        .unwrap()
}

/// `duration` seconds, seed 4, polytopic plant with adversarial `alpha`, initial state on
/// `0.99 T_N` of either family.
pub fn adversarial(duration: &str) -> Scenario {
    let text = format!(
        "duration = {duration}\nseed = 4\n[plant]\nkind = \"polytopic\"\nalpha = \"adversarial\"\ninitial_state = {{ boundary = \"either\", scale = 0.99 }}\n"
    );
    parse_scenario(&text, "test.toml", Path::new(".")).unwrap()
}

/// An empty directory `netmpc-sim-<tag>-<pid>` in the temporary directory.
pub fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("netmpc-sim-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}
