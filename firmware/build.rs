//! Puts `memory.x` on the linker path (cortex-m-rt's `link.x` includes it) and embeds the
//! recorded packet sequence: `NETMPC_REPLAY=FILE` (a replay file written by `netmpc`'s
//! example `export_replay`; see scripts/test-firmware).
use std::path::PathBuf;

fn main() {
    let out = PathBuf::from(std::env::var_os("OUT_DIR").unwrap());
    std::fs::copy("memory.x", out.join("memory.x")).unwrap();
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");
    println!("cargo:rerun-if-env-changed=NETMPC_REPLAY");
    let Some(replay) = std::env::var_os("NETMPC_REPLAY") else {
        eprintln!("NETMPC_REPLAY is not set: the replay file to embed (scripts/test-firmware)");
        std::process::exit(1);
    };
    println!(
        "cargo:rerun-if-changed={}",
        PathBuf::from(&replay).display()
    );
    if let Err(e) = std::fs::copy(&replay, out.join("replay.bin")) {
        eprintln!("NETMPC_REPLAY={}: {e}", PathBuf::from(&replay).display());
        std::process::exit(1);
    }
}
