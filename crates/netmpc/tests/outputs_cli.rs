//! Outputs are atomic and safe, resources bounded, errors read once
//! (docs/guarantees.md): the release binary as a hostile or careless user would run it.
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_netmpc"));
    c.env("OPENBLAS_NUM_THREADS", "1");
    c
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn design_fixture() -> PathBuf {
    root().join("crates/netmpc-sim/tests/fixtures/kothare.json")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("netmpc-out-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

const SCENARIO: &str = r#"
duration = 3.0
seed = 5
[plant]
kind = "polytopic"
alpha = "adversarial"
initial_state = { boundary = "either", scale = 0.9 }
"#;

fn simulate(scen: &Path, out: &Path, extra: &[&str]) -> Output {
    bin()
        .arg("simulate")
        .arg(design_fixture())
        .arg("--scenario")
        .arg(scen)
        .arg("--out")
        .arg(out)
        .arg("--no-plots")
        .args(extra)
        .output()
        .unwrap()
}

#[cfg(unix)]
#[test]
fn design_does_not_follow_a_planted_tmp_link() {
    let d = tmp("sym");
    let victim = d.join("victim.txt");
    std::fs::write(&victim, "precious").unwrap();
    std::os::unix::fs::symlink(&victim, d.join("sym.json.tmp")).unwrap();
    let o = bin()
        .args(["design", "--quiet", "--threads", "1"])
        .arg(root().join("examples/textbook/double_integrator.toml"))
        .arg("-o")
        .arg(d.join("sym.json"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");
    assert!(std::fs::read_to_string(d.join("sym.json"))
        .unwrap()
        .contains("\"schema\""));
    // Stage messages reach stderr even without a terminal.
    assert!(stderr(&o).contains("== SDP size"), "{}", stderr(&o));
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn design_refuses_sdps_beyond_the_limits() {
    let d = tmp("big");
    let n = 30;
    let row = |i: usize| {
        let v: Vec<String> = (0..n)
            .map(|j| if i == j { "-0.5".into() } else { "0.0".into() })
            .collect();
        format!("[{}]", v.join(", "))
    };
    let a: Vec<String> = (0..n).map(row).collect();
    let b: Vec<String> = (0..n).map(|_| "[1.0]".to_string()).collect();
    let mut t = format!(
        "name = \"big\"\nsampling_time = 0.1\ndiscretization = \"zoh\"\nu_max = [1.0]\nx_max = [{}]\n",
        vec!["1.0"; n].join(", ")
    );
    for _ in 0..2 {
        t += &format!(
            "[[vertex]]\na = [{}]\nb = [{}]\n",
            a.join(", "),
            b.join(", ")
        );
    }
    t += "[network]\nmati = 8\ntau_c_max = 1\n[design]\nhorizon = 5\n";
    std::fs::write(d.join("big.toml"), t).unwrap();
    let start = std::time::Instant::now();
    let o = bin()
        .args(["design", "--quiet"])
        .arg(d.join("big.toml"))
        .arg("-o")
        .arg(d.join("big.json"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(
        err.contains("too large") && err.contains("--force"),
        "{err}"
    );
    assert!(start.elapsed().as_secs() < 20, "refused before solving");
    assert!(!d.join("big.json").exists());
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn a_rerun_leaves_no_stale_file_and_no_marker() {
    let d = tmp("stale");
    std::fs::write(d.join("s.toml"), SCENARIO).unwrap();
    let run = d.join("run");
    std::fs::create_dir_all(&run).unwrap();
    std::fs::write(run.join("robot_path.csv"), "an older robot run").unwrap();
    std::fs::write(run.join("summary.json"), "{}").unwrap();
    let o = simulate(&d.join("s.toml"), &run, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!run.join("robot_path.csv").exists(), "stale file survived");
    assert!(!run.join("INCOMPLETE").exists());
    let mut names: Vec<String> = std::fs::read_dir(&run)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["report.html", "summary.json", "trace.csv"]);
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn failed_commands_leave_no_directory_and_say_the_reason_once() {
    let d = tmp("fail");
    // A scenario with the wrong dimension fails after loading: no directory is left.
    std::fs::write(
        d.join("bad.toml"),
        SCENARIO.replace(
            "{ boundary = \"either\", scale = 0.9 }",
            "[1.0, 2.0, 3.0, 4.0, 5.0]",
        ),
    )
    .unwrap();
    let o = simulate(&d.join("bad.toml"), &d.join("x/y"), &[]);
    assert!(!o.status.success());
    assert!(!d.join("x").exists(), "empty output directory left behind");
    // A directory given as the design: the OS reason appears once.
    let o = bin()
        .arg("simulate")
        .arg(&d)
        .arg("--scenario")
        .arg(d.join("bad.toml"))
        .arg("--out")
        .arg(d.join("z"))
        .output()
        .unwrap();
    let err = stderr(&o);
    assert!(!o.status.success());
    assert_eq!(err.matches("os error 21").count(), 1, "{err}");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn long_runs_are_bounded() {
    let d = tmp("long");
    std::fs::write(
        d.join("huge.toml"),
        SCENARIO.replace("duration = 3.0", "duration = 1e15"),
    )
    .unwrap();
    let o = simulate(&d.join("huge.toml"), &d.join("r"), &["--no-trace"]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("limit of 10000000 samples"),
        "{}",
        stderr(&o)
    );
    assert!(!d.join("r").exists());
    // 10^7 robot samples (n = 5, m = 2): trace.csv estimated at 2.4 GB > 2 GB is refused
    // before anything runs, with the way out.
    let paper = std::fs::read_to_string(root().join("examples/robot/paper.toml")).unwrap();
    let long: String = paper
        .lines()
        .map(|l| {
            if l.starts_with("duration") {
                "duration = 100000.0".to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    std::fs::write(d.join("robot.toml"), long).unwrap();
    let o = bin()
        .arg("simulate")
        .arg(root().join("crates/netmpc-design/tests/fixtures/designs/robot.json"))
        .arg("--scenario")
        .arg(d.join("robot.toml"))
        .arg("--out")
        .arg(d.join("r"))
        .output()
        .unwrap();
    let err = stderr(&o);
    assert!(!o.status.success());
    assert!(
        err.contains("trace.csv is estimated at 2.4 GB") && err.contains("--trace-every"),
        "{err}"
    );
    assert!(!d.join("r").exists());
    std::fs::remove_dir_all(&d).ok();
}

#[cfg(unix)]
#[test]
fn sigterm_during_simulate_leaves_a_marked_or_no_run_dir() {
    let d = tmp("sigterm");
    std::fs::write(
        d.join("s.toml"),
        SCENARIO.replace("duration = 3.0", "duration = 500000.0"),
    )
    .unwrap();
    let run = d.join("run");
    std::fs::create_dir_all(&run).unwrap();
    std::fs::write(run.join("summary.json"), "{\"old\": true}").unwrap();
    let mut child = bin()
        .arg("simulate")
        .arg(design_fixture())
        .arg("--scenario")
        .arg(d.join("s.toml"))
        .arg("--out")
        .arg(&run)
        .arg("--no-plots")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Wait until the run has started (marker written), then SIGTERM.
    let t0 = std::time::Instant::now();
    while !run.join("INCOMPLETE").exists() {
        assert!(t0.elapsed().as_secs() < 30);
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    std::thread::sleep(std::time::Duration::from_millis(300));
    let st = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let st = child.wait().unwrap();
    assert_eq!(st.code(), Some(130));
    let names: Vec<String> = std::fs::read_dir(&run)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        ["INCOMPLETE"],
        "no partial or older output beside the marker"
    );
    std::fs::remove_dir_all(&d).ok();
}
