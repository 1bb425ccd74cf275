//! The countdown controller on LK window sequences in closed loop (docs/online.md,
//! "Window countdown controller"; docs/theory.md §12, "LK window sequences"), checked on
//! the **true** plant states: every certified command's claim `V_iota(z(slot)) <= 1`
//! is evaluated by the engine on the true window when its condition held (every slot
//! since the anchor applied its scheduled command), and a failure counts as an escape.
//!
//! - double integrator and Kothare antenna, designed here with `lk_delay = 2`,
//!   `lk_steps = 10`; campaigns with sensor and actuator delays inside the certified
//!   margin (total age at application <= 2), adversarial vertex choice aimed at the
//!   scheduled window set: 0 escapes, 0 input violations, most commands certified;
//! - the same with 10 % packet loss: the chain breaks, re-anchors, and still no checked
//!   claim fails;
//! - the robot (the shipped fixture `tests/fixtures/robot_lk.json`, `lk_delay = 1`) on
//!   its nonlinear kinematics with sensor delays of 0-1 samples;
//! - a negative control: the same closed loop with every `M_i` scaled down (the sets
//!   enlarged past what was certified) does produce escapes, so the check can fail.
use netmpc_core::predict::Compensation;
use netmpc_design::artifact::DesignArtifact;
use netmpc_design::model::WindowOptions;
use netmpc_design::model_file::load_model;
use netmpc_design::synth::{design, DesignSettings};
use netmpc_sim::ncs_roles::{DeliveryOption, NcsOptions};
use netmpc_sim::output::Summary;
use netmpc_sim::run::run_ncs;
use netmpc_sim::scenario::{parse_scenario, Scenario};
use std::path::Path;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn lk_design(model: &str, h: u32) -> DesignArtifact {
    let mut m = load_model(&root().join("../..").join(model)).unwrap();
    m.options.window = Some(WindowOptions {
        delay: Some(h),
        steps: 10,
    });
    let a = design(&m, &DesignSettings::default(), &|_| {})
        .expect("design")
        .artifact;
    let margin = a
        .claims
        .iter()
        .find(|c| c.name == "dd.window.margin")
        .expect("margin claim");
    assert_eq!(margin.margin, h as f64, "{}", margin.detail);
    a
}

fn scenario(text: &str) -> Scenario {
    parse_scenario(text, "window.toml", root()).unwrap()
}

fn polytopic(loss: f64) -> Scenario {
    let loss = if loss > 0.0 {
        format!("loss = {{ kind = \"bernoulli\", p = {loss} }}\n")
    } else {
        String::new()
    };
    scenario(&format!(
        "duration = 8.0\nseed = 1\n[plant]\nkind = \"polytopic\"\nalpha = \"adversarial\"\n\
         initial_state = {{ boundary = \"window\", scale = 0.95 }}\n\
         [channel.sc]\ndelay = {{ dist = \"uniform\", min = 0, max = 1 }}\n{loss}\
         [channel.ca]\ndelay = {{ dist = \"uniform\", min = 0, max = 1 }}\n{loss}"
    ))
}

/// Playback at d = 1: every command arrives by its slot (C->A delay <= 1), and the age at
/// application is at most 1 (S->C) + 1 (d) = 2.
fn window_opts(d: u32) -> NcsOptions {
    NcsOptions {
        compensation: Compensation::Window,
        delivery: DeliveryOption::Playback(Some(d)),
        ..NcsOptions::default()
    }
}

struct Tally {
    runs: usize,
    steps: u64,
    escapes: u64,
    violations: u64,
    checks: u64,
    uncertified: u64,
    breaks: u64,
    /// Measured windows of a confirmed schedule outside their set (the controller's own
    /// online check of the claim).
    monitor: u64,
    max_ratio: f64,
}

fn campaign(a: &DesignArtifact, sc: &Scenario, runs: u64, d: u32) -> Tally {
    let mut t = Tally {
        runs: runs as usize,
        steps: 0,
        escapes: 0,
        violations: 0,
        checks: 0,
        uncertified: 0,
        breaks: 0,
        monitor: 0,
        max_ratio: 0.0,
    };
    for seed in 0..runs {
        let s: Summary = run_ncs(a, sc, 100 + seed, window_opts(d), None)
            .unwrap()
            .summary;
        assert_eq!(s.scheme, "ncs-mpc-window");
        t.steps += s.steps;
        t.escapes += s.escapes;
        t.violations += s.input_violations;
        t.checks += s
            .window_claim_checks
            .expect("window mode counts its checks");
        t.uncertified += s.uncertified_steps;
        t.max_ratio = t.max_ratio.max(s.max_input_ratio);
        t.breaks += s
            .rejected
            .iter()
            .filter(|(k, _)| k.starts_with("controller.window_break:"))
            .map(|(_, v)| v)
            .sum::<u64>();
        t.monitor += s
            .rejected
            .get("controller.window_break:monitor_violation")
            .copied()
            .unwrap_or(0);
    }
    eprintln!(
        "{} runs, {} steps: escapes {}, input violations {}, claims checked {}, uncertified {}, breaks {}, monitor violations {}, max |u|/ubar {:.3}",
        t.runs, t.steps, t.escapes, t.violations, t.checks, t.uncertified, t.breaks, t.monitor, t.max_ratio
    );
    t
}

fn assert_certified_loop(t: &Tally, min_checked: f64) {
    assert_eq!(t.escapes, 0, "a certified claim failed on the true window");
    assert_eq!(
        t.monitor, 0,
        "a confirmed schedule's measured window left its set"
    );
    assert_eq!(t.violations, 0);
    assert!(t.max_ratio <= 1.0 + 1e-9);
    assert!(
        t.checks as f64 >= min_checked * t.steps as f64,
        "only {} of {} steps had a checked claim",
        t.checks,
        t.steps
    );
}

#[test]
fn double_integrator_and_antenna_inside_the_margin_never_escape() {
    for model in [
        "examples/textbook/double_integrator_lk.toml",
        "examples/textbook/kothare_antenna.toml",
    ] {
        let a = lk_design(model, 2);
        let t = campaign(&a, &polytopic(0.0), 30, 1);
        assert_certified_loop(&t, 0.9);
        let t = campaign(&a, &polytopic(0.1), 30, 1);
        assert_certified_loop(&t, 0.4);
        assert!(t.breaks > 0, "losses must break the chain");
    }
}

#[test]
fn robot_inside_the_margin_never_escapes() {
    let a = DesignArtifact::load(&root().join("tests/fixtures/robot_lk.json")).expect("fixture");
    let sc = scenario(
        "duration = 20.0\nseed = 1\nsampling_time = 0.01\n[plant]\nkind = \"robot\"\n\
         initial_state = [0.165, 0.099, 0.0, 0.34557519189487723, 0.0]\nsubsteps = 10\n\
         [plant.reference]\nkind = \"sine\"\namplitude = 0.3\nperiod = 60.0\n\
         [channel.sc]\ndelay = { dist = \"uniform\", min = 0, max = 1 }\n",
    );
    let t = campaign(&a, &sc, 3, 0);
    assert_certified_loop(&t, 0.99);
}

#[test]
fn sets_enlarged_past_the_certificate_do_escape() {
    let mut a = lk_design("examples/textbook/double_integrator_lk.toml", 2);
    // Scale every M_i by 1/25 (every set 5 times wider) and start on the new boundary:
    // the claims are no longer true, and the engine's check must see it.
    for m in &mut a.dd.window.as_mut().unwrap().sets {
        *m *= 0.04;
    }
    let t = campaign(&a, &polytopic(0.0), 10, 1);
    assert!(
        t.escapes > 0,
        "the engine's claim check never fails: it checks nothing"
    );
    assert!(
        t.monitor > 0,
        "the controller's monitor never fails: it checks nothing"
    );
}
