//! Compiles the design exported by `netmpc export --lang c` (its `design.rs`) into the
//! library: `NETMPC_CAPI_DESIGN=DIR/design.rs`. Without it, the robot fixture's export
//! checked in as `crates/netmpc/tests/export/robot_f32.rs` (so the workspace builds).
//!
//! The module is `include!`d, where inner attributes and inner doc comments are not
//! allowed: they are turned into outer comments here (the crate allows the same lints).
use std::path::PathBuf;

fn main() {
    println!("cargo:rerun-if-env-changed=NETMPC_CAPI_DESIGN");
    let src = match std::env::var_os("NETMPC_CAPI_DESIGN") {
        Some(p) if PathBuf::from(&p).is_absolute() => PathBuf::from(p),
        Some(p) => {
            // Cargo runs build scripts in the package directory, not the caller's.
            eprintln!(
                "NETMPC_CAPI_DESIGN={}: give an absolute path (e.g. $PWD/DIR/design.rs)",
                PathBuf::from(p).display()
            );
            std::process::exit(1);
        }
        None => PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap())
            .join("../netmpc/tests/export/robot_f32.rs"),
    };
    println!("cargo:rerun-if-changed={}", src.display());
    let text = match std::fs::read_to_string(&src) {
        Ok(t) => t,
        Err(e) => {
            eprintln!(
                "NETMPC_CAPI_DESIGN={}: cannot read the exported design.rs: {e}",
                src.display()
            );
            std::process::exit(1);
        }
    };
    if !text.contains("pub const CONTENT_HASH") || !text.contains("pub fn design()") {
        eprintln!(
            "NETMPC_CAPI_DESIGN={}: not a design.rs written by `netmpc export` \
             (no CONTENT_HASH or design()); re-export it",
            src.display()
        );
        std::process::exit(1);
    }
    let body: String = text
        .lines()
        .map(|l| {
            if let Some(rest) = l.strip_prefix("//!") {
                format!("//{rest}\n")
            } else if l.starts_with("#![") {
                format!("// {l}\n")
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    let out = PathBuf::from(std::env::var_os("OUT_DIR").unwrap()).join("design.rs");
    if let Err(e) = std::fs::write(&out, body) {
        eprintln!("{}: {e}", out.display());
        std::process::exit(1);
    }
}
