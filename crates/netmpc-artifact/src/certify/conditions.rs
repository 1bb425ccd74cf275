//! Conditions (21)-(24) and `T_sup` (paper section 4; docs/theory.md §1, "Conventions", and §4, "Conditions (21)-(24) and T_sup").
use super::coords::Scaled;
use super::eig::image_gauge_sq;
use super::report::{CertifySettings, Check};
use super::rigorous::prove_pd;
use super::sequence::{BoundedScaled, FamilyScaled};
use crate::artifact::{DesignArtifact, FamilyId};
use crate::matrix::Mat;

/// A smaller index counts as a better `T_sup` only when it contains the images with at
/// least this margin (so that rounding in the synthesis is not reported as an error).
pub const TSUP_MINIMALITY_SLACK: f64 = 1e-6;

/// Worst gauge^2 of `A_j E(P_0^F)` in `E(P_k)` of `target`, over j and both families.
fn tsup_gauge(target: &FamilyScaled, k: usize, fams: [&FamilyScaled; 2], sc: &Scaled) -> f64 {
    let Some(lt) = &target.l[k] else {
        return f64::NAN;
    };
    let mut g = f64::NEG_INFINITY;
    for f in fams {
        let Some(l0) = &f.l[0] else { return f64::NAN };
        for a in &sc.a {
            let v = image_gauge_sq(lt, a, l0).unwrap_or(f64::NAN);
            if v.is_nan() {
                return f64::NAN;
            }
            g = g.max(v);
        }
    }
    g
}

pub fn check_conditions(
    art: &DesignArtifact,
    dd: &FamilyScaled,
    iod: &FamilyScaled,
    sc: &Scaled,
    st: &CertifySettings,
) -> Vec<Check> {
    let tol = st.tol;
    let n = sc.n;
    let mut out = Vec::new();
    // (21): T_0^DD inside T_N^IOD.
    let nn = iod.steps();
    let g21 = match (&iod.l[nn], &dd.l[0]) {
        (Some(li), Some(ld)) => image_gauge_sq(li, &Mat::identity(n, n), ld).unwrap_or(f64::NAN),
        _ => f64::NAN,
    };
    let (bdd, biod) = (
        BoundedScaled::new(&art.dd, sc),
        BoundedScaled::new(&art.iod, sc),
    );
    let p21 = biod.p.get(nn).map(|pn| prove_pd(&bdd.p[0].sub(pn)).proved);
    out.push(Check::proved(
        "cond21",
        p21 == Some(true),
        1.0 - g21,
        tol,
        format!("(21) T_0^DD inside T_{nn}^IOD (P_0^DD - P_{nn}^IOD >= 0); margin = 1 - gauge^2"),
    ));
    // (22) / T_sup.
    let ts = &art.t_sup;
    let target = match ts.family {
        FamilyId::Dd => dd,
        FamilyId::Iod => iod,
    };
    let g = tsup_gauge(target, ts.index, [dd, iod], sc);
    let btarget = match ts.family {
        FamilyId::Dd => &bdd,
        FamilyId::Iod => &biod,
    };
    // A_j E(P_0) inside E(P_sup)  <=>  P_0 - A_j' P_sup A_j > 0 (proved strictly).
    let proved22 = btarget.p.get(ts.index).is_some_and(|ps| {
        [&bdd, &biod].iter().all(|f| {
            bdd.a
                .iter()
                .all(|a| prove_pd(&f.p[0].sub(&a.transpose().mul(ps).mul(a))).proved)
        })
    });
    out.push(Check::proved(
        "cond22.tsup",
        proved22,
        1.0 - g,
        tol,
        format!(
            "(22) A_j T_0^F inside T_sup = T_{}^{} for every vertex j and both families F (A_j W_0^F A_j' <= W_tsup); margin = 1 - worst gauge^2",
            ts.index,
            ts.family.as_str().to_uppercase()
        ),
    ));
    // Minimality within its family.
    let smaller: Vec<(usize, f64)> = (0..ts.index)
        .map(|k| (k, tsup_gauge(target, k, [dd, iod], sc)))
        .collect();
    let better = smaller
        .iter()
        .find(|(_, g)| 1.0 - g >= TSUP_MINIMALITY_SLACK)
        .map(|x| x.0);
    let m = smaller
        .iter()
        .map(|(_, g)| g - 1.0 + TSUP_MINIMALITY_SLACK)
        .fold(f64::INFINITY, f64::min);
    let m = if m.is_finite() { m } else { 1.0 };
    out.push(Check::certified(
        "cond22.tsup.minimal",
        better.is_none(),
        m,
        match better {
            None => format!(
                "no smaller index of the {} family contains every A_j T_0^F (margin = min over smaller indices of gauge^2 - 1 + slack; index {} is {})",
                ts.family.as_str(),
                ts.index,
                if ts.index == 0 { "the first" } else { "minimal" }
            ),
            Some(k) => format!(
                "T_{k}^{} already contains every A_j T_0^F (slack >= {TSUP_MINIMALITY_SLACK:e}): t_sup.index {} is not the smallest",
                ts.family.as_str().to_uppercase(),
                ts.index
            ),
        },
    ));
    // (23), (24).
    let net = &art.model.network;
    out.push(Check::certified(
        "cond23",
        net.tau_c_max <= art.tau_max,
        art.tau_max as f64 - net.tau_c_max as f64,
        format!(
            "(23) tau_c_max = {} <= tau_max = {}",
            net.tau_c_max, art.tau_max
        ),
    ));
    out.push(Check::certified(
        "cond24",
        2 * art.tau_max as u64 <= net.mati as u64,
        net.mati as f64 - 2.0 * art.tau_max as f64,
        format!(
            "(24) 2 tau_max = {} <= mati = {}",
            2 * art.tau_max as u64,
            net.mati
        ),
    ));
    out.push(Check::certified(
        "dd.delay_bound",
        art.dd.delay_bound == art.tau_max,
        art.dd.delay_bound as f64 - art.tau_max as f64,
        format!(
            "dd.delay_bound = {} equals tau_max = {}",
            art.dd.delay_bound, art.tau_max
        ),
    ));
    out
}
