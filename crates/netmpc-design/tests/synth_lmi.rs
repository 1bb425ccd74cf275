//! Each LMI builder against an independent check: the LMI matrix is rebuilt with plain
//! nalgebra from the returned variables and its eigenvalues checked; plus closed forms.
#![allow(clippy::needless_range_loop)] // matrix index loops read better here
use nalgebra::DMatrix;
use netmpc_design::model::IncrementModel;
use netmpc_design::model::{CostWeights, InputSet, SolverTolerances};
use netmpc_design::synth::lmi::xop_rows;
use netmpc_design::synth::logdet::add_logdet;
use netmpc_design::synth::scaling::Scaled;
use netmpc_design::synth::sdp::{min_eig, Problem, SolveStatus};
use netmpc_design::synth::sequence::{one_step, SequenceSpec};
use netmpc_design::synth::terminal_dd::{solve_dd, DdSpec};

type Mat = DMatrix<f64>;

fn plant(a: &[f64], b: &[f64], n: usize, m: usize) -> Scaled {
    Scaled {
        s: vec![1.0; n],
        a: vec![Mat::from_row_slice(n, n, a)],
        b: vec![Mat::from_row_slice(n, m, b)],
        xbar: vec![1.0; n],
    }
}

/// The max-volume ellipsoid inside the box |x_k| <= xbar_k is diag(xbar^2).
#[test]
fn logdet_in_box_is_inscribed_ellipse() {
    let xbar = [2.0, 0.5, 1.0];
    let mut p = Problem::new();
    let w = p.sym_var(3);
    xop_rows(&mut p, &w, &xbar, "box");
    let obj = add_logdet(&mut p, &w, "w");
    p.maximize(&obj);
    let s = p.solve(&SolverTolerances::default());
    assert_eq!(s.status, SolveStatus::Solved);
    let wv = s.mat(&w);
    for i in 0..3 {
        for j in 0..3 {
            let want = if i == j { xbar[i] * xbar[i] } else { 0.0 };
            assert!(
                (wv[(i, j)] - want).abs() < 1e-5,
                "W[{i},{j}] = {}",
                wv[(i, j)]
            );
        }
    }
    let ld: f64 = xbar.iter().map(|x| 2.0 * x.ln()).sum();
    assert!((-s.objective - ld).abs() < 1e-5);
}

/// Scalar stable plant x+ = a x + b u, |u| <= ub, target W_k: the one-step set is the
/// largest w <= 1 with |a| sqrt(w) - b ub <= c sqrt(W_k) (closed form) and the step LMI
/// rebuilt by hand holds at the returned point.
#[test]
fn scalar_one_step_matches_closed_form() {
    let (a, b, ub, wk) = (0.9, 0.1, 0.5, 0.25);
    let sc = plant(&[a], &[b], 1, 1);
    let tol = SolverTolerances::default();
    let input = InputSet::Box { u_max: vec![ub] };
    let spec = SequenceSpec {
        sc: &sc,
        input: &input,
        w0: Mat::from_element(1, 1, wk),
        steps: 1,
        h_d: 0,
        model: IncrementModel::Global,
        d_global: None,
        tighten: 1e-5,
        tol: &tol,
        label: "t",
        volume: Default::default(),
    };
    let (w, k, _margin, _) = one_step(&spec, &spec.w0, &[0.0], 1).unwrap();
    // Closed form: sqrt(w) = (c sqrt(wk) + b ub) / a, capped by X_op (w <= 1), with the
    // synthesis tightenings c = 1 - 1e-5 and ub^2 (1 - 1e-6).
    let c = 1.0 - 1e-5;
    let want = ((c * wk.sqrt() + b * ub * (1.0f64 - 1e-6).sqrt()) / a)
        .powi(2)
        .min(1.0);
    assert!((w[(0, 0)] - want).abs() < 1e-5, "{} vs {want}", w[(0, 0)]);
    // Rebuilt LMI [wk, (a + b k) w; *, w] >= 0 and |k| sqrt(w) <= ub.
    let w0 = w[(0, 0)];
    let off = (a + b * k[(0, 0)]) * w0;
    let lmi = Mat::from_row_slice(2, 2, &[wk, off, off, w0]);
    assert!(min_eig(&lmi) > -1e-7, "{}", min_eig(&lmi));
    assert!(k[(0, 0)].abs() * w0.sqrt() <= ub * (1.0 + 1e-6));
}

/// DD descriptor LMI: rebuild every block with plain nalgebra from the returned raw
/// variables and check it is negative definite; check K E(P) inside U.
#[test]
fn dd_lmi_rebuilt_is_negative_definite() {
    let tc = 0.1;
    let sc = Scaled {
        s: vec![1.0, 1.0],
        a: vec![
            Mat::from_row_slice(2, 2, &[1.0, tc, 0.0, 1.0]),
            Mat::from_row_slice(2, 2, &[1.0, tc, 0.0, 0.9]),
        ],
        b: vec![
            Mat::from_row_slice(2, 1, &[0.0, tc]),
            Mat::from_row_slice(2, 1, &[0.0, 1.2 * tc]),
        ],
        xbar: vec![1.0, 1.0],
    };
    let tol = SolverTolerances::default();
    let input = InputSet::Box { u_max: vec![1.0] };
    let cost = CostWeights {
        qc: vec![0.0, 0.0],
        rc: vec![0.0],
    };
    let mut found = false;
    for eps in [1.0, 3.0, 10.0] {
        let spec = DdSpec {
            sc: &sc,
            input: &input,
            cost: &cost,
            tc,
            h: 2,
            eps,
            delta: 1e-6,
            contain_in: &[],
            xop_fraction: 1.0,
            tol: &tol,
            label: "t",
        };
        let Ok(s) = solve_dd(&spec) else { continue };
        found = true;
        let n = 2;
        let h2 = 4.0;
        for j in 0..2 {
            let aj = &sc.a[j] - Mat::identity(n, n);
            let by = &sc.b[j] * &s.y;
            let mut m = Mat::zeros(4 * n, 4 * n);
            let put = |m: &mut Mat, r: usize, c: usize, x: &Mat| {
                m.view_mut((r * n, c * n), (n, n)).copy_from(x);
                if r != c {
                    m.view_mut((c * n, r * n), (n, n)).copy_from(&x.transpose());
                }
            };
            let q = &s.q;
            put(
                &mut m,
                0,
                0,
                &(&aj * q + q.transpose() * aj.transpose() + &s.sb - &s.rb),
            );
            put(
                &mut m,
                0,
                1,
                &(&s.pb - q + q.transpose() * aj.transpose() * eps),
            );
            put(&mut m, 0, 2, &s.s12b);
            put(&mut m, 0, 3, &(&s.rb - &s.s12b + &by));
            put(
                &mut m,
                1,
                1,
                &(-(q + q.transpose()) * eps + &s.pb + &s.rb * h2),
            );
            put(&mut m, 1, 3, &(&by * eps));
            put(&mut m, 2, 2, &(-(&s.sb + &s.rb)));
            put(&mut m, 2, 3, &(&s.rb - s.s12b.transpose()));
            put(&mut m, 3, 3, &(-&s.rb * 2.0 + &s.s12b + s.s12b.transpose()));
            let lmax = -min_eig(&(-m));
            assert!(lmax < 0.0, "vertex {j}: lambda_max = {lmax}");
        }
        // K = Y Q^-1 and P = Q^-T Pb Q^-1: |K x| <= 1 on E(P) <=> K P^-1 K' <= 1.
        let kpk = &s.k * s.p.clone().try_inverse().unwrap() * s.k.transpose();
        assert!(kpk[(0, 0)] <= 1.0 + 1e-6, "{}", kpk[(0, 0)]);
        break;
    }
    assert!(
        found,
        "the DD synthesis should be feasible for the damped double integrator at h = 2"
    );
}
