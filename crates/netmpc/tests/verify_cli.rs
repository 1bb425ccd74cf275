//! `netmpc verify` end to end: exit status, table/JSON output, tampered and malformed
//! files.
use netmpc_design::artifact::DesignArtifact;
use netmpc_design::certify::analytic::analytic_design;
use std::path::PathBuf;
use std::process::{Command, Output};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("netmpc-verify-cli-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn write(a: &DesignArtifact, name: &str) -> PathBuf {
    let p = tmp(name);
    a.save(&p).unwrap();
    p
}

fn verify(p: &PathBuf, extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_netmpc"))
        .arg("verify")
        .arg(p)
        .args(["--samples", "200"])
        .args(extra)
        .output()
        .expect("run netmpc")
}

#[test]
fn valid_design_verifies_with_exit_0() {
    let p = write(&analytic_design(4), "valid.json");
    let o = verify(&p, &[]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{out}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(out.contains("VERIFIED"), "{out}");
    assert!(out.contains("dd.seq.step1") && out.contains("certified"));
    assert!(out.contains("empirical = measured") && out.contains("vacuous = nothing is claimed"));
    assert!(out.contains("substantive claims"), "{out}");
}

#[test]
fn json_output_is_machine_readable() {
    let p = write(&analytic_design(4), "json.json");
    let o = verify(&p, &["--json"]);
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON output");
    assert_eq!(v["verified"], true);
    assert!(v["report"]["checks"].as_array().unwrap().len() > 60);
    assert_eq!(v["violated"], 0);
}

#[test]
fn tampered_designs_exit_nonzero() {
    let base = analytic_design(4);
    let mut cases: Vec<(&str, DesignArtifact)> = Vec::new();
    let mut a = base.clone();
    a.dd.sets[1] *= 1.05;
    cases.push(("scaled_up", a));
    let mut a = base.clone();
    a.dd.sets[1] *= 0.95;
    cases.push(("scaled_down", a));
    let mut a = base.clone();
    a.iod.sets[2] *= 1.05; // still a valid design: caught by the recorded margins
    cases.push(("iod_scaled", a));
    let mut a = base.clone();
    a.dd.gain[(0, 1)] = 0.01;
    cases.push(("gain", a));
    let mut a = base.clone();
    a.dd.radii[0][1] = 0.0;
    cases.push(("radius", a));
    let mut a = base.clone();
    a.dd.sets.swap(1, 3);
    cases.push(("swap", a));
    let mut a = base.clone();
    a.t_sup.index = 0;
    cases.push(("tsup", a));
    let mut a = base.clone();
    a.tau_max = 3;
    cases.push(("cond24", a));
    for (name, a) in cases {
        let p = write(&a, &format!("tampered_{name}.json"));
        let o = verify(&p, &["--quiet"]);
        let out = String::from_utf8_lossy(&o.stdout);
        assert!(
            !o.status.success(),
            "{name}: tampered design verified\n{out}"
        );
        assert!(out.contains("FAILED"), "{name}: {out}");
    }
}

#[test]
fn stored_certified_claim_missing_from_recheck_fails() {
    let mut a = analytic_design(4);
    a.claims.push(netmpc_design::artifact::Claim {
        name: "dd.seq.step99".into(),
        status: netmpc_design::artifact::ClaimStatus::Certified,
        margin: 0.5,
        detail: "not in this design".into(),
    });
    let p = write(&a, "extra_claim.json");
    let o = verify(&p, &[]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("dd.seq.step99"));
}

#[test]
fn malformed_files_give_a_clean_error() {
    let text = serde_json::to_string(&analytic_design(3)).unwrap();
    let cases = [
        ("garbage.json", "{ this is not json".to_string()),
        (
            "overflow.json",
            text.replacen("\"tau_max\":2", "\"tau_max\":1e999", 1),
        ),
        (
            "schema.json",
            text.replacen("netmpc.design.v1", "netmpc.design.v0", 1),
        ),
        (
            "ragged.json",
            text.replacen("[[0.2,0.0],[0.0,0.2]]", "[[0.2,0.0],[0.0]]", 1),
        ),
    ];
    for (name, body) in cases {
        assert_ne!(body, text, "{name}: replacement did not apply");
        let p = tmp(name);
        std::fs::write(&p, body).unwrap();
        let o = verify(&p, &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{name}");
        assert!(
            err.contains(name),
            "{name}: error does not name the file: {err}"
        );
        assert!(!err.contains("panicked"), "{name}: {err}");
    }
    let o = verify(&tmp("does_not_exist.json"), &[]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("does_not_exist.json"));
}

/// The shipped synthesised designs verify, and a scaled set in them does not.
#[test]
fn shipped_fixtures_verify_and_tampered_copies_fail() {
    let dir =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../netmpc-design/tests/fixtures/designs");
    for name in ["robot.json", "textbook.json"] {
        let p = dir.join(name);
        if !p.exists() {
            eprintln!("fixture {} not present: skipped", p.display());
            continue;
        }
        let o = verify(&p, &["--quiet"]);
        assert!(
            o.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&o.stdout)
        );
        let mut a = DesignArtifact::load(&p).unwrap();
        let i = a.dd.sets.len() / 2;
        a.dd.sets[i] *= 1.05;
        let t = write(&a, &format!("tampered_{name}"));
        let o = verify(&t, &["--quiet"]);
        assert!(!o.status.success(), "{name}: scaled P_{i} verified");
    }
}

/// `netmpc verify D.json | head -1`: stdout closed by the reader must not panic ("failed
/// printing to stdout: Broken pipe"); the exit status still reports the verification.
/// Two variants: the read end closed before the first write (deterministic: every write
/// fails with EPIPE, since verification takes far longer than the spawn), and closed after
/// the first line, as `head -1` does.
#[test]
fn closed_stdout_is_not_a_panic() {
    use std::io::{BufRead, BufReader};
    use std::process::Stdio;
    let p = write(&analytic_design(4), "pipe.json");
    for read_first_line in [false, true] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_netmpc"))
            .arg("verify")
            .arg(&p)
            .args(["--samples", "200"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("run netmpc");
        let stdout = child.stdout.take().unwrap();
        if read_first_line {
            let mut first = String::new();
            BufReader::new(stdout).read_line(&mut first).unwrap();
            assert!(!first.is_empty(), "no first line");
        } else {
            drop(stdout);
        }
        // the read end is closed here (dropped)
        let o = child.wait_with_output().expect("wait");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            !err.contains("panicked") && !err.contains("Broken pipe"),
            "read_first_line = {read_first_line}: {err}"
        );
        assert!(
            o.status.success(),
            "read_first_line = {read_first_line}: {:?} {err}",
            o.status
        );
    }
}

/// A design with `sampling_time = 1e-300` used to pass `verify` (and `simulate` then
/// refused or `compare` aborted): the structural check refuses it, naming the field.
#[test]
fn absurd_sampling_time_fails_verification() {
    let mut a = analytic_design(4);
    a.model.sampling_time = 1e-300;
    let p = write(&a, "tiny-tc.json");
    let o = verify(&p, &[]);
    let out = String::from_utf8_lossy(&o.stdout);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{out}\n{err}");
    assert!(
        format!("{out}{err}").contains("sampling_time = 1e-300 s is outside"),
        "{out}\n{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
}
