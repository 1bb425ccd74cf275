//! Random designs for the property tests of the online solver (`socp_closed_form.rs`,
//! `largest_step.rs`): `n = 3` states, up to 2 inputs and 4 vertices, from a list of
//! numbers in `[-1, 1]` read cyclically.
use netmpc_core::design::{CoreDesign, InputBound};

pub type D = CoreDesign<f64, 3, 2, 4, 4>;

/// A design with `m` inputs, `l` vertices `Phi_j = I + 0.4 R`, `G_j = R'` and no sets,
/// and `P = B'B + 0.5 I` (positive definite) for its sets, all from `vals`.
pub fn vertices_and_p(
    m: usize,
    l: usize,
    vals: &[f64],
    input: InputBound<f64, 2>,
) -> (D, Vec<f64>) {
    let n = 3;
    let mut d = D::new(n, m, l, input).unwrap();
    let mut it = vals.iter().copied().cycle();
    for j in 0..l {
        let phi: Vec<f64> = (0..n * n)
            .map(|q| if q % (n + 1) == 0 { 1.0 } else { 0.0 } + 0.4 * it.next().unwrap())
            .collect();
        let g: Vec<f64> = (0..n * m).map(|_| it.next().unwrap()).collect();
        d.set_vertex(j, &phi, &g).unwrap();
    }
    let b: Vec<f64> = (0..n * n).map(|_| it.next().unwrap()).collect();
    let mut p = vec![0.0; n * n];
    for r in 0..n {
        for c in 0..n {
            p[r * n + c] = (0..n).map(|k| b[k * n + r] * b[k * n + c]).sum::<f64>()
                + if r == c { 0.5 } else { 0.0 };
        }
    }
    (d, p)
}
