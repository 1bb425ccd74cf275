//! A relay outage longer than the MATI: the controller's data-loss branch runs and is
//! counted, the loop recovers, constraints hold.
#[path = "udp_common.rs"]
mod common;
use common::*;

#[test]
fn outage_longer_than_mati_runs_data_loss_branch() {
    let dir = tmp("outage");
    let design = small_design(&dir);
    let scen = fixture("small-scenario.toml");
    let out = dir.join("udp");
    // 0.5 s = 50 samples of outage on sensor -> controller; the MATI is 8 samples.
    let s = run(
        &design,
        &scen,
        &out,
        // The paper's scheme as printed: its loss branches 1.2.x are what is tested here
        // (the predictive scheme's loss branch is covered by udp_end_to_end).
        &[
            "--speed",
            "5",
            "--outage-sc",
            "2.0:2.5",
            "--compensation",
            "none",
        ],
    );
    assert_eq!(s["steps"], 600);
    assert_eq!(s["input_violations"], 0);
    let dropped = s["nodes"]["relay_sc"]["outage"].as_u64().unwrap();
    assert!((48..=52).contains(&dropped), "relay dropped {dropped}");
    // Every sample from MATI - tau_c_max = 7 samples into the outage until its end is a
    // data loss, and the controller ran a 1.2.x branch there.
    // A sample the real-time controller missed (it fell a tick behind on a loaded machine)
    // has no controller record and shows as `offline` in the merged trace: such samples are
    // counted, bounded, and not asserted on; every sample the controller did run must be a
    // 1.2.x branch.
    let rows = trace(&out.join("trace.csv"));
    let (mut in_window, mut offline) = (0, 0);
    for r in &rows {
        let t: f64 = r["t"].parse().unwrap();
        if (2.0 + 0.09..2.495).contains(&t) {
            in_window += 1;
            assert_eq!(r["data_loss"], "1", "t = {t}");
            if r["branch"] == "offline" {
                offline += 1;
                continue;
            }
            assert!(r["branch"].starts_with("1.2"), "t = {t}: {}", r["branch"]);
        }
    }
    assert!(in_window >= 40);
    assert!(
        offline <= 5,
        "{offline} of {in_window} outage samples missed by the controller"
    );
    let dl = s["data_loss_steps"].as_u64().unwrap();
    assert!(dl >= 40, "data-loss steps {dl}");
    // The relay dropped them, so the controller saw no late measurement from the gap;
    // its data-loss detection is by age alone (paper 1.2: no packet arrived).
    assert!(
        s["controller_branches"]["1.2.1.1"].as_u64().unwrap_or(0)
            + s["controller_branches"]["1.2.2"].as_u64().unwrap_or(0)
            >= 35
    );
    // The loop recovers: fresh measurements again after the outage.
    let after = rows
        .iter()
        .filter(|r| r["t"].parse::<f64>().unwrap() > 3.0)
        .filter(|r| r["data_loss"] == "0")
        .count();
    assert!(after > 200, "only {after} normal samples after the outage");
    let _ = std::fs::remove_dir_all(&dir);
}
