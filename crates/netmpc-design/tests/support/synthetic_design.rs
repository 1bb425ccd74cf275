//! A synthetic but valid-shaped design artifact (n = 5, m = 2, l = 16) for the online SOCP
//! tests and benchmarks, used alongside the real fixtures: nested ellipsoids
//! `P_i = P / gamma_i` of the discrete LQR `P` of the mean vertex, one gain `K` (the LQR),
//! radii `r_{i,j}` in `[0, 0.01]`, and `gamma_i` chosen so that `K x` steers `T_i` into the
//! tightened `T_{i-1}` at every vertex (checked by the worst-vertex contraction factor).
#![allow(dead_code)]
use nalgebra::DMatrix;
use netmpc_design::artifact::*;
use netmpc_design::model::{IncrementModel, InputSet, Vertex};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

type Mat = DMatrix<f64>;

fn sym_sqrt_inv(p: &Mat) -> Mat {
    let e = p.clone().symmetric_eigen();
    let d = Mat::from_diagonal(&e.eigenvalues.map(|v| 1.0 / v.sqrt()));
    &e.eigenvectors * d * e.eigenvectors.transpose()
}

/// Build the synthetic design. `ball`: input set `||u|| <= 1` instead of the box `|u| <= 1`.
pub fn synthetic_artifact(seed: u64, ball: bool) -> DesignArtifact {
    let (n, m, l, nsets) = (5usize, 2usize, 16usize, 51usize);
    let mut rng = StdRng::seed_from_u64(seed);
    let mut r = |s: f64| (rng.random::<f64>() * 2.0 - 1.0) * s;
    let mut a0 = Mat::from_diagonal(&nalgebra::DVector::from_vec(vec![
        0.9, 0.85, 0.95, 0.97, 0.88,
    ]));
    for v in a0.iter_mut() {
        *v += r(0.04);
    }
    let b0 = Mat::from_fn(n, m, |_, _| r(0.3));
    let vertices: Vec<Vertex> = (0..l)
        .map(|_| Vertex {
            phi: &a0 + Mat::from_fn(n, n, |_, _| r(0.01)),
            g: &b0 + Mat::from_fn(n, m, |_, _| r(0.01)),
        })
        .collect();
    // DARE on the mean vertex by value iteration
    let am = vertices.iter().fold(Mat::zeros(n, n), |s, v| s + &v.phi) / l as f64;
    let bm = vertices.iter().fold(Mat::zeros(n, m), |s, v| s + &v.g) / l as f64;
    let (q, rr) = (Mat::identity(n, n) * 10.0, Mat::identity(m, m));
    let mut p = q.clone();
    let mut k = Mat::zeros(m, n);
    for _ in 0..5000 {
        let s = &rr + bm.transpose() * &p * &bm;
        k = -s.try_inverse().unwrap() * bm.transpose() * &p * &am;
        let acl = &am + &bm * &k;
        p = &q + k.transpose() * &rr * &k + acl.transpose() * &p * &acl;
    }
    // worst-vertex contraction rho = max_j ||P^1/2 (Phi_j + G_j K) P^-1/2||^2
    let ph = sym_sqrt_inv(&p);
    let psq = ph.clone().try_inverse().unwrap();
    let rho = vertices
        .iter()
        .map(|v| {
            let mcl = &psq * (&v.phi + &v.g * &k) * &ph;
            mcl.singular_values().max().powi(2)
        })
        .fold(0.0, f64::max);
    assert!(
        rho < 0.97,
        "synthetic design not contractive enough: rho = {rho}"
    );
    // largest gamma with K E(P/gamma) inside U
    let gamma_top = (0..m)
        .map(|i| {
            let kr = k.row(i);
            let v = (kr * p.clone().try_inverse().unwrap() * kr.transpose())[(0, 0)];
            if ball {
                1.0 / (m as f64 * v)
            } else {
                1.0 / v
            }
        })
        .fold(f64::INFINITY, f64::min);
    let r_max = 0.01;
    let radii: Vec<Vec<f64>> = (0..nsets)
        .map(|_| (0..l).map(|_| rng.random::<f64>() * r_max).collect())
        .collect();
    // gamma_i = gamma_{i-1} (1 - r_max)^2 / rho  (with slack 0.999): K steers T_i into the
    // tightened T_{i-1}.
    let growth = 0.999 * (1.0 - r_max).powi(2) / rho;
    assert!(growth > 1.0);
    let mut gammas = vec![0.0; nsets];
    gammas[nsets - 1] = gamma_top;
    for i in (0..nsets - 1).rev() {
        gammas[i] = gammas[i + 1] / growth;
    }
    let sets: Vec<Mat> = gammas.iter().map(|g| &p / *g).collect();
    let fam = |delay_bound| FamilyRecord {
        gain: k.clone(),
        sets: sets.clone(),
        gains: vec![k.clone(); nsets],
        radii: radii.clone(),
        delay_bound,
        certified_delay_margin: 0,
        increment_model: IncrementModel::Global,
        increment_shape: None,
        synthesis_margin: 0.0,
        terminal: TerminalRecord {
            construction: "synthetic-lqr-test".into(),
            delay: 0,
            lk_p: None,
            lk_s: None,
            lk_r: None,
            eps: None,
            t0_choice: "P".into(),
            certificate: TerminalCertificate::Razumikhin {
                lambda: 1.0,
                alpha: 0.5,
                q: p.clone().try_inverse().unwrap(),
                y: k.clone(),
            },
        },
        pred_radii: Vec::new(),
        certified_predictive_margin: 0,
        copies: Vec::new(),
        window: None,
    };
    let mut iod = fam(19);
    // make the IOD family differ: a slightly rotated shape
    iod.sets = iod
        .sets
        .iter()
        .map(|s| s * 1.0 + Mat::identity(n, n) * (1e-3 * s.trace() / n as f64))
        .collect();
    DesignArtifact {
        schema: SCHEMA.into(),
        model: ModelRecord {
            name: "synthetic".into(),
            vertices,
            input: if ball {
                InputSet::Ball { u_radius: 1.0 }
            } else {
                InputSet::Box {
                    u_max: vec![1.0; m],
                }
            },
            x_max: vec![10.0; n],
            network: NetworkRecord {
                mati: 20,
                tau_c_max: 1,
            },
            sampling_time: 0.01,
            robot: None,
            state_scaling: vec![],
            signals: Default::default(),
        },
        tau_max: 9,
        dd: fam(9),
        iod,
        t_sup: TSup {
            family: FamilyId::Dd,
            index: 11,
        },
        prediction: None,
        performance: None,
        claims: vec![],
        solves: vec![],
        generator: "netmpc-design tests (synthetic)".into(),
    }
}
