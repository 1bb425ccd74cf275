//! A stop request (SIGINT/SIGTERM in the CLI) ends a run early with
//! `RunError::Interrupted` and commits no output (alone in this binary: the request is
//! process-wide).
use netmpc_design::artifact::DesignArtifact;
use netmpc_sim::ncs_roles::NcsOptions;
use netmpc_sim::run::{run_ncs_with, OutputOptions, RunError};
use netmpc_sim::scenario::parse_scenario;
use std::path::{Path, PathBuf};

fn design() -> DesignArtifact {
    DesignArtifact::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/kothare.json"))
        .unwrap()
}

fn scenario(duration: &str) -> netmpc_sim::scenario::Scenario {
    let text = format!(
        "duration = {duration}\nseed = 4\n[plant]\nkind = \"polytopic\"\nalpha = \"adversarial\"\ninitial_state = {{ boundary = \"either\", scale = 0.99 }}\n"
    );
    parse_scenario(&text, "test.toml", Path::new(".")).unwrap()
}

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("netmpc-sim-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn interrupted_run_commits_nothing() {
    let d = design();
    let dir = tmp("interrupt");
    std::fs::write(dir.join("trace.csv"), "old").unwrap();
    netmpc_sim::stop::request();
    let e = run_ncs_with(
        &d,
        &scenario("10.0"),
        1,
        NcsOptions::default(),
        Some(&dir),
        OutputOptions::default(),
    )
    .err()
    .expect("interrupted");
    assert!(matches!(e, RunError::Interrupted), "{e}");
    // The old file is untouched (the run dir guard of the CLI removes it first), and no
    // temporary file is left.
    assert_eq!(
        std::fs::read_to_string(dir.join("trace.csv")).unwrap(),
        "old"
    );
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
}
