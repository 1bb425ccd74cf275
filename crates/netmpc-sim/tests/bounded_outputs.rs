//! Run outputs are bounded and atomic: decimated traces, the step limit, compact floats,
//! no temporary file left behind (the interrupt test is in `interrupt.rs`: the stop
//! request is process-wide).
use netmpc_sim::ncs_roles::NcsOptions;
use netmpc_sim::run::{run_ncs_with, OutputOptions, RunError};

mod support;
use support::{adversarial as scenario, kothare as design, tmp};

#[test]
fn trace_every_decimates_and_floats_are_compact() {
    let d = design();
    let dir = tmp("every");
    let out = run_ncs_with(
        &d,
        &scenario("10.0"),
        1,
        NcsOptions::default(),
        Some(&dir),
        OutputOptions {
            trace_every: 7,
            ..Default::default()
        },
    )
    .unwrap();
    let text = std::fs::read_to_string(dir.join("trace.csv")).unwrap();
    assert_eq!(
        text.lines().count() as u64 - 1,
        out.summary.steps.div_ceil(7)
    );
    // Tiny values are written as 1.2e-40, never as long fixed notation.
    for l in text.lines() {
        assert!(!l.contains("0.0000000"), "{l}");
    }
    // No temporary file is left behind.
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["trace.csv"]);
    let dir2 = tmp("notrace");
    run_ncs_with(
        &d,
        &scenario("1.0"),
        1,
        NcsOptions::default(),
        Some(&dir2),
        OutputOptions {
            trace_every: 0,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(std::fs::read_dir(&dir2).unwrap().count(), 0);
}

#[test]
fn absurd_durations_are_refused() {
    let d = design();
    let e = run_ncs_with(
        &d,
        &scenario("1e15"),
        1,
        NcsOptions::default(),
        None,
        OutputOptions::default(),
    )
    .err()
    .expect("refused");
    assert!(matches!(e, RunError::TooLong { .. }), "{e}");
    assert!(e.to_string().contains("limit"), "{e}");
}

/// A sampling time so small that `duration / tc` overflows: every scheme refuses the run
/// before allocating anything per sample (the comparison used to draw its fate tapes
/// first and abort on "capacity overflow"). The design's structural check refuses such a
/// `T_c` too; this is the simulator's own guard.
#[test]
fn overflowing_step_counts_are_refused_by_every_scheme() {
    let mut d = design();
    d.model.sampling_time = 1e-300;
    let sc = scenario("120");
    assert!(matches!(
        netmpc_sim::run::checked_steps(&sc, 1e-300),
        Err(RunError::TooLong {
            steps: u64::MAX,
            ..
        })
    ));
    assert!(matches!(
        netmpc_sim::run::checked_steps(&sc, f64::MIN_POSITIVE / 4.0),
        Err(RunError::TooLong { .. })
    ));
    let e = run_ncs_with(
        &d,
        &sc,
        1,
        NcsOptions::default(),
        None,
        OutputOptions::default(),
    )
    .err()
    .expect("refused");
    assert!(matches!(e, RunError::TooLong { .. }), "{e}");
    let e = netmpc_sim::ndc::compare::run_pair(
        &d,
        &sc,
        1,
        &netmpc_sim::ndc::NdcSettings::default(),
        NcsOptions::default(),
    )
    .err()
    .expect("refused");
    assert!(
        matches!(
            e,
            netmpc_sim::ndc::compare::CompareError::Run(RunError::TooLong { .. })
        ),
        "{e}"
    );
}

#[test]
fn in_memory_trace_matches_trace_csv() {
    let d = design();
    let dir = tmp("memtrace");
    let out = run_ncs_with(
        &d,
        &scenario("2.0"),
        3,
        NcsOptions::default(),
        Some(&dir),
        OutputOptions {
            trace_every: 1,
            keep_trace: true,
        },
    )
    .unwrap();
    let mem = out.trace.expect("keep_trace");
    let text = std::fs::read_to_string(dir.join("trace.csv")).unwrap();
    let rows: Vec<Vec<&str>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), mem.len());
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r[0].parse::<u64>().unwrap(), mem.k[i]);
        for j in 0..mem.n {
            assert_eq!(
                r[2 + j].parse::<f64>().unwrap(),
                mem.state(j)[i],
                "row {i} x{j}"
            );
        }
        let tau: Option<u32> = r[2 + mem.n + mem.m].parse().ok();
        assert_eq!(tau, mem.tau_sc[i], "row {i}");
        assert_eq!(r[2 + mem.n + mem.m + 7] == "1", mem.certified[i], "row {i}");
    }
    std::fs::remove_dir_all(&dir).ok();
}
