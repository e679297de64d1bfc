//! Simulated field trials (paper §V-B, Table I and Fig. 8–9; docs/evaluation.md §2).
//!
//! For every help location and run i = 0..K, a start time is drawn; at that time every
//! strategy plans online from the people model (the model's time bin of the start time, as the
//! robot in the paper did) and its tree is executed by the [`Simulator`] until it returns: a
//! run succeeds when the tree returns SUCCESS (a person was found and the robot is back at the
//! help location, after t_r seconds) and fails when it returns FAILURE or is still running at
//! [`SimParams::max_time`].
//!
//! The strategies are interleaved in a paired design: run i of every strategy starts at the same
//! time in the same world (the same people), and `psbt`, `psbt-exact` and `nw` plan with the
//! same seed (the same sampled places); only each run's navigation failures are drawn
//! separately. This compensates time-of-day effects (the reason the paper alternated the
//! strategies) and makes differences between strategies sharper.
//!
//! # Start times
//! - [`StartTimes::Bin`]: uniform within one time bin of the model, on a day drawn uniformly
//!   from `0..days`;
//! - [`StartTimes::Observed`]: uniform over the bins in which the model observed any cell (for
//!   the demo world: the patrol's working hours), on a random day.
//!
//! For a replayed log the clock is the log's: a run starts at the log time
//! `start + offset` (a fixed offset, or uniform over the log's span), and the model is
//! planned for the bin of that time unless a bin is given.
//!
//! # Checkpoints
//! Every record keeps its plan's predicted p_s,T(t) under both engines at the checkpoint times
//! [`TrialParams::checkpoints`] (by default the quarters of t_max: 50, 100, 150, 200 s for the
//! paper's t_max = 200 s; t_max is always one of them), for comparing the predictions with the
//! realised outcome "found and back at the help location by t" ([`RunRecord::returned_by`];
//! see [`super::calibration`]).
//!
//! # Determinism
//! Run i at place p draws its start time, plan seed and people from seeds derived from
//! (seed, p, i), and each strategy's navigation failures from (seed, p, i, strategy); runs are
//! simulated in parallel (rayon) and collected in order, so the records never depend on the
//! number of threads.

use std::collections::BTreeMap;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;
use thiserror::Error;

use super::leaves::{LeafKind, LeafOutcome, SearchLeaf, executable_tree, step_name};
use super::mix_seed;
use super::people::{Crowd, People};
use super::robot::{Robot, RobotPose};
use super::sim::{SimParams, SimWorld, Simulator};
use crate::world::PathCache;
use person_search_core::grid::Point;
use person_search_core::model::PeopleModel;
use person_search_core::planner::{
    HelpContext, Plan, PlanRates, PlannerError, PlannerParams, Strategy,
};
use person_search_core::planning::DistanceField;
use person_search_core::runtime::{Executor, Status};
use person_search_core::stats::Summary;

const STREAM_START: u64 = 0x0053_5441_5254;
const STREAM_PLAN: u64 = 0x504c_414e;
const STREAM_PEOPLE: u64 = 0x5045_4f50_4c45;
const STREAM_ROBOT: u64 = 0x0052_4f42_4f54;

/// A help location of the trials.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HelpPlace {
    /// Name used in the tables (`stor`, or the coordinates).
    pub name: String,
    /// Position, map frame.
    pub point: Point,
}

/// When the runs start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum StartTimes {
    /// Within one time bin of the model (and planned for it).
    Bin(usize),
    /// Within the bins where the model observed anything.
    Observed,
}

/// Parameters of the trials.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrialParams {
    /// Runs per strategy and help location (default: 100).
    pub runs: usize,
    /// Seed (default: 1).
    pub seed: u64,
    /// Strategies, in report order (default: all eight).
    pub strategies: Vec<Strategy>,
    /// Start times (default: observed bins).
    pub start: StartTimes,
    /// Days the start times are spread over (default: 5, the paper's five working days).
    pub days: u32,
    /// Replay only: the log offset of every run's start, seconds (default: uniform over the
    /// log's span).
    pub replay_offset: Option<f64>,
    /// Only start within this window of the period, `[from, until)` in seconds (e.g. working
    /// hours 08:00–18:00 = (28 800, 64 800)); it is intersected with the start bins (default:
    /// none).
    pub window: Option<(f64, f64)>,
    /// The simulated robot.
    pub sim: SimParams,
    /// Times t (seconds, in (0, t_max]) at which every run's predicted p_s,T(t) is kept and
    /// compared with the realised outcome; empty (the default): the quarters of t_max. They
    /// are sorted, duplicates dropped, and t_max is added when missing
    /// ([`TrialParams::checkpoint_times`]).
    pub checkpoints: Vec<f64>,
}

impl TrialParams {
    /// The checkpoint times for the planner's `t_max`: [`TrialParams::checkpoints`] sorted
    /// without duplicates, with `t_max` added, or the quarters of `t_max` when none is given.
    ///
    /// # Errors
    /// [`TrialError::Params`] when a checkpoint is not finite, not positive, or after `t_max`.
    pub fn checkpoint_times(&self, t_max: f64) -> Result<Vec<f64>, TrialError> {
        if self.checkpoints.is_empty() {
            return Ok((1..=4).map(|k| t_max * f64::from(k) / 4.0).collect());
        }
        let mut v = Vec::with_capacity(self.checkpoints.len() + 1);
        for &t in &self.checkpoints {
            if !(t.is_finite() && t > 0.0 && t <= t_max) {
                return Err(TrialError::Params(format!(
                    "checkpoint {t} s is invalid (expected 0 < t <= t_max = {t_max} s)"
                )));
            }
            v.push(t);
        }
        v.push(t_max);
        v.sort_by(f64::total_cmp);
        v.dedup();
        Ok(v)
    }
}

impl Default for TrialParams {
    fn default() -> Self {
        Self {
            runs: 100,
            seed: 1,
            strategies: Strategy::ALL.to_vec(),
            start: StartTimes::Observed,
            days: 5,
            replay_offset: None,
            window: None,
            sim: SimParams::default(),
            checkpoints: Vec::new(),
        }
    }
}

/// Errors of the trials.
#[derive(Debug, Error)]
pub enum TrialError {
    /// A parameter is invalid.
    #[error("invalid trial parameter: {0}")]
    Params(String),
    /// The model cannot give the rates the planner was asked to use.
    #[error("{0}")]
    Rates(PlannerError),
    /// A help location cannot be used.
    #[error("{name}: {}", help_reason(.cause))]
    Help {
        /// Its name.
        name: String,
        /// Its position.
        point: Point,
        /// Why.
        cause: PlannerError,
    },
    /// Planning failed in a run.
    #[error("run {run} from {place}, strategy {strategy}: {cause}")]
    Plan {
        /// Help location name.
        place: String,
        /// Run index.
        run: usize,
        /// Strategy.
        strategy: Strategy,
        /// Why.
        cause: PlannerError,
    },
    /// The analysis of a plan failed.
    #[error("run {run} from {place}, strategy {strategy}: analysing the plan: {message}")]
    Analysis {
        /// Help location name.
        place: String,
        /// Run index.
        run: usize,
        /// Strategy.
        strategy: Strategy,
        /// The engine's message.
        message: String,
    },
}

/// The reason a help location cannot be used, without the planner's "help location:" prefix.
fn help_reason(e: &PlannerError) -> String {
    match e {
        PlannerError::Help(p) => p.to_string(),
        other => other.to_string(),
    }
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum RunEnd {
    /// Found a person and returned to the help location (success).
    Returned,
    /// Every wait and search failed; `cause` is how the last one ended (`timeout`,
    /// `arrived`, `navigation`, `no-route`).
    SearchFailed,
    /// A person was found, but the return failed.
    ReturnFailed,
    /// The tree was still running at the time limit.
    TimeLimit,
}

impl RunEnd {
    /// The report id.
    pub fn id(self) -> &'static str {
        match self {
            RunEnd::Returned => "returned",
            RunEnd::SearchFailed => "search-failed",
            RunEnd::ReturnFailed => "return-failed",
            RunEnd::TimeLimit => "time-limit",
        }
    }
}

/// What the execution of one tree gave.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutcome {
    /// Whether the tree returned SUCCESS.
    pub success: bool,
    /// How it ended.
    pub end: RunEnd,
    /// How the deciding leaf ended (`found`, `timeout`, `arrived`, `navigation`, `no-route`,
    /// `returned`, `halted`).
    pub cause: &'static str,
    /// Seconds from the start until the tree returned (or the time limit); for a success, t_r.
    pub duration: f64,
    /// Seconds from the start until the person was found.
    pub found_after: Option<f64>,
    /// The leaf that found the person, and its kind.
    pub found_by: Option<(String, LeafKind)>,
    /// The found person's id.
    pub person: Option<u64>,
    /// Metres driven.
    pub distance: f64,
    /// Number of leaves started.
    pub leaves_started: usize,
}

/// Executes `plan`'s tree in the simulator from the plan's help location at clock time `t0`:
/// ticks the tree once per step until it returns or [`SimParams::max_time`] has passed.
pub fn run_plan<'w>(
    plan: &Plan,
    world: &'w SimWorld<'w>,
    home: Option<&'w DistanceField>,
    crowd: Crowd<'w>,
    params: &SimParams,
    t0: f64,
    seed: u64,
) -> RunOutcome {
    let start = RobotPose {
        position: plan.help,
        yaw: 0.0,
    };
    let mut sim = Simulator::new(world, home, *params, crowd, t0, start, seed);
    let mut ex = Executor::new(executable_tree(plan));
    let max_ticks = (params.max_time / params.dt).ceil() as u64 + 1;
    let status = ex.run(&mut sim, max_ticks, Simulator::step);
    if status == Status::Running {
        ex.halt(&mut sim);
    }
    let leaves: Vec<&SearchLeaf> = ex.leaves().collect();
    let found = leaves.iter().find_map(|l| match l.record().outcome {
        Some(LeafOutcome::Found(f)) if l.kind() != LeafKind::Return => Some((l, f)),
        _ => None,
    });
    let ret = leaves.last().map(|l| l.record().outcome);
    let last_child = leaves
        .iter()
        .filter(|l| l.kind() != LeafKind::Return && l.record().starts > 0)
        .max_by(|a, b| {
            a.record()
                .started
                .unwrap_or(f64::NEG_INFINITY)
                .total_cmp(&b.record().started.unwrap_or(f64::NEG_INFINITY))
        });
    let (end, cause) = match status {
        Status::Success => (RunEnd::Returned, "returned"),
        Status::Running => (RunEnd::TimeLimit, "halted"),
        Status::Failure => match ret {
            Some(Some(o @ LeafOutcome::NavigationFailed(_))) => (RunEnd::ReturnFailed, o.id()),
            _ => (
                RunEnd::SearchFailed,
                last_child
                    .and_then(|l| l.record().outcome)
                    .map_or("none", |o| o.id()),
            ),
        },
    };
    RunOutcome {
        success: status == Status::Success,
        end,
        cause,
        duration: sim.now() - t0,
        found_after: found.map(|(_, f)| f.time - t0),
        found_by: found.map(|(l, _)| (l.name().to_string(), l.kind())),
        person: found.map(|(_, f)| f.person),
        distance: sim.odometer(),
        leaves_started: leaves.iter().filter(|l| l.record().starts > 0).count(),
    }
}

/// A plan's prediction under one engine.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Prediction {
    /// p_s,T(t_max).
    pub p_success: f64,
    /// μ_T⁻¹ (the model's expected time to success, return included), seconds.
    pub mtts: Option<f64>,
}

/// One run of one strategy.
#[derive(Debug, Clone, PartialEq)]
pub struct RunRecord {
    /// Help location index.
    pub place: usize,
    /// Strategy.
    pub strategy: Strategy,
    /// Run index (0-based; the same index is the same start time and people for every
    /// strategy).
    pub run: usize,
    /// Clock time of the start, seconds (since 00:00 of day 0; a replay: log time).
    pub start: f64,
    /// The model bin the plan was made for.
    pub bin: usize,
    /// The executed tree's Fallback children (`W_P0 S_P0_P1 …`).
    pub tree: String,
    /// The strategy's own prediction (its engine: `dtmc`, or `schedule` for `psbt-exact`).
    pub predicted: Prediction,
    /// The exact prediction (`schedule`).
    pub exact: Prediction,
    /// What happened.
    pub outcome: RunOutcome,
    /// The strategy's own predicted p_s,T(t) at each of [`Trials::checkpoints`].
    pub predicted_at: Vec<f64>,
    /// The exact (`schedule`) p_s,T(t) at each of [`Trials::checkpoints`].
    pub exact_at: Vec<f64>,
}

/// Slack of [`RunRecord::returned_by`]: the simulator's clock is a floating-point sum of
/// steps, so a run back after exactly t seconds may read t + 1e-10.
pub const CLOCK_SLACK: f64 = 1e-6;

impl RunRecord {
    /// The realised outcome at time `t`: a person was found and the robot was back at the help
    /// location by `t` seconds after the start (success and t_r ≤ t, to [`CLOCK_SLACK`]).
    pub fn returned_by(&self, t: f64) -> bool {
        self.outcome.success && self.outcome.duration <= t + CLOCK_SLACK
    }
}

/// p_s,T(t) of `curves` at time `t`: the grid value at a grid time, else linear interpolation
/// between the neighbouring grid times (clamped to the horizon).
pub fn success_at(curves: &person_search_sbt::Curves, t: f64) -> f64 {
    let p = curves.p_success();
    let Some(last) = p.len().checked_sub(1) else {
        return 0.0;
    };
    if let Some((s, _)) = curves.at(t) {
        return s;
    }
    let x = (t / curves.grid().dt()).clamp(0.0, last as f64);
    let k = (x.floor() as usize).min(last);
    let k1 = (k + 1).min(last);
    let w = x - k as f64;
    p[k] + w * (p[k1] - p[k])
}

/// The records of the trials, with the parameters and places they were run with.
#[derive(Debug, Clone)]
pub struct Trials {
    /// The help locations (as used: snapped to free space).
    pub places: Vec<HelpPlace>,
    /// The records: place by place, run by run, strategies interleaved.
    pub records: Vec<RunRecord>,
    /// Warnings (help locations moved, …).
    pub warnings: Vec<String>,
    /// The checkpoint times of [`RunRecord::predicted_at`] and [`RunRecord::exact_at`],
    /// increasing, the last one t_max.
    pub checkpoints: Vec<f64>,
}

impl Trials {
    /// The runs of one help location and strategy, in run order.
    pub fn runs_of(&self, place: usize, strategy: Strategy) -> Vec<&RunRecord> {
        self.records
            .iter()
            .filter(|r| r.place == place && r.strategy == strategy)
            .collect()
    }
}

/// The inputs of the trials.
#[derive(Debug, Clone, Copy)]
pub struct TrialInputs<'a> {
    /// The simulated world (map, planning space, sight).
    pub world: &'a SimWorld<'a>,
    /// The people model the robot plans with.
    pub model: &'a PeopleModel,
    /// Planner parameters.
    pub planner: &'a PlannerParams,
    /// The people of the simulated world.
    pub people: &'a People,
    /// Help locations.
    pub places: &'a [HelpPlace],
}

fn check(params: &TrialParams, inputs: &TrialInputs<'_>) -> Result<Vec<usize>, TrialError> {
    let bad = |m: String| Err(TrialError::Params(m));
    if params.runs == 0 {
        return bad("runs = 0 (expected at least 1)".into());
    }
    if params.strategies.is_empty() {
        return bad("no strategy given".into());
    }
    if inputs.places.is_empty() {
        return bad("no help location given".into());
    }
    if params.days == 0 {
        return bad("days = 0 (expected at least 1)".into());
    }
    params.checkpoint_times(inputs.planner.actions.t_max)?;
    params
        .sim
        .validate()
        .map_err(|m| TrialError::Params(format!("sim: {m}")))?;
    if let Some(o) = params.replay_offset
        && !(o.is_finite() && o >= 0.0)
    {
        return bad(format!("replay offset = {o} (expected seconds >= 0)"));
    }
    let tb = inputs.model.bins();
    if let Some((a, b)) = params.window
        && !(a.is_finite() && b.is_finite() && 0.0 <= a && a < b && b <= tb.period())
    {
        return bad(format!(
            "start window [{a}, {b}) s is invalid (expected 0 <= from < until <= the period {} s)",
            tb.period()
        ));
    }
    let bins = tb.count();
    let chosen = match params.start {
        StartTimes::Bin(k) if k >= bins => {
            return bad(format!(
                "bin {k} is out of range (the model has bins 0 to {})",
                bins - 1
            ));
        }
        StartTimes::Bin(k) => vec![k],
        StartTimes::Observed => {
            let v: Vec<usize> = (0..bins)
                .filter(|&b| inputs.model.observed_count(b) > 0)
                .collect();
            if v.is_empty() {
                return bad("the model has no observed cell in any time bin".into());
            }
            v
        }
    };
    // Keep the bins that overlap the window.
    let kept: Vec<usize> = chosen
        .into_iter()
        .filter(|&k| window_of(tb, k, params.window).is_some())
        .collect();
    if kept.is_empty() {
        return bad(format!(
            "the start window {:?} overlaps none of the start bins",
            params.window
        ));
    }
    Ok(kept)
}

/// The part of bin `k` inside the window, `(from, until)` in seconds of the period.
fn window_of(
    tb: &person_search_core::model::TimeBins,
    k: usize,
    window: Option<(f64, f64)>,
) -> Option<(f64, f64)> {
    let (mut a, mut b) = (tb.bin_start(k), tb.bin_end(k));
    if let Some((wa, wb)) = window {
        a = a.max(wa);
        b = b.min(wb);
    }
    (b > a).then_some((a, b))
}

/// The start time and planning bin of run `run` at place `place`.
fn start_of(
    params: &TrialParams,
    inputs: &TrialInputs<'_>,
    bins: &[usize],
    place: usize,
    run: usize,
) -> (f64, usize) {
    let mut rng = ChaCha8Rng::seed_from_u64(mix_seed(
        params.seed,
        &[STREAM_START, place as u64, run as u64],
    ));
    let tb = inputs.model.bins();
    if let People::Replay(r) = inputs.people {
        let offset = params
            .replay_offset
            .unwrap_or_else(|| rng.random::<f64>() * r.span());
        let t0 = r.start() + offset;
        let bin = match params.start {
            StartTimes::Bin(k) => k,
            StartTimes::Observed => tb.bin_of(t0),
        };
        return (t0, bin);
    }
    let bin = bins[rng.random_range(0..bins.len())];
    let day = f64::from(rng.random_range(0..params.days));
    // `check` kept only bins that overlap the window.
    let (a, b) = window_of(tb, bin, params.window).unwrap_or((tb.bin_start(bin), tb.bin_end(bin)));
    let t0 = day * tb.period() + a + rng.random::<f64>() * (b - a);
    (t0, bin)
}

/// How many help contexts [`run_trials`] keeps alive per worker thread.
///
/// A help context holds a distance field over the whole map (a `u32` per cell, and the
/// completed field once a run needs paths beyond `max_distance`): about 14 MB each on the ATC
/// map (2800 × 1200 cells). Every place gets one per start bin used, so keeping them all alive
/// grew with places × start hours (issue 12: 435 contexts, 6.3 GB, for 5 places over 87 hours).
/// The trials build the contexts of at most `CONTEXTS_PER_THREAD` × threads (place, bin)
/// pairs at a time, run their jobs and drop them before the next ones: the ceiling is that
/// many contexts (about 110 MB on ATC with 2 threads), whatever the places and hours.
pub const CONTEXTS_PER_THREAD: usize = 4;

/// Runs the trials; `progress(done, total)` is called after each run of all strategies at one
/// start time (from the worker threads).
///
/// # Memory
/// One rate field per start bin used (the size of that bin of the model) and at most
/// [`CONTEXTS_PER_THREAD`] × threads help contexts (one per (place, bin)) alive at a time: the
/// (place, bin) pairs are taken in order, a batch at a time, and each batch's contexts are
/// dropped after its runs (see [`run_trials_bounded`]).
///
/// # Errors
/// [`TrialError`] for invalid parameters, an unusable help location, or a plan that fails.
pub fn run_trials(
    inputs: &TrialInputs<'_>,
    params: &TrialParams,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Trials, TrialError> {
    let live = CONTEXTS_PER_THREAD * rayon::current_num_threads().max(1);
    run_trials_bounded(inputs, params, progress, live).map(|(trials, _)| trials)
}

/// [`run_trials`] with at most `max_contexts` (at least 1) help contexts alive at a time; also
/// returns the largest number that was alive. The records, places and warnings do not depend
/// on `max_contexts` (nor on the threads): every run's seeds come from (seed, place, run), a
/// context is a pure function of (place, bin), and the results are collected in run order.
///
/// # Errors
/// As [`run_trials`]: the first error in the same order (rate fields by bin, contexts by
/// (place, bin), the contexts' plans of `w` by (place, bin), then the runs in run order).
pub fn run_trials_bounded(
    inputs: &TrialInputs<'_>,
    params: &TrialParams,
    progress: &(dyn Fn(usize, usize) + Sync),
    max_contexts: usize,
) -> Result<(Trials, usize), TrialError> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let bins = check(params, inputs)?;
    let checkpoints = params.checkpoint_times(inputs.planner.actions.t_max)?;
    let n_places = inputs.places.len();
    let jobs: Vec<(usize, usize, f64, usize)> = (0..n_places)
        .flat_map(|p| (0..params.runs).map(move |i| (p, i)))
        .map(|(p, i)| {
            let (t0, bin) = start_of(params, inputs, &bins, p, i);
            (p, i, t0, bin)
        })
        .collect();
    // One rate field per bin used, one help context per (place, bin used), built a batch at a
    // time.
    let used: std::collections::BTreeSet<usize> = jobs.iter().map(|j| j.3).collect();
    let fields: BTreeMap<usize, PlanRates> = used
        .iter()
        .map(|&b| {
            PlanRates::of(inputs.model, b, inputs.planner.rates)
                .map(|r| (b, r))
                .map_err(TrialError::Rates)
        })
        .collect::<Result<_, _>>()?;
    let keys: Vec<(usize, usize)> = (0..n_places)
        .flat_map(|p| fields.keys().map(move |&b| (p, b)))
        .collect();
    // The jobs of each (place, bin), in run order.
    let mut jobs_of: BTreeMap<(usize, usize), Vec<usize>> = BTreeMap::new();
    for (j, &(p, _, _, bin)) in jobs.iter().enumerate() {
        jobs_of.entry((p, bin)).or_default().push(j);
    }
    let live = AtomicUsize::new(0);
    let peak = AtomicUsize::new(0);
    let total = jobs.len();
    let done = AtomicUsize::new(0);
    let mut per_job: Vec<Option<Result<Vec<RunRecord>, TrialError>>> =
        (0..total).map(|_| None).collect();
    let mut warnings: Vec<String> = Vec::new();
    let mut helps: Vec<Option<Point>> = vec![None; n_places];
    // The first failing plan of `w`: reported unless a later context fails.
    let mut w_error: Option<TrialError> = None;
    for batch in keys.chunks(max_contexts.max(1)) {
        let skip_runs = w_error.is_some();
        // Each (place, bin) of the batch: its context, its plan of `w` and its runs (in
        // parallel, and the runs of one context too); the context is dropped at the end.
        let outs: Vec<Result<KeyOut, TrialError>> = batch
            .par_iter()
            .map(|&(p, b)| {
                let place = &inputs.places[p];
                let ctx = fields[&b]
                    .context(inputs.world.space(), place.point, inputs.planner)
                    .map_err(|cause| TrialError::Help {
                        name: place.name.clone(),
                        point: place.point,
                        cause,
                    })?;
                let ctx = Counted::new(ctx, &live, &peak);
                let w = ctx
                    .ctx
                    .plan(Strategy::W, 0)
                    .map(|plan| plan.warnings)
                    .map_err(|cause| TrialError::Plan {
                        place: place.name.clone(),
                        run: 0,
                        strategy: Strategy::W,
                        cause,
                    });
                let runs = if skip_runs || w.is_err() {
                    Vec::new()
                } else {
                    jobs_of
                        .get(&(p, b))
                        .map_or(&[][..], Vec::as_slice)
                        .par_iter()
                        .map_init(PathCache::default, |cache, &j| {
                            let (p, i, t0, bin) = jobs[j];
                            let out = run_job(
                                inputs,
                                params,
                                &checkpoints,
                                &ctx.ctx,
                                cache,
                                p,
                                i,
                                t0,
                                bin,
                            );
                            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                            progress(d, total);
                            (j, out)
                        })
                        .collect()
                };
                Ok(KeyOut {
                    help: ctx.ctx.help(),
                    w,
                    runs,
                })
            })
            .collect();
        for (&(p, bin), out) in batch.iter().zip(outs) {
            // The first error in place order, whatever the threads did (earlier batches had
            // none).
            let out = out?;
            if w_error.is_some() {
                // The result is an error; only a later context's error could replace it.
                continue;
            }
            // The help contexts' warnings (a help location moved into free space, a bin without
            // admissible cells), once each; the plan of `w` carries exactly those.
            let plan_warnings = match out.w {
                Ok(w) => w,
                Err(e) => {
                    w_error = Some(e);
                    continue;
                }
            };
            helps[p].get_or_insert(out.help);
            for w in plan_warnings {
                let w = if w.contains(&format!("time bin {bin}")) {
                    format!("{}: {w}", inputs.places[p].name)
                } else {
                    format!("{} (bin {bin}): {w}", inputs.places[p].name)
                };
                let w = w.replace(
                    &format!(" (bin {bin}): the help location"),
                    ": the help location",
                );
                if !warnings.contains(&w) {
                    warnings.push(w);
                }
            }
            for (j, r) in out.runs {
                per_job[j] = Some(r);
            }
        }
    }
    if let Some(e) = w_error {
        return Err(e);
    }
    let places = inputs
        .places
        .iter()
        .zip(helps)
        .map(|(place, help)| HelpPlace {
            name: place.name.clone(),
            point: help.expect("one context per place and bin"),
        })
        .collect();
    let mut records = Vec::with_capacity(total * params.strategies.len());
    for r in per_job {
        records.extend(r.expect("every job ran")?);
    }
    Ok((
        Trials {
            places,
            records,
            warnings,
            checkpoints,
        },
        peak.load(Ordering::Relaxed),
    ))
}

/// What one (place, bin) of [`run_trials_bounded`] gives.
struct KeyOut {
    help: Point,
    /// The warnings of the context's plan of `w`.
    w: Result<Vec<String>, TrialError>,
    /// Its runs: (job index, records).
    runs: Vec<(usize, Result<Vec<RunRecord>, TrialError>)>,
}

/// A help context counted while it is alive (for [`run_trials_bounded`]'s bound).
struct Counted<'c, 'a> {
    ctx: HelpContext<'a>,
    live: &'c std::sync::atomic::AtomicUsize,
}

impl<'c, 'a> Counted<'c, 'a> {
    fn new(
        ctx: HelpContext<'a>,
        live: &'c std::sync::atomic::AtomicUsize,
        peak: &std::sync::atomic::AtomicUsize,
    ) -> Self {
        use std::sync::atomic::Ordering;
        let now = live.fetch_add(1, Ordering::SeqCst) + 1;
        peak.fetch_max(now, Ordering::SeqCst);
        Counted { ctx, live }
    }
}

impl Drop for Counted<'_, '_> {
    fn drop(&mut self) {
        self.live.fetch_sub(1, std::sync::atomic::Ordering::SeqCst);
    }
}

fn run_job(
    inputs: &TrialInputs<'_>,
    params: &TrialParams,
    checkpoints: &[f64],
    ctx: &HelpContext<'_>,
    cache: &mut PathCache,
    p: usize,
    i: usize,
    t0: f64,
    bin: usize,
) -> Result<Vec<RunRecord>, TrialError> {
    let labels = [p as u64, i as u64];
    let plan_seed = mix_seed(params.seed, &[STREAM_PLAN, labels[0], labels[1]]);
    let people_seed = mix_seed(params.seed, &[STREAM_PEOPLE, labels[0], labels[1]]);
    let t1 = t0 + params.sim.max_time + 1.0;
    let crowd = Crowd::new(inputs.people, ctx.rates(), t0, t1, people_seed, cache);
    let place = &inputs.places[p].name;
    // psbt, psbt-exact and nw share their places, paths and tour (planned once).
    let plans = ctx
        .plan_all(&params.strategies, plan_seed)
        .map_err(|cause| {
            // Name the strategy that fails.
            let strategy = params
                .strategies
                .iter()
                .copied()
                .find(|&s| ctx.plan(s, plan_seed).is_err())
                .unwrap_or(params.strategies[0]);
            TrialError::Plan {
                place: place.clone(),
                run: i,
                strategy,
                cause,
            }
        })?;
    let mut out = Vec::with_capacity(params.strategies.len());
    for (&strategy, plan) in params.strategies.iter().zip(&plans) {
        let analysis_error = |e: person_search_sbt::SbtError| TrialError::Analysis {
            place: place.clone(),
            run: i,
            strategy,
            message: e.to_string(),
        };
        let (own, exact) = plan.predictions().map_err(analysis_error)?;
        // Labelled by the strategy's place in `Strategy::ALL`, not in the requested list: a
        // strategy's runs are the same whichever other strategies are asked for (and the
        // default list, `Strategy::ALL`, numbers them as before).
        let k = Strategy::ALL
            .iter()
            .position(|&s| s == strategy)
            .expect("every strategy is in Strategy::ALL");
        let robot_seed = mix_seed(params.seed, &[STREAM_ROBOT, labels[0], labels[1], k as u64]);
        let outcome = run_plan(
            plan,
            inputs.world,
            Some(ctx.field()),
            crowd.clone(),
            &params.sim,
            t0,
            robot_seed,
        );
        let tree = plan
            .tree
            .steps
            .iter()
            .map(|&s| step_name(plan, s))
            .collect::<Vec<_>>()
            .join(" ");
        out.push(RunRecord {
            place: p,
            strategy,
            run: i,
            start: t0,
            bin,
            tree,
            predicted: Prediction {
                p_success: own.curves.final_success(),
                mtts: own.mean_time_to_success(),
            },
            exact: Prediction {
                p_success: exact.curves.final_success(),
                mtts: exact.mean_time_to_success(),
            },
            outcome,
            predicted_at: checkpoints
                .iter()
                .map(|&t| success_at(&own.curves, t))
                .collect(),
            exact_at: checkpoints
                .iter()
                .map(|&t| success_at(&exact.curves, t))
                .collect(),
        });
    }
    Ok(out)
}

/// One line of the paper's Table I: a help location and a strategy.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TableRow {
    /// Help location index.
    pub place: usize,
    /// Strategy.
    pub strategy: Strategy,
    /// Number of runs.
    pub trials: usize,
    /// Successful runs.
    pub successes: usize,
    /// Success rate P (found and back before the run limit, `[simulation] max_time`).
    pub p_success: f64,
    /// The share of runs found and back by t_max (success and t_r ≤ t_max): what
    /// p̄_s,T(t_max) predicts, unlike P, which also counts the runs back later.
    pub p_by_t_max: f64,
    /// t_r over the successful runs, seconds.
    pub t_r: Option<Summary>,
    /// The strategy's predicted μ_r⁻¹ over the runs' plans, seconds (runs whose plan can
    /// succeed).
    pub mu_r_inv: Option<Summary>,
    /// The strategy's predicted p_s,T(t_max) over the runs' plans.
    pub p_s_tmax: Option<Summary>,
    /// The exact (`schedule`) p_s,T(t_max) over the runs' plans.
    pub exact_p_s_tmax: Option<Summary>,
    /// The exact (`schedule`) mean time to success over the runs' plans, seconds.
    pub exact_mtts: Option<Summary>,
    /// Runs by how they ended: returned, search failed, return failed, time limit.
    pub ends: [usize; 4],
    /// Successful runs whose person was found while waiting / while searching.
    pub found_waiting: usize,
    /// See `found_waiting`.
    pub found_searching: usize,
    /// Metres driven per run.
    pub distance: Option<Summary>,
}

/// The table: one row per help location and strategy, in place order then strategy order.
pub fn summarize(trials: &Trials, strategies: &[Strategy]) -> Vec<TableRow> {
    let mut rows = Vec::new();
    for p in 0..trials.places.len() {
        for &s in strategies {
            let runs = trials.runs_of(p, s);
            let ok: Vec<&RunRecord> = runs.iter().copied().filter(|r| r.outcome.success).collect();
            let of = |v: Vec<f64>| Summary::of(&v);
            let mut ends = [0; 4];
            for r in &runs {
                ends[match r.outcome.end {
                    RunEnd::Returned => 0,
                    RunEnd::SearchFailed => 1,
                    RunEnd::ReturnFailed => 2,
                    RunEnd::TimeLimit => 3,
                }] += 1;
            }
            let by_t_max = trials
                .checkpoints
                .last()
                .map_or(0, |&t| runs.iter().filter(|r| r.returned_by(t)).count());
            let share = |k: usize| {
                if runs.is_empty() {
                    0.0
                } else {
                    k as f64 / runs.len() as f64
                }
            };
            let found_kind = |k: LeafKind| {
                ok.iter()
                    .filter(|r| r.outcome.found_by.as_ref().is_some_and(|f| f.1 == k))
                    .count()
            };
            rows.push(TableRow {
                place: p,
                strategy: s,
                trials: runs.len(),
                successes: ok.len(),
                p_success: share(ok.len()),
                p_by_t_max: share(by_t_max),
                t_r: of(ok.iter().map(|r| r.outcome.duration).collect()),
                mu_r_inv: of(runs.iter().filter_map(|r| r.predicted.mtts).collect()),
                p_s_tmax: of(runs.iter().map(|r| r.predicted.p_success).collect()),
                exact_p_s_tmax: of(runs.iter().map(|r| r.exact.p_success).collect()),
                exact_mtts: of(runs.iter().filter_map(|r| r.exact.mtts).collect()),
                ends,
                found_waiting: found_kind(LeafKind::Wait),
                found_searching: found_kind(LeafKind::Search),
                distance: of(runs.iter().map(|r| r.outcome.distance).collect()),
            });
        }
    }
    rows
}
