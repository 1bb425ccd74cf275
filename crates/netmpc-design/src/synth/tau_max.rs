//! `tau_max` search (paper "iteratively solving (10)-(11)"; docs/theory.md §2, "Terminal laws"): the largest
//! integer `h` for which the DD synthesis is feasible for some `eps` of a small grid,
//! capped by (23) `tau_c_max <= h` and (24) `2 h <= mati`. Feasibility is searched from
//! the cap downwards by bisection; the `eps` grid of each `h` is
//! tried in order (see [`best_over_eps`]).
use super::terminal_dd::{solve_dd, DdSolution, DdSpec};
use crate::artifact::SolveRecord;

/// The first feasible DD solution over the `eps` grid at `h`, in the grid's order, and
/// the solve records of every value tried.
///
/// The grid is solved one value at a time and stops at the first feasible value (the
/// default grid lists the values most often feasible first). The result does not depend
/// on the number of worker threads; the parallelism of the design is across its branches
/// (`tau_max` search and IOD family), which already occupy the cores, so solving a second
/// `eps` alongside only cost a solve whose result was thrown away.
pub fn best_over_eps(base: &DdSpec, eps_grid: &[f64]) -> (Option<DdSolution>, Vec<SolveRecord>) {
    let mut recs = Vec::new();
    for &eps in eps_grid {
        let mut s = base.clone();
        s.eps = eps;
        match solve_dd(&s) {
            Ok(sol) => {
                recs.push(sol.record.clone());
                return (Some(sol), recs);
            }
            Err((_, rec)) => recs.push(rec),
        }
    }
    (None, recs)
}

/// Outcome of the search.
pub struct TauMaxSearch {
    /// Largest feasible `h` in `[lo, hi]` with its best solution, if any.
    pub best: Option<DdSolution>,
    /// Largest feasible `h` found below `lo` when none in `[lo, hi]` is (for the error).
    pub solves: Vec<SolveRecord>,
    /// `(h, feasible)` for every tested `h`.
    pub tested: Vec<(u32, bool)>,
}

/// Bisection for the largest feasible `h` in `[lo, hi]` (feasibility is monotone in `h`:
/// a functional for `h` is one for every smaller delay bound).
pub fn search(
    base: &DdSpec,
    eps_grid: &[f64],
    lo: u32,
    hi: u32,
    on_test: &(dyn Fn(u32, bool) + Sync),
) -> TauMaxSearch {
    let mut solves = Vec::new();
    let mut tested = Vec::new();
    let mut test = |h: u32, solves: &mut Vec<SolveRecord>| {
        let mut s = base.clone();
        s.h = h;
        let (b, r) = best_over_eps(&s, eps_grid);
        solves.extend(r);
        tested.push((h, b.is_some()));
        on_test(h, b.is_some());
        b
    };
    // The cap first: on many plants it is feasible and the search ends at once.
    if let Some(b) = test(hi, &mut solves) {
        return TauMaxSearch {
            best: Some(b),
            solves,
            tested,
        };
    }
    let mut best = None;
    let (mut l, mut u) = (lo, hi); // u infeasible
    if l < u {
        if let Some(b) = test(l, &mut solves) {
            best = Some(b);
            while u - l > 1 {
                let mid = l + (u - l) / 2;
                match test(mid, &mut solves) {
                    Some(b) => {
                        best = Some(b);
                        l = mid;
                    }
                    None => u = mid,
                }
            }
        }
    }
    TauMaxSearch {
        best,
        solves,
        tested,
    }
}
