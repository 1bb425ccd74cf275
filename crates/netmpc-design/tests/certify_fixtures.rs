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
        assert!(p.exists(), "fixture {} is missing", p.display());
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

/// Claims that mean something (issue 17): on the shipped fixtures every deterministic
/// claim is proved (no `marginal`), sets that stopped growing are stored as copies with one
/// claim, the radii of a sequence that charges no delay are `vacuous`, and no nesting
/// claim compares two identical sets. The headline (substantive) counts are pinned.
#[test]
fn fixture_claims_are_substantive_and_copies_are_one_claim() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/designs");
    // (file, the DD family's first run of copies) with the default verify settings minus
    // sampling (the sampled claims are counted once per non-repeated step). Both design
    // fixtures grow every step; the LK fixture of the simulator tests (made on another
    // machine) stores the copies `T_48..T_50`.
    let lk =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../netmpc-sim/tests/fixtures/robot_lk.json");
    for (p, dd_copies) in [
        (dir.join("robot.json"), None),
        (dir.join("textbook.json"), None),
        (lk, Some([48, 50])),
    ] {
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        let name = name.as_str();
        assert!(p.exists(), "fixture {} is missing", p.display());
        let a = DesignArtifact::load(&p).expect("fixture loads");
        let r = certify(&a, &CertifySettings::default().with_samples(50));
        let c = r.counts();
        assert_eq!(c.violated, 0, "{name}: {:?}", r.failures());
        assert_eq!(c.marginal, 0, "{name}: a claim holds only within tolerance");
        assert_eq!(a.dd.copies.first().copied(), dd_copies, "{name}");
        for (f, fam) in [("dd", &a.dd), ("iod", &a.iod)] {
            let copies: usize = fam.copies.iter().map(|r| r[1] + 1 - r[0]).sum();
            let expected = fam.detect_copies();
            assert_eq!(fam.copies, expected, "{name} {f}: stored copies");
            match r.get(&format!("{f}.seq.copies")) {
                Some(cl) => {
                    assert_eq!(cl.status, ClaimStatus::Certified);
                    assert_eq!(cl.margin, copies as f64);
                }
                None => assert_eq!(copies, 0, "{name} {f}"),
            }
            // No claim about a copied set, and no nesting of identical sets.
            for ch in &r.checks {
                for run in &fam.copies {
                    for i in run[0]..=run[1] {
                        assert_ne!(ch.name, format!("{f}.seq.pd.set{i}"));
                        assert_ne!(ch.name, format!("{f}.seq.nesting.step{i}"));
                        if i > run[0] {
                            assert_ne!(ch.name, format!("{f}.seq.step{i}"));
                        }
                    }
                }
                if ch.name.starts_with(&format!("{f}.seq.nesting")) {
                    assert!(ch.margin > 0.0, "{name}: {} margin {}", ch.name, ch.margin);
                }
            }
            // h_d = 0: radii and delay robustness are vacuous, never certified.
            if fam.certified_delay_margin == 0 {
                for ch in r.checks.iter().filter(|ch| {
                    ch.name.starts_with(&format!("{f}.radii."))
                        || ch.name == format!("{f}.delay_robust")
                }) {
                    assert_eq!(ch.status, ClaimStatus::Vacuous, "{name}: {}", ch.name);
                }
            }
        }
        assert_eq!(c.substantive(), c.certified + c.empirical, "{name}");
        eprintln!("{name}: {c}");
    }
}
