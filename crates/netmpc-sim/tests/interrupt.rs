//! A stop request (SIGINT/SIGTERM in the CLI) ends a run early with
//! `RunError::Interrupted` and commits no output (alone in this binary: the request is
//! process-wide).
use netmpc_sim::ncs_roles::NcsOptions;
use netmpc_sim::run::{run_ncs_with, OutputOptions, RunError};

mod support;
use support::{adversarial as scenario, kothare as design, tmp};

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
