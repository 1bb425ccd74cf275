//! One simulation run from a design artifact and a scenario: builds the plant, the two
//! channels and the scheme, runs the [`Engine`], and optionally writes `trace.csv` and
//! the robot's `robot_path.csv`.
//!
//! Seeds: the run seed `s` (the scenario's `seed`, or an override) gives independent
//! sub-seeds for the plant (`alpha` draws, random initial state) and for each channel
//! through [`sub_seed`], so changing one channel's model does not change the other's draws.
use crate::channel::SimChannel;
use crate::disturbance::Disturbance;
use crate::engine::{Engine, EngineConfig, EngineError, Scheme, StepRecord};
use crate::ncs_roles::{ncs_scheme, NcsError, NcsOptions};
use crate::output::{Summary, TraceData, TraceWriter};
use crate::plant::polytopic::{AdversarySets, PolytopicError};
use crate::plant::robot::{PathPoint, RobotError};
use crate::plant::{Plant, PolytopicPlant, RobotPlant};
use crate::scenario::{BoundaryFamily, InitialState, PlantSpec, Scenario};
use netmpc_artifact::artifact::DesignArtifact;
use netmpc_artifact::matrix::Mat;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use std::io::Write;
use std::path::Path;

/// Why a run could not be set up (bad input; network conditions never fail a run).
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("scenario {file}: sampling_time = {scenario} s but the design has T_c = {design} s")]
    SamplingTime {
        file: String,
        scenario: f64,
        design: f64,
    },
    #[error("scenario {file}: plant.kind = \"robot\" but the design has no robot parameters (model.robot)")]
    NotARobot { file: String },
    #[error("scenario {file}: plant.initial_state.boundary = \"window\" but the design has no LK window sequence (dd.window; design with [design] sequence = \"lk\")")]
    NoWindow { file: String },
    #[error("scenario {file}: field `plant.initial_state` has {got} entries but the design has n = {n} states")]
    InitialDim { file: String, got: usize, n: usize },
    #[error("scenario {file}: plant: {source}")]
    Polytopic {
        file: String,
        #[source]
        source: PolytopicError,
    },
    #[error("scenario {file}: robot plant: {source}")]
    Robot {
        file: String,
        #[source]
        source: RobotError,
    },
    #[error("scenario {file}: channel.{dir}: {source}")]
    Replay {
        file: String,
        dir: &'static str,
        #[source]
        source: crate::channel::ReplayError,
    },
    #[error("scenario {file}: duration {duration} s is shorter than one sample ({tc} s)")]
    TooShort {
        file: String,
        duration: f64,
        tc: f64,
    },
    #[error(
        "scenario {file}: field `{field}` has {got} entries but the design has n = {n} states"
    )]
    DisturbanceDim {
        file: String,
        field: &'static str,
        got: usize,
        n: usize,
    },
    #[error(
        "scenario {file}: field `disturbance.mismatch` applies to plant.kind = \"robot\" only"
    )]
    MismatchNotRobot { file: String },
    #[error("scenario {file}: duration {duration} s is {steps} samples of {tc} s, more than the limit of {max} samples per run (docs/guarantees.md)")]
    TooLong {
        file: String,
        duration: f64,
        tc: f64,
        steps: u64,
        max: u64,
    },
    #[error("interrupted (SIGINT/SIGTERM); no output of this run was committed")]
    Interrupted,
    #[error("NCS-MPC roles: {0}")]
    Ncs(#[from] NcsError),
    #[error("engine: {0}")]
    Engine(#[from] EngineError),
    #[error("{path}: cannot write: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
}

/// SplitMix64 finaliser: a well-mixed 64-bit hash.
pub fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Independent sub-seed `k` of a run seed (0: plant, 1: sc channel, 2: ca channel,
/// 3: initial state).
pub fn sub_seed(seed: u64, k: u64) -> u64 {
    splitmix64(seed ^ splitmix64(k.wrapping_add(0x5EED)))
}

/// A random point on the boundary of `scale * E(P)`: `x = scale L^-T d / ||d||` with
/// `P = L L'` and `d` standard Gaussian (uniform direction in the whitened coordinates).
pub fn boundary_point(p: &Mat, scale: f64, rng: &mut StdRng) -> Vec<f64> {
    let n = p.nrows();
    let chol = nalgebra::Cholesky::new(p.clone()).expect("stored sets are positive definite");
    let mut d: Vec<f64> = (0..n).map(|_| rng.sample(StandardNormal)).collect();
    let nd = d.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-300);
    d.iter_mut().for_each(|v| *v *= scale / nd);
    // Solve L' x = d  (so that x'Px = |L'x|^2 = scale^2).
    let lt = chol.l().transpose();
    let x = lt
        .solve_upper_triangular(&nalgebra::DVector::from_vec(d))
        .expect("triangular factor is invertible");
    x.iter().copied().collect()
}

/// The outcome of one run.
pub struct RunOutput {
    pub summary: Summary,
    /// The robot's absolute path, when recorded.
    pub path: Option<Vec<PathPoint>>,
    /// The initial state actually used.
    pub initial_state: Vec<f64>,
    /// The per-sample trace, when [`OutputOptions::keep_trace`] asked for it (figures and
    /// reports are drawn from it, not from `trace.csv`).
    pub trace: Option<TraceData>,
}

/// Build the plant of a scenario for a design.
pub fn build_plant(
    a: &DesignArtifact,
    sc: &Scenario,
    seed: u64,
    record_path: bool,
) -> Result<(Box<dyn Plant>, Vec<f64>), RunError> {
    let file = sc.file.clone();
    let n = a.model.vertices[0].phi.nrows();
    for (field, got) in sc.disturbance.dims() {
        if got != n {
            return Err(RunError::DisturbanceDim {
                file,
                field,
                got,
                n,
            });
        }
    }
    if sc.disturbance.mismatch.is_some() && !matches!(sc.plant, PlantSpec::Robot { .. }) {
        return Err(RunError::MismatchNotRobot { file });
    }
    match &sc.plant {
        PlantSpec::Polytopic { alpha, initial } => {
            let x0 = match initial {
                InitialState::Fixed(v) => v.clone(),
                InitialState::Boundary { family, scale } => {
                    let mut rng = StdRng::seed_from_u64(sub_seed(seed, 3));
                    let use_iod = match family {
                        BoundaryFamily::Dd | BoundaryFamily::Window => false,
                        BoundaryFamily::Iod => true,
                        BoundaryFamily::Either => rng.random::<bool>(),
                    };
                    let fam = if use_iod { &a.iod } else { &a.dd };
                    let shape = if *family == BoundaryFamily::Window {
                        window_history_shape(a)
                            .ok_or_else(|| RunError::NoWindow { file: file.clone() })?
                    } else {
                        fam.sets.last().expect("checked structure").clone()
                    };
                    boundary_point(&shape, *scale, &mut rng)
                }
            };
            if x0.len() != n {
                return Err(RunError::InitialDim {
                    file,
                    got: x0.len(),
                    n,
                });
            }
            let sets = AdversarySets {
                dd: a.dd.sets.clone(),
                iod: a.iod.sets.clone(),
                window: a.dd.window.as_ref().map(|w| (w.h as usize, w.sets.clone())),
            };
            let p = PolytopicPlant::new(
                a.model.vertices.clone(),
                &x0,
                alpha.clone(),
                sets,
                sub_seed(seed, 0),
            )
            .map_err(|source| RunError::Polytopic { file, source })?;
            Ok((Box::new(p), x0))
        }
        PlantSpec::Robot {
            initial,
            reference,
            substeps,
        } => {
            let params = a
                .model
                .robot
                .clone()
                .ok_or_else(|| RunError::NotARobot { file: file.clone() })?;
            let p = RobotPlant::new(
                params,
                a.model.x_max.clone(),
                reference.clone(),
                a.model.sampling_time,
                *substeps,
                initial,
                record_path,
            )
            .map_err(|source| RunError::Robot { file, source })?;
            let p = match &sc.disturbance.mismatch {
                Some(m) => p.with_mismatch(m),
                None => p,
            };
            Ok((Box::new(p), initial.clone()))
        }
    }
}

/// The number of samples of scenario `sc` at sampling time `tc`, checked before anything
/// is allocated or run: at least one, at most [`crate::limits::MAX_STEPS`]. `duration /
/// tc` saturates (a tiny or subnormal `tc` gives `u64::MAX` samples, refused here), so
/// every scheme (NCS-MPC, MPC-NDC, the comparison) must go through this check.
pub fn checked_steps(sc: &Scenario, tc: f64) -> Result<u64, RunError> {
    let steps = sc.steps(tc);
    if steps == 0 {
        return Err(RunError::TooShort {
            file: sc.file.clone(),
            duration: sc.duration,
            tc,
        });
    }
    if steps > crate::limits::MAX_STEPS {
        return Err(RunError::TooLong {
            file: sc.file.clone(),
            duration: sc.duration,
            tc,
            steps,
            max: crate::limits::MAX_STEPS,
        });
    }
    Ok(steps)
}

/// Build an engine for any scheme (helper E's MPC-NDC roles plug in here).
pub fn build_engine(
    a: &DesignArtifact,
    sc: &Scenario,
    seed: u64,
    scheme: Scheme,
    record_path: bool,
) -> Result<(Engine, Vec<f64>), RunError> {
    let tc = a.model.sampling_time;
    if let Some(s) = sc.sampling_time {
        if (s - tc).abs() > 1e-12 * tc.max(1.0) {
            return Err(RunError::SamplingTime {
                file: sc.file.clone(),
                scenario: s,
                design: tc,
            });
        }
    }
    let steps = checked_steps(sc, tc)?;
    let (plant, x0) = build_plant(a, sc, seed, record_path)?;
    let spec = |src: &crate::scenario::ChannelSource, dir: &'static str| {
        src.to_spec(tc).map_err(|source| RunError::Replay {
            file: sc.file.clone(),
            dir,
            source,
        })
    };
    let sc_ch = SimChannel::new(spec(&sc.sc, "sc")?, sub_seed(seed, 1));
    let ca_ch = SimChannel::new(spec(&sc.ca, "ca")?, sub_seed(seed, 2));
    let net = &a.model.network;
    let cfg = EngineConfig {
        steps,
        sampling_time: tc,
        input_set: crate::scenario::InputLimits::resolve(sc.input_limits.as_ref(), &a.model.input)
            .set,
        escape_sets: vec![
            a.dd.sets.last().expect("checked").clone(),
            a.iod.sets.last().expect("checked").clone(),
        ],
        data_loss_age: net.mati.saturating_sub(net.tau_c_max),
        seed,
    };
    // The countdown controller is certified on the window level sets: escapes are
    // tested on the window (Engine::with_window_escape).
    let window = (scheme.name == netmpc_roles::ncs_roles::WINDOW_SCHEME)
        .then_some(a.dd.window.as_ref())
        .flatten()
        .map(|w| (w.h as usize, w.sets.clone()));
    let mut e = Engine::new(cfg, scheme, plant, Box::new(sc_ch), Box::new(ca_ch))?
        .with_disturbance(disturbance_for(sc, seed));
    if let Some((h, sets)) = window {
        e = e.with_window_escape(h, sets);
    }
    Ok((e, x0))
}

/// The scenario's disturbance generator for run seed `seed` (sub-seeds 4: process, 5:
/// measurement noise); `None` when the scenario has none.
pub fn disturbance_for(sc: &Scenario, seed: u64) -> Option<Disturbance> {
    sc.disturbance
        .is_active()
        .then(|| Disturbance::new(sc.disturbance.clone(), sub_seed(seed, 4), sub_seed(seed, 5)))
}

/// Run NCS-MPC once. With `out_dir`, writes `trace.csv` (and `robot_path.csv` for the
/// robot) there.
pub fn run_ncs(
    a: &DesignArtifact,
    sc: &Scenario,
    seed: u64,
    opts: NcsOptions,
    out_dir: Option<&Path>,
) -> Result<RunOutput, RunError> {
    run_ncs_with(a, sc, seed, opts, out_dir, OutputOptions::default())
}

/// What a run writes into its output directory.
#[derive(Clone, Copy, Debug)]
pub struct OutputOptions {
    /// Keep one `trace.csv` row in `trace_every` samples; 0: no `trace.csv`.
    pub trace_every: u64,
    /// Keep the trace in memory ([`RunOutput::trace`]).
    pub keep_trace: bool,
}

impl Default for OutputOptions {
    fn default() -> Self {
        Self {
            trace_every: 1,
            keep_trace: false,
        }
    }
}

/// [`run_ncs`] with output options.
pub fn run_ncs_with(
    a: &DesignArtifact,
    sc: &Scenario,
    seed: u64,
    opts: NcsOptions,
    out_dir: Option<&Path>,
    output: OutputOptions,
) -> Result<RunOutput, RunError> {
    let scheme = ncs_scheme(a, opts)?;
    let mut out = run_scheme_with(a, sc, seed, scheme, out_dir, output)?;
    // Every NCS-MPC command datagram has the same layout: split its bits.
    let m = a.model.vertices[0].g.ncols().min(255) as u8;
    let h = netmpc_core::codec::EncodeOptions::default()
        .width(opts.wire)
        .seq(Some(0))
        .header(netmpc_core::codec::Kind::Command, m, 0);
    let s = &mut out.summary;
    s.compensation = Some(opts.compensation_label().to_string());
    if s.max_datagram_bits == 8 * h.packet_bytes() as u64 {
        let frac = h.payload_bits() as f64 / (8 * h.packet_bytes()) as f64;
        s.payload_bits_per_step = Some(s.bits_per_step * frac);
        s.header_bits_per_step = Some(s.bits_per_step * (1.0 - frac));
    }
    Ok(out)
}

/// Run any scheme once (see [`run_ncs`]).
pub fn run_scheme(
    a: &DesignArtifact,
    sc: &Scenario,
    seed: u64,
    scheme: Scheme,
    out_dir: Option<&Path>,
) -> Result<RunOutput, RunError> {
    run_scheme_with(a, sc, seed, scheme, out_dir, OutputOptions::default())
}

/// [`run_scheme`] with output options. Every file is written atomically
/// (`netmpc_artifact::fsio`); an interrupted run commits none.
pub fn run_scheme_with(
    a: &DesignArtifact,
    sc: &Scenario,
    seed: u64,
    scheme: Scheme,
    out_dir: Option<&Path>,
    output: OutputOptions,
) -> Result<RunOutput, RunError> {
    let (mut engine, x0) = build_engine(a, sc, seed, scheme, out_dir.is_some())?;
    let n = a.model.vertices[0].phi.nrows();
    let m = a.model.vertices[0].g.ncols();
    let io = |path: &Path, source| RunError::Io {
        path: path.display().to_string(),
        source,
    };
    let tc = a.model.sampling_time;
    let steps = checked_steps(sc, tc)?;
    let mut mem = output.keep_trace.then(|| TraceData::new(n, m, tc, steps));
    let mut summary = match out_dir {
        Some(dir) if output.trace_every > 0 => {
            let tp = dir.join("trace.csv");
            let mut w = TraceWriter::create(&tp, n, m, tc)
                .map_err(|e| io(&tp, e))?
                .every(output.trace_every);
            let mut err = None;
            let s = engine.run(&mut |r: &StepRecord| {
                if let Some(t) = &mut mem {
                    t.push(r);
                }
                if err.is_none() {
                    if let Err(e) = w.write(r) {
                        err = Some(e);
                    }
                }
            });
            if let Some(e) = err {
                return Err(io(&tp, e));
            }
            if crate::stop::requested() {
                return Err(RunError::Interrupted);
            }
            w.commit().map_err(|e| io(&tp, e))?;
            s
        }
        _ => engine.run(&mut |r: &StepRecord| {
            if let Some(t) = &mut mem {
                t.push(r);
            }
        }),
    };
    if crate::stop::requested() {
        return Err(RunError::Interrupted);
    }
    summary.start_level = start_level(a, &x0);
    summary.input_limits = Some(crate::scenario::InputLimits::resolve(
        sc.input_limits.as_ref(),
        &a.model.input,
    ));
    let path = engine.plant().path().map(<[PathPoint]>::to_vec);
    if let (Some(dir), Some(p)) = (out_dir, &path) {
        let pp = dir.join("robot_path.csv");
        write_path(&pp, p).map_err(|e| io(&pp, e))?;
    }
    Ok(RunOutput {
        summary,
        path,
        initial_state: x0,
        trace: mem,
    })
}

/// `min_F x0' P_N^F x0` over the families `F` (DD, IOD) with a largest set `T_N^F`: the
/// initial state lies in the region the sequences cover (docs/theory.md §14, "Coverage") iff
/// this is `<= 1`. `None` when `x0` has the wrong length or no family has a set.
pub fn start_level(a: &DesignArtifact, x0: &[f64]) -> Option<f64> {
    [&a.dd, &a.iod]
        .into_iter()
        .filter_map(|f| f.sets.last())
        .filter(|p| p.nrows() == x0.len())
        .map(|p| crate::engine::quad_form(p, x0))
        .reduce(f64::min)
}

/// Write `robot_path.csv`: `t,x,y,theta,x_ref,y_ref,theta_ref`.
pub fn write_path(path: &Path, p: &[PathPoint]) -> std::io::Result<()> {
    use netmpc_artifact::fsio::fmt_f64 as f;
    let mut w = netmpc_artifact::fsio::AtomicFile::create(path)?;
    writeln!(w, "t,x,y,theta,x_ref,y_ref,theta_ref")?;
    for q in p {
        writeln!(
            w,
            "{},{},{},{},{},{},{}",
            f(q.t),
            f(q.x),
            f(q.y),
            f(q.theta),
            f(q.x_ref),
            f(q.y_ref),
            f(q.theta_ref)
        )?;
    }
    w.commit()
}

/// `C_N = 1'M_N 1` (the sum of the blocks of the last window set): the constant-history
/// level set `{x : [x; ...; x]'M_N [x; ...; x] <= 1}` of the LK window sequence, `None`
/// without one.
fn window_history_shape(a: &DesignArtifact) -> Option<Mat> {
    let w = a.dd.window.as_ref()?;
    let m = w.sets.last()?;
    let n = a.model.vertices.first()?.phi.nrows();
    let mut c = Mat::zeros(n, n);
    for bi in 0..=w.h as usize {
        for bj in 0..=w.h as usize {
            for i in 0..n {
                for j in 0..n {
                    c[(i, j)] += m[(bi * n + i, bj * n + j)];
                }
            }
        }
    }
    Some(c)
}
