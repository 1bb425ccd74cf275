//! The synthesised fixtures (`tests/fixtures/designs/*.json`, written by `netmpc design`):
//! the terminal certificates re-check, the simulations of the terminal laws find no
//! counterexample (state leaving the certified ellipsoid, input outside U, or the LK
//! functional increasing), and the stored claims agree with the re-check.
use netmpc_design::artifact::{ClaimStatus, DesignArtifact};
use netmpc_design::certify::{certify, CertifySettings};
use std::path::Path;

#[test]
fn fixtures_terminal_certificates_and_records_agree() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/designs");
    for name in ["robot.json", "textbook.json"] {
        let p = dir.join(name);
        if !p.exists() {
            eprintln!("fixture {} not present: skipped", p.display());
            continue;
        }
        let a = DesignArtifact::load(&p).expect("fixture loads");
        let r = certify(&a, &CertifySettings::default().with_samples(500));
        eprintln!(
            "{name}: {} certified, {} empirical, {} violated",
            r.count(ClaimStatus::Certified),
            r.count(ClaimStatus::Empirical),
            r.count(ClaimStatus::Violated)
        );
        for c in r.failures() {
            eprintln!("  violated {} margin {:.3e}", c.name, c.margin);
        }
        for c in r.checks.iter().filter(|c| c.name.contains(".terminal.")) {
            assert!(c.holds(), "{name}: {} {:?}: {}", c.name, c.status, c.detail);
        }
        for f in ["dd", "iod"] {
            let s = r.get(&format!("{f}.terminal.sampled")).expect("simulated");
            assert_eq!(s.status, ClaimStatus::Empirical, "{name}: {}", s.detail);
        }
        assert!(r.get("cond23").unwrap().holds() && r.get("cond24").unwrap().holds());
        let mm = r.compare_with_stored(&a.claims);
        assert!(mm.is_empty(), "{name}: stored claims disagree: {mm:#?}");
    }
}
