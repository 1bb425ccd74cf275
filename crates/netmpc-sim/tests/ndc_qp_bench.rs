//! Timing of the MPC-NDC QP solvers on the same QPs (ignored; run on purpose):
//!
//! ```text
//! OPENBLAS_NUM_THREADS=1 cargo test -p netmpc-sim --release --test ndc_qp_bench \
//!     -- --ignored --nocapture
//! ```
//!
//! The QPs: `g = F x(t)` at the 12,000 true states `x(t)` of the MPC-NDC closed loop of
//! `examples/robot/paper.toml`, seed 1 (robot design fixture), run by
//! [`netmpc_sim::ndc::compare::run_pair`]. Each solver solves them in order, warm-started
//! as the controller does (its own previous solution shifted by one sample, zero-padded).
//! One `BoxQp::solve` is timed with `Instant`. Environment: `NETMPC_QP_BENCH_REPS`
//! (default 3) repetitions, `NETMPC_QP_BENCH_SOLVER` (`active-set`, `fista`, `clarabel`)
//! to run one solver only (for `valgrind --tool=callgrind`).
use netmpc_design::artifact::DesignArtifact;
use netmpc_sim::ncs_roles::NcsOptions;
use netmpc_sim::ndc::compare::run_pair;
use netmpc_sim::ndc::{BoxQp, NdcDesign, NdcSettings, QpMethod, QpSettings, QpStatus};
use netmpc_sim::scenario::load_scenario;
use std::path::Path;
use std::time::Instant;

struct Run {
    ns: Vec<u64>,
    iters: Vec<u32>,
    not_solved: usize,
    cost: Vec<f64>,
}

fn run_solver(d: &NdcDesign, method: QpMethod, states: &[Vec<f64>]) -> Run {
    let settings = match method {
        QpMethod::Clarabel => QpSettings {
            method,
            tol: 1e-10,
            max_iter: 200,
        },
        _ => QpSettings::for_method(method),
    };
    let mut qp = BoxQp::new(&d.qp.h, &d.qp.ubar, settings).unwrap();
    let (dim, m) = (d.qp.dim(), d.m());
    let (mut g, mut u, mut prev) = (vec![0.0; dim], vec![0.0; dim], vec![0.0; dim]);
    let mut r = Run {
        ns: Vec::with_capacity(states.len()),
        iters: Vec::with_capacity(states.len()),
        not_solved: 0,
        cost: Vec::with_capacity(states.len()),
    };
    for x in states {
        d.qp.linear_term(x, &mut g);
        u[..dim - m].copy_from_slice(&prev[m..]);
        u[dim - m..].iter_mut().for_each(|v| *v = 0.0);
        let t0 = Instant::now();
        let o = qp.solve(&g, &mut u);
        r.ns.push(t0.elapsed().as_nanos() as u64);
        r.iters.push(o.iterations);
        if o.status != QpStatus::Solved {
            r.not_solved += 1;
        }
        r.cost.push(d.qp.cost(x, &u));
        prev.copy_from_slice(&u);
    }
    r
}

fn pct(sorted: &[u64], p: f64) -> u64 {
    let i = ((sorted.len() as f64 - 1.0) * p).round() as usize;
    sorted[i]
}

#[test]
#[ignore = "benchmark: run with --ignored --nocapture"]
fn ndc_qp_solvers_on_the_paper_trace() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let a =
        DesignArtifact::load(&root.join("crates/netmpc-design/tests/fixtures/designs/robot.json"))
            .expect("design fixture");
    let sc = load_scenario(&root.join("examples/robot/paper.toml")).expect("paper scenario");
    let settings = NdcSettings::default();
    let pair = run_pair(&a, &sc, 1, &settings, NcsOptions::default()).expect("run");
    let states = pair.ndc.trace.x.clone();
    let d = NdcDesign::from_vertices(&a.model.vertices, &a.model.input, settings).unwrap();
    let reps: usize = std::env::var("NETMPC_QP_BENCH_REPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(3);
    let only = std::env::var("NETMPC_QP_BENCH_SOLVER").ok();
    println!(
        "{} QPs (66 variables) from the paper-scenario trace, seed 1; {reps} repetitions",
        states.len()
    );
    let mut reference: Option<Vec<f64>> = None;
    for method in [QpMethod::Clarabel, QpMethod::ActiveSet, QpMethod::Fista] {
        if only.as_deref().is_some_and(|o| o != method.name()) {
            continue;
        }
        for rep in 0..reps {
            let r = run_solver(&d, method, &states);
            let mut ns = r.ns.clone();
            ns.sort_unstable();
            let mean_ns = ns.iter().sum::<u64>() as f64 / ns.len() as f64;
            let mean_it = r.iters.iter().map(|&v| v as f64).sum::<f64>() / r.iters.len() as f64;
            let max_it = r.iters.iter().max().copied().unwrap_or(0);
            // Objective gap to Clarabel: relative on the QPs with `J_clarabel >= 1e-8`
            // (worst, best), absolute on all.
            let gap = reference.as_ref().map(|c| {
                let (mut worst, mut best, mut abs) = (f64::NEG_INFINITY, f64::INFINITY, 0.0f64);
                for (j, jc) in r.cost.iter().zip(c) {
                    abs = abs.max((j - jc).abs());
                    if *jc >= 1e-8 {
                        worst = worst.max((j - jc) / jc);
                        best = best.min((j - jc) / jc);
                    }
                }
                format!("relative in [{best:.1e}, {worst:.1e}], max |J - J_clarabel| {abs:.1e}")
            });
            println!(
                "{:<10} rep {rep}: p50 {:.2} us, p99 {:.2} us, max {:.1} us, mean {:.2} us; \
                 iterations mean {mean_it:.3}, max {max_it}; not solved {}; \
                 objective gap {}",
                method.name(),
                pct(&ns, 0.5) as f64 / 1e3,
                pct(&ns, 0.99) as f64 / 1e3,
                ns[ns.len() - 1] as f64 / 1e3,
                mean_ns / 1e3,
                r.not_solved,
                gap.unwrap_or_else(|| "-".into()),
            );
            if method == QpMethod::Clarabel && reference.is_none() {
                reference = Some(r.cost.clone());
            }
            if method == QpMethod::Clarabel {
                break;
            }
        }
    }
}
