//! Conditions (21)-(24) and `T_sup` (docs/theory.md §6, "Online phase"), evaluated on the scaled sets.
use super::linalg::{inv_spd, logdet_spd, min_eig};
use super::scaling::Scaled;
use crate::artifact::FamilyId;
use crate::matrix::Mat;

/// Margin of (21) `T_0^DD ⊆ T_N^IOD`: `lambda_min(P_0^DD - P_N^IOD)` relative to
/// `||P_0^DD||` (scaled). `>= 0` means it holds.
pub fn cond21_margin(w0_dd: &Mat, wn_iod: &Mat) -> f64 {
    match (inv_spd(w0_dd), inv_spd(wn_iod)) {
        (Some(p0), Some(pn)) => {
            let d = &p0 - &pn;
            min_eig(&d) / p0.norm().max(1e-300)
        }
        _ => f64::NEG_INFINITY,
    }
}

/// Whether `E(W_big)` contains `A_j E(W_small)` for every `j`: margin
/// `lambda_min(W_big - A_j W_small A_j')` relative to `||W_big||`.
pub fn image_margin(sc: &Scaled, w_small: &Mat, w_big: &Mat) -> f64 {
    sc.a.iter()
        .map(|a| {
            let img = a * w_small * a.transpose();
            min_eig(&(w_big - img)) / w_big.norm().max(1e-300)
        })
        .fold(f64::INFINITY, f64::min)
}

/// `T_sup` (condition (22)): the stored set of smallest index (ties: smaller volume)
/// containing every zero-input image `A_j T_0^F`, both families. Returns
/// `(family, index, margin)` or `None` when no stored set does.
pub fn t_sup(sc: &Scaled, dd: &[Mat], iod: &[Mat]) -> Option<(FamilyId, usize, f64)> {
    let n = dd.len().max(iod.len());
    for k in 0..n {
        let mut cands = Vec::new();
        for (fid, sets) in [(FamilyId::Dd, dd), (FamilyId::Iod, iod)] {
            if let Some(wk) = sets.get(k) {
                let m = image_margin(sc, &dd[0], wk).min(image_margin(sc, &iod[0], wk));
                if m >= 0.0 {
                    cands.push((fid, k, m, logdet_spd(wk)));
                }
            }
        }
        if let Some(best) = cands.into_iter().min_by(|a, b| a.3.total_cmp(&b.3)) {
            return Some((best.0, best.1, best.2));
        }
    }
    None
}
