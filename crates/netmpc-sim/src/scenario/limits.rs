//! The plant's physical input limits, `[plant] u_max = [...]` or `[plant] u_radius = r`.
//!
//! The simulator counts `input_violations` against these limits, not against the input
//! set of the design under test, so that a wrong design shows up as a violation. Without
//! them the design's own `model.input` is used; that is sound only because every command
//! loads a design through `netmpc_artifact::load::load_verified`, whose certificates
//! (`F.terminal.input`, `F.seq.input.setI`, the recorded margins and the content hash)
//! fail for an edited input set. `summary.json` records which limits were used
//! (`input_limits.source`).
use super::{Cx, ScenarioError};
use netmpc_artifact::model::InputSet;
use serde::{Deserialize, Serialize};

/// The limits a run used and where they came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InputLimits {
    /// `"scenario"` (`[plant] u_max`/`u_radius`) or `"design"` (`model.input` of the
    /// verified design).
    pub source: String,
    #[serde(flatten)]
    pub set: InputSet,
}

impl InputLimits {
    /// The scenario's limits when given, else the design's.
    pub fn resolve(scenario: Option<&InputSet>, design: &InputSet) -> Self {
        match scenario {
            Some(s) => Self {
                source: "scenario".into(),
                set: s.clone(),
            },
            None => Self {
                source: "design".into(),
                set: design.clone(),
            },
        }
    }

    /// `Err` when the limits do not fit `m` inputs.
    pub fn check_dim(&self, m: usize) -> Result<(), String> {
        match &self.set {
            InputSet::Box { u_max } if u_max.len() != m => Err(format!(
                "plant.u_max has {} entries but the design has m = {m} inputs",
                u_max.len()
            )),
            _ => Ok(()),
        }
    }
}

impl Cx<'_> {
    /// Read `u_max`/`u_radius` from `[plant]` and return the table without them.
    pub(super) fn input_limits(
        &self,
        t: &toml::Table,
    ) -> Result<(toml::Table, Option<InputSet>), ScenarioError> {
        let mut rest = t.clone();
        let u_max = rest.remove("u_max");
        let u_radius = rest.remove("u_radius");
        let set = match (u_max, u_radius) {
            (Some(_), Some(_)) => {
                return Err(self.invalid(
                    "plant.u_radius",
                    "give either u_max (box) or u_radius (ball), not both".into(),
                ))
            }
            (Some(v), None) => {
                let u = self.vec_f64(&v, "plant.u_max")?;
                if u.is_empty() {
                    return Err(self.invalid("plant.u_max", "must not be empty".into()));
                }
                if let Some((i, x)) = u.iter().enumerate().find(|(_, x)| **x <= 0.0) {
                    return Err(
                        self.invalid(&format!("plant.u_max[{i}]"), format!("{x} must be > 0"))
                    );
                }
                Some(InputSet::Box { u_max: u })
            }
            (None, Some(v)) => Some(InputSet::Ball {
                u_radius: self.pos_f64(&v, "plant.u_radius")?,
            }),
            (None, None) => None,
        };
        Ok((rest, set))
    }
}

#[cfg(test)]
mod tests {
    use crate::scenario::parse_scenario;
    use netmpc_artifact::model::InputSet;
    use std::path::Path;

    const BASE: &str = "duration = 1.0\n[plant]\nkind = \"polytopic\"\nalpha = \"random_vertex\"\ninitial_state = [0.0, 0.0]\n";

    #[test]
    fn limits_are_parsed_and_checked() {
        let p = |extra: &str| parse_scenario(&format!("{BASE}{extra}"), "s.toml", Path::new("."));
        assert_eq!(p("").unwrap().input_limits, None);
        assert_eq!(
            p("u_max = [0.5]").unwrap().input_limits,
            Some(InputSet::Box { u_max: vec![0.5] })
        );
        assert_eq!(
            p("u_radius = 2").unwrap().input_limits,
            Some(InputSet::Ball { u_radius: 2.0 })
        );
        let e = p("u_max = [1.0, -1.0]").unwrap_err().to_string();
        assert!(e.contains("plant.u_max[1]") && e.contains("> 0"), "{e}");
        let e = p("u_radius = 0").unwrap_err().to_string();
        assert!(e.contains("plant.u_radius"), "{e}");
        let e = p("u_radius = 1\nu_max = [1.0]").unwrap_err().to_string();
        assert!(e.contains("not both"), "{e}");
        let e = p("u_max = \"big\"").unwrap_err().to_string();
        assert!(e.contains("plant.u_max"), "{e}");
    }
}
