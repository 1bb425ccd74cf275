//! The design pipeline (paper Section 3; docs/theory.md §2-§4, "Terminal laws" to "Conditions (21)-(24) and T_sup"): from a validated [`Model`]
//! to a [`DesignArtifact`].
//!
//! 1. scaling and the global increment ellipsoid (docs/theory.md §3, "One-step controllable sequences");
//! 2. in parallel: the `tau_max` search with the DD synthesis, and the IOD terminal law
//!    (Razumikhin where feasible, else the DD synthesis at `h = mati - 1`);
//! 3. in parallel: both sequences, each with its delay budget (see [`budget_of`]);
//! 4. (21): if violated, the DD terminal law is re-solved with `E(P + hS) ⊆ T_N^IOD`;
//!    (22) / `T_sup`, (23)-(24);
//! 5. the prediction-error bound and the certified predictive margins
//!    ([`super::prediction`]; a failure is noted and the design is written without it);
//! 6. claims from the solver-free certificate ([`fill_claims`]).
//!
//! **Delay budgets.** A command computed from a measurement stamped `t_x` acts until at
//! most `t_x + tau_m + tau_c`, i.e. at the paper's conservative age `tau = tau_m + taubar_c`
//! of (5). The DD family is used while `tau <= tau_max` and the IOD family while
//! `tau < mati`, so the automatic budget is `h_d = tau_max` (DD) and `h_d = mati - 1`
//! (IOD). With `delay_budget = Some(h)` exactly `h` is charged and a failure is an error
//! naming the largest budget that works; with `None` the largest `h_d <= budget` that
//! completes all N steps is used and the shortfall is reported.
//!
//! **Failed terminal laws.** The errors of the IOD law at `mati - 1`, the DD law at a
//! given `tau_max` and the `tau_max` search end with the sampling-period probe
//! ([`super::tc_probe`], docs/theory.md §15, "The sampling-period probe"): the same test at
//! `T_c / 2` and `2 T_c`, run only on failure.
use super::conditions::{cond21_margin, t_sup};
use super::increment::global_increment;
use super::linalg::{cond_spd, inv_spd, logdet_spd};
use super::prediction::{attach, prediction_bound, PredictionBound};
use super::scaling::Scaled;
use super::sequence::{
    run_sequence, target_radii, GrowthEnd, SequenceFailure, SequenceResult, SequenceSpec,
    GROWTH_TOL,
};
use super::settings::{DesignError, DesignSettings, Progress};
use super::summary::{
    stage_stats, ConditionSummary, DesignSummary, FamilySummary, PredictionSummary,
};
use super::tau_max::{best_over_eps, search};
use super::tc_probe::FailedLaw;
use super::terminal::{from_dd, from_razumikhin, Terminal};
use super::terminal_dd::DdSpec;
use super::terminal_iod::razumikhin;
use crate::artifact::{
    ClaimCounts, ClaimStatus, DesignArtifact, FamilyId, FamilyRecord, ModelRecord, NetworkRecord,
    SolveRecord, TSup, SCHEMA,
};
use crate::matrix::Mat;
use crate::model::{IncrementModel, Model};
use std::sync::Mutex;

/// A finished design: the artifact and its summary.
#[derive(Clone, Debug)]
pub struct DesignOutcome {
    pub artifact: DesignArtifact,
    pub summary: DesignSummary,
}

type Prog<'a> = &'a (dyn Fn(Progress) + Sync);

struct Ctx<'a> {
    model: &'a Model,
    sc: Scaled,
    settings: &'a DesignSettings,
    progress: Prog<'a>,
    solves: Mutex<Vec<SolveRecord>>,
    notes: Mutex<Vec<String>>,
    d_global: Option<Mat>,
    /// Terminal laws that failed, by the `step` of their error: the sampling-period probe
    /// runs for the one error the design reports ([`Ctx::with_hint`]), not for both when
    /// the two laws fail in parallel.
    failed_laws: Mutex<Vec<(String, FailedLaw)>>,
}

impl Ctx<'_> {
    fn record(&self, recs: Vec<SolveRecord>) {
        for r in &recs {
            (self.progress)(Progress::Solve(r.clone()));
        }
        self.solves.lock().unwrap().extend(recs);
    }
    fn note(&self, s: String) {
        (self.progress)(Progress::Note(s.clone()));
        self.notes.lock().unwrap().push(s);
    }
    fn stage(&self, s: &str) {
        (self.progress)(Progress::Stage { name: s.into() });
    }
    /// Records that the terminal law of the error named `step` failed (its probe runs
    /// later, in [`Ctx::with_hint`], if that error is the one reported).
    fn defer_hint(&self, step: &str, law: FailedLaw) {
        self.failed_laws
            .lock()
            .unwrap()
            .push((step.to_string(), law));
    }
    /// Appends the sampling-period hint ([`super::tc_probe`]) to a failed terminal law's
    /// error; other errors, and every error when the probe is off, pass unchanged.
    fn with_hint(&self, mut e: DesignError) -> DesignError {
        if let DesignError::Step { step, reason, .. } = &mut e {
            let law = self
                .failed_laws
                .lock()
                .unwrap()
                .iter()
                .find(|(s, _)| s == step)
                .map(|(_, l)| *l);
            if let (Some(law), true) = (law, self.settings.tc_probe) {
                self.stage("T_c probe: the failed terminal law at T_c/2 and 2 T_c");
                reason.push_str(&super::tc_probe::hint(self.model, self.settings, law));
            }
        }
        e
    }
    fn dd_spec(&self, h: u32, label: &'static str) -> DdSpec<'_> {
        DdSpec {
            sc: &self.sc,
            input: &self.model.input,
            cost: &self.model.options.cost,
            tc: self.model.sampling_time,
            h,
            eps: 1.0,
            delta: self.settings.lmi_delta,
            contain_in: &[],
            xop_fraction: self.settings.terminal_xop_fraction,
            tol: &self.model.options.solver,
            label,
        }
    }
}

/// Run the whole offline design. Progress events are sent to `progress` (from worker
/// threads). Infeasible steps are [`DesignError`]s naming the step and the reason.
pub fn design(
    model: &Model,
    settings: &DesignSettings,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<DesignOutcome, DesignError> {
    single_thread_blas();
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(t) = settings.threads {
        b = b.num_threads(t);
    }
    let pool = b
        .build()
        .map_err(|e| DesignError::Model(format!("cannot start the worker threads: {e}")))?;
    pool.install(|| design_inner(model, settings, progress))
}

extern "C" {
    fn openblas_set_num_threads(n: std::os::raw::c_int);
}

/// Pin OpenBLAS to one thread (DEPENDENCY-NOTES: on 2 cores, 2 BLAS threads under the
/// parallel solves ran several times slower). The parallelism is rayon's.
fn single_thread_blas() {
    // SAFETY: a plain setter of the linked OpenBLAS (build.rs links libopenblas), no
    // pointers; called before any solve of this design.
    unsafe { openblas_set_num_threads(1) };
}

fn check_model(model: &Model) -> Result<(), DesignError> {
    if model.vertices.is_empty() {
        return Err(DesignError::Model("the model has no vertices".into()));
    }
    if model.options.horizon == 0 {
        return Err(DesignError::Model(
            "design.horizon must be at least 1".into(),
        ));
    }
    if let Some(mode) = super::stabilisable::check_stabilisable(model) {
        return Err(DesignError::Model(mode.describe()));
    }
    let net = &model.network;
    if net.mati < 2 {
        return Err(DesignError::Model(format!(
            "mati = {} leaves no admissible delay (need mati >= 2)",
            net.mati
        )));
    }
    if 2 * net.tau_c_max > net.mati {
        return Err(DesignError::Model(format!(
            "no tau_max can satisfy (23) tau_c_max <= tau_max and (24) 2 tau_max <= mati: tau_c_max = {}, mati = {}",
            net.tau_c_max, net.mati
        )));
    }
    Ok(())
}

/// The family's automatic budget: `tau_max` (DD) or `mati - 1` (IOD), see the module doc.
pub fn budget_of(model: &Model, fid: FamilyId, tau_max: u32) -> (u32, bool) {
    let (opt, auto) = match fid {
        FamilyId::Dd => (model.options.dd.delay_budget, tau_max),
        FamilyId::Iod => (model.options.iod.delay_budget, model.network.mati - 1),
    };
    match opt {
        Some(h) => (h, true),
        None => (auto, false),
    }
}

fn design_inner(
    model: &Model,
    settings: &DesignSettings,
    progress: Prog,
) -> Result<DesignOutcome, DesignError> {
    check_model(model)?;
    let t_start = std::time::Instant::now();
    let mut ctx = Ctx {
        model,
        sc: Scaled::new(model),
        settings,
        progress,
        solves: Mutex::new(Vec::new()),
        notes: Mutex::new(Vec::new()),
        d_global: None,
        failed_laws: Mutex::new(Vec::new()),
    };
    // 1. Increment model.
    if model.options.dd.increment_model == IncrementModel::Global
        || model.options.iod.increment_model == IncrementModel::Global
    {
        ctx.stage("global increment ellipsoid");
        match global_increment(&ctx.sc, &model.input, &model.options.solver) {
            Ok(g) => {
                ctx.record(g.solves);
                if g.ball_boxed {
                    ctx.note("the input set is a ball: the global increment ellipsoid covers its bounding box (sound, conservative)".into());
                }
                ctx.d_global = Some(g.d_hat);
            }
            Err(e) => {
                return Err(DesignError::Step {
                    step: e.step,
                    reason: format!("SDP ended with status {}", e.status),
                    largest: None,
                })
            }
        }
    }
    let ctx = ctx;
    // 2. In parallel: tau_max with the DD terminal law, and the IOD family (terminal law
    //    and sequence), which (21) needs first.
    ctx.stage("tau_max search, IOD terminal law and IOD sequence");
    let (dd_term, iod) = rayon::join(
        || dd_terminal(&ctx),
        || {
            let mut t = iod_terminal(&ctx)?;
            let (s, h) = family_sequence(&ctx, FamilyId::Iod, &mut t, tau_guess(&ctx))?;
            Ok::<_, DesignError>((t, s, h))
        },
    );
    // The DD error first, as before; only the reported error runs its probe.
    let (mut dd_term, tau_max, tau_src) = dd_term.map_err(|e| ctx.with_hint(e))?;
    let (iod_term, iod_seq, iod_h) = iod.map_err(|e| ctx.with_hint(e))?;
    // 3. (21) and the DD half of (22): T_0^DD inside T_N^IOD and A_j T_0^DD inside T_N^IOD.
    ctx.stage("DD terminal law against T_N^IOD (conditions (21)-(22))");
    let wn_iod = iod_seq.w.last().unwrap().clone();
    let dd_ok = |w0: &Mat| {
        cond21_margin(w0, &wn_iod) >= 0.0
            && super::conditions::image_margin(&ctx.sc, w0, &wn_iod) >= 0.0
    };
    if !dd_ok(&dd_term.w0) {
        ctx.note(format!(
            "(21)/(22): T_0^DD (or its zero-input image) is not inside T_N^IOD (margin {:.3e}): re-solving the DD terminal law with E(P + hS) inside T_N^IOD and inside every A_j^-1 T_N^IOD",
            cond21_margin(&dd_term.w0, &wn_iod)
        ));
        let w_in = &wn_iod * (1.0 - 1e-6);
        let mut outer = vec![w_in.clone()];
        for a in &ctx.sc.a {
            if let Some(ai) = a.clone().try_inverse() {
                outer.push(&ai * &w_in * ai.transpose());
            }
        }
        let mut spec = ctx.dd_spec(tau_max, "dd");
        spec.contain_in = &outer;
        let first: Vec<f64> = dd_term.eps.into_iter().collect();
        let (mut best, recs) = best_over_eps(&spec, &first);
        ctx.record(recs);
        if best.is_none() {
            // The grid without the value just found infeasible (a repeated probe).
            let rest: Vec<f64> = settings
                .eps_grid
                .iter()
                .copied()
                .filter(|e| !first.contains(e))
                .collect();
            let (b, recs) = best_over_eps(&spec, &rest);
            ctx.record(recs);
            best = b;
        }
        match best.and_then(|b| from_dd(&ctx.sc, &b, "dd-descriptor-lk")) {
            Some(t) => dd_term = t,
            None => ctx.note(format!(
                "(21) could not be enforced: the DD synthesis at h = {tau_max} with E(P + hS) inside T_N^IOD is infeasible; (21) is reported violated"
            )),
        }
    }
    ctx.stage("DD sequence");
    let (dd_seq, dd_h) = family_sequence(&ctx, FamilyId::Dd, &mut dd_term, tau_max)?;
    ctx.stage("conditions (21)-(24) and T_sup");
    let c21 = cond21_margin(&dd_seq.w[0], &wn_iod);
    let tsup = t_sup(&ctx.sc, &dd_seq.w, &iod_seq.w);
    let net = &model.network;
    let mut conditions = vec![
        ConditionSummary {
            name: "(21)".into(),
            holds: c21 >= 0.0,
            margin: c21,
            detail: "T_0^DD inside T_N^IOD: lambda_min(P_0^DD - P_N^IOD) / ||P_0^DD|| (scaled)"
                .into(),
        },
        ConditionSummary {
            name: "(22)".into(),
            holds: tsup.is_some(),
            margin: tsup.map(|t| t.2).unwrap_or(-1.0),
            detail: "A_j T_0^F inside a stored set, every j and both families".into(),
        },
        ConditionSummary {
            name: "(23)".into(),
            holds: net.tau_c_max <= tau_max,
            margin: tau_max as f64 - net.tau_c_max as f64,
            detail: format!("tau_c_max = {} <= tau_max = {tau_max}", net.tau_c_max),
        },
        ConditionSummary {
            name: "(24)".into(),
            holds: 2 * tau_max <= net.mati,
            margin: net.mati as f64 - 2.0 * tau_max as f64,
            detail: format!("2 tau_max = {} <= mati = {}", 2 * tau_max, net.mati),
        },
    ];
    let t_sup_rec = match tsup {
        Some((f, i, _)) => TSup {
            family: f,
            index: i,
        },
        None => {
            ctx.note("(22) fails: no stored set contains every zero-input image A_j T_0; t_sup points at the largest IOD set and the claim is violated".into());
            TSup {
                family: FamilyId::Iod,
                index: iod_seq.w.len() - 1,
            }
        }
    };
    // 5. The prediction-error ellipsoid (its SDP), attached to the artifact below.
    ctx.stage("prediction-error bound");
    let t_pred = std::time::Instant::now();
    let pred = match prediction_bound(model, &ctx.sc) {
        Ok(b) => {
            ctx.record(b.solves.clone());
            if b.ball_boxed {
                ctx.note("the input set is a ball: the prediction-error ellipsoid covers (G_j - B_nom) times its bounding box (sound, conservative)".into());
            }
            Ok(b)
        }
        Err((why, recs)) => {
            ctx.record(recs);
            Err(why.to_string())
        }
    };
    // 5b. `[design] sequence = "lk"`: the LK window sequence of the DD family.
    let dd_window = window_sequence(&ctx, &dd_term, tau_max)?;
    // Artifact.
    let mut dd_rec = family_record(&ctx, FamilyId::Dd, &dd_term, &dd_seq, tau_max, dd_h);
    if let Some(mut w) = dd_window {
        w.gains[0] = dd_rec.gain.clone();
        dd_rec.window = Some(w);
    }
    let iod_rec = family_record(&ctx, FamilyId::Iod, &iod_term, &iod_seq, tau_max, iod_h);
    // `[design.performance]`: the LQ gain of the vertex-mean model (no SDP).
    let performance = match &model.options.performance {
        None => None,
        Some(w) => Some(
            netmpc_artifact::dare::performance_gain(&model.vertices, model.sampling_time, w)
                .map_err(|e| {
                    DesignError::Model(format!(
                        "design.performance: no LQ gain for the vertex-mean model: {e}"
                    ))
                })?,
        ),
    };
    if let Some(pf) = &performance {
        ctx.note(format!(
            "performance gain in T_0: the LQ gain of the vertex-mean model (qc = {:?}, rc = {:?}, Riccati residual {:.1e}); the predictive controller uses it in T_0 where the one-step condition allows (docs/theory.md §8, \"Delay compensation\", paragraph \"The performance gain in T_0\")",
            pf.qc, pf.rc, pf.riccati_residual
        ));
    }
    let solves = ctx.solves.lock().unwrap().clone();
    let mut artifact = DesignArtifact {
        schema: SCHEMA.into(),
        model: ModelRecord {
            name: model.name.clone(),
            vertices: model.vertices.clone(),
            input: model.input.clone(),
            x_max: model.x_max.clone(),
            network: NetworkRecord {
                mati: net.mati,
                tau_c_max: net.tau_c_max,
            },
            sampling_time: model.sampling_time,
            robot: model.robot.clone(),
            state_scaling: ctx.sc.s.clone(),
            signals: model.signals.clone(),
        },
        tau_max,
        dd: dd_rec,
        iod: iod_rec,
        t_sup: t_sup_rec,
        prediction: None,
        performance,
        claims: Vec::new(),
        solves: solves.clone(),
        generator: format!("netmpc-design {}", env!("CARGO_PKG_VERSION")),
    };
    let (prediction, prediction_failure) = match pred
        .and_then(|b| attach_bound(&mut artifact, b, &ctx.sc, t_pred).map_err(|e| e.to_string()))
    {
        Ok(p) => (Some(p), None),
        Err(why) => {
            ctx.note(format!(
                "no prediction-error bound (the design is written without it): {why}"
            ));
            (None, Some(why))
        }
    };
    if settings.certify {
        ctx.stage("certificates");
        fill_claims(&mut artifact);
    }
    if conditions.iter().any(|c| !c.holds) {
        for c in conditions.iter_mut().filter(|c| !c.holds) {
            c.detail.push_str(" -- VIOLATED, recorded in the claims");
        }
    }
    let count = |s: ClaimStatus| artifact.claims.iter().filter(|c| c.status == s).count();
    let mut summary = DesignSummary {
        model: model.name.clone(),
        tau_max,
        tau_max_source: tau_src.into(),
        families: vec![
            family_summary(&ctx, FamilyId::Dd, &dd_term, &dd_seq, tau_max, dd_h),
            family_summary(&ctx, FamilyId::Iod, &iod_term, &iod_seq, tau_max, iod_h),
        ],
        conditions,
        t_sup: match tsup {
            Some((f, i, m)) => format!("{}[{i}] (margin {m:.3e})", f.as_str()),
            None => "none: (22) violated".into(),
        },
        stages: stage_stats(&solves),
        notes: ctx.notes.lock().unwrap().clone(),
        total_seconds: t_start.elapsed().as_secs_f64(),
        total_solves: solves.len(),
        claims: [
            count(ClaimStatus::Certified),
            count(ClaimStatus::Empirical),
            count(ClaimStatus::Violated),
        ],
        claim_counts: ClaimCounts::of(artifact.claims.iter().map(|c| &c.status)),
        prediction,
        prediction_failure,
        coverage: model
            .options
            .cover
            .iter()
            .map(|x| super::coverage::point_coverage(&artifact, x))
            .collect(),
    };
    summary.use_verify_margins(&artifact.claims);
    if settings.certify {
        for f in &mut summary.families {
            let h = artifact.family(f.family).terminal.delay;
            f.terminal_window_margin =
                crate::certify::window::analyse_artifact(&artifact, f.family, 1e-9)
                    .and_then(|w| w.delay_margin)
                    .map(|hw| (hw as u32, h));
        }
    }
    Ok(DesignOutcome { artifact, summary })
}

/// The LK window sequence (`[design] sequence = "lk"`, docs/theory.md §12 "LK window
/// sequences") of the DD family at `h = lk_delay` (default `tau_max`); `None` without the
/// option. A failed window terminal is an error naming `design.lk_delay`; a failed step
/// ends the sequence with the reason recorded ([`super::window_design`]).
fn window_sequence(
    ctx: &Ctx,
    t: &Terminal,
    tau_max: u32,
) -> Result<Option<crate::window_record::WindowSequenceRecord>, DesignError> {
    let Some(opt) = &ctx.model.options.window else {
        return Ok(None);
    };
    let h = opt.delay.unwrap_or(tau_max);
    ctx.stage(&format!(
        "LK window sequence (h = {h}, {} steps)",
        opt.steps
    ));
    let field = if opt.delay.is_some() {
        "design.lk_delay"
    } else {
        "design.lk_delay (default: tau_max)"
    };
    let c_start = super::window_design::c_start_of(&t.w0).ok_or_else(|| DesignError::Step {
        step: format!("{field} = {h}: LK window terminal"),
        reason: "W_0 of the DD terminal is not positive definite".into(),
        largest: None,
    })?;
    let note = |s: String| ctx.note(s);
    match super::window_design::build(
        ctx.model, &ctx.sc, &t.k0, &c_start, h as usize, opt.steps, &note,
    ) {
        Ok((w, recs)) => {
            ctx.record(recs);
            Ok(Some(w))
        }
        Err((why, recs)) => {
            ctx.record(recs);
            Err(DesignError::Step {
                step: format!("{field} = {h}: LK window terminal"),
                reason: format!(
                    "{why}; the DD terminal gain K_0 keeps no window level set inside U and X_op at this delay{}",
                    if h > 1 {
                        ": lower design.lk_delay"
                    } else {
                        " (widen u_max or x_max, or change the cost weights of the terminal law)"
                    }
                ),
                largest: None,
            })
        }
    }
}

/// Attach a computed bound to the artifact and summarise it.
fn attach_bound(
    a: &mut DesignArtifact,
    b: PredictionBound,
    sc: &Scaled,
    t0: std::time::Instant,
) -> Result<PredictionSummary, super::prediction::PredictionFailure> {
    let at = attach(a, &b, crate::certify::CertifySettings::default().tol)?;
    let m = &at.margins;
    let range = |f: &FamilyRecord| {
        f.pred_radii
            .iter()
            .flatten()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                (l.min(*v), h.max(*v))
            })
    };
    let p = a
        .prediction
        .as_ref()
        .map(|p| (p.gamma, p.a_max, p.d_shape.clone()));
    let (gamma, a_max, d) = p.unwrap_or((f64::NAN, 0, Mat::zeros(0, 0)));
    Ok(PredictionSummary {
        gamma,
        a_max,
        trace_d: d.trace(),
        trace_d_scaled: sc.w_to_scaled(&d).trace(),
        eps_rel: at.eps_rel,
        rho_range: [range(&a.dd), range(&a.iod)],
        margins: [m[0].margin, m[1].margin],
        binding: [m[0].binding, m[1].binding],
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// Fill `claims` from the solver-free certificate (`certify::certify`, default settings).
pub fn fill_claims(a: &mut DesignArtifact) {
    let rep = crate::certify::certify(a, &crate::certify::CertifySettings::default());
    a.claims = rep.to_claims();
}

/// The IOD budget does not depend on `tau_max`; the value passed is only used by the DD.
fn tau_guess(ctx: &Ctx) -> u32 {
    ctx.model
        .network
        .tau_max
        .unwrap_or(ctx.model.network.mati / 2)
}

/// DD terminal law at `tau_max` (given, or searched).
fn dd_terminal(ctx: &Ctx) -> Result<(Terminal, u32, &'static str), DesignError> {
    let net = &ctx.model.network;
    let grid = &ctx.settings.eps_grid;
    let base = ctx.dd_spec(1, "dd");
    let (sol, h, src) = match net.tau_max {
        Some(h) => {
            let mut s = base.clone();
            s.h = h;
            let (b, recs) = best_over_eps(&s, grid);
            let rejected = rejected_note(&recs);
            ctx.record(recs);
            match b {
                Some(b) => (b, h, "given"),
                None => {
                    let r = search(&base, grid, 1, h.saturating_sub(1).max(1), &|_, _| {});
                    ctx.record(r.solves);
                    let step = format!("dd terminal synthesis at h={h}");
                    ctx.defer_hint(&step, FailedLaw::DdGiven);
                    return Err(DesignError::Step {
                        step,
                        reason: format!(
                            "the descriptor LK synthesis is infeasible for every eps in {grid:?}{rejected}"
                        ),
                        largest: r.best.map(|b| b.h).filter(|x| *x < h),
                    });
                }
            }
        }
        None => {
            let lo = net.tau_c_max.max(1);
            let hi = net.mati / 2;
            let r = search(&base, grid, lo, hi, &|h, ok| {
                (ctx.progress)(Progress::Note(format!(
                    "tau_max search: h = {h} {}",
                    if ok { "feasible" } else { "infeasible" }
                )))
            });
            let rejected = rejected_note(&r.solves);
            ctx.record(r.solves);
            match r.best {
                Some(b) => {
                    let h = b.h;
                    (b, h, "computed")
                }
                None => {
                    let below = if lo > 1 {
                        let r2 = search(&base, grid, 1, lo - 1, &|_, _| {});
                        ctx.record(r2.solves);
                        r2.best.map(|b| b.h)
                    } else {
                        None
                    };
                    let step =
                        format!("tau_max search (dd terminal synthesis for h in [{lo}, {hi}])");
                    ctx.defer_hint(&step, FailedLaw::TauMaxSearch);
                    return Err(DesignError::Step {
                        step,
                        reason: format!(
                            "the descriptor LK synthesis is infeasible for every h in [{lo}, {hi}] (the tau_max allowed by (23) tau_max >= tau_c_max = {}, tau_max >= 1, and (24) 2 tau_max <= mati = {}) and every eps in {grid:?}{rejected}",
                            net.tau_c_max, net.mati
                        ),
                        largest: below,
                    });
                }
            }
        }
    };
    let t = from_dd(&ctx.sc, &sol, "dd-descriptor-lk").ok_or_else(|| DesignError::Step {
        step: format!("dd terminal synthesis at h={h}"),
        reason: "P + h S is not positive definite".into(),
        largest: None,
    })?;
    Ok((t, h, src))
}

/// `""` or, when some of `recs` are DD solutions rejected by the LMI re-check
/// ([`super::terminal_dd::REJECTED`]), a parenthesis saying how many: those ended solved
/// or almost solved but miss an LMI of their certificate, which is numerical trouble, not
/// a proof of infeasibility.
fn rejected_note(recs: &[SolveRecord]) -> String {
    let k = recs
        .iter()
        .filter(|r| r.status.contains(super::terminal_dd::REJECTED))
        .count();
    match k {
        0 => String::new(),
        k => format!(
            " (or unreliable: {k} of the {} solves ended solved or almost solved but missed an LMI of their certificate when re-evaluated without the solver, which is numerical trouble, not a proof of infeasibility)",
            recs.len()
        ),
    }
}

/// IOD terminal law: Razumikhin where feasible, else the DD synthesis at `mati - 1`.
fn iod_terminal(ctx: &Ctx) -> Result<Terminal, DesignError> {
    let h = ctx.model.network.mati - 1;
    let mut recs = Vec::new();
    let raz = razumikhin(
        &ctx.sc,
        &ctx.model.input,
        ctx.settings.lmi_delta,
        &ctx.model.options.solver,
        &mut recs,
    );
    ctx.record(recs);
    match raz {
        Ok(sol) => {
            return from_razumikhin(&ctx.sc, &sol, h).ok_or_else(|| DesignError::Step {
                step: "iod terminal synthesis (razumikhin)".into(),
                reason: "Q is not positive definite".into(),
                largest: None,
            })
        }
        Err(why) => ctx.note(format!(
            "iod terminal: classical Razumikhin/Halanay condition {why}; using the DD synthesis at h = mati - 1 = {h}"
        )),
    }
    let mut s = ctx.dd_spec(h, "iod");
    s.h = h;
    let (best, recs) = best_over_eps(&s, &ctx.settings.eps_grid);
    let rejected = rejected_note(&recs);
    ctx.record(recs);
    let Some(sol) = best else {
        // The way forward: the largest MATI whose IOD terminal law exists (bisection over
        // h < mati - 1; only on failure).
        let below = if h > 1 {
            let r = search(&s, &ctx.settings.eps_grid, 1, h - 1, &|_, _| {});
            ctx.record(r.solves);
            r.best.map(|b| b.h)
        } else {
            None
        };
        let advice = match below {
            Some(hb) => format!(
                "; the law exists up to h = {hb}: set network.mati <= {} (and tau_max <= {}) or shorten the delays",
                hb + 1,
                hb.div_ceil(2) // floor((hb + 1) / 2): (24) with mati = hb + 1
            ),
            None => "; it is infeasible for every h >= 1 too: the plant is not robustly stabilisable with one sample of delay under these input bounds (widen u_max, change T_c or the weights, docs/tuning.md)".into(),
        };
        let step = format!("iod terminal synthesis (dd-descriptor-lk at h=mati-1={h})");
        ctx.defer_hint(&step, FailedLaw::Iod);
        return Err(DesignError::Step {
            step,
            reason: format!(
                "the descriptor LK synthesis is infeasible for every eps in {:?}{rejected}, and the classical Razumikhin condition does not apply{advice}",
                ctx.settings.eps_grid
            ),
            largest: None,
        });
    };
    from_dd(&ctx.sc, &sol, "dd-descriptor-lk@mati-1").ok_or_else(|| DesignError::Step {
        step: format!("iod terminal synthesis at h={h}"),
        reason: "P + h S is not positive definite".into(),
        largest: None,
    })
}

fn seq_spec<'a>(ctx: &'a Ctx, fid: FamilyId, t: &Terminal, h_d: u32) -> SequenceSpec<'a> {
    let opt = match fid {
        FamilyId::Dd => &ctx.model.options.dd,
        FamilyId::Iod => &ctx.model.options.iod,
    };
    SequenceSpec {
        sc: &ctx.sc,
        input: &ctx.model.input,
        w0: t.w0.clone(),
        steps: ctx.model.options.horizon,
        h_d,
        model: opt.increment_model,
        d_global: ctx.d_global.as_ref(),
        tighten: ctx.settings.seq_tighten,
        tol: &ctx.model.options.solver,
        label: fid.as_str(),
        volume: ctx.settings.volume,
    }
}

/// Run a family's sequence with its delay budget (module doc). When it fails because
/// `T_0` is not one-step controlled-invariant (docs/theory.md §13, "Growth and saturated
/// directions", paragraph "Why step 1 can fail"), `T_0` is replaced by its invariant core
/// ([`super::invariance::core`]; the paragraph "The invariant core" there) and the
/// sequence is run again; the note and the terminal record say so.
fn family_sequence(
    ctx: &Ctx,
    fid: FamilyId,
    t: &mut Terminal,
    tau_max: u32,
) -> Result<(SequenceResult, u32), DesignError> {
    let first = match family_sequence_from(ctx, fid, t, tau_max) {
        Ok(r) => return Ok(r),
        Err(e) => e,
    };
    let spec = seq_spec(ctx, fid, t, 0);
    let r = target_radii(&spec, &spec.w0);
    let not_invariant = matches!(
        super::invariance::contraction(spec.sc, spec.input, &spec.w0, &r, spec.tol),
        Some((rho, _)) if rho > 1.0
    );
    if !not_invariant {
        return Err(first);
    }
    let Some(core) = super::invariance::core(spec.sc, spec.input, &spec.w0, &r, spec.tol) else {
        return Err(append_reason(
            first,
            "; no ellipsoid inside T_0 is robustly contracted by a linear gain within U either (the invariant core SDP, docs/theory.md §13, \"Growth and saturated directions\", paragraph \"The invariant core\")",
        ));
    };
    let mut shrunk = t.clone();
    shrunk.w0 = core.w.clone();
    shrunk.record.t0_choice = format!(
        "the invariant core of the terminal law's set ({}; docs/theory.md §13, \"Growth and saturated directions\", paragraph \"The invariant core\"): that set is not one-step controlled-invariant, so T_0 is the largest ellipsoid inside it that a linear gain maps into {:.4} times itself at every vertex within U (log-volume {:+.4} against it). The terminal law's claims hold from T_0 because it lies inside that set; the terminal law keeps the state in its certified ellipsoid, not in T_0, so the state may leave T_0 under it (the sequence then takes over where the state lies in a stored set). Was: {}",
        t.record.construction,
        core.rho.sqrt(),
        core.log_volume_change,
        t.record.t0_choice
    );
    match family_sequence_from(ctx, fid, &shrunk, tau_max) {
        Ok(res) => {
            ctx.note(format!(
                "{} terminal: its T_0 is not one-step controlled-invariant, so no nested T_1 exists; T_0 is replaced by its invariant core (the largest ellipsoid inside it that a linear gain maps into {:.4} times itself within U; log-volume {:+.4}) and the sequence starts from it (docs/theory.md §13, \"Growth and saturated directions\", paragraph \"The invariant core\")",
                fid.as_str(),
                core.rho.sqrt(),
                core.log_volume_change
            ));
            *t = shrunk;
            Ok(res)
        }
        Err(e) => Err(append_reason(
            e,
            &format!(
                " (with T_0 replaced by its invariant core, log-volume {:+.4}; the first attempt, from T_0 itself, failed because T_0 is not one-step controlled-invariant)",
                core.log_volume_change
            ),
        )),
    }
}

/// `e` with `more` appended to its reason (a step error; other errors unchanged).
fn append_reason(e: DesignError, more: &str) -> DesignError {
    match e {
        DesignError::Step {
            step,
            mut reason,
            largest,
        } => {
            reason.push_str(more);
            DesignError::Step {
                step,
                reason,
                largest,
            }
        }
        other => other,
    }
}

/// [`family_sequence`] from the terminal set `t.w0` as it is.
fn family_sequence_from(
    ctx: &Ctx,
    fid: FamilyId,
    t: &Terminal,
    tau_max: u32,
) -> Result<(SequenceResult, u32), DesignError> {
    let (req, exact) = budget_of(ctx.model, fid, tau_max);
    let n = ctx.model.options.horizon;
    let on_step = |k: usize| {
        (ctx.progress)(Progress::Step {
            family: fid,
            index: k,
            of: n,
        })
    };
    let attempt = |h: u32| -> Result<SequenceResult, SequenceFailure> {
        let spec = seq_spec(ctx, fid, t, h);
        // Cheap filter: the radii are largest at k = 0.
        let r0 = target_radii(&spec, &spec.w0);
        if let Some((j, r)) = r0
            .iter()
            .enumerate()
            .find(|(_, v)| **v >= 1.0 || !v.is_finite())
        {
            return Err(SequenceFailure::Radius {
                step: 1,
                vertex: j,
                r: *r,
            });
        }
        match run_sequence(&spec, &on_step) {
            Ok(r) => {
                ctx.record(r.solves.clone());
                if let Some((k, st)) = r.stalled {
                    ctx.note(format!(
                        "{} sequence (h_d = {h}): the step SDP for T_{k} ended with status {st}; the sets stop growing and T_{k}.. repeat T_{} with its gain (valid: the global radii shrink with the sets)",
                        fid.as_str(), k - 1
                    ));
                }
                Ok(r)
            }
            Err((f, recs)) => {
                ctx.record(recs);
                Err(f)
            }
        }
    };
    let first = match attempt(req) {
        Ok(r) => return Ok((r, req)),
        Err(f) => f,
    };
    ctx.note(format!(
        "{} sequence with h_d = {req}: fails at step {}: {}",
        fid.as_str(),
        first.step(),
        first.reason(req)
    ));
    // Largest working budget below req, by bisection (lo works, hi fails).
    let mut best = if req > 0 {
        match attempt(0) {
            Ok(r) => Some((r, 0)),
            Err(f0) => {
                return Err(DesignError::Step {
                    step: format!("{} sequence step {}", fid.as_str(), f0.step()),
                    reason: format!(
                        "{} (even with no delay budget){}",
                        f0.reason(0),
                        step1_hint(ctx, fid, t, 0, &f0)
                    ),
                    largest: None,
                })
            }
        }
    } else {
        None
    };
    let Some((_, _)) = best.as_ref() else {
        return Err(DesignError::Step {
            step: format!("{} sequence step {}", fid.as_str(), first.step()),
            reason: format!(
                "{}{}",
                first.reason(req),
                step1_hint(ctx, fid, t, req, &first)
            ),
            largest: None,
        });
    };
    let (mut lo, mut hi) = (0u32, req);
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        match attempt(mid) {
            Ok(r) => {
                best = Some((r, mid));
                lo = mid;
            }
            Err(_) => hi = mid,
        }
    }
    let (r, h) = best.unwrap();
    if exact {
        return Err(DesignError::Step {
            step: format!("{} sequence step {}", fid.as_str(), first.step()),
            reason: first.reason(req),
            largest: Some(h),
        });
    }
    ctx.note(format!(
        "{}: requested delay budget {req}, certified {h} (largest h_d that completes all {n} steps)",
        fid.as_str()
    ));
    Ok((r, h))
}

/// For a step SDP that failed at step 1: whether `T_0` is one-step controlled-invariant at
/// all ([`super::invariance::contraction`]; docs/theory.md §13, "Growth and saturated
/// directions", paragraph "Why step 1 can fail").
fn step1_hint(ctx: &Ctx, fid: FamilyId, t: &Terminal, h: u32, f: &SequenceFailure) -> String {
    if !matches!(f, SequenceFailure::Solver { step: 1, .. }) {
        return String::new();
    }
    let spec = seq_spec(ctx, fid, t, h);
    let r = target_radii(&spec, &spec.w0);
    match super::invariance::contraction(spec.sc, spec.input, &spec.w0, &r, spec.tol) {
        Some((rho, _)) if rho > 1.0 => format!(
            "; T_0 is not one-step controlled-invariant: the best gain the contraction SDP finds maps T_0 to {:.4} times itself at the worst vertex (a nested T_1 needs at most 1), so no T_1 containing T_0 exists (docs/theory.md §13, \"Growth and saturated directions\", paragraph \"Why step 1 can fail\"); the terminal law is delay-dependent (h = {}): a smaller delay bound for it (mati for IOD, tau_max for DD) or a wider u_max may give a terminal set that is one-step controlled-invariant",
            rho.sqrt(),
            t.h
        ),
        Some((rho, _)) => format!(
            "; T_0 is one-step controlled-invariant (the contraction SDP finds the factor {:.4} <= 1), so the step SDP failed numerically",
            rho.sqrt()
        ),
        None => String::new(),
    }
}

fn family_record(
    ctx: &Ctx,
    fid: FamilyId,
    t: &Terminal,
    seq: &SequenceResult,
    tau_max: u32,
    h_d: u32,
) -> FamilyRecord {
    let sc = &ctx.sc;
    let sets = seq
        .w
        .iter()
        .map(|w| sc.p_to_orig(&inv_spd(w).expect("sequence sets are positive definite")))
        .collect();
    let mut gains = vec![sc.k_to_orig(&t.k0)];
    gains.extend(seq.k.iter().map(|k| sc.k_to_orig(k)));
    let opt = match fid {
        FamilyId::Dd => &ctx.model.options.dd,
        FamilyId::Iod => &ctx.model.options.iod,
    };
    let mut rec = FamilyRecord {
        gain: sc.k_to_orig(&t.k0),
        sets,
        gains,
        radii: seq.radii.clone(),
        delay_bound: match fid {
            FamilyId::Dd => tau_max,
            FamilyId::Iod => ctx.model.network.mati - 1,
        },
        certified_delay_margin: h_d,
        increment_model: opt.increment_model,
        increment_shape: match opt.increment_model {
            IncrementModel::Global => ctx.d_global.as_ref().map(|d| sc.w_to_orig(d)),
            IncrementModel::Free => None,
        },
        synthesis_margin: ctx.settings.seq_tighten,
        terminal: t.record.clone(),
        pred_radii: Vec::new(),
        certified_predictive_margin: 0,
        copies: Vec::new(),
        window: None,
    };
    // A stalled sequence repeats its last set: record the copies (docs/design-format.md).
    rec.copies = rec.detect_copies();
    rec
}

fn family_summary(
    ctx: &Ctx,
    fid: FamilyId,
    t: &Terminal,
    seq: &SequenceResult,
    tau_max: u32,
    h_d: u32,
) -> FamilySummary {
    let sc = &ctx.sc;
    let (req, _) = budget_of(ctx.model, fid, tau_max);
    let pv: Vec<Mat> = seq
        .w
        .iter()
        .map(|w| sc.p_to_orig(&inv_spd(w).unwrap()))
        .collect();
    let lv: Vec<f64> = pv.iter().map(|p| -0.5 * logdet_spd(p)).collect();
    let stalled_from = lv.windows(2).position(|w| w[1] - w[0] < 1e-6);
    let frozen: Vec<usize> =
        super::sequence::frozen_coords(sc, seq.w.last().unwrap(), super::sequence::XOP_SHRINK)
            .iter()
            .enumerate()
            .filter_map(|(i, f)| f.then_some(i))
            .collect();
    FamilySummary {
        family: fid,
        construction: t.record.construction.clone(),
        delay_bound: match fid {
            FamilyId::Dd => tau_max,
            FamilyId::Iod => ctx.model.network.mati - 1,
        },
        requested_budget: req,
        certified_delay_margin: h_d,
        shortfall: (h_d < req).then(|| format!("requested delay budget {req}, certified {h_d}")),
        horizon: ctx.model.options.horizon,
        n_reached: seq.w.len() - 1,
        log_volume_t0: lv[0],
        log_volume_tn: *lv.last().unwrap(),
        log_volumes: lv,
        stalled_from,
        growing_steps: seq
            .growth
            .iter()
            .filter(|g| g.log_volume_gain >= GROWTH_TOL)
            .count(),
        growth: seq.growth.iter().map(|g| g.log_volume_gain).collect(),
        growth_end: GrowthEnd::of(&seq.growth).map(|e| e.describe()),
        frozen_at_end: frozen.len(),
        frozen_names: super::summary::bound_names(ctx.model, &frozen),
        cond_p0: cond_spd(&pv[0]),
        cond_pn: cond_spd(pv.last().unwrap()),
        terminal_margin: t.margin,
        min_sequence_margin: seq
            .step_margins
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min),
        margin_source: "synthesis".into(),
        terminal_window_margin: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(status: &str) -> SolveRecord {
        SolveRecord {
            step: "dd terminal synthesis at h=1 eps=10".into(),
            status: status.into(),
            iterations: 20,
            seconds: 0.01,
        }
    }

    /// The note names how many of the solves [`super::super::terminal_dd::solve_dd`]
    /// rejected, and is empty when none was.
    #[test]
    fn rejected_note_counts_the_rejected_solves() {
        let rejected = format!(
            "almost_solved ({}: dd.lk.vertex0 has margin -1.69e-6)",
            super::super::terminal_dd::REJECTED
        );
        let recs = [rec("infeasible"), rec(&rejected), rec("infeasible")];
        let note = rejected_note(&recs);
        assert!(
            note.starts_with(" (or unreliable: 1 of the 3 solves "),
            "{note}"
        );
        assert!(note.ends_with("not a proof of infeasibility)"), "{note}");
        assert_eq!(rejected_note(&recs[..1]), "");
    }
}
