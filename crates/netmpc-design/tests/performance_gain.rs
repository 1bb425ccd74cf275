//! `[design.performance]`: the performance gain in `T_0` (docs/theory.md §8, "Delay
//! compensation", paragraph "The performance gain in T_0"). The design stores the LQ gain of
//! the vertex-mean model; it is compared with the plain Riccati recursion (an independent
//! method), `verify` recomputes it and refuses a tampered one, and bad weights are
//! refused with the field named.
use netmpc_design::artifact::ClaimStatus;
use netmpc_design::certify::{certify, CertifySettings};
use netmpc_design::dare::dare_iterate;
use netmpc_design::matrix::Mat;
use netmpc_design::model_file::parse_model;
use netmpc_design::synth::{design, DesignSettings};

fn textbook_with(extra: &str) -> String {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/textbook/double_integrator.toml");
    let mut s = std::fs::read_to_string(p).unwrap();
    s.push_str(extra);
    s
}

#[test]
fn the_performance_gain_is_the_lq_gain_of_the_vertex_mean_and_verify_rechecks_it() {
    let text = textbook_with("\n[design.performance]\nqc = [10.0, 1.0]\nrc = [0.1]\n");
    let mut m = parse_model(&text, "m.toml").unwrap();
    m.options.horizon = 5;
    let a = design(&m, &DesignSettings::default(), &|_| {})
        .unwrap()
        .artifact;
    let pf = a.performance.as_ref().expect("the design stores the gain");
    assert_eq!(pf.qc, vec![10.0, 1.0]);
    // Independent: the Riccati recursion on the vertex mean, weights times T_c.
    let l = m.vertices.len() as f64;
    let an = m.vertices.iter().fold(Mat::zeros(2, 2), |s, v| s + &v.phi) / l;
    let bn = m.vertices.iter().fold(Mat::zeros(2, 1), |s, v| s + &v.g) / l;
    let ts = m.sampling_time;
    let q = Mat::from_diagonal(&nalgebra::DVector::from_vec(vec![10.0 * ts, ts]));
    let r = Mat::from_element(1, 1, 0.1 * ts);
    let it = dare_iterate(&an, &bn, &q, &r, 1e-15, 5_000_000).unwrap();
    let rel = (&pf.gain + &it.k).norm() / it.k.norm();
    assert!(rel < 1e-7, "K_p {} vs -K {}: {rel:e}", pf.gain, it.k);
    // The closed loop of the nominal model is Schur.
    let acl = &an + &bn * &pf.gain;
    let rho = netmpc_design::synth::linalg::spectral_radius(&acl);
    assert!(rho < 1.0, "{rho}");
    // verify: certified as stored, violated once tampered.
    let status = |a: &netmpc_design::artifact::DesignArtifact| {
        let rep = certify(a, &CertifySettings::default());
        let c = rep.checks.iter().find(|c| c.name == "performance.gain");
        c.map(|c| (c.status, c.detail.clone())).unwrap()
    };
    let (st, detail) = status(&a);
    assert_eq!(st, ClaimStatus::Certified, "{detail}");
    assert!(a.claims.iter().any(|c| c.name == "performance.gain"));
    let mut bad = a.clone();
    bad.performance.as_mut().unwrap().gain[(0, 0)] *= 1.001;
    let (st, detail) = status(&bad);
    assert_eq!(st, ClaimStatus::Violated, "{detail}");
    // Without the table: no gain, no claim.
    let mut m = parse_model(&textbook_with(""), "m.toml").unwrap();
    m.options.horizon = 5;
    let a = design(&m, &DesignSettings::default(), &|_| {})
        .unwrap()
        .artifact;
    assert!(a.performance.is_none());
    assert!(!a.claims.iter().any(|c| c.name == "performance.gain"));
}

#[test]
fn bad_performance_weights_name_the_field() {
    for (extra, field, what) in [
        ("qc = [1.0]", "design.performance.qc", "2"),
        ("rc = [0.0]", "design.performance.rc[0]", "> 0"),
        ("qc = [1.0, nan]", "design.performance.qc[1]", ""),
        ("q = [1.0, 1.0]", "design.performance.q", ""),
    ] {
        let text = textbook_with(&format!("\n[design.performance]\n{extra}\n"));
        let e = parse_model(&text, "m.toml").unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains(field), "{extra}: {msg}");
        assert!(msg.contains(what), "{extra}: {msg}");
    }
}
