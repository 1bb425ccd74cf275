//! The scenario file (TOML), documented in `docs/scenario-format.md`: duration, seed,
//! plant kind and `alpha` policy, initial state, reference path (robot), and the channel
//! of each direction (`sc`: sensor-to-controller, `ca`: controller-to-actuator) with time
//! windows. Times are in seconds, delays in samples.
//!
//! Every error names the file, the field (a TOML path such as
//! `channel.sc.window[0].delay.max`) and the reason ([`ScenarioError`]).
use crate::channel::{
    ChannelSpec, DelayDist, DelaySpec, Link, LinkModel, LossSpec, ReplayError, ReplayTrace, Window,
};
use crate::disturbance::DisturbanceSpec;
use crate::ncs_roles::{DeliveryOption, NcsOptions};
use crate::plant::{AlphaPolicy, ReferenceProfile};
use netmpc_core::predict::{Compensation, NominalModel};
use std::path::{Path, PathBuf};
use toml::Value;

mod limits;
pub use limits::InputLimits;

/// Why a scenario file was rejected.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error("{file}: cannot read the scenario file: {source}")]
    Io {
        file: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{file}: TOML syntax error: {reason}")]
    Syntax { file: String, reason: String },
    #[error("{file}: missing field `{field}`: {reason}")]
    Missing {
        file: String,
        field: String,
        reason: String,
    },
    #[error("{file}: unknown field `{field}` (known here: {known})")]
    Unknown {
        file: String,
        field: String,
        known: String,
    },
    #[error("{file}: field `{field}` has the wrong type: expected {expected}, found {found}")]
    WrongType {
        file: String,
        field: String,
        expected: String,
        found: String,
    },
    #[error("{file}: field `{field}` has an invalid value: {reason}")]
    Invalid {
        file: String,
        field: String,
        reason: String,
    },
    #[error("{file}: field `{field}`: {source}")]
    Replay {
        file: String,
        field: String,
        #[source]
        source: Box<ReplayError>,
    },
}

impl ScenarioError {
    /// The offending field (TOML path), when there is one.
    pub fn field(&self) -> Option<&str> {
        match self {
            ScenarioError::Io { .. } | ScenarioError::Syntax { .. } => None,
            ScenarioError::Missing { field, .. }
            | ScenarioError::Unknown { field, .. }
            | ScenarioError::WrongType { field, .. }
            | ScenarioError::Invalid { field, .. }
            | ScenarioError::Replay { field, .. } => Some(field),
        }
    }
}

/// Numeric precision of the NCS-MPC core and codec (defined with the NCS-MPC roles).
pub use netmpc_roles::ncs_roles::Precision;

/// Which set an initial state on a boundary is drawn on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BoundaryFamily {
    Dd,
    Iod,
    /// DD or IOD with probability 1/2 each.
    Either,
    /// The constant-history level set `E(1'M_N 1)` of the design's LK window sequence
    /// (docs/theory.md §12, "LK window sequences"): `x0` held since `-infinity`.
    Window,
}

/// Initial state of a polytopic plant.
#[derive(Clone, Debug, PartialEq)]
pub enum InitialState {
    Fixed(Vec<f64>),
    /// A point drawn uniformly in direction on the boundary of `scale * T_N^F`
    /// (`x = scale * L^-T d / ||d||`, `P = L L'`, `d` Gaussian), from the run's seed.
    Boundary {
        family: BoundaryFamily,
        scale: f64,
    },
}

/// The simulated plant.
#[derive(Clone, Debug, PartialEq)]
pub enum PlantSpec {
    /// The design's polytope (paper (1)-(3)).
    Polytopic {
        alpha: AlphaPolicy,
        initial: InitialState,
    },
    /// The nonlinear robot of the design's `model.robot` parameters.
    Robot {
        initial: Vec<f64>,
        reference: ReferenceProfile,
        substeps: u32,
    },
}

/// Where a replayed trace comes from (parsed again once `T_c` is known).
#[derive(Clone, Debug, PartialEq)]
pub struct ReplaySource {
    pub file: PathBuf,
    pub text: String,
    pub time_column: String,
    pub delay_column: String,
    pub lost_column: Option<String>,
}

/// A link as written in the file (times not yet in ticks).
#[derive(Clone, Debug, PartialEq)]
pub enum LinkSource {
    Model(LinkModel),
    Replay(ReplaySource),
}

/// A time window (seconds).
#[derive(Clone, Debug, PartialEq)]
pub struct WindowSource {
    pub from: f64,
    pub until: f64,
    pub link: LinkSource,
}

/// One direction as written in the file.
#[derive(Clone, Debug, PartialEq)]
pub struct ChannelSource {
    pub base: LinkSource,
    pub windows: Vec<WindowSource>,
}

impl ChannelSource {
    pub fn ideal() -> Self {
        Self {
            base: LinkSource::Model(LinkModel::ideal()),
            windows: vec![],
        }
    }

    /// Convert to ticks with the design's sampling time.
    pub fn to_spec(&self, tc: f64) -> Result<ChannelSpec, ReplayError> {
        let conv = |l: &LinkSource| -> Result<Link, ReplayError> {
            Ok(match l {
                LinkSource::Model(m) => Link::Model(m.clone()),
                LinkSource::Replay(r) => Link::Replay(ReplayTrace::parse(
                    &r.text,
                    &r.file.display().to_string(),
                    tc,
                    &r.time_column,
                    &r.delay_column,
                    r.lost_column.as_deref(),
                )?),
            })
        };
        let tick = |s: f64| (s / tc).round() as u64;
        Ok(ChannelSpec {
            base: conv(&self.base)?,
            windows: self
                .windows
                .iter()
                .map(|w| {
                    Ok(Window {
                        from: tick(w.from),
                        until: tick(w.until),
                        link: conv(&w.link)?,
                    })
                })
                .collect::<Result<_, ReplayError>>()?,
        })
    }

    /// Largest delay of any statistical link (replay links are not counted).
    pub fn max_model_delay(&self) -> u32 {
        std::iter::once(&self.base)
            .chain(self.windows.iter().map(|w| &w.link))
            .filter_map(|l| match l {
                LinkSource::Model(m) => Some(m.delay.dist.max()),
                LinkSource::Replay(_) => None,
            })
            .max()
            .unwrap_or(0)
    }
}

/// A parsed scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// Where it was read from.
    pub file: String,
    pub name: String,
    /// Simulated time (s).
    pub duration: f64,
    pub seed: u64,
    /// When given, must equal the design's `T_c`.
    pub sampling_time: Option<f64>,
    pub precision: Precision,
    pub plant: PlantSpec,
    /// The plant's physical input limits (`[plant] u_max`/`u_radius`), if given.
    pub input_limits: Option<netmpc_artifact::model::InputSet>,
    pub sc: ChannelSource,
    pub ca: ChannelSource,
    /// `[scheme]` delay-compensation options (unset fields keep the defaults of
    /// [`crate::ncs_roles::NcsOptions`]).
    pub compensation: CompensationSpec,
    /// `[disturbance]`.
    pub disturbance: DisturbanceSpec,
}

/// `[scheme]` delay-compensation fields of a scenario; `None` keeps the default.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CompensationSpec {
    pub mode: Option<Compensation>,
    pub delivery: Option<DeliveryOption>,
    pub model: Option<NominalModel>,
    pub max_age: Option<u32>,
}

impl CompensationSpec {
    /// Apply the fields that are set to `opts`.
    pub fn apply(&self, opts: &mut NcsOptions) {
        if let Some(m) = self.mode {
            opts.compensation = m;
        }
        if let Some(d) = self.delivery {
            opts.delivery = d;
        }
        if let Some(m) = self.model {
            opts.model = m;
        }
        if self.max_age.is_some() {
            opts.max_age = self.max_age;
        }
    }
}

impl Scenario {
    /// Number of samples for a sampling time `tc`: `round(duration / tc)`, saturating
    /// (`u64::MAX` when the quotient overflows, 0 when it is NaN). Unchecked: runs use
    /// [`crate::run::checked_steps`], which refuses 0 and more than the step limit.
    pub fn steps(&self, tc: f64) -> u64 {
        (self.duration / tc).round() as u64
    }
}

/// Read and validate a scenario file.
pub fn load_scenario(path: &Path) -> Result<Scenario, ScenarioError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
        file: file.clone(),
        source,
    })?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    parse_scenario(&text, &file, &dir)
}

/// Parse scenario text; `file` names it in errors, `dir` resolves replay files.
pub fn parse_scenario(text: &str, file: &str, dir: &Path) -> Result<Scenario, ScenarioError> {
    let root: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| ScenarioError::Syntax {
            file: file.to_string(),
            reason: e.to_string().trim().replace('\n', " "),
        })?;
    let c = Cx { file, dir };
    c.known(
        &root,
        "",
        &[
            "name",
            "duration",
            "seed",
            "sampling_time",
            "scheme",
            "plant",
            "channel",
            "disturbance",
        ],
    )?;
    let name = match root.get("name") {
        Some(v) => c.string(v, "name")?.to_string(),
        None => Path::new(file)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
    };
    let duration = c.pos_f64(
        c.req(&root, "", "duration", "simulated time in seconds")?,
        "duration",
    )?;
    let seed = match root.get("seed") {
        Some(v) => c.uint(v, "seed")?,
        None => 0,
    };
    let sampling_time = root
        .get("sampling_time")
        .map(|v| c.pos_f64(v, "sampling_time"))
        .transpose()?;
    let mut compensation = CompensationSpec::default();
    let precision = match root.get("scheme") {
        None => Precision::F64,
        Some(v) => {
            let t = c.table(v, "scheme")?;
            c.known(
                t,
                "scheme",
                &[
                    "precision",
                    "compensation",
                    "delivery",
                    "playback_delay",
                    "prediction_model",
                    "prediction_vertex",
                    "max_prediction_age",
                ],
            )?;
            compensation = c.compensation(t)?;
            match t.get("precision") {
                None => Precision::F64,
                Some(p) => match c.string(p, "scheme.precision")? {
                    "f64" => Precision::F64,
                    "f32" => Precision::F32,
                    o => {
                        return Err(c.invalid(
                            "scheme.precision",
                            format!("`{o}`: expected \"f64\" or \"f32\""),
                        ))
                    }
                },
            }
        }
    };
    let plant_t = c.table(c.req(&root, "", "plant", "the simulated plant")?, "plant")?;
    let (plant_t, input_limits) = c.input_limits(plant_t)?;
    let plant = c.plant(&plant_t)?;
    let (sc, ca) = match root.get("channel") {
        None => (ChannelSource::ideal(), ChannelSource::ideal()),
        Some(v) => {
            let t = c.table(v, "channel")?;
            c.known(t, "channel", &["sc", "ca"])?;
            let get = |k: &str| -> Result<ChannelSource, ScenarioError> {
                match t.get(k) {
                    None => Ok(ChannelSource::ideal()),
                    Some(v) => c.channel(
                        c.table(v, &format!("channel.{k}"))?,
                        &format!("channel.{k}"),
                    ),
                }
            };
            (get("sc")?, get("ca")?)
        }
    };
    let disturbance = match root.get("disturbance") {
        None => DisturbanceSpec::default(),
        Some(v) => c.disturbance(c.table(v, "disturbance")?)?,
    };
    Ok(Scenario {
        file: file.to_string(),
        name,
        duration,
        seed,
        sampling_time,
        precision,
        plant,
        input_limits,
        sc,
        ca,
        compensation,
        disturbance,
    })
}

impl Cx<'_> {
    /// The delay-compensation fields of `[scheme]`.
    fn compensation(&self, t: &toml::Table) -> Result<CompensationSpec, ScenarioError> {
        let mut c = CompensationSpec::default();
        if let Some(v) = t.get("compensation") {
            c.mode = Some(match self.string(v, "scheme.compensation")? {
                "none" => Compensation::None,
                "predict" => Compensation::Predict,
                "window" => Compensation::Window,
                o => {
                    return Err(self.invalid(
                        "scheme.compensation",
                        format!("`{o}`: expected \"none\" (the paper), \"predict\" or \"window\""),
                    ))
                }
            });
        }
        let delay = t
            .get("playback_delay")
            .map(|v| self.samples(v, "scheme.playback_delay"))
            .transpose()?;
        if let Some(d) = delay {
            if d as usize >= netmpc_core::actuator::PLAYBACK_SLOTS {
                return Err(self.invalid(
                    "scheme.playback_delay",
                    format!(
                        "{d} samples: the actuator holds at most {} pending commands",
                        netmpc_core::actuator::PLAYBACK_SLOTS
                    ),
                ));
            }
        }
        match t.get("delivery") {
            None => {
                if delay.is_some() {
                    c.delivery = Some(DeliveryOption::Playback(delay));
                }
            }
            Some(v) => match self.string(v, "scheme.delivery")? {
                "playback" => c.delivery = Some(DeliveryOption::Playback(delay)),
                "last_seen" => {
                    if delay.is_some() {
                        return Err(self.invalid(
                            "scheme.playback_delay",
                            "only used with delivery = \"playback\"".into(),
                        ));
                    }
                    c.delivery = Some(DeliveryOption::LastSeen)
                }
                o => {
                    return Err(self.invalid(
                        "scheme.delivery",
                        format!("`{o}`: expected \"playback\" or \"last_seen\""),
                    ))
                }
            },
        }
        let vertex = t
            .get("prediction_vertex")
            .map(|v| self.uint(v, "scheme.prediction_vertex"))
            .transpose()?;
        match t.get("prediction_model") {
            None if vertex.is_some() => {
                return Err(self.invalid(
                    "scheme.prediction_vertex",
                    "only used with prediction_model = \"vertex\"".into(),
                ))
            }
            None => {}
            Some(v) => match self.string(v, "scheme.prediction_model")? {
                "vertex_mean" if vertex.is_none() => c.model = Some(NominalModel::VertexMean),
                "vertex" => {
                    let j = vertex.ok_or_else(|| ScenarioError::Missing {
                        file: self.file.into(),
                        field: "scheme.prediction_vertex".into(),
                        reason: "the 0-based vertex of prediction_model = \"vertex\"".into(),
                    })?;
                    c.model = Some(NominalModel::Vertex(j as usize));
                }
                "vertex_mean" => {
                    return Err(self.invalid(
                        "scheme.prediction_vertex",
                        "only used with prediction_model = \"vertex\"".into(),
                    ))
                }
                o => {
                    return Err(self.invalid(
                        "scheme.prediction_model",
                        format!("`{o}`: expected \"vertex_mean\" or \"vertex\""),
                    ))
                }
            },
        }
        c.max_age = t
            .get("max_prediction_age")
            .map(|v| self.samples(v, "scheme.max_prediction_age"))
            .transpose()?;
        Ok(c)
    }
}

pub(crate) struct Cx<'a> {
    file: &'a str,
    dir: &'a Path,
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

fn type_name(v: &Value) -> &'static str {
    match v {
        Value::String(_) => "a string",
        Value::Integer(_) => "an integer",
        Value::Float(_) => "a float",
        Value::Boolean(_) => "a boolean",
        Value::Datetime(_) => "a datetime",
        Value::Array(_) => "an array",
        Value::Table(_) => "a table",
    }
}

impl Cx<'_> {
    pub(crate) fn invalid(&self, field: &str, reason: String) -> ScenarioError {
        ScenarioError::Invalid {
            file: self.file.into(),
            field: field.into(),
            reason,
        }
    }
    pub(crate) fn wrong(&self, field: &str, expected: &str, v: &Value) -> ScenarioError {
        ScenarioError::WrongType {
            file: self.file.into(),
            field: field.into(),
            expected: expected.into(),
            found: type_name(v).into(),
        }
    }
    pub(crate) fn known(
        &self,
        t: &toml::Table,
        path: &str,
        keys: &[&str],
    ) -> Result<(), ScenarioError> {
        for k in t.keys() {
            if !keys.contains(&k.as_str()) {
                return Err(ScenarioError::Unknown {
                    file: self.file.into(),
                    field: join(path, k),
                    known: keys.join(", "),
                });
            }
        }
        Ok(())
    }
    pub(crate) fn req<'v>(
        &self,
        t: &'v toml::Table,
        path: &str,
        key: &str,
        what: &str,
    ) -> Result<&'v Value, ScenarioError> {
        t.get(key).ok_or_else(|| ScenarioError::Missing {
            file: self.file.into(),
            field: join(path, key),
            reason: what.into(),
        })
    }
    pub(crate) fn table<'v>(
        &self,
        v: &'v Value,
        field: &str,
    ) -> Result<&'v toml::Table, ScenarioError> {
        v.as_table().ok_or_else(|| self.wrong(field, "a table", v))
    }
    pub(crate) fn string<'v>(&self, v: &'v Value, field: &str) -> Result<&'v str, ScenarioError> {
        v.as_str().ok_or_else(|| self.wrong(field, "a string", v))
    }
    pub(crate) fn f64(&self, v: &Value, field: &str) -> Result<f64, ScenarioError> {
        let x = match v {
            Value::Float(f) => *f,
            Value::Integer(i) => *i as f64,
            _ => return Err(self.wrong(field, "a number", v)),
        };
        if !x.is_finite() {
            return Err(self.invalid(field, format!("{x} is not finite")));
        }
        Ok(x)
    }
    pub(crate) fn pos_f64(&self, v: &Value, field: &str) -> Result<f64, ScenarioError> {
        let x = self.f64(v, field)?;
        if x <= 0.0 {
            return Err(self.invalid(field, format!("{x} must be > 0")));
        }
        Ok(x)
    }
    pub(crate) fn prob(&self, v: &Value, field: &str) -> Result<f64, ScenarioError> {
        let x = self.f64(v, field)?;
        if !(0.0..=1.0).contains(&x) {
            return Err(self.invalid(field, format!("{x} is not a probability in [0, 1]")));
        }
        Ok(x)
    }
    pub(crate) fn uint(&self, v: &Value, field: &str) -> Result<u64, ScenarioError> {
        match v {
            Value::Integer(i) if *i >= 0 => Ok(*i as u64),
            Value::Integer(i) => Err(self.invalid(field, format!("{i} must be >= 0"))),
            _ => Err(self.wrong(field, "a non-negative integer", v)),
        }
    }
    pub(crate) fn samples(&self, v: &Value, field: &str) -> Result<u32, ScenarioError> {
        let x = match v {
            Value::Integer(_) => self.uint(v, field)?,
            _ => return Err(self.wrong(field, "an integer number of samples", v)),
        };
        u32::try_from(x).map_err(|_| self.invalid(field, format!("{x} samples is too large")))
    }
    pub(crate) fn vec_f64(&self, v: &Value, field: &str) -> Result<Vec<f64>, ScenarioError> {
        let a = v
            .as_array()
            .ok_or_else(|| self.wrong(field, "an array of numbers", v))?;
        a.iter()
            .enumerate()
            .map(|(i, x)| self.f64(x, &format!("{field}[{i}]")))
            .collect()
    }

    fn plant(&self, t: &toml::Table) -> Result<PlantSpec, ScenarioError> {
        let kind = self.string(
            self.req(t, "plant", "kind", "\"polytopic\" or \"robot\"")?,
            "plant.kind",
        )?;
        match kind {
            "polytopic" => {
                self.known(t, "plant", &["kind", "alpha", "vertex", "initial_state"])?;
                let alpha = match self.string(
                    self.req(t, "plant", "alpha", "\"fixed\", \"random_vertex\", \"random_simplex\" or \"adversarial\"")?,
                    "plant.alpha",
                )? {
                    "fixed" => {
                        let j = self.uint(
                            self.req(t, "plant", "vertex", "the 0-based vertex used by alpha = \"fixed\"")?,
                            "plant.vertex",
                        )?;
                        AlphaPolicy::Fixed(j as usize)
                    }
                    "random_vertex" => AlphaPolicy::RandomVertex,
                    "random_simplex" => AlphaPolicy::RandomSimplex,
                    "adversarial" => AlphaPolicy::Adversarial,
                    o => {
                        return Err(self.invalid(
                            "plant.alpha",
                            format!("`{o}`: expected \"fixed\", \"random_vertex\", \"random_simplex\" or \"adversarial\""),
                        ))
                    }
                };
                if t.contains_key("vertex") && !matches!(alpha, AlphaPolicy::Fixed(_)) {
                    return Err(
                        self.invalid("plant.vertex", "only used with alpha = \"fixed\"".into())
                    );
                }
                let v = self.req(
                    t,
                    "plant",
                    "initial_state",
                    "an array, or a table { boundary = \"dd\"|\"iod\"|\"either\"|\"window\", scale = s }",
                )?;
                let initial = match v {
                    Value::Array(_) => InitialState::Fixed(self.vec_f64(v, "plant.initial_state")?),
                    Value::Table(b) => {
                        self.known(b, "plant.initial_state", &["boundary", "scale"])?;
                        let f = "plant.initial_state.boundary";
                        let family = match self.string(
                            self.req(
                                b,
                                "plant.initial_state",
                                "boundary",
                                "\"dd\", \"iod\", \"either\" or \"window\"",
                            )?,
                            f,
                        )? {
                            "dd" => BoundaryFamily::Dd,
                            "iod" => BoundaryFamily::Iod,
                            "either" => BoundaryFamily::Either,
                            "window" => BoundaryFamily::Window,
                            o => {
                                return Err(self.invalid(
                                    f,
                                    format!(
                                        "`{o}`: expected \"dd\", \"iod\", \"either\" or \"window\""
                                    ),
                                ))
                            }
                        };
                        let scale = match b.get("scale") {
                            None => 1.0,
                            Some(s) => self.pos_f64(s, "plant.initial_state.scale")?,
                        };
                        InitialState::Boundary { family, scale }
                    }
                    _ => return Err(self.wrong("plant.initial_state", "an array or a table", v)),
                };
                Ok(PlantSpec::Polytopic { alpha, initial })
            }
            "robot" => {
                self.known(
                    t,
                    "plant",
                    &["kind", "initial_state", "reference", "substeps"],
                )?;
                let initial = self.vec_f64(
                    self.req(
                        t,
                        "plant",
                        "initial_state",
                        "the initial path-frame error [e_x, e_y, e_v, e_theta, e_omega]",
                    )?,
                    "plant.initial_state",
                )?;
                if initial.len() != 5 {
                    return Err(self.invalid(
                        "plant.initial_state",
                        format!("the robot error has 5 components, got {}", initial.len()),
                    ));
                }
                let substeps = match t.get("substeps") {
                    None => 10,
                    Some(v) => {
                        let s = self.samples(v, "plant.substeps")?;
                        if s == 0 {
                            return Err(self.invalid("plant.substeps", "must be >= 1".into()));
                        }
                        s
                    }
                };
                let r = self.table(
                    self.req(t, "plant", "reference", "the reference turn-rate profile")?,
                    "plant.reference",
                )?;
                let kind = self.string(
                    self.req(r, "plant.reference", "kind", "\"sine\" or \"constant\"")?,
                    "plant.reference.kind",
                )?;
                let reference = match kind {
                    "sine" => {
                        self.known(r, "plant.reference", &["kind", "amplitude", "period"])?;
                        let amplitude = self.f64(
                            self.req(r, "plant.reference", "amplitude", "rad/s")?,
                            "plant.reference.amplitude",
                        )?;
                        let period = self.pos_f64(
                            self.req(r, "plant.reference", "period", "s")?,
                            "plant.reference.period",
                        )?;
                        ReferenceProfile::Sine { amplitude, period }
                    }
                    "constant" => {
                        self.known(r, "plant.reference", &["kind", "omega"])?;
                        let omega = self.f64(
                            self.req(r, "plant.reference", "omega", "rad/s")?,
                            "plant.reference.omega",
                        )?;
                        ReferenceProfile::Constant { omega }
                    }
                    o => {
                        return Err(self.invalid(
                            "plant.reference.kind",
                            format!("`{o}`: expected \"sine\" or \"constant\""),
                        ))
                    }
                };
                Ok(PlantSpec::Robot {
                    initial,
                    reference,
                    substeps,
                })
            }
            o => Err(self.invalid(
                "plant.kind",
                format!("`{o}`: expected \"polytopic\" or \"robot\""),
            )),
        }
    }

    fn channel(&self, t: &toml::Table, path: &str) -> Result<ChannelSource, ScenarioError> {
        self.known(t, path, &["delay", "loss", "duplicate", "replay", "window"])?;
        let base = self.link(t, path)?;
        let mut windows = Vec::new();
        if let Some(v) = t.get("window") {
            let arr = v.as_array().ok_or_else(|| {
                self.wrong(
                    &join(path, "window"),
                    "an array of tables ([[...window]])",
                    v,
                )
            })?;
            for (i, w) in arr.iter().enumerate() {
                let wp = format!("{path}.window[{i}]");
                let wt = self.table(w, &wp)?;
                self.known(
                    wt,
                    &wp,
                    &["from", "until", "delay", "loss", "duplicate", "replay"],
                )?;
                let from = self.f64(
                    self.req(wt, &wp, "from", "window start (s)")?,
                    &join(&wp, "from"),
                )?;
                let until = self.f64(
                    self.req(wt, &wp, "until", "window end (s, exclusive)")?,
                    &join(&wp, "until"),
                )?;
                if from < 0.0 {
                    return Err(self.invalid(&join(&wp, "from"), format!("{from} must be >= 0")));
                }
                if until <= from {
                    return Err(self.invalid(
                        &join(&wp, "until"),
                        format!("{until} must be > from = {from}"),
                    ));
                }
                windows.push(WindowSource {
                    from,
                    until,
                    link: self.link(wt, &wp)?,
                });
            }
        }
        Ok(ChannelSource { base, windows })
    }

    fn link(&self, t: &toml::Table, path: &str) -> Result<LinkSource, ScenarioError> {
        if let Some(v) = t.get("replay") {
            for k in ["delay", "loss", "duplicate"] {
                if t.contains_key(k) {
                    return Err(
                        self.invalid(&join(path, k), "cannot be combined with `replay`".into())
                    );
                }
            }
            let rp = join(path, "replay");
            let r = self.table(v, &rp)?;
            self.known(
                r,
                &rp,
                &["file", "time_column", "delay_column", "lost_column"],
            )?;
            let f = self.string(
                self.req(r, &rp, "file", "CSV file, relative to the scenario file")?,
                &join(&rp, "file"),
            )?;
            let file = self.dir.join(f);
            let col = |k: &str, d: &str| -> Result<String, ScenarioError> {
                r.get(k).map_or(Ok(d.to_string()), |v| {
                    Ok(self.string(v, &join(&rp, k))?.to_string())
                })
            };
            let time_column = col("time_column", "t")?;
            let delay_column = col("delay_column", "delay")?;
            let lost_column = match r.get("lost_column") {
                Some(v) => Some(self.string(v, &join(&rp, "lost_column"))?.to_string()),
                None if delay_column == "delay" => Some("lost".to_string()),
                None => None,
            };
            let text = std::fs::read_to_string(&file).map_err(|source| ScenarioError::Replay {
                file: self.file.into(),
                field: join(&rp, "file"),
                source: Box::new(ReplayError::Io {
                    file: file.display().to_string(),
                    source,
                }),
            })?;
            // Validate now (the tick conversion is redone with the design's T_c).
            ReplayTrace::parse(
                &text,
                &file.display().to_string(),
                1.0,
                &time_column,
                &delay_column,
                lost_column.as_deref(),
            )
            .map_err(|source| ScenarioError::Replay {
                file: self.file.into(),
                field: rp.clone(),
                source: Box::new(source),
            })?;
            return Ok(LinkSource::Replay(ReplaySource {
                file,
                text,
                time_column,
                delay_column,
                lost_column,
            }));
        }
        let delay = match t.get("delay") {
            None => DelaySpec {
                dist: DelayDist::Fixed(0),
                hold: 1,
            },
            Some(v) => self.delay(self.table(v, &join(path, "delay"))?, &join(path, "delay"))?,
        };
        let loss = match t.get("loss") {
            None => LossSpec::None,
            Some(v) => self.loss(self.table(v, &join(path, "loss"))?, &join(path, "loss"))?,
        };
        let duplicate = match t.get("duplicate") {
            None => 0.0,
            Some(v) => self.prob(v, &join(path, "duplicate"))?,
        };
        Ok(LinkSource::Model(LinkModel {
            delay,
            loss,
            duplicate,
        }))
    }

    fn delay(&self, t: &toml::Table, path: &str) -> Result<DelaySpec, ScenarioError> {
        let dist = self.string(
            self.req(t, path, "dist", "\"fixed\", \"uniform\" or \"discrete\"")?,
            &join(path, "dist"),
        )?;
        let hold = match t.get("hold") {
            None => 1,
            Some(v) => {
                let h = self.samples(v, &join(path, "hold"))?;
                if h == 0 {
                    return Err(self.invalid(&join(path, "hold"), "must be >= 1 sample".into()));
                }
                h
            }
        };
        let dist = match dist {
            "fixed" => {
                self.known(t, path, &["dist", "value", "hold"])?;
                DelayDist::Fixed(self.samples(
                    self.req(t, path, "value", "delay in samples")?,
                    &join(path, "value"),
                )?)
            }
            "uniform" => {
                self.known(t, path, &["dist", "min", "max", "hold"])?;
                let min = self.samples(
                    self.req(t, path, "min", "smallest delay (samples)")?,
                    &join(path, "min"),
                )?;
                let max = self.samples(
                    self.req(t, path, "max", "largest delay (samples)")?,
                    &join(path, "max"),
                )?;
                if max < min {
                    return Err(
                        self.invalid(&join(path, "max"), format!("{max} must be >= min = {min}"))
                    );
                }
                DelayDist::Uniform { min, max }
            }
            "discrete" => {
                self.known(t, path, &["dist", "values", "weights", "hold"])?;
                let vp = join(path, "values");
                let va = self.req(t, path, "values", "delays in samples")?;
                let arr = va
                    .as_array()
                    .ok_or_else(|| self.wrong(&vp, "an array of integers", va))?;
                let values = arr
                    .iter()
                    .enumerate()
                    .map(|(i, v)| self.samples(v, &format!("{vp}[{i}]")))
                    .collect::<Result<Vec<_>, _>>()?;
                if values.is_empty() {
                    return Err(self.invalid(&vp, "needs at least one delay".into()));
                }
                let weights = match t.get("weights") {
                    None => vec![1.0; values.len()],
                    Some(w) => self.vec_f64(w, &join(path, "weights"))?,
                };
                if weights.len() != values.len() {
                    return Err(self.invalid(
                        &join(path, "weights"),
                        format!("{} weights for {} values", weights.len(), values.len()),
                    ));
                }
                if weights.iter().any(|w| *w < 0.0) || weights.iter().sum::<f64>() <= 0.0 {
                    return Err(self.invalid(
                        &join(path, "weights"),
                        "weights must be >= 0 with a positive sum".into(),
                    ));
                }
                DelayDist::Discrete { values, weights }
            }
            o => {
                return Err(self.invalid(
                    &join(path, "dist"),
                    format!("`{o}`: expected \"fixed\", \"uniform\" or \"discrete\""),
                ))
            }
        };
        Ok(DelaySpec { dist, hold })
    }

    fn loss(&self, t: &toml::Table, path: &str) -> Result<LossSpec, ScenarioError> {
        let kind = self.string(
            self.req(
                t,
                path,
                "kind",
                "\"none\", \"bernoulli\" or \"gilbert_elliott\"",
            )?,
            &join(path, "kind"),
        )?;
        match kind {
            "none" => {
                self.known(t, path, &["kind"])?;
                Ok(LossSpec::None)
            }
            "bernoulli" => {
                self.known(t, path, &["kind", "p"])?;
                Ok(LossSpec::Bernoulli {
                    p: self.prob(
                        self.req(t, path, "p", "loss probability")?,
                        &join(path, "p"),
                    )?,
                })
            }
            "gilbert_elliott" => {
                self.known(t, path, &["kind", "p_gb", "p_bg", "loss_good", "loss_bad"])?;
                let g = |k: &str, what: &str, d: Option<f64>| -> Result<f64, ScenarioError> {
                    match (t.get(k), d) {
                        (Some(v), _) => self.prob(v, &join(path, k)),
                        (None, Some(d)) => Ok(d),
                        (None, None) => Err(ScenarioError::Missing {
                            file: self.file.into(),
                            field: join(path, k),
                            reason: what.into(),
                        }),
                    }
                };
                let p_gb = g("p_gb", "probability Good -> Bad per packet", None)?;
                let p_bg = g("p_bg", "probability Bad -> Good per packet", None)?;
                if p_bg == 0.0 {
                    return Err(self.invalid(
                        &join(path, "p_bg"),
                        "0 would make the Bad state absorbing".into(),
                    ));
                }
                Ok(LossSpec::GilbertElliott {
                    p_gb,
                    p_bg,
                    loss_good: g("loss_good", "", Some(0.0))?,
                    loss_bad: g("loss_bad", "", Some(1.0))?,
                })
            }
            o => Err(self.invalid(
                &join(path, "kind"),
                format!("`{o}`: expected \"none\", \"bernoulli\" or \"gilbert_elliott\""),
            )),
        }
    }
}
