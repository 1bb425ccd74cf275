//! The countdown controller on an LK window sequence (`controller::window`): schedule,
//! anchoring, the report chain, its breaks and re-anchoring, on a hand-made scalar
//! sequence (n = m = 1, h = 1). The sets are not certified by anything here: these tests
//! pin the state machine; the certified behaviour on designed sequences is checked on the
//! true plant states in `netmpc-sim/tests/window_countdown.rs`.
use netmpc_core::auth::NoAuth;
use netmpc_core::codec::{decode, Expect, Measurement, Packet};
use netmpc_core::controller::window::{
    BreakCause, WindowBranch, WindowController, WindowControllerError, WindowReason, WindowSettings,
};
use netmpc_core::design::InputBound;
use netmpc_core::sensor::Sensor;
use netmpc_core::window::WindowDesign;

type W = WindowDesign<f64, 1, 1, 2, 4>;
type C = WindowController<f64, 1, 1>;

/// `M_i = diag(1, 1) / r_i^2` with radii 1, 2, 3, 4 (nested), gains `-0.1 (i + 1)`.
fn design(margin: u32, certified: bool) -> W {
    let mut w = W::new(1, 1, 1, InputBound::Box { u_max: [10.0] }).unwrap();
    for i in 0..4 {
        let r2 = ((i + 1) * (i + 1)) as f64;
        w.push(&[1.0 / r2, 0.0, 0.0, 1.0 / r2], &[-0.1 * (i + 1) as f64])
            .unwrap();
    }
    w.margin = margin;
    w.claims_certified = certified;
    w
}

fn meas(stamp: u32, x: f64, applied: Option<u32>) -> Measurement<f64, 1> {
    Measurement::new(stamp, &[x]).unwrap().with_applied(applied)
}

#[test]
fn speculates_then_anchors_on_the_first_complete_window() {
    let w = design(1, true);
    let mut c = C::new(&w, WindowSettings::default()).unwrap();
    let o = c.step(&w, 0, [meas(0, 0.5, None)]);
    assert_eq!(o.branch, WindowBranch::Speculative);
    // No complete window yet: the schedule starts from N = 3 at slot 0.
    assert_eq!(o.index, Some(3));
    assert!(!o.certified && o.reasons.contains(WindowReason::Unconfirmed));
    let cmd = o.command.unwrap();
    assert_eq!((cmd.stamp, cmd.u()[0]), (0, -0.4 * 0.5));
    // z(1) = [0.5; 0.5]: level (0.25 + 0.25)/9 at iota(1) = 2, inside: anchored at 1.
    let o = c.step(&w, 1, [meas(1, 0.5, Some(0))]);
    assert!(o.confirmed_now);
    assert_eq!(o.anchor, Some(1));
    assert_eq!(o.branch, WindowBranch::Countdown);
    assert_eq!(o.index, Some(2));
    assert!(o.certified, "{:?}", o.reasons);
    // The countdown goes on to the terminal and stays there.
    for (t, i) in [(2, 1), (3, 0), (4, 0)] {
        let o = c.step(&w, t, [meas(t, 0.4, Some(t - 1))]);
        assert_eq!((o.index, o.certified, o.broke), (Some(i), true, None));
    }
    assert_eq!(c.counters().confirmations, 1);
    assert_eq!(c.counters().certified, 4);
}

#[test]
fn an_off_schedule_report_breaks_the_chain_and_the_next_window_re_anchors() {
    let w = design(1, true);
    let mut c = C::new(&w, WindowSettings::default()).unwrap();
    c.step(&w, 0, [meas(0, 0.5, None)]);
    assert!(c.step(&w, 1, [meas(1, 0.5, Some(0))]).certified);
    assert!(c.step(&w, 2, [meas(2, 0.5, Some(1))]).certified);
    // Slot 2 applied the command issued at 1 (the one of slot 2 was lost).
    let o = c.step(&w, 3, [meas(3, 0.5, Some(1))]);
    assert_eq!(o.broke, Some(BreakCause::OffSchedule));
    // The new schedule governs the slots from 3 on; with d = 0 the window z(3) is complete
    // already, so it re-anchors in the same step (the inputs before slot 3 do not matter
    // to a claim from z(3)).
    assert!(o.confirmed_now);
    assert_eq!(o.anchor, Some(3));
    assert!(o.certified, "{:?}", o.reasons);
    let o = c.step(&w, 4, [meas(4, 0.5, Some(3))]);
    assert!(o.certified && o.broke.is_none());
    assert_eq!(c.counters().breaks[BreakCause::OffSchedule as usize], 1);
}

#[test]
fn a_report_missing_past_the_patience_breaks_the_chain() {
    let w = design(3, true);
    let s = WindowSettings::default().report_patience(2);
    let mut c = C::new(&w, s).unwrap();
    c.step(&w, 0, [meas(0, 0.5, None)]);
    assert!(c.step(&w, 1, [meas(1, 0.5, Some(0))]).certified);
    // Stamp 2 (the report of slot 1) is lost; ages 1, 2 stay within the margin 3.
    assert_eq!(c.step(&w, 2, []).broke, None);
    assert_eq!(c.step(&w, 3, [meas(3, 0.5, Some(2))]).broke, None);
    assert_eq!(c.step(&w, 4, [meas(4, 0.5, Some(3))]).broke, None);
    let o = c.step(&w, 5, [meas(5, 0.5, Some(4))]);
    assert_eq!(o.broke, Some(BreakCause::ReportMissing));
    // Re-anchored at once on z(5) (d = 0), as after any break.
    assert_eq!(o.anchor, Some(5));
    assert_eq!(c.counters().confirmations, 2);
}

#[test]
fn a_sample_older_than_the_margin_is_uncertified_and_restarts_the_schedule() {
    let w = design(1, true);
    let mut c = C::new(&w, WindowSettings::default()).unwrap();
    c.step(&w, 0, [meas(0, 0.5, None)]);
    assert!(c.step(&w, 1, [meas(1, 0.5, Some(0))]).certified);
    assert!(c.step(&w, 2, []).certified); // age 1 = margin
    let o = c.step(&w, 3, []); // age 2 > margin
    assert!(o.reasons.contains(WindowReason::AgeBeyondMargin));
    assert_eq!(o.broke, Some(BreakCause::AgeBeyondMargin));
    assert!(o.command.is_some() && !o.certified);
    assert_eq!(c.anchor(), None);
}

#[test]
fn a_failed_check_restarts_from_the_top_and_a_window_outside_every_set_never_anchors() {
    let w = design(1, true);
    let mut c = C::new(&w, WindowSettings::default()).unwrap();
    c.step(&w, 0, [meas(0, 5.0, None)]);
    let o = c.step(&w, 1, [meas(1, 5.0, Some(0))]);
    assert_eq!(o.broke, Some(BreakCause::CheckFailed));
    assert!(!o.certified);
    assert_eq!(o.index, Some(3)); // from N again
    for t in 2..6 {
        let o = c.step(&w, t, [meas(t, 5.0, Some(t - 1))]);
        assert!(!o.certified && o.anchor.is_none());
    }
    assert_eq!(c.counters().confirmations, 0);
}

#[test]
fn a_window_outside_its_scheduled_set_after_anchoring_counts_as_a_monitor_violation() {
    let w = design(1, true);
    let mut c = C::new(&w, WindowSettings::default()).unwrap();
    c.step(&w, 0, [meas(0, 0.5, None)]);
    assert!(c.step(&w, 1, [meas(1, 0.5, Some(0))]).certified);
    // iota(2) = 1 (radius 2): z(2) = [3; 0.5] is outside, contradicting the claim.
    let o = c.step(&w, 2, [meas(2, 3.0, Some(1))]);
    assert_eq!(o.broke, Some(BreakCause::MonitorViolation));
    assert!(!o.certified);
}

#[test]
fn uncertified_design_claims_keep_every_command_uncertified() {
    let w = design(1, false);
    let mut c = C::new(&w, WindowSettings::default()).unwrap();
    c.step(&w, 0, [meas(0, 0.5, None)]);
    let o = c.step(&w, 1, [meas(1, 0.5, Some(0))]);
    assert!(o.confirmed_now && !o.certified);
    assert!(o.reasons.contains(WindowReason::ClaimNotCertified));
    let w0 = design(0, true);
    let mut c = C::new(&w0, WindowSettings::default()).unwrap();
    c.step(&w0, 0, [meas(0, 0.5, None)]);
    // margin 0: age 1 at application is beyond it.
    let o = c.step(&w0, 2, [meas(1, 0.5, Some(0))]);
    assert!(o.reasons.contains(WindowReason::AgeBeyondMargin));
}

#[test]
fn playback_shifts_the_slot_and_the_report_check() {
    let w = design(2, true);
    let mut c = C::new(&w, WindowSettings::default().playback(1)).unwrap();
    let o = c.step(&w, 0, [meas(0, 0.5, None)]);
    assert_eq!((o.slot, o.age), (1, Some(1)));
    // At t = 1 the report of slot 0 (zero applied) is before the schedule: ignored.
    let o = c.step(&w, 1, [meas(1, 0.5, None)]);
    assert_eq!(o.anchor, Some(1));
    assert!(o.certified, "{:?}", o.reasons);
    // Slot 1 applied the command issued at 0 = 1 - d: on schedule.
    let o = c.step(&w, 2, [meas(2, 0.5, Some(0))]);
    assert!(o.certified && o.broke.is_none());
    let o = c.step(&w, 3, [meas(3, 0.5, Some(1))]);
    assert!(o.certified && o.broke.is_none());
    // Slot 3 applied the command issued at 1 (held): off schedule.
    let o = c.step(&w, 4, [meas(4, 0.5, Some(1))]);
    assert_eq!(o.broke, Some(BreakCause::OffSchedule));
}

#[test]
fn datagrams_round_trip_with_the_issue_time_as_sequence_and_bad_input_is_counted() {
    let w = design(1, true);
    let mut c = C::new(&w, WindowSettings::default().playback(1)).unwrap();
    let mut sensor = Sensor::<f64, 1>::new(1, Default::default()).unwrap();
    let mut buf = [0u8; 64];
    let len = sensor
        .measure_applied_into(5, &[0.25], Some(4), &NoAuth, &mut buf)
        .unwrap();
    let garbage = [0xffu8; 7];
    let (o, clen) = c.step_datagrams(&w, 5, &[&buf[..len], &garbage[..]], &NoAuth, &mut [0; 64]);
    assert_eq!(o.arrivals.received, 1);
    assert_eq!(o.arrivals.undecodable, 1);
    assert!(clen > 0);
    let mut out = [0u8; 64];
    let (_, clen) = c.step_datagrams::<2, 4, &[u8], _>(&w, 6, &[], &NoAuth, &mut out);
    match decode::<f64, 1, 1, _>(&out[..clen], &Expect::command(1), &NoAuth).unwrap() {
        Packet::Command(cmd) => assert_eq!(cmd.stamp, 5),
        p => panic!("{p:?}"),
    }
    let h = netmpc_core::codec::Header::parse(&out[..clen]).unwrap();
    assert_eq!(h.seq, Some(6));
}

#[test]
fn settings_and_design_errors_are_reported() {
    let w = design(1, true);
    assert!(matches!(
        C::new(&w, WindowSettings::default().report_patience(20)),
        Err(WindowControllerError::RingTooShort { .. })
    ));
    let empty = W::new(1, 1, 1, InputBound::Box { u_max: [1.0] }).unwrap();
    assert_eq!(
        C::new(&empty, WindowSettings::default()).err(),
        Some(WindowControllerError::EmptySequence)
    );
    // A design of other dimensions passed to step: nothing is sent.
    let other = WindowDesign::<f64, 1, 1, 2, 4>::new(1, 1, 1, InputBound::Ball { radius: 1.0 });
    let mut c = C::new(&w, WindowSettings::default()).unwrap();
    let o = c.step(&other.unwrap(), 0, [meas(0, 0.5, None)]);
    assert!(o.command.is_none() && o.reasons.contains(WindowReason::DesignMismatch));
}

#[test]
fn a_held_terminal_command_stays_certified_while_its_sample_is_young_enough() {
    let w = design(1, true);
    let mut c = C::new(&w, WindowSettings::default()).unwrap();
    c.step(&w, 0, [meas(0, 0.5, None)]);
    // Anchored at 1 with iota(1) = 2; iota(3) = iota(4) = ... = 0 (the terminal gain).
    for t in 1..=4 {
        assert!(c.step(&w, t, [meas(t, 0.4, t.checked_sub(1))]).certified);
    }
    // Slot 4 applied the command issued at 3 (K_0, sample 3: age 1 <= h_w = 1 at slot 4):
    // the certified form, the chain holds.
    let o = c.step(&w, 5, [meas(5, 0.4, Some(3))]);
    assert_eq!(o.broke, None);
    assert!(o.certified);
    // Slot 5 applied it again: its sample is 2 old at slot 5 > h_w: broken.
    let o = c.step(&w, 6, [meas(6, 0.4, Some(3))]);
    assert_eq!(o.broke, Some(BreakCause::OffSchedule));
    // A held command of another gain breaks it at once: slot 1 (iota 2) holding the
    // command of slot 0 (iota 3) after a fresh start.
    let mut c = C::new(&w, WindowSettings::default()).unwrap();
    c.step(&w, 0, [meas(0, 0.5, None)]);
    assert!(c.step(&w, 1, [meas(1, 0.5, Some(0))]).certified);
    let o = c.step(&w, 2, [meas(2, 0.5, Some(0))]);
    assert_eq!(o.broke, Some(BreakCause::OffSchedule));
}
