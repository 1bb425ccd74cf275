//! "A design is checked before use": every command that uses a design refuses one whose
//! content hash or certificates fail (exit non-zero, naming the failed claims) unless
//! `--unverified`, which is recorded as `design_check` in the results; the plant's input
//! limits come from the scenario when given (`input_limits` in summary.json).
use netmpc_design::artifact::DesignArtifact;
use netmpc_design::model::InputSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_netmpc"))
}

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../netmpc-sim/tests/fixtures/kothare.json")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("netmpc-dcheck-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

const SCENARIO: &str = r#"
duration = 2.0
seed = 3
[plant]
kind = "polytopic"
alpha = "adversarial"
initial_state = { boundary = "either", scale = 0.95 }
[channel.sc]
delay = { dist = "uniform", min = 0, max = 1 }
"#;

fn scenario(d: &Path, extra_plant: &str) -> PathBuf {
    let p = d.join("s.toml");
    let text = SCENARIO.replace("[channel.sc]", &format!("{extra_plant}\n[channel.sc]"));
    std::fs::write(&p, text).unwrap();
    p
}

fn simulate(design: &Path, sc: &Path, out: &Path, extra: &[&str]) -> Output {
    bin()
        .arg("simulate")
        .arg(design)
        .arg("--scenario")
        .arg(sc)
        .arg("--out")
        .arg(out)
        .arg("--no-plots")
        .args(extra)
        .output()
        .unwrap()
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The tampered designs of the issue, each saved with a fresh (valid) content hash so
/// that only the certificates can catch them.
fn tampered() -> Vec<(&'static str, DesignArtifact, &'static str)> {
    let base = DesignArtifact::load(&fixture()).unwrap();
    let mut out = Vec::new();
    let mut a = base.clone();
    let i = a.dd.sets.len() / 2;
    a.dd.sets[i] *= 1.05;
    out.push(("set", a, "dd."));
    let mut a = base.clone();
    a.tau_max = 1000;
    out.push(("tau_max", a, "structure"));
    let mut a = base.clone();
    a.dd.gains[2] *= 10.0;
    out.push(("gain", a, "dd.seq"));
    let mut a = base.clone();
    a.model.input = InputSet::Box { u_max: vec![200.0] };
    out.push(("u_max", a, "input"));
    out
}

#[test]
fn simulate_refuses_designs_that_fail_their_checks() {
    let d = tmp("refuse");
    let sc = scenario(&d, "");
    for (name, a, claim) in tampered() {
        let p = d.join(format!("{name}.json"));
        a.save(&p).unwrap();
        let o = simulate(&p, &sc, &d.join(format!("out-{name}")), &[]);
        let e = stderr(&o);
        assert!(
            !o.status.success(),
            "{name}: simulate accepted a tampered design"
        );
        assert!(
            e.contains(claim),
            "{name}: error does not name {claim:?}: {e}"
        );
        assert!(!e.contains("panicked"), "{name}: {e}");
        assert!(
            !d.join(format!("out-{name}/summary.json")).exists(),
            "{name}: results written for a refused design"
        );
    }
}

#[test]
fn unverified_runs_and_records_the_failures() {
    let d = tmp("unverified");
    let sc = scenario(&d, "");
    for (name, a, _) in tampered().into_iter().filter(|(n, ..)| *n != "tau_max") {
        let p = d.join(format!("{name}.json"));
        a.save(&p).unwrap();
        let out = d.join(format!("out-{name}"));
        let o = simulate(&p, &sc, &out, &["--unverified"]);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        assert!(stderr(&o).contains("warning"), "{name}: no warning");
        let s = json(&out.join("summary.json"));
        let c = &s["design_check"];
        assert_eq!(c["unverified_flag"], true, "{name}: {c}");
        assert_eq!(c["verified"], false, "{name}: {c}");
        assert!(!c["failed"].as_array().unwrap().is_empty(), "{name}: {c}");
    }
}

#[test]
fn a_valid_design_records_its_hash_and_limits() {
    let d = tmp("valid");
    let sc = scenario(&d, "");
    let o = simulate(&fixture(), &sc, &d.join("out"), &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = json(&d.join("out/summary.json"));
    let stored = json(&fixture())["content_hash"].clone();
    assert_eq!(s["design_check"]["content_hash"], stored);
    assert_eq!(s["design_check"]["hash_check"], "ok");
    assert_eq!(s["design_check"]["verified"], true);
    assert_eq!(s["design_check"]["checks"], "fast");
    assert_eq!(s["design_check"]["unverified_flag"], false);
    assert_eq!(s["input_limits"]["source"], "design");
    assert_eq!(s["input_limits"]["u_max"], serde_json::json!([2.0]));
}

#[test]
fn an_edited_file_is_refused_by_its_hash() {
    let d = tmp("hash");
    let sc = scenario(&d, "");
    let text = std::fs::read_to_string(fixture()).unwrap();
    // The solve log is not certified: only the hash can catch an edit there.
    let edited = text.replacen("\"iterations\": ", "\"iterations\": 1", 1);
    assert_ne!(text, edited);
    let p = d.join("edited.json");
    std::fs::write(&p, &edited).unwrap();
    let o = simulate(&p, &sc, &d.join("out"), &[]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("content_hash"), "{}", stderr(&o));
    let o = simulate(&p, &sc, &d.join("out"), &["--unverified"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = json(&d.join("out/summary.json"));
    assert_eq!(s["design_check"]["hash_check"], "mismatch");
    assert_eq!(
        s["design_check"]["failed"],
        serde_json::json!(["content_hash"])
    );
    // A file without a hash is refused too.
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v.as_object_mut().unwrap().remove("content_hash");
    std::fs::write(&p, serde_json::to_string(&v).unwrap()).unwrap();
    let o = simulate(&p, &sc, &d.join("out2"), &[]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("no `content_hash`"), "{}", stderr(&o));
    // verify reports the mismatch and fails.
    std::fs::write(&p, &edited).unwrap();
    let o = bin().arg("verify").arg(&p).arg("--quiet").output().unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("MISMATCH"));
}

#[test]
fn design_writes_a_hash_that_verify_and_load_accept() {
    let d = tmp("design");
    let model =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/textbook/kothare_antenna.toml");
    let p = d.join("design.json");
    let o = bin()
        .args(["design", "--quiet"])
        .arg(&model)
        .arg("-o")
        .arg(&p)
        .env("OPENBLAS_NUM_THREADS", "1")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let h = json(&p)["content_hash"].as_str().unwrap().to_string();
    assert_eq!(h.len(), 64);
    let o = bin().arg("verify").arg(&p).arg("--quiet").output().unwrap();
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("matches the stored content_hash"));
}

#[test]
fn scenario_input_limits_count_violations_of_a_wrong_design() {
    let d = tmp("limits");
    // The design claims |u| <= 200; the real plant takes |u| <= 2 (the model file).
    let (_, a, _) = tampered()
        .into_iter()
        .find(|(n, ..)| *n == "u_max")
        .unwrap();
    let p = d.join("wide.json");
    a.save(&p).unwrap();
    let sc = scenario(&d, "u_max = [2.0]");
    let o = simulate(&p, &sc, &d.join("out"), &["--unverified"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = json(&d.join("out/summary.json"));
    assert_eq!(s["input_limits"]["source"], "scenario");
    assert_eq!(s["input_limits"]["u_max"], serde_json::json!([2.0]));
    let ratio = s["max_input_ratio"].as_f64().unwrap();
    let viol = s["input_violations"].as_u64().unwrap();
    assert!(ratio > 1.0 && viol > 0, "ratio {ratio}, violations {viol}");
    // Tighter scenario limits on the valid design are counted against too.
    let sc = scenario(&d, "u_max = [0.01]");
    let o = simulate(&fixture(), &sc, &d.join("out2"), &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = json(&d.join("out2/summary.json"));
    assert!(s["input_violations"].as_u64().unwrap() > 0, "{s}");
    // A wrong dimension is a clear error.
    let sc = scenario(&d, "u_max = [1.0, 1.0]");
    let o = simulate(&fixture(), &sc, &d.join("out3"), &[]);
    assert!(!o.status.success());
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
}

#[test]
fn campaign_compare_and_bench_check_the_design_too() {
    let d = tmp("others");
    let sc = scenario(&d, "");
    let (_, bad, _) = tampered().into_iter().next().unwrap();
    let badp = d.join("bad.json");
    bad.save(&badp).unwrap();
    let campaign = |design: &Path, out: &str, extra: &[&str]| {
        bin()
            .arg("campaign")
            .arg(design)
            .arg("--scenario")
            .arg(&sc)
            .args(["--runs", "2", "--threads", "1", "--out"])
            .arg(d.join(out))
            .args(extra)
            .output()
            .unwrap()
    };
    let o = campaign(&badp, "c-bad", &[]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("design refused"), "{}", stderr(&o));
    let o = campaign(&fixture(), "c-ok", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let c = json(&d.join("c-ok/campaign.json"));
    assert_eq!(c["design_check"]["verified"], true, "{c}");
    assert_eq!(
        c["design_check"]["content_hash"],
        json(&fixture())["content_hash"]
    );
    let compare = |design: &Path, out: &str| {
        bin()
            .arg("compare")
            .arg(design)
            .arg("--scenario")
            .arg(&sc)
            .arg("--no-plots")
            .arg("--out")
            .arg(d.join(out))
            .output()
            .unwrap()
    };
    let o = compare(&badp, "cmp-bad");
    assert!(!o.status.success());
    assert!(stderr(&o).contains("design refused"), "{}", stderr(&o));
    let o = compare(&fixture(), "cmp-ok");
    assert!(o.status.success(), "{}", stderr(&o));
    let c = json(&d.join("cmp-ok/comparison.json"));
    assert_eq!(c["design_check"]["verified"], true);
    let o = bin()
        .arg("bench-online")
        .arg(&badp)
        .args(["--steps", "5"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(stderr(&o).contains("design refused"), "{}", stderr(&o));
    let o = bin()
        .args(["node", "controller", "--design"])
        .arg(&badp)
        .args([
            "--listen",
            "127.0.0.1:0",
            "--plant",
            "127.0.0.1:9",
            "--insecure-no-auth",
        ])
        .arg("--out")
        .arg(d.join("node"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(stderr(&o).contains("design refused"), "{}", stderr(&o));
}

/// `examples/textbook/within-bounds.toml` states which commands are uncertified and
/// why; `simulate` agrees (every uncertified step is `age_beyond_margin` or, for the
/// fixture's `free` IOD family, `claim_not_certified`).
#[test]
fn within_bounds_example_states_what_simulate_reports() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let sc = root.join("examples/textbook/within-bounds.toml");
    let text = std::fs::read_to_string(&sc).unwrap();
    assert!(
        !text.contains("largest\n#   certified measurement age")
            && !text.contains("largest certified measurement age"),
        "the example claims a certified measurement age"
    );
    assert!(text.contains("age_beyond_margin") && text.contains("claim_not_certified"));
    let d = tmp("within");
    let design = root.join("crates/netmpc-design/tests/fixtures/designs/textbook.json");
    // The statement is about the paper's scheme as printed (the predictive scheme's
    // commands with a positive prediction age are uncertified for want of a certified
    // predictive margin, as the example says too).
    let o = simulate(&design, &sc, &d.join("out"), &["--compensation", "none"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = json(&d.join("out/summary.json"));
    let unc = s["uncertified_steps"].as_u64().unwrap();
    assert!(unc > 0, "the example says some commands are uncertified");
    let key = |k: &str| s["rejected"][k].as_u64().unwrap_or(0);
    let free = key("controller.uncertified:claim_not_certified");
    assert!(
        free > 0,
        "the free IOD family certifies nothing: {}",
        s["rejected"]
    );
    assert_eq!(key("controller.uncertified:other"), 0, "{}", s["rejected"]);
    assert!(
        free + key("controller.uncertified:age_beyond_margin") >= unc,
        "{}",
        s["rejected"]
    );
    assert_eq!(s["input_violations"], 0);
    assert_eq!(s["escapes"], 0);
}

/// `verify` rejects designs whose scalars make no sense (it used to pass
/// `sampling_time = -0.1`), naming the field.
#[test]
fn verify_rejects_bad_scalars() {
    let d = tmp("scalars");
    let base = netmpc_design::certify::analytic::analytic_design(3);
    type Edit = Box<dyn Fn(&mut DesignArtifact)>;
    let cases: Vec<(&str, Edit)> = vec![
        (
            "sampling_time",
            Box::new(|a: &mut DesignArtifact| a.model.sampling_time = -0.1),
        ),
        (
            "tau_max",
            Box::new(|a: &mut DesignArtifact| a.tau_max = 1000),
        ),
        (
            "mati",
            Box::new(|a: &mut DesignArtifact| a.model.network.mati = 1),
        ),
    ];
    for (field, edit) in cases {
        let mut a = base.clone();
        edit(&mut a);
        let p = d.join(format!("{field}.json"));
        a.save(&p).unwrap();
        let o = bin().arg("verify").arg(&p).arg("--quiet").output().unwrap();
        let out = String::from_utf8_lossy(&o.stdout);
        assert!(!o.status.success(), "{field}: verified");
        assert!(
            out.contains("structure") && out.contains(field),
            "{field}: {out}"
        );
    }
}
