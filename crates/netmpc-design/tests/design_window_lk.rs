//! `[design] sequence = "lk"` end to end (docs/theory.md §12, "LK window sequences") on
//! `examples/textbook/double_integrator_lk.toml`: `design` stores the window sequence,
//! the solver-free certificate proves every step and the certified window delay margin
//! `h = tau_max = 4` (the delay-free sequences certify 0), a sampled closed loop of the
//! countdown is the independent evidence, and tampering with a stored `M_i` / `K_i` is
//! caught by the certificate (and a hand-edited file by the content hash).
use netmpc_design::artifact::DesignArtifact;
use netmpc_design::certify::certify;
use netmpc_design::certify::window::window_map;
use netmpc_design::load::{check_hash, load_verified, HashCheck, LoadPolicy};
use netmpc_design::matrix::Mat;
use netmpc_design::model::InputSet;
use netmpc_design::model_file::load_model;
use netmpc_design::synth::{design, DesignSettings};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::path::Path;
#[path = "support/tamper.rs"]
mod tamper;
use tamper::{assert_fails, settings};

fn quad(m: &Mat, z: &Mat) -> f64 {
    (z.transpose() * m * z)[(0, 0)]
}

/// From random windows on the boundary of `{V_N <= 1}`, a random vertex and delay
/// `tau <= h` each step, the countdown `iota -> iota - 1` with the gain `K_iota` on
/// `x(t - tau)`: every window lands in `{V_(iota-1) <= 1}`, every input in U; then the
/// terminal `{V_0 <= 1}` is invariant. Returns (escapes, input violations, max |u|/r).
fn countdown_closed_loop(a: &DesignArtifact, runs: usize) -> (usize, usize, f64) {
    let w = a.dd.window.as_ref().unwrap();
    let (n, h) = (a.model.vertices[0].phi.nrows(), w.h as usize);
    let nn = n * (h + 1);
    let r = match &a.model.input {
        InputSet::Ball { u_radius } => *u_radius,
        InputSet::Box { .. } => unreachable!("the example has a ball"),
    };
    let nset = w.sets.len() - 1;
    let l = w.sets[nset].clone().cholesky().unwrap().l();
    let lt_inv = l.transpose().try_inverse().unwrap();
    let mut rng = StdRng::seed_from_u64(16);
    let (mut esc, mut viol, mut umax) = (0, 0, 0.0f64);
    for _ in 0..runs {
        let v = Mat::from_fn(nn, 1, |_, _| rng.random::<f64>() - 0.5);
        let mut z = &lt_inv * &v / v.norm();
        let mut iota = nset;
        for _ in 0..(nset + 40) {
            let j = rng.random_range(0..a.model.vertices.len());
            let tau = rng.random_range(0..=h);
            let k = &w.gains[iota];
            let u = k * z.rows(tau * n, n);
            umax = umax.max(u.norm() / r);
            if u.norm() > r * (1.0 + 1e-9) {
                viol += 1;
            }
            let vx = &a.model.vertices[j];
            z = window_map(&vx.phi, &vx.g, k, h, tau) * &z;
            iota = iota.saturating_sub(1);
            if quad(&w.sets[iota], &z) > 1.0 + 1e-9 {
                esc += 1;
            }
        }
    }
    (esc, viol, umax)
}

#[test]
fn lk_design_is_certified_at_tau_max_and_tampering_is_caught() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let model =
        load_model(&root.join("../../examples/textbook/double_integrator_lk.toml")).unwrap();
    let opt = model
        .options
        .window
        .clone()
        .expect("sequence = \"lk\" is read");
    assert_eq!((opt.delay, opt.steps), (None, 5));
    let out = design(&model, &DesignSettings::default(), &|_| {}).expect("design");
    let a = out.artifact;
    let w = a.dd.window.as_ref().expect("window sequence stored");
    assert!(a.iod.window.is_none());
    assert_eq!(w.h, a.tau_max, "lk_delay defaults to tau_max");
    assert!(w.sets.len() >= 2, "no LK step built: {:?}", w.stopped);
    assert_eq!(w.gains[0], a.dd.gain);
    eprintln!(
        "window: h = {}, {} steps of {} ({:?}), {:.1} s",
        w.h,
        w.sets.len() - 1,
        w.requested_steps,
        w.stopped,
        w.seconds
    );
    // Every window claim certified; the margin is the full h; the stored claims are
    // what a fresh re-check finds.
    let rep = certify(&a, &settings());
    let win: Vec<_> = rep
        .checks
        .iter()
        .filter(|c| c.name.starts_with("dd.window."))
        .collect();
    assert_eq!(win.len(), 3 * w.sets.len() + 1);
    for c in &win {
        assert!(c.holds(), "{} fails: {}", c.name, c.detail);
    }
    let m = rep.get("dd.window.margin").unwrap();
    assert_eq!(m.margin, w.h as f64, "{}", m.detail);
    assert!(
        a.dd.certified_delay_margin < w.h,
        "the delay-free DD margin"
    );
    assert!(
        certify(&a, &netmpc_design::certify::CertifySettings::default())
            .compare_with_stored(&a.claims)
            .is_empty()
    );
    // Independent evidence: the sampled countdown.
    let (esc, viol, umax) = countdown_closed_loop(&a, 200);
    eprintln!(
        "countdown closed loop: {esc} escapes, {viol} input violations, max |u|/r = {umax:.3}"
    );
    assert_eq!((esc, viol), (0, 0));
    // Save, load verified; a hand edit of M_1 is refused by the hash.
    let dir = std::env::temp_dir().join(format!("l16-lk-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("d.json");
    a.save(&p).unwrap();
    load_verified(&p, LoadPolicy::Verified).expect("the lk design loads verified");
    let text = std::fs::read_to_string(&p).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let e = &mut v["dd"]["window"]["sets"][1][0][0];
    *e = serde_json::json!(e.as_f64().unwrap() * 0.9);
    let edited = serde_json::to_string_pretty(&v).unwrap();
    assert_eq!(check_hash(&edited).unwrap().0, HashCheck::Mismatch);
    std::fs::write(&p, &edited).unwrap();
    assert!(load_verified(&p, LoadPolicy::Verified).is_err());
    std::fs::remove_dir_all(&dir).ok();
    // Tampering with the numbers (hash rewritten by `save`) is caught by the proofs.
    let mut t = a.clone();
    t.dd.window.as_mut().unwrap().sets[1] *= 0.9;
    assert_fails(&a, &t, "M_1 scaled by 0.9", &["dd.window.step1."]);
    let mut t = a.clone();
    t.dd.window.as_mut().unwrap().sets[0] *= 1.1;
    assert_fails(&a, &t, "M_0 scaled by 1.1", &["dd.window.step1.decrease"]);
    let mut t = a.clone();
    t.dd.window.as_mut().unwrap().gains[1] *= 1.05;
    assert_fails(&a, &t, "K_1 scaled by 1.05", &["dd.window.step1."]);
    let mut t = a.clone();
    t.dd.window.as_mut().unwrap().sets[1][(0, 1)] += 1e-9;
    assert_fails(&a, &t, "M_1 made asymmetric", &["structure"]);
    let mut t = a.clone();
    t.dd.window.as_mut().unwrap().gains[0] *= 1.01;
    assert_fails(&a, &t, "K_0 differs from the family gain", &["structure"]);
}

/// The robot (16 vertices, `n = 5`) at `h = 1` with 3 LK steps: every window claim
/// certified and the margin 1 (the delay-free DD sequence certifies 0). About two
/// minutes (the whole robot design runs first): `#[ignore]`, run by `scripts/lk-margins`.
#[test]
#[ignore]
fn robot_lk_design_certifies_margin_one() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut model = load_model(&root.join("../../examples/robot/robot.toml")).unwrap();
    model.options.window = Some(netmpc_design::model::WindowOptions {
        delay: Some(1),
        steps: 3,
    });
    let out = design(&model, &DesignSettings::default(), &|_| {}).expect("design");
    let a = out.artifact;
    let w = a.dd.window.as_ref().expect("window sequence stored");
    eprintln!(
        "robot window: {} steps of 3 ({:?}), {:.1} s",
        w.sets.len() - 1,
        w.stopped,
        w.seconds
    );
    let rep = certify(&a, &settings());
    for c in rep
        .checks
        .iter()
        .filter(|c| c.name.starts_with("dd.window."))
    {
        assert!(c.holds(), "{} fails: {}", c.name, c.detail);
    }
    assert_eq!(rep.get("dd.window.margin").unwrap().margin, 1.0);
    assert_eq!(a.dd.certified_delay_margin, 0);
}
