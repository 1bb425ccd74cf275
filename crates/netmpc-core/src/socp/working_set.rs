//! Constraint generation over the vertices (see the parent module's docs, "Working set").
//!
//! The reduced QCQP `min sigma` s.t. `q_j(u) <= sigma`, `q_j(u) <= c_j^2` (`j = 1..l`),
//! `u in U` has `m + 1` unknowns, so at its optimum only a few of the `l` vertices are
//! active (generically at most `m + 1` epigraph rows). The interior-point iteration is
//! therefore run on a *working set* `W` of vertices first: the problem restricted to `W` is
//! a relaxation of the full one (fewer constraints), so its optimum `(u*, sigma_W)` is
//! optimal for the full problem as soon as every other vertex satisfies
//! `q_j(u*) <= sigma_W` and `q_j(u*) < c_j^2` at `u*`: the multipliers of the other rows
//! are then zero, and the gap and dual residual of the restricted solve are those of the
//! full problem. Vertices that violate either are added and the restricted problem is
//! solved again from the same strictly feasible start (at most `l` rounds; the last one is
//! the full problem). `W` starts with the vertices of largest `q_j` at the start point.
//! With box inputs and [`SocpSettings::closed_form`], the first round (one vertex) is
//! solved exactly instead ([`super::box_qp`]), and the interior-point rounds start, if
//! needed at all, with the vertices its minimiser does not cover.
//!
//! The rows of `W` are moved to the front of the workspace (`swap_vertex`), so every
//! kernel keeps walking `0..|W|` contiguously.
// Dense kernels index several arrays over runtime dimensions, and `!(a <= b)` is used on
// purpose so that NaN counts as a failure.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]
use super::box_qp::box_minimiser;
use super::kernels::{qmax, qval};
use super::mehrotra::pd_solve;
use super::*;

/// Initial working-set size: the one vertex of largest `q_j` at the start point. Measured
/// on the robot fixture (callgrind, `bench-online`, 2026-12-22): a start with 1, 2, 3, 4
/// and 6 vertices took 21.3k, 24.0k, 27.2k, 30.1k and 35.9k instructions per controller
/// step (the full problem: 57.6k); restricted problems this small converge in a few
/// iterations, and the violated vertices are added in few rounds.
fn initial_size(l: usize) -> usize {
    l.min(1)
}

/// Exchange vertices `i` and `j` in every per-vertex array of the workspace.
fn swap_vertex<T: Float, const NX: usize, const NU: usize, const NV: usize>(
    ws: &mut SocpWorkspace<T, NX, NU, NV>,
    i: usize,
    j: usize,
) {
    if i != j {
        ws.r.swap(i, j);
        ws.a.swap(i, j);
        ws.mm.swap(i, j);
    }
}

/// Move the `k` vertices of largest `q_j(u)` to the front (selection; ties keep order).
fn select_front<T: Float, const NX: usize, const NU: usize, const NV: usize>(
    ws: &mut SocpWorkspace<T, NX, NU, NV>,
    m: usize,
    l: usize,
    k: usize,
    u: &[T; NU],
) {
    for pos in 0..k {
        let mut best = pos;
        let mut qb = qval(ws, pos, m, u);
        for j in pos + 1..l {
            let q = qval(ws, j, m, u);
            if q > qb {
                best = j;
                qb = q;
            }
        }
        swap_vertex(ws, pos, best);
    }
}

/// [`pd_solve`] with constraint generation over the vertices (module docs). Returns the
/// exit of the last restricted solve with the iterations of all rounds; the gap includes
/// the (tolerated) excess of the vertices outside the working set. A status that is not
/// accepted ends the rounds (the caller then solves the full problem another way).
pub(super) fn pd_solve_working_set<
    T: Float,
    const NX: usize,
    const NU: usize,
    const NV: usize,
    const MC: usize,
    const NC: usize,
>(
    ws: &mut SocpWorkspace<T, NX, NU, NV>,
    input: &InputBound<T, NU>,
    dims: Dims<MC, NC>,
    st: &SocpSettings<T>,
    u0: [T; NU],
) -> IpmExit<T, NU> {
    let (m, l) = (dims.m(), dims.l::<NV>());
    let mut lw = initial_size(l);
    select_front(ws, m, l, lw, &u0);
    if st.closed_form && lw == 1 {
        match closed_form_round(ws, input, dims, st.tol_abs) {
            ClosedForm::Optimal(u, excess, kkt) => {
                return IpmExit {
                    status: SocpStatus::Solved,
                    u,
                    iterations: 0,
                    gap: excess,
                    dual_residual: kkt,
                }
            }
            ClosedForm::Violated(next) => lw = next,
            ClosedForm::Skipped => {}
        }
    }
    let mut iterations = 0u32;
    loop {
        let budget = SocpSettings {
            max_iter: st.max_iter.saturating_sub(iterations),
            ..*st
        };
        let sub = Dims { l: lw, ..dims };
        let mut e = pd_solve(ws, input, sub, &budget, u0);
        e.iterations += iterations;
        iterations = e.iterations;
        if !e.status.is_accepted() || lw == l {
            return e;
        }
        // sigma_W at u* (an accepted iterate: every q_j of W is finite there), and the
        // vertices outside W that it does not cover
        let sig = qmax(ws, lw, m, &e.u);
        let (next, excess) = admit_violators(ws, dims, lw, &e.u, sig, st.tol_abs);
        if next == lw {
            e.gap = e.gap + excess;
            return e;
        }
        lw = next;
    }
}

/// The exact first round ([`box_minimiser`]): `u*` minimises `q_0` over the box. If it
/// meets vertex 0's cap and no other vertex exceeds `q_0(u*)`, it is the optimum of the
/// full problem ([`ClosedForm::Optimal`]); else the vertices it does not cover are moved
/// behind vertex 0 and the interior-point rounds start with them
/// ([`ClosedForm::Violated`]). [`ClosedForm::Skipped`] for a ball, or when
/// [`box_minimiser`] declines (a singular `Q_0`, too many inputs, round-off). The caps are
/// tested on the expanded `q_j` here without a margin; the solver's final check in the
/// original form decides, and a closed-form result that fails it is solved again with
/// the round iterated (`solve_reduced` in the parent module).
fn closed_form_round<
    T: Float,
    const NX: usize,
    const NU: usize,
    const NV: usize,
    const MC: usize,
    const NC: usize,
>(
    ws: &mut SocpWorkspace<T, NX, NU, NV>,
    input: &InputBound<T, NU>,
    dims: Dims<MC, NC>,
    tol_abs: T,
) -> ClosedForm<T, NU> {
    let InputBound::Box { u_max } = input else {
        return ClosedForm::Skipped;
    };
    let (m, l) = (dims.m(), dims.l::<NV>());
    if l == 0 {
        return ClosedForm::Skipped;
    }
    let Some((u, kkt)) = box_minimiser(&ws.r[0].q, &ws.r[0].beta, u_max, m) else {
        return ClosedForm::Skipped;
    };
    let sig = qval(ws, 0, m, &u);
    if !sig.is_finite() || (dims.capped && !(sig < ws.r[0].c2)) {
        return ClosedForm::Skipped;
    }
    let (next, excess) = admit_violators(ws, dims, 1, &u, sig, tol_abs);
    if next == 1 {
        ClosedForm::Optimal(u, excess, kkt)
    } else {
        ClosedForm::Violated(next)
    }
}

/// What the exact first round found ([`closed_form_round`]).
enum ClosedForm<T, const NU: usize> {
    /// The optimum, with the tolerated excess of the other vertices (the gap) and the KKT
    /// residual of the one-vertex problem (the dual residual).
    Optimal([T; NU], T, T),
    /// The working set to iterate on (vertex 0 and the vertices it does not cover).
    Violated(usize),
    Skipped,
}

/// Move the vertices `j >= lw` that `u` (with `sigma_W = sig`) does not cover behind the
/// working set: `q_j(u) > sig` beyond round-off (`max(tol_abs, 4 eps sig)`), or, when
/// capped, `q_j(u) >= c_j^2`. Returns the new working-set size and the largest tolerated
/// excess `q_j(u) - sig` of the others. Only round-off is tolerated: a vertex above
/// `sigma_W` would be active at the optimum of the full problem.
fn admit_violators<
    T: Float,
    const NX: usize,
    const NU: usize,
    const NV: usize,
    const MC: usize,
    const NC: usize,
>(
    ws: &mut SocpWorkspace<T, NX, NU, NV>,
    dims: Dims<MC, NC>,
    lw: usize,
    u: &[T; NU],
    sig: T,
    tol_abs: T,
) -> (usize, T) {
    let (m, l) = (dims.m(), dims.l::<NV>());
    let four = T::from(4.0).unwrap_or(T::one());
    let tol = tol_abs.max(four * T::epsilon() * sig);
    let mut excess = T::zero();
    let mut next = lw;
    for j in lw..l {
        let q = qval(ws, j, m, u);
        let over = q - sig;
        let violates = !(over <= tol) || (dims.capped && !(q < ws.r[j].c2));
        if violates {
            swap_vertex(ws, next, j);
            next += 1;
        } else if over > excess {
            excess = over;
        }
    }
    (next, excess)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn initial_size_is_bounded_by_the_vertex_count() {
        assert_eq!(initial_size(16), 1);
        assert_eq!(initial_size(1), 1);
        assert_eq!(initial_size(0), 0);
    }
}
