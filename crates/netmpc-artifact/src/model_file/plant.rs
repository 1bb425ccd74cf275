//! The plant section of a model file: `[[vertex]]` entries (discrete `phi`, `g` or
//! continuous `a`, `b` with `discretization`) or the `[robot]` generator (paper (1)-(3),
//! section 5; docs/theory.md §1, "Conventions", and §10, "The robot example").
use super::discretize::Discretization;
use super::error::ModelError;
use super::reader::TableReader;
use crate::matrix::from_rows;
use crate::model::{ContinuousSource, ContinuousVertex, Vertex};
use crate::robot::{pldi_vertices, RobotParams};

/// Keys of one `[[vertex]]` entry.
const VERTEX_KEYS: &[&str] = &["phi", "g", "a", "b"];
/// Keys of the `[robot]` table (the fields of [`RobotParams`]).
const ROBOT_KEYS: &[&str] = &[
    "mass",
    "inertia",
    "wheel_radius",
    "half_axle",
    "b_v",
    "b_w",
    "v_ref",
    "omega_ref_max",
];

/// The polytope read from the file.
pub(crate) struct Plant {
    pub vertices: Vec<Vertex>,
    pub robot: Option<RobotParams>,
    /// The continuous vertices, when the file gave `a`, `b`.
    pub continuous: Option<ContinuousSource>,
    /// Where the state dimension comes from, for dimension messages (`vertex[0].phi`).
    pub n_source: &'static str,
}

/// Read `[[vertex]]` or `[robot]` from the root table. `x_max` is needed by the robot
/// generator (the PLDI box depends on the operating region).
pub(crate) fn read_plant(
    root: &TableReader<'_>,
    tc: f64,
    x_max: &[f64],
) -> Result<Plant, ModelError> {
    let at = root.at();
    match (root.has("robot"), root.has("vertex")) {
        (true, true) => Err(at.vertex_form(
            "vertex",
            "`[robot]` generates the 16 PLDI vertices itself; remove the `[[vertex]]` entries or the `[robot]` table",
        )),
        (false, false) => Err(at.no_vertices(
            "vertex",
            "give the polytope as `[[vertex]]` entries (phi, g or a, b) or use the `[robot]` generator",
        )),
        (true, false) => read_robot(root, tc, x_max),
        (false, true) => read_vertices(root, tc),
    }
}

fn read_robot(root: &TableReader<'_>, tc: f64, x_max: &[f64]) -> Result<Plant, ModelError> {
    let at = root.at();
    if root.has("discretization") {
        return Err(at.vertex_form(
            "discretization",
            "the `[robot]` generator always uses Euler (it keeps the PLDI polytope exact); remove `discretization`",
        ));
    }
    let r = root
        .opt_table("robot", ROBOT_KEYS)?
        .ok_or_else(|| at.missing("robot", "the `[robot]` table"))?;
    let get = |k: &str, what: &str| r.req_f64(k, what);
    let params = RobotParams {
        mass: get("mass", "robot mass M in kg")?,
        inertia: get("inertia", "yaw inertia J in kg m^2")?,
        wheel_radius: get("wheel_radius", "wheel radius r in m")?,
        half_axle: get("half_axle", "half axle length L in m")?,
        b_v: get("b_v", "linear viscous friction b_v in N s/m")?,
        b_w: get("b_w", "rotational viscous friction b_w in N m s/rad")?,
        v_ref: get("v_ref", "reference speed v_r in m/s")?,
        omega_ref_max: get("omega_ref_max", "bound on the reference turn rate in rad/s")?,
    };
    if x_max.len() != 5 {
        return Err(at.dimension(
            "x_max",
            format!(
                "has {} entries but the robot has 5 states [e_x, e_y, e_v, e_theta, e_omega]",
                x_max.len()
            ),
        ));
    }
    params
        .validate(x_max)
        .map_err(|reason| at.robot(robot_field(&reason), reason))?;
    let vertices = pldi_vertices(&params, x_max, tc).map_err(|reason| at.robot("robot", reason))?;
    if vertices
        .iter()
        .any(|v| v.phi.iter().chain(v.g.iter()).any(|x| !x.is_finite()))
    {
        return Err(at.non_finite(
            "robot",
            "the generated PLDI vertices overflow; check the robot parameters and sampling_time",
        ));
    }
    Ok(Plant {
        vertices,
        robot: Some(params),
        continuous: None,
        n_source: "robot",
    })
}

/// The field named in a [`RobotParams::validate`] message (`robot.mass`, `x_max[3]`).
fn robot_field(reason: &str) -> String {
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_' || *c == '[' || *c == ']')
            .collect()
    };
    if let Some(i) = reason.find("robot.") {
        return format!("robot.{}", ident(&reason[i + 6..]));
    }
    if let Some(i) = reason.find("x_max[") {
        return ident(&reason[i..]);
    }
    if reason.contains("x_max") {
        return "x_max".into();
    }
    "robot".into()
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Form {
    Discrete,
    Continuous,
}

impl Form {
    fn keys(self) -> (&'static str, &'static str) {
        match self {
            Form::Discrete => ("phi", "g"),
            Form::Continuous => ("a", "b"),
        }
    }
    fn describe(self) -> &'static str {
        match self {
            Form::Discrete => "discrete (phi, g)",
            Form::Continuous => "continuous (a, b)",
        }
    }
}

fn read_vertices(root: &TableReader<'_>, tc: f64) -> Result<Plant, ModelError> {
    let at = root.at();
    let items = root
        .opt_tables("vertex", VERTEX_KEYS)?
        .ok_or_else(|| at.no_vertices("vertex", "no `[[vertex]]` entries"))?;
    if items.is_empty() {
        return Err(at.no_vertices("vertex", "the vertex list is empty"));
    }
    let mut first_form = None;
    let mut dims: Option<(usize, usize)> = None;
    let mut raw = Vec::with_capacity(items.len());
    for (i, v) in items.iter().enumerate() {
        let disc = v.has("phi") || v.has("g");
        let cont = v.has("a") || v.has("b");
        let form = match (disc, cont) {
            (true, true) => return Err(at.vertex_form(
                format!("vertex[{i}]"),
                "give either the discrete form (phi, g) or the continuous form (a, b), not both",
            )),
            (false, false) => {
                return Err(at.vertex_form(
                    format!("vertex[{i}]"),
                    "a vertex needs either phi and g (discrete) or a and b (continuous)",
                ))
            }
            (true, false) => Form::Discrete,
            (false, true) => Form::Continuous,
        };
        match first_form {
            None => first_form = Some(form),
            Some(f) if f != form => {
                return Err(at.vertex_form(
                    format!("vertex[{i}]"),
                    format!(
                        "vertex[0] is {} but vertex[{i}] is {}; use one form for all vertices",
                        f.describe(),
                        form.describe()
                    ),
                ))
            }
            Some(_) => {}
        }
        let (sk, ik) = form.keys();
        let what = |k: &str| format!("vertex[{i}] is {} and needs `{k}`", form.describe());
        let s = v
            .opt_matrix(sk)?
            .ok_or_else(|| at.missing(v.field(sk), what(sk)))?;
        let u = v
            .opt_matrix(ik)?
            .ok_or_else(|| at.missing(v.field(ik), what(ik)))?;
        let (sr, sc) = (s.len(), s[0].len());
        let (ur, uc) = (u.len(), u[0].len());
        match dims {
            None => {
                if sr != sc {
                    return Err(at.dimension(
                        v.field(sk),
                        format!("must be square (n-by-n), got {sr}x{sc}"),
                    ));
                }
                if ur != sr {
                    return Err(at.dimension(
                        v.field(ik),
                        format!(
                            "must have n = {sr} rows (the size of vertex[{i}].{sk}), got {ur}x{uc}"
                        ),
                    ));
                }
                dims = Some((sr, uc));
            }
            Some((n, m)) => {
                if (sr, sc) != (n, n) {
                    return Err(at.dimension(
                        v.field(sk),
                        format!(
                            "must be {n}x{n} like vertex[0].{sk} (all vertices have the same size), got {sr}x{sc}"
                        ),
                    ));
                }
                if (ur, uc) != (n, m) {
                    return Err(at.dimension(
                        v.field(ik),
                        format!(
                            "must be {n}x{m} like vertex[0].{ik} (all vertices have the same size), got {ur}x{uc}"
                        ),
                    ));
                }
            }
        }
        // from_rows cannot fail here: rows are non-empty and not ragged (checked by the reader).
        let s = from_rows(&s).map_err(|e| at.dimension(v.field(sk), e))?;
        let u = from_rows(&u).map_err(|e| at.dimension(v.field(ik), e))?;
        raw.push((s, u));
    }
    let form = first_form.unwrap_or(Form::Discrete);
    let mut continuous = None;
    let vertices = match form {
        Form::Discrete => {
            if root.has("discretization") {
                return Err(at.vertex_form(
                    "discretization",
                    "only used with continuous vertices (a, b); these vertices are discrete (phi, g)",
                ));
            }
            raw.into_iter().map(|(phi, g)| Vertex { phi, g }).collect()
        }
        Form::Continuous => {
            let method = match root.opt_str("discretization")? {
                None => Discretization::default(),
                Some(s) => Discretization::from_name(s).ok_or_else(|| {
                    at.invalid(
                        "discretization",
                        format!("unknown method {s:?}; use \"zoh\" (default) or \"euler\""),
                    )
                })?,
            };
            let src = ContinuousSource {
                vertices: raw
                    .into_iter()
                    .map(|(a, b)| ContinuousVertex { a, b })
                    .collect(),
                discretization: method,
            };
            let v = src
                .discretize(tc)
                .map_err(|(i, why)| at.non_finite(format!("vertex[{i}].a"), why))?;
            continuous = Some(src);
            v
        }
    };
    Ok(Plant {
        vertices,
        robot: None,
        continuous,
        n_source: match form {
            Form::Discrete => "vertex[0].phi",
            Form::Continuous => "vertex[0].a",
        },
    })
}

#[cfg(test)]
mod tests {
    use super::robot_field;

    #[test]
    fn robot_field_is_extracted_from_validate_messages() {
        assert_eq!(
            robot_field("robot.mass must be a finite positive number, got 0"),
            "robot.mass"
        );
        assert_eq!(
            robot_field("x_max[3] (heading error bound) must be < pi, got 4"),
            "x_max[3]"
        );
        assert_eq!(
            robot_field("v_min = v_ref - x_max[2] = -0.1 must be positive"),
            "x_max[2]"
        );
        assert_eq!(robot_field("something else"), "robot");
    }
}
