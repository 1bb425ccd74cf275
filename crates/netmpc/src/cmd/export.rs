//! `netmpc export DESIGN.json --lang rust|c [--precision f32|f64] -o DIR`: the design as
//! constants for the `no_std` core (docs/deploy.md, "Exporting a design" and "The C
//! API"; `netmpc_artifact::export`, `netmpc_artifact::export_c`). Writes `DIR/design.rs`;
//! with `--lang c` also `DIR/netmpc_design.h`, `DIR/example.c` and `DIR/README.md`. The
//! design is verified at load like in every other command.
use anyhow::Context;
use netmpc_artifact::export::{rust_module, ExportPrecision};
use netmpc_artifact::export_c::{c_header, c_readme, EXAMPLE_C};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// The design artifact (`DESIGN.json`).
    pub design: PathBuf,
    /// Target language: `rust` (the module for the core) or `c` (the module for the
    /// `netmpc-capi` staticlib, the header, an example program and a README).
    #[arg(long, default_value = "rust", value_parser = ["rust", "c"])]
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
    let hash = &d.record.content_hash;
    let cannot = || format!("{}: cannot export", a.design.display());
    let mut files = vec![(
        "design.rs",
        rust_module(&d.artifact, p, &name, hash).with_context(cannot)?,
    )];
    if a.lang == "c" {
        files.push((
            "netmpc_design.h",
            c_header(&d.artifact, p, &name, hash).with_context(cannot)?,
        ));
        files.push(("example.c", EXAMPLE_C.to_string()));
        files.push(("README.md", c_readme(&name, hash, p)));
    }
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    for (file, text) in &files {
        let path = a.out.join(file);
        netmpc_design::fsio::write_atomic(&path, text.as_bytes())
            .with_context(|| format!("writing {}", path.display()))?;
        outln!("{}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}
