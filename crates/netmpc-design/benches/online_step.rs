//! `online_step`: the online controller step on the robot design fixture
//! (`tests/fixtures/designs/robot.json`; the synthetic test design if it is absent).
//!
//! Criterion measures the mean/median of `Controller::step` cycling over 2,000 drawn
//! states (f64 and f32) and of Clarabel on the same SOCPs. Because the issue asks for p50,
//! p99 and max of single steps, a custom loop (`netmpc_design::to_core::timing::run`, the
//! same code as `netmpc bench-online`) also times every step individually and prints them.
//!
//! Run: `cargo bench -p netmpc-design --bench online_step`.
use criterion::{criterion_group, criterion_main, Criterion};
use netmpc_core::codec::Measurement;
use netmpc_core::controller::{Controller, ControllerSettings};
use netmpc_core::design::RobotDesign;
use netmpc_design::artifact::{DesignArtifact, FamilyId};
use netmpc_design::to_core::sampling::draw_instances;
use netmpc_design::to_core::socp_reference::ReferenceSocp;
use netmpc_design::to_core::{load_robot, timing};
use std::hint::black_box;
use std::path::PathBuf;

#[path = "../tests/support/synthetic_design.rs"]
mod synthetic_design;

fn design() -> (DesignArtifact, &'static str) {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/designs/robot.json");
    match DesignArtifact::load(&p) {
        Ok(a) => (a, "robot fixture"),
        Err(_) => (
            synthetic_design::synthetic_artifact(7, false),
            "synthetic (robot fixture absent)",
        ),
    }
}

fn online_step(c: &mut Criterion) {
    let (a, which) = design();
    // per-step percentiles (custom loop)
    let rep = timing::run(&a, 20_000, 2_000, 1).expect("design loads");
    println!(
        "online_step [{which}] per-step: f64 p50 {} ns p99 {} ns max {} ns | f32 p50 {} ns p99 {} ns max {} ns | \
         Clarabel p50 {} ns p99 {} ns (ratio p50 {:.1}x, p99 {:.1}x) | max J gap {:.2e} | mean iters {:.1}",
        rep.p50_ns,
        rep.p99_ns,
        rep.max_ns,
        rep.f32.p50_ns,
        rep.f32.p99_ns,
        rep.f32.max_ns,
        rep.clarabel_p50_ns,
        rep.clarabel_p99_ns,
        rep.clarabel_ratio_p50,
        rep.clarabel_ratio_p99,
        rep.max_objective_gap,
        rep.mean_newton_iterations
    );
    println!("{}", serde_json::to_string(&rep).unwrap());

    let (d64, d32) = load_robot(&a).expect("fits the robot capacity");
    let inst = draw_instances(&a, 2000, 0.1, 2);
    let xs64: Vec<Vec<f64>> = inst.iter().map(|i| i.x.clone()).collect();
    let xs32: Vec<Vec<f32>> = xs64
        .iter()
        .map(|x| x.iter().map(|v| *v as f32).collect())
        .collect();
    let mut g = c.benchmark_group("online_step");
    {
        let d: &RobotDesign<f64> = &d64;
        let mut ctl = Controller::<f64, 5, 2, 16>::new(d, ControllerSettings::default()).unwrap();
        let mut q = 0usize;
        g.bench_function("controller_step_f64", |b| {
            b.iter(|| {
                q += 1;
                let x = &xs64[q % xs64.len()];
                let m = Measurement::new(q as u32, x).unwrap();
                black_box(ctl.step(d, q as u32, Some(m)))
            })
        });
    }
    {
        let d: &RobotDesign<f32> = &d32;
        let mut ctl = Controller::<f32, 5, 2, 16>::new(d, ControllerSettings::default()).unwrap();
        let mut q = 0usize;
        g.bench_function("controller_step_f32", |b| {
            b.iter(|| {
                q += 1;
                let x = &xs32[q % xs32.len()];
                let m = Measurement::new(q as u32, x).unwrap();
                black_box(ctl.step(d, q as u32, Some(m)))
            })
        });
    }
    {
        // Clarabel on one target set (the largest IOD set's predecessor), update_b + solve
        let fam = FamilyId::Iod;
        let k = a.iod.len().saturating_sub(2);
        let xs: Vec<&Vec<f64>> = inst
            .iter()
            .filter(|i| i.family == fam && i.set == k + 1)
            .map(|i| &i.x)
            .collect();
        if let Some(x0) = xs.first() {
            let mut r = ReferenceSocp::new(&a, fam, k, Some(1.0), x0).unwrap();
            let mut q = 0usize;
            g.bench_function("clarabel_same_socp", |b| {
                b.iter(|| {
                    q += 1;
                    black_box(r.solve_at(xs[q % xs.len()]))
                })
            });
        }
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(3));
    targets = online_step
}
criterion_main!(benches);
