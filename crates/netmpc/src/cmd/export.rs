//! `netmpc export DESIGN.json --lang rust [--precision f32|f64] -o DIR`: the design as
//! constants for the `no_std` core (docs/deploy.md, "Exporting a design";
//! `netmpc_artifact::export`). Writes `DIR/design.rs`; the design is verified at load like
//! in every other command.
use anyhow::Context;
use netmpc_artifact::export::{rust_module, ExportPrecision};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// The design artifact (`DESIGN.json`).
    pub design: PathBuf,
    /// Target language (only `rust` so far).
    #[arg(long, default_value = "rust", value_parser = ["rust"])]
    pub lang: String,
    /// Scalar of the exported constants and of the core that uses them.
    #[arg(long, default_value = "f32", value_parser = ["f32", "f64"])]
    pub precision: String,
    /// Output directory (created if missing).
    #[arg(short = 'o', long)]
    pub out: PathBuf,
    #[arg(long, help = super::UNVERIFIED_HELP)]
    pub unverified: bool,
}

pub fn run(a: Args) -> anyhow::Result<ExitCode> {
    let d = super::load_design(&a.design, a.unverified)?;
    let p = if a.precision == "f64" {
        ExportPrecision::F64
    } else {
        ExportPrecision::F32
    };
    let name = a
        .design
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let text = rust_module(&d.artifact, p, &name, &d.record.content_hash)
        .with_context(|| format!("{}: cannot export", a.design.display()))?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let path = a.out.join("design.rs");
    netmpc_design::fsio::write_atomic(&path, text.as_bytes())
        .with_context(|| format!("writing {}", path.display()))?;
    outln!("{}", path.display());
    Ok(ExitCode::SUCCESS)
}
