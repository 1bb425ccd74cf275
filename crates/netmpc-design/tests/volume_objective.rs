//! The two forms of the volume objective, `det(W)^(1/n)` through second-order cones and
//! `log det W` through exponential cones, have the same maximiser (docs/theory.md §3,
//! "One-step controllable sequences", paragraph "The volume objective"): against closed
//! forms (Hadamard's inequality; an upper bound in the PSD order), for the dimensions
//! that exercise the padding of the cone tree, and on a whole sequence.
use nalgebra::DMatrix;
use netmpc_design::model::{IncrementModel, InputSet, SolverTolerances};
use netmpc_design::synth::linalg::logdet_spd;
use netmpc_design::synth::logdet::VolumeObjective;
use netmpc_design::synth::scaling::Scaled;
use netmpc_design::synth::sdp::{Affine, MatExpr, Problem};
use netmpc_design::synth::sequence::{run_sequence, SequenceSpec};

type Mat = DMatrix<f64>;
const BOTH: [VolumeObjective; 2] = [VolumeObjective::GeoMean, VolumeObjective::LogDet];

/// `max vol E(W)` s.t. `W_kk <= b_k` is `W = diag(b)` (Hadamard: `det W <= prod W_kk`).
#[test]
fn box_maximiser_is_the_diagonal_for_every_padding() {
    for n in [1usize, 2, 3, 5, 8] {
        let b: Vec<f64> = (0..n).map(|k| 0.5 + 0.37 * k as f64).collect();
        for obj in BOTH {
            let mut p = Problem::new();
            let w = p.sym_var(n);
            for (k, bk) in b.iter().enumerate() {
                p.le(w.get(k, k), &Affine::constant(*bk), "box");
            }
            let o = obj.add(&mut p, &w, "t", &Mat::identity(n, n));
            p.maximize(&o);
            let s = p.solve(&SolverTolerances::default());
            assert!(s.status.is_ok(), "n = {n}, {obj:?}: {:?}", s.status);
            let wv = s.mat(&w);
            for i in 0..n {
                for j in 0..n {
                    let want = if i == j { b[i] } else { 0.0 };
                    assert!(
                        (wv[(i, j)] - want).abs() < 1e-6,
                        "n = {n}, {obj:?}: W[{i},{j}] = {} (want {want})",
                        wv[(i, j)]
                    );
                }
            }
            // The geometric mean's value is det(diag b)^(1/n) (reference I: no scale).
            if obj == VolumeObjective::GeoMean {
                let g = b.iter().product::<f64>().powf(1.0 / n as f64);
                assert!(
                    (s.value(&o) - g).abs() < 1e-6 * g,
                    "n = {n}: {}",
                    s.value(&o)
                );
            }
        }
    }
}

/// `max vol E(W)` s.t. `W <= M` is `W = M` (any `W <= M` has `det W <= det M`).
#[test]
fn psd_bound_maximiser_is_the_bound() {
    let m = Mat::from_row_slice(3, 3, &[2.0, 0.6, -0.3, 0.6, 1.0, 0.2, -0.3, 0.2, 0.5]);
    for obj in BOTH {
        let mut p = Problem::new();
        let w = p.sym_var(3);
        p.psd(&MatExpr::constant(&m).sub(&w), "bound");
        let o = obj.add(&mut p, &w, "t", &(&m * 0.5));
        p.maximize(&o);
        let s = p.solve(&SolverTolerances::default());
        assert!(s.status.is_ok(), "{obj:?}: {:?}", s.status);
        let d = (s.mat(&w) - &m).abs().max();
        assert!(d < 1e-6, "{obj:?}: |W - M| = {d:e}");
    }
}

/// A two-vertex double integrator: the sequences of both objectives agree set by set.
#[test]
fn sequences_of_both_objectives_agree() {
    let sc = Scaled {
        s: vec![1.0, 1.0],
        a: vec![
            Mat::from_row_slice(2, 2, &[1.0, 0.1, 0.0, 1.0]),
            Mat::from_row_slice(2, 2, &[1.0, 0.12, 0.0, 0.98]),
        ],
        b: vec![
            Mat::from_row_slice(2, 1, &[0.005, 0.1]),
            Mat::from_row_slice(2, 1, &[0.006, 0.09]),
        ],
        xbar: vec![5.0, 2.0],
    };
    let input = InputSet::Box { u_max: vec![1.0] };
    let tol = SolverTolerances::default();
    let d = Mat::zeros(2, 2);
    let run = |volume| {
        let spec = SequenceSpec {
            sc: &sc,
            input: &input,
            w0: Mat::from_row_slice(2, 2, &[0.02, -0.01, -0.01, 0.02]),
            steps: 8,
            h_d: 0,
            model: IncrementModel::Global,
            d_global: Some(&d),
            tighten: 1e-5,
            tol: &tol,
            label: "t",
            volume,
        };
        run_sequence(&spec, &|_| {}).expect("the sequence")
    };
    let (g, l) = (run(VolumeObjective::GeoMean), run(VolumeObjective::LogDet));
    let iters = |r: &netmpc_design::synth::sequence::SequenceResult| {
        r.solves.iter().map(|s| s.iterations).sum::<u32>()
    };
    eprintln!("iterations: geomean {}, logdet {}", iters(&g), iters(&l));
    assert!(
        g.w.last().unwrap()[(0, 0)] > 1.5 * g.w[0][(0, 0)],
        "the sets grow"
    );
    // The volumes agree to the solver's accuracy; the sets themselves to 1e-4 (the
    // objective is flat at its maximiser, so W is less accurate than its volume).
    // log vol E(W) = log det(W) / 2 + const.
    let logdet = |w: &Mat| 0.5 * logdet_spd(w);
    for (k, (a, b)) in g.w.iter().zip(&l.w).enumerate() {
        let rel = (a - b).abs().max() / b.abs().max();
        let dv = (logdet(a) - logdet(b)).abs();
        eprintln!(
            "T_{k}: relative set difference {rel:.1e}, log-volume geomean - logdet {:+.1e}",
            logdet(a) - logdet(b)
        );
        assert!(rel < 1e-4, "T_{k}: relative difference {rel:e}");
        assert!(dv < 2e-5, "T_{k}: log-volume difference {dv:e}");
    }
}
