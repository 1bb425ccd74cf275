//! Random states drawn from a design's sets, for `netmpc bench-online`, the SOCP tests
//! and the benchmarks: `x` uniform in direction with `x'P_i x = rho^2`, in the shell
//! `T_i \ T_{i-1}` (rejection on `T_{i-1}`) or near the boundary of `T_i`.
use crate::artifact::{DesignArtifact, FamilyId};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// One sampled state.
#[derive(Clone, Debug)]
pub struct Instance {
    pub family: FamilyId,
    /// The set `i` the state was drawn in (`x in T_i \ T_{i-1}` up to rejection).
    pub set: usize,
    pub x: Vec<f64>,
    /// Drawn within `1e-9` (relative) of the boundary of `T_i`.
    pub boundary_near: bool,
}

fn normal(rng: &mut StdRng) -> f64 {
    // Box-Muller
    let u1: f64 = rng.random::<f64>().max(1e-300);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// A state with `x'P_i x = rho^2` in a uniformly random direction of the `P_i` metric.
pub fn state_on_level(
    a: &DesignArtifact,
    family: FamilyId,
    i: usize,
    rho: f64,
    rng: &mut StdRng,
) -> Option<Vec<f64>> {
    let p = a.family(family).sets.get(i)?;
    let n = p.nrows();
    let chol = nalgebra::Cholesky::new(p.clone())?;
    let mut z = nalgebra::DVector::from_fn(n, |_, _| normal(rng));
    let nz = z.norm();
    if nz == 0.0 {
        return None;
    }
    z *= rho / nz;
    // x'Px = ||L'x||^2 = rho^2  <=>  L' x = z
    let x = chol.l().transpose().solve_upper_triangular(&z)?;
    Some(x.iter().copied().collect())
}

fn level(a: &DesignArtifact, family: FamilyId, i: usize, x: &[f64]) -> f64 {
    let p = &a.family(family).sets[i];
    let xv = nalgebra::DVector::from_column_slice(x);
    (xv.transpose() * p * &xv)[(0, 0)]
}

/// A state in `T_i \ T_{i-1}` (`i >= 1`), at level `rho in [0.3, 1]` of `T_i` or, if
/// `boundary_near`, at `rho = 1 - 1e-9`. `None` if 50 draws all fell in `T_{i-1}`.
pub fn shell_state(
    a: &DesignArtifact,
    family: FamilyId,
    i: usize,
    boundary_near: bool,
    rng: &mut StdRng,
) -> Option<Vec<f64>> {
    for _ in 0..50 {
        let rho = if boundary_near {
            1.0 - 1e-9
        } else {
            0.3 + 0.7 * rng.random::<f64>().sqrt()
        };
        let x = state_on_level(a, family, i, rho, rng)?;
        if i == 0 || level(a, family, i - 1, &x) > 1.0 {
            return Some(x);
        }
    }
    None
}

/// `count` instances over random sets `i >= 1` of both families (`boundary_fraction` of
/// them near the boundary), reproducible from `seed`.
pub fn draw_instances(
    a: &DesignArtifact,
    count: usize,
    boundary_fraction: f64,
    seed: u64,
) -> Vec<Instance> {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut out = Vec::with_capacity(count);
    let mut attempts = 0usize;
    while out.len() < count && attempts < 20 * count + 100 {
        attempts += 1;
        let family = if rng.random::<bool>() {
            FamilyId::Dd
        } else {
            FamilyId::Iod
        };
        let len = a.family(family).len();
        if len < 2 {
            continue;
        }
        let i = rng.random_range(1..len);
        let boundary_near = rng.random::<f64>() < boundary_fraction;
        if let Some(x) = shell_state(a, family, i, boundary_near, &mut rng) {
            out.push(Instance {
                family,
                set: i,
                x,
                boundary_near,
            });
        }
    }
    out
}
