//! Blending a failed sequence step toward the previous set, and the contraction test of
//! step 1 (docs/theory.md §13, "Growth and saturated directions": "Blend", "Why step 1 can
//! fail", "The invariant core"), against the closed forms of scalar plants.
use netmpc_design::matrix::Mat;
use netmpc_design::model::{IncrementModel, InputSet, SolverTolerances};
use netmpc_design::synth::blend::{best_blend, blend_step, BLEND_MARGIN};
use netmpc_design::synth::scaling::Scaled;
use netmpc_design::synth::sequence::{check_step, step_margins, SequenceSpec};

const TIGHTEN: f64 = 1e-5;

fn scalar(a: f64, b: f64) -> Scaled {
    Scaled {
        s: vec![1.0],
        a: vec![Mat::from_element(1, 1, a)],
        b: vec![Mat::from_element(1, 1, b)],
        xbar: vec![10.0],
    }
}

fn spec<'a>(sc: &'a Scaled, input: &'a InputSet, tol: &'a SolverTolerances) -> SequenceSpec<'a> {
    SequenceSpec {
        sc,
        input,
        w0: Mat::from_element(1, 1, 1.0),
        steps: 1,
        h_d: 0,
        model: IncrementModel::Global,
        d_global: None,
        tighten: TIGHTEN,
        tol,
        label: "t",
        volume: Default::default(),
    }
}

fn m1(v: f64) -> Mat {
    Mat::from_element(1, 1, v)
}

/// x+ = 1.2 x + u, target w_k = 1, c = 1. The previous step (w_k, k_k) = (1, -0.5) passes
/// with margin 0.51; the candidate (4, -0.2) fails ((1.2 - 0.2)^2 4 = 4 > 1). On the blend
/// line w = 1 + 3 theta, y = -0.5 - 0.3 theta the vertex margin is
/// 1 - (0.7 + 3.3 theta)^2 / (1 + 3 theta); the largest blend keeps 2 tighten, i.e. solves
/// 10.89 theta^2 + (4.62 - 3 q) theta + 0.49 - q = 0 with q = 1 - 2 tighten.
#[test]
fn blend_is_the_largest_feasible_convex_combination() {
    let sc = scalar(1.2, 1.0);
    let input = InputSet::Box { u_max: vec![10.0] };
    let tol = SolverTolerances::default();
    let sp = spec(&sc, &input, &tol);
    let (wk, kk) = (m1(1.0), m1(-0.5));
    let (ws, ks) = (m1(4.0), m1(-0.2));
    assert!(check_step(&sp, &wk, &ws, &ks, &[0.0]) < 0.0);
    let b = blend_step(&sp, &wk, &kk, (&ws, &ks), &[0.0]).expect("a blend");
    let q = 1.0 - BLEND_MARGIN * TIGHTEN;
    let (qa, qb, qc) = (10.89, 4.62 - 3.0 * q, 0.49 - q);
    let want = (-qb + (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa);
    assert!((b.theta - want).abs() < 1e-8, "{} vs {want}", b.theta);
    assert!((b.w[(0, 0)] - (1.0 + 3.0 * want)).abs() < 1e-7);
    // The gain is Y(theta) W(theta)^-1 on the line, and the blend passes the re-check with
    // the margin it was cut at.
    let k = (-0.5 - 0.3 * b.theta) / (1.0 + 3.0 * b.theta);
    assert!((b.k[(0, 0)] - k).abs() < 1e-12);
    let m = step_margins(&sp, &wk, &b.w, &b.k, &[0.0]);
    assert!((m.vertex - BLEND_MARGIN * TIGHTEN).abs() < 1e-8, "{m:?}");
    assert!((b.log_volume_gain - 0.5 * b.w[(0, 0)].ln()).abs() < 1e-12);
}

/// A feasible candidate is taken whole (theta = 1).
#[test]
fn feasible_candidate_is_taken_whole() {
    let sc = scalar(1.2, 1.0);
    let input = InputSet::Box { u_max: vec![10.0] };
    let tol = SolverTolerances::default();
    let sp = spec(&sc, &input, &tol);
    // (1.2 - 0.9)^2 2 = 0.18 <= 1.
    let b = blend_step(&sp, &m1(1.0), &m1(-0.5), (&m1(2.0), &m1(-0.9)), &[0.0]).unwrap();
    assert_eq!(b.theta, 1.0);
    assert_eq!(b.w[(0, 0)], 2.0);
}

/// No blend when the previous step itself fails the re-check (here: a radius it does not
/// meet), and none when the candidate does not grow the set.
#[test]
fn no_blend_without_a_feasible_start_or_growth() {
    let sc = scalar(1.2, 1.0);
    let input = InputSet::Box { u_max: vec![10.0] };
    let tol = SolverTolerances::default();
    let sp = spec(&sc, &input, &tol);
    // c = 1 - 0.5: (0.7)^2 = 0.49 > 0.25.
    assert!(blend_step(&sp, &m1(1.0), &m1(-0.5), (&m1(4.0), &m1(-0.2)), &[0.5]).is_none());
    // Candidate equal to the previous set: no growth.
    assert!(blend_step(&sp, &m1(1.0), &m1(-0.5), (&m1(1.0), &m1(-0.5)), &[0.0]).is_none());
}

/// The best of several candidates is the one that grows the set most.
#[test]
fn best_blend_takes_the_largest_growth() {
    let sc = scalar(1.2, 1.0);
    let input = InputSet::Box { u_max: vec![10.0] };
    let tol = SolverTolerances::default();
    let sp = spec(&sc, &input, &tol);
    let cands = [
        (m1(4.0), m1(-0.2)),
        (m1(2.0), m1(-0.9)),
        (m1(1.0), m1(-0.5)),
    ];
    let b = best_blend(&sp, &m1(1.0), &m1(-0.5), &cands, &[0.0]).unwrap();
    let each: Vec<f64> = cands
        .iter()
        .filter_map(|(w, k)| blend_step(&sp, &m1(1.0), &m1(-0.5), (w, k), &[0.0]))
        .map(|b| b.log_volume_gain)
        .collect();
    assert_eq!(each.len(), 2);
    assert_eq!(b.log_volume_gain, each.iter().cloned().fold(0.0, f64::max));
}

/// The contraction SDP of step 1 (docs/theory.md §13, "Growth and saturated directions")
/// against the
/// closed form `min_k max_j (a_j + b_j k)^2` over `|k| sqrt(w_0) <= u_max`.
#[test]
fn contraction_factor_matches_the_scalar_closed_form() {
    use netmpc_design::synth::invariance::contraction;
    let tol = SolverTolerances::default();
    let w0 = m1(1.0);
    // One vertex, a small input: the best k = -0.2 gives (1.5 - 0.2)^2 = 1.69 > 1.
    let sc = scalar(1.5, 1.0);
    let small = InputSet::Box { u_max: vec![0.2] };
    let (rho, k) = contraction(&sc, &small, &w0, &[0.0], &tol).unwrap();
    assert!((rho - 1.69).abs() < 1e-6, "{rho}");
    assert!((k[(0, 0)] + 0.2).abs() < 1e-6, "{k}");
    // A large input: k = -1.5 cancels the dynamics.
    let large = InputSet::Box { u_max: vec![2.0] };
    let (rho, _) = contraction(&sc, &large, &w0, &[0.0], &tol).unwrap();
    assert!(rho < 1e-6, "{rho}");
    // Two vertices b = +1 and b = -1: no gain contracts both, the best is k = 0, 1.44.
    let two = Scaled {
        s: vec![1.0],
        a: vec![m1(1.2), m1(1.2)],
        b: vec![m1(1.0), m1(-1.0)],
        xbar: vec![10.0],
    };
    let (rho, k) = contraction(&two, &large, &w0, &[0.0, 0.0], &tol).unwrap();
    assert!((rho - 1.44).abs() < 1e-6, "{rho}");
    assert!(k[(0, 0)].abs() < 1e-4, "{k}");
    // Radii scale the target: c = 1 - r, rho = (a + b k)^2 / c^2.
    let (rho, _) = contraction(&sc, &small, &w0, &[0.5], &tol).unwrap();
    assert!((rho - 1.69 / 0.25).abs() < 1e-5, "{rho}");
}

/// Step 1 has no previous gain: `step1_gain` offers the contraction SDP's gain when
/// `(W_0, K)` passes the step's re-check, else nothing (`sequence.rs`, module doc, "Step 1
/// without interior"). Scalar closed forms: `|a + b k|` at the best `|k| <= u_max`.
#[test]
fn step1_gain_is_offered_only_when_t0_contracts() {
    use netmpc_design::synth::sequence::{step1_gain, ACCEPT_MARGIN};
    let tol = SolverTolerances::default();
    let w0 = m1(1.0);
    // a = 1.05, |u| <= 0.1: k = -0.1 maps T_0 to 0.95 T_0.
    let sc = scalar(1.05, 1.0);
    let input = InputSet::Box { u_max: vec![0.1] };
    let sp = spec(&sc, &input, &tol);
    let k = step1_gain(&sp, &w0, &[0.0]).expect("T_0 contracts");
    assert!((k[(0, 0)] + 0.1).abs() < 1e-6, "{k}");
    assert!(check_step(&sp, &w0, &w0, &k, &[0.0]) >= ACCEPT_MARGIN);
    // The same plant with the radius 0.1 of a delay budget: 0.95 > c = 0.9, no gain.
    assert!(step1_gain(&sp, &w0, &[0.1]).is_none());
    // a = 1.2, |u| <= 0.1: the best factor is 1.1 > 1, no gain.
    let sc = scalar(1.2, 1.0);
    let sp = spec(&sc, &input, &tol);
    assert!(step1_gain(&sp, &w0, &[0.0]).is_none());
}

/// The invariant core (docs/theory.md §13, "Growth and saturated directions", paragraph
/// "The invariant core") against the scalar closed form, and the sequence it lets start.
/// `x+ = 1.2 x + u`, `|u| <= 0.1`, `T_0 = E(1)`: the best gain maps `T_0` to `1.1 T_0`, so
/// no nested `T_1` exists. The core needs `|1.2 + k| <= sqrt(CORE_RHO)` with the smallest
/// `|k|`, `k = sqrt(CORE_RHO) - 1.2`, and `k^2 W <= 0.01 (1 - CORE_ROOM)`.
#[test]
fn invariant_core_matches_the_scalar_closed_form_and_starts_the_sequence() {
    use netmpc_design::synth::invariance::{core, CORE_RHO, CORE_ROOM};
    use netmpc_design::synth::sequence::{run_sequence, SequenceFailure};
    let tol = SolverTolerances::default();
    let sc = scalar(1.2, 1.0);
    let small = InputSet::Box { u_max: vec![0.1] };
    let w0 = m1(1.0);
    let c = core(&sc, &small, &w0, &[0.0], &tol).expect("a core");
    let k = CORE_RHO.sqrt() - 1.2;
    let want = 0.01 * (1.0 - CORE_ROOM) / (k * k);
    assert!(
        (c.w[(0, 0)] - want).abs() < 1e-6 * want,
        "{} vs {want}",
        c.w
    );
    assert!((c.k[(0, 0)] - k).abs() < 1e-5, "{} vs {k}", c.k);
    assert!((c.rho - CORE_RHO).abs() < 1e-5, "{}", c.rho);
    assert!((c.log_volume_change - 0.5 * want.ln()).abs() < 1e-6);
    // From T_0 step 1 fails; from the core the sequence runs and grows toward the
    // invariance limit W = 0.01 / 0.2^2 = 0.25 (k = -0.2 maps it onto itself).
    let d = m1(0.0);
    let mut sp = spec(&sc, &small, &tol);
    sp.d_global = Some(&d);
    sp.steps = 5;
    assert!(matches!(
        run_sequence(&sp, &|_| {}),
        Err((SequenceFailure::Solver { step: 1, .. }, _))
    ));
    sp.w0 = c.w.clone();
    let res = run_sequence(&sp, &|_| {}).expect("the sequence from the core");
    let last = res.w.last().unwrap()[(0, 0)];
    assert!(res.w[1][(0, 0)] > c.w[(0, 0)] * 1.01, "{:?}", res.w);
    assert!(last <= 0.25 * (1.0 + 1e-6), "{last}");
    // A wide input: the core is T_0 itself, less the room.
    let wide = InputSet::Box { u_max: vec![1.0] };
    let c = core(&sc, &wide, &w0, &[0.0], &tol).expect("a core");
    assert!((c.w[(0, 0)] - (1.0 - CORE_ROOM)).abs() < 1e-8, "{}", c.w);
    // No gain contracts both b = +1 and b = -1 (the best factor is 1.44): no core.
    let two = Scaled {
        s: vec![1.0],
        a: vec![m1(1.2), m1(1.2)],
        b: vec![m1(1.0), m1(-1.0)],
        xbar: vec![10.0],
    };
    assert!(core(&two, &wide, &w0, &[0.0, 0.0], &tol).is_none());
}
