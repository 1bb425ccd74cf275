//! Growth of the DD terminal synthesis cost with the state dimension and the number of
//! vertices, on a spring-mass chain (n = 2 * masses, m = 1, force on the last mass).
//! Timing only: `#[ignore]`d; run with
//! `cargo test -p netmpc-design --release --test synth_growth -- --ignored --nocapture`.
use netmpc_design::matrix::Mat;
use netmpc_design::model::{CostWeights, InputSet, SolverTolerances};
use netmpc_design::synth::scaling::Scaled;
use netmpc_design::synth::terminal_dd::{solve_dd, DdSpec};

/// Euler-discretised chain of `k` masses; vertex `(kk, c)` = stiffness and damping.
fn chain(k: usize, params: &[(f64, f64)], tc: f64) -> Scaled {
    let n = 2 * k;
    let mut a = Vec::new();
    let mut b = Vec::new();
    for &(kk, c) in params {
        let mut ac = Mat::zeros(n, n);
        for i in 0..k {
            ac[(2 * i, 2 * i + 1)] = 1.0;
            let nb: Vec<usize> = [i.wrapping_sub(1), i + 1]
                .into_iter()
                .filter(|j| *j < k)
                .collect();
            ac[(2 * i + 1, 2 * i)] = -kk * (nb.len() + usize::from(i == 0)) as f64;
            for j in nb {
                ac[(2 * i + 1, 2 * j)] = kk;
            }
            ac[(2 * i + 1, 2 * i + 1)] = -c;
        }
        a.push(Mat::identity(n, n) + ac * tc);
        let mut bc = Mat::zeros(n, 1);
        bc[(n - 1, 0)] = tc;
        b.push(bc);
    }
    Scaled {
        s: vec![1.0; n],
        a,
        b,
        xbar: vec![1.0; n],
    }
}

#[test]
#[ignore]
fn dd_terminal_growth() {
    let tol = SolverTolerances::default();
    let input = InputSet::Box { u_max: vec![1.0] };
    let all = [
        (0.5, 0.1),
        (0.5, 0.3),
        (1.0, 0.1),
        (1.0, 0.3),
        (0.75, 0.2),
        (0.6, 0.25),
        (0.9, 0.15),
        (0.8, 0.12),
    ];
    println!("n  V  lmi  svec  rows(PSD)  status  iters  seconds  s/iter");
    for (k, nv) in [(2, 4), (3, 4), (4, 4), (3, 1), (3, 2), (3, 8)] {
        let sc = chain(k, &all[..nv], 0.05);
        let n = 2 * k;
        let cost = CostWeights {
            qc: vec![1.0; n],
            rc: vec![1.0],
        };
        let spec = DdSpec {
            sc: &sc,
            input: &input,
            cost: &cost,
            tc: 0.05,
            h: 3,
            eps: 10.0,
            delta: 1e-6,
            contain_in: &[],
            xop_fraction: 1.0,
            tol: &tol,
            label: "growth",
        };
        let rec = match solve_dd(&spec) {
            Ok(s) => s.record,
            Err((_, r)) => r,
        };
        let s = 5 * n + 1;
        println!(
            "{n}  {nv}  {s}  {}  {}  {}  {}  {:.3}  {:.4}",
            s * (s + 1) / 2,
            nv * s * (s + 1) / 2,
            rec.status,
            rec.iterations,
            rec.seconds,
            rec.seconds / rec.iterations.max(1) as f64
        );
    }
}

/// The `eps` grid is tried in order and stops at the first feasible value: one solve
/// when the first value is feasible, and the same value whatever the thread count.
#[test]
fn eps_grid_stops_at_first_feasible() {
    use netmpc_design::synth::tau_max::best_over_eps;
    let tol = SolverTolerances::default();
    let input = InputSet::Box { u_max: vec![1.0] };
    let sc = chain(2, &[(0.5, 0.1), (1.0, 0.3)], 0.05);
    let cost = CostWeights {
        qc: vec![1.0; 4],
        rc: vec![1.0],
    };
    let spec = DdSpec {
        sc: &sc,
        input: &input,
        cost: &cost,
        tc: 0.05,
        h: 3,
        eps: 1.0,
        delta: 1e-6,
        contain_in: &[],
        xop_fraction: 1.0,
        tol: &tol,
        label: "grid",
    };
    let grid = [10.0, 3.0, 1.0];
    let first = grid
        .iter()
        .position(|&e| {
            let mut s = spec.clone();
            s.eps = e;
            solve_dd(&s).is_ok()
        })
        .expect("some eps of the grid is feasible on this plant");
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let (best, recs) = pool.install(|| best_over_eps(&spec, &grid));
        assert_eq!(best.map(|b| b.eps), Some(grid[first]));
        assert_eq!(recs.len(), first + 1);
    }
}
