//! `netmpc export`: a design artifact as Rust constants for the `no_std` core
//! (docs/deploy.md, "Exporting a design").
//!
//! The generated module holds the vertices, the sets, gains and radii of both families and
//! the network constants as `static` arrays in the chosen scalar (`f32` or `f64`), sized to
//! the design exactly (`NX = n`, `NU = m`, `NV = l`, `NS` the longer family), and a
//! `design()` that builds the core's [`netmpc_core::design::CoreDesign`] from them with the
//! same calls, in the same order, as [`crate::to_core::load_core`] (so the core factors
//! `P_i` identically). Values are written with Rust's shortest round-trip formatting of the
//! converted scalar, so the constants are bit-identical to what `load_core` stores.
use crate::artifact::{DesignArtifact, FamilyId, FamilyRecord};
use crate::matrix::Mat;
use crate::model::InputSet;
use std::fmt::Write as _;

/// The exported scalar.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExportPrecision {
    F32,
    F64,
}

impl ExportPrecision {
    pub fn name(self) -> &'static str {
        match self {
            Self::F32 => "f32",
            Self::F64 => "f64",
        }
    }

    /// `v` in this scalar, in shortest round-trip form; `None` if it overflows.
    fn literal(self, v: f64) -> Option<String> {
        match self {
            Self::F32 => {
                let x = v as f32;
                x.is_finite().then(|| fmt_float(format!("{x:?}")))
            }
            Self::F64 => v.is_finite().then(|| fmt_float(format!("{v:?}"))),
        }
    }
}

/// `1e-5` and `3` are not float literals in every position; `{:?}` gives `1e-5`, `3.0`.
fn fmt_float(s: String) -> String {
    if s.contains('.') || s.contains('e') || s.contains("inf") || s.contains("NaN") {
        s
    } else {
        s + ".0"
    }
}

/// Why a design cannot be exported.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ExportError {
    #[error("{what}: value {value:e} overflows {precision}")]
    Overflow {
        what: String,
        value: f64,
        precision: &'static str,
    },
    #[error("design has no vertices or an empty state or input dimension")]
    Empty,
}

struct Gen {
    p: ExportPrecision,
    out: String,
}

impl Gen {
    fn lit(&self, v: f64, what: &dyn Fn() -> String) -> Result<String, ExportError> {
        self.p.literal(v).ok_or_else(|| ExportError::Overflow {
            what: what(),
            value: v,
            precision: self.p.name(),
        })
    }

    fn row(&self, vals: &[f64], what: &dyn Fn() -> String) -> Result<String, ExportError> {
        let items: Result<Vec<_>, _> = vals.iter().map(|v| self.lit(*v, what)).collect();
        Ok(format!("[{}]", items?.join(", ")))
    }

    /// `pub static NAME: [[Scalar; W]; rows.len()] = [...];`
    fn table(
        &mut self,
        name: &str,
        width: &str,
        rows: &[Vec<f64>],
        what: &dyn Fn(usize) -> String,
    ) -> Result<(), ExportError> {
        let _ = writeln!(
            self.out,
            "pub static {name}: [[Scalar; {width}]; {}] = [",
            rows.len()
        );
        for (i, r) in rows.iter().enumerate() {
            let line = self.row(r, &|| what(i))?;
            let _ = writeln!(self.out, "    {line},");
        }
        let _ = writeln!(self.out, "];");
        Ok(())
    }
}

fn row_major(m: &Mat) -> Vec<f64> {
    (0..m.nrows())
        .flat_map(|i| (0..m.ncols()).map(move |j| m[(i, j)]))
        .collect()
}

fn family(
    g: &mut Gen,
    id: FamilyId,
    fr: &FamilyRecord,
    claims_certified: bool,
) -> Result<(), ExportError> {
    let up = id.as_str().to_uppercase();
    let name = id.as_str();
    let sets: Vec<_> = fr.sets.iter().map(row_major).collect();
    let gains: Vec<_> = fr.gains.iter().map(row_major).collect();
    g.table(&format!("{up}_SETS"), "NX * NX", &sets, &|i| {
        format!("{name}.sets[{i}]")
    })?;
    g.table(&format!("{up}_GAINS"), "NU * NX", &gains, &|i| {
        format!("{name}.gains[{i}]")
    })?;
    g.table(&format!("{up}_RADII"), "NV", &fr.radii, &|i| {
        format!("{name}.radii[{i}]")
    })?;
    g.table(&format!("{up}_PRED_RADII"), "NV", &fr.pred_radii, &|i| {
        format!("{name}.pred_radii[{i}]")
    })?;
    let _ = writeln!(
        g.out,
        "pub const {up}_DELAY_BOUND: u32 = {};\npub const {up}_CERTIFIED_DELAY_MARGIN: u32 = {};\npub const {up}_CERTIFIED_PREDICTIVE_MARGIN: u32 = {};\n/// The design certified every claim a command of this family relies on\n/// (`DesignArtifact::family_claims_certified`).\npub const {up}_CLAIMS_CERTIFIED: bool = {};\n",
        fr.delay_bound,
        fr.certified_delay_margin,
        fr.certified_predictive_margin,
        claims_certified
    );
    Ok(())
}

/// The Rust module for `a` in scalar `p`; `source` and `hash` (its content hash) name the
/// artifact in the header.
pub fn rust_module(
    a: &DesignArtifact,
    p: ExportPrecision,
    source: &str,
    hash: &str,
) -> Result<String, ExportError> {
    let mdl = &a.model;
    let n = mdl.vertices.first().map_or(0, |v| v.phi.nrows());
    let m = mdl.vertices.first().map_or(0, |v| v.g.ncols());
    let l = mdl.vertices.len();
    if n == 0 || m == 0 || l == 0 {
        return Err(ExportError::Empty);
    }
    let ns = a.dd.len().max(a.iod.len()).max(1);
    let mut g = Gen {
        p,
        out: String::new(),
    };
    let _ = write!(
        g.out,
        "//! NCS-MPC design exported by `netmpc export` from `{source}` (content hash {hash}).
//! Generated; do not edit. Build the core design with [`design`] (docs/deploy.md).
#![allow(clippy::all, clippy::pedantic, clippy::excessive_precision, dead_code)]
use netmpc_core::design::{{CoreDesign, DesignError, Family, InputBound, SetRef}};

/// The core scalar.
pub type Scalar = {scalar};
/// States `n`, inputs `m`, vertices `l`, sets per family (capacity).
pub const NX: usize = {n};
pub const NU: usize = {m};
pub const NV: usize = {l};
pub const NS: usize = {ns};
/// The core design at exactly this capacity.
pub type Design = CoreDesign<Scalar, NX, NU, NV, NS>;
/// Content hash of the exported artifact (the C API checks it, docs/deploy.md).
pub const CONTENT_HASH: &str = \"{hash}\";

pub const TAU_MAX: u32 = {tau_max};
pub const MATI: u32 = {mati};
pub const TAU_C_MAX: u32 = {tau_c_max};
pub const T_SUP: SetRef = SetRef {{ family: Family::{tsf}, index: {tsi} }};

",
        scalar = p.name(),
        tau_max = a.tau_max,
        mati = mdl.network.mati,
        tau_c_max = mdl.network.tau_c_max,
        tsf = match a.t_sup.family {
            FamilyId::Dd => "Dd",
            FamilyId::Iod => "Iod",
        },
        tsi = a.t_sup.index,
    );
    let input = match &mdl.input {
        InputSet::Box { u_max } => {
            let r = g.row(u_max, &|| "model.input.u_max".into())?;
            format!("InputBound::Box {{ u_max: {r} }}")
        }
        InputSet::Ball { u_radius } => {
            let r = g.lit(*u_radius, &|| "model.input.u_radius".into())?;
            format!("InputBound::Ball {{ radius: {r} }}")
        }
    };
    let _ = writeln!(
        g.out,
        "pub const INPUT: InputBound<Scalar, NU> = {input};\n"
    );
    let phi: Vec<_> = mdl.vertices.iter().map(|v| row_major(&v.phi)).collect();
    let gg: Vec<_> = mdl.vertices.iter().map(|v| row_major(&v.g)).collect();
    g.table("PHI", "NX * NX", &phi, &|j| {
        format!("model.vertices[{j}].phi")
    })?;
    g.table("G", "NX * NU", &gg, &|j| format!("model.vertices[{j}].g"))?;
    let _ = writeln!(g.out);
    family(
        &mut g,
        FamilyId::Dd,
        &a.dd,
        a.family_claims_certified(FamilyId::Dd),
    )?;
    family(
        &mut g,
        FamilyId::Iod,
        &a.iod,
        a.family_claims_certified(FamilyId::Iod),
    )?;
    // The performance gain in T_0 (`[design.performance]`), when the design has one.
    match &a.performance {
        Some(pf) => {
            let r = g.row(&row_major(&pf.gain), &|| "performance.gain".into())?;
            let _ = writeln!(
                g.out,
                "/// Performance gain `K_p` in `T_0` (row-major m x n).\npub const PERFORMANCE_GAIN: Option<[Scalar; NU * NX]> = Some({r});\n"
            );
        }
        None => g.out.push_str(
            "/// No performance gain: `K_0` in `T_0`.\npub const PERFORMANCE_GAIN: Option<[Scalar; NU * NX]> = None;\n\n",
        ),
    }
    g.out.push_str(BUILD);
    Ok(g.out)
}

/// The builder of the generated module: the calls of `load_core`, in its order.
const BUILD: &str = r#"#[allow(clippy::too_many_arguments)]
fn load_family(
    d: &mut Design,
    fam: Family,
    sets: &[[Scalar; NX * NX]],
    gains: &[[Scalar; NU * NX]],
    radii: &[[Scalar; NV]],
    pred_radii: &[[Scalar; NV]],
    delay_bound: u32,
    certified_delay_margin: u32,
    certified_predictive_margin: u32,
    claims_certified: bool,
) -> Result<(), DesignError> {
    for i in 0..sets.len() {
        d.push_set(fam, &sets[i], &gains[i], &radii[i])?;
    }
    for (i, r) in pred_radii.iter().enumerate() {
        d.set_pred_radii(fam, i, r)?;
    }
    let f = d.family_mut(fam);
    f.delay_bound = delay_bound;
    f.certified_delay_margin = certified_delay_margin;
    if !pred_radii.is_empty() {
        f.certified_predictive_margin = certified_predictive_margin;
    }
    f.claims_certified = claims_certified;
    Ok(())
}

/// The core design of the exported constants (`P_i` are factored here, as at load).
pub fn design() -> Result<Design, DesignError> {
    let mut d = Design::new(NX, NU, NV, INPUT)?;
    fill(&mut d)?;
    Ok(d)
}

/// [`design`] built into `slot` (static storage, say), so that the stack need not hold
/// a copy of the design (release builds construct it in place; docs/deploy.md,
/// "Firmware under qemu").
pub fn design_into(
    slot: &mut core::mem::MaybeUninit<Design>,
) -> Result<&mut Design, DesignError> {
    let d = slot.write(Design::new(NX, NU, NV, INPUT)?);
    fill(d)?;
    Ok(d)
}

/// Everything after `Design::new`, in the order of `load_core`.
fn fill(d: &mut Design) -> Result<(), DesignError> {
    for j in 0..NV {
        d.set_vertex(j, &PHI[j], &G[j])?;
    }
    load_family(
        d,
        Family::Dd,
        &DD_SETS,
        &DD_GAINS,
        &DD_RADII,
        &DD_PRED_RADII,
        DD_DELAY_BOUND,
        DD_CERTIFIED_DELAY_MARGIN,
        DD_CERTIFIED_PREDICTIVE_MARGIN,
        DD_CLAIMS_CERTIFIED,
    )?;
    load_family(
        d,
        Family::Iod,
        &IOD_SETS,
        &IOD_GAINS,
        &IOD_RADII,
        &IOD_PRED_RADII,
        IOD_DELAY_BOUND,
        IOD_CERTIFIED_DELAY_MARGIN,
        IOD_CERTIFIED_PREDICTIVE_MARGIN,
        IOD_CLAIMS_CERTIFIED,
    )?;
    if let Some(k) = &PERFORMANCE_GAIN {
        d.set_performance_gain(k)?;
    }
    d.tau_max = TAU_MAX;
    d.mati = MATI;
    d.tau_c_max = TAU_C_MAX;
    d.t_sup = T_SUP;
    Ok(())
}
"#;
