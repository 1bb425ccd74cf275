//! The countdown controller on an LK window sequence as a controller role
//! (docs/online.md, "Window countdown controller"): the `netmpc-core`
//! [`WindowController`] with the design's [`WindowDesign`], the NCS-MPC sensor with the
//! applied-input report, and the NCS-MPC actuator with fixed playback at `d`.
//!
//! The report: branch `w.speculative` / `w.countdown` / `w.idle`, family `"dd.window"`, the
//! gain index `iota` of the application slot, `certified`, and in `rejected` one
//! `uncertified:<reason>` per reason, `window_break:<cause>` when the chain broke and
//! `window_confirmed` when a complete window confirmed the schedule.
use crate::ncs_roles::{
    actuator_role, uncertified_key, NcsError, NcsOptions, NcsSensor, Precision, MAX_DATAGRAM,
    WINDOW_SCHEME,
};
use crate::roles::{ControllerReport, ControllerRole, Scheme, Tick, WindowClaim};
use netmpc_artifact::artifact::DesignArtifact;
use netmpc_artifact::window_core::{load_window, WindowLoadError};
use netmpc_core::auth::NoAuth;
use netmpc_core::codec::EncodeOptions;
use netmpc_core::controller::window::{BreakCause, WindowController, WindowSettings};
use netmpc_core::design::Float;
use netmpc_core::sensor::Sensor;
use netmpc_core::window::WindowDesign;
use std::sync::Arc;
use std::time::Instant;

/// The countdown controller role.
pub struct WindowControllerRole<
    T: Float,
    const NX: usize,
    const NU: usize,
    const NZ: usize,
    const NW: usize,
> {
    design: Arc<WindowDesign<T, NX, NU, NZ, NW>>,
    ctl: WindowController<T, NX, NU>,
    buf: [u8; MAX_DATAGRAM],
}

fn break_key(b: BreakCause) -> &'static str {
    match b {
        BreakCause::CheckFailed => "window_break:check_failed",
        BreakCause::OffSchedule => "window_break:off_schedule",
        BreakCause::ReportMissing => "window_break:report_missing",
        BreakCause::AgeBeyondMargin => "window_break:age_beyond_margin",
        BreakCause::MonitorViolation => "window_break:monitor_violation",
    }
}

impl<
        T: Float + Send + Sync,
        const NX: usize,
        const NU: usize,
        const NZ: usize,
        const NW: usize,
    > ControllerRole for WindowControllerRole<T, NX, NU, NZ, NW>
{
    fn step(&mut self, t: Tick, arrived: &[Vec<u8>], out: &mut Vec<u8>) -> ControllerReport {
        out.clear();
        let start = Instant::now();
        let (o, len) =
            self.ctl
                .step_datagrams(&*self.design, t as u32, arrived, &NoAuth, &mut self.buf);
        let solve_ns = start.elapsed().as_nanos() as u64;
        out.extend_from_slice(&self.buf[..len]);
        let mut rejected: Vec<(&'static str, u32)> = o
            .arrivals
            .rejections()
            .chain([
                ("duplicates", o.arrivals.duplicates),
                ("older_than_buffer", o.arrivals.older_than_buffer),
            ])
            .filter(|(_, k)| *k > 0)
            .collect();
        for r in o.reasons.iter() {
            rejected.push((uncertified_key(r.as_str()), 1));
        }
        if let Some(b) = o.broke {
            rejected.push((break_key(b), 1));
        }
        if o.confirmed_now {
            rejected.push(("window_confirmed", 1));
        }
        ControllerReport {
            branch: o.branch.step_label(),
            family: o.index.map(|_| "dd.window"),
            index: o.index,
            certified: o.certified,
            solve_ns,
            infeasible: false,
            rejected,
            window: match (o.index, o.sample, o.command) {
                (Some(index), Some(sample), Some(_)) => Some(WindowClaim {
                    slot: o.slot as Tick,
                    issued: o.issued_at as Tick,
                    index,
                    sample: sample as Tick,
                    anchor: o.anchor.zip(o.anchor_index).map(|(a, i)| (a as Tick, i)),
                    margin: self.design.margin.min(self.design.h() as u32) as Tick,
                    certified: o.certified,
                }),
                _ => None,
            },
        }
    }
    fn state_bytes(&self) -> usize {
        WindowController::<T, NX, NU>::state_bytes()
    }
}

fn build<T, const NX: usize, const NU: usize, const NZ: usize, const NW: usize>(
    a: &DesignArtifact,
    opts: NcsOptions,
) -> Result<Scheme, NcsError>
where
    T: Float + Send + Sync + 'static,
{
    let design: Arc<WindowDesign<T, NX, NU, NZ, NW>> =
        Arc::from(load_window::<T, NX, NU, NZ, NW>(a).map_err(|e| match e {
            WindowLoadError::Core(c) => NcsError::Load(c),
            other => NcsError::Window(other.to_string()),
        })?);
    let Some(d) = opts.playback_delay() else {
        return Err(NcsError::Window(
            "needs fixed playback at the actuator (delivery = \"playback\"), not last_seen".into(),
        ));
    };
    let settings = WindowSettings::default().playback(d).wire(opts.wire);
    let ctl =
        WindowController::new(&*design, settings).map_err(|e| NcsError::Window(e.to_string()))?;
    let (n, m) = (design.n(), design.m());
    let sensor = Sensor::<T, NX>::new(n, EncodeOptions::default().width(opts.wire))
        .map_err(|e| NcsError::Dimension(format!("sensor: {e:?}")))?;
    Ok(Scheme {
        name: WINDOW_SCHEME.into(),
        sensor: Box::new(NcsSensor {
            sensor,
            x: [T::zero(); NX],
            buf: [0; MAX_DATAGRAM],
            report_applied: true,
            applied: None,
            encode_failures: 0,
        }),
        controller: Box::new(WindowControllerRole {
            design,
            ctl,
            buf: [0; MAX_DATAGRAM],
        }),
        actuator: actuator_role::<T, NU>(m, Some(d))?,
    })
}

/// The countdown scheme for a design with an LK window sequence: capacity `n <= 5`,
/// `m <= 2`, `n (h + 1) <= 20`, `N + 1 <= 33` when it fits (the robot), else `n <= 8`,
/// `m <= 4`, `n (h + 1) <= 32`, `N + 1 <= 33`.
pub fn window_scheme(a: &DesignArtifact, opts: NcsOptions) -> Result<Scheme, NcsError> {
    let n = a.model.vertices.first().map_or(0, |v| v.phi.nrows());
    let m = a.model.vertices.first().map_or(0, |v| v.g.ncols());
    let h = a.dd.window.as_ref().map_or(0, |w| w.h as usize);
    let small = n <= 5 && m <= 2 && n * (h + 1) <= 20;
    match (opts.precision, small) {
        (Precision::F64, true) => build::<f64, 5, 2, 20, 33>(a, opts),
        (Precision::F32, true) => build::<f32, 5, 2, 20, 33>(a, opts),
        (Precision::F64, false) => build::<f64, 8, 4, 32, 33>(a, opts),
        (Precision::F32, false) => build::<f32, 8, 4, 32, 33>(a, opts),
    }
}
