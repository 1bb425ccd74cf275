//! # netmpc-net
//!
//! NCS-MPC over real UDP (docs/network.md): the plant and controller nodes, the UDP
//! impairment relay, the clock-offset exchange, packet authentication (BLAKE3 keyed hash)
//! and replay protection. The nodes run the very same role implementations as the
//! simulator (`netmpc_roles::roles`), moved over a [`transport::UdpTransport`].
pub mod clock;
pub mod counters;
pub mod filter;
pub mod mac;
pub mod node;
pub mod ready;
#[cfg(feature = "plant")]
pub mod relay;
pub mod replay;
pub mod setup;
pub mod shutdown;
pub mod signed;
pub mod udp;
pub mod wait;

pub use counters::Counters;
pub use mac::{Blake3Mac, Key};
