//! Loading a design artifact into the fixed-capacity storage of `netmpc-core`. The Clarabel
//! reference formulation of the online SOCP, the instance sampler and the timing harness are
//! in `netmpc-design` (`netmpc_design::to_core::{socp_reference, sampling, timing}`).
//!
//! [`load_core`] returns a `Box<CoreDesign>`: the storage is tens of KB
//! ([`netmpc_core::design::DefaultDesign`]`<f64>` about 190 KB, `RobotDesign<f64>` about 70
//! KB), so it is kept off the caller's stack after construction.
use crate::artifact::{DesignArtifact, FamilyId, FamilyRecord};
use crate::model::InputSet;
use netmpc_core::design::Float;
use netmpc_core::design::{
    CoreDesign, DefaultDesign, DesignError, Dim, Family, InputBound, RobotDesign, SetRef,
};

/// Why an artifact does not fit the core storage.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CoreLoadError {
    #[error("design does not fit the core storage: {dim} = {value} exceeds the capacity {limit}")]
    Capacity {
        dim: &'static str,
        value: usize,
        limit: usize,
    },
    #[error(
        "{family}.sets[{index}] is not positive definite (Cholesky fails at leading minor {order})"
    )]
    NotPositiveDefinite {
        family: &'static str,
        index: usize,
        order: usize,
    },
    #[error("{what}: value {value:e} overflows the core scalar type (max {max:e})")]
    Overflow { what: String, value: f64, max: f64 },
    #[error("design rejected by the core storage: {0}")]
    Invalid(String),
}

fn map_err(e: DesignError) -> CoreLoadError {
    match e {
        DesignError::Capacity { dim, value, limit } => CoreLoadError::Capacity {
            dim: dim.as_str(),
            value,
            limit,
        },
        DesignError::NotPositiveDefinite {
            family,
            index,
            order,
        } => CoreLoadError::NotPositiveDefinite {
            family: family.as_str(),
            index,
            order,
        },
        other => CoreLoadError::Invalid(other.to_string()),
    }
}

fn family_of(id: FamilyId) -> Family {
    match id {
        FamilyId::Dd => Family::Dd,
        FamilyId::Iod => Family::Iod,
    }
}

/// Convert to the core scalar, rejecting overflow (e.g. `|v| > f32::MAX`).
fn cv<T: Float>(v: f64, what: &dyn Fn() -> String) -> Result<T, CoreLoadError> {
    match T::from(v) {
        Some(t) if t.is_finite() => Ok(t),
        _ => Err(CoreLoadError::Overflow {
            what: what(),
            value: v,
            max: T::max_value().to_f64().unwrap_or(f64::MAX),
        }),
    }
}

fn cvec<T: Float>(
    vals: impl Iterator<Item = f64>,
    what: &dyn Fn() -> String,
) -> Result<Vec<T>, CoreLoadError> {
    vals.map(|v| cv(v, what)).collect()
}

/// Row-major entries of a matrix.
fn row_major(m: &crate::matrix::Mat) -> impl Iterator<Item = f64> + '_ {
    (0..m.nrows()).flat_map(move |i| (0..m.ncols()).map(move |j| m[(i, j)]))
}

/// Load `a` into core storage of capacity `NX, NU, NV, NS` and scalar `T` (f32 or f64).
/// `P_i` are factored at load (`P_i = L_i L_i'`). Errors name the dimension and limit on a
/// capacity overflow, the set on a non-PD `P_i`, the entry on an f32 overflow.
pub fn load_core<T: Float, const NX: usize, const NU: usize, const NV: usize, const NS: usize>(
    a: &DesignArtifact,
) -> Result<Box<CoreDesign<T, NX, NU, NV, NS>>, CoreLoadError> {
    let mdl = &a.model;
    let l = mdl.vertices.len();
    let n = mdl.vertices.first().map(|v| v.phi.nrows()).unwrap_or(0);
    let m = mdl.vertices.first().map(|v| v.g.ncols()).unwrap_or(0);
    for (dim, value, limit) in [
        (Dim::States, n, NX),
        (Dim::Inputs, m, NU),
        (Dim::Vertices, l, NV),
        (Dim::Sets, a.dd.len(), NS),
        (Dim::Sets, a.iod.len(), NS),
    ] {
        if value > limit {
            return Err(CoreLoadError::Capacity {
                dim: dim.as_str(),
                value,
                limit,
            });
        }
    }
    let input = match &mdl.input {
        InputSet::Box { u_max } => {
            if u_max.len() != m {
                return Err(CoreLoadError::Invalid(format!(
                    "input box has {} bounds for {m} inputs",
                    u_max.len()
                )));
            }
            let mut ub = [T::zero(); NU];
            for (k, v) in u_max.iter().enumerate() {
                ub[k] = cv(*v, &|| format!("model.input.u_max[{k}]"))?;
            }
            InputBound::Box { u_max: ub }
        }
        InputSet::Ball { u_radius } => InputBound::Ball {
            radius: cv(*u_radius, &|| "model.input.u_radius".into())?,
        },
    };
    let mut d = Box::new(CoreDesign::<T, NX, NU, NV, NS>::new(n, m, l, input).map_err(map_err)?);
    for (j, v) in mdl.vertices.iter().enumerate() {
        let phi = cvec(row_major(&v.phi), &|| format!("model.vertices[{j}].phi"))?;
        let g = cvec(row_major(&v.g), &|| format!("model.vertices[{j}].g"))?;
        d.set_vertex(j, &phi, &g).map_err(map_err)?;
    }
    for (id, fr) in [(FamilyId::Dd, &a.dd), (FamilyId::Iod, &a.iod)] {
        load_family(&mut d, family_of(id), id.as_str(), fr)?;
        d.family_mut(family_of(id)).claims_certified = a.family_claims_certified(id);
    }
    if let Some(pf) = &a.performance {
        if pf.gain.shape() != (m, n) {
            return Err(CoreLoadError::Invalid(format!(
                "performance.gain is {}x{}, expected {m}x{n}",
                pf.gain.nrows(),
                pf.gain.ncols()
            )));
        }
        let k = cvec(row_major(&pf.gain), &|| "performance.gain".into())?;
        d.set_performance_gain(&k).map_err(map_err)?;
    }
    d.tau_max = a.tau_max;
    d.mati = mdl.network.mati;
    d.tau_c_max = mdl.network.tau_c_max;
    d.t_sup = SetRef {
        family: family_of(a.t_sup.family),
        index: a.t_sup.index,
    };
    if !d.has_set(d.t_sup) {
        return Err(CoreLoadError::Invalid(format!(
            "t_sup {}[{}] is not a stored set",
            a.t_sup.family.as_str(),
            a.t_sup.index
        )));
    }
    Ok(d)
}

fn load_family<T: Float, const NX: usize, const NU: usize, const NV: usize, const NS: usize>(
    d: &mut CoreDesign<T, NX, NU, NV, NS>,
    fam: Family,
    name: &str,
    fr: &FamilyRecord,
) -> Result<(), CoreLoadError> {
    for i in 0..fr.len() {
        let p = cvec(row_major(&fr.sets[i]), &|| format!("{name}.sets[{i}]"))?;
        let k = cvec(row_major(&fr.gains[i]), &|| format!("{name}.gains[{i}]"))?;
        let r = cvec(fr.radii[i].iter().copied(), &|| {
            format!("{name}.radii[{i}]")
        })?;
        d.push_set(fam, &p, &k, &r).map_err(map_err)?;
    }
    // The prediction bound (`docs/theory.md` §8, "Delay compensation"): absent in older
    // artifacts, then the core defaults (no bound, margin 0) stay.
    for (i, rho) in fr.pred_radii.iter().enumerate() {
        let r = cvec(rho.iter().copied(), &|| format!("{name}.pred_radii[{i}]"))?;
        d.set_pred_radii(fam, i, &r).map_err(map_err)?;
    }
    let f = d.family_mut(fam);
    f.delay_bound = fr.delay_bound;
    f.certified_delay_margin = fr.certified_delay_margin;
    if !fr.pred_radii.is_empty() {
        f.certified_predictive_margin = fr.certified_predictive_margin;
    }
    Ok(())
}

/// The default-capacity designs ([`DefaultDesign`]: n <= 8, m <= 4, l <= 16, N+1 <= 64) in
/// f64 and f32.
#[allow(clippy::type_complexity)]
pub fn load_default(
    a: &DesignArtifact,
) -> Result<(Box<DefaultDesign<f64>>, Box<DefaultDesign<f32>>), CoreLoadError> {
    Ok((load_core(a)?, load_core(a)?))
}

/// The robot-capacity designs ([`RobotDesign`]: n <= 5, m <= 2, l <= 16, N+1 <= 51) in f64
/// and f32.
#[allow(clippy::type_complexity)]
pub fn load_robot(
    a: &DesignArtifact,
) -> Result<(Box<RobotDesign<f64>>, Box<RobotDesign<f32>>), CoreLoadError> {
    Ok((load_core(a)?, load_core(a)?))
}
