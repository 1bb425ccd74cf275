//! Tampered designs must fail certification (issue 2 §5): the analytic design always,
//! and the synthesised fixtures `tests/fixtures/designs/*.json` when they exist.
use netmpc_design::artifact::DesignArtifact;
use netmpc_design::certify::{analytic::analytic_design, certify};
use std::path::Path;
#[path = "support/tamper.rs"]
mod tamper;
use tamper::{assert_fails, new_failures, settings};

/// Scaling a set no constraint is tight on can leave a *valid* design; it is then caught
/// only by the recorded margins of the stored claims (what `netmpc verify` compares).
fn assert_fails_or_margins_differ(base: &DesignArtifact, a: &DesignArtifact, what: &str) {
    if new_failures(base, a).is_empty() {
        let mm = certify(a, &settings()).compare_with_stored(&a.claims);
        assert!(
            !mm.is_empty(),
            "{what}: neither a new failed check nor a margin mismatch"
        );
        eprintln!(
            "{what}: no new failed check; caught by {} recorded margins",
            mm.len()
        );
    }
}

/// The tampering suite of the issue. On a base that already fails some checks, each
/// tampering must break a check that held before.
fn tamper_suite(base: &DesignArtifact, tag: &str) {
    let r = certify(base, &settings());
    if !r.all_hold() {
        eprintln!(
            "{tag}: the untampered design already fails {} checks, e.g. {:?}",
            r.failures().len(),
            r.failures()
                .iter()
                .take(5)
                .map(|c| &c.name)
                .collect::<Vec<_>>()
        );
    }
    let nd = base.dd.sets.len() - 1;
    let i = (nd / 2).max(1);
    for fac in [1.05, 0.95] {
        let mut a = base.clone();
        a.dd.sets[i] *= fac;
        if base.dd.increment_model == netmpc_design::model::IncrementModel::Global {
            // Global radii scale with sqrt(P): always caught by the radii or a tight set.
            assert_fails(
                base,
                &a,
                &format!("{tag}: dd P_{i} scaled by {fac}"),
                &["dd.", "cond2"],
            );
        } else {
            assert_fails_or_margins_differ(base, &a, &format!("{tag}: dd P_{i} scaled by {fac}"));
        }
        let ni = base.iod.sets.len() - 1;
        let k = (ni / 2).max(1);
        let mut a = base.clone();
        a.iod.sets[k] *= fac;
        assert_fails_or_margins_differ(base, &a, &format!("{tag}: iod P_{k} scaled by {fac}"));
    }
    // Terminal gain entry.
    let mut a = base.clone();
    let g = a.dd.gain[(0, 0)];
    a.dd.gain[(0, 0)] = g + 1e-3 * (1.0 + g.abs());
    assert_fails(
        base,
        &a,
        &format!("{tag}: dd gain perturbed"),
        &["dd.terminal.gain"],
    );
    // The largest radius of a step set to 0 (meaningful when the family charges a delay).
    for (fam, f) in [("dd", &base.dd), ("iod", &base.iod)] {
        let steps = f.radii.len() - 1;
        let best = (0..steps)
            .flat_map(|k| (0..f.radii[k].len()).map(move |j| (k, j)))
            .max_by(|x, y| f.radii[x.0][x.1].total_cmp(&f.radii[y.0][y.1]));
        let Some((k, j)) = best.filter(|&(k, j)| f.radii[k][j] > 1e-6) else {
            eprintln!("{tag}: {fam} charges no delay (all radii 0): radius tampering skipped");
            continue;
        };
        let mut a = base.clone();
        if fam == "dd" {
            a.dd.radii[k][j] = 0.0;
        } else {
            a.iod.radii[k][j] = 0.0;
        }
        let step = format!("{fam}.radii.step{}", k + 1);
        assert_fails(
            base,
            &a,
            &format!("{tag}: {fam} r_{{{k},{j}}} zeroed"),
            &[&step],
        );
    }
    // Two sets swapped.
    let mut a = base.clone();
    a.dd.sets.swap(1, nd);
    assert_fails(
        base,
        &a,
        &format!("{tag}: dd sets 1 and {nd} swapped"),
        &["dd.seq"],
    );
    // t_sup index too small.
    let tsup_ok = r.get("cond22.tsup").is_some_and(|c| c.holds());
    if !tsup_ok {
        eprintln!("{tag}: cond22.tsup already fails: t_sup tampering skipped");
    }
    if base.t_sup.index > 0 && tsup_ok {
        let mut a = base.clone();
        a.t_sup.index -= 1;
        assert_fails(
            base,
            &a,
            &format!("{tag}: t_sup too small"),
            &["cond22.tsup"],
        );
    }
    // tau_max breaking (24).
    let mut a = base.clone();
    a.tau_max = a.model.network.mati / 2 + 1;
    assert_fails(
        base,
        &a,
        &format!("{tag}: tau_max breaks (24)"),
        &["cond24"],
    );
}

#[test]
fn tampered_analytic_design_fails() {
    let base = analytic_design(4);
    assert!(certify(&base, &settings()).all_hold());
    tamper_suite(&base, "analytic");
}

#[test]
fn analytic_specific_tampering_fails() {
    let base = &analytic_design(4);
    // A sequence gain entry: the step and the input rows break.
    let mut a = base.clone();
    a.dd.gains[2][(0, 1)] = 3.0;
    assert_fails(
        base,
        &a,
        "dd K_2 perturbed",
        &["dd.seq.step2", "dd.seq.input.set2"],
    );
    // A free-model radius zeroed.
    let mut a = base.clone();
    a.iod.radii[1][1] = 0.0;
    assert_fails(base, &a, "iod radius zeroed", &["iod.radii.step2"]);
    // The terminal certificate: Pb scaled breaks lk_p consistency and the LMI's T_0.
    let mut a = base.clone();
    if let netmpc_design::artifact::TerminalCertificate::DescriptorLk { pb, .. } =
        &mut a.dd.terminal.certificate
    {
        *pb *= 3.0;
    }
    assert_fails(base, &a, "Pb scaled", &["dd.terminal"]);
    // Increment shape too small for the operating region.
    let mut a = base.clone();
    a.dd.increment_shape = Some(netmpc_design::matrix::Mat::identity(2, 2) * 100.0);
    assert_fails(base, &a, "D too small", &["dd.increment.contains"]);
}

#[test]
fn tampered_fixtures_fail() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/designs");
    let mut seen = 0;
    for name in ["robot.json", "textbook.json"] {
        let p = dir.join(name);
        if !p.exists() {
            eprintln!("fixture {} not present yet: skipped", p.display());
            continue;
        }
        let a = DesignArtifact::load(&p).expect("fixture loads");
        tamper_suite(&a, name);
        seen += 1;
    }
    eprintln!("{seen} fixtures tampered");
}
