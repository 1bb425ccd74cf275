//! The design artifact `DESIGN.json` (schema `netmpc.design.v1`), documented in
//! `docs/design-format.md`. Field names here are fixed: other tools read them.
//!
//! Matrices are row-major nested arrays ([`crate::matrix`]). Ellipsoids are
//! `E(P) = {x : x'Px <= 1}` with `P` the stored shape matrix (docs/theory.md §1, "Conventions").
use crate::matrix::Mat;
use crate::model::{IncrementModel, InputSet, Vertex};
use crate::robot::RobotParams;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The schema tag every artifact carries.
pub const SCHEMA: &str = "netmpc.design.v1";

/// Which of the two families.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FamilyId {
    Dd,
    Iod,
}

impl FamilyId {
    pub fn as_str(self) -> &'static str {
        match self {
            FamilyId::Dd => "dd",
            FamilyId::Iod => "iod",
        }
    }
}

/// Network bounds as recorded in the artifact (samples).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NetworkRecord {
    pub mati: u32,
    pub tau_c_max: u32,
}

/// The validated plant as recorded in the artifact.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelRecord {
    pub name: String,
    pub vertices: Vec<Vertex>,
    pub input: InputSet,
    pub x_max: Vec<f64>,
    pub network: NetworkRecord,
    pub sampling_time: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robot: Option<RobotParams>,
    /// Diagonal state scaling `S` the SDPs were solved in (`x = S x_hat`); certificates
    /// are evaluated in the same coordinates. Empty means identity.
    #[serde(default)]
    pub state_scaling: Vec<f64>,
    /// Names and units of the states and inputs from the model file (absent when not
    /// given); read them through [`ModelRecord::signals`].
    #[serde(default, skip_serializing_if = "crate::signals::Signals::is_empty")]
    pub signals: crate::signals::Signals,
}

impl ModelRecord {
    /// The names and units of the `n` states and `m` inputs, the defaults `x0..`, `u0..`
    /// (the `trace.csv` columns) filling a list that is absent or of another length.
    pub fn signals(&self) -> crate::signals::Signals {
        let n = self.vertices.first().map_or(0, |v| v.phi.nrows());
        let m = self.vertices.first().map_or(0, |v| v.g.ncols());
        self.signals.resolved(n, m)
    }
}

/// How a family's terminal law and set were obtained.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TerminalRecord {
    /// e.g. `"dd-descriptor-lk"` (docs/theory.md §2, "Terminal laws", DD synthesis at `h`),
    /// `"iod-razumikhin"` (classical delay-independent), or
    /// `"dd-descriptor-lk@mati-1"` (the DD synthesis used as the IOD law).
    pub construction: String,
    /// Delay `h` (samples) the terminal law is synthesised for.
    pub delay: u32,
    /// Descriptor LK matrices: `V = x'Px + sum x'Sx + h sum sum y'Ry`. Present for the
    /// DD construction.
    #[serde(default, skip_serializing_if = "Option::is_none", with = "opt_rows")]
    pub lk_p: Option<Mat>,
    #[serde(default, skip_serializing_if = "Option::is_none", with = "opt_rows")]
    pub lk_s: Option<Mat>,
    #[serde(default, skip_serializing_if = "Option::is_none", with = "opt_rows")]
    pub lk_r: Option<Mat>,
    /// The line search parameter `eps` of the descriptor method.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eps: Option<f64>,
    /// Which matrix is stored as `T_0` (e.g. `"P + h S"`), and why.
    pub t0_choice: String,
    /// The raw decision variables of the terminal SDP, so that `verify` can rebuild the
    /// LMIs independently of the synthesis code and re-check them.
    pub certificate: TerminalCertificate,
}

/// Raw terminal-SDP variables, in the **scaled** coordinates `x = S x_hat` (see
/// `ModelRecord::state_scaling`). Every matrix is n-by-n unless noted.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum TerminalCertificate {
    /// Discrete descriptor LK synthesis (docs/theory.md §2, "Terminal laws") at delay `h` with the
    /// restriction `P3 = eps P2`: variables `Q` (full), `Pb, Sb, Rb` (symmetric), `S12b`
    /// (full), `Y` (m-by-n), with `K = Y inv(Q)`.
    DescriptorLk {
        h: u32,
        eps: f64,
        #[serde(with = "crate::matrix::rows")]
        q: Mat,
        #[serde(with = "crate::matrix::rows")]
        pb: Mat,
        #[serde(with = "crate::matrix::rows")]
        sb: Mat,
        #[serde(with = "crate::matrix::rows")]
        rb: Mat,
        #[serde(with = "crate::matrix::rows")]
        s12b: Mat,
        #[serde(with = "crate::matrix::rows")]
        y: Mat,
    },
    /// Classical delay-independent Razumikhin/Halanay condition
    /// `[lam(1-al) Q, 0, Q A_j'; 0, lam al Q, Y'B_j'; A_j Q, B_j Y, Q] >= 0`, `K = Y inv(Q)`.
    Razumikhin {
        lambda: f64,
        alpha: f64,
        #[serde(with = "crate::matrix::rows")]
        q: Mat,
        #[serde(with = "crate::matrix::rows")]
        y: Mat,
    },
}

/// One family (DD or IOD) of nested one-step controllable ellipsoids.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FamilyRecord {
    /// Terminal law `u = K x` (m by n).
    #[serde(with = "crate::matrix::rows")]
    pub gain: Mat,
    /// `N+1` shape matrices `P_i` (n by n); index 0 is the terminal set.
    #[serde(with = "crate::matrix::rows_vec")]
    pub sets: Vec<Mat>,
    /// One `K_i` per set (`K_0 = gain`); `K_i x` steers `T_i` into the tightened `T_{i-1}`.
    #[serde(with = "crate::matrix::rows_vec")]
    pub gains: Vec<Mat>,
    /// `radii[k][j] = r_{k,j}`: when `T_k` is the target, vertex `j` must land in the
    /// ellipsoid of radius `1 - r_{k,j}`, i.e. `||L_k (Phi_j x + G_j u)|| <= 1 - r_{k,j}`.
    pub radii: Vec<Vec<f64>>,
    /// The delay bound this family is meant for (DD: `tau_max`; IOD: `mati - 1`).
    pub delay_bound: u32,
    /// The delay `h_d` (samples) actually charged by the construction of the sequence.
    pub certified_delay_margin: u32,
    /// Increment model used for the radii.
    pub increment_model: IncrementModel,
    /// Shape `D` of the per-step increment ellipsoid `{d : d' inv(D) d <= 1}` for the
    /// `global` increment model (original coordinates); `None` for `free`, whose
    /// `D = (A_j - I) W_k (A_j - I)'` is recomputed from the sets.
    #[serde(default, skip_serializing_if = "Option::is_none", with = "opt_rows")]
    pub increment_shape: Option<Mat>,
    /// Relative tightening the synthesis imposed on every LMI so that the unrounded
    /// certificates hold with a positive margin (e.g. `1e-4`).
    #[serde(default)]
    pub synthesis_margin: f64,
    pub terminal: TerminalRecord,
    /// `pred_radii[k][j] = rho_{k,j} = ||L_k' Phi_j D_p^(1/2)||_2 + ||L_k' D_p^(1/2)||_2`:
    /// the prediction-error tightening per unit of prediction age when `T_k` is the
    /// target (`docs/theory.md` §7, "Delay compensation: the prediction-error bound"). One
    /// list per set, one entry per vertex; empty when the design has no prediction bound.
    #[serde(default)]
    pub pred_radii: Vec<Vec<f64>>,
    /// The largest prediction age `a <= prediction.a_max` such that every step
    /// `T_k -> T_{k-1}` of the family, with its stored law `K_k`, lands in the target
    /// tightened by `a rho_{k-1,j}` (0: only exact states are certified).
    #[serde(default)]
    pub certified_predictive_margin: u32,
    /// Runs `[a, b]` of sets that are bit-identical copies of `T_{a-1}` (`P`, `K` and radii):
    /// the sequence stopped growing and repeats the last set (docs/design-format.md,
    /// "A family"). The sets stay stored in full so that indices keep their meaning; the
    /// certificate states one `F.seq.copies` claim for them instead of repeating every
    /// claim of `T_{a-1}`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub copies: Vec<[usize; 2]>,
    /// The LK window sequence (`[design] sequence = "lk"`, DD family only); absent in
    /// every other design (docs/design-format.md, "Window sequence").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub window: Option<crate::window_record::WindowSequenceRecord>,
}

impl FamilyRecord {
    /// The runs of bit-identical copies (`copies` as it must be stored): set `i >= 1` is
    /// a copy when its `P`, `K` and radii equal those of set `i - 1` bit for bit.
    pub fn detect_copies(&self) -> Vec<[usize; 2]> {
        let same = |i: usize| {
            self.sets[i] == self.sets[i - 1]
                && self.gains.get(i) == self.gains.get(i - 1)
                && self.radii.get(i) == self.radii.get(i - 1)
        };
        let mut out: Vec<[usize; 2]> = Vec::new();
        for i in 1..self.sets.len() {
            if !same(i) {
                continue;
            }
            match out.last_mut() {
                Some(r) if r[1] + 1 == i => r[1] = i,
                _ => out.push([i, i]),
            }
        }
        out
    }

    /// `Some(root)` when set `i` is a copy of the earlier set `root` (the set before its run).
    pub fn copy_root(&self, i: usize) -> Option<usize> {
        self.copies
            .iter()
            .find(|r| r[0] <= i && i <= r[1])
            .map(|r| r[0] - 1)
    }
    /// Number of stored sets (`N+1`).
    pub fn len(&self) -> usize {
        self.sets.len()
    }
    pub fn is_empty(&self) -> bool {
        self.sets.is_empty()
    }
}

/// `T_sup`: the smallest stored set containing every zero-input image `Phi_j T_0^F`
/// (condition (22)).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TSup {
    pub family: FamilyId,
    pub index: usize,
}

/// Status of a claim.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ClaimStatus {
    /// Re-checked without the solver and proved with a floating-point error bound
    /// (docs/theory.md §5, "Rigorous certificates"), or an exact (integer, bit-identity)
    /// statement.
    Certified,
    /// Holds only within the tolerance of the check: the margin does not exceed the
    /// rounding-error bound (e.g. a non-strict LMI at margin -1e-16). Not a guarantee.
    Marginal,
    /// Measured (sampling, simulation), not proved.
    Empirical,
    /// Holds trivially because nothing is claimed (e.g. delay radii with `h_d = 0`).
    /// Not counted among the substantive claims.
    Vacuous,
    /// Checked and found false.
    Violated,
}

impl ClaimStatus {
    pub fn as_str(self) -> &'static str {
        match self {
            ClaimStatus::Certified => "certified",
            ClaimStatus::Marginal => "marginal",
            ClaimStatus::Empirical => "empirical",
            ClaimStatus::Vacuous => "vacuous",
            ClaimStatus::Violated => "violated",
        }
    }
}

/// Claim counts by status. The substantive (headline) count is every claim but the
/// vacuous ones; copies of earlier sets carry no claims of their own (one
/// `F.seq.copies` claim per family covers them, docs/design-format.md).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ClaimCounts {
    pub certified: usize,
    pub marginal: usize,
    pub empirical: usize,
    pub vacuous: usize,
    pub violated: usize,
}

impl ClaimCounts {
    pub fn of<'a>(statuses: impl IntoIterator<Item = &'a ClaimStatus>) -> Self {
        let mut c = Self::default();
        for s in statuses {
            match s {
                ClaimStatus::Certified => c.certified += 1,
                ClaimStatus::Marginal => c.marginal += 1,
                ClaimStatus::Empirical => c.empirical += 1,
                ClaimStatus::Vacuous => c.vacuous += 1,
                ClaimStatus::Violated => c.violated += 1,
            }
        }
        c
    }

    /// Claims that state something (all but the vacuous ones).
    pub fn substantive(&self) -> usize {
        self.certified + self.marginal + self.empirical + self.violated
    }
}

impl std::fmt::Display for ClaimCounts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} substantive claims: {} certified, {} marginal, {} empirical, {} violated (+{} vacuous, not counted)",
            self.substantive(),
            self.certified,
            self.marginal,
            self.empirical,
            self.violated,
            self.vacuous
        )
    }
}

/// One property of the design and how it is backed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Claim {
    /// Stable identifier, e.g. `"dd.lmi.step.3"`, `"cond21"`, `"iod.nesting"`.
    pub name: String,
    pub status: ClaimStatus,
    /// Numeric margin: smallest eigenvalue, containment slack, ... (> 0 means holds).
    pub margin: f64,
    /// What was checked and how.
    pub detail: String,
}

/// The prediction-error bound of the delay-compensated mode (`docs/theory.md` §7, "Delay
/// compensation: the prediction-error bound"). Matrices in original coordinates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PredictionRecord {
    /// How the nominal model is built: `"vertex_mean"` (`A_nom = mean_j Phi_j`,
    /// `B_nom = mean_j G_j`).
    pub nominal: String,
    /// `A_nom` (n by n).
    #[serde(with = "crate::matrix::rows")]
    pub a_nom: Mat,
    /// `B_nom` (n by m).
    #[serde(with = "crate::matrix::rows")]
    pub b_nom: Mat,
    /// `D`: `E(D) = {w : w' D^-1 w <= 1}` contains every
    /// `S_j = (Phi_j - A_nom) X_op + (G_j - B_nom) U`.
    #[serde(with = "crate::matrix::rows")]
    pub d_shape: Mat,
    /// `gamma = max_{p < a_max} ||D^(-1/2) A_nom^p D^(1/2)||_2` (`>= 1`).
    pub gamma: f64,
    /// The largest prediction age the bound covers: `mati + tau_c_max`.
    pub a_max: u32,
    /// `D_p = gamma^2 D`: the error after `a <= a_max` steps lies in `a E(D_p)`.
    #[serde(with = "crate::matrix::rows")]
    pub d_p: Mat,
}

/// The performance gain of the predictive controller in `T_0` (`[design.performance]`;
/// docs/theory.md §8, "Delay compensation", paragraph "The performance gain in T_0"): the
/// LQ gain of the vertex-mean model `(A_nom, B_nom)` with the weights `T_c diag(qc)`,
/// `T_c diag(rc)`. Not a certified object: every command that uses it is certified online
/// by the one-step condition. `verify` recomputes it from the model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PerformanceRecord {
    /// The weights, as in the model file (continuous-time rates).
    pub qc: Vec<f64>,
    pub rc: Vec<f64>,
    /// `K_p` (m by n), the law `u = K_p x` (the negated LQ gain).
    #[serde(with = "crate::matrix::rows")]
    pub gain: Mat,
    /// Relative residual of the Riccati solution it came from.
    pub riccati_residual: f64,
}

/// Per-SDP solve record.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolveRecord {
    pub step: String,
    pub status: String,
    pub iterations: u32,
    pub seconds: f64,
}

impl SolveRecord {
    /// The record of a step that ended before any solve.
    pub fn not_solved(step: impl Into<String>) -> Self {
        Self {
            step: step.into(),
            status: "not solved".into(),
            iterations: 0,
            seconds: 0.0,
        }
    }
}

/// The whole design artifact.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DesignArtifact {
    pub schema: String,
    pub model: ModelRecord,
    pub tau_max: u32,
    pub dd: FamilyRecord,
    pub iod: FamilyRecord,
    pub t_sup: TSup,
    /// The prediction-error bound, when the design computed one (absent in older
    /// artifacts, or when its SDP failed: the summary notes say why).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prediction: Option<PredictionRecord>,
    /// The performance gain in `T_0`, when the model asks for one (`[design.performance]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub performance: Option<PerformanceRecord>,
    pub claims: Vec<Claim>,
    #[serde(default)]
    pub solves: Vec<SolveRecord>,
    /// Tool version that wrote the file.
    #[serde(default)]
    pub generator: String,
}

/// Errors reading an artifact.
#[derive(Debug, thiserror::Error)]
pub enum ArtifactError {
    #[error("{path}: cannot read: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: not a valid design artifact: {msg}")]
    Parse { path: String, msg: String },
    #[error("{path}: schema is {found:?}, expected {SCHEMA:?}")]
    Schema { path: String, found: String },
    #[error("{path}: inconsistent design: {msg}")]
    Inconsistent { path: String, msg: String },
}

impl DesignArtifact {
    /// Whether the design certified what a command of family `id` relies on
    /// (docs/online.md, "The selection rule and certification"): the `global` increment model, every stored
    /// claim of the family that is not sampled (`F.*` but `F.sampled.*`,
    /// `F.terminal.sampled`) `certified` or `vacuous`, and likewise `cond21`,
    /// `cond22.tsup`. Empirical-by-construction claims (sampling) do not certify and do
    /// not refute; a `marginal`, `empirical` or `violated` deterministic claim refutes.
    pub fn family_claims_certified(&self, id: FamilyId) -> bool {
        let pre = format!("{}.", id.as_str());
        let sampled = |n: &str| n.contains(".sampled");
        self.family(id).increment_model == IncrementModel::Global
            && self
                .claims
                .iter()
                .filter(|c| {
                    (c.name.starts_with(&pre) && !sampled(&c.name))
                        || c.name == "cond21"
                        || c.name == "cond22.tsup"
                })
                .all(|c| matches!(c.status, ClaimStatus::Certified | ClaimStatus::Vacuous))
    }

    pub fn family(&self, id: FamilyId) -> &FamilyRecord {
        match id {
            FamilyId::Dd => &self.dd,
            FamilyId::Iod => &self.iod,
        }
    }

    /// Read and structurally check an artifact (dimensions, finiteness, schema). This
    /// does not re-certify it: that is `verify`.
    pub fn load(path: &Path) -> Result<Self, ArtifactError> {
        let p = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ArtifactError::Io {
            path: p.clone(),
            source,
        })?;
        Self::from_json(&text).map_err(|e| match e {
            ArtifactError::Parse { msg, .. } => ArtifactError::Parse {
                path: p.clone(),
                msg,
            },
            ArtifactError::Schema { found, .. } => ArtifactError::Schema {
                path: p.clone(),
                found,
            },
            ArtifactError::Inconsistent { msg, .. } => ArtifactError::Inconsistent {
                path: p.clone(),
                msg,
            },
            other => other,
        })
    }

    /// Parse from JSON text and check structure.
    pub fn from_json(text: &str) -> Result<Self, ArtifactError> {
        let path = "<json>".to_string();
        let v: serde_json::Value =
            serde_json::from_str(text).map_err(|e| ArtifactError::Parse {
                path: path.clone(),
                msg: e.to_string(),
            })?;
        if let Some(s) = v.get("schema").and_then(|s| s.as_str()) {
            if s != SCHEMA {
                return Err(ArtifactError::Schema {
                    path,
                    found: s.to_string(),
                });
            }
        }
        let a: DesignArtifact = serde_json::from_value(v).map_err(|e| ArtifactError::Parse {
            path: path.clone(),
            msg: e.to_string(),
        })?;
        a.check_structure()
            .map_err(|msg| ArtifactError::Inconsistent { path, msg })?;
        Ok(a)
    }

    /// Write as pretty JSON with its content hash (`crate::load::to_json_with_hash`),
    /// atomically ([`crate::fsio::write_atomic`]).
    pub fn save(&self, path: &Path) -> std::io::Result<()> {
        let text = crate::load::to_json_with_hash(self).map_err(std::io::Error::other)?;
        crate::fsio::write_atomic(path, text.as_bytes())
    }

    /// Dimension and finiteness checks of every matrix.
    pub fn check_structure(&self) -> Result<(), String> {
        if self.schema != SCHEMA {
            return Err(format!("schema {:?}, expected {SCHEMA:?}", self.schema));
        }
        let m = &self.model;
        if m.vertices.is_empty() {
            return Err("model has no vertices".into());
        }
        let n = m.vertices[0].phi.nrows();
        let mu = m.vertices[0].g.ncols();
        for (j, v) in m.vertices.iter().enumerate() {
            check_mat(&v.phi, n, n, &format!("model.vertices[{j}].phi"))?;
            check_mat(&v.g, n, mu, &format!("model.vertices[{j}].g"))?;
        }
        if m.x_max.len() != n {
            return Err(format!(
                "model.x_max has {} entries, expected {n}",
                m.x_max.len()
            ));
        }
        for (id, f) in [(FamilyId::Dd, &self.dd), (FamilyId::Iod, &self.iod)] {
            let name = id.as_str();
            if f.sets.is_empty() {
                return Err(format!("{name}.sets is empty"));
            }
            check_mat(&f.gain, mu, n, &format!("{name}.gain"))?;
            if f.gains.len() != f.sets.len() || f.radii.len() != f.sets.len() {
                return Err(format!(
                    "{name}: {} sets but {} gains and {} radii lists",
                    f.sets.len(),
                    f.gains.len(),
                    f.radii.len()
                ));
            }
            for (i, p) in f.sets.iter().enumerate() {
                check_mat(p, n, n, &format!("{name}.sets[{i}]"))?;
                check_mat(&f.gains[i], mu, n, &format!("{name}.gains[{i}]"))?;
                if f.radii[i].len() != m.vertices.len() {
                    return Err(format!(
                        "{name}.radii[{i}] has {} entries, expected one per vertex ({})",
                        f.radii[i].len(),
                        m.vertices.len()
                    ));
                }
                if let Some(r) = f.radii[i]
                    .iter()
                    .find(|r| !r.is_finite() || **r < 0.0 || **r >= 1.0)
                {
                    return Err(format!("{name}.radii[{i}] holds {r}, outside [0, 1)"));
                }
            }
            check_pred_radii(name, f, m.vertices.len())?;
            if let Some(w) = &f.window {
                w.check(name, n, mu, &f.gain)?;
            }
        }
        if let Some(pr) = &self.prediction {
            check_mat(&pr.a_nom, n, n, "prediction.a_nom")?;
            check_mat(&pr.b_nom, n, mu, "prediction.b_nom")?;
            check_mat(&pr.d_shape, n, n, "prediction.d_shape")?;
            check_mat(&pr.d_p, n, n, "prediction.d_p")?;
            if !pr.gamma.is_finite() {
                return Err("prediction.gamma is not finite".into());
            }
        }
        let tf = self.family(self.t_sup.family);
        if self.t_sup.index >= tf.sets.len() {
            return Err(format!(
                "t_sup.index {} out of range for {} ({} sets)",
                self.t_sup.index,
                self.t_sup.family.as_str(),
                tf.sets.len()
            ));
        }
        Ok(())
    }
}

/// `pred_radii` is empty or holds one list of `l` finite non-negative entries per set.
fn check_pred_radii(name: &str, f: &FamilyRecord, l: usize) -> Result<(), String> {
    if f.pred_radii.is_empty() {
        return Ok(());
    }
    if f.pred_radii.len() != f.sets.len() {
        return Err(format!(
            "{name}: {} sets but {} pred_radii lists",
            f.sets.len(),
            f.pred_radii.len()
        ));
    }
    for (i, r) in f.pred_radii.iter().enumerate() {
        if r.len() != l {
            return Err(format!(
                "{name}.pred_radii[{i}] has {} entries, expected one per vertex ({l})",
                r.len()
            ));
        }
        if let Some(v) = r.iter().find(|v| !v.is_finite() || **v < 0.0) {
            return Err(format!(
                "{name}.pred_radii[{i}] holds {v}, not finite and >= 0"
            ));
        }
    }
    Ok(())
}

pub(crate) fn check_mat(m: &Mat, r: usize, c: usize, what: &str) -> Result<(), String> {
    if m.nrows() != r || m.ncols() != c {
        return Err(format!(
            "{what} is {}x{}, expected {r}x{c}",
            m.nrows(),
            m.ncols()
        ));
    }
    if m.iter().any(|v| !v.is_finite()) {
        return Err(format!("{what} holds a non-finite number"));
    }
    Ok(())
}

/// `serde(with)` adapter for `Option<Mat>`.
mod opt_rows {
    use crate::matrix::{from_rows, to_rows, Mat};
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(m: &Option<Mat>, s: S) -> Result<S::Ok, S::Error> {
        m.as_ref().map(to_rows).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Mat>, D::Error> {
        let rows = Option::<Vec<Vec<f64>>>::deserialize(d)?;
        rows.map(|r| from_rows(&r).map_err(serde::de::Error::custom))
            .transpose()
    }
}
