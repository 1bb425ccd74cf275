//! A terminal law is accepted only when the solver-free re-evaluation of its strict LMIs
//! holds (docs/theory.md §2, "Terminal laws", paragraph "Re-checked solutions"). On the
//! two plants below the descriptor LK solves end `almost_solved` with LK margins of -2e-6
//! to -5e-5 (AMD EPYC machine, 2026-12-25). Before the re-check the design took them and
//! failed later, at the IOD sequence's step 1, blaming the terminal set's invariance; with
//! the invariant core (§13) but without the re-check it wrote artifacts with 11 violated
//! claims each (`dd.terminal.lmi`, `iod.terminal.invariance`, ...), which these tests
//! catch. Now a design either fails at the terminal law, with an error that names the
//! step, or every claim of its artifact holds.
use netmpc_design::certify::{certify, CertifySettings};
use netmpc_design::model_file::parse_model;
use netmpc_design::synth::{design, DesignError, DesignSettings};
use std::path::Path;

/// A two-mass spring chain, 4 (stiffness, damping) vertices, Euler at 0.05 s, `mati = 6`
/// (the `synth_growth` generator; `netmpc design` of it wrote 11 violated claims).
const CHAIN: &str = r#"name = "chain"
sampling_time = 0.05
u_max = [1.0]
x_max = [1.0, 1.0, 1.0, 1.0]
[[vertex]]
phi = [[1.0, 0.05, 0.0, 0.0], [-0.1, 0.99, 0.05, 0.0], [0.0, 0.0, 1.0, 0.05], [0.05, 0.0, -0.05, 0.99]]
g = [[0.0], [0.0], [0.0], [0.05]]
[[vertex]]
phi = [[1.0, 0.05, 0.0, 0.0], [-0.1, 0.975, 0.05, 0.0], [0.0, 0.0, 1.0, 0.05], [0.05, 0.0, -0.05, 0.975]]
g = [[0.0], [0.0], [0.0], [0.05]]
[[vertex]]
phi = [[1.0, 0.05, 0.0, 0.0], [-0.3, 0.99, 0.15, 0.0], [0.0, 0.0, 1.0, 0.05], [0.15, 0.0, -0.15, 0.99]]
g = [[0.0], [0.0], [0.0], [0.05]]
[[vertex]]
phi = [[1.0, 0.05, 0.0, 0.0], [-0.3, 0.975, 0.15, 0.0], [0.0, 0.0, 1.0, 0.05], [0.15, 0.0, -0.15, 0.975]]
g = [[0.0], [0.0], [0.0], [0.05]]
[network]
mati = 6
tau_c_max = 1
[design]
horizon = 10
"#;

fn design_or_reason(text: &str, name: &str) -> Result<usize, String> {
    let model = parse_model(text, name).unwrap();
    match design(&model, &DesignSettings::default(), &|_| {}) {
        Ok(out) => {
            let rep = certify(&out.artifact, &CertifySettings::default());
            let bad: Vec<_> = rep
                .checks
                .iter()
                .filter(|c| !c.holds())
                .map(|c| c.name.clone())
                .collect();
            assert!(bad.is_empty(), "{name}: violated claims {bad:?}");
            Ok(rep.checks.len())
        }
        Err(DesignError::Step { step, reason, .. }) => Err(format!("{step}: {reason}")),
        Err(e) => panic!("{name}: not a step error: {e}"),
    }
}

#[test]
fn kothare_two_mass_designs_soundly_or_says_why_not() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/benchmarks/kothare_two_mass.toml");
    let text = std::fs::read_to_string(p).unwrap();
    match design_or_reason(&text, "kothare_two_mass.toml") {
        Ok(n) => eprintln!("kothare_two_mass: designs, {n} checks hold"),
        Err(why) => {
            eprintln!("kothare_two_mass: {why}");
            assert!(why.contains("terminal synthesis"), "{why}");
        }
    }
}

#[test]
fn chain_designs_soundly_or_says_why_not() {
    match design_or_reason(CHAIN, "chain") {
        Ok(n) => eprintln!("chain: designs, {n} checks hold"),
        Err(why) => {
            eprintln!("chain: {why}");
            assert!(why.contains("terminal synthesis"), "{why}");
        }
    }
}
