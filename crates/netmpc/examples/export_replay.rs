//! Writes the recorded packet sequence of the export round-trip checks and the host
//! controller's lines on it (docs/deploy.md, "The C API"): the reference that
//! `scripts/test-capi` (the generated `example.c` over the staticlib) and
//! `scripts/test-firmware` (the firmware under qemu) compare with, bit for bit.
//!
//! `cargo run --release -p netmpc --example export_replay -- DESIGN.json f32|f64 OUTDIR`
//! writes `OUTDIR/replay.bin` and `OUTDIR/expected.txt`. The host controller is built
//! with `load_core`, as `netmpc node controller` loads it, at the robot capacity
//! (5, 2, 16, 51).
#[path = "../tests/export/replay.rs"]
mod replay;

use netmpc_design::artifact::DesignArtifact;
use netmpc_design::to_core::load_core;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [design, precision, out] = args.as_slice() else {
        eprintln!("usage: export_replay DESIGN.json f32|f64 OUTDIR");
        return ExitCode::from(2);
    };
    match run(design, precision, out) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("export_replay: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(design: &str, precision: &str, out: &str) -> Result<(), String> {
    let text = std::fs::read_to_string(design).map_err(|e| format!("{design}: {e}"))?;
    let a: DesignArtifact = serde_json::from_str(&text).map_err(|e| format!("{design}: {e}"))?;
    let seq = replay::packets(&a, 300);
    let lines = match precision {
        "f32" => replay::lines(
            &*load_core::<f32, 5, 2, 16, 51>(&a).map_err(|e| format!("{design}: {e}"))?,
            &seq,
        ),
        "f64" => replay::lines(
            &*load_core::<f64, 5, 2, 16, 51>(&a).map_err(|e| format!("{design}: {e}"))?,
            &seq,
        ),
        p => return Err(format!("precision {p}: expected f32 or f64")),
    };
    std::fs::create_dir_all(out).map_err(|e| format!("{out}: {e}"))?;
    let w = |name: &str, b: &[u8]| {
        let p = std::path::Path::new(out).join(name);
        std::fs::write(&p, b).map_err(|e| format!("{}: {e}", p.display()))
    };
    w("replay.bin", &replay::encode(&seq))?;
    w("expected.txt", lines.as_bytes())
}
