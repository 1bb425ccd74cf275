//! Terminal laws and sets (paper 3.1, (10)-(11) and (14)-(15); docs/theory.md §2, "Terminal laws"), re-built
//! from the raw SDP variables stored in `terminal.certificate`, in scaled coordinates.
//!
//! The guaranteed-cost rows `[M, C'; C, -I] < 0` are **not** re-checked: the artifact does
//! not record the cost weights. What is checked is the descriptor LMI `M < 0` alone,
//! which they imply (Schur complement: `M + C'C < 0`), and which alone already gives
//! `dV < 0` along the delayed closed loop; the cost bound itself is not claimed.
use super::coords::Scaled;
use super::eig::{chol, image_gauge_sq, inv_from_chol, nd_margin, psd_margin};
use super::eig::{rel_diff, sym};
use super::report::{CertifySettings, Check};
use super::rigorous::{prove_pd, Bounded};
use super::sequence::prove_input;
use crate::artifact::{ClaimStatus, DesignArtifact, FamilyId, FamilyRecord, TerminalCertificate};
use crate::matrix::Mat;

/// The terminal Lyapunov data recovered from a certificate, in original coordinates,
/// for the closed-loop simulation.
pub struct TerminalLyap {
    /// The shape whose ellipsoid the certificate keeps the state in.
    pub p: Mat,
    /// Largest delay the certificate covers (`None`: any delay).
    pub h: Option<u32>,
    /// Descriptor LK matrices `(S, R)` (original coordinates) of
    /// `V = x'Px + sum x'Sx + h sum sum y'Ry`; `None` for Razumikhin (`V = x'Px`).
    pub lk_sr: Option<(Mat, Mat)>,
}

fn put(m: &mut Mat, r: usize, c: usize, b: &Mat) {
    m.view_mut((r, c), b.shape()).copy_from(b);
}

fn shape_ok(m: &Mat, r: usize, c: usize) -> bool {
    m.nrows() == r && m.ncols() == c && m.iter().all(|v| v.is_finite())
}

/// Discrete descriptor LK LMI (docs/theory.md §2, "Terminal laws") of one vertex, `4n x 4n`, scaled
/// coordinates. `aj = A_hat_j - I`.
#[allow(clippy::too_many_arguments)]
pub fn descriptor_lmi(
    aj: &Mat,
    bj: &Mat,
    h: u32,
    eps: f64,
    q: &Mat,
    pb: &Mat,
    sb: &Mat,
    rb: &Mat,
    s12b: &Mat,
    y: &Mat,
) -> Mat {
    let n = q.nrows();
    let z = Mat::zeros(n, n);
    let by = bj * y;
    let qt = q.transpose();
    let m11 = aj * q + &qt * aj.transpose() + sb - rb;
    let m12 = pb - q + &qt * aj.transpose() * eps;
    let m13 = s12b.clone();
    let m14 = rb - s12b + &by;
    let m22 = -(q + &qt) * eps + pb + rb * (h as f64 * h as f64);
    let m24 = &by * eps;
    let m33 = -(sb + rb);
    let m34 = rb - s12b.transpose();
    let m44 = -rb * 2.0 + s12b + s12b.transpose();
    let blocks = [
        [&m11, &m12, &m13, &m14],
        [&m12.transpose(), &m22, &z, &m24],
        [&m13.transpose(), &z, &m33, &m34],
        [&m14.transpose(), &m24.transpose(), &m34.transpose(), &m44],
    ];
    let mut m = Mat::zeros(4 * n, 4 * n);
    for (r, row) in blocks.iter().enumerate() {
        for (c, b) in row.iter().enumerate() {
            put(&mut m, r * n, c * n, b);
        }
    }
    m
}

/// [`descriptor_lmi`] with a rounding-error bound ([`Bounded`]); `aj = A_hat_j - I` and
/// `bj` bounded, the certificate variables exact.
#[allow(clippy::too_many_arguments)]
fn descriptor_lmi_bounded(
    aj: &Bounded,
    bj: &Bounded,
    h: u32,
    eps: f64,
    q: &Bounded,
    pb: &Bounded,
    sb: &Bounded,
    rb: &Bounded,
    s12b: &Bounded,
    y: &Bounded,
) -> Bounded {
    let n = q.v.nrows();
    let z = Bounded::exact(&Mat::zeros(n, n));
    let by = bj.mul(y);
    let qt = q.transpose();
    let ajt = aj.transpose();
    let hh = h as f64 * h as f64;
    let m11 = aj.mul(q).add(&qt.mul(&ajt)).add(sb).sub(rb);
    let m12 = pb.sub(q).add(&qt.mul(&ajt).scale(eps));
    let m13 = s12b.clone();
    let m14 = rb.sub(s12b).add(&by);
    let m22 = pb.sub(&q.add(&qt).scale(eps)).add(&rb.scale(hh));
    let m24 = by.scale(eps);
    let m33 = sb.add(rb).scale(-1.0);
    let m34 = rb.sub(&s12b.transpose());
    let m44 = s12b.add(&s12b.transpose()).sub(&rb.scale(2.0));
    let t = |b: &Bounded| b.transpose();
    Bounded::blocks(&[
        vec![m11, m12.clone(), m13.clone(), m14.clone()],
        vec![t(&m12), m22, z.clone(), m24.clone()],
        vec![t(&m13), z, m33, m34.clone()],
        vec![t(&m14), t(&m24), t(&m34), m44],
    ])
}

/// The symmetric part of stored data (one rounding per entry).
fn bsym(m: &Mat) -> Bounded {
    Bounded::rounded(sym(m), 1)
}

/// The invariance statement `{pre}.invariance` of a terminal, built from its parts
/// `{pre}.{part}` already in `out`: proved when every part is certified, failed when any part
/// is violated; `margins` are the parts' margins (the statement's margin is their minimum).
fn invariance_check(
    out: &[Check],
    pre: &str,
    parts: [&str; 5],
    margins: [f64; 5],
    tol: f64,
    detail: String,
) -> Check {
    let names = parts.map(|x| format!("{pre}.{x}"));
    let parts: Vec<&Check> = out.iter().filter(|c| names.contains(&c.name)).collect();
    let all_proved = parts.iter().all(|c| c.status == ClaimStatus::Certified);
    let all_hold = parts.iter().all(|c| c.status != ClaimStatus::Violated);
    let mn = margins.into_iter().fold(f64::INFINITY, f64::min);
    Check::proved(
        format!("{pre}.invariance"),
        all_proved,
        if all_hold { mn.max(-tol) } else { mn.min(-1.0) },
        tol,
        detail,
    )
}

/// Razumikhin/Halanay LMI of one vertex (docs/theory.md §2, "Terminal laws", IOD (14)-(15) made
/// well-posed): `[lam(1-al) Q, 0, Q A'; 0, lam al Q, Y'B'; A Q, B Y, Q]`, `3n x 3n`.
pub fn razumikhin_lmi(a: &Mat, b: &Mat, lambda: f64, alpha: f64, q: &Mat, y: &Mat) -> Mat {
    let n = q.nrows();
    let mut m = Mat::zeros(3 * n, 3 * n);
    let aq = a * q;
    let by = b * y;
    put(&mut m, 0, 0, &(q * (lambda * (1.0 - alpha))));
    put(&mut m, n, n, &(q * (lambda * alpha)));
    put(&mut m, 2 * n, 2 * n, q);
    put(&mut m, 2 * n, 0, &aq);
    put(&mut m, 0, 2 * n, &aq.transpose());
    put(&mut m, 2 * n, n, &by);
    put(&mut m, n, 2 * n, &by.transpose());
    m
}

/// Worst (smallest) value and its index.
fn worst(v: &[f64]) -> (f64, usize) {
    v.iter()
        .enumerate()
        .fold((f64::INFINITY, 0), |(bm, bj), (j, &x)| {
            if x < bm || x.is_nan() {
                (x, j)
            } else {
                (bm, bj)
            }
        })
}

/// Re-check the terminal certificate of family `id`. Returns the checks and, when the
/// certificate is usable, the Lyapunov data for the simulation.
pub fn check_terminal(
    art: &DesignArtifact,
    id: FamilyId,
    sc: &Scaled,
    st: &CertifySettings,
) -> (Vec<Check>, Option<TerminalLyap>) {
    let f = art.family(id);
    let pre = format!("{}.terminal", id.as_str());
    let mut out = Vec::new();
    let tol = st.tol;
    let n = sc.n;
    let m = sc.m;
    let p0_hat = sc.shape(&f.sets[0]);
    let l0 = chol(&p0_hat);
    match &f.terminal.certificate {
        TerminalCertificate::DescriptorLk {
            h,
            eps,
            q,
            pb,
            sb,
            rb,
            s12b,
            y,
        } => {
            let dims = [q, pb, sb, rb, s12b].iter().all(|x| shape_ok(x, n, n))
                && shape_ok(y, m, n)
                && eps.is_finite();
            if !dims {
                out.push(Check::certified(
                    format!("{pre}.certificate"),
                    false,
                    -1.0,
                    format!("descriptor certificate: every matrix must be finite, Q, Pb, Sb, Rb, S12b {n}x{n} and Y {m}x{n}"),
                ));
                return (out, None);
            }
            let (pb, sb, rb) = (sym(pb), sym(sb), sym(rb));
            let qinv = match q.clone().try_inverse() {
                Some(qi) if qi.iter().all(|v| v.is_finite()) => qi,
                _ => {
                    out.push(Check::certified(
                        format!("{pre}.certificate"),
                        false,
                        -1.0,
                        "descriptor certificate: Q is singular".into(),
                    ));
                    return (out, None);
                }
            };
            // Delay covered.
            let need = required_delay(art, id, f);
            out.push(Check::certified(
                format!("{pre}.delay"),
                *h >= need && *h == f.terminal.delay,
                *h as f64 - need as f64,
                format!("certificate h = {h}, terminal.delay = {}, required >= {need} (family delay_bound{})",
                    f.terminal.delay, if id == FamilyId::Iod { ", mati - 1" } else { "" }),
            ));
            // Vertex LMIs.
            let margins: Vec<f64> = (0..sc.a.len())
                .map(|j| {
                    let aj = &sc.a[j] - Mat::identity(n, n);
                    nd_margin(&descriptor_lmi(
                        &aj, &sc.b[j], *h, *eps, q, &pb, &sb, &rb, s12b, y,
                    ))
                })
                .collect();
            let (lmi, jw) = worst(&margins);
            let (bq, bpb, bsb, brb) = (Bounded::exact(q), bsym(&pb), bsym(&sb), bsym(&rb));
            let (bs12, by) = (Bounded::exact(s12b), Bounded::exact(y));
            let lmi_proved = (0..sc.a.len()).all(|j| {
                let aj = Bounded::rounded(sc.a[j].clone(), 2).sub(&Bounded::identity(n));
                let bj = Bounded::rounded(sc.b[j].clone(), 1);
                let m =
                    descriptor_lmi_bounded(&aj, &bj, *h, *eps, &bq, &bpb, &bsb, &brb, &bs12, &by);
                prove_pd(&m.scale(-1.0)).proved
            });
            out.push(Check::proved(
                format!("{pre}.lmi"),
                lmi_proved,
                lmi,
                0.0,
                format!("descriptor LK LMI (4n x 4n, h = {h}, eps = {eps}) < 0 at all {} vertices; margin = -lambda_max/max|lambda|, worst vertex {jw}; guaranteed-cost rows not re-checked (weights not recorded)", margins.len()),
            ));
            // [Rb S12b; S12b' Rb] >= 0.
            let mut rs = Mat::zeros(2 * n, 2 * n);
            put(&mut rs, 0, 0, &rb);
            put(&mut rs, n, n, &rb);
            put(&mut rs, 0, n, s12b);
            put(&mut rs, n, 0, &s12b.transpose());
            let rsm = psd_margin(&rs);
            out.push(Check::proved(
                format!("{pre}.rs12"),
                prove_pd(&Bounded::block2(&brb, &bs12, &brb)).proved,
                rsm,
                tol,
                "[Rb S12b; S12b' Rb] >= 0 (reciprocal convexity)".into(),
            ));
            // Pb > 0, Sb >= 0.
            let (mp, ms) = (psd_margin(&pb), psd_margin(&sb));
            out.push(Check::proved(
                format!("{pre}.lk_pd"),
                prove_pd(&bpb).proved && prove_pd(&bsb).proved,
                if mp > 0.0 { mp.min(ms) } else { mp.min(-1.0) },
                tol,
                format!("Pb > 0 (margin {mp:.3e}), Sb >= 0 (margin {ms:.3e})"),
            ));
            // Input rows: K E(P) in U with P = Q^-T Pb Q^-1, i.e. Y Pb^-1 Y' bounded.
            let input = match chol(&pb).and_then(|l| inv_from_chol(&l)) {
                Some(pbi) => 1.0 - sc.input_gauge_sq(&(y * pbi * y.transpose())),
                None => f64::NAN,
            };
            out.push(Check::proved(
                format!("{pre}.input"),
                prove_input(&bpb, &by, sc),
                input,
                tol,
                "input rows [ubar_k^2, y_k; y_k', Pb] >= 0 (ball: [r^2 I, Y; Y', Pb] >= 0), checked as 1 - max gauge^2 of K E(P) in U".into(),
            ));
            // Gains.
            let k = sc.gain_back(&(y * &qinv));
            let gm = consistency(st, &f.gain, &k);
            let g0 = consistency(st, &f.gains[0], &f.gain);
            out.push(Check::certified(
                format!("{pre}.gain"),
                gm >= 0.0 && g0 >= 0.0,
                gm.min(g0),
                format!("gain = Y Q^-1 S^-1 and gains[0] = gain, relative tolerance {:e} (margin = rtol - relative difference)", st.consistency_rtol),
            ));
            // LK matrices in original coordinates.
            let qit = qinv.transpose();
            let p_hat = sym(&(&qit * &pb * &qinv));
            let s_hat = sym(&(&qit * &sb * &qinv));
            let r_hat = sym(&(&qit * &rb * &qinv));
            let mut lk = Vec::new();
            for (name, stored, rebuilt) in [
                ("lk_p", &f.terminal.lk_p, &p_hat),
                ("lk_s", &f.terminal.lk_s, &s_hat),
                ("lk_r", &f.terminal.lk_r, &r_hat),
            ] {
                if let Some(sm) = stored {
                    lk.push((name, consistency(st, sm, &sc.shape_back(rebuilt))));
                }
            }
            if let Some(e) = f.terminal.eps {
                let d = (e - eps).abs() / eps.abs().max(f64::MIN_POSITIVE);
                lk.push(("eps", st.consistency_rtol - d));
            }
            if !lk.is_empty() {
                let (mn, _) = worst(&lk.iter().map(|x| x.1).collect::<Vec<_>>());
                let names: Vec<&str> = lk.iter().map(|x| x.0).collect();
                out.push(Check::certified(
                    format!("{pre}.lk_matrices"),
                    mn >= 0.0,
                    mn,
                    format!(
                        "stored {} equal Q^-T (Pb, Sb, Rb) Q^-1 mapped back by S^-1 (.) S^-1",
                        names.join(", ")
                    ),
                ));
            }
            // The exact window check of the same functional (arbitrary-history entry).
            let hw = *h as usize;
            let wa = super::window::analyse(
                &super::window::lk_window_matrix(&p_hat, &s_hat, &r_hat, hw),
                &sc.a,
                &sc.b,
                &(y * &qinv),
                sc,
                hw,
                tol,
            );
            out.extend(super::window::window_checks(&pre, wa.as_ref(), tol));
            // T_0 inside the constant-history level set E(P + h S).
            let v0 = &p_hat + &s_hat * (*h as f64);
            let t0 = match (&l0, chol(&v0)) {
                (Some(l0), Some(lv)) => image_gauge_sq(&lv, &Mat::identity(n, n), l0)
                    .map(|g| 1.0 - g)
                    .unwrap_or(f64::NAN),
                _ => f64::NAN,
            };
            let eq = rel_diff(&p0_hat, &v0);
            // E(P_0) inside E(Q^-T (Pb + h Sb) Q^-1)  <=>  Q' P_0 Q - Pb - h Sb > 0.
            let bp0 = Bounded::rounded(p0_hat.clone(), 2);
            let t0_proved = prove_pd(
                &bq.transpose()
                    .mul(&bp0)
                    .mul(&bq)
                    .sub(&bpb.add(&bsb.scale(*h as f64))),
            )
            .proved;
            out.push(Check::proved(
                format!("{pre}.t0"),
                t0_proved,
                t0,
                tol,
                format!("E(sets[0]) inside E(P + h S) = {{V <= 1}} for a constant history (t0_choice {:?}; relative difference from P + h S: {eq:.2e})", f.terminal.t0_choice),
            ));
            // The certified invariance statement: proved when every part is.
            let inv = invariance_check(
                &out,
                &pre,
                ["lmi", "rs12", "lk_pd", "input", "t0"],
                [lmi, rsm, mp.min(ms), input, t0],
                tol,
                format!("entry: a constant history in T_0 (or any window with V <= 1 whose samples x(t-1..t-{h}) lie in E(lk_p)); for every delay sequence in [0, {h}] and time-varying (A, B) in the polytope, u = K x(t - tau) keeps x in E(lk_p) (V non-increasing) and u in U. Invariance of T_0 itself is not certified (see {}.terminal.sampled)", id.as_str()),
            );
            out.push(inv);
            (
                out,
                Some(TerminalLyap {
                    p: sc.shape_back(&p_hat),
                    h: Some(*h),
                    lk_sr: Some((sc.shape_back(&s_hat), sc.shape_back(&r_hat))),
                }),
            )
        }
        TerminalCertificate::Razumikhin {
            lambda,
            alpha,
            q,
            y,
        } => {
            if !(shape_ok(q, n, n) && shape_ok(y, m, n)) {
                out.push(Check::certified(
                    format!("{pre}.certificate"),
                    false,
                    -1.0,
                    format!("Razumikhin certificate: Q must be finite {n}x{n} and Y {m}x{n}"),
                ));
                return (out, None);
            }
            let q = sym(q);
            let pm = (1.0 - lambda).min(*lambda).min(*alpha).min(1.0 - alpha);
            out.push(Check::certified(
                format!("{pre}.params"),
                *lambda > 0.0 && *lambda < 1.0 && (0.0..=1.0).contains(alpha),
                pm,
                format!("0 < lambda = {lambda} < 1, 0 <= alpha = {alpha} <= 1"),
            ));
            let margins: Vec<f64> = (0..sc.a.len())
                .map(|j| psd_margin(&razumikhin_lmi(&sc.a[j], &sc.b[j], *lambda, *alpha, &q, y)))
                .collect();
            let (lmi, jw) = worst(&margins);
            let (bq, by) = (bsym(&q), Bounded::exact(y));
            let (l1, l2) = (lambda * (1.0 - alpha), lambda * alpha);
            let raz_proved = (0..sc.a.len()).all(|j| {
                let a = Bounded::rounded(sc.a[j].clone(), 2);
                let b = Bounded::rounded(sc.b[j].clone(), 1);
                let (aq, bly) = (a.mul(&bq), b.mul(&by));
                let z = Bounded::exact(&Mat::zeros(n, n));
                let d1 = bq.scale_bounded(l1, l1.abs() * 3.0 * f64::EPSILON);
                let d2 = bq.scale_bounded(l2, l2.abs() * 2.0 * f64::EPSILON);
                // [[d1, 0, (AQ)'], [0, d2, (BY)'], [AQ, BY, Q]] as [[D, C'], [C, Q]].
                let top = Bounded::block2(&d1, &z, &d2);
                let mut c = Bounded::exact(&Mat::zeros(n, 2 * n));
                c.v.view_mut((0, 0), (n, n)).copy_from(&aq.v);
                c.e.view_mut((0, 0), (n, n)).copy_from(&aq.e);
                c.v.view_mut((0, n), (n, n)).copy_from(&bly.v);
                c.e.view_mut((0, n), (n, n)).copy_from(&bly.e);
                prove_pd(&Bounded::block2(&top, &c.transpose(), &bq)).proved
            });
            out.push(Check::proved(
                format!("{pre}.lmi"),
                raz_proved,
                lmi,
                tol,
                format!("Razumikhin LMI [lam(1-al)Q, 0, QA'; 0, lam al Q, Y'B'; AQ, BY, Q] >= 0 at all {} vertices; worst vertex {jw}", margins.len()),
            ));
            let lq = chol(&q);
            let qm = psd_margin(&q);
            out.push(Check::proved(
                format!("{pre}.q_pd"),
                lq.is_some() && prove_pd(&bq).proved,
                if lq.is_some() && qm > 0.0 {
                    qm
                } else {
                    qm.min(-1.0)
                },
                tol,
                "Q > 0 (V = x' Q^-1 x)".into(),
            ));
            let Some(lq) = lq else {
                return (out, None);
            };
            let qinv = inv_from_chol(&lq).unwrap_or_else(|| Mat::from_element(n, n, f64::NAN));
            let k_hat = y * &qinv;
            let k = sc.gain_back(&k_hat);
            let gm = consistency(st, &f.gain, &k);
            let g0 = consistency(st, &f.gains[0], &f.gain);
            out.push(Check::certified(
                format!("{pre}.gain"),
                gm >= 0.0 && g0 >= 0.0,
                gm.min(g0),
                format!(
                    "gain = Y Q^-1 S^-1 and gains[0] = gain, relative tolerance {:e}",
                    st.consistency_rtol
                ),
            ));
            let input = 1.0 - sc.input_gauge_sq(&(&k_hat * &q * k_hat.transpose()));
            // K = Y Q^-1, W = Q: K W K' = Y Q^-1 Y', i.e. Q - y_l' y_l / ubar_l^2 > 0.
            out.push(Check::proved(
                format!("{pre}.input"),
                prove_input(&bq, &by, sc),
                input,
                tol,
                "K E(Q^-1) inside U".into(),
            ));
            let t0 = match (&l0, chol(&qinv)) {
                (Some(l0), Some(lv)) => image_gauge_sq(&lv, &Mat::identity(n, n), l0)
                    .map(|g| 1.0 - g)
                    .unwrap_or(f64::NAN),
                _ => f64::NAN,
            };
            let eq = rel_diff(&p0_hat, &qinv);
            // E(P_0) inside E(Q^-1)  <=>  Q P_0 Q - Q > 0.
            let bp0 = Bounded::rounded(p0_hat.clone(), 2);
            let t0_proved = prove_pd(&bq.mul(&bp0).mul(&bq).sub(&bq)).proved;
            out.push(Check::proved(
                format!("{pre}.t0"),
                t0_proved,
                t0,
                tol,
                format!("E(sets[0]) inside E(Q^-1) (t0_choice {:?}; relative difference from Q^-1: {eq:.2e})", f.terminal.t0_choice),
            ));
            let inv = invariance_check(
                &out,
                &pre,
                ["params", "lmi", "q_pd", "input", "t0"],
                [pm, lmi, qm, input, t0],
                tol,
                format!("for any delays (delay-independent) and time-varying (A, B) in the polytope, histories in E(Q^-1) stay in E(Q^-1) under u = K x(t - tau), with u in U; T_0 {} E(Q^-1)", if eq < st.consistency_rtol { "equals" } else { "lies inside" }),
            );
            out.push(inv);
            (
                out,
                Some(TerminalLyap {
                    p: sc.shape_back(&qinv),
                    h: None,
                    lk_sr: None,
                }),
            )
        }
    }
}

/// Delay the terminal law of a family must cover: its `delay_bound`, and for IOD at
/// least `mati - 1` (every age of the normal phase, docs/theory.md §2, "Terminal laws").
fn required_delay(art: &DesignArtifact, id: FamilyId, f: &FamilyRecord) -> u32 {
    match id {
        FamilyId::Dd => f.delay_bound.max(art.tau_max),
        FamilyId::Iod => f.delay_bound.max(art.model.network.mati.saturating_sub(1)),
    }
}

/// `rtol - ||stored - rebuilt|| / ||rebuilt||` (>= 0 when they agree).
fn consistency(st: &CertifySettings, stored: &Mat, rebuilt: &Mat) -> f64 {
    if rebuilt.norm() == 0.0 && stored.norm() == 0.0 {
        return st.consistency_rtol;
    }
    st.consistency_rtol - rel_diff(stored, rebuilt)
}
