//! Run-time certification matches the design (issue 17, docs/online.md "The selection rule and certification"):
//! the artifact loader marks a family `claims_certified` only when its increment model is
//! `global` and the design certified its claims; a `free` family never certifies.
use netmpc_core::design::Family;
use netmpc_design::artifact::{ClaimStatus, DesignArtifact, FamilyId};
use netmpc_design::to_core::load_default;
use std::path::Path;

fn fixture(name: &str) -> DesignArtifact {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/designs")
        .join(name);
    assert!(p.exists(), "fixture {} is missing", p.display());
    DesignArtifact::load(&p).expect("fixture loads")
}

#[test]
fn free_family_is_never_certified_at_run_time() {
    // The shipped textbook fixture: DD global, IOD free.
    let a = fixture("textbook.json");
    assert_eq!(
        a.iod.increment_model,
        netmpc_design::model::IncrementModel::Free
    );
    let (d, _) = load_default(&a).expect("loads");
    assert!(d.family(Family::Dd).claims_certified);
    assert!(!d.family(Family::Iod).claims_certified);
    // The robot: both global, every deterministic claim certified.
    let r = fixture("robot.json");
    let (d, _) = load_default(&r).expect("loads");
    assert!(d.family(Family::Dd).claims_certified && d.family(Family::Iod).claims_certified);
}

#[test]
fn a_marginal_claim_uncertifies_its_family() {
    let mut a = fixture("robot.json");
    let c = a
        .claims
        .iter_mut()
        .find(|c| c.name == "dd.seq.step3")
        .expect("claim");
    c.status = ClaimStatus::Marginal;
    assert!(!a.family_claims_certified(FamilyId::Dd));
    assert!(a.family_claims_certified(FamilyId::Iod));
    let (d, _) = load_default(&a).expect("loads");
    assert!(!d.family(Family::Dd).claims_certified);
    // (21)-(22) are shared: a marginal (22) uncertifies both.
    let mut a = fixture("robot.json");
    a.claims
        .iter_mut()
        .find(|c| c.name == "cond22.tsup")
        .unwrap()
        .status = ClaimStatus::Marginal;
    assert!(!a.family_claims_certified(FamilyId::Dd) && !a.family_claims_certified(FamilyId::Iod));
}
