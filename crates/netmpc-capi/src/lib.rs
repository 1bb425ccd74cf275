//! # netmpc-capi
//!
//! A C API over the `no_std` core for **one exported design** (docs/deploy.md, "The C
//! API"): `netmpc export DESIGN.json --lang c -o DIR` writes `DIR/netmpc_design.h` (dims,
//! constants, these prototypes) and `DIR/design.rs`; building this crate with
//! `NETMPC_CAPI_DESIGN=DIR/design.rs` compiles those constants in (`build.rs`), and
//! `libnetmpc_capi.a` is what a C program or firmware links.
//!
//! The design reaches the library at compile time, not through the C side: the core is
//! generic over the dimensions (`CoreDesign<T, NX, NU, NV, NS>`), so the library is
//! monomorphised for exactly the exported sizes and scalar, and the state lives in static
//! storage sized at compile time: no heap, no allocator. `netmpc_init` checks that the
//! header's content hash is the library's.
//!
//! Every entry point checks its pointers and lengths before it forms a slice and returns
//! a status code; nothing here panics (no indexing, no unwrap).
#![cfg_attr(not(feature = "std"), no_std)]
#![allow(clippy::missing_safety_doc)]

/// The exported design, compiled in (see `build.rs`).
#[allow(
    clippy::all,
    clippy::pedantic,
    clippy::excessive_precision,
    dead_code,
    unused_imports
)]
pub mod design {
    include!(concat!(env!("OUT_DIR"), "/design.rs"));
}

mod entry;
mod ffi;
mod slot;
pub mod status;

/// The `panic-halt` feature's handler (no_std builds only): halts.
#[cfg(all(not(feature = "std"), feature = "panic-halt"))]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    #[allow(clippy::empty_loop)]
    loop {}
}

pub use entry::*;
pub use ffi::*;
pub use status::Status;
