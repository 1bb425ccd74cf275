//! The published benchmark plants of `examples/benchmarks/` that design (docs/results.md,
//! "Benchmark plants (design)"): each designs, every claim a fresh re-check finds holds,
//! both sequences reach `N`, and with `[design] sequence = "lk"` added the LK window
//! sequence certifies the full DD `tau_max` (docs/theory.md §12, "LK window sequences"),
//! where the delay-free sequences certify 0.
use netmpc_design::certify::{certify, CertifySettings};
use netmpc_design::model_file::parse_model;
use netmpc_design::synth::{design, DesignSettings};
use std::path::Path;

fn check(file: &str, cover_t_min: f64) {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/benchmarks")
        .join(file);
    let text = std::fs::read_to_string(&p).unwrap();
    let model = parse_model(&text, file).unwrap();
    let out = design(&model, &DesignSettings::default(), &|_| {}).expect(file);
    let a = &out.artifact;
    let rep = certify(a, &CertifySettings::default());
    let bad: Vec<_> = rep
        .checks
        .iter()
        .filter(|c| !c.holds())
        .map(|c| &c.name)
        .collect();
    assert!(bad.is_empty(), "{file}: failing claims {bad:?}");
    assert_eq!(
        (a.dd.len(), a.iod.len()),
        (21, 21),
        "{file}: N = 20 in both families"
    );
    assert_eq!(a.tau_max, 2, "{file}");
    let cov = &out.summary.coverage[0];
    assert!(
        cov.t.iter().all(|&t| t >= cover_t_min),
        "{file}: coverage {:?}",
        cov.t
    );
    // The LK window sequence on the same plant.
    let lk = text.replace("horizon = 20\n", "horizon = 20\nsequence = \"lk\"\n");
    assert_ne!(
        lk, text,
        "{file}: the [design] horizon line is where `sequence` goes"
    );
    let model = parse_model(&lk, file).unwrap();
    let a = design(&model, &DesignSettings::default(), &|_| {})
        .expect(file)
        .artifact;
    let w = a.dd.window.as_ref().expect("window sequence stored");
    assert_eq!(w.sets.len(), 11, "{file}: 10 LK steps ({:?})", w.stopped);
    let rep = certify(&a, &CertifySettings::default());
    let m = rep.get("dd.window.margin").unwrap();
    assert!(m.holds(), "{file}: {}", m.detail);
    assert_eq!(m.margin, a.tau_max as f64, "{file}: {}", m.detail);
    assert_eq!(
        a.dd.certified_delay_margin, 0,
        "{file}: the delay-free margin"
    );
}

#[test]
fn bemporad_explicit_lqr_designs_and_its_lk_window_certifies_tau_max() {
    check("bemporad_explicit_lqr.toml", 3.0);
}

#[test]
fn limon_tracking_designs_and_its_lk_window_certifies_tau_max() {
    check("limon_tracking.toml", 1.0);
}
