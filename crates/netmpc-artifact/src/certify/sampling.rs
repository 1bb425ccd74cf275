//! Sampled checks (status `empirical`, or `violated` when a counterexample is found):
//! one-step feasibility on ellipsoid boundaries, and closed-loop simulations of the
//! terminal laws under random delays and random vertex sequences.
//!
//! Orientation: with the lower Cholesky factor `P = L L'`, `x'Px = ||L'x||^2`; a point of
//! the boundary of `E(P)` is `x = L^-T z` with `||z|| = 1`, and the gauge of `y` in
//! `E(P_{i-1})` is `||L_{i-1}' y||` (docs/theory.md writes `||L_{i-1} y||` with `P = L'L`).
use super::coords::Scaled;
use super::eig::solve_lower_t;
use super::report::{CertifySettings, Check};
use super::sequence::FamilyScaled;
use super::terminal::TerminalLyap;
use crate::artifact::{DesignArtifact, FamilyId};
use crate::matrix::Mat;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// A standard normal sample (Box-Muller).
fn normal(rng: &mut StdRng) -> f64 {
    let u1: f64 = rng.random::<f64>().max(f64::MIN_POSITIVE);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// A point uniform on the unit sphere of R^n (column vector).
pub fn unit_sphere(rng: &mut StdRng, n: usize) -> Mat {
    loop {
        let z = Mat::from_fn(n, 1, |_, _| normal(rng));
        let r = z.norm();
        if r > 1e-12 {
            return z / r;
        }
    }
}

/// Seed of one (family, step) stream, so results do not depend on evaluation order.
fn stream_seed(seed: u64, fam: FamilyId, step: usize) -> u64 {
    seed ^ ((fam as u64 + 1) << 56) ^ (step as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
}

/// Sampled one-step feasibility: for `x` on the boundary of `T_i` and `u = K_i x`,
/// `u ∈ U` and `||L_{i-1}'(A_j x + B_j u)|| <= 1 - r_{i-1,j}` for every vertex.
pub fn check_boundary(fs: &FamilyScaled, sc: &Scaled, st: &CertifySettings) -> Vec<Check> {
    let fam = fs.id.as_str();
    let mut out = Vec::new();
    let k_samples = st.boundary_samples;
    if k_samples == 0 {
        return out;
    }
    for i in 1..fs.p.len() {
        if fs.repeated_step(i) {
            continue;
        }
        let (Some(lp), Some(li)) = (&fs.l[i - 1], &fs.l[i]) else {
            continue;
        };
        let Some(lit) = solve_lower_t(li, &Mat::identity(sc.n, sc.n)) else {
            continue;
        };
        let lpt = lp.transpose();
        let mut rng = StdRng::seed_from_u64(stream_seed(st.seed, fs.id, i));
        let mut worst = (f64::INFINITY, "");
        let mut bad = 0usize;
        for _ in 0..k_samples {
            let x = &lit * unit_sphere(&mut rng, sc.n);
            let u = &fs.k[i] * &x;
            let us: Vec<f64> = u.iter().copied().collect();
            let su = 1.0 - sc.input.ratio(&us);
            let mut s = su;
            let mut what = "input";
            for j in 0..sc.a.len() {
                let y = &sc.a[j] * &x + &sc.b[j] * &u;
                let sj = 1.0 - fs.radii[i - 1][j] - (&lpt * y).norm();
                if sj < s {
                    s = sj;
                    what = "target";
                }
            }
            if s < -st.tol {
                bad += 1;
            }
            if s < worst.0 {
                worst = (s, what);
            }
        }
        out.push(Check::empirical(
            format!("{fam}.sampled.step{i}"),
            bad == 0,
            worst.0,
            format!(
                "{k_samples} points x on the boundary of T_{i}, u = K_{i} x: u in U and ||L_{}'(A_j x + B_j u)|| <= 1 - r_{{{},j}} for every j; {bad} failures; worst slack {:.3e} ({})",
                i - 1, i - 1, worst.0, worst.1
            ),
        ));
    }
    out
}

/// Closed-loop simulation of the terminal law `x(t+1) = A(t) x(t) + B(t) K x(t - tau(t))`
/// from constant histories on the boundary of `T_0`, with a random vertex and a random
/// delay `tau(t) <= h` at every step. Counts exits from the certified ellipsoid
/// (a counterexample), input violations (a counterexample), and exits from `T_0`
/// (reported only: invariance of `T_0` itself is not claimed).
pub fn check_terminal_sim(
    art: &DesignArtifact,
    id: FamilyId,
    lyap: &TerminalLyap,
    st: &CertifySettings,
) -> Check {
    let f = art.family(id);
    let n = f.sets[0].nrows();
    let runs = (st.boundary_samples / 10).max(1);
    let h = lyap
        .h
        .unwrap_or(f.delay_bound.max(art.model.network.mati.saturating_sub(1)));
    let mut rng = StdRng::seed_from_u64(stream_seed(st.seed, id, usize::MAX >> 8));
    let name = format!("{}.terminal.sampled", id.as_str());
    let Some(l0) = super::eig::chol(&f.sets[0]) else {
        return Check::empirical(name, false, -1.0, "T_0 is not positive definite".into());
    };
    let Some(l0t) = solve_lower_t(&l0, &Mat::identity(n, n)) else {
        return Check::empirical(name, false, -1.0, "T_0 is singular".into());
    };
    let verts = &art.model.vertices;
    let quad = |m: &Mat, x: &Mat| (x.transpose() * m * x)[(0, 0)];
    // The LK functional over the stored window: with x(t - m), y(t - m) = x(t-m+1) - x(t-m),
    // V = x'Px + sum_{m=1..h} x(t-m)'S x(t-m) + h sum_{m=1..h} (h - m + 1) y(t-m)'R y(t-m).
    let lk_v = |hist: &[Mat]| -> f64 {
        let len = hist.len();
        let xt = &hist[len - 1];
        let mut v = quad(&lyap.p, xt);
        if let Some((s, r)) = &lyap.lk_sr {
            let hh = h as usize;
            for mm in 1..=hh.min(len - 1) {
                let xm = &hist[len - 1 - mm];
                let ym = &hist[len - mm] - xm;
                v += quad(s, xm) + (h as f64) * ((hh - mm + 1) as f64) * quad(r, &ym);
            }
        }
        v
    };
    let mut v_increases = 0usize;
    let (mut exits_p, mut exits_t0, mut exits_u) = (0usize, 0usize, 0usize);
    let mut worst = f64::INFINITY;
    for _ in 0..runs {
        let x0 = &l0t * unit_sphere(&mut rng, n);
        let mut hist: Vec<Mat> = vec![x0.clone(); h as usize + 1];
        let (mut left_p, mut left_t0, mut left_u) = (false, false, false);
        let mut v_prev = lk_v(&hist);
        for t in 0..st.sim_steps {
            let t: usize = t;
            let tau = rng.random_range(0..=h as usize);
            let j = rng.random_range(0..verts.len());
            let xt = &hist[hist.len() - 1];
            let xd = &hist[hist.len() - 1 - tau];
            let u = &f.gain * xd;
            let us: Vec<f64> = u.iter().copied().collect();
            if art.model.input.ratio(&us) > 1.0 + st.tol {
                left_u = true;
            }
            let xn = &verts[j].phi * xt + &verts[j].g * &u;
            let vp = (xn.transpose() * &lyap.p * &xn)[(0, 0)];
            let v0 = (xn.transpose() * &f.sets[0] * &xn)[(0, 0)];
            worst = worst.min(1.0 - vp);
            left_p |= vp > 1.0 + st.tol;
            left_t0 |= v0 > 1.0 + st.tol;
            hist.push(xn);
            if hist.len() > h as usize + 1 {
                hist.remove(0);
            }
            if lyap.lk_sr.is_some() {
                let v = lk_v(&hist);
                if v > v_prev * (1.0 + 1e-9) + 1e-300 && t + 1 < st.sim_steps {
                    v_increases += 1;
                }
                v_prev = v;
            }
        }
        exits_p += left_p as usize;
        exits_t0 += left_t0 as usize;
        exits_u += left_u as usize;
    }
    let lk = if lyap.lk_sr.is_some() {
        format!(", {v_increases} steps where the LK functional V increased")
    } else {
        String::new()
    };
    Check::empirical(
        name,
        exits_p == 0 && exits_u == 0 && v_increases == 0,
        worst,
        format!(
            "{runs} runs x {} steps from constant histories on the boundary of T_0, random vertex and delay in [0, {h}] each step: {exits_p} left the certified ellipsoid, {exits_u} violated U{lk}, {exits_t0} left T_0 (invariance of T_0 itself is not claimed); margin = 1 - max x'Px",
            st.sim_steps
        ),
    )
}
