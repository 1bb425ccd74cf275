//! The sampling-period probe of a failed terminal law
//! (docs/theory.md §15, "The sampling-period probe"; docs/tuning.md, "Delays and T_c"):
//! run only when a terminal-law step is infeasible, it re-runs the same feasibility test
//! at `T_c / 2` and at `2 T_c` with the network bounds kept in seconds, and says whether a
//! shorter or a longer sampling period would help.
//!
//! **The plant at the new period `T'`.**
//! - continuous vertices (`[[vertex]]` with `a`, `b`): re-discretised at `T'` by the
//!   file's `discretization` (ZOH or Euler, `model_file::discretize`);
//! - the `[robot]` generator: its Euler PLDI vertices at `T'` (`robot::pldi_vertices`);
//! - discrete vertices: only `2 T_c` can be derived. Holding `u` over two samples,
//!   `x(t+2) = Phi_b (Phi_a x + G_a u) + G_b u = Phi_b Phi_a x + (Phi_b G_a + G_b) u`
//!   where `a` and `b` are the vertices of the two samples. For convex weights `lambda`
//!   (first sample) and `mu` (second), `(sum_b mu_b Phi_b)(sum_a lambda_a Phi_a) =
//!   sum_{a,b} lambda_a mu_b Phi_b Phi_a`, and the input matrix is
//!   `sum_{a,b} lambda_a mu_b (Phi_b G_a + G_b)` (as `sum_a lambda_a = 1`): the two-sample
//!   plant lies in the hull of the `l^2` pairs `(Phi_b Phi_a, Phi_b G_a + G_b)`, a sound
//!   (time-varying) polytope. Identical pairs are kept once. `T_c / 2` would need a matrix
//!   square root of each vertex, which the discrete polytope does not determine: the
//!   message says it was not tested.
//!
//! The continuous and robot sources are used only when re-discretising them at `T_c`
//! reproduces `model.vertices`; vertices changed after loading count as discrete-only.
//!
//! **The network bounds at `T'`.** Every bound `b` (samples) is `b T_c` seconds and
//! becomes `ceil(b T_c / T')` samples: `2 b` at `T_c / 2`, `ceil(b / 2)` at `2 T_c`.
//! Rounding up keeps every bound in seconds at least the original: a delay bound
//! (`tau_c_max`, `tau_max`) is never shortened, and a MATI of `mati T_c` seconds declares
//! a measurement lost no sooner (the IOD law then covers `h' = mati' - 1` samples). When
//! the rounded bounds break (23) `tau_c_max <= tau_max` or (24) `2 tau_max <= mati`, that
//! period is reported as not testable.
//!
//! **The test.** The same one that failed, at `T'`: the IOD law at `h' = mati' - 1`
//! (Razumikhin, else the descriptor LK synthesis over the `eps` grid), the DD law at the
//! given `tau_max'`, or the `tau_max` search, which is feasible for some `h` in
//! `[max(tau_c_max', 1), mati' / 2]` iff it is at the lower end (feasibility is monotone
//! in `h`, [`super::tau_max::search`]).
//!
//! **Cost.** A descriptor LK solve costs about `l n^6` per interior-point iteration
//! (the "Growth with the state dimension" figures in BENCHMARKS.md); a period whose model has
//! `l' n^6 > PROBE_MAX_COST` is skipped with a note (the robot, `16 x 5^6 = 2.5e5`, is
//! probed; an 8-state plant with 4 vertices, `1.05e6`, is not), and so is one with more
//! than `PROBE_MAX_VERTICES` vertices. Both are checked on the vertex count before the
//! vertices are built (`l^2` for the two-sample hold, whose pairs are deduplicated by a
//! quadratic search).
//!
//! **The message.** The converted bounds are whole samples; when rounding up lengthened
//! one in seconds, the message gives both (`mati = 2 (0.4 s for 0.3 s)`), and a negative
//! verdict is qualified, since the longer bounds alone may be what fails. A positive
//! verdict is about the failed terminal law only: the later steps of the design (the
//! other family, the sequences) were not run at that period.
use super::scaling::Scaled;
use super::settings::DesignSettings;
use super::tau_max::best_over_eps;
use super::terminal_dd::DdSpec;
use super::terminal_iod::razumikhin;
use crate::matrix::Mat;
use crate::model::{ContinuousSource, Model, Network, Vertex};
use crate::robot::RobotParams;

/// Largest `l' n^6` (vertices at the new period times the state dimension to the sixth)
/// for which a period is probed (module doc, "Cost").
pub const PROBE_MAX_COST: f64 = 4.0e5;

/// Largest number of vertices at the new period for which a period is probed.
pub const PROBE_MAX_VERTICES: usize = 256;

/// The terminal-law test that failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FailedLaw {
    /// The IOD terminal law at `h = mati - 1` (Razumikhin, else DD at `mati - 1`).
    Iod,
    /// The DD terminal law at the given `network.tau_max`.
    DdGiven,
    /// The `tau_max` search: a DD terminal law for some `h` allowed by (23)-(24).
    TauMaxSearch,
}

impl FailedLaw {
    fn name(self) -> &'static str {
        match self {
            FailedLaw::Iod => "the IOD terminal law",
            FailedLaw::DdGiven => "the DD terminal law at tau_max",
            FailedLaw::TauMaxSearch => "a DD terminal law (tau_max)",
        }
    }
}

/// The two probed periods.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Period {
    /// `T_c / 2`.
    Half,
    /// `2 T_c`.
    Double,
}

impl Period {
    /// `T'` for the model's `T_c`.
    pub fn of(self, tc: f64) -> f64 {
        match self {
            Period::Half => tc * 0.5,
            Period::Double => tc * 2.0,
        }
    }
    /// A bound of `b` samples at `T_c`, in samples at `T'`, rounded up (module doc).
    pub fn samples(self, b: u32) -> u32 {
        match self {
            Period::Half => b.saturating_mul(2),
            Period::Double => b.div_ceil(2),
        }
    }
    fn label(self) -> &'static str {
        match self {
            Period::Half => "T_c/2",
            Period::Double => "2 T_c",
        }
    }
}

/// What the probe found at one period.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// The failed test passes at this period.
    Exists,
    /// It fails here too.
    Infeasible,
    /// Not run; the reason.
    NotTested(String),
}

/// One probed period.
#[derive(Clone, Debug, PartialEq)]
pub struct Candidate {
    pub period: Period,
    /// `T'` in seconds.
    pub tc: f64,
    /// The converted bounds, when they satisfy (23)-(24).
    pub network: Option<Network>,
    /// How the vertices were obtained (for the message), e.g. "re-discretised (zoh)".
    pub source: String,
    pub outcome: Outcome,
}

/// The network bounds at period `p` (module doc): every bound rounded up in samples; `Err`
/// when the rounded bounds break `mati >= 2`, (23) or (24).
pub fn convert_network(net: &Network, p: Period) -> Result<Network, String> {
    let out = Network {
        mati: p.samples(net.mati),
        tau_c_max: p.samples(net.tau_c_max),
        tau_max: net.tau_max.map(|t| p.samples(t)),
    };
    if out.mati < 2 {
        return Err(format!("mati = {} samples there (need >= 2)", out.mati));
    }
    match out.tau_max {
        Some(t) if out.tau_c_max > t => Err(format!(
            "the rounded bounds break (23): tau_c_max = {} > tau_max = {t}",
            out.tau_c_max
        )),
        Some(t) if 2 * u64::from(t) > u64::from(out.mati) => Err(format!(
            "the rounded bounds break (24): 2 tau_max = {} > mati = {}",
            2 * u64::from(t),
            out.mati
        )),
        None if 2 * u64::from(out.tau_c_max) > u64::from(out.mati) => Err(format!(
            "the rounded bounds leave no tau_max for (23)-(24): 2 tau_c_max = {} > mati = {}",
            2 * u64::from(out.tau_c_max),
            out.mati
        )),
        _ => Ok(out),
    }
}

/// The two-sample vertices `(Phi_b Phi_a, Phi_b G_a + G_b)` over all ordered pairs
/// `(a, b)` (module doc), identical pairs kept once, in the order `a` outer, `b` inner.
pub fn two_sample_vertices(vs: &[Vertex]) -> Vec<Vertex> {
    let mut out: Vec<Vertex> = Vec::with_capacity(vs.len() * vs.len());
    for va in vs {
        for vb in vs {
            let v = Vertex {
                phi: &vb.phi * &va.phi,
                g: &vb.phi * &va.g + &vb.g,
            };
            if !out.contains(&v) {
                out.push(v);
            }
        }
    }
    out
}

/// Where the vertices at another period come from.
enum Source<'a> {
    Continuous(&'a ContinuousSource),
    Robot(&'a RobotParams),
    /// Discrete-only; `Some(why)` when a continuous or robot source no longer matches.
    Discrete(Option<&'static str>),
}

fn close(a: &[Vertex], b: &[Vertex]) -> bool {
    let near = |x: &Mat, y: &Mat| {
        x.shape() == y.shape()
            && x.iter()
                .zip(y.iter())
                .all(|(p, q)| (p - q).abs() <= 1e-12 * (1.0 + p.abs().max(q.abs())))
    };
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(u, v)| near(&u.phi, &v.phi) && near(&u.g, &v.g))
}

fn source_of(model: &Model) -> Source<'_> {
    const CHANGED: &str =
        "the vertices differ from their source at T_c (changed after loading): discrete-only";
    if let Some(c) = &model.continuous {
        return match c.discretize(model.sampling_time) {
            Ok(v) if close(&v, &model.vertices) => Source::Continuous(c),
            _ => Source::Discrete(Some(CHANGED)),
        };
    }
    if let Some(r) = &model.robot {
        return match crate::robot::pldi_vertices(r, &model.x_max, model.sampling_time) {
            Ok(v) if close(&v, &model.vertices) => Source::Robot(r),
            _ => Source::Discrete(Some(CHANGED)),
        };
    }
    Source::Discrete(None)
}

/// The vertices at period `p` and how they were obtained, or why there are none.
fn vertices_at(model: &Model, src: &Source, p: Period) -> Result<(Vec<Vertex>, String), String> {
    let tc = p.of(model.sampling_time);
    match src {
        Source::Continuous(c) => {
            let how = match c.discretization {
                crate::model_file::Discretization::Zoh => "re-discretised (zoh)",
                crate::model_file::Discretization::Euler => "re-discretised (euler)",
            };
            c.discretize(tc)
                .map(|v| (v, how.to_string()))
                .map_err(|(j, why)| format!("vertex {j}: {why}"))
        }
        Source::Robot(r) => crate::robot::pldi_vertices(r, &model.x_max, tc)
            .map(|v| (v, "the robot PLDI at this period (euler)".to_string())),
        Source::Discrete(why) => match p {
            Period::Double => {
                let v = two_sample_vertices(&model.vertices);
                let how = format!("two-sample hold of the discrete vertices, {} vertices", v.len());
                Ok((v, how))
            }
            Period::Half => Err(match why {
                Some(w) => format!("{w}; a shorter period cannot be derived from discrete vertices"),
                None => "the model is discrete-only, and a shorter period cannot be derived from discrete vertices".into(),
            }),
        },
    }
}

/// Run the failed test at `T_c / 2` and `2 T_c` (module doc), the two periods in
/// parallel (independent solves; the result does not depend on the thread count).
pub fn probe(model: &Model, settings: &DesignSettings, law: FailedLaw) -> Vec<Candidate> {
    let src = source_of(model);
    let (half, double) = rayon::join(
        || candidate(model, &src, settings, law, Period::Half),
        || candidate(model, &src, settings, law, Period::Double),
    );
    vec![half, double]
}

/// One probed period.
fn candidate(
    model: &Model,
    src: &Source,
    settings: &DesignSettings,
    law: FailedLaw,
    p: Period,
) -> Candidate {
    let tc = p.of(model.sampling_time);
    let mut c = Candidate {
        period: p,
        tc,
        network: None,
        source: String::new(),
        outcome: Outcome::Infeasible,
    };
    let net = match convert_network(&model.network, p) {
        Ok(n) => n,
        Err(why) => {
            c.outcome = Outcome::NotTested(why);
            return c;
        }
    };
    c.network = Some(net.clone());
    // The vertex count at the new period, known before building them (module doc, "Cost").
    let l = model.vertices.len();
    let count = match (src, p) {
        (Source::Discrete(_), Period::Double) => l.saturating_mul(l),
        _ => l,
    };
    let cost = count as f64 * (model.n() as f64).powi(6);
    if count > PROBE_MAX_VERTICES || cost > PROBE_MAX_COST {
        c.outcome = Outcome::NotTested(format!(
            "skipped, too large to probe: {count} vertices (limit {PROBE_MAX_VERTICES}), vertices x n^6 = {cost:.2e} (limit {PROBE_MAX_COST:.0e})"
        ));
        return c;
    }
    let (vertices, how) = match vertices_at(model, src, p) {
        Ok(v) => v,
        Err(why) => {
            c.outcome = Outcome::NotTested(why);
            return c;
        }
    };
    c.source = how;
    let mut m2 = model.clone();
    m2.sampling_time = tc;
    m2.vertices = vertices;
    m2.network = net;
    c.outcome = if passes(&m2, settings, law) {
        Outcome::Exists
    } else {
        Outcome::Infeasible
    };
    c
}

/// The failed test on the model at the new period (module doc, "The test").
fn passes(m: &Model, settings: &DesignSettings, law: FailedLaw) -> bool {
    let sc = Scaled::new(m);
    let net = &m.network;
    let h = match law {
        FailedLaw::Iod => {
            let mut recs = Vec::new();
            let raz = razumikhin(
                &sc,
                &m.input,
                settings.lmi_delta,
                &m.options.solver,
                &mut recs,
            );
            if raz.is_ok() {
                return true;
            }
            net.mati - 1
        }
        FailedLaw::DdGiven => match net.tau_max {
            Some(t) => t,
            None => return false,
        },
        FailedLaw::TauMaxSearch => net.tau_c_max.max(1),
    };
    let spec = DdSpec {
        sc: &sc,
        input: &m.input,
        cost: &m.options.cost,
        tc: m.sampling_time,
        h,
        eps: 1.0,
        delta: settings.lmi_delta,
        contain_in: &[],
        xop_fraction: settings.terminal_xop_fraction,
        tol: &m.options.solver,
        label: "tc-probe",
    };
    best_over_eps(&spec, &settings.eps_grid).0.is_some()
}

/// `mati = 2 (0.4 s for 0.3 s), tau_c_max = 1`: each converted bound, with its length in
/// seconds beside the original when rounding up lengthened it; and whether any did.
fn bounds(orig: &Network, tc: f64, n: &Network, tc_new: f64) -> (String, bool) {
    let mut longer = false;
    let mut one = |name: &str, b: u32, b_new: u32| {
        let (s0, s1) = (f64::from(b) * tc, f64::from(b_new) * tc_new);
        if s1 > s0 * (1.0 + 1e-9) {
            longer = true;
            format!("{name} = {b_new} ({} s for {} s)", fmt_s(s1), fmt_s(s0))
        } else {
            format!("{name} = {b_new}")
        }
    };
    let mut s = format!(
        "{}, {}",
        one("mati", orig.mati, n.mati),
        one("tau_c_max", orig.tau_c_max, n.tau_c_max)
    );
    if let (Some(t), Some(t_new)) = (orig.tau_max, n.tau_max) {
        s.push_str(&format!(", {}", one("tau_max", t, t_new)));
    }
    (s, longer)
}

/// Seconds without float noise (`0.30000000000000004` -> `0.3`).
fn fmt_s(x: f64) -> String {
    let r = format!("{x:.9}");
    r.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// The message suffix (docs/tuning.md, "Read the error first", lists every verdict):
/// `; T_c probe: at T_c/2 = 0.05 s (re-discretised (zoh); the bounds in samples: mati = 8,
/// tau_c_max = 2) the IOD terminal law exists; at 2 T_c = 0.2 s (...) it is infeasible
/// too: a shorter sampling period would help the terminal law (the later design steps
/// were not run at that period)`.
pub fn describe(model: &Model, law: FailedLaw, cands: &[Candidate]) -> String {
    let mut parts = Vec::new();
    let mut named = false;
    // Whether a period found infeasible had a bound lengthened by the rounding.
    let mut lengthened = Vec::new();
    for c in cands {
        let at = format!("{} = {} s", c.period.label(), fmt_s(c.tc));
        let what = if named { "it" } else { law.name() };
        let (b, longer) = c
            .network
            .as_ref()
            .map(|n| bounds(&model.network, model.sampling_time, n, c.tc))
            .unwrap_or_default();
        let ctx = format!("({}; the bounds in samples: {b})", c.source);
        parts.push(match &c.outcome {
            Outcome::Exists => {
                named = true;
                format!("at {at} {ctx} {what} exists")
            }
            Outcome::Infeasible => {
                named = true;
                if longer {
                    lengthened.push(c.period.label());
                }
                format!(
                    "at {at} {ctx} {what} is infeasible{}",
                    if what == "it" { " too" } else { " as well" }
                )
            }
            Outcome::NotTested(why) => format!("{at} not tested ({why})"),
        });
    }
    let found = |p: Period| {
        cands
            .iter()
            .find(|c| c.period == p)
            .map(|c| &c.outcome)
            .cloned()
            .unwrap_or(Outcome::NotTested(String::new()))
    };
    const LATER: &str = " the terminal law (the later design steps were not run at that period)";
    let mut verdict = match (found(Period::Half), found(Period::Double)) {
        (Outcome::Exists, Outcome::Exists) => {
            format!("a shorter or a longer sampling period would help{LATER}")
        }
        (Outcome::Exists, _) => format!("a shorter sampling period would help{LATER}"),
        (_, Outcome::Exists) => format!("a longer sampling period would help{LATER}"),
        (Outcome::Infeasible, Outcome::Infeasible) => "neither T_c/2 nor 2 T_c helps".into(),
        (Outcome::Infeasible, Outcome::NotTested(_)) => {
            "a shorter sampling period does not help (2 T_c not tested)".into()
        }
        (Outcome::NotTested(_), Outcome::Infeasible) => {
            "a longer sampling period does not help (T_c/2 not tested)".into()
        }
        (Outcome::NotTested(_), Outcome::NotTested(_)) => {
            "no sampling period could be tested".into()
        }
    };
    if !lengthened.is_empty() && !verdict.contains("would help") {
        verdict.push_str(&format!(
            "; at {} the rounding to whole samples lengthened the bounds, and that alone may be what fails",
            lengthened.join(" and ")
        ));
    }
    format!("; T_c probe: {}: {verdict}", parts.join("; "))
}

/// [`probe`] then [`describe`]: the text appended to a failed terminal law's reason.
pub fn hint(model: &Model, settings: &DesignSettings, law: FailedLaw) -> String {
    describe(model, law, &probe(model, settings, law))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_round_up_in_samples_and_keep_23_24() {
        let net = Network {
            mati: 7,
            tau_c_max: 1,
            tau_max: None,
        };
        let h = convert_network(&net, Period::Half).unwrap();
        assert_eq!((h.mati, h.tau_c_max, h.tau_max), (14, 2, None));
        let d = convert_network(&net, Period::Double).unwrap();
        // ceil(7 / 2) = 4, ceil(1 / 2) = 1: never shorter in seconds.
        assert_eq!((d.mati, d.tau_c_max), (4, 1));
        // tau_max = 3, mati = 6 at 2 T_c: ceil(3/2) = 2, mati = 3 -> (24) broken.
        let tight = Network {
            mati: 6,
            tau_c_max: 1,
            tau_max: Some(3),
        };
        let e = convert_network(&tight, Period::Double).unwrap_err();
        assert!(e.contains("(24)"), "{e}");
        assert!(convert_network(&tight, Period::Half).is_ok());
    }

    #[test]
    fn two_sample_vertices_are_the_pair_products_deduplicated() {
        let v = |p: f64, g: f64| Vertex {
            phi: Mat::from_element(1, 1, p),
            g: Mat::from_element(1, 1, g),
        };
        let out = two_sample_vertices(&[v(1.3, 0.5), v(1.35, 0.4)]);
        assert_eq!(out.len(), 4);
        // (a, b) = (0, 1): Phi_1 Phi_0 = 1.755, Phi_1 G_0 + G_1 = 0.675 + 0.4.
        assert!((out[1].phi[(0, 0)] - 1.755).abs() < 1e-12);
        assert!((out[1].g[(0, 0)] - 1.075).abs() < 1e-12);
        // Scalars commute: the two mixed pairs share Phi but not G (kept both).
        assert!((out[1].phi[(0, 0)] - out[2].phi[(0, 0)]).abs() < 1e-12);
        assert!((out[2].g[(0, 0)] - (1.3 * 0.4 + 0.5)).abs() < 1e-12);
        // Identical vertices collapse to one.
        assert_eq!(two_sample_vertices(&[v(0.5, 1.0), v(0.5, 1.0)]).len(), 1);
        // A 2-state pair: Phi_b Phi_a, not Phi_a Phi_b.
        let a = Vertex {
            phi: Mat::from_row_slice(2, 2, &[1.0, 1.0, 0.0, 1.0]),
            g: Mat::from_row_slice(2, 1, &[0.0, 1.0]),
        };
        let b = Vertex {
            phi: Mat::from_row_slice(2, 2, &[1.0, 0.0, 1.0, 1.0]),
            g: Mat::from_row_slice(2, 1, &[1.0, 0.0]),
        };
        let out = two_sample_vertices(&[a.clone(), b.clone()]);
        assert_eq!(out[1].phi, &b.phi * &a.phi);
        assert_eq!(out[1].g, &b.phi * &a.g + &b.g);
    }
}
