//! The controller process is killed (SIGKILL) mid-run and restarted: the plant keeps an
//! admissible input (hold, then the zero fallback after the hold limit), resumes closed
//! loop when the controller is back, the run completes and the outage is counted.
#[path = "udp_common.rs"]
mod common;
use common::*;

#[test]
fn controller_killed_and_restarted() {
    let dir = tmp("restart");
    let design = small_design(&dir);
    let scen = fixture("small-scenario.toml");
    let out = dir.join("udp");
    let s = run(
        &design,
        &scen,
        &out,
        &[
            "--speed",
            "5",
            "--kill-controller",
            "1.5:3.0",
            "--compensation",
            "none",
        ],
    );
    assert_eq!(s["steps"], 600);
    assert_eq!(s["input_violations"], 0);
    assert_eq!(s["udp"]["controller_restarts"], 1);
    assert_eq!(s["udp"]["plant_completed"], true);
    let offline = s["udp"]["controller_offline_steps"].as_u64().unwrap();
    // 1.5 s = 150 samples down, plus the restart and the new clock sync.
    assert!((140..=300).contains(&offline), "offline {offline}");
    assert_eq!(
        s["controller_branches"]["offline"].as_u64().unwrap(),
        offline
    );
    let rows = trace(&out.join("trace.csv"));
    let branch_of = |lo: f64, hi: f64| -> Vec<String> {
        rows.iter()
            .filter(|r| (lo..hi).contains(&r["t"].parse::<f64>().unwrap()))
            .map(|r| r["branch"].clone())
            .collect()
    };
    // While down: no controller rows at all.
    assert!(branch_of(1.6, 2.9).iter().all(|b| b == "offline"));
    // Plant side: held, then the documented zero fallback after `hold_limit` = MATI.
    let plant = json(&out.join("nodes/counters-plant.json"));
    let fb = plant["fallback_ticks"].as_u64().unwrap();
    assert!(fb >= 100, "fallback ticks {fb}");
    assert!(s["actuator_branches"]["fallback.zero"].as_u64().unwrap() == fb);
    for r in rows
        .iter()
        .filter(|r| (1.7..2.9).contains(&r["t"].parse::<f64>().unwrap()))
    {
        assert_eq!(
            r["u0"].parse::<f64>().unwrap(),
            0.0,
            "zero fallback at t = {}",
            r["t"]
        );
    }
    // Back in closed loop: the restarted controller computes commands again.
    let back = branch_of(3.5, 6.0);
    assert!(back.iter().filter(|b| b.starts_with("1.1")).count() > 100);
    // Both lifetimes' counters: the killed one left its last periodic snapshot.
    assert!(s["nodes"]["controller"]["sent"].as_u64().unwrap() > 250);
    assert_eq!(
        s["clock"].as_array().unwrap().len(),
        2,
        "two controller lifetimes"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
