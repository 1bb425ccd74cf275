//! The terminal window check (docs/theory.md §11, "The terminal window check") on the double
//! integrator fixture (`tests/fixtures/designs/textbook.json`, written by `netmpc design
//! examples/textbook/double_integrator.toml`):
//!
//! - its DD terminal (`h = 4`) fails the window input rows at `tau = 1..4`: the sup of
//!   `|K_0 x(t - tau)| / ubar` over `{V_0 <= 1}` is 0.975, 1.114, 1.277, 1.49, 1.847;
//! - the numbers are cross-checked by an independent route: the Schur complement of the
//!   window matrix (the shape of the projection of `{V_0 <= 1}` on `x(t - tau)`), and an
//!   explicit history attaining the sup, whose functional is evaluated by the sum formula
//!   of `V` (not by the window matrix) and whose next input leaves U;
//! - the decrease holds for every vertex and delay, and `verify` records both claims;
//! - tampering with the certificate breaks the window claims.
use netmpc_design::artifact::{ClaimStatus, DesignArtifact, FamilyId, TerminalCertificate};
use netmpc_design::certify::window::{analyse_artifact, lk_window_matrix, selector, window_map};
use netmpc_design::certify::{certify, CertifySettings};
use netmpc_design::matrix::Mat;
use std::path::Path;

/// The shipped fixture; a missing fixture fails the test (issue 17).
fn fixture() -> Option<DesignArtifact> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/designs/textbook.json");
    assert!(p.exists(), "fixture {} is missing", p.display());
    Some(DesignArtifact::load(&p).expect("fixture loads"))
}

fn settings() -> CertifySettings {
    CertifySettings::default()
        .with_samples(100)
        .with_sim_steps(20)
}

/// `V` of a history `hist[k] = x(t - k)` by the sum formula of the descriptor functional.
fn v_sum(p: &Mat, s: &Mat, r: &Mat, h: usize, hist: &[Mat]) -> f64 {
    let q = |m: &Mat, x: &Mat| (x.transpose() * m * x)[(0, 0)];
    let mut v = q(p, &hist[0]);
    for m in 1..=h {
        let y = &hist[m - 1] - &hist[m];
        v += q(s, &hist[m]) + (h * (h - m + 1)) as f64 * q(r, &y);
    }
    v
}

#[test]
fn double_integrator_terminal_fails_window_input_rows_at_tau_1_to_4() {
    let Some(a) = fixture() else { return };
    let f = &a.dd;
    assert_eq!(
        f.terminal.delay, 4,
        "the fixture's DD terminal is synthesised at h = 4"
    );
    let w = analyse_artifact(&a, FamilyId::Dd, 1e-9).expect("LK terminal");
    eprintln!("dd gauges {:?}, decrease {:?}", w.input_gauge, w.decrease);
    // The issue's figures were measured on the fixture of that time; the fixture was
    // regenerated since (rigorous certificates, strict nesting), which moves the terminal by
    // well under 1 %. The gauges themselves are cross-checked independently below.
    let issue = [0.975, 1.114, 1.277, 1.49, 1.847];
    for (tau, (g, want)) in w.input_gauge.iter().zip(issue).enumerate() {
        assert!(
            (g - want).abs() < 1e-2 * want,
            "tau = {tau}: gauge {g}, issue {want}"
        );
        assert_eq!(*g > 1.0, tau >= 1, "tau = {tau}: gauge {g}");
    }
    assert!(w.decrease.iter().all(|r| *r < 1.0), "{:?}", w.decrease);
    assert_eq!(w.delay_margin, Some(0));
    // The IOD terminal (h = mati - 1 = 7) fails only at tau = 7 (issue: 1.046).
    let wi = analyse_artifact(&a, FamilyId::Iod, 1e-9).expect("LK terminal");
    assert_eq!(wi.h, 7);
    assert!(
        (wi.input_gauge[7] - 1.046).abs() < 1e-2 * 1.046,
        "{:?}",
        wi.input_gauge
    );
    assert_eq!(wi.delay_margin, Some(6));
}

#[test]
fn window_gauges_agree_with_schur_complement_and_an_attaining_history() {
    let Some(a) = fixture() else { return };
    let f = &a.dd;
    let t = &f.terminal;
    let (p, s, r) = (
        t.lk_p.clone().unwrap(),
        t.lk_s.clone().unwrap(),
        t.lk_r.clone().unwrap(),
    );
    let h = t.delay as usize;
    let n = p.nrows();
    let ubar = match a.model.input {
        netmpc_design::model::InputSet::Ball { u_radius } => u_radius,
        _ => panic!("the double integrator has a ball input set"),
    };
    let m = lk_window_matrix(&p, &s, &r, h);
    let w = analyse_artifact(&a, FamilyId::Dd, 1e-9).unwrap();
    let k = &f.gain; // 1 x n
    for tau in 0..=h {
        // Schur complement: permute block tau first, eliminate the rest.
        let rest: Vec<usize> = (0..=h).filter(|b| *b != tau).collect();
        let et = selector(n, h, tau);
        let er = Mat::from_fn(n * h, n * (h + 1), |i, c| {
            let blk = rest[i / n];
            if c == blk * n + i % n {
                1.0
            } else {
                0.0
            }
        });
        let mtt = &et * &m * et.transpose();
        let mtr = &et * &m * er.transpose();
        let mrr = &er * &m * er.transpose();
        let schur = &mtt - &mtr * mrr.clone().try_inverse().unwrap() * mtr.transpose();
        let wt = schur.try_inverse().unwrap();
        let g = ((k * &wt * k.transpose())[(0, 0)]).sqrt() / ubar;
        assert!(
            (g - w.input_gauge[tau]).abs() < 1e-9 * g.max(1.0),
            "tau {tau}: schur {g} vs window {}",
            w.input_gauge[tau]
        );
        // The attaining history z* = M^-1 E_tau' K' / sqrt(K W K'): V(z*) = 1 by the sum
        // formula, and K x*(t - tau) = g ubar.
        let mi = m.clone().try_inverse().unwrap();
        let c = (k * &et).transpose();
        let kwk = (c.transpose() * &mi * &c)[(0, 0)];
        let z = &mi * &c / kwk.sqrt();
        let hist: Vec<Mat> = (0..=h).map(|b| z.rows(b * n, n).into_owned()).collect();
        let v = v_sum(&p, &s, &r, h, &hist);
        assert!((v - 1.0).abs() < 1e-9, "tau {tau}: V(z*) = {v}");
        let u = (k * &hist[tau])[(0, 0)];
        assert!((u.abs() / ubar - g).abs() < 1e-9);
        // One step of the delayed closed loop from z*: V does not increase (decrease),
        // while the applied input is outside U for tau >= 1 (a counterexample window).
        for vx in &a.model.vertices {
            let zn = window_map(&vx.phi, &vx.g, k, h, tau) * &z;
            let hn: Vec<Mat> = (0..=h).map(|b| zn.rows(b * n, n).into_owned()).collect();
            let vn = v_sum(&p, &s, &r, h, &hn);
            assert!(vn <= 1.0 + 1e-12, "tau {tau}: V rose to {vn}");
            assert!(
                (hn[1].clone() - &hist[0]).norm() < 1e-15,
                "the window shifts"
            );
        }
        assert_eq!(u.abs() > ubar, tau >= 1);
    }
}

#[test]
fn verify_records_the_window_claims_with_their_entry_condition() {
    let Some(a) = fixture() else { return };
    let r = certify(&a, &settings());
    for fam in ["dd", "iod"] {
        let d = r
            .get(&format!("{fam}.terminal.window.decrease"))
            .expect("decrease claim");
        assert_eq!(d.status, ClaimStatus::Certified, "{}", d.detail);
        assert!(d.detail.contains("entry: any window"));
        let i = r
            .get(&format!("{fam}.terminal.window.input"))
            .expect("input claim");
        assert_eq!(i.status, ClaimStatus::Certified, "{}", i.detail);
    }
    let i = r.get("dd.terminal.window.input").unwrap();
    assert!(i.detail.contains("h_w = 0 of h = 4"), "{}", i.detail);
    assert!(
        i.detail.contains("NOT certified for tau = 1..4"),
        "{}",
        i.detail
    );
    let i = r.get("iod.terminal.window.input").unwrap();
    assert!(i.detail.contains("h_w = 6 of h = 7"), "{}", i.detail);
    // The scaled-coordinate re-check from the raw certificate agrees with the artifact's
    // stored LK matrices (original coordinates): same gauges up to rounding.
    let w = analyse_artifact(&a, FamilyId::Dd, 1e-9).unwrap();
    let g4 = format!("{:.4}", w.input_gauge[4]);
    assert!(
        i.detail.contains("gauges")
            && r.get("dd.terminal.window.input")
                .unwrap()
                .detail
                .contains(&g4)
    );
}

#[test]
fn tampered_certificate_breaks_the_window_claims() {
    let Some(base) = fixture() else { return };
    let r0 = certify(&base, &settings());
    let d0 = r0.get("dd.terminal.window.decrease").unwrap().margin;
    // A larger gain in the certificate: the window maps change; the decrease fails.
    let mut a = base.clone();
    if let TerminalCertificate::DescriptorLk { y, .. } = &mut a.dd.terminal.certificate {
        *y *= 3.0;
    }
    let r = certify(&a, &settings());
    let d = r.get("dd.terminal.window.decrease").unwrap();
    assert_eq!(
        d.status,
        ClaimStatus::Violated,
        "Y x 3: {} ({})",
        d.margin,
        d.detail
    );
    // A shrunk Rb: the functional changes; the re-checked margin differs from the stored
    // claims of a design certified before the edit.
    let mut b = base.clone();
    b.claims = r0.to_claims();
    if let TerminalCertificate::DescriptorLk { rb, .. } = &mut b.dd.terminal.certificate {
        *rb *= 0.5;
    }
    let rb = certify(&b, &settings());
    let mm = rb.compare_with_stored(&b.claims);
    assert!(
        mm.iter().any(|x| x.name.starts_with("dd.terminal.window")),
        "Rb x 0.5 (decrease margin {d0} -> {}): {mm:#?}",
        rb.get("dd.terminal.window.decrease").unwrap().margin
    );
}
