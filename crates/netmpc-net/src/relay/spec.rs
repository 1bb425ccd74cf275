//! Impairment specifications of the relay and their text syntax (docs/network.md,
//! "Relay").
//!
//! Times are **plant time** (the scenario's clock): `--speed X` compresses them into wall
//! time by `X`. A time value is a number with a unit (`us`, `ms`, `s`), or a bare number
//! of **samples** (multiplied by `--period`, the design's sampling time).
//!
//! - delay: `none` | `fixed:V` | `uniform:A:B` | `normal:MEAN:SD` (clamped at 0) |
//!   `exp:MEAN`. With sample units, `uniform:A:B` draws an integer number of samples in
//!   `A..=B` (as the simulator's channels), `fixed`/`normal`/`exp` are rounded to samples.
//!   In `uniform:A:B` a bare bound takes the unit of the other (`uniform:0:50ms`).
//! - loss: `none` | `bernoulli:P` | `ge:P_GB:P_BG[:LOSS_GOOD:LOSS_BAD]` (Gilbert-Elliott
//!   two-state chain stepped once per datagram: `P_GB` = P(good -> bad), `P_BG` =
//!   P(bad -> good); loss probability `LOSS_GOOD` (default 0) in the good state and
//!   `LOSS_BAD` (default 1) in the bad state).
//! - duplicate: `P` (each forwarded datagram is sent twice with probability P; the copy
//!   draws its own delay).
//! - reorder: `P:EXTRA` (with probability P a datagram is held an extra time `EXTRA`, so
//!   later ones overtake it).
//! - outage: `START:END` in seconds of plant time from the relay epoch: every datagram
//!   received in `[START, END]` is dropped.
//! - window: `START:END,delay=DIST,loss=MODEL,duplicate=P` overrides any of the base
//!   settings for datagrams received in `[START, END)` (e.g. the paper's [40, 90] s).
use std::fmt;

/// A parse error with the offending text.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid {what} `{text}`: {why}")]
pub struct SpecError {
    pub what: &'static str,
    pub text: String,
    pub why: String,
}

fn err(what: &'static str, text: &str, why: impl Into<String>) -> SpecError {
    SpecError {
        what,
        text: text.to_string(),
        why: why.into(),
    }
}

/// A time value: seconds, or a count of samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TimeValue {
    Seconds(f64),
    Samples(f64),
}

impl TimeValue {
    pub fn parse(s: &str) -> Result<Self, SpecError> {
        let s = s.trim();
        let (num, scale) = if let Some(v) = s.strip_suffix("us") {
            (v, Some(1e-6))
        } else if let Some(v) = s.strip_suffix("ms") {
            (v, Some(1e-3))
        } else if let Some(v) = s.strip_suffix('s') {
            (v, Some(1.0))
        } else {
            (s, None)
        };
        let x: f64 = num
            .parse()
            .map_err(|_| err("time value", s, "expected a number with us/ms/s or samples"))?;
        if !x.is_finite() || x < 0.0 {
            return Err(err("time value", s, "must be finite and >= 0"));
        }
        Ok(match scale {
            Some(k) => TimeValue::Seconds(x * k),
            None => TimeValue::Samples(x),
        })
    }

    /// Seconds of plant time, given the sampling period (needed for samples).
    pub fn seconds(self, period: Option<f64>) -> Result<f64, SpecError> {
        match self {
            TimeValue::Seconds(s) => Ok(s),
            TimeValue::Samples(k) => period.map(|p| k * p).ok_or_else(|| {
                err(
                    "time value",
                    &format!("{k}"),
                    "a bare number is a count of samples: give --period (or --design)",
                )
            }),
        }
    }

    fn is_samples(self) -> bool {
        matches!(self, TimeValue::Samples(_))
    }
}

/// Scale of the unit suffix of a time value text (`us`, `ms`, `s`).
fn unit_of(text: &str) -> f64 {
    let t = text.trim();
    if t.ends_with("us") {
        1e-6
    } else if t.ends_with("ms") {
        1e-3
    } else {
        1.0
    }
}

/// A delay distribution (plant seconds once resolved).
#[derive(Clone, Debug, PartialEq)]
pub enum DelaySpec {
    None,
    Fixed(TimeValue),
    Uniform(TimeValue, TimeValue),
    Normal(TimeValue, TimeValue),
    Exp(TimeValue),
}

impl DelaySpec {
    pub fn parse(s: &str) -> Result<Self, SpecError> {
        let parts: Vec<&str> = s.trim().split(':').collect();
        let tv = TimeValue::parse;
        let d = match parts.as_slice() {
            ["none"] | ["0"] => DelaySpec::None,
            ["fixed", v] => DelaySpec::Fixed(tv(v)?),
            ["uniform", a, b] => DelaySpec::Uniform(tv(a)?, tv(b)?),
            ["normal", m, sd] => DelaySpec::Normal(tv(m)?, tv(sd)?),
            ["exp", m] => DelaySpec::Exp(tv(m)?),
            _ => {
                return Err(err(
                    "delay",
                    s,
                    "expected none | fixed:V | uniform:A:B | normal:MEAN:SD | exp:MEAN",
                ))
            }
        };
        // `uniform:0:50ms`: a bare bound takes the unit of the other one.
        let d = match d {
            DelaySpec::Uniform(TimeValue::Samples(a), TimeValue::Seconds(b)) => DelaySpec::Uniform(
                TimeValue::Seconds(a * unit_of(parts[2])),
                TimeValue::Seconds(b),
            ),
            DelaySpec::Uniform(TimeValue::Seconds(a), TimeValue::Samples(b)) => DelaySpec::Uniform(
                TimeValue::Seconds(a),
                TimeValue::Seconds(b * unit_of(parts[1])),
            ),
            d => d,
        };
        Ok(d)
    }

    /// Draw one delay in plant seconds.
    pub fn sample(&self, rng: &mut impl rand::Rng, period: Option<f64>) -> Result<f64, SpecError> {
        use rand_distr::Distribution;
        let round = |v: f64, samples: bool| match (samples, period) {
            (true, Some(p)) => (v / p).round().max(0.0) * p,
            _ => v.max(0.0),
        };
        Ok(match self {
            DelaySpec::None => 0.0,
            DelaySpec::Fixed(v) => v.seconds(period)?,
            DelaySpec::Uniform(a, b) => {
                let (lo, hi) = (a.seconds(period)?, b.seconds(period)?);
                let (lo, hi) = (lo.min(hi), lo.max(hi));
                if a.is_samples() {
                    let p = period.unwrap_or(1.0);
                    let (ka, kb) = ((lo / p).round() as u64, (hi / p).round() as u64);
                    rng.random_range(ka..=kb) as f64 * p
                } else if hi > lo {
                    rng.random_range(lo..hi)
                } else {
                    lo
                }
            }
            DelaySpec::Normal(m, sd) => {
                let (mu, s) = (m.seconds(period)?, sd.seconds(period)?);
                let v = match rand_distr::Normal::new(mu, s) {
                    Ok(n) => n.sample(rng),
                    Err(_) => mu,
                };
                round(v, m.is_samples())
            }
            DelaySpec::Exp(m) => {
                let mu = m.seconds(period)?;
                let v = if mu > 0.0 {
                    rand_distr::Exp::new(1.0 / mu)
                        .map(|e| e.sample(rng))
                        .unwrap_or(0.0)
                } else {
                    0.0
                };
                round(v, m.is_samples())
            }
        })
    }

    /// Check that every time value can be resolved.
    pub fn validate(&self, period: Option<f64>) -> Result<(), SpecError> {
        let values: Vec<TimeValue> = match self {
            DelaySpec::None => vec![],
            DelaySpec::Fixed(v) | DelaySpec::Exp(v) => vec![*v],
            DelaySpec::Uniform(a, b) | DelaySpec::Normal(a, b) => vec![*a, *b],
        };
        for v in values {
            v.seconds(period)?;
        }
        Ok(())
    }
}

fn prob(what: &'static str, s: &str) -> Result<f64, SpecError> {
    let p: f64 = s
        .trim()
        .parse()
        .map_err(|_| err(what, s, "expected a probability"))?;
    if !(0.0..=1.0).contains(&p) {
        return Err(err(what, s, "must be in [0, 1]"));
    }
    Ok(p)
}

/// A loss model.
#[derive(Clone, Debug, PartialEq)]
pub enum LossSpec {
    None,
    Bernoulli(f64),
    GilbertElliott {
        p_gb: f64,
        p_bg: f64,
        loss_good: f64,
        loss_bad: f64,
    },
}

impl LossSpec {
    pub fn parse(s: &str) -> Result<Self, SpecError> {
        let parts: Vec<&str> = s.trim().split(':').collect();
        Ok(match parts.as_slice() {
            ["none"] => LossSpec::None,
            ["bernoulli", p] => LossSpec::Bernoulli(prob("loss", p)?),
            ["ge", a, b] => LossSpec::GilbertElliott {
                p_gb: prob("loss", a)?,
                p_bg: prob("loss", b)?,
                loss_good: 0.0,
                loss_bad: 1.0,
            },
            ["ge", a, b, g, h] => LossSpec::GilbertElliott {
                p_gb: prob("loss", a)?,
                p_bg: prob("loss", b)?,
                loss_good: prob("loss", g)?,
                loss_bad: prob("loss", h)?,
            },
            _ => {
                return Err(err(
                    "loss",
                    s,
                    "expected none | bernoulli:P | ge:P_GB:P_BG[:LOSS_GOOD:LOSS_BAD]",
                ))
            }
        })
    }
}

/// A scheduled outage `[start, end]` (plant seconds from the relay epoch).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outage {
    pub start: f64,
    pub end: f64,
}

fn interval(what: &'static str, s: &str) -> Result<(f64, f64), SpecError> {
    let (a, b) = s
        .split_once(':')
        .ok_or_else(|| err(what, s, "expected START:END (seconds)"))?;
    let a: f64 = a
        .trim()
        .parse()
        .map_err(|_| err(what, s, "START is not a number"))?;
    let b: f64 = b
        .trim()
        .parse()
        .map_err(|_| err(what, s, "END is not a number"))?;
    if !(a.is_finite() && b.is_finite()) || b < a {
        return Err(err(what, s, "need finite START <= END"));
    }
    Ok((a, b))
}

impl Outage {
    pub fn parse(s: &str) -> Result<Self, SpecError> {
        let (start, end) = interval("outage", s)?;
        Ok(Outage { start, end })
    }
    pub fn contains(&self, t: f64) -> bool {
        t >= self.start && t <= self.end
    }
}

/// A reordering rule.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReorderSpec {
    pub p: f64,
    pub extra: TimeValue,
}

impl ReorderSpec {
    pub fn parse(s: &str) -> Result<Self, SpecError> {
        let (p, extra) = s
            .split_once(':')
            .ok_or_else(|| err("reorder", s, "expected P:EXTRA, e.g. 0.1:20ms"))?;
        Ok(ReorderSpec {
            p: prob("reorder", p)?,
            extra: TimeValue::parse(extra)?,
        })
    }
}

/// A time window overriding the base impairments.
#[derive(Clone, Debug, PartialEq)]
pub struct WindowSpec {
    pub start: f64,
    pub end: f64,
    pub delay: Option<DelaySpec>,
    pub loss: Option<LossSpec>,
    pub duplicate: Option<f64>,
}

impl WindowSpec {
    pub fn parse(s: &str) -> Result<Self, SpecError> {
        let mut items = s.split(',');
        let (start, end) = interval("window", items.next().unwrap_or(""))?;
        let mut w = WindowSpec {
            start,
            end,
            delay: None,
            loss: None,
            duplicate: None,
        };
        for it in items {
            let (k, v) = it
                .split_once('=')
                .ok_or_else(|| err("window", s, format!("`{it}` is not key=value")))?;
            match k.trim() {
                "delay" => w.delay = Some(DelaySpec::parse(v)?),
                "loss" => w.loss = Some(LossSpec::parse(v)?),
                "duplicate" => w.duplicate = Some(prob("window", v)?),
                other => {
                    return Err(err(
                        "window",
                        s,
                        format!("unknown key `{other}` (delay, loss, duplicate)"),
                    ))
                }
            }
        }
        Ok(w)
    }

    pub fn contains(&self, t: f64) -> bool {
        t >= self.start && t < self.end
    }
}

impl fmt::Display for TimeValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TimeValue::Seconds(s) => write!(f, "{s}s"),
            TimeValue::Samples(k) => write!(f, "{k}"),
        }
    }
}

impl fmt::Display for DelaySpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DelaySpec::None => write!(f, "none"),
            DelaySpec::Fixed(v) => write!(f, "fixed:{v}"),
            DelaySpec::Uniform(a, b) => write!(f, "uniform:{a}:{b}"),
            DelaySpec::Normal(m, s) => write!(f, "normal:{m}:{s}"),
            DelaySpec::Exp(m) => write!(f, "exp:{m}"),
        }
    }
}

impl fmt::Display for LossSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LossSpec::None => write!(f, "none"),
            LossSpec::Bernoulli(p) => write!(f, "bernoulli:{p}"),
            LossSpec::GilbertElliott {
                p_gb,
                p_bg,
                loss_good,
                loss_bad,
            } => write!(f, "ge:{p_gb}:{p_bg}:{loss_good}:{loss_bad}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn parse_examples() {
        assert_eq!(
            DelaySpec::parse("uniform:0:50ms").unwrap(),
            DelaySpec::Uniform(TimeValue::Seconds(0.0), TimeValue::Seconds(0.05))
        );
        assert_eq!(
            DelaySpec::parse("uniform:0ms:50ms").unwrap(),
            DelaySpec::Uniform(TimeValue::Seconds(0.0), TimeValue::Seconds(0.05))
        );
        assert_eq!(
            DelaySpec::parse("fixed:10ms").unwrap(),
            DelaySpec::Fixed(TimeValue::Seconds(0.01))
        );
        assert_eq!(
            DelaySpec::parse("uniform:0:20").unwrap(),
            DelaySpec::Uniform(TimeValue::Samples(0.0), TimeValue::Samples(20.0))
        );
        assert!(DelaySpec::parse("gamma:1").is_err());
        assert!(DelaySpec::parse("fixed:-1ms").is_err());
        assert_eq!(
            LossSpec::parse("ge:0.01:0.3").unwrap(),
            LossSpec::GilbertElliott {
                p_gb: 0.01,
                p_bg: 0.3,
                loss_good: 0.0,
                loss_bad: 1.0
            }
        );
        assert!(LossSpec::parse("bernoulli:1.5").is_err());
        assert_eq!(
            Outage::parse("2.5:4").unwrap(),
            Outage {
                start: 2.5,
                end: 4.0
            }
        );
        assert!(Outage::parse("4:2").is_err());
        let w = WindowSpec::parse("40:90,delay=uniform:0:30,loss=bernoulli:0.1").unwrap();
        assert_eq!(w.start, 40.0);
        assert_eq!(
            w.delay,
            Some(DelaySpec::Uniform(
                TimeValue::Samples(0.0),
                TimeValue::Samples(30.0)
            ))
        );
        assert!(WindowSpec::parse("1:2,colour=red").is_err());
        let r = ReorderSpec::parse("0.2:20ms").unwrap();
        assert_eq!(r.p, 0.2);
        // Display round-trips.
        for s in ["uniform:0:20", "fixed:0.01s", "none", "exp:3"] {
            let d = DelaySpec::parse(s).unwrap();
            assert_eq!(DelaySpec::parse(&d.to_string()).unwrap(), d);
        }
    }

    proptest::proptest! {
        // Parsers reject bad text with an error, never a panic.
        #[test]
        fn parsers_never_panic(s in "[a-z0-9:.,=_ -]{0,40}") {
            let _ = DelaySpec::parse(&s);
            let _ = LossSpec::parse(&s);
            let _ = Outage::parse(&s);
            let _ = ReorderSpec::parse(&s);
            let _ = WindowSpec::parse(&s);
            let _ = TimeValue::parse(&s);
        }

        #[test]
        fn structured_delays_never_panic(
            kind in proptest::sample::select(vec!["fixed", "uniform", "normal", "exp", "none"]),
            a in "[0-9]{0,3}(us|ms|s)?",
            b in "[0-9]{0,3}(us|ms|s)?",
        ) {
            let _ = DelaySpec::parse(&format!("{kind}:{a}:{b}"));
            let _ = DelaySpec::parse(&format!("{kind}:{a}"));
        }
    }

    #[test]
    fn samples_need_period_and_are_integer() {
        let d = DelaySpec::parse("uniform:2:5").unwrap();
        assert!(d.validate(None).is_err());
        let mut rng = rand::rngs::StdRng::seed_from_u64(1);
        let mut hist = [0usize; 8];
        for _ in 0..4000 {
            let v = d.sample(&mut rng, Some(0.01)).unwrap();
            let k = (v / 0.01).round();
            assert!((v / 0.01 - k).abs() < 1e-9);
            hist[k as usize] += 1;
        }
        // All of 2..=5 and nothing else; each about 1000 (4 sigma ~ 110).
        for (k, &h) in hist.iter().enumerate() {
            if (2..=5).contains(&k) {
                assert!((h as i64 - 1000).abs() < 150, "k={k} h={h}");
            } else {
                assert_eq!(h, 0);
            }
        }
    }

    #[test]
    fn continuous_uniform_bounds() {
        let d = DelaySpec::parse("uniform:10ms:20ms").unwrap();
        let mut rng = rand::rngs::StdRng::seed_from_u64(2);
        let xs: Vec<f64> = (0..2000)
            .map(|_| d.sample(&mut rng, None).unwrap())
            .collect();
        assert!(xs.iter().all(|&x| (0.01..0.02).contains(&x)));
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        assert!((mean - 0.015).abs() < 0.0005);
    }
}
