//! Tampering with any stored number of the prediction-error bound must make `verify`
//! report a violation (in the style of `certify_tamper.rs`): the analytic design with its
//! bound, and a design of the textbook double integrator.
#[path = "support/prediction.rs"]
mod prediction_support;

use netmpc_design::artifact::DesignArtifact;
use netmpc_design::certify::certify;
use netmpc_design::model_file::load_model;
use netmpc_design::synth::{design, DesignSettings};
use prediction_support::analytic_with_bound;
#[path = "support/tamper.rs"]
mod tamper;
use std::path::Path;
use tamper::{assert_fails, settings};

fn tamper_suite(base: &DesignArtifact, tag: &str) {
    assert!(base.prediction.is_some(), "{tag}: the base carries a bound");
    let edit = |f: &dyn Fn(&mut DesignArtifact)| {
        let mut a = base.clone();
        f(&mut a);
        a
    };
    let cases: Vec<(&str, DesignArtifact, Vec<&str>)> = vec![
        (
            "D shrunk",
            edit(&|a| a.prediction.as_mut().unwrap().d_shape *= 0.5),
            vec!["prediction.contains"],
        ),
        (
            "gamma raised",
            edit(&|a| a.prediction.as_mut().unwrap().gamma *= 1.01),
            vec!["prediction.gamma"],
        ),
        (
            "gamma below 1",
            edit(&|a| a.prediction.as_mut().unwrap().gamma = 0.9),
            vec!["prediction.gamma"],
        ),
        (
            "D_p shrunk",
            edit(&|a| a.prediction.as_mut().unwrap().d_p *= 0.99),
            vec!["prediction.d_p"],
        ),
        (
            "A_nom perturbed",
            edit(&|a| a.prediction.as_mut().unwrap().a_nom[(0, 0)] += 1e-3),
            vec!["prediction.nominal"],
        ),
        (
            "B_nom perturbed",
            edit(&|a| {
                let p = a.prediction.as_mut().unwrap();
                let n = p.b_nom.nrows();
                p.b_nom[(n - 1, 0)] *= 1.01;
            }),
            vec!["prediction.nominal"],
        ),
        (
            "a_max raised",
            edit(&|a| a.prediction.as_mut().unwrap().a_max += 1),
            vec!["prediction.nominal"],
        ),
        (
            "nominal renamed",
            edit(&|a| a.prediction.as_mut().unwrap().nominal = "center".into()),
            vec!["prediction.nominal"],
        ),
        (
            "dd rho lowered",
            edit(&|a| a.dd.pred_radii[0][0] *= 0.9),
            vec!["dd.pred_radii"],
        ),
        (
            "iod rho raised",
            edit(&|a| {
                let k = a.iod.pred_radii.len() / 2;
                a.iod.pred_radii[k][1] *= 1.1;
            }),
            vec!["iod.pred_radii"],
        ),
        (
            "dd margin raised",
            edit(&|a| a.dd.certified_predictive_margin += 1),
            vec!["dd.predictive_margin"],
        ),
        (
            "iod margin raised",
            edit(&|a| a.iod.certified_predictive_margin += 1),
            vec!["iod.predictive_margin"],
        ),
        (
            "bound removed, radii kept",
            edit(&|a| a.prediction = None),
            vec!["dd.predictive_margin", "iod.predictive_margin"],
        ),
    ];
    for (what, a, expect) in &cases {
        assert_fails(base, a, &format!("{tag}: {what}"), expect);
    }
    for (fam, m) in [
        ("dd", base.dd.certified_predictive_margin),
        ("iod", base.iod.certified_predictive_margin),
    ] {
        if m == 0 {
            eprintln!("{tag}: {fam} margin is 0: lowering skipped");
            continue;
        }
        let mut a = base.clone();
        if fam == "dd" {
            a.dd.certified_predictive_margin -= 1;
        } else {
            a.iod.certified_predictive_margin -= 1;
        }
        let name = format!("{fam}.predictive_margin");
        assert_fails(base, &a, &format!("{tag}: {fam} margin lowered"), &[&name]);
    }
    // The whole bound removed: nothing fails, but the stored claims are not reproduced.
    let mut a = base.clone();
    a.prediction = None;
    for f in [&mut a.dd, &mut a.iod] {
        f.pred_radii.clear();
        f.certified_predictive_margin = 0;
    }
    let mm = certify(&a, &settings()).compare_with_stored(&a.claims);
    assert!(
        mm.iter().any(|m| m.name.starts_with("prediction.")),
        "{tag}: removing the bound is not caught: {mm:?}"
    );
}

#[test]
fn tampered_analytic_bound_fails() {
    let base = analytic_with_bound();
    assert!(certify(&base, &settings()).all_hold());
    assert!(base.dd.certified_predictive_margin > 0);
    tamper_suite(&base, "analytic");
}

#[test]
fn tampered_textbook_bound_fails() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/textbook/double_integrator.toml");
    let mut m = load_model(&p).expect("textbook model loads");
    m.options.horizon = 4;
    let base = design(&m, &DesignSettings::default(), &|_| {})
        .expect("design")
        .artifact;
    tamper_suite(&base, "textbook");
}

/// An absurd network bound must not make the re-check loop over `a_max` powers (here
/// `tau_c_max`: an absurd `mati` also sizes the history of the terminal simulation of
/// `certify::sampling`, which is outside this test).
#[test]
fn absurd_a_max_is_refused_not_evaluated() {
    let mut a = analytic_with_bound();
    a.model.network.tau_c_max = u32::MAX - 1;
    let t = std::time::Instant::now();
    let rep = certify(&a, &settings());
    assert!(t.elapsed().as_secs() < 30);
    // Either the structural checks refuse the network constants first (then the bound is
    // not evaluated at all), or the gamma re-check refuses the absurd a_max.
    match rep.get("prediction.gamma") {
        Some(g) => assert!(!g.holds(), "{g:?}"),
        None => assert!(!rep.all_hold(), "an absurd tau_c_max must fail a check"),
    }
}
