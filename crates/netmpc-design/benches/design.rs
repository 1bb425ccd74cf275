//! Timing of the full offline design (a plain timing binary, `harness = false`).
//!
//! ```sh
//! OPENBLAS_NUM_THREADS=1 cargo bench -p netmpc-design --bench design -- [MODEL.toml] [OUT.json]
//! ```
//! Default model: `examples/robot/robot.toml`. Prints the wall time and the summary;
//! with `OUT.json`, saves the artifact (used to refresh the test fixtures).
use netmpc_design::model_file::load_model;
use netmpc_design::synth::{design, DesignSettings, Progress};
use std::path::PathBuf;

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let model_path = args
        .first()
        .map(PathBuf::from)
        // `cargo bench` runs in the crate directory: resolve relative paths against the
        // workspace root when they do not exist here.
        .map(|p| if p.exists() { p } else { root.join(p) })
        .unwrap_or_else(|| root.join("examples/robot/robot.toml"));
    let model = load_model(&model_path).expect("model loads");
    let t = std::time::Instant::now();
    let progress = |p: Progress| match p {
        Progress::Stage { name } => eprintln!("[{:7.2}s] == {name}", t.elapsed().as_secs_f64()),
        Progress::Note(s) => eprintln!("[{:7.2}s]    {s}", t.elapsed().as_secs_f64()),
        _ => {}
    };
    let out = design(&model, &DesignSettings::default(), &progress);
    let wall = t.elapsed().as_secs_f64();
    match out {
        Ok(o) => {
            println!("{}", o.summary.to_text());
            println!("design wall time: {wall:.2} s ({})", model_path.display());
            if let Some(p) = args.get(1) {
                o.artifact.save(std::path::Path::new(p)).expect("save");
                println!("wrote {p}");
            }
        }
        Err(e) => {
            println!("design failed after {wall:.2} s: {e}");
            std::process::exit(1);
        }
    }
}
