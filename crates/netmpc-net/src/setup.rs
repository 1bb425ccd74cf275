//! Building the nodes from a design artifact and a scenario: the NCS-MPC roles of
//! `netmpc_roles::ncs_roles` (the very ones the simulator runs) wrapped by
//! [`crate::signed`], the plant of `netmpc_sim::run::build_plant`, the filter bounds from
//! the design's network record.
#[cfg(feature = "plant")]
use crate::clock::TimeBase;
use crate::filter::{FilterConfig, PacketFilter};
use crate::mac::{Blake3Mac, Key, DOMAIN_CLOCK, DOMAIN_CONTROL};
use crate::node::controller::{ControllerNode, ControllerNodeConfig};
#[cfg(feature = "plant")]
use crate::node::plant::{PlantNode, PlantNodeConfig};
use crate::signed::{Auth, SignedController};
#[cfg(feature = "plant")]
use crate::signed::{SignedActuator, SignedSensor};
use crate::udp::UdpTransport;
use netmpc_artifact::artifact::DesignArtifact;
use netmpc_core::auth::NoAuth;
use netmpc_core::codec::Kind;
use netmpc_roles::ncs_roles::{ncs_scheme, NcsOptions};
#[cfg(feature = "plant")]
use netmpc_sim::run::build_plant;
#[cfg(feature = "plant")]
use netmpc_sim::scenario::Scenario;
use std::net::SocketAddr;
#[cfg(feature = "plant")]
use std::path::PathBuf;
use std::sync::Arc;

/// Authentication of a node.
#[derive(Clone, Debug)]
pub enum AuthMode {
    /// BLAKE3 keyed MAC (domain-separated sub-keys for control and clock packets).
    Key(Key),
    /// No tag at all (`--insecure-no-auth`).
    Insecure,
}

impl AuthMode {
    /// `(control, clock)` authenticators.
    pub fn authenticators(&self) -> (Auth, Auth) {
        match self {
            AuthMode::Key(k) => (
                Arc::new(Blake3Mac::for_domain(k, DOMAIN_CONTROL)),
                Arc::new(Blake3Mac::for_domain(k, DOMAIN_CLOCK)),
            ),
            AuthMode::Insecure => (Arc::new(NoAuth), Arc::new(NoAuth)),
        }
    }
}

/// Why a node could not be built.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    #[cfg(feature = "plant")]
    #[error("{0}")]
    Run(#[from] netmpc_sim::run::RunError),
    #[error("NCS-MPC roles: {0}")]
    Ncs(#[from] netmpc_roles::ncs_roles::NcsError),
    #[error("cannot bind {addr}: {source}")]
    Bind {
        addr: SocketAddr,
        #[source]
        source: std::io::Error,
    },
    #[error("speed must be a positive number, got {0}")]
    Speed(f64),
    #[error("scenario sampling_time {scenario} s differs from the design's T_c = {design} s")]
    SamplingTime { scenario: f64, design: f64 },
}

/// Filter bounds from the design.
pub fn filter_config(a: &DesignArtifact, accept: Kind) -> FilterConfig {
    let net = &a.model.network;
    FilterConfig {
        accept,
        mati: net.mati as u64,
        tau_c_max: net.tau_c_max as u64,
        max_lead: net.mati.max(2) as u64,
    }
}

#[cfg(feature = "plant")]
/// Options of the plant node.
#[derive(Clone, Debug)]
pub struct PlantOptions {
    pub speed: f64,
    pub epoch_ns: Option<i64>,
    pub preroll_ns: i64,
    /// Override of the scenario's duration (plant seconds).
    pub duration: Option<f64>,
    /// `None`: the MATI.
    pub hold_limit: Option<u64>,
    pub seed: Option<u64>,
    pub log: Option<PathBuf>,
    /// The NCS-MPC options of the sensor and actuator (delay compensation: the applied-
    /// input report and the playback delay must match the controller's); the precision
    /// is the scenario's.
    pub ncs: NcsOptions,
}

#[cfg(feature = "plant")]
impl Default for PlantOptions {
    fn default() -> Self {
        PlantOptions {
            speed: 1.0,
            epoch_ns: None,
            preroll_ns: 1_000_000_000,
            duration: None,
            hold_limit: None,
            seed: None,
            log: None,
            ncs: NcsOptions::default(),
        }
    }
}

#[cfg(feature = "plant")]
/// Build the plant node (binds `listen`).
pub fn plant_node(
    a: &DesignArtifact,
    sc: &Scenario,
    listen: SocketAddr,
    controller: SocketAddr,
    auth: &AuthMode,
    o: &PlantOptions,
) -> Result<PlantNode, SetupError> {
    if !(o.speed.is_finite() && o.speed > 0.0) {
        return Err(SetupError::Speed(o.speed));
    }
    let tc = a.model.sampling_time;
    if let Some(s) = sc.sampling_time {
        if (s - tc).abs() > 1e-12 * tc.max(1.0) {
            return Err(SetupError::SamplingTime {
                scenario: s,
                design: tc,
            });
        }
    }
    let seed = o.seed.unwrap_or(sc.seed);
    let (plant, _x0) = build_plant(a, sc, seed, false)?;
    let opts = NcsOptions {
        precision: sc.precision,
        ..o.ncs
    };
    let scheme = ncs_scheme(a, opts)?;
    let (ctl, clk) = auth.authenticators();
    let filter = PacketFilter::new(filter_config(a, Kind::Command));
    let io = UdpTransport::bind(listen, controller, ctl.clone(), filter).map_err(|source| {
        SetupError::Bind {
            addr: listen,
            source,
        }
    })?;
    let duration = o.duration.unwrap_or(sc.duration).min(sc.duration.max(0.0));
    let steps = (duration / tc).round().max(0.0) as u64;
    let cfg = PlantNodeConfig {
        steps,
        tick_ns: TimeBase::tick_ns_for(tc, o.speed),
        epoch_ns: o.epoch_ns,
        preroll_ns: o.preroll_ns,
        hold_limit: o.hold_limit.unwrap_or(a.model.network.mati as u64),
        input_set: netmpc_sim::scenario::InputLimits::resolve(
            sc.input_limits.as_ref(),
            &a.model.input,
        )
        .set,
        escape_sets: vec![
            a.dd.sets.last().cloned().unwrap_or_default(),
            a.iod.sets.last().cloned().unwrap_or_default(),
        ]
        .into_iter()
        .filter(|p| p.nrows() > 0)
        .collect(),
        log: o.log.clone(),
    };
    Ok(PlantNode::new(
        io,
        plant,
        Box::new(SignedSensor {
            inner: scheme.sensor,
            auth: ctl.clone(),
        }),
        Box::new(SignedActuator {
            inner: scheme.actuator,
            auth: ctl,
        }),
        cfg,
        clk,
    )
    .with_disturbance(netmpc_sim::run::disturbance_for(sc, seed), tc))
}

/// Build the controller node (binds `listen`).
pub fn controller_node(
    a: &DesignArtifact,
    opts: NcsOptions,
    listen: SocketAddr,
    plant: SocketAddr,
    auth: &AuthMode,
    cfg: ControllerNodeConfig,
) -> Result<ControllerNode, SetupError> {
    let scheme = ncs_scheme(a, opts)?;
    let (ctl, clk) = auth.authenticators();
    let filter = PacketFilter::new(filter_config(a, Kind::Measurement));
    let io = UdpTransport::bind(listen, plant, ctl.clone(), filter).map_err(|source| {
        SetupError::Bind {
            addr: listen,
            source,
        }
    })?;
    Ok(ControllerNode::new(
        io,
        Box::new(SignedController {
            inner: scheme.controller,
            auth: ctl,
        }),
        cfg,
        clk,
    ))
}
