//! `netmpc run` end to end on loopback: four processes, authenticated packets, the
//! simulator's outputs, and results consistent with `netmpc simulate` on the same
//! design, scenario and seed.
#[path = "udp_common.rs"]
mod common;
use common::*;

#[test]
fn run_matches_simulator_and_reports_nodes() {
    let dir = tmp("e2e");
    let design = small_design(&dir);
    let scen = fixture("small-scenario.toml");
    let udp = dir.join("udp");
    let s = run(&design, &scen, &udp, &["--speed", "5"]);

    // Simulator on the same inputs.
    let sim = dir.join("sim");
    let o = std::process::Command::new(BIN)
        .arg("simulate")
        .arg(&design)
        .arg("--scenario")
        .arg(&scen)
        .arg("--out")
        .arg(&sim)
        .arg("--no-plots")
        .env("OPENBLAS_NUM_THREADS", "1")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let t = json(&sim.join("summary.json"));

    assert_eq!(s["steps"], 600);
    assert_eq!(s["input_violations"], 0);
    assert_eq!(s["escapes"], 0);
    let (iae_udp, iae_sim) = (s["iae"].as_f64().unwrap(), t["iae"].as_f64().unwrap());
    assert!(
        (iae_udp / iae_sim - 1.0).abs() < 0.25,
        "IAE over UDP {iae_udp} vs simulator {iae_sim}"
    );
    // The same summary keys as the simulator, plus the UDP sections.
    for k in t.as_object().unwrap().keys() {
        assert!(s.get(k).is_some(), "summary.json lacks `{k}`");
    }
    let nodes = &s["nodes"];
    for n in ["plant", "controller", "relay_sc", "relay_ca"] {
        assert!(
            nodes[n]["received"].as_u64().unwrap() > 0,
            "{n}: {}",
            nodes[n]
        );
    }
    for k in ["sent", "received", "late", "stale", "duplicate"] {
        assert!(
            nodes["plant"][k].is_u64() && nodes["controller"][k].is_u64(),
            "{k}"
        );
    }
    // One measurement per sample; nothing hostile here, so nothing rejected.
    let p = &nodes["plant"];
    assert_eq!(
        p["sent"].as_u64().unwrap() - p["sync_answered"].as_u64().unwrap(),
        600
    );
    let rejected: u64 = nodes["plant"]
        .as_object()
        .unwrap()
        .iter()
        .filter(|(k, _)| k.starts_with("rejected_"))
        .map(|(_, v)| v.as_u64().unwrap())
        .sum();
    assert_eq!(rejected, 0);
    // Clock: same host, so the true offset is 0; the estimate is within half the RTT.
    let c = &s["clock"][0];
    let (off, rtt) = (
        c["offset_ns"].as_i64().unwrap(),
        c["rtt_ns"].as_i64().unwrap(),
    );
    assert!(
        rtt > 0 && off.abs() <= rtt / 2 + 50_000,
        "offset {off} rtt {rtt}"
    );
    // nodes.json lists four loopback addresses.
    let nj = json(&udp.join("nodes.json"));
    for n in ["plant", "controller", "relay_sc", "relay_ca"] {
        let a: std::net::SocketAddr = nj[n]["addr"].as_str().unwrap().parse().unwrap();
        assert!(a.ip().is_loopback() && a.port() != 0);
    }
    // trace.csv has the simulator's header.
    let h_udp = std::fs::read_to_string(udp.join("trace.csv")).unwrap();
    let h_sim = std::fs::read_to_string(sim.join("trace.csv")).unwrap();
    assert_eq!(h_udp.lines().next(), h_sim.lines().next());
    assert_eq!(h_udp.lines().count(), 601);
    // Tick 0 is fixed only once every process is up (nodes/epoch), so the controller's
    // clock sync is done before it: the first samples have controller rows, not
    // `offline` ones (before, a slow start-up could leave the first 30 samples offline).
    let epoch: i64 = std::fs::read_to_string(udp.join("nodes").join("epoch"))
        .unwrap()
        .trim()
        .parse()
        .unwrap();
    assert_eq!(nj["epoch_unix_ns"].as_i64(), Some(epoch));
    let rows = trace(&udp.join("trace.csv"));
    let first_offline = rows.iter().position(|r| r["branch"] == "offline");
    assert!(
        first_offline.is_none_or(|k| k >= 10),
        "sample {first_offline:?} offline at the start"
    );
    // The key file was generated with mode 0600.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(udp.join("key"))
            .unwrap()
            .permissions()
            .mode();
        assert_eq!(mode & 0o077, 0);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_key_file_is_a_clear_error() {
    let dir = tmp("badkey");
    let key = dir.join("key");
    std::fs::write(&key, b"too short").unwrap();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o600)).unwrap();
    }
    let o = std::process::Command::new(BIN)
        .args([
            "node",
            "controller",
            "--design",
            "x.json",
            "--listen",
            "127.0.0.1:0",
        ])
        .args(["--plant", "127.0.0.1:9", "--key"])
        .arg(&key)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("expected exactly 32 raw bytes"), "{err}");
    // Neither flag: refused by the argument parser.
    let o = std::process::Command::new(BIN)
        .args([
            "node",
            "controller",
            "--design",
            "x.json",
            "--listen",
            "127.0.0.1:0",
        ])
        .args(["--plant", "127.0.0.1:9"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--key"));
    let _ = std::fs::remove_dir_all(&dir);
}
