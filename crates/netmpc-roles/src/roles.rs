//! The seam between control logic and transport.
//!
//! A *scheme* (NCS-MPC, MPC-NDC) is three roles that exchange **encoded packets**:
//! - [`SensorRole`] (plant side) turns a state sample into a measurement packet;
//! - [`ControllerRole`] consumes the measurement packets that arrived during a sample and
//!   emits at most one command packet;
//! - [`ActuatorRole`] (plant side) consumes the command packets that arrived during a
//!   sample and returns the input to apply.
//!
//! A [`Transport`] moves those packets: a simulated channel in `netmpc-sim`, a UDP socket
//! (through relays) in `netmpc-net`. Both run the very same role implementations.

/// Time in integer samples since the shared epoch.
pub type Tick = u64;

/// What the controller role did in one sample.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ControllerReport {
    /// Which branch of the algorithm ran, e.g. `"1.1.3.1a"`, `"1.2.1.1"`, `"1.2.2"`.
    pub branch: &'static str,
    /// Family (`"dd"`/`"iod"`) of the selected set; `None` outside every set or when no
    /// set was selected.
    pub family: Option<&'static str>,
    /// Index of the selected set; `None` outside every set.
    pub index: Option<usize>,
    /// Whether the command is backed by the design's certificate (age within the
    /// certified margin, state inside a stored set, solver result admissible).
    pub certified: bool,
    /// Wall time of the controller's computation in this sample (ns).
    pub solve_ns: u64,
    /// An optimisation ended without an admissible optimum (fallback used).
    pub infeasible: bool,
    /// Packets that were rejected (malformed, bad tag, stale...), by reason.
    pub rejected: Vec<(&'static str, u32)>,
    /// The countdown controller's command (`None` for the other schemes and when nothing
    /// was sent).
    pub window: Option<WindowClaim>,
}

/// A countdown command and, when certified, its claim (docs/online.md, "Window countdown
/// controller"). The claim: if at every slot `s` from `anchor` to `slot` the applied
/// command has the gain index `iota(s) = max(0, anchor_index - (s - anchor))` and a sample
/// at most `margin` old at `s`, the true window at `slot` satisfies
/// `V_index(z(slot)) <= 1`. The simulator checks it on the true states.
///
/// Serialisable: the UDP controller node logs it as is (`netmpc_net::node::log`), and the
/// merge of a run checks it like the simulator.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct WindowClaim {
    /// Application slot of the command.
    pub slot: Tick,
    /// Issue time of the command.
    pub issued: Tick,
    /// Gain index `iota(slot)`.
    pub index: usize,
    /// Stamp of the sample the command applies.
    pub sample: Tick,
    /// Anchor `t_a` and `iota(t_a)` of the confirmed schedule (`None`: speculative).
    pub anchor: Option<(Tick, usize)>,
    /// The certified window margin `min(h_w, h)` (samples).
    pub margin: Tick,
    /// Whether the controller certified the command.
    pub certified: bool,
}

/// What the actuator role did in one sample.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ActuatorReport {
    /// `"1.1"` (fresh packet applied), `"1.2"` (held `u_{-1}^R`), or a scheme-specific
    /// branch such as `"ndc.element"`, `"ndc.fallback"`.
    pub branch: &'static str,
    /// Stamp of the command in force, if any.
    pub stamp: Option<Tick>,
    /// Issue time (header sequence) of the command in force, if it carried one: the
    /// applied-input report a delay-compensating sensor sends back.
    pub seq: Option<Tick>,
    /// Packets that were rejected, by reason.
    pub rejected: Vec<(&'static str, u32)>,
}

/// Plant-side sensor logic.
pub trait SensorRole: Send {
    /// Encode the measurement `x` taken at `t` into `out` (cleared first).
    fn measure(&mut self, t: Tick, x: &[f64], out: &mut Vec<u8>);
    /// The co-located actuator applied the command issued at `seq` (`None`: no command,
    /// or zero) in the sample that just ended; a sensor that reports applied inputs
    /// sends it with its next measurement. Default: ignored.
    fn note_applied(&mut self, _seq: Option<Tick>) {}
}

/// Controller logic.
pub trait ControllerRole: Send {
    /// One sample of the controller: `arrived` holds the raw datagrams received since the
    /// previous sample (possibly none, duplicated, reordered, corrupted). Writes the
    /// command datagram into `out` (cleared first; left empty when nothing is sent).
    fn step(&mut self, t: Tick, arrived: &[Vec<u8>], out: &mut Vec<u8>) -> ControllerReport;
    /// Bytes of controller state (buffers, workspace), for the memory comparison.
    fn state_bytes(&self) -> usize;
    /// Rehearse sample `t` on a copy of the state, with no new datagrams, and drop the
    /// result. Changes nothing: the next [`ControllerRole::step`] returns what it would
    /// have returned without it. The real-time controller node calls it shortly before
    /// each deadline so that the real step finds its code and data in cache (a step
    /// after a 10 ms wait is many times slower than one in a hot loop, BENCHMARKS.md,
    /// "Controller step over UDP"). Default: nothing.
    fn rehearse(&self, _t: Tick) {}
}

/// Plant-side actuator logic.
pub trait ActuatorRole: Send {
    /// One sample of the actuator: `arrived` holds the command datagrams received since
    /// the previous sample. Writes the input to apply into `u` (length m).
    fn step(&mut self, t: Tick, arrived: &[Vec<u8>], u: &mut [f64]) -> ActuatorReport;
    /// Bytes of actuator state (stored command or sequence).
    fn state_bytes(&self) -> usize;
}

/// A one-directional packet transport, polled once per sample.
pub trait Transport: Send {
    /// Hand a datagram to the transport at time `now`.
    fn send(&mut self, now: Tick, datagram: &[u8]);
    /// Every datagram delivered by time `now` and not yet received.
    fn recv(&mut self, now: Tick, into: &mut Vec<Vec<u8>>);
}

/// The three roles of one scheme.
pub struct Scheme {
    /// Name written to the summary (`"ncs-mpc"`, `"mpc-ndc"`, ...).
    pub name: String,
    pub sensor: Box<dyn SensorRole>,
    pub controller: Box<dyn ControllerRole>,
    pub actuator: Box<dyn ActuatorRole>,
}
