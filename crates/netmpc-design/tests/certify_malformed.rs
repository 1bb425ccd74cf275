//! Malformed inputs give clean errors or violated checks, never a panic.
use netmpc_design::artifact::{ArtifactError, ClaimStatus, TerminalCertificate};
use netmpc_design::certify::{analytic::analytic_design, certify, CertifySettings};
use netmpc_design::matrix::Mat;
use netmpc_design::model::InputSet;

fn settings() -> CertifySettings {
    CertifySettings::default()
        .with_samples(50)
        .with_sim_steps(20)
}

#[test]
fn non_json_and_non_finite_numbers_are_parse_errors() {
    assert!(matches!(
        netmpc_design::artifact::DesignArtifact::from_json("{ not json"),
        Err(ArtifactError::Parse { .. })
    ));
    let text = serde_json::to_string(&analytic_design(3)).unwrap();
    // Overflowing literal (JSON has no NaN/inf).
    let bad = text.replacen("\"tau_max\":2", "\"tau_max\":1e999", 1);
    assert_ne!(bad, text);
    assert!(netmpc_design::artifact::DesignArtifact::from_json(&bad).is_err());
    let bad = text.replacen("\"x_max\":[10.0,10.0]", "\"x_max\":[10.0,1e999]", 1);
    assert_ne!(bad, text);
    assert!(netmpc_design::artifact::DesignArtifact::from_json(&bad).is_err());
}

#[test]
fn bad_certificate_dimensions_are_violations_not_panics() {
    let mut a = analytic_design(3);
    if let TerminalCertificate::DescriptorLk { q, .. } = &mut a.dd.terminal.certificate {
        *q = Mat::identity(3, 3);
    }
    let r = certify(&a, &settings());
    let c = r.get("dd.terminal.certificate").expect("certificate check");
    assert_eq!(c.status, ClaimStatus::Violated);
    // Singular Q.
    let mut a = analytic_design(3);
    if let TerminalCertificate::DescriptorLk { q, .. } = &mut a.dd.terminal.certificate {
        *q = Mat::zeros(2, 2);
    }
    assert!(!certify(&a, &settings()).all_hold());
    // NaN inside a certificate (possible when built in code).
    let mut a = analytic_design(3);
    if let TerminalCertificate::Razumikhin { q, .. } = &mut a.iod.terminal.certificate {
        q[(0, 0)] = f64::NAN;
    }
    let r = certify(&a, &settings());
    assert!(!r.all_hold());
    assert!(r.checks.iter().all(|c| c.margin.is_finite()));
}

#[test]
fn bad_model_fields_are_structure_violations() {
    let mut a = analytic_design(3);
    a.model.input = InputSet::Box {
        u_max: vec![1.0, 2.0],
    };
    let r = certify(&a, &settings());
    assert_eq!(r.checks.len(), 1);
    assert_eq!(r.checks[0].name, "structure");
    let mut a = analytic_design(3);
    a.model.state_scaling = vec![1.0];
    assert_eq!(certify(&a, &settings()).checks[0].name, "structure");
    let mut a = analytic_design(3);
    a.dd.sets[1] = -a.dd.sets[1].clone();
    let r = certify(&a, &settings());
    assert_eq!(
        r.get("dd.seq.pd.set1").unwrap().status,
        ClaimStatus::Violated
    );
}

#[test]
fn stored_claims_are_compared() {
    let a = analytic_design(3);
    let r = certify(&a, &settings());
    let mut stored = a.claims.clone();
    stored.push(netmpc_design::artifact::Claim {
        name: "made.up".into(),
        status: ClaimStatus::Certified,
        margin: 1.0,
        detail: String::new(),
    });
    let c = stored
        .iter_mut()
        .find(|c| c.name == "iod.delay_robust")
        .unwrap();
    c.status = ClaimStatus::Certified; // over-claim: the free model is only empirical
    let mm = r.compare_with_stored(&stored);
    let names: Vec<&str> = mm.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, vec!["iod.delay_robust", "made.up"]);
}
