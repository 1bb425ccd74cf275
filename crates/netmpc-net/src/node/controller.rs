//! The controller node: the clock-sync client, then the scheme's controller role once
//! per sample at phase [`CONTROLLER_PHASE`].
use super::log::{ControllerRow, RowWriter};
use super::CONTROLLER_PHASE;
use crate::clock::{NodeClock, SyncClient, SyncEstimate, TimeBase};
use crate::udp::{SharedAuth, UdpTransport};
use crate::Counters;
use netmpc_roles::roles::{ControllerRole, Transport};
use std::path::PathBuf;
use std::time::Instant;

/// Controller node settings.
#[derive(Clone, Debug)]
pub struct ControllerNodeConfig {
    /// Answered rounds wanted from the clock-sync exchange (default 8).
    pub sync_rounds: u32,
    /// Wall ns between two sync requests (default 10 ms).
    pub sync_interval_ns: i64,
    /// Stop after this many wall ns (`None`: until a stop request).
    pub duration_ns: Option<i64>,
    /// Stop at this tick (e.g. the scenario's last sample).
    pub last_tick: Option<u64>,
    /// Where to append the per-sample log.
    pub log: Option<PathBuf>,
    /// Where to write the counters (and the clock estimate): rewritten atomically every
    /// 100 samples and at exit, so a killed controller leaves recent counters behind.
    pub counters: Option<PathBuf>,
    /// Wall ns before each deadline at which the node rehearses the coming step on a
    /// copy of its state ([`ControllerRole::rehearse`]), to warm the caches for the real
    /// step (default 0: never). Measured on the robot design: in isolation a step after
    /// a 10 ms sleep takes p50 14 us against 0.5 us back to back, and 3-4.5 us after a
    /// rehearsal 100 us before it; over UDP the loop's other processes (plant, relays)
    /// run in between and the rehearsal gains nothing measurable (BENCHMARKS.md,
    /// "Controller step over UDP").
    pub rehearse_lead_ns: i64,
}

impl Default for ControllerNodeConfig {
    fn default() -> Self {
        ControllerNodeConfig {
            sync_rounds: 8,
            sync_interval_ns: 10_000_000,
            duration_ns: None,
            last_tick: None,
            log: None,
            counters: None,
            rehearse_lead_ns: 0,
        }
    }
}

/// What a controller run returns.
#[derive(Debug)]
pub struct ControllerRun {
    pub rows: Vec<ControllerRow>,
    pub counters: Counters,
    pub sync: Option<SyncEstimate>,
}

/// The controller node.
pub struct ControllerNode {
    pub io: UdpTransport,
    pub controller: Box<dyn ControllerRole>,
    pub cfg: ControllerNodeConfig,
    pub sync_auth: SharedAuth,
    clock: NodeClock,
}

impl ControllerNode {
    pub fn new(
        io: UdpTransport,
        controller: Box<dyn ControllerRole>,
        cfg: ControllerNodeConfig,
        sync_auth: SharedAuth,
    ) -> Self {
        ControllerNode {
            io,
            controller,
            cfg,
            sync_auth,
            clock: NodeClock::new(),
        }
    }

    /// The NTP-like exchange with the plant (the time master). Retries until enough
    /// rounds are answered, the deadline passes or a stop is requested.
    pub fn sync(
        &mut self,
        deadline_ns: i64,
        stop: &dyn Fn() -> bool,
    ) -> Option<(SyncEstimate, TimeBase)> {
        let clock = self.clock;
        let mut client = SyncClient::new();
        let auth = self.sync_auth.clone();
        // Codec datagrams arriving before the time base is known are filtered at tick -1
        // (nothing is future) and discarded below.
        let dummy = TimeBase {
            epoch_ns: i64::MAX / 4,
            tick_ns: 1,
        };
        let mut buf = Vec::with_capacity(80);
        // At least `sync_rounds` answered rounds; more (up to 8x) while the best RTT is
        // above a quarter of the tick, the offset error bound being RTT / 2.
        loop {
            let answered = client.answered() as u32;
            if answered >= 8 * self.cfg.sync_rounds.max(1) {
                break;
            }
            if answered >= self.cfg.sync_rounds {
                match client.estimate() {
                    Some((e, tb)) if e.rtt_ns <= (tb.tick_ns / 4) as i64 => break,
                    _ => {}
                }
            }
            let now = clock.now_ns();
            if now >= deadline_ns || stop() {
                break;
            }
            client.request(auth.as_ref(), clock.now_ns(), &mut buf);
            self.io.send_raw(&buf);
            let until = (now + self.cfg.sync_interval_ns).min(deadline_ns);
            let a2 = auth.clone();
            let c = &mut client;
            self.io.poll_until(
                &clock,
                &dummy,
                until,
                &mut |d, t4, io: &mut UdpTransport| {
                    if let Err(e) = c.on_response(a2.as_ref(), d, t4) {
                        io.counters.reject(e.reason());
                    }
                },
                stop,
            );
        }
        let mut junk = Vec::new();
        self.io.recv(0, &mut junk);
        self.io.clear_accepted();
        client.estimate()
    }

    /// Sync, then run until the duration, the last tick or a stop request.
    pub fn run(&mut self, stop: &dyn Fn() -> bool) -> std::io::Result<ControllerRun> {
        let clock = self.clock;
        let start = clock.now_ns();
        let end = self.cfg.duration_ns.map(|d| start + d).unwrap_or(i64::MAX);
        let mut counters_extra = Counters::default();
        let mut rows = Vec::new();
        let Some((est, base)) = self.sync(end, stop) else {
            counters_extra.add("sync_failed", 1);
            let counters = self.save_counters(&counters_extra, 0, None, true);
            return Ok(ControllerRun {
                rows,
                counters,
                sync: None,
            });
        };
        let mut log = match &self.cfg.log {
            Some(p) => Some(RowWriter::append(p, super::log::CONTROLLER_FLUSH_EVERY)?),
            None => None,
        };
        // Late-sync fences: a restarted controller does not answer samples it missed.
        let first = (base.tick_at(clock.now_ns()) + 1).max(0) as u64;
        let late_auth = self.sync_auth.clone();
        let mut on_sync = move |d: &[u8], _t: i64, io: &mut UdpTransport| {
            // Sync datagrams after the exchange: verified first (forged: bad_mac).
            let why = crate::clock::late_sync_reject(late_auth.as_ref(), d);
            io.counters.reject(why.reason());
        };
        let mut arrived: Vec<Vec<u8>> = Vec::new();
        let mut out = Vec::with_capacity(128);
        let mut newest_meas: Option<u64> = None;
        let mut t = first;
        let mut next_save = 100;
        loop {
            if self.cfg.last_tick.is_some_and(|l| t > l) {
                break;
            }
            let due = base.at(t, CONTROLLER_PHASE);
            if due >= end {
                break;
            }
            let lead = self.cfg.rehearse_lead_ns;
            if lead > 0 && due - lead > clock.now_ns() {
                self.io
                    .poll_until(&clock, &base, due - lead, &mut on_sync, stop);
                if stop() {
                    break;
                }
                self.controller.rehearse(t);
            }
            self.io.poll_until(&clock, &base, due, &mut on_sync, stop);
            if stop() {
                break;
            }
            // If the node fell behind by more than a tick, skip to the current one.
            let now_tick = base.tick_at(clock.now_ns());
            if now_tick > t as i64 + 1 {
                counters_extra.add("skipped_ticks", now_tick as u64 - t - 1);
                t = now_tick as u64 - 1;
            }
            arrived.clear();
            self.io.recv(t, &mut arrived);
            for a in &self.io.accepted {
                newest_meas = Some(newest_meas.map_or(a.stamp, |o| o.max(a.stamp)));
            }
            self.io.clear_accepted();
            out.clear();
            let t0 = Instant::now();
            let rep = self.controller.step(t, &arrived, &mut out);
            let step_ns = t0.elapsed().as_nanos() as u64;
            let tx_bits = 8 * out.len() as u64;
            if !out.is_empty() {
                self.io.send(t, &out);
            }
            let row = ControllerRow {
                t,
                tau_sc: newest_meas.map_or(-1, |s| t as i64 - s as i64),
                branch: rep.branch.to_string(),
                family: rep.family.map(str::to_string),
                index: rep.index,
                certified: rep.certified,
                solve_ns: rep.solve_ns,
                step_ns,
                infeasible: rep.infeasible,
                tx_bits,
                rejected: rep
                    .rejected
                    .iter()
                    .map(|(r, k)| (r.to_string(), *k))
                    .collect(),
                window: rep.window,
            };
            if let Some(l) = log.as_mut() {
                l.write(&row)?;
            }
            rows.push(row);
            t += 1;
            if rows.len() >= next_save {
                next_save += 100;
                // Not fsynced: an fsync inside the loop stalled the node for several
                // ticks on a virtual disk (samples logged `offline`).
                self.save_counters(&counters_extra, rows.len(), Some(est), false);
            }
        }
        if let Some(l) = log.as_mut() {
            l.flush()?;
        }
        let counters = self.save_counters(&counters_extra, rows.len(), Some(est), true);
        Ok(ControllerRun {
            rows,
            counters,
            sync: Some(est),
        })
    }

    /// The node's counters; written to `cfg.counters` when set (best effort), with
    /// `fsync` when `durable` (the final snapshot), else only renamed into place.
    fn save_counters(
        &self,
        extra: &Counters,
        steps: usize,
        sync: Option<SyncEstimate>,
        durable: bool,
    ) -> Counters {
        let mut counters = self.io.counters.clone();
        for (k, v) in &extra.extra {
            counters.add(k, *v);
        }
        counters.add("steps", steps as u64);
        if let Some(p) = &self.cfg.counters {
            if let Ok(mut v) = serde_json::to_value(&counters) {
                if let (Some(o), Some(s)) = (v.as_object_mut(), sync) {
                    o.insert("clock".into(), serde_json::to_value(s).unwrap_or_default());
                }
                let text = serde_json::to_string_pretty(&v).unwrap_or_default() + "\n";
                let _ = if durable {
                    crate::ready::write_atomic(p, text.as_bytes())
                } else {
                    crate::ready::write_atomic_unsynced(p, text.as_bytes())
                };
            }
        }
        counters
    }
}
