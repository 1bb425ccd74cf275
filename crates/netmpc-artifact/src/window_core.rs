//! Loading the LK window sequence of a design (`dd.window`, docs/design-format.md, "Window
//! sequence") into the fixed-capacity [`WindowDesign`] of `netmpc-core`, for the countdown
//! controller (docs/online.md, "Window countdown controller").
//!
//! The certified margin `h_w` comes from the design's `dd.window.margin` claim (its margin
//! field, in samples) and counts only when that claim is `certified`; the countdown's
//! commands are certified only when every `dd.window.*` claim is certified or vacuous.
use crate::artifact::{ClaimStatus, DesignArtifact};
use crate::model::InputSet;
use crate::to_core::CoreLoadError;
use netmpc_core::design::{Float, InputBound};
use netmpc_core::window::WindowDesign;

/// Why a design cannot drive the countdown controller.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum WindowLoadError {
    #[error("the design has no LK window sequence (dd.window): design it with [design] sequence = \"lk\" (docs/model-format.md)")]
    NoWindow,
    #[error(transparent)]
    Core(#[from] CoreLoadError),
    #[error("dd.window does not fit the core storage: {0}")]
    Window(String),
}

/// `h_w` and whether every `dd.window.*` claim is certified (or vacuous).
pub fn window_certification(a: &DesignArtifact) -> (u32, bool) {
    let pre = "dd.window.";
    let margin = a
        .claims
        .iter()
        .find(|c| c.name == "dd.window.margin" && c.status == ClaimStatus::Certified)
        .map_or(0, |c| c.margin.max(0.0) as u32);
    let mut claims = a
        .claims
        .iter()
        .filter(|c| c.name.starts_with(pre))
        .peekable();
    let any = claims.peek().is_some();
    let all = claims.all(|c| matches!(c.status, ClaimStatus::Certified | ClaimStatus::Vacuous));
    (margin, any && all)
}

/// Load `dd.window` into a [`WindowDesign`] of capacity `NX, NU, NZ, NW` and scalar `T`.
pub fn load_window<T: Float, const NX: usize, const NU: usize, const NZ: usize, const NW: usize>(
    a: &DesignArtifact,
) -> Result<Box<WindowDesign<T, NX, NU, NZ, NW>>, WindowLoadError> {
    let w = a.dd.window.as_ref().ok_or(WindowLoadError::NoWindow)?;
    let mdl = &a.model;
    let n = mdl.vertices.first().map_or(0, |v| v.phi.nrows());
    let m = mdl.vertices.first().map_or(0, |v| v.g.ncols());
    let conv = |v: f64, what: &dyn Fn() -> String| -> Result<T, WindowLoadError> {
        match T::from(v) {
            Some(t) if t.is_finite() => Ok(t),
            _ => Err(CoreLoadError::Overflow {
                what: what(),
                value: v,
                max: T::max_value().to_f64().unwrap_or(f64::MAX),
            }
            .into()),
        }
    };
    let input = match &mdl.input {
        InputSet::Box { u_max } if u_max.len() == m && m <= NU => {
            let mut ub = [T::zero(); NU];
            for (k, v) in u_max.iter().enumerate() {
                ub[k] = conv(*v, &|| format!("model.input.u_max[{k}]"))?;
            }
            InputBound::Box { u_max: ub }
        }
        InputSet::Box { u_max } => {
            return Err(WindowLoadError::Window(format!(
                "input box has {} bounds for {m} inputs (capacity {NU})",
                u_max.len()
            )))
        }
        InputSet::Ball { u_radius } => InputBound::Ball {
            radius: conv(*u_radius, &|| "model.input.u_radius".into())?,
        },
    };
    let err = |e: netmpc_core::window::WindowDesignError| WindowLoadError::Window(e.to_string());
    let mut d = Box::new(WindowDesign::new(n, m, w.h as usize, input).map_err(err)?);
    for (i, (s, k)) in w.sets.iter().zip(&w.gains).enumerate() {
        let mut ms = Vec::with_capacity(s.nrows() * s.ncols());
        for r in 0..s.nrows() {
            for c in 0..s.ncols() {
                ms.push(conv(s[(r, c)], &|| format!("dd.window.sets[{i}]"))?);
            }
        }
        let mut ks = Vec::with_capacity(k.nrows() * k.ncols());
        for r in 0..k.nrows() {
            for c in 0..k.ncols() {
                ks.push(conv(k[(r, c)], &|| format!("dd.window.gains[{i}]"))?);
            }
        }
        d.push(&ms, &ks).map_err(err)?;
    }
    let (margin, certified) = window_certification(a);
    d.margin = margin;
    d.claims_certified = certified;
    Ok(d)
}
