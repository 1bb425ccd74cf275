//! The impairment decision for one datagram: outage windows, loss (Bernoulli or
//! Gilbert-Elliott), delay, duplication and reordering. Pure logic over a seeded RNG, so
//! a relay run is reproducible from `--seed` given the arrival times.
use super::spec::{DelaySpec, LossSpec, Outage, ReorderSpec, SpecError, WindowSpec};
use rand::{Rng, SeedableRng};

/// Everything a relay does to traffic (plant-time units).
#[derive(Clone, Debug, PartialEq)]
pub struct Impairments {
    pub delay: DelaySpec,
    pub loss: LossSpec,
    /// Probability of sending a second copy.
    pub duplicate: f64,
    pub reorder: Option<ReorderSpec>,
    pub outages: Vec<Outage>,
    pub windows: Vec<WindowSpec>,
    /// Sampling period (plant seconds) for delays given in samples.
    pub period: Option<f64>,
}

impl Default for Impairments {
    fn default() -> Self {
        Impairments {
            delay: DelaySpec::None,
            loss: LossSpec::None,
            duplicate: 0.0,
            reorder: None,
            outages: Vec::new(),
            windows: Vec::new(),
            period: None,
        }
    }
}

impl Impairments {
    /// Check every time value resolves (samples need a period).
    pub fn validate(&self) -> Result<(), SpecError> {
        self.delay.validate(self.period)?;
        for w in &self.windows {
            if let Some(d) = &w.delay {
                d.validate(self.period)?;
            }
        }
        if let Some(r) = &self.reorder {
            r.extra.seconds(self.period)?;
        }
        Ok(())
    }
}

/// What happens to one datagram.
#[derive(Clone, Debug, PartialEq)]
pub enum Fate {
    /// Forward copies after these delays (plant seconds); more than one = duplicated.
    Forward { delays: Vec<f64>, reordered: bool },
    /// Dropped by the loss model.
    Lost,
    /// Dropped by a scheduled outage.
    Outage,
}

/// Stateful impairment engine (the Gilbert-Elliott state lives here).
#[derive(Debug)]
pub struct Impairer {
    cfg: Impairments,
    rng: rand::rngs::StdRng,
    ge_bad: bool,
}

impl Impairer {
    pub fn new(cfg: Impairments, seed: u64) -> Self {
        Impairer {
            cfg,
            rng: rand::rngs::StdRng::seed_from_u64(seed),
            ge_bad: false,
        }
    }

    pub fn config(&self) -> &Impairments {
        &self.cfg
    }

    /// Decide the fate of a datagram received at plant time `t` (seconds since the relay
    /// epoch). Before the epoch (`t < 0`, the pre-roll used by the clock sync) traffic
    /// passes unimpaired.
    pub fn decide(&mut self, t: f64) -> Fate {
        if t < 0.0 {
            return Fate::Forward {
                delays: vec![0.0],
                reordered: false,
            };
        }
        if self.cfg.outages.iter().any(|o| o.contains(t)) {
            return Fate::Outage;
        }
        let win = self.cfg.windows.iter().find(|w| w.contains(t));
        let loss = win
            .and_then(|w| w.loss.as_ref())
            .unwrap_or(&self.cfg.loss)
            .clone();
        let delay = win
            .and_then(|w| w.delay.as_ref())
            .unwrap_or(&self.cfg.delay)
            .clone();
        let dup = win.and_then(|w| w.duplicate).unwrap_or(self.cfg.duplicate);
        if self.lost(&loss) {
            return Fate::Lost;
        }
        let period = self.cfg.period;
        let draw = |rng: &mut rand::rngs::StdRng| delay.sample(rng, period).unwrap_or(0.0);
        let mut delays = vec![draw(&mut self.rng)];
        let mut reordered = false;
        if let Some(r) = self.cfg.reorder {
            if r.p > 0.0 && self.rng.random_bool(r.p) {
                delays[0] += r.extra.seconds(period).unwrap_or(0.0);
                reordered = true;
            }
        }
        if dup > 0.0 && self.rng.random_bool(dup) {
            delays.push(draw(&mut self.rng));
        }
        Fate::Forward { delays, reordered }
    }

    fn lost(&mut self, loss: &LossSpec) -> bool {
        match *loss {
            LossSpec::None => false,
            LossSpec::Bernoulli(p) => p > 0.0 && self.rng.random_bool(p),
            LossSpec::GilbertElliott {
                p_gb,
                p_bg,
                loss_good,
                loss_bad,
            } => {
                // Step the chain, then draw the loss in the new state.
                let flip = if self.ge_bad { p_bg } else { p_gb };
                if flip > 0.0 && self.rng.random_bool(flip) {
                    self.ge_bad = !self.ge_bad;
                }
                let h = if self.ge_bad { loss_bad } else { loss_good };
                h > 0.0 && self.rng.random_bool(h)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn count(imp: &mut Impairer, n: usize, t: f64) -> (usize, usize, usize) {
        let (mut lost, mut out, mut dup) = (0, 0, 0);
        for _ in 0..n {
            match imp.decide(t) {
                Fate::Lost => lost += 1,
                Fate::Outage => out += 1,
                Fate::Forward { delays, .. } => dup += delays.len() - 1,
            }
        }
        (lost, out, dup)
    }

    #[test]
    fn bernoulli_rate_and_outage() {
        let cfg = Impairments {
            loss: LossSpec::Bernoulli(0.2),
            outages: vec![Outage {
                start: 1.0,
                end: 2.0,
            }],
            ..Default::default()
        };
        let mut imp = Impairer::new(cfg, 7);
        let (lost, out, _) = count(&mut imp, 10_000, 0.5);
        assert_eq!(out, 0);
        // 0.2 * 10000 = 2000, sd = 40.
        assert!((lost as i64 - 2000).abs() < 200, "lost={lost}");
        let (lost, out, _) = count(&mut imp, 100, 1.5);
        assert_eq!((lost, out), (0, 100));
        // Pre-roll passes everything.
        assert_eq!(
            imp.decide(-0.1),
            Fate::Forward {
                delays: vec![0.0],
                reordered: false
            }
        );
    }

    #[test]
    fn gilbert_elliott_stationary_loss_and_bursts() {
        // Stationary P(bad) = p_gb / (p_gb + p_bg) = 0.05 / 0.25 = 0.2; mean burst 1/p_bg = 5.
        let cfg = Impairments {
            loss: LossSpec::GilbertElliott {
                p_gb: 0.05,
                p_bg: 0.2,
                loss_good: 0.0,
                loss_bad: 1.0,
            },
            ..Default::default()
        };
        let mut imp = Impairer::new(cfg, 11);
        let mut lost = 0usize;
        let mut bursts = 0usize;
        let mut prev = false;
        let n = 200_000;
        for _ in 0..n {
            let l = imp.decide(0.0) == Fate::Lost;
            lost += l as usize;
            if l && !prev {
                bursts += 1;
            }
            prev = l;
        }
        let rate = lost as f64 / n as f64;
        assert!((rate - 0.2).abs() < 0.02, "rate={rate}");
        let mean_burst = lost as f64 / bursts as f64;
        assert!((mean_burst - 5.0).abs() < 0.5, "burst={mean_burst}");
    }

    #[test]
    fn windows_override_and_duplicates() {
        let cfg = Impairments {
            delay: DelaySpec::parse("fixed:1").unwrap(),
            windows: vec![WindowSpec::parse("10:20,delay=fixed:5,duplicate=1").unwrap()],
            period: Some(0.01),
            ..Default::default()
        };
        let mut imp = Impairer::new(cfg, 3);
        match imp.decide(5.0) {
            Fate::Forward { delays, .. } => assert_eq!(delays, vec![0.01]),
            f => panic!("{f:?}"),
        }
        match imp.decide(15.0) {
            Fate::Forward { delays, .. } => {
                assert_eq!(delays.len(), 2);
                assert!(delays.iter().all(|&d| (d - 0.05).abs() < 1e-12));
            }
            f => panic!("{f:?}"),
        }
    }

    #[test]
    fn same_seed_same_fates() {
        let cfg = Impairments {
            delay: DelaySpec::parse("uniform:0ms:50ms").unwrap(),
            loss: LossSpec::Bernoulli(0.3),
            duplicate: 0.1,
            reorder: Some(ReorderSpec::parse("0.1:20ms").unwrap()),
            ..Default::default()
        };
        let mut a = Impairer::new(cfg.clone(), 42);
        let mut b = Impairer::new(cfg, 42);
        for i in 0..500 {
            assert_eq!(a.decide(i as f64 * 0.01), b.decide(i as f64 * 0.01));
        }
    }
}
