//! The delay-compensation options shared by `run`, `node plant` and `node controller`
//! (`docs/theory.md` §8, "Delay compensation"): the flags are
//! [`netmpc_controller::compensation::CompensationArgs`] (the controller node's own binary
//! parses the same ones); a scenario's `[scheme]` is the base they override.
pub use netmpc_controller::compensation::CompensationArgs;
use netmpc_sim::ncs_roles::NcsOptions;
use netmpc_sim::scenario::Scenario;

/// Defaults, then the scenario's precision and `[scheme]` (the flags go over this with
/// [`CompensationArgs::resolve_over`]).
pub fn scenario_ncs(sc: &Scenario) -> NcsOptions {
    let mut o = NcsOptions {
        precision: sc.precision,
        ..NcsOptions::default()
    };
    sc.compensation.apply(&mut o);
    o
}
