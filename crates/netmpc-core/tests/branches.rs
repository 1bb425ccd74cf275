//! Every branch of the NCS-MPC-Algorithm (controller 1.1-1.3, actuator 1.1-1.2), driven by
//! scripted packet sequences on a tiny hand-made design, with the expected outcome of
//! every step.
//!
//! The design (n = 2, m = 2, l = 2, box `|u_k| <= 2`):
//! - vertices `Phi_1 = I`, `Phi_2 = [1 0.1; 0 1]`, `G_1 = G_2 = I`;
//! - IOD: circles of radius 0.5, 1, 2 (`K_0 = -0.5 I`, `K_1 = K_2 = -0.8 I`);
//! - DD: axis-aligned ellipses with semi-axes (3, 0.2), (3.5, 1), (4, 3) (same gains).
//!   `T_0^DD` sticks out of `T_N^IOD` on purpose (condition (21) violated) so that step
//!   1.1.3.2a is reachable: under (21) the paper's selection rule never reaches 1.1.3.2a;
//! - radii `r_{k,j} = 0.05`; `tau_max = 3`, `mati = 6`, `tau_c_max = 1`;
//!   DD `delay_bound = 3`, `h_d = 2`; IOD `delay_bound = 5`, `h_d = 4`; `T_sup = T_1^DD`.
use netmpc_core::actuator::{Actuator, ActuatorSettings, ApplyPolicy, Arrived};
use netmpc_core::auth::NoAuth;
use netmpc_core::codec::{encode_command, Command, EncodeOptions, Measurement};
use netmpc_core::controller::{Controller, ControllerSettings, OlderArrivalPolicy};
use netmpc_core::design::{CoreDesign, Family, InputBound, SetRef};
use netmpc_core::outcome::{
    ActuatorBranch, Branch, ControllerOutcome, LossCause, Reason, Reasons, Selection,
};
use netmpc_core::sensor::Sensor;
use netmpc_core::socp::SocpStatus;

type D = CoreDesign<f64, 2, 2, 2, 4>;
type Ctl = Controller<f64, 2, 2, 2>;
type Out = ControllerOutcome<f64, 2>;

const PHI: [[[f64; 2]; 2]; 2] = [[[1.0, 0.0], [0.0, 1.0]], [[1.0, 0.1], [0.0, 1.0]]];
const IOD_AXES: [(f64, f64); 3] = [(0.5, 0.5), (1.0, 1.0), (2.0, 2.0)];
const DD_AXES: [(f64, f64); 3] = [(3.0, 0.2), (3.5, 1.0), (4.0, 3.0)];
const R: f64 = 0.05;
const U_MAX: f64 = 2.0;

fn design_g<T: num_traits::Float>(u_max: f64) -> CoreDesign<T, 2, 2, 2, 4> {
    let c = |v: f64| T::from(v).unwrap();
    let mut d = CoreDesign::<T, 2, 2, 2, 4>::new(
        2,
        2,
        2,
        InputBound::Box {
            u_max: [c(u_max); 2],
        },
    )
    .unwrap();
    for (j, phi) in PHI.iter().enumerate() {
        let p = [phi[0][0], phi[0][1], phi[1][0], phi[1][1]].map(c);
        d.set_vertex(j, &p, &[1.0, 0.0, 0.0, 1.0].map(c)).unwrap();
    }
    for (fam, axes) in [(Family::Iod, IOD_AXES), (Family::Dd, DD_AXES)] {
        for (i, (a, b)) in axes.iter().enumerate() {
            let k = if i == 0 { -0.5 } else { -0.8 };
            d.push_set(
                fam,
                &[1.0 / (a * a), 0.0, 0.0, 1.0 / (b * b)].map(c),
                &[k, 0.0, 0.0, k].map(c),
                &[R, R].map(c),
            )
            .unwrap();
        }
    }
    d.family_mut(Family::Dd).delay_bound = 3;
    d.family_mut(Family::Dd).certified_delay_margin = 2;
    d.family_mut(Family::Iod).delay_bound = 5;
    d.family_mut(Family::Iod).certified_delay_margin = 4;
    d.tau_max = 3;
    d.mati = 6;
    d.tau_c_max = 1;
    d.t_sup = SetRef {
        family: Family::Dd,
        index: 1,
    };
    d
}

fn design_with(u_max: f64) -> D {
    design_g::<f64>(u_max)
}

fn design() -> D {
    design_with(U_MAX)
}

fn meas(stamp: u32, x: [f64; 2]) -> Measurement<f64, 2> {
    Measurement::new(stamp, &x).unwrap()
}

/// `||Phi_j x + G_j u||_{P}` for the axis-aligned ellipse `axes`, computed here
/// independently of the library's factorisations.
fn pnorm(axes: (f64, f64), j: usize, x: &[f64], u: &[f64]) -> f64 {
    let phi = PHI[j];
    let y0 = phi[0][0] * x[0] + phi[0][1] * x[1] + u[0];
    let y1 = phi[1][0] * x[0] + phi[1][1] * x[1] + u[1];
    ((y0 / axes.0).powi(2) + (y1 / axes.1).powi(2)).sqrt()
}

fn axes(r: SetRef) -> (f64, f64) {
    match r.family {
        Family::Iod => IOD_AXES[r.index],
        Family::Dd => DD_AXES[r.index],
    }
}

fn cmd_u(o: &Out) -> [f64; 2] {
    let c = o.command.expect("a command");
    [c.u()[0], c.u()[1]]
}

fn assert_admissible(o: &Out) {
    if let Some(c) = o.command {
        for v in c.u() {
            assert!(v.abs() <= U_MAX + 1e-12, "u = {:?} outside U", c.u());
        }
    }
}

/// The controller's handling of an SOCP that must be solved: every SOCP of the scripted
/// scenario is a small, strictly feasible instance on which the solver converges (f64 and
/// f32, see `socp_solves_controller_instances`), so anything but `Solved` is a failure
/// here, not an accepted fallback. The result is feasible and optimal
/// ([`assert_socp_optimal`]), no fallback is reported, and the command is admissible. The
/// fallback path itself is tested by `solver_fallback_is_uncertified_but_admissible`.
fn assert_socp_solved(o: &Out, x: &[f64], scale: f64) {
    let rep = o.socp.expect("an SOCP report");
    assert_eq!(
        rep.status,
        SocpStatus::Solved,
        "the solver must converge on this instance: {o:?}"
    );
    assert_socp_optimal(o, x, scale);
    assert!(!has(o, Reason::SolverFallback), "{o:?}");
    assert_admissible(o);
}

/// The SOCP result at `x` with target `target` and cap `c = 1 - R*scale` is feasible
/// and optimal: compared with a brute-force grid search over U (independent solver).
fn assert_socp_optimal(o: &Out, x: &[f64], scale: f64) {
    let rep = o.socp.expect("an SOCP report");
    assert_eq!(rep.status, SocpStatus::Solved, "{o:?}");
    let ax = axes(rep.target);
    let u = cmd_u(o);
    let cap = 1.0 - R * scale;
    let s = (0..2).map(|j| pnorm(ax, j, x, &u)).fold(0.0, f64::max);
    assert!(s <= cap + 1e-9, "(27) violated: s = {s}, cap = {cap}");
    assert!((s - rep.s).abs() < 1e-6, "reported s {} vs {s}", rep.s);
    // Grid search over U with step 0.01, then refinement around the best point.
    let mut best = f64::INFINITY;
    let mut centre = [0.0, 0.0];
    let mut h = 0.02;
    let mut span = U_MAX;
    for _ in 0..4 {
        let c0 = centre;
        let k = (span / h).round() as i64;
        for a in -k..=k {
            for b in -k..=k {
                let v = [
                    (c0[0] + a as f64 * h).clamp(-U_MAX, U_MAX),
                    (c0[1] + b as f64 * h).clamp(-U_MAX, U_MAX),
                ];
                let sv = (0..2).map(|j| pnorm(ax, j, x, &v)).fold(0.0, f64::max);
                if sv < best {
                    best = sv;
                    centre = v;
                }
            }
        }
        span = 4.0 * h;
        h /= 10.0;
    }
    assert!(s <= best + 1e-6, "not optimal: s = {s}, grid best = {best}");
}

fn has(o: &Out, r: Reason) -> bool {
    o.reasons.contains(r)
}

/// The scripted controller scenario: one entry per sample.
#[test]
fn controller_every_branch() {
    let d = design();
    let mut c = Ctl::new(&d, ControllerSettings::default()).unwrap();

    // t = 0: nothing ever arrived: 1.2, idle, nothing sent.
    let o = c.step(&d, 0, []);
    assert_eq!(o.branch, Branch::S1_2_Idle);
    assert_eq!(o.branch.step_label(), "1.2.idle");
    assert_eq!(o.loss, Some(LossCause::NoPacket));
    assert!(o.command.is_none() && !o.certified && has(&o, Reason::NoCommand));

    // t = 1: x in T_0^IOD: 1.1.3.1a, u = K_IOD x, tau = 0 + 1.
    let x = [0.2, 0.1];
    let o = c.step(&d, 1, [meas(1, x)]);
    assert_eq!(o.branch, Branch::S1_1_3_1a);
    assert_eq!(o.branch.step_label(), "1.1.3.1a");
    assert_eq!(
        o.selection,
        Selection::In(SetRef {
            family: Family::Iod,
            index: 0
        })
    );
    assert_eq!(o.age, Some(1));
    assert!(o.certified, "{o:?}");
    assert_eq!(cmd_u(&o), [-0.1, -0.05]);
    assert_eq!(o.command.unwrap().stamp, 1);
    assert!(o.buffer_updated && o.socp.is_none());
    assert_admissible(&o);

    // t = 2: x in T_1^IOD \ T_0^IOD: 1.1.3.1b, SOCP to T_0^IOD.
    let x = [0.8, 0.3];
    let o = c.step(&d, 2, [meas(2, x)]);
    assert_eq!(o.branch, Branch::S1_1_3_1b);
    assert_eq!(o.selection.index(), Some(1));
    assert_eq!(
        o.socp.unwrap().target,
        SetRef {
            family: Family::Iod,
            index: 0
        }
    );
    assert_socp_solved(&o, &x, 1.0);
    assert!(o.certified, "{o:?}");

    // t = 3: x in T_0^DD, in no IOD set: 1.1.3.2a, u = K_DD x.
    let x = [2.5, 0.0];
    let o = c.step(&d, 3, [meas(3, x)]);
    assert_eq!(o.branch, Branch::S1_1_3_2a);
    assert_eq!(o.branch.step_label(), "1.1.3.2a");
    assert_eq!(o.selection.family(), Some(Family::Dd));
    assert_eq!(cmd_u(&o), [-1.25, 0.0]);
    assert!(o.certified, "{o:?}");

    // t = 4: x in T_2^DD: 1.1.3.2b, SOCP to T_1^DD.
    let x = [0.0, 2.5];
    let o = c.step(&d, 4, [meas(4, x)]);
    assert_eq!(o.branch, Branch::S1_1_3_2b);
    assert_eq!(o.selection.index(), Some(2));
    assert_socp_solved(&o, &x, 1.0);
    assert!(o.certified, "{o:?}");
    assert_eq!(c.buffer().unwrap().stamp, 4);

    // t = 5: three arrive (newest, an older one, a duplicate of the newest): the newest
    // is used, the others counted; 1.1.3.1a and 1.1.3.3 updates the buffer.
    let o = c.step(
        &d,
        5,
        [
            meas(5, [0.2, 0.1]),
            meas(3, [2.5, 0.0]),
            meas(5, [0.2, 0.1]),
        ],
    );
    assert_eq!(o.branch, Branch::S1_1_3_1a);
    assert_eq!(o.arrivals.received, 3);
    assert_eq!(o.arrivals.superseded, 1);
    assert_eq!(o.arrivals.duplicates, 1);
    assert!(o.buffer_updated);
    assert_eq!(c.buffer().unwrap().stamp, 5);

    // t = 6: a reordered older packet (stamp 4 < 5): the paper computes and sends a
    // command from it (age 2 + 1 = 3 > DD h_d = 2: uncertified, not beyond tau_max), but
    // 1.1.3.3 does not update the buffer (older stamp).
    let o = c.step(&d, 6, [meas(4, [0.0, 2.5])]);
    assert_eq!(o.branch, Branch::S1_1_3_2b);
    assert_eq!(o.arrivals.older_than_buffer, 1);
    assert_eq!(o.age, Some(3));
    assert!(!o.certified);
    assert!(has(&o, Reason::AgeBeyondMargin) && !has(&o, Reason::DdAgeBeyondTauMax));
    assert!(!o.buffer_updated);
    assert_eq!(o.command.unwrap().stamp, 4);
    assert_eq!(c.buffer().unwrap().stamp, 5);
    assert_eq!(c.buffer().unwrap().x[..2], [0.2, 0.1]);
    assert_eq!(c.counters().buffer_refusals, 1);

    // t = 7: no packet; x_{-1} in T_0^IOD: 1.2.1.1 with target T_sup = T_1^DD and the
    // age-aware tightening a / h_d = (7 - 5 + 1) / 2; 1.2.1.2 stores the new command.
    let o = c.step(&d, 7, []);
    assert_eq!(o.branch, Branch::S1_2_1_1);
    assert_eq!(o.branch.step_label(), "1.2.1.1");
    assert_eq!(o.loss, Some(LossCause::NoPacket));
    assert_eq!(o.age, Some(3));
    assert_eq!(o.socp.unwrap().target, d.t_sup);
    assert_socp_solved(&o, &[0.2, 0.1], 1.5);
    assert!(o.certified, "{o:?}");
    assert_eq!(o.command.unwrap().stamp, 5, "t_u is the stamp of x_{{-1}}");
    assert!(o.buffer_updated);
    assert_eq!(c.buffer().unwrap().u[..2], cmd_u(&o));
    assert_eq!(c.buffer().unwrap().stamp, 5);

    // t = 9: DD command with tau = 3 + 1 = 4 > tau_max = 3: violation counted.
    let before = c.counters().reason(Reason::DdAgeBeyondTauMax);
    let x = [0.0, 2.5];
    let o = c.step(&d, 9, [meas(6, x)]);
    assert_eq!(o.branch, Branch::S1_1_3_2b);
    assert_eq!(o.age, Some(4));
    assert!(has(&o, Reason::DdAgeBeyondTauMax) && has(&o, Reason::AgeBeyondMargin));
    assert!(!o.certified);
    assert_eq!(c.counters().reason(Reason::DdAgeBeyondTauMax), before + 1);
    assert!(o.buffer_updated);

    // t = 10: a packet with tau = 6 + 1 >= mati: 1.1.2 goto 1.2.1; x_{-1} = (0, 2.5) is
    // in no T_0: 1.2.2 resends u_{-1}^C (uncertified: it was not certified).
    let held = c.buffer().unwrap().u;
    let o = c.step(&d, 10, [meas(4, [0.1, 0.1])]);
    assert_eq!(o.loss, Some(LossCause::StaleAtMati));
    assert_eq!(o.branch, Branch::S1_2_2);
    assert_eq!(o.branch.step_label(), "1.2.2");
    assert_eq!(cmd_u(&o), [held[0], held[1]]);
    assert_eq!(o.command.unwrap().stamp, 6);
    assert!(has(&o, Reason::HeldUncertified) && !o.certified);
    assert_eq!(c.counters().stale_at_mati, 1);

    // t = 11: outside every set: the unconstrained SOCP to the nearest largest set.
    let x = [5.0, 5.0];
    let o = c.step(&d, 11, [meas(11, x)]);
    assert_eq!(o.branch, Branch::S1_1_3_Outside);
    assert_eq!(o.selection, Selection::Outside);
    assert!(has(&o, Reason::OutsideSets) && !o.certified);
    let rep = o.socp.unwrap();
    assert_eq!(rep.status, SocpStatus::Solved);
    // x'P_N x: DD (5/4)^2 + (5/3)^2 = 4.34 < IOD 12.5: the DD family is nearer.
    assert_eq!(
        rep.target,
        SetRef {
            family: Family::Dd,
            index: 2
        }
    );
    assert_admissible(&o);
    let u = cmd_u(&o);
    assert!(
        u.iter().all(|v| (v + 2.0).abs() < 1e-8),
        "the unconstrained optimum saturates U: {u:?}"
    );

    // t = 12: no packet, x_{-1} outside: 1.2.2, uncertified.
    let o = c.step(&d, 12, []);
    assert_eq!(o.branch, Branch::S1_2_2);
    assert!(has(&o, Reason::HeldUncertified));

    // t = 13..15: a certified resend while the age stays within the certified age of the
    // stored command (DD, i > 0: min(h_d, tau_max) = 2), then beyond it.
    let o = c.step(&d, 13, [meas(13, [0.0, 2.5])]);
    assert_eq!(o.branch, Branch::S1_1_3_2b);
    assert_socp_solved(&o, &[0.0, 2.5], 1.0);
    assert!(o.certified, "{o:?}");
    let o = c.step(&d, 14, []);
    assert_eq!(
        (o.branch, o.age, o.certified),
        (Branch::S1_2_2, Some(2), true)
    );
    assert!(!has(&o, Reason::HeldUncertified), "{o:?}");
    let o = c.step(&d, 15, []);
    assert_eq!(
        (o.branch, o.age, o.certified),
        (Branch::S1_2_2, Some(3), false)
    );
    assert!(has(&o, Reason::AgeBeyondMargin) && !has(&o, Reason::DdAgeBeyondTauMax));
    let o = c.step(&d, 16, []);
    assert!(has(&o, Reason::DdAgeBeyondTauMax));

    // t = 17: a stamp from the future (clock fault) is rejected: treated as no packet.
    let o = c.step(&d, 17, [meas(30, [0.0, 0.0])]);
    assert_eq!(o.arrivals.future, 1);
    assert_eq!(o.loss, Some(LossCause::NoPacket));
    assert_eq!(o.branch, Branch::S1_2_2);

    // t = 18, 19: x in T_0^IOD, then a packet with tau >= mati: 1.1.2 -> 1.2.1.1.
    c.step(&d, 18, [meas(18, [0.2, 0.1])]);
    let o = c.step(&d, 19, [meas(12, [0.0, 0.0])]);
    assert_eq!(o.loss, Some(LossCause::StaleAtMati));
    assert_eq!(o.branch, Branch::S1_2_1_1);
    assert_eq!(o.age, Some(2));
    assert_socp_solved(&o, &[0.2, 0.1], 1.0);
    assert!(o.certified, "{o:?}");

    // Counters add up.
    let k = c.counters();
    assert_eq!(k.steps, 19);
    assert_eq!(k.branches.iter().sum::<u64>(), 19);
    assert_eq!(k.branch(Branch::S1_2_Idle), 1);
    assert_eq!(k.branch(Branch::S1_2_1_1), 2);
    assert_eq!(k.future, 1);
    assert_eq!(k.certified + k.uncertified, 18);
}

#[test]
fn ignore_policy_treats_older_arrivals_as_loss() {
    let d = design();
    let s = ControllerSettings::default().older_arrivals(OlderArrivalPolicy::Ignore);
    let mut c = Ctl::new(&d, s).unwrap();
    c.step(&d, 5, [meas(5, [0.0, 2.5])]);
    let o = c.step(&d, 6, [meas(4, [0.2, 0.1])]);
    assert_eq!(o.loss, Some(LossCause::NoPacket));
    assert_eq!(o.branch, Branch::S1_2_2);
    assert_eq!(o.command.unwrap().stamp, 5);
    assert_eq!(o.arrivals.older_than_buffer, 1);
    // A duplicate of x_{-1} is ignored too.
    let o = c.step(&d, 7, [meas(5, [0.0, 2.5])]);
    assert_eq!(o.branch, Branch::S1_2_2);
    assert_eq!(o.arrivals.duplicates, 1);
}

#[test]
fn solver_fallback_is_uncertified_but_admissible() {
    // With |u| <= 0.05 the state (0.8, 0) in T_1^IOD cannot reach T_0^IOD: the SOCP
    // has no strictly feasible start; its fallback K_1 x projected into U is sent.
    let d = design_with(0.05);
    let mut c = Ctl::new(&d, ControllerSettings::default()).unwrap();
    let o = c.step(&d, 1, [meas(1, [0.8, 0.0])]);
    assert_eq!(o.branch, Branch::S1_1_3_1b);
    assert!(has(&o, Reason::SolverFallback) && !o.certified);
    assert_ne!(o.socp.unwrap().status, SocpStatus::Solved);
    for v in o.command.unwrap().u() {
        assert!(v.abs() <= 0.05 + 1e-15);
    }
}

fn has_f32(o: &ControllerOutcome<f32, 2>, r: Reason) -> bool {
    o.reasons.contains(r)
}

/// The same branches in f32 (the state machines are generic over the scalar). The f32
/// solver converges on these instances (`socp_solves_controller_instances`), so every
/// SOCP here must be `Solved` and its command certified.
#[test]
fn controller_in_f32() {
    let d = design_g::<f32>(U_MAX);
    let mut c = Controller::<f32, 2, 2, 2>::new(&d, ControllerSettings::default()).unwrap();
    let m = |t: u32, x: [f32; 2]| Measurement::<f32, 2>::new(t, &x).unwrap();
    let solved_f32 = |o: &ControllerOutcome<f32, 2>| {
        let rep = o.socp.expect("an SOCP report");
        assert_eq!(rep.status, SocpStatus::Solved, "f32 solver: {o:?}");
        assert!(!has_f32(o, Reason::SolverFallback), "{o:?}");
        assert!(o.certified, "{o:?}");
    };
    let o = c.step(&d, 1, [m(1, [0.2, 0.1])]);
    assert_eq!((o.branch, o.certified), (Branch::S1_1_3_1a, true));
    let o = c.step(&d, 2, [m(2, [0.8, 0.3])]);
    assert_eq!(o.branch, Branch::S1_1_3_1b);
    solved_f32(&o);
    let u = o.command.unwrap();
    let s = (0..2)
        .map(|j| {
            pnorm(
                IOD_AXES[0],
                j,
                &[0.8, 0.3],
                &[u.u()[0] as f64, u.u()[1] as f64],
            )
        })
        .fold(0.0, f64::max);
    assert!(s <= 1.0 - R + 1e-5, "s = {s}");
    // DD, i > 0 (the box is active at this optimum: see `f32_socp_with_active_box`).
    let o = c.step(&d, 3, [m(3, [0.0, 2.5])]);
    assert_eq!(o.branch, Branch::S1_1_3_2b);
    solved_f32(&o);
    assert!(o.command.unwrap().u().iter().all(|v| v.abs() <= 2.0));
    let o = c.step(&d, 4, []);
    assert_eq!((o.branch, o.certified), (Branch::S1_2_2, true));
    c.step(&d, 5, [m(5, [0.2, 0.1])]);
    let o = c.step(&d, 6, []);
    assert_eq!(o.branch, Branch::S1_2_1_1, "{o:?}");
    solved_f32(&o);
}

/// The solver converges on every SOCP instance the scripted scenario produces (f64 and
/// f32): 1.1.3.1b, 1.1.3.2b, and 1.2.1.1 at two ages. Independent check of optimality by
/// grid search (f64). Separate from the branch logic, so that a solver regression shows
/// up here by name.
#[test]
fn socp_solves_controller_instances() {
    let cases: [(u32, [f64; 2]); 3] = [(1, [0.8, 0.3]), (1, [0.0, 2.5]), (1, [0.2, 0.1])];
    let mut failures = Vec::new();
    // How many SOCPs of each kind were checked: the assertions below sit in branches, so
    // the test also asserts that each branch was reached (it must not pass vacuously).
    let (mut f64_direct, mut f64_resend, mut f32_direct, mut f32_resend) = (0, 0, 0, 0);
    for (k, (stamp, x)) in cases.iter().enumerate() {
        let d = design();
        let mut c = Ctl::new(&d, ControllerSettings::default()).unwrap();
        let o = c.step(&d, *stamp, [meas(*stamp, *x)]);
        if let Some(rep) = o.socp {
            f64_direct += 1;
            if rep.status != SocpStatus::Solved {
                failures.push(format!("f64 case {k}: {:?}", rep));
            } else {
                assert_socp_optimal(&o, x, 1.0);
            }
        }
        // 1.2.1.1 from the same state when it lies in T_0, at ages 2 and 3.
        for lost in 1..=2u32 {
            let o = c.step(&d, stamp + lost, []);
            if o.branch == Branch::S1_2_1_1 {
                f64_resend += 1;
                let rep = o.socp.unwrap();
                if rep.status != SocpStatus::Solved {
                    failures.push(format!("f64 case {k} 1.2.1.1 age {:?}: {:?}", o.age, rep));
                } else {
                    let h_d = d.family(d.t_sup.family).certified_delay_margin as f64;
                    assert_socp_optimal(&o, x, o.age.unwrap() as f64 / h_d);
                }
            }
        }
        let df = design_g::<f32>(U_MAX);
        let mut cf = Controller::<f32, 2, 2, 2>::new(&df, ControllerSettings::default()).unwrap();
        let xf = [x[0] as f32, x[1] as f32];
        let o = cf.step(&df, *stamp, [Measurement::new(*stamp, &xf).unwrap()]);
        if let Some(rep) = o.socp {
            f32_direct += 1;
            if rep.status != SocpStatus::Solved {
                failures.push(format!("f32 case {k}: {:?}", rep));
            }
        }
        let o = cf.step(&df, stamp + 1, []);
        if o.branch == Branch::S1_2_1_1 {
            f32_resend += 1;
            if o.socp.unwrap().status != SocpStatus::Solved {
                failures.push(format!("f32 case {k} 1.2.1.1: {:?}", o.socp.unwrap()));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "solver did not converge:\n{}",
        failures.join("\n")
    );
    // Cases 0 and 1 lie in T_i, i > 0 (an SOCP each); case 2 lies in T_0^IOD, so only
    // it reaches 1.2.1.1 (at ages 2 and 3 in f64, age 2 in f32).
    assert_eq!(
        (f64_direct, f64_resend, f32_direct, f32_resend),
        (2, 2, 2, 1),
        "SOCP instances reached (f64 direct, f64 1.2.1.1, f32 direct, f32 1.2.1.1)"
    );
}

/// Found while writing these tests: an earlier f32 solver stopped at `MaxIter` when the
/// input box is active at the optimum (x = (0, 2.5), target T_1^DD, optimum u_2 = -2),
/// where f64 solved it. Regression test for the solver.
#[test]
fn f32_socp_with_active_box() {
    let d = design_g::<f32>(U_MAX);
    let mut c = Controller::<f32, 2, 2, 2>::new(&d, ControllerSettings::default()).unwrap();
    let o = c.step(&d, 3, [Measurement::new(3, &[0.0f32, 2.5]).unwrap()]);
    assert_eq!(o.socp.unwrap().status, SocpStatus::Solved, "{o:?}");
}

/// Found while writing these tests: a degenerate instance whose optimum is `s = 0` (both
/// vertices map x = (0.8, 0) to the same point, which U can cancel exactly); an earlier
/// solver stopped at `MaxIter` on it. Regression test for the solver (`socp.rs`).
#[test]
fn degenerate_zero_optimum() {
    let d = design();
    let mut c = Ctl::new(&d, ControllerSettings::default()).unwrap();
    let o = c.step(&d, 2, [meas(2, [0.8, 0.0])]);
    assert_eq!(o.branch, Branch::S1_1_3_1b);
    assert_socp_optimal(&o, &[0.8, 0.0], 1.0);
}

#[test]
fn design_without_sets_is_rejected() {
    let d = D::new(2, 2, 2, InputBound::Box { u_max: [1.0; 2] }).unwrap();
    assert!(Ctl::new(&d, ControllerSettings::default()).is_err());
    // A step with a different (here: empty) design is a counted no-op, never a panic.
    let good = design();
    let mut c = Ctl::new(&good, ControllerSettings::default()).unwrap();
    let o = c.step(&d, 1, [meas(1, [0.2, 0.1])]);
    assert!(has(&o, Reason::DesignMismatch) && o.command.is_none());
    assert_eq!(c.counters().reason(Reason::DesignMismatch), 1);
}

fn cmd(stamp: u32, u: [f64; 2]) -> Arrived<f64, 2> {
    Arrived::from(Command::new(stamp, &u).unwrap())
}

fn cmd_seq(stamp: u32, seq: u32, u: [f64; 2]) -> Arrived<f64, 2> {
    Arrived {
        cmd: Command::new(stamp, &u).unwrap(),
        seq: Some(seq),
    }
}

#[test]
fn actuator_every_branch() {
    for policy in [ApplyPolicy::Newest, ApplyPolicy::Paper] {
        let mut a = Actuator::<f64, 2>::new(2, ActuatorSettings::default().apply(policy)).unwrap();
        let mut u = [9.0; 2];

        // Before any command: zero.
        let o = a.step(0, [], &mut u);
        assert_eq!(o.branch, ActuatorBranch::S1_2_Zero);
        assert_eq!(o.branch.step_label(), "1.2.zero");
        assert_eq!(u, [0.0, 0.0]);
        assert_eq!(o.applied_stamp, None);

        // 1.1.1 apply, 1.1.2 store.
        let o = a.step(1, [cmd(1, [0.1, 0.2])], &mut u);
        assert_eq!((o.branch, o.stored), (ActuatorBranch::S1_1, true));
        assert_eq!(o.branch.step_label(), "1.1");
        assert_eq!(u, [0.1, 0.2]);

        // 1.2: nothing arrived: apply u_{-1}^R.
        let o = a.step(2, [], &mut u);
        assert_eq!(o.branch, ActuatorBranch::S1_2);
        assert_eq!(u, [0.1, 0.2]);
        assert_eq!((o.applied_stamp, o.applied_age), (Some(1), Some(1)));

        // Two in one sample: the newest is applied and stored, the other is counted.
        let o = a.step(3, [cmd(3, [0.3, 0.3]), cmd(2, [0.5, 0.5])], &mut u);
        assert_eq!(
            (o.branch, o.stored, o.superseded),
            (ActuatorBranch::S1_1, true, 1)
        );
        assert_eq!(u, [0.3, 0.3]);

        // A reordered older packet: the paper applies it (kept stored: t_u not newer);
        // the default policy holds u_{-1}^R.
        let o = a.step(4, [cmd(2, [0.5, 0.5])], &mut u);
        assert_eq!(o.older_than_stored, 1);
        assert!(!o.stored);
        match policy {
            ApplyPolicy::Paper => {
                assert_eq!(o.branch, ActuatorBranch::S1_1);
                assert!(o.applied_older);
                assert_eq!(u, [0.5, 0.5]);
            }
            ApplyPolicy::Newest => {
                assert_eq!(o.branch, ActuatorBranch::S1_2);
                assert!(!o.applied_older);
                assert_eq!(u, [0.3, 0.3]);
            }
        }
        assert_eq!(a.stored().unwrap().stamp, 3);

        // A duplicate of u_{-1}^R: applied, not re-stored, counted.
        let o = a.step(5, [cmd(3, [0.3, 0.3])], &mut u);
        assert_eq!(
            (o.branch, o.stored, o.duplicates),
            (ActuatorBranch::S1_1, false, 1)
        );
        assert_eq!(u, [0.3, 0.3]);

        // Same t_u, later issue time in the header sequence (1.2.1.1 after 1.1.3):
        // stored; an older sequence is not.
        let o = a.step(6, [cmd_seq(3, 6, [0.4, 0.4])], &mut u);
        assert!(o.stored);
        assert_eq!(u, [0.4, 0.4]);
        let o = a.step(7, [cmd_seq(3, 5, [0.6, 0.6])], &mut u);
        assert!(!o.stored && o.older_than_stored == 1);

        // Stamps from the future and wrong dimensions are rejected: hold.
        let bad_dim = Arrived::from(Command::<f64, 2>::new(8, &[0.7]).unwrap());
        let o = a.step(8, [cmd(20, [0.9, 0.9]), bad_dim], &mut u);
        assert_eq!(
            (o.branch, o.future, o.bad_dimension),
            (ActuatorBranch::S1_2, 1, 1)
        );
        assert_eq!(a.stored().unwrap().u[..2], [0.4, 0.4]);

        let k = a.counters();
        assert_eq!(k.steps, 9);
        assert_eq!(k.zero, 1);
        assert_eq!(k.applied_fresh + k.held + k.zero, 9);
        // Paper: the reordered packet at t = 4 and the older sequence at t = 7 applied.
        assert_eq!(k.applied_older, 2 * (policy == ApplyPolicy::Paper) as u64);
        assert_eq!(k.older_than_stored, 2);
    }
}

/// Sensor -> controller -> actuator through the codec, with a corrupted datagram.
#[test]
fn loop_through_the_codec() {
    let d = design();
    let mut s = Sensor::<f64, 2>::new(2, EncodeOptions::default()).unwrap();
    let mut c = Ctl::new(&d, ControllerSettings::default()).unwrap();
    let mut a = Actuator::<f64, 2>::new(2, ActuatorSettings::default()).unwrap();
    let mut mbuf = [0u8; 64];
    let len = s.measure_into(1, &[0.8, 0.0], &NoAuth, &mut mbuf).unwrap();
    let good = mbuf[..len].to_vec();
    let mut bad = good.clone();
    bad[0] = 0x00;
    let mut cbuf = [0u8; 64];
    let (o, clen) = c.step_datagrams(&d, 1, &[bad, good], &NoAuth, &mut cbuf);
    assert_eq!(o.branch, Branch::S1_1_3_1b);
    assert_eq!(o.arrivals.undecodable, 1);
    assert_eq!(
        o.arrivals.rejections().collect::<Vec<_>>(),
        vec![("bad_magic", 1)]
    );
    assert_eq!(
        c.counters()
            .decode_reject(netmpc_core::codec::DecodeError::BadMagic),
        1
    );
    // 4 header + 4 sequence + 96-bit payload.
    assert_eq!(clen, 4 + 4 + 12);
    let mut u = [0.0; 2];
    let ao = a.step_datagrams(2, &[&cbuf[..clen]], &NoAuth, &mut u);
    assert_eq!(ao.branch, ActuatorBranch::S1_1);
    let sent = o.command.unwrap();
    assert!((u[0] - sent.u()[0]).abs() < 1e-6 && (u[1] - sent.u()[1]).abs() < 1e-6);
    assert_eq!(a.stored().unwrap().seq, Some(1));
    // The paper's 96-bit command without the sequence.
    let mut plain = [0u8; 64];
    let l = encode_command(&sent, &EncodeOptions::default(), &NoAuth, &mut plain).unwrap();
    assert_eq!(l, 16);
    // Rejections at the actuator are counted too.
    let ao = a.step_datagrams(3, &[&plain[..3]], &NoAuth, &mut u);
    assert_eq!((ao.branch, ao.undecodable), (ActuatorBranch::S1_2, 1));
    assert_eq!(ao.rejections().collect::<Vec<_>>(), vec![("too_short", 1)]);
    let _ = Reasons::NONE;
}

#[test]
fn memory_figures() {
    use netmpc_core::design::RobotDesign;
    // The paper's buffers: one command at the actuator; x_{-1}, u_{-1}^C at the controller.
    assert!(Actuator::<f32, 2>::buffer_bytes() <= 4 * 2 + 4 + 8 + 4);
    println!(
        "actuator state f32 {} f64 {}; buffer f32 {} f64 {}",
        Actuator::<f32, 2>::state_bytes(),
        Actuator::<f64, 2>::state_bytes(),
        Actuator::<f32, 2>::buffer_bytes(),
        Actuator::<f64, 2>::buffer_bytes()
    );
    println!(
        "controller (robot 5,2,16) state f32 {} f64 {}; buffer f32 {} f64 {}",
        Controller::<f32, 5, 2, 16>::state_bytes(),
        Controller::<f64, 5, 2, 16>::state_bytes(),
        Controller::<f32, 5, 2, 16>::buffer_bytes(),
        Controller::<f64, 5, 2, 16>::buffer_bytes()
    );
    println!(
        "sensor f32 {} f64 {}; counters controller {} actuator {}",
        Sensor::<f32, 5>::state_bytes(),
        Sensor::<f64, 5>::state_bytes(),
        core::mem::size_of::<netmpc_core::outcome::ControllerCounters>(),
        core::mem::size_of::<netmpc_core::outcome::ActuatorCounters>()
    );
    println!(
        "robot design f32 {} f64 {}",
        RobotDesign::<f32>::storage_bytes(),
        RobotDesign::<f64>::storage_bytes()
    );
}

mod random_scripts {
    //! Random packet scripts: the state machines never panic, every command is in U, the
    //! stored stamps never go back, and the outcome is self-consistent.
    use super::*;
    use netmpc_core::codec::stamp_newer;
    use proptest::prelude::*;

    #[derive(Clone, Debug)]
    struct Sample {
        /// (stamp lag behind t, state) of each arrival
        arrivals: Vec<(u32, [f64; 2])>,
        junk: Vec<Vec<u8>>,
    }

    fn sample() -> impl Strategy<Value = Sample> {
        let state = prop_oneof![
            (-0.6f64..0.6, -0.6f64..0.6).prop_map(|(a, b)| [a, b]),
            (-4.5f64..4.5, -3.5f64..3.5).prop_map(|(a, b)| [a, b]),
            (-1e3f64..1e3, -1e3f64..1e3).prop_map(|(a, b)| [a, b]),
        ];
        (
            proptest::collection::vec((0u32..10, state), 0..4),
            proptest::collection::vec(proptest::collection::vec(any::<u8>(), 0..24), 0..2),
        )
            .prop_map(|(arrivals, junk)| Sample { arrivals, junk })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn scripts_are_safe(script in proptest::collection::vec(sample(), 1..40), paper in any::<bool>()) {
            let d = design();
            let mut c = Ctl::new(&d, ControllerSettings::default()).unwrap();
            let policy = if paper { ApplyPolicy::Paper } else { ApplyPolicy::Newest };
            let mut a = Actuator::<f64, 2>::new(2, ActuatorSettings::default().apply(policy)).unwrap();
            let mut last_buf: Option<u32> = None;
            let mut last_act: Option<u32> = None;
            let mut cbuf = [0u8; 64];
            for (k, s) in script.iter().enumerate() {
                let t = 100 + k as u32;
                let mut dgrams: Vec<Vec<u8>> = s.junk.clone();
                for (lag, x) in &s.arrivals {
                    let mut b = [0u8; 64];
                    let m = Measurement::<f64, 2>::new(t.wrapping_sub(*lag), x).unwrap();
                    let len = netmpc_core::codec::encode_measurement(
                        &m, &EncodeOptions::default(), &NoAuth, &mut b).unwrap();
                    dgrams.push(b[..len].to_vec());
                }
                let (o, len) = c.step_datagrams(&d, t, &dgrams, &NoAuth, &mut cbuf);
                prop_assert_eq!(o.certified, o.command.is_some() && o.reasons.is_empty());
                prop_assert_eq!(o.command.is_some(), len > 0);
                if let Some(cmd) = o.command {
                    prop_assert!(cmd.u().iter().all(|v| v.abs() <= U_MAX + 1e-12), "{:?}", o);
                }
                if let Some(b) = c.buffer() {
                    if let Some(prev) = last_buf {
                        prop_assert!(b.stamp == prev || stamp_newer(b.stamp, prev));
                    }
                    last_buf = Some(b.stamp);
                }
                let mut u = [0.0; 2];
                let ao = a.step_datagrams(t, &[&cbuf[..len]], &NoAuth, &mut u);
                prop_assert!(u.iter().all(|v| v.abs() <= U_MAX + 1e-12));
                if let Some(st) = a.stored() {
                    if let Some(prev) = last_act {
                        prop_assert!(st.stamp == prev || stamp_newer(st.stamp, prev));
                    }
                    last_act = Some(st.stamp);
                }
                prop_assert_eq!(ao.applied_stamp.is_none(), ao.branch == ActuatorBranch::S1_2_Zero);
            }
            prop_assert_eq!(c.counters().steps, script.len() as u64);
        }
    }
}

/// A command is certified only by claims the design certified (issue 17): the same
/// states and ages as in `controller_every_branch`, with the IOD family marked as not
/// certified by the design (e.g. the `free` increment model), give uncertified IOD
/// commands with `ClaimNotCertified`, while the DD family still certifies; a 1.2.1.1
/// command to a `T_sup` of an uncertified family is uncertified too.
#[test]
fn commands_of_an_uncertified_family_are_never_certified() {
    let mut d = design();
    d.family_mut(Family::Iod).claims_certified = false;
    let mut c = Ctl::new(&d, ControllerSettings::default()).unwrap();
    // x in T_0^IOD: 1.1.3.1a with the IOD law.
    let o = c.step(&d, 1, [meas(1, [0.2, 0.1])]);
    assert_eq!(o.branch, Branch::S1_1_3_1a);
    assert!(!o.certified && has(&o, Reason::ClaimNotCertified), "{o:?}");
    // x in T_1^IOD \ T_0^IOD: 1.1.3.1b, the SOCP still solves, still uncertified.
    let o = c.step(&d, 2, [meas(2, [0.8, 0.3])]);
    assert_eq!(o.branch, Branch::S1_1_3_1b);
    assert_eq!(o.socp.unwrap().status, SocpStatus::Solved);
    assert!(!o.certified && has(&o, Reason::ClaimNotCertified), "{o:?}");
    // Outside IOD, inside DD: certified as before.
    let o = c.step(&d, 3, [meas(3, [2.9, 0.1])]);
    assert_eq!(o.selection.family(), Some(Family::Dd), "{o:?}");
    assert!(o.certified, "{o:?}");
    assert_eq!(c.counters().reasons[Reason::ClaimNotCertified.index()], 2);

    // T_sup's family (DD here) not certified: 1.2.1.1 is uncertified.
    let mut d = design();
    d.family_mut(Family::Dd).claims_certified = false;
    let mut c = Ctl::new(&d, ControllerSettings::default()).unwrap();
    let o = c.step(&d, 1, [meas(1, [0.2, 0.1])]);
    assert!(o.certified, "IOD still certified: {o:?}");
    let o = c.step(&d, 2, []);
    assert_eq!(o.branch, Branch::S1_2_1_1);
    assert!(!o.certified && has(&o, Reason::ClaimNotCertified), "{o:?}");
}
