//! Why the controller step is slower over UDP than in the simulator (issue 10, item 5),
//! and what the controller node's rehearsal recovers. The NCS-MPC controller role is
//! stepped on sensor datagrams of states drawn from the design's sets, and the step
//! (`ControllerRole::step`, timed around the call as the UDP node times it) is measured
//! in five schedules:
//!
//! - `hot`: back to back, as in the simulator;
//! - `sleep`: after a 10 ms sleep, as the real-time node waits for each deadline;
//! - `spin-100us`, `spin`: after a 100 us or 10 ms busy wait (the core never idles: this
//!   rules out idle states and clock ramp-up as the cause; the cost grows with the length
//!   of the wait even so, i.e. the caches are evicted from outside the process);
//! - `rehearse`: after a sleep and `ControllerRole::rehearse` `REHEARSE_US` (default
//!   100) before the step, as the UDP controller node does with `--rehearse-us 100`.
//!
//! ```text
//! OPENBLAS_NUM_THREADS=1 cargo bench -p netmpc-sim --bench step_after_sleep
//! ```
//!
//! Design: `NETMPC_BENCH_DESIGN` or the robot fixture. Prints p50, p99 and max per
//! schedule (1,000 timed steps each after 100 untimed ones).
use netmpc_design::artifact::DesignArtifact;
use netmpc_sim::ncs_roles::{ncs_scheme, NcsOptions};
use netmpc_sim::run::boundary_point;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The rehearsal lead: `REHEARSE_US` (default 100, the node's default).
fn lead_us() -> u64 {
    std::env::var("REHEARSE_US")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(100)
}

fn wait(schedule: &str, rehearse: &mut dyn FnMut()) {
    match schedule {
        "sleep" => std::thread::sleep(Duration::from_millis(10)),
        "spin" => {
            let t0 = Instant::now();
            while t0.elapsed() < Duration::from_millis(10) {
                std::hint::spin_loop();
            }
        }
        "rehearse" => {
            std::thread::sleep(Duration::from_micros(10_000 - lead_us()));
            rehearse();
            std::thread::sleep(Duration::from_micros(lead_us()));
        }
        "spin-100us" => {
            let t0 = Instant::now();
            while t0.elapsed() < Duration::from_micros(100) {
                std::hint::spin_loop();
            }
        }
        _ => {}
    }
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let design = std::env::var_os("NETMPC_BENCH_DESIGN")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("crates/netmpc-design/tests/fixtures/designs/robot.json"));
    let a = match DesignArtifact::load(&design) {
        Ok(a) => a,
        Err(e) => {
            eprintln!("step_after_sleep: skipped: {e}");
            return;
        }
    };
    for schedule in ["hot", "spin-100us", "sleep", "spin", "rehearse"] {
        let mut s = ncs_scheme(&a, NcsOptions::default()).expect("scheme");
        let mut rng = StdRng::seed_from_u64(1);
        let (mut meas, mut out, mut ns) = (Vec::new(), Vec::new(), Vec::new());
        let mut socp = 0;
        for t in 0..1_100u64 {
            let fam = if rng.random::<bool>() { &a.dd } else { &a.iod };
            let p = &fam.sets[rng.random_range(0..fam.sets.len())];
            let x = boundary_point(p, rng.random_range(0.1..1.0), &mut rng);
            s.sensor.measure(t, &x, &mut meas);
            let arrived = [meas.clone()];
            let ctl = &mut s.controller;
            wait(schedule, &mut || ctl.rehearse(t));
            let t0 = Instant::now();
            let rep = std::hint::black_box(ctl.step(t, &arrived, &mut out));
            let dt = t0.elapsed().as_nanos() as u64;
            if t >= 100 {
                ns.push(dt);
                socp += rep.index.is_some_and(|i| i > 0) as u32;
            }
        }
        ns.sort_unstable();
        let at = |q: f64| ns[((ns.len() - 1) as f64 * q).round() as usize];
        println!(
            "step_after_sleep {schedule:>8}: p50 {:>6} ns  p99 {:>6} ns  max {:>8} ns  ({socp} of {} steps from a set T_i, i > 0)",
            at(0.5),
            at(0.99),
            ns[ns.len() - 1],
            ns.len()
        );
    }
}
