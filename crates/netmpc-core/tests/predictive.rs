//! Delay compensation (`docs/theory.md` §8, "Delay compensation"): the predictive controller
//! and the fixed-playback actuator, in closed loop on a plant with one vertex, where the
//! prediction must be exact: every predictive command equals the command the paper's
//! step computes on the true state at the instant the command acts.
use netmpc_core::actuator::{Actuator, ActuatorSettings, Arrived};
use netmpc_core::codec::{Command, Measurement};
use netmpc_core::controller::{Controller, ControllerSettings};
use netmpc_core::design::{CoreDesign, Family, InputBound};
use netmpc_core::lookup::{locate, Membership};
use netmpc_core::outcome::{ActuatorBranch, Branch, Reason};
use netmpc_core::predict::{Compensation, Delivery, NominalModel, PredictionSettings};
use netmpc_core::socp::{OnlineProblem, OnlineSolver, SocpSettings};

type D = CoreDesign<f64, 2, 1, 2, 6>;
type Ctl = Controller<f64, 2, 1, 2>;

const A: [f64; 4] = [1.0, 0.1, 0.0, 1.0];
const B: [f64; 2] = [0.005, 0.1];

/// A double integrator with `l` copies of the same vertex (so the vertex mean is exact),
/// circles of radius 0.25, 0.5, 1, 2, 4 in both families, `|u| <= 1`.
fn design(l: usize) -> D {
    let mut d = D::new(2, 1, l, InputBound::Box { u_max: [1.0] }).unwrap();
    for j in 0..l {
        d.set_vertex(j, &A, &B).unwrap();
    }
    for fam in [Family::Dd, Family::Iod] {
        for r in [0.25f64, 0.5, 1.0, 2.0, 4.0] {
            let p = 1.0 / (r * r);
            d.push_set(fam, &[p, 0.0, 0.0, p], &[-2.0, -2.5], &vec![0.0; l])
                .unwrap();
        }
    }
    d.tau_max = 3;
    d.mati = 8;
    d.tau_c_max = 2;
    d
}

fn plant_step(x: &mut [f64; 2], u: f64) {
    let y = [x[0] + 0.1 * x[1] + 0.005 * u, x[1] + 0.1 * u];
    *x = y;
}

fn predictive(d: &D, delivery: Delivery, model: NominalModel) -> Ctl {
    let s = ControllerSettings::default()
        .compensation(Compensation::Predict)
        .prediction(
            PredictionSettings::default()
                .delivery(delivery)
                .model(model)
                .max_age(Some(20)),
        );
    Ctl::new(d, s).unwrap()
}

/// The paper's step on the true state (IOD first; SOCP with target `T_{i-1}`, or `K_0 x`).
fn reference_command(d: &D, solver: &mut OnlineSolver<f64, 2, 1, 2>, x: &[f64; 2]) -> f64 {
    let loc = locate(d, x);
    let (fam, i) = match (loc.iod, loc.dd) {
        (Membership::In(i), _) => (Family::Iod, i),
        (_, Membership::In(i)) => (Family::Dd, i),
        _ => panic!("the test keeps the state inside the sets: {x:?}"),
    };
    if i == 0 {
        let mut u = d.gain_input(fam, 0, x);
        d.project_input(&mut u);
        return u[0];
    }
    solver.solve(d, &OnlineProblem::new(fam, i - 1, x)).u[0]
}

/// Closed loop with sensor delay `sc_delay`, playback delay `dd`, and measurement losses
/// on `lost`; returns the number of commands compared.
fn closed_loop(sc_delay: u32, dd: u32, lost: &[u32]) -> usize {
    let d = design(2);
    let mut ctl = predictive(&d, Delivery::Playback(dd), NominalModel::VertexMean);
    let mut act =
        Actuator::<f64, 1, 8>::new(1, ActuatorSettings::default().playback(Some(dd))).unwrap();
    let mut solver = OnlineSolver::new(SocpSettings::new());
    let mut x = [1.5, -0.5];
    let mut xs = vec![x];
    let mut applied_seq: Option<u32> = None;
    let mut in_flight: Vec<(u32, Measurement<f64, 2>)> = Vec::new();
    let mut issued: Vec<(u32, f64)> = Vec::new();
    let mut compared = 0;
    for t in 0..60u32 {
        // Sensor: x(t) with the applied-input report, delivered sc_delay samples later.
        let m = Measurement::new(t, &x).unwrap().with_applied(applied_seq);
        if !lost.contains(&t) {
            in_flight.push((t + sc_delay, m));
        }
        let arrived: Vec<_> = in_flight
            .iter()
            .filter(|(at, _)| *at == t)
            .map(|(_, m)| *m)
            .collect();
        let o = ctl.step(&d, t, arrived);
        if let Some(c) = o.command {
            // The command acts at t + dd: compare with the paper's step on the true state
            // then (the inputs up to t + dd - 1 are already fixed by the schedule).
            let mut xf = x;
            for k in t..t + dd {
                let u = issued
                    .iter()
                    .rev()
                    .find(|(s, _)| s + dd <= k)
                    .map_or(0.0, |(_, u)| *u);
                plant_step(&mut xf, u);
            }
            let want = reference_command(&d, &mut solver, &xf);
            assert!(
                (c.u()[0] - want).abs() < 1e-7,
                "t = {t} ({:?}, age {:?}): predictive u {} vs reference {want} on x({}) = {xf:?}",
                o.branch,
                o.age,
                c.u()[0],
                t + dd
            );
            assert!(matches!(o.branch, Branch::P_Fresh | Branch::P_Predict));
            compared += 1;
            issued.push((t, c.u()[0]));
        }
        // Actuator: the command issued at t travels instantly; playback applies it at t + dd.
        let cmds: Vec<Arrived<f64, 1>> = o
            .command
            .map(|c: Command<f64, 1>| Arrived {
                cmd: c,
                seq: Some(t),
            })
            .into_iter()
            .collect();
        let mut u = [0.0];
        let ao = act.step(t, cmds, &mut u);
        applied_seq = ao.applied_seq;
        plant_step(&mut x, u[0]);
        xs.push(x);
    }
    compared
}

#[test]
fn prediction_is_exact_without_uncertainty() {
    assert!(closed_loop(3, 2, &[]) > 50);
    assert!(closed_loop(0, 0, &[]) > 50);
    assert!(closed_loop(5, 1, &[]) > 50);
}

#[test]
fn prediction_stays_exact_through_measurement_losses() {
    let lost: Vec<u32> = (10..18).chain(30..33).collect();
    assert!(closed_loop(2, 2, &lost) > 50);
}

#[test]
fn certification_reasons_of_predictive_commands() {
    let mut d = design(2);
    let x = [0.1, 0.0];
    let feed = |ctl: &mut Ctl, d: &D| {
        let m = Measurement::new(0, &x).unwrap();
        ctl.step(d, 2, [m]) // age 2 + delta
    };
    // No prediction bound in the design.
    let mut c = predictive(&d, Delivery::Playback(1), NominalModel::VertexMean);
    let o = feed(&mut c, &d);
    assert_eq!(o.age, Some(3));
    assert!(
        o.reasons.contains(Reason::NoPredictionBound),
        "{:?}",
        o.reasons
    );
    assert!(!o.certified);
    // With zero prediction radii (the exact model), playback: certified.
    for fam in [Family::Dd, Family::Iod] {
        for i in 0..5 {
            d.set_pred_radii(fam, i, &[0.0, 0.0]).unwrap();
        }
    }
    let mut c = predictive(&d, Delivery::Playback(1), NominalModel::VertexMean);
    let o = feed(&mut c, &d);
    assert!(o.certified, "{:?}", o.reasons);
    // Last-seen delivery: applied inputs unknown.
    let mut c = predictive(&d, Delivery::LastSeen, NominalModel::VertexMean);
    let o = feed(&mut c, &d);
    assert!(o.reasons.contains(Reason::AppliedInputsUnknown));
    // A vertex model the bound was not computed for.
    let mut c = predictive(&d, Delivery::Playback(1), NominalModel::Vertex(0));
    let o = feed(&mut c, &d);
    assert!(o.reasons.contains(Reason::PredictionModelUncertified));
    // Radii so large that no command satisfies the tightened condition.
    for fam in [Family::Dd, Family::Iod] {
        for i in 0..5 {
            d.set_pred_radii(fam, i, &[0.5, 0.5]).unwrap();
        }
    }
    let mut c = predictive(&d, Delivery::Playback(1), NominalModel::VertexMean);
    let o = feed(&mut c, &d);
    assert!(
        o.reasons.contains(Reason::PredictionTightening),
        "{:?}",
        o.reasons
    );
}

#[test]
fn beyond_the_prediction_horizon_the_last_command_is_held() {
    let d = design(1);
    let mut c = predictive(&d, Delivery::Playback(1), NominalModel::VertexMean);
    let m = Measurement::new(0, &[0.1, 0.0]).unwrap();
    let first = c.step(&d, 0, [m]);
    assert_eq!(first.branch, Branch::P_Fresh);
    let u0 = first.command.unwrap().u()[0];
    // max_age 20: age = t + 1 exceeds it from t = 20 on.
    for t in 1..20 {
        let o = c.step(&d, t, []);
        assert_eq!(o.branch, Branch::P_Predict, "t = {t}");
    }
    let o = c.step(&d, 20, []);
    assert_eq!(o.branch, Branch::P_Hold);
    assert!(o.reasons.contains(Reason::PredictionBeyondHorizon));
    assert!(o.command.is_some());
    let _ = u0;
    // Before any measurement: idle, no command.
    let mut c = predictive(&d, Delivery::Playback(1), NominalModel::VertexMean);
    let o = c.step(&d, 0, []);
    assert_eq!(o.branch, Branch::S1_2_Idle);
    assert!(o.command.is_none());
}

#[test]
fn playback_actuator_applies_on_schedule_and_late_commands_on_arrival() {
    let mut a =
        Actuator::<f64, 1, 4>::new(1, ActuatorSettings::default().playback(Some(2))).unwrap();
    let cmd = |s: u32, u: f64| Arrived {
        cmd: Command::new(s, &[u]).unwrap(),
        seq: Some(s),
    };
    let mut u = [9.0];
    // Issued at 0 and 1, arriving at once: applied at 2 and 3.
    let o = a.step(0, [cmd(0, 0.1)], &mut u);
    assert_eq!((o.branch, u[0]), (ActuatorBranch::S1_2_Zero, 0.0));
    a.step(1, [cmd(1, 0.2)], &mut u);
    assert_eq!(u[0], 0.0);
    let o = a.step(2, [], &mut u);
    assert_eq!(
        (o.branch, u[0], o.applied_seq),
        (ActuatorBranch::S1_1, 0.1, Some(0))
    );
    let o = a.step(3, [], &mut u);
    assert_eq!((u[0], o.applied_seq), (0.2, Some(1)));
    // Nothing scheduled for 4: hold.
    let o = a.step(4, [], &mut u);
    assert_eq!((o.branch, u[0]), (ActuatorBranch::S1_2, 0.2));
    // Issued at 3, arriving at 6 (late by 1): applied on arrival, counted late.
    let o = a.step(6, [cmd(3, 0.3)], &mut u);
    assert_eq!((o.branch, u[0], o.late), (ActuatorBranch::S1_1, 0.3, 1));
    // An older late command never overrides a newer one.
    let o = a.step(7, [cmd(2, 0.25)], &mut u);
    assert_eq!((u[0], o.late, o.applied_seq), (0.3, 1, Some(3)));
    // Without a sequence a command cannot be scheduled.
    let o = a.step(
        8,
        [Arrived {
            cmd: Command::new(8, &[0.5]).unwrap(),
            seq: None,
        }],
        &mut u,
    );
    assert_eq!((u[0], o.late), (0.3, 1));
    // A playback delay beyond the capacity is refused.
    assert!(Actuator::<f64, 1, 4>::new(1, ActuatorSettings::default().playback(Some(4))).is_err());
}

/// One fresh step at age 0 (measurement of `t = 0`, playback 0) from `x`.
fn one_step(d: &D, x: [f64; 2]) -> netmpc_core::outcome::ControllerOutcome<f64, 1> {
    let mut ctl = predictive(d, Delivery::Playback(0), NominalModel::VertexMean);
    let m = Measurement::new(0, &x).unwrap();
    ctl.step(d, 0, vec![m])
}

/// `u` is in U and maps `x` into `T_0^IOD` (the one-step condition at age 0).
fn one_step_ok(d: &D, x: &[f64; 2], u: f64) -> bool {
    use netmpc_core::socp::{evaluate, Tightening};
    u.abs() <= 1.0
        && evaluate(d, Family::Iod, 0, Tightening::Predicted(0.0), x, &[u])
            .is_some_and(|(_, slack)| slack >= 0.0)
}

/// The performance gain in `T_0` (module docs of `controller::predictive`, "The
/// performance gain in `T_0`"): used whole when `K_p x` meets the one-step condition into
/// `T_0`, else the largest share toward it from `K_0 x` that does (in closed form, exact to
/// round-off; a step of `2^-12` further fails), and
/// certified either way; without a performance gain, `K_0 x` as before.
#[test]
fn performance_gain_in_t0_is_the_largest_share_the_one_step_condition_allows() {
    let x = [0.1, 0.05]; // in T_0 (radius 0.25)
    let k0 = -2.0 * x[0] - 2.5 * x[1];
    // No performance gain: K_0 x, no share.
    let d = design(2);
    let o = one_step(&d, x);
    assert_eq!(o.performance, None);
    assert!((o.command.unwrap().u()[0] - k0).abs() < 1e-12);
    // A moderate gain: K_p x passes, used whole.
    let mut d = design(2);
    d.set_performance_gain(&[-3.0, -3.5]).unwrap();
    let kp = -3.0 * x[0] - 3.5 * x[1];
    assert!(one_step_ok(&d, &x, kp));
    let o = one_step(&d, x);
    assert_eq!(o.performance, Some(1.0));
    assert!((o.command.unwrap().u()[0] - kp).abs() < 1e-12);
    assert!(o.certified, "{:?}", o.reasons);
    // An aggressive gain: K_p x = -7.5 leaves U; the share stops where u reaches the bound.
    let mut d = design(2);
    d.set_performance_gain(&[-50.0, -50.0]).unwrap();
    let kp = -50.0 * x[0] - 50.0 * x[1];
    assert!(!one_step_ok(&d, &x, kp));
    let o = one_step(&d, x);
    let theta = o.performance.unwrap();
    assert!(theta > 0.0 && theta < 1.0, "{theta}");
    let u = o.command.unwrap().u()[0];
    assert!((u - (k0 + theta * (kp - k0))).abs() < 1e-12);
    assert!(one_step_ok(&d, &x, u));
    let step = 1.0 / 4096.0;
    assert!(!one_step_ok(&d, &x, k0 + (theta + step) * (kp - k0)));
    // Exact to round-off (a bisection to 2^-12 would stop short of this).
    assert!(!one_step_ok(&d, &x, k0 + theta * (1.0 + 1e-9) * (kp - k0)));
    assert!(o.certified, "{:?}", o.reasons);
}
