//! The prediction-error bound (`docs/theory.md` §7, "Delay compensation: the
//! prediction-error bound"): closed-form cases, old artifacts without the bound, and a
//! textbook design that produces and verifies it.
#[path = "support/prediction.rs"]
mod prediction_support;

use netmpc_core::design::Family;
use netmpc_design::artifact::DesignArtifact;
use netmpc_design::certify::certify;
use netmpc_design::certify::prediction::{gamma, gamma_float, pred_radii, GAMMA_OUTWARD, OUTWARD};
use netmpc_design::matrix::Mat;
use netmpc_design::model_file::{load_model, parse_model};
use netmpc_design::synth::prediction::{attach, prediction_bound};
use netmpc_design::synth::scaling::Scaled;
use netmpc_design::synth::{design, DesignSettings};
use netmpc_design::to_core::{load_default, load_robot};
use prediction_support::{analytic_with_bound, settings};
use std::path::{Path, PathBuf};

fn close(a: f64, b: f64, rtol: f64) -> bool {
    (a - b).abs() <= rtol * b.abs().max(1e-300)
}

/// `x+ = a_j x + b_j u`, `a = (1.1, 1.3)`, `b = (0.5, 0.7)`, `|x| <= 2`, `|u| <= 1`,
/// `mati = 4`, `tau_c_max = 1`. By hand: `A_nom = 1.2`, `B_nom = 0.6`,
/// `S_j = +-0.1 X_op +- 0.1 U = [-0.3, 0.3]`, so `D = 0.09`; `a_max = 5`,
/// `gamma = max_{p < 5} 1.2^p = 1.2^4`; for a target `P`, `rho_j = sqrt(P D_p) (|a_j| + 1)`.
#[test]
fn scalar_plant_closed_form() {
    let text = r#"
name = "scalar"
sampling_time = 0.1
u_max = [1.0]
x_max = [2.0]
[[vertex]]
phi = [[1.1]]
g = [[0.5]]
[[vertex]]
phi = [[1.3]]
g = [[0.7]]
[network]
mati = 4
tau_c_max = 1
"#;
    let model = parse_model(text, "scalar").expect("model parses");
    let b = prediction_bound(&model, &Scaled::new(&model))
        .map_err(|e| e.0)
        .expect("SDP solves");
    let r = &b.record;
    let d = &b.candidates[0].1;
    assert_eq!(b.candidates[0].0, 0.0);
    assert_eq!(r.nominal, "vertex_mean");
    assert_eq!(r.a_max, 5);
    assert!(close(r.a_nom[(0, 0)], 1.2, 1e-15));
    assert!(close(r.b_nom[(0, 0)], 0.6, 1e-15));
    assert!(close(d[(0, 0)], 0.09, 1e-6), "D = {d}");
    let g = gamma_float(&r.a_nom, d, r.a_max).unwrap();
    assert!(close(g, 1.2f64.powi(4), 1e-12), "gamma = {g}");
    // the stored gamma is rounded outward by the first factor that proves (docs/theory.md §7)
    let g_out = gamma(&r.a_nom, d, r.a_max).unwrap();
    assert!(
        GAMMA_OUTWARD.iter().any(|f| g_out == g * (1.0 + f)),
        "{g_out}"
    );
    let d_p = d * (g * g);
    let p = 4.0; // target E(4): |x| <= 0.5
    let l = Mat::from_element(1, 1, 2.0);
    let rho = pred_radii(&l, &[Mat::from_element(1, 1, 1.1)], &d_p);
    let expect = (p * d_p[(0, 0)]).sqrt() * (1.1 + 1.0);
    assert!(
        close(rho[0] / (1.0 + OUTWARD), expect, 1e-12),
        "{} vs {expect}",
        rho[0]
    );
}

/// The analytic design (`Phi_j = a_j I`, `a = (0.2, 0.3)`, same `G_j`, `X_op = [-10, 10]^2`,
/// `P_k = I / w_k`, zero gains): `S_j = (a_j - 0.25) X_op = [-0.5, 0.5]^2`, whose
/// smallest-trace covering ellipsoid is `D = 0.5 I` (a box with half-widths `h` has
/// `D = diag(h_k sum_i h_i)`); `A_nom = 0.25 I` gives `gamma = 1`, `D_p = D`;
/// `rho_{k,j} = sqrt(0.5 / w_k) (a_j + 1)`; the step gauges are
/// `g_{k,j} = a_j sqrt(w_k / w_{k-1})`.
#[test]
fn analytic_design_closed_form() {
    let a = analytic_with_bound();
    let pr = a.prediction.as_ref().expect("bound attached");
    assert_eq!(pr.a_max, 6);
    for (r, c) in [(0, 0), (1, 1)] {
        assert!(close(pr.d_shape[(r, c)], 0.5, 1e-5), "D = {}", pr.d_shape);
    }
    assert!(pr.d_shape[(0, 1)].abs() < 1e-6);
    // gamma = 1 rounded outward (docs/theory.md §7)
    assert!(pr.gamma > 1.0 && close(pr.gamma, 1.0, 1e-8), "{}", pr.gamma);
    let av = [0.2, 0.3];
    let mut margins = Vec::new();
    for f in [&a.dd, &a.iod] {
        let w: Vec<f64> = f.sets.iter().map(|p| 1.0 / p[(0, 0)]).collect();
        for (k, wk) in w.iter().enumerate() {
            for (j, aj) in av.iter().enumerate() {
                let expect = (0.5 / wk).sqrt() * (aj + 1.0);
                assert!(
                    close(f.pred_radii[k][j], expect, 1e-5),
                    "rho[{k}][{j}] = {} vs {expect}",
                    f.pred_radii[k][j]
                );
            }
        }
        // Largest a <= a_max with g + a rho <= 1, from the closed forms.
        let mut m = pr.a_max;
        for k in 1..w.len() {
            for aj in av {
                let g = aj * (w[k] / w[k - 1]).sqrt();
                let rho = (0.5 / w[k - 1]).sqrt() * (aj + 1.0);
                m = m.min(((1.0 - g) / rho).floor() as u32);
            }
        }
        assert_eq!(f.certified_predictive_margin, m);
        margins.push(m);
    }
    eprintln!(
        "analytic: certified predictive margins DD {}, IOD {}",
        margins[0], margins[1]
    );
    assert!(
        margins[0] > 0,
        "the DD family of the analytic design has slack"
    );
    let rep = certify(&a, &settings());
    assert!(rep.all_hold(), "{:?}", rep.failures());
    for name in [
        "prediction.nominal",
        "prediction.contains",
        "prediction.gamma",
        "prediction.d_p",
        "dd.pred_radii",
        "dd.predictive_margin",
        "iod.pred_radii",
        "iod.predictive_margin",
    ] {
        assert!(rep.get(name).is_some(), "{name} is checked");
    }
    assert!(rep.compare_with_stored(&a.claims).is_empty());
}

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/designs")
        .join(name)
}

/// An older artifact without the bound (the fixtures with their prediction fields
/// removed, as an older netmpc wrote them).
fn without_bound(name: &str) -> DesignArtifact {
    let mut a = DesignArtifact::load(&fixture(name)).expect("fixture loads");
    a.prediction = None;
    for f in [&mut a.dd, &mut a.iod] {
        f.pred_radii.clear();
        f.certified_predictive_margin = 0;
    }
    a.claims
        .retain(|c| !c.name.starts_with("prediction.") && !c.name.contains(".pred"));
    a
}

/// Older artifacts carry no bound: they load, verify as before, and the core keeps its
/// defaults (no bound, predictive margin 0).
#[test]
fn old_fixtures_load_without_a_bound() {
    for name in ["robot.json", "textbook.json"] {
        let a = without_bound(name);
        assert!(a.prediction.is_none(), "{name}");
        for f in [&a.dd, &a.iod] {
            assert!(f.pred_radii.is_empty());
            assert_eq!(f.certified_predictive_margin, 0);
        }
        let rep = certify(&a, &settings());
        assert!(
            rep.checks.iter().all(|c| !c.name.contains("pred")),
            "{name}: no prediction claims without a bound"
        );
        let (d64, _) = load_default(&a).expect("loads into core");
        for fam in [Family::Dd, Family::Iod] {
            assert!(!d64.family(fam).has_prediction_bound);
            assert_eq!(d64.family(fam).certified_predictive_margin, 0);
            assert!(d64.family(fam).pred_radii(0).iter().all(|r| *r == 0.0));
        }
    }
    let a = without_bound("robot.json");
    let (r64, r32) = load_robot(&a).expect("robot capacity");
    assert!(!r64.family(Family::Dd).has_prediction_bound);
    assert!(!r32.family(Family::Iod).has_prediction_bound);
}

/// A design of the textbook double integrator produces the bound; `verify` passes on it,
/// it survives a JSON round trip, and the core loads it.
#[test]
fn textbook_design_has_a_verified_bound() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/textbook/double_integrator.toml");
    let mut m = load_model(&p).expect("textbook model loads");
    m.options.horizon = 6;
    let out = design(&m, &DesignSettings::default(), &|_| {}).expect("design");
    let a = out.artifact;
    let pr = a
        .prediction
        .as_ref()
        .expect("the textbook design has a bound");
    assert_eq!(pr.a_max, m.network.mati + m.network.tau_c_max);
    assert!(pr.gamma >= 1.0 && pr.gamma.is_finite());
    let s = out.summary.prediction.as_ref().expect("summarised");
    assert_eq!(
        s.margins,
        [
            a.dd.certified_predictive_margin,
            a.iod.certified_predictive_margin
        ]
    );
    let text = out.summary.to_text();
    assert!(text.contains("certified predictive margin: DD"), "{text}");
    let text = serde_json::to_string(&a).unwrap();
    let back = DesignArtifact::from_json(&text).expect("round trip");
    assert_eq!(back, a);
    let rep = certify(&back, &netmpc_design::certify::CertifySettings::default());
    assert!(rep.all_hold(), "{:?}", rep.failures());
    assert!(rep.compare_with_stored(&back.claims).is_empty());
    for c in rep.checks.iter().filter(|c| c.name.contains("pred")) {
        assert_eq!(
            c.status,
            netmpc_design::artifact::ClaimStatus::Certified,
            "{}",
            c.name
        );
    }
    let (d64, d32) = load_default(&a).expect("loads into core");
    for (fam, f) in [(Family::Dd, &a.dd), (Family::Iod, &a.iod)] {
        let c = d64.family(fam);
        assert!(c.has_prediction_bound && d32.family(fam).has_prediction_bound);
        assert_eq!(c.certified_predictive_margin, f.certified_predictive_margin);
        for (i, rho) in f.pred_radii.iter().enumerate() {
            assert_eq!(&c.pred_radii(i)[..rho.len()], &rho[..]);
        }
    }
}

/// A bound that cannot be evaluated (here `D` not positive definite) is refused and the
/// artifact is left without one.
#[test]
fn attach_refuses_a_singular_shape() {
    let base = netmpc_design::certify::analytic::analytic_design(3);
    let mut a = base.clone();
    let model = prediction_support::model_of(&base);
    let mut b = prediction_bound(&model, &Scaled::new(&model))
        .map_err(|e| e.0)
        .unwrap();
    for c in &mut b.candidates {
        c.1 = Mat::zeros(2, 2);
    }
    assert!(attach(&mut a, &b, 1e-9).is_err());
    assert_eq!(a, base);
}
