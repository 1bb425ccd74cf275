//! Simulated steps per second of the robot example (paper scenario, NCS-MPC roles, RK4
//! with 10 substeps, both channels), as a plain timed benchmark:
//!
//! ```text
//! OPENBLAS_NUM_THREADS=1 cargo bench -p netmpc-sim --bench sim_speed
//! ```
//!
//! Design: `NETMPC_BENCH_DESIGN` or the robot fixture
//! `crates/netmpc-design/tests/fixtures/designs/robot.json`; scenario
//! `examples/robot/paper.toml`. Prints the best and median of 5 full runs.
use netmpc_design::artifact::DesignArtifact;
use netmpc_sim::ncs_roles::NcsOptions;
use netmpc_sim::run::run_ncs;
use netmpc_sim::scenario::{load_scenario, Precision};
use std::path::{Path, PathBuf};
use std::time::Instant;

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let design = std::env::var_os("NETMPC_BENCH_DESIGN")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("crates/netmpc-design/tests/fixtures/designs/robot.json"));
    let a = match DesignArtifact::load(&design) {
        Ok(a) => a,
        Err(e) => {
            eprintln!("sim_speed: skipped: {e}");
            return;
        }
    };
    let sc = load_scenario(&root.join("examples/robot/paper.toml")).expect("paper scenario");
    for (name, precision) in [("f64", Precision::F64), ("f32", Precision::F32)] {
        let opts = NcsOptions {
            precision,
            ..Default::default()
        };
        let mut rates = Vec::new();
        let mut steps = 0;
        for rep in 0..5 {
            let t0 = Instant::now();
            let out = run_ncs(&a, &sc, 1 + rep, opts, None).expect("run");
            let dt = t0.elapsed().as_secs_f64();
            steps = out.summary.steps;
            rates.push(steps as f64 / dt);
        }
        rates.sort_by(|x, y| x.partial_cmp(y).expect("finite"));
        println!(
            "sim_speed robot paper.toml core={name}: {steps} steps/run, best {:.0} steps/s, median {:.0} steps/s ({:.1}x real time at T_c = {} s)",
            rates[4],
            rates[2],
            rates[2] * a.model.sampling_time,
            a.model.sampling_time
        );
    }
}
