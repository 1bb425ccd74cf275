//! The delay-compensation flags shared by `run`, `node plant` and `node controller`
//! (`docs/theory.md` §8, "Delay compensation"). The plant's actuator and sensor and the
//! controller must agree on them: `netmpc run` passes the resolved values to both nodes.
use netmpc_core::predict::Compensation;
use netmpc_roles::ncs_roles::{DeliveryOption, NcsOptions};

#[derive(clap::Args, Clone, Debug, Default)]
pub struct CompensationArgs {
    /// `predict` (default: predict the state at the instant the command acts), `window`
    /// (the certified countdown on the design's LK window sequence, docs/online.md) or
    /// `none` (the paper's NCS-MPC-Algorithm as printed). Default: the scenario's.
    #[arg(long, value_parser = ["none", "predict", "window"])]
    pub compensation: Option<String>,
    /// How the controller learns when its commands act: `playback` (the actuator applies
    /// the command issued at `s` at `s + d`) or `last_seen` (the paper's actuator; the
    /// controller assumes the last reported lag). Default: the scenario's, else playback.
    #[arg(long, value_parser = ["playback", "last_seen"])]
    pub delivery: Option<String>,
    /// Playback delay `d` in samples (default 0: act on arrival).
    #[arg(long)]
    pub playback_delay: Option<u32>,
}

impl CompensationArgs {
    /// These flags over `base` (the defaults, or what a scenario's `[scheme]` sets).
    pub fn resolve_over(&self, base: NcsOptions) -> NcsOptions {
        let mut o = base;
        match self.compensation.as_deref() {
            Some("none") => o.compensation = Compensation::None,
            Some("predict") => o.compensation = Compensation::Predict,
            Some("window") => o.compensation = Compensation::Window,
            _ => {}
        }
        match self.delivery.as_deref() {
            Some("last_seen") => o.delivery = DeliveryOption::LastSeen,
            Some("playback") => o.delivery = DeliveryOption::Playback(self.playback_delay),
            _ => {
                if let (Some(d), DeliveryOption::Playback(_)) = (self.playback_delay, o.delivery) {
                    o.delivery = DeliveryOption::Playback(Some(d));
                }
            }
        }
        o
    }

    /// Command-line flags that reproduce `o` exactly (for the nodes `run` spawns).
    pub fn flags(o: &NcsOptions) -> Vec<String> {
        let mut v = vec!["--compensation".into(), o.compensation.as_str().into()];
        match o.delivery {
            DeliveryOption::LastSeen => v.extend(["--delivery".into(), "last_seen".into()]),
            DeliveryOption::Playback(d) => {
                v.extend(["--delivery".into(), "playback".into()]);
                if let Some(d) = d {
                    v.extend(["--playback-delay".into(), d.to_string()]);
                }
            }
        }
        v
    }
}
