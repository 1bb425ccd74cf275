//! Merge the plant and controller logs of a UDP run into the simulator's outputs: one
//! [`netmpc_sim::engine::StepRecord`] per plant sample, fed to the same
//! [`netmpc_sim::output::TraceWriter`] and [`netmpc_sim::output::SummaryBuilder`] as
//! `netmpc simulate`, so `trace.csv` and `summary.json` have the same format.
//!
//! Samples at which no controller row exists (controller down, or not yet synced) get
//! the branch [`OFFLINE_BRANCH`], no set, not certified; `tau_sc` keeps counting from
//! the newest measurement the controller had used. They are counted in
//! `controller_branches["offline"]` of the summary.
//!
//! With [`MergeConfig::window`] (the countdown controller) an escape is what it is in the
//! simulator: a certified claim failing on the true window, checked by the same
//! [`netmpc_sim::window_check::WindowClaimCheck`] from the plant's states and applied
//! commands and the controller's reports; the plant node's outer-set flags are not used.
use super::log::{ControllerRow, PlantRow};
use netmpc_artifact::matrix::Mat;
use netmpc_roles::roles::{ActuatorReport, ControllerReport};
use netmpc_sim::engine::StepRecord;
use netmpc_sim::output::{Summary, SummaryBuilder, TraceWriter};
use netmpc_sim::window_check::WindowClaimCheck;
use std::collections::{BTreeMap, HashMap};

/// Controller branch written for samples without a controller.
pub const OFFLINE_BRANCH: &str = "offline";

/// Settings of the merge.
#[derive(Clone, Debug)]
pub struct MergeConfig {
    pub scheme: String,
    pub seed: u64,
    pub sampling_time: f64,
    /// `mati - tau_c_max` (engine's data-loss age).
    pub data_loss_age: u32,
    pub n: usize,
    pub m: usize,
    /// The window sequence `(h, M_0..M_N)` when the controller ran the countdown.
    pub window: Option<(usize, Vec<Mat>)>,
}

/// Interns branch/family/reason names (the report types hold `&'static str`). The set of
/// names is small and bounded by the roles' vocabularies.
#[derive(Default)]
struct Interner(HashMap<String, &'static str>);

impl Interner {
    fn get(&mut self, s: &str) -> &'static str {
        if let Some(v) = self.0.get(s) {
            return v;
        }
        let v: &'static str = Box::leak(s.to_string().into_boxed_str());
        self.0.insert(s.to_string(), v);
        v
    }
}

/// Merge; writes each row to `trace` when given, returns the summary.
pub fn merge(
    cfg: &MergeConfig,
    plant: &[PlantRow],
    controller: &[ControllerRow],
    mut trace: Option<&mut TraceWriter>,
) -> std::io::Result<Summary> {
    let mut by_t: BTreeMap<u64, &ControllerRow> = BTreeMap::new();
    for r in controller {
        by_t.insert(r.t, r); // a restarted controller's later row wins
    }
    let mut names = Interner::default();
    let mut b = SummaryBuilder::new(&cfg.scheme, cfg.seed, cfg.sampling_time, cfg.n, cfg.m);
    let mut newest_meas: Option<i64> = None;
    let mut window = cfg
        .window
        .as_ref()
        .map(|(h, sets)| WindowClaimCheck::new(*h, sets.clone()));
    for p in plant {
        let c = by_t.get(&p.t);
        let (report, tau_sc, controller_ns, tx_bits) = match c {
            Some(c) => {
                if c.tau_sc >= 0 {
                    newest_meas = Some(c.t as i64 - c.tau_sc);
                }
                let rep = ControllerReport {
                    branch: names.get(&c.branch),
                    family: c.family.as_deref().map(|f| names.get(f)),
                    index: c.index,
                    certified: c.certified,
                    solve_ns: c.solve_ns,
                    infeasible: c.infeasible,
                    rejected: c.rejected.iter().map(|(r, k)| (names.get(r), *k)).collect(),
                    window: c.window,
                };
                (rep, c.tau_sc, c.step_ns, c.tx_bits)
            }
            None => (
                ControllerReport {
                    branch: OFFLINE_BRANCH,
                    ..Default::default()
                },
                newest_meas.map_or(-1, |s| p.t as i64 - s),
                0,
                0,
            ),
        };
        let act = ActuatorReport {
            branch: names.get(&p.branch),
            stamp: None,
            seq: None,
            rejected: p.rejected.iter().map(|(r, k)| (names.get(r), *k)).collect(),
        };
        let data_loss = tau_sc < 0 || tau_sc >= cfg.data_loss_age as i64;
        let escaped = match window.as_mut() {
            Some(w) => w.step(p.t, &p.x, p.applied, report.window.as_ref()),
            None => p.escaped,
        };
        let rec = StepRecord {
            t: p.t,
            time: p.t as f64 * cfg.sampling_time,
            x: &p.x,
            u: &p.u,
            tau_sc,
            tau_ca: p.tau_ca,
            data_loss,
            feedback_loss: p.feedback_loss,
            controller: &report,
            actuator: &act,
            controller_ns,
            tx_bits,
            sc_bits: p.sc_bits,
            escaped,
            input_ratio: p.input_ratio,
            pldi_valid: p.pldi_valid,
        };
        b.add(&rec);
        if let Some(w) = trace.as_deref_mut() {
            w.write(&rec)?;
        }
    }
    if let Some(w) = trace {
        w.flush()?;
    }
    let mut s = b.finish();
    if let Some(w) = &window {
        s.window_claim_checks = Some(w.checks());
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use netmpc_roles::roles::WindowClaim;

    fn prow(t: u64) -> PlantRow {
        PlantRow {
            t,
            x: vec![1.0, 0.0],
            u: vec![0.5],
            tau_ca: 0,
            feedback_loss: false,
            branch: "1.1".into(),
            rejected: vec![],
            input_ratio: 0.5,
            escaped: false,
            pldi_valid: None,
            sc_bits: 96,
            jitter_ns: 0,
            applied: Some(t),
        }
    }

    fn crow(t: u64, tau_sc: i64) -> ControllerRow {
        ControllerRow {
            t,
            tau_sc,
            branch: "1.1.3.1b".into(),
            family: Some("iod".into()),
            index: Some(3),
            certified: true,
            solve_ns: 1000,
            step_ns: 2000,
            infeasible: false,
            tx_bits: 160,
            rejected: vec![],
            window: None,
        }
    }

    #[test]
    fn offline_samples_and_ages() {
        let cfg = MergeConfig {
            scheme: "ncs-mpc".into(),
            seed: 1,
            sampling_time: 0.01,
            data_loss_age: 5,
            n: 2,
            m: 1,
            window: None,
        };
        let plant: Vec<_> = (0..10).map(prow).collect();
        // Controller up at 0..=2, down 3..=8, back at 9.
        let ctrl = vec![crow(0, 0), crow(1, 0), crow(2, 1), crow(9, 0)];
        let mut buf = Vec::new();
        {
            let sink: Box<dyn std::io::Write + Send> = Box::new(std::io::Cursor::new(Vec::new()));
            let mut w = TraceWriter::new(sink, 2, 1, 0.01).unwrap();
            let s = merge(&cfg, &plant, &ctrl, Some(&mut w)).unwrap();
            assert_eq!(s.steps, 10);
            assert_eq!(s.controller_branches.get(OFFLINE_BRANCH), Some(&6));
            // Newest measurement stamp 1 (t=2, tau 1): ages at 3..=8 are 2..=7; >= 5 at 6, 7, 8.
            assert_eq!(s.data_loss_steps, 3);
            assert_eq!(s.uncertified_steps, 6);
            assert!((s.iae - 0.1).abs() < 1e-12);
            buf.push(s);
        }
    }

    /// With the window sequence given, escapes are the countdown's claims on the true
    /// window (netmpc_sim::window_check), not the plant's outer-set flags.
    #[test]
    fn window_claims_replace_the_outer_set_escapes() {
        let cfg = MergeConfig {
            scheme: "ncs-mpc".into(),
            seed: 1,
            sampling_time: 0.01,
            data_loss_age: 5,
            n: 2,
            m: 1,
            // h = 0, M_i = I / 4: |x| <= 2 holds the claims.
            window: Some((0, vec![Mat::identity(2, 2) * 0.25; 4])),
        };
        let mut plant: Vec<_> = (0..3).map(prow).collect();
        plant.iter_mut().for_each(|p| p.escaped = true);
        plant[2].x = vec![3.0, 0.0];
        let claim = |t: u64| WindowClaim {
            slot: t,
            issued: t,
            index: 3 - t as usize,
            sample: t,
            anchor: Some((0, 3)),
            margin: 0,
            certified: true,
        };
        let ctrl: Vec<_> = (0..3)
            .map(|t| ControllerRow {
                window: Some(claim(t)),
                ..crow(t, 0)
            })
            .collect();
        let s = merge(&cfg, &plant, &ctrl, None).unwrap();
        assert_eq!(s.window_claim_checks, Some(3));
        assert_eq!(s.escapes, 1, "only the claim at t = 2 fails (|x| = 3)");
        let s = merge(
            &MergeConfig {
                window: None,
                ..cfg
            },
            &plant,
            &ctrl,
            None,
        )
        .unwrap();
        assert_eq!((s.escapes, s.window_claim_checks), (3, None));
    }
}
