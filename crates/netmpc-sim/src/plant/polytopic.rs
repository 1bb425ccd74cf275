//! Polytopic LTV plant `x(t+1) = Phi(alpha(t)) x(t) + G(alpha(t)) u(t)` (paper (1)-(3))
//! with a policy for `alpha(t)` in the unit simplex (2).
use super::Plant;
use crate::roles::{ControllerReport, Tick};
use netmpc_artifact::matrix::Mat;
use netmpc_artifact::model::Vertex;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Exp1};

/// How `alpha(t)` is chosen at every step.
#[derive(Clone, Debug, PartialEq)]
pub enum AlphaPolicy {
    /// Always vertex `j` (0-based).
    Fixed(usize),
    /// A vertex drawn uniformly at every step.
    RandomVertex,
    /// A point drawn uniformly on the simplex (Dirichlet(1, ..., 1)) at every step.
    RandomSimplex,
    /// The vertex that maximises the next `x'Px`. Because `x'Px` is convex in `alpha`,
    /// the maximum over the simplex is attained at a vertex. `P` is the shape of the
    /// **target** set of the controller's current selection: `T_{i-1}` of the reported
    /// family when it selected `T_i` with `i >= 1`, `T_0` when `i = 0`, and `T_N^DD` when
    /// it reported no set (outside every set, or data loss).
    Adversarial,
}

/// The sets the adversary aims at (both families, index 0 = terminal).
#[derive(Clone, Debug, Default)]
pub struct AdversarySets {
    pub dd: Vec<Mat>,
    pub iod: Vec<Mat>,
    /// The LK window sequence `(h, [M_i])`, aimed at when the controller reports the
    /// family `"dd.window"` (the countdown controller): the adversary then maximises the
    /// next window level `z(t+1)'M_{i-1} z(t+1)`, `z(t+1) = [x(t+1); x(t); ...; x(t+1-h)]`.
    pub window: Option<(usize, Vec<Mat>)>,
}

/// A polytopic plant.
pub struct PolytopicPlant {
    vertices: Vec<Vertex>,
    policy: AlphaPolicy,
    sets: AdversarySets,
    /// Shape used by the adversary in the next step: family (0 DD, 1 IOD, 2 window) and
    /// the selected index.
    target: Option<(u8, usize)>,
    /// Window adversary: the last `h` states before `x`, newest first.
    past: Vec<f64>,
    rng: StdRng,
    x: Vec<f64>,
    next: Vec<f64>,
    cand: Vec<f64>,
    alpha: Vec<f64>,
}

/// Bad plant setup.
#[derive(Debug, thiserror::Error)]
pub enum PolytopicError {
    #[error("no vertices")]
    NoVertices,
    #[error("initial state has {got} entries, the plant has n = {n}")]
    InitialDim { got: usize, n: usize },
    #[error("alpha vertex {j} out of range: the plant has {l} vertices")]
    VertexOutOfRange { j: usize, l: usize },
    #[error("the adversarial policy needs the design's sets (none given)")]
    NoSets,
}

impl PolytopicPlant {
    pub fn new(
        vertices: Vec<Vertex>,
        x0: &[f64],
        policy: AlphaPolicy,
        sets: AdversarySets,
        seed: u64,
    ) -> Result<Self, PolytopicError> {
        let first = vertices.first().ok_or(PolytopicError::NoVertices)?;
        let n = first.phi.nrows();
        if x0.len() != n {
            return Err(PolytopicError::InitialDim { got: x0.len(), n });
        }
        if let AlphaPolicy::Fixed(j) = policy {
            if j >= vertices.len() {
                return Err(PolytopicError::VertexOutOfRange {
                    j,
                    l: vertices.len(),
                });
            }
        }
        if policy == AlphaPolicy::Adversarial && sets.dd.is_empty() {
            return Err(PolytopicError::NoSets);
        }
        let l = vertices.len();
        Ok(Self {
            vertices,
            policy,
            sets,
            target: None,
            past: Vec::new(),
            rng: StdRng::seed_from_u64(seed),
            x: x0.to_vec(),
            next: vec![0.0; n],
            cand: vec![0.0; n],
            alpha: vec![0.0; l],
        })
    }

    /// The `alpha` used by the last step.
    pub fn last_alpha(&self) -> &[f64] {
        &self.alpha
    }

    fn adversary_shape(sets: &AdversarySets, target: Option<(u8, usize)>) -> &Mat {
        let outer = sets.dd.last().expect("checked in new");
        match target {
            Some((f, i)) => {
                let fam = match (f, &sets.window) {
                    (1, _) => &sets.iod,
                    (2, Some((_, w))) => w,
                    _ => &sets.dd,
                };
                fam.get(i.saturating_sub(1)).unwrap_or(outer)
            }
            None => outer,
        }
    }
}

/// `out = Phi_j x + G_j u`.
fn vertex_image(v: &Vertex, x: &[f64], u: &[f64], out: &mut [f64]) {
    let n = x.len();
    for (i, o) in out.iter_mut().enumerate().take(n) {
        let mut s = 0.0;
        for (k, xk) in x.iter().enumerate() {
            s += v.phi[(i, k)] * xk;
        }
        for (k, uk) in u.iter().enumerate() {
            s += v.g[(i, k)] * uk;
        }
        *o = s;
    }
}

impl Plant for PolytopicPlant {
    fn n(&self) -> usize {
        self.x.len()
    }
    fn m(&self) -> usize {
        self.vertices[0].g.ncols()
    }
    fn state(&self) -> &[f64] {
        &self.x
    }
    fn observe_controller(&mut self, report: &ControllerReport) {
        self.target = match (report.family, report.index) {
            (Some("iod"), Some(i)) => Some((1, i)),
            (Some("dd.window"), Some(i)) => Some((2, i)),
            (Some(_), Some(i)) => Some((0, i)),
            _ => None,
        };
    }
    fn disturb(&mut self, w: &[f64]) {
        self.x.iter_mut().zip(w).for_each(|(x, d)| *x += d);
    }
    fn step(&mut self, _t: Tick, u: &[f64]) {
        let l = self.vertices.len();
        let n = self.x.len();
        self.alpha.iter_mut().for_each(|a| *a = 0.0);
        match self.policy {
            AlphaPolicy::Fixed(j) => self.alpha[j] = 1.0,
            AlphaPolicy::RandomVertex => {
                let j = self.rng.random_range(0..l);
                self.alpha[j] = 1.0;
            }
            AlphaPolicy::RandomSimplex => {
                // Dirichlet(1,..,1): normalised i.i.d. Exp(1) draws.
                let mut sum = 0.0;
                for a in self.alpha.iter_mut() {
                    let e: f64 = Exp1.sample(&mut self.rng);
                    *a = e;
                    sum += e;
                }
                self.alpha.iter_mut().for_each(|a| *a /= sum);
            }
            AlphaPolicy::Adversarial => {
                let p = Self::adversary_shape(&self.sets, self.target);
                let window = match (&self.sets.window, self.target) {
                    (Some((h, _)), Some((2, _))) => Some(*h),
                    _ => None,
                };
                let mut best = (0usize, f64::NEG_INFINITY);
                for j in 0..l {
                    vertex_image(&self.vertices[j], &self.x, u, &mut self.cand);
                    let v = match window {
                        Some(h) if self.past.len() >= n * (h - 1) => {
                            let mut z = self.cand.clone();
                            z.extend_from_slice(&self.x);
                            z.extend_from_slice(&self.past[..n * (h - 1)]);
                            crate::engine::quad_form(p, &z)
                        }
                        _ => crate::engine::quad_form(p, &self.cand),
                    };
                    if v > best.1 {
                        best = (j, v);
                    }
                }
                self.alpha[best.0] = 1.0;
            }
        }
        self.next.iter_mut().for_each(|v| *v = 0.0);
        for j in 0..l {
            if self.alpha[j] == 0.0 {
                continue;
            }
            vertex_image(&self.vertices[j], &self.x, u, &mut self.cand);
            for (o, c) in self.next.iter_mut().zip(&self.cand) {
                *o += self.alpha[j] * c;
            }
        }
        if let Some((h, _)) = &self.sets.window {
            self.past.splice(0..0, self.x.iter().copied());
            self.past.truncate(n * h);
        }
        std::mem::swap(&mut self.x, &mut self.next);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn verts() -> Vec<Vertex> {
        vec![
            Vertex {
                phi: Mat::from_row_slice(2, 2, &[1.0, 0.1, 0.0, 1.0]),
                g: Mat::from_row_slice(2, 1, &[0.0, 0.1]),
            },
            Vertex {
                phi: Mat::from_row_slice(2, 2, &[1.0, 0.1, 0.0, 0.5]),
                g: Mat::from_row_slice(2, 1, &[0.0, 0.2]),
            },
        ]
    }

    #[test]
    fn fixed_vertex_matches_matrix_product() {
        let mut p = PolytopicPlant::new(
            verts(),
            &[1.0, 2.0],
            AlphaPolicy::Fixed(1),
            Default::default(),
            1,
        )
        .unwrap();
        p.step(0, &[0.5]);
        // [1 + 0.2, 0.5*2 + 0.2*0.5]
        assert!((p.state()[0] - 1.2).abs() < 1e-15);
        assert!((p.state()[1] - 1.1).abs() < 1e-15);
    }

    #[test]
    fn simplex_points_are_in_the_simplex() {
        let mut p = PolytopicPlant::new(
            verts(),
            &[1.0, 2.0],
            AlphaPolicy::RandomSimplex,
            Default::default(),
            3,
        )
        .unwrap();
        let mut mean0 = 0.0;
        for t in 0..2000 {
            p.step(t, &[0.0]);
            let a = p.last_alpha();
            assert!(a.iter().all(|v| *v >= 0.0));
            assert!((a.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            mean0 += a[0];
            p.x = vec![1.0, 2.0];
        }
        // Dirichlet(1,1): alpha_0 uniform on [0,1], mean 1/2, sd of mean ~ 0.0065.
        assert!((mean0 / 2000.0 - 0.5).abs() < 0.03);
    }

    #[test]
    fn adversary_picks_the_worst_vertex() {
        let sets = AdversarySets {
            dd: vec![Mat::identity(2, 2)],
            iod: vec![],
            window: None,
        };
        let mut p =
            PolytopicPlant::new(verts(), &[0.0, 1.0], AlphaPolicy::Adversarial, sets, 0).unwrap();
        // images: v0 -> [0.1, 1.0], v1 -> [0.1, 0.5]: v0 is worse for P = I.
        p.step(0, &[0.0]);
        assert_eq!(p.last_alpha(), &[1.0, 0.0]);
    }

    #[test]
    fn adversary_aims_at_the_controllers_target_set() {
        // Vertex 0 keeps x1, vertex 1 moves it into x0: which one is worse depends on
        // the shape the adversary uses.
        let v = vec![
            Vertex {
                phi: Mat::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 1.0]),
                g: Mat::from_row_slice(2, 1, &[0.0, 0.0]),
            },
            Vertex {
                phi: Mat::from_row_slice(2, 2, &[1.0, 2.0, 0.0, 0.0]),
                g: Mat::from_row_slice(2, 1, &[0.0, 0.0]),
            },
        ];
        // x = [0, 1]: vertex 0 -> [0, 1], vertex 1 -> [2, 0].
        let weigh_x1 = Mat::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 100.0]);
        let weigh_x0 = Mat::from_row_slice(2, 2, &[100.0, 0.0, 0.0, 1.0]);
        let sets = AdversarySets {
            dd: vec![weigh_x0.clone(), weigh_x1.clone(), weigh_x0.clone()],
            iod: vec![weigh_x1.clone(), weigh_x0.clone()],
            window: None,
        };
        let mut p = PolytopicPlant::new(v, &[0.0, 1.0], AlphaPolicy::Adversarial, sets, 0).unwrap();
        let mut step = |family: Option<&'static str>, index: Option<usize>| {
            p.x = vec![0.0, 1.0];
            p.observe_controller(&ControllerReport {
                family,
                index,
                ..Default::default()
            });
            p.step(0, &[0.0]);
            p.last_alpha().to_vec()
        };
        // Selected T_2^DD -> target T_1^DD (weighs x1) -> vertex 0.
        assert_eq!(step(Some("dd"), Some(2)), vec![1.0, 0.0]);
        // Selected T_1^IOD -> target T_0^IOD (weighs x1) -> vertex 0.
        assert_eq!(step(Some("iod"), Some(1)), vec![1.0, 0.0]);
        // Selected T_0^DD -> T_0^DD itself (weighs x0) -> vertex 1.
        assert_eq!(step(Some("dd"), Some(0)), vec![0.0, 1.0]);
        // No selection -> T_N^DD (weighs x0) -> vertex 1.
        assert_eq!(step(None, None), vec![0.0, 1.0]);
    }

    #[test]
    fn bad_setup_is_an_error() {
        assert!(PolytopicPlant::new(
            verts(),
            &[1.0],
            AlphaPolicy::RandomVertex,
            Default::default(),
            0
        )
        .is_err());
        assert!(PolytopicPlant::new(
            verts(),
            &[1.0, 0.0],
            AlphaPolicy::Fixed(2),
            Default::default(),
            0
        )
        .is_err());
        assert!(PolytopicPlant::new(
            verts(),
            &[1.0, 0.0],
            AlphaPolicy::Adversarial,
            Default::default(),
            0
        )
        .is_err());
    }
}
