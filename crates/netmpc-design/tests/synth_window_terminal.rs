//! The fixed-gain window terminal (docs/theory.md §11.1, "Fixed-gain window terminal") on the
//! double integrator: with the project's `K_0` fixed (from the fixture
//! `tests/fixtures/designs/textbook.json`) and `M_0` re-solved with the window input
//! rows, the solver-free window check certifies the full `h = 4` (the current terminal
//! certifies `h_w = 0`, see `certify_window.rs`). A sampled closed loop from random
//! windows on the boundary of `{V <= 1}` is the independent evidence: `V` never
//! increases and every input stays in U.
use netmpc_design::artifact::{DesignArtifact, FamilyId};
use netmpc_design::certify::coords::Scaled as CertScaled;
use netmpc_design::certify::window::{analyse, window_map};
use netmpc_design::matrix::Mat;
use netmpc_design::model::SolverTolerances;
use netmpc_design::model_file::load_model;
use netmpc_design::synth::scaling::Scaled;
use netmpc_design::synth::sdp::Kkt;
use netmpc_design::synth::sequence_lk::{run_lk_sequence, LkSequenceSpec};
use netmpc_design::synth::terminal_window::{solve_window_terminal, WindowTerminalSpec};
use netmpc_design::synth::{design, DesignSettings};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::path::Path;

#[test]
fn fixed_gain_window_terminal_certifies_h4_on_the_double_integrator() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let fx = root.join("tests/fixtures/designs/textbook.json");
    if !fx.exists() {
        eprintln!("fixture {} not present: skipped", fx.display());
        return;
    }
    let art = DesignArtifact::load(&fx).unwrap();
    let model = load_model(&root.join("../../examples/textbook/double_integrator.toml")).unwrap();
    let sc = Scaled::new(&model);
    let (n, h) = (sc.n(), art.dd.terminal.delay as usize);
    let s = Mat::from_diagonal(&nalgebra::DVector::from_vec(sc.s.clone()));
    let k_hat = &art.dd.gain * &s;
    let t = &art.dd.terminal;
    let lk0 = t.lk_p.clone().unwrap() + t.lk_s.clone().unwrap() * h as f64;
    let c_start = &s * &lk0 * &s;
    let tol = SolverTolerances::default();
    let spec = WindowTerminalSpec {
        sc: &sc,
        input: &model.input,
        k: &k_hat,
        h,
        delta: 1e-6,
        shrink: 1.0 - 1e-6,
        xop_fraction: 1.0,
        c_start: &c_start,
        iterations: 3,
        tol: &tol,
    };
    let sol = solve_window_terminal(&spec).expect("window terminal SDP solves");
    // Back to original coordinates: z = D z_hat, D = blockdiag(S).
    let nn = n * (h + 1);
    let dinv = Mat::from_fn(nn, nn, |r, c| if r == c { 1.0 / sc.s[r % n] } else { 0.0 });
    let m = &dinv * &sol.m * &dinv;
    let (mut csc, _) = CertScaled::new(&art);
    csc.s = vec![1.0; n];
    let a: Vec<Mat> = model.vertices.iter().map(|v| v.phi.clone()).collect();
    let b: Vec<Mat> = model.vertices.iter().map(|v| v.g.clone()).collect();
    let k = &art.dd.gain;
    let w = analyse(&m, &a, &b, k, &csc, h, 1e-9).expect("M_0 positive definite");
    eprintln!(
        "window terminal: decrease {:?}, gauges {:?}, solves {:?}",
        w.decrease, w.input_gauge, sol.records
    );
    assert_eq!(w.delay_margin, Some(h), "{w:?}");
    assert!(w.decrease.iter().all(|r| *r < 1.0));
    // Volume of the constant-history set against the current T_0 = E(P + h S).
    let c = &dinv.view((0, 0), (n, n)).into_owned() * &sol.c * dinv.view((0, 0), (n, n));
    let ld = |x: &Mat| {
        x.clone()
            .cholesky()
            .unwrap()
            .l()
            .diagonal()
            .map(|v| v.ln())
            .sum()
            * 2.0
    };
    eprintln!(
        "log det: window C = {:.4}, current P + hS = {:.4} (smaller is larger)",
        ld(&c),
        ld(&lk0)
    );
    // Sampled closed loop: random windows on the boundary, random vertex and delay.
    let l = m.clone().cholesky().unwrap().l();
    let lt_inv = l.transpose().try_inverse().unwrap();
    let mut rng = StdRng::seed_from_u64(7);
    let (mut rises, mut outside) = (0, 0);
    for _ in 0..200 {
        let v = Mat::from_fn(nn, 1, |_, _| rng.random::<f64>() - 0.5);
        let mut z = &lt_inv * &v / v.norm();
        let mut vz = (z.transpose() * &m * &z)[(0, 0)];
        for _ in 0..60 {
            let (j, tau) = (rng.random_range(0..a.len()), rng.random_range(0..=h));
            let u = k * z.rows(tau * n, n);
            if u.norm() > 1.0 + 1e-9 {
                outside += 1;
            }
            z = window_map(&a[j], &b[j], k, h, tau) * &z;
            let vn = (z.transpose() * &m * &z)[(0, 0)];
            if vn > vz * (1.0 + 1e-12) {
                rises += 1;
            }
            vz = vn;
        }
    }
    assert_eq!((rises, outside), (0, 0));
    // The same check on the current terminal's functional finds inputs outside U from
    // boundary windows (tau >= 1): the window rows are what the re-solve adds.
    let wa = netmpc_design::certify::window::analyse_artifact(&art, FamilyId::Dd, 1e-9).unwrap();
    assert_eq!(wa.delay_margin, Some(0));
}

/// `log det` of a symmetric positive definite matrix.
fn logdet(x: &Mat) -> f64 {
    x.clone()
        .cholesky()
        .unwrap()
        .l()
        .diagonal()
        .map(|v| v.ln())
        .sum()
        * 2.0
}

/// The LK window sequence of one model from its design's DD terminal: the fixed-gain
/// window terminal, then `steps` LK steps at `h = terminal.delay`, each re-checked by the
/// solver-free `lk_step_gauges`. Returns the numbers of certified and built steps and the
/// log-volumes `-log det^(1/2)` of `E(C_0)` and `E(C_N)` (original coordinates).
fn lk_sequence_of(model_file: &str, steps: usize) -> (usize, usize, f64, f64) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut model = load_model(&root.join("../../examples/textbook").join(model_file)).unwrap();
    model.options.horizon = steps;
    let out = design(&model, &DesignSettings::default().certify(false), &|_| {}).unwrap();
    let art = out.artifact;
    let sc = Scaled::new(&model);
    let (n, h) = (sc.n(), art.dd.terminal.delay as usize);
    let s = Mat::from_diagonal(&nalgebra::DVector::from_vec(sc.s.clone()));
    let k_hat = &art.dd.gain * &s;
    let t = &art.dd.terminal;
    let lk0 = t.lk_p.clone().unwrap() + t.lk_s.clone().unwrap() * h as f64;
    let c_start = &s * &lk0 * &s;
    let tol = SolverTolerances::default();
    let t_start = std::time::Instant::now();
    let term = solve_window_terminal(&WindowTerminalSpec {
        sc: &sc,
        input: &model.input,
        k: &k_hat,
        h,
        delta: 2e-3,
        shrink: 1.0 - 2e-3,
        xop_fraction: 1.0 - 2e-3,
        c_start: &c_start,
        iterations: 3,
        tol: &tol,
    })
    .expect("window terminal");
    let (mut csc, _) = CertScaled::new(&art);
    csc.s = vec![1.0; n];
    csc.xbar = sc.xbar.clone(); // the LK matrices are in the synthesis' scaled coordinates
    let wa = analyse(&term.m, &sc.a, &sc.b, &k_hat, &csc, h, 1e-9).unwrap();
    assert_eq!(
        wa.delay_margin,
        Some(h),
        "{model_file}: window terminal {wa:?}"
    );
    let spec = LkSequenceSpec {
        sc: &sc,
        input: &model.input,
        h,
        lambda: 1.0 - 1e-4,
        delta: 1e-9,
        shrink: 1.0 - 1e-4,
        xop_fraction: 1.0 - 1e-4,
        iterations: 1,
        steps,
        tol: &tol,
        nesting: Some(0.0),
        accept_iterate: false,
        kkt: Kkt::Auto,
    };
    eprintln!("{model_file}: window terminal {:?}", term.records);
    let (seq, fail) = run_lk_sequence(&spec, &term.m);
    for st in &seq {
        eprintln!("{model_file}: {:?}", st.records);
    }
    let secs = t_start.elapsed().as_secs_f64();
    let mut certified = 0;
    let mut prev = term.m.clone();
    for st in &seq {
        let (dec, inp, xop, nest) = netmpc_design::certify::window::lk_step_gauges(
            &prev, &st.m, &st.k, &sc.a, &sc.b, &csc, h,
        )
        .expect("positive definite");
        eprintln!(
            "{model_file}: step {}: decrease {dec:.7}, input {inp:.7}, X_op {xop:.7}, nesting margin {nest:.2e}",
            certified + 1
        );
        // The countdown needs decrease, input rows and X_op; nesting only the lookup.
        if dec < 1.0 && inp <= 1.0 && xop <= 1.0 {
            certified += 1;
        } else {
            break;
        }
        prev = st.m.clone();
    }
    let back = |c: &Mat| {
        let si = s.clone().try_inverse().unwrap();
        &si * c * &si
    };
    let v0 = -0.5 * logdet(&back(&term.c));
    let vn = seq.last().map_or(v0, |st| -0.5 * logdet(&back(&st.c)));
    let vt = -0.5 * logdet(art.dd.sets.last().unwrap());
    eprintln!(
        "{model_file}: h = {h}, {} of {steps} LK steps built (failure {fail:?}), {certified} certified solver-free; \
         -log det^(1/2): window C_0 {v0:.4}, C_N {vn:.4}; delay-free T_N {vt:.4}, T_0 {:.4}; {secs:.2} s",
        seq.len(),
        -0.5 * logdet(&art.dd.sets[0])
    );
    (certified, seq.len(), v0, vn)
}

#[test]
fn lk_window_sequences_certify_the_full_dd_delay_on_the_textbook_plants() {
    // Every step the solver returns must pass the solver-free check (decrease with the
    // strict slack 1 - lambda, window input rows, X_op); the sequence may stop early on a
    // numerical failure of the solver (reported, see docs/results.md).
    for (file, steps) in [("double_integrator.toml", 5), ("kothare_antenna.toml", 5)] {
        let (certified, built, v0, vn) = lk_sequence_of(file, steps);
        assert!(built >= 1, "{file}: no LK step was built");
        assert_eq!(
            certified, built,
            "{file}: a built LK step fails the solver-free check"
        );
        assert!(
            vn > v0,
            "{file}: the constant-history sets grow ({v0} -> {vn})"
        );
    }
}
