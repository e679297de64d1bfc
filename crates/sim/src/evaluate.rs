//! Model-based evaluation of the strategies (paper §V-A, Fig. 5 and 6; docs/evaluation.md §1).
//!
//! Start poses are drawn uniformly from the passable cells of the map's largest connected
//! region. From every pose every strategy plans; its tree is analysed by the strategy's engine
//! (the paper's `dtmc` for all but `psbt-exact`) and, for comparison, exactly (`schedule`),
//! giving p_s,T at the report times and μ_T⁻¹.
//!
//! Poses are independent and run in parallel; pose i plans with a seed derived from
//! (seed, i), so the results never depend on the number of threads.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;
use thiserror::Error;

use person_search_core::grid::Point;
use person_search_core::planner::{PlanRates, PlannerError, PlannerParams, Strategy};
use person_search_core::planning::{NO_COMPONENT, PlanningSpace};
use person_search_core::stats::Summary;

/// The most start poses an evaluation takes.
pub const MAX_STARTS: usize = 1_000_000;

/// Parameters of an evaluation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EvalParams {
    /// Number of start poses (default: 500).
    pub starts: usize,
    /// Seed (default: 1).
    pub seed: u64,
    /// Report times in seconds (default: 20, 40, …, 140, as the paper's Fig. 5).
    pub times: Vec<f64>,
    /// Strategies to compare (default: all eight).
    pub strategies: Vec<Strategy>,
}

impl Default for EvalParams {
    fn default() -> Self {
        Self {
            starts: 500,
            seed: 1,
            times: (1..=7).map(|k| 20.0 * f64::from(k)).collect(),
            strategies: Strategy::ALL.to_vec(),
        }
    }
}

/// Errors of an evaluation.
#[derive(Debug, Error)]
pub enum EvalError {
    /// A parameter is invalid.
    #[error("invalid evaluation parameter: {0}")]
    Params(String),
    /// The map has no passable cell.
    #[error("the map has no free space for the robot (robot radius {0} m)")]
    NoFreeSpace(f64),
    /// Planning failed at a pose.
    #[error("planning from start pose {index} at {point}: {source}")]
    Plan {
        /// Pose index.
        index: usize,
        /// Pose.
        point: Point,
        /// Cause.
        source: PlannerError,
    },
    /// An engine's post-check failed.
    #[error("analysing the {strategy} tree from start pose {index}: {message}")]
    Analysis {
        /// Pose index.
        index: usize,
        /// Strategy.
        strategy: Strategy,
        /// Cause.
        message: String,
    },
}

/// One strategy's result from one pose.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StrategyResult {
    /// The strategy.
    pub strategy: Strategy,
    /// p_s,T at the report times, by the strategy's engine.
    pub p_success: Vec<f64>,
    /// μ_T⁻¹ by the strategy's engine (seconds; `None` when success is impossible).
    pub mtts: Option<f64>,
    /// p_s,T(t_max) by the strategy's engine.
    pub p_success_t_max: f64,
    /// p_s,T at the report times, exact (`schedule`).
    pub exact_p_success: Vec<f64>,
    /// Exact mean time to success (seconds).
    pub exact_mtts: Option<f64>,
    /// Exact p_s,T(t_max).
    pub exact_p_success_t_max: f64,
    /// Exact expected time until back with a helper, a failure by t_max counted as 2·t_max
    /// (`psbt-opt`'s `time` objective, [`person_search_core::planner::opt`]).
    pub exact_expected_time: f64,
    /// Number of Fallback children of the tree.
    pub steps: usize,
    /// How many of them are waits.
    pub waits: usize,
    /// Wall-clock planning time in milliseconds (the only value that is not deterministic).
    pub plan_ms: f64,
}

impl StrategyResult {
    /// p_s at report time `t` (an index): the engine's value, or the exact one.
    pub fn p_at(&self, t: usize, exact: bool) -> f64 {
        if exact {
            self.exact_p_success[t]
        } else {
            self.p_success[t]
        }
    }
}

/// All strategies' results from one pose.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PoseResult {
    /// Pose index.
    pub index: usize,
    /// The help location (as drawn; plans may move it into free space).
    pub point: Point,
    /// One entry per strategy, in the order asked for.
    pub strategies: Vec<StrategyResult>,
}

/// Draws `n` points uniformly over the passable cells of the largest connected region (cell
/// centres jittered uniformly within the cell).
pub fn sample_starts(space: &PlanningSpace, n: usize, seed: u64) -> Vec<Point> {
    let sizes = space.region_sizes();
    let Some((largest, _)) = sizes
        .iter()
        .enumerate()
        .max_by_key(|&(k, s)| (*s, usize::MAX - k))
    else {
        return Vec::new();
    };
    let g = space.geometry();
    let cells: Vec<usize> = (0..g.len())
        .filter(|&k| {
            let c = space.component(k);
            c != NO_COMPONENT && c as usize == largest
        })
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let k = cells[rng.random_range(0..cells.len())];
            let (i, j) = g.coords(k);
            g.grid_to_world(
                i as f64 + rng.random_range(0.05..0.95),
                j as f64 + rng.random_range(0.05..0.95),
            )
        })
        .collect()
}

/// The seed of pose `i` (SplitMix64 of the evaluation seed and the index).
pub fn pose_seed(seed: u64, i: usize) -> u64 {
    let mut z = seed ^ (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Runs the evaluation. `progress(done)` is called after every pose (from worker threads).
///
/// # Errors
/// [`EvalError`] for invalid parameters, a map without free space, or a failed plan.
pub fn evaluate(
    space: &PlanningSpace,
    rates: &PlanRates,
    params: &PlannerParams,
    eval: &EvalParams,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Vec<PoseResult>, EvalError> {
    params.validate().map_err(EvalError::Params)?;
    if eval.starts == 0 || eval.starts > MAX_STARTS {
        return Err(EvalError::Params(format!(
            "starts = {} (expected 1 to {MAX_STARTS})",
            eval.starts
        )));
    }
    if eval.strategies.is_empty() {
        return Err(EvalError::Params("no strategy to evaluate".into()));
    }
    let t_max = params.actions.t_max;
    if let Some(t) = eval
        .times
        .iter()
        .find(|&&t| !(t.is_finite() && t >= 0.0 && t <= t_max))
    {
        let last = eval.times.iter().copied().fold(0.0, f64::max);
        return Err(EvalError::Params(format!(
            "report time {t} s is outside [0, t_max = {t_max} s]: the evaluation reports \
             p_s,T at {:?} s, so t_max (--t-max, [planner.actions] t_max) must be at least \
             {last} s",
            eval.times
        )));
    }
    let starts = sample_starts(space, eval.starts, eval.seed);
    if starts.is_empty() {
        return Err(EvalError::NoFreeSpace(space.robot_radius()));
    }
    let done = std::sync::atomic::AtomicUsize::new(0);
    starts
        .par_iter()
        .enumerate()
        .map(|(index, &point)| {
            let r = evaluate_pose(space, rates, params, eval, index, point);
            let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(n);
            r
        })
        .collect()
}

/// E[time until back with a helper] of an exact curve: ∫₀^{t_max} (1 − p_s,T(t)) dt (the curve
/// is constant between grid times) plus (1 − p_s,T(t_max))·t_max.
pub fn expected_time(a: &person_search_sbt::Analysis) -> f64 {
    let ps = a.curves.p_success();
    let grid = a.curves.grid();
    let k = ps.len() - 1;
    ps[..k].iter().map(|p| (1.0 - p) * grid.dt()).sum::<f64>() + (1.0 - ps[k]) * grid.t_max()
}

fn evaluate_pose(
    space: &PlanningSpace,
    rates: &PlanRates,
    params: &PlannerParams,
    eval: &EvalParams,
    index: usize,
    point: Point,
) -> Result<PoseResult, EvalError> {
    let plan_err = |source| EvalError::Plan {
        index,
        point,
        source,
    };
    let ctx = rates.context(space, point, params).map_err(plan_err)?;
    let plans = ctx
        .plan_all(&eval.strategies, pose_seed(eval.seed, index))
        .map_err(plan_err)?;
    let mut out = Vec::with_capacity(plans.len());
    for plan in plans {
        let s = plan.strategy;
        let err = |e: person_search_sbt::SbtError| EvalError::Analysis {
            index,
            strategy: s,
            message: e.to_string(),
        };
        let (pred, exact) = plan.predictions().map_err(err)?;
        let at = |a: &person_search_sbt::Analysis| -> Vec<f64> {
            eval.times
                .iter()
                .map(|&t| a.curves.at(t).map_or(f64::NAN, |(p, _)| p))
                .collect()
        };
        out.push(StrategyResult {
            strategy: s,
            p_success: at(&pred),
            mtts: pred.mean_time_to_success(),
            p_success_t_max: pred.curves.final_success(),
            exact_p_success: at(&exact),
            exact_mtts: exact.mean_time_to_success(),
            exact_p_success_t_max: exact.curves.final_success(),
            exact_expected_time: expected_time(&exact),
            steps: plan.tree.steps.len(),
            waits: plan
                .tree
                .steps
                .iter()
                .filter(|st| matches!(st, person_search_core::planner::Step::Wait { .. }))
                .count(),
            plan_ms: plan.timings.total,
        });
    }
    Ok(PoseResult {
        index,
        point,
        strategies: out,
    })
}

/// Per-strategy summaries (deterministic: planning times are only in the per-pose rows).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StrategySummary {
    /// The strategy.
    pub strategy: Strategy,
    /// Its analysis engine.
    pub engine: &'static str,
    /// Summary of p_s,T at each report time (engine values).
    pub p_success: Vec<Summary>,
    /// The same for the exact values.
    pub exact_p_success: Vec<Summary>,
    /// Summary of μ_T⁻¹ (engine), over poses where success is possible.
    pub mtts: Option<Summary>,
    /// Summary of the exact mean time to success.
    pub exact_mtts: Option<Summary>,
}

/// PSBT against the best other strategy at one report time.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// Report time (s).
    pub t: f64,
    /// The best other strategy by mean engine value.
    pub best_other: Strategy,
    /// Mean over poses of (PSBT − best other), engine values.
    pub mean_difference: f64,
    /// The same relative to the other's mean, in percent.
    pub relative_percent: f64,
    /// Median of PSBT minus median of the other.
    pub median_difference: f64,
    /// Mean over poses of (PSBT − best other) in exact values (best other chosen by exact
    /// mean).
    pub exact_mean_difference: f64,
    /// The best other strategy by exact mean.
    pub exact_best_other: Strategy,
    /// Fraction of poses where PSBT's engine value is at least W's.
    pub psbt_at_least_w: Option<f64>,
}

/// The evaluation summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EvalSummary {
    /// Report times.
    pub times: Vec<f64>,
    /// Number of poses.
    pub poses: usize,
    /// Per strategy.
    pub strategies: Vec<StrategySummary>,
    /// PSBT minus the best other strategy at each report time (when PSBT was evaluated).
    pub psbt_vs_best_other: Vec<Comparison>,
}

/// Summarises the results.
pub fn summarize(results: &[PoseResult], eval: &EvalParams) -> EvalSummary {
    let column = |k: usize, f: &dyn Fn(&StrategyResult) -> f64| -> Vec<f64> {
        results.iter().map(|r| f(&r.strategies[k])).collect()
    };
    let mut strategies = Vec::new();
    for (k, &s) in eval.strategies.iter().enumerate() {
        let per_time = |exact: bool| -> Vec<Summary> {
            (0..eval.times.len())
                .filter_map(|t| Summary::of(&column(k, &|r| r.p_at(t, exact))))
                .collect()
        };
        let finite =
            |v: Vec<f64>| -> Vec<f64> { v.into_iter().filter(|x| x.is_finite()).collect() };
        strategies.push(StrategySummary {
            strategy: s,
            engine: s.engine().id(),
            p_success: per_time(false),
            exact_p_success: per_time(true),
            mtts: Summary::of(&finite(column(k, &|r| r.mtts.unwrap_or(f64::NAN)))),
            exact_mtts: Summary::of(&finite(column(k, &|r| r.exact_mtts.unwrap_or(f64::NAN)))),
        });
    }
    let mut comparisons = Vec::new();
    if let Some(ps) = eval.strategies.iter().position(|&s| s == Strategy::Psbt) {
        let w = eval.strategies.iter().position(|&s| s == Strategy::W);
        for (t_idx, &t) in eval.times.iter().enumerate() {
            let p = |k: usize, exact: bool| column(k, &|r| r.p_at(t_idx, exact));
            let means = |exact: bool| -> Vec<f64> {
                (0..eval.strategies.len())
                    .map(|k| p(k, exact).iter().sum::<f64>() / results.len().max(1) as f64)
                    .collect()
            };
            let (means, exact_means) = (means(false), means(true));
            let best = |means: &[f64]| {
                (0..eval.strategies.len())
                    .filter(|&k| {
                        k != ps
                            && !matches!(
                                eval.strategies[k],
                                Strategy::PsbtExact | Strategy::PsbtOpt
                            )
                    })
                    .max_by(|&a, &b| means[a].total_cmp(&means[b]))
            };
            let (Some(b), Some(be)) = (best(&means), best(&exact_means)) else {
                continue;
            };
            let diff = |k: usize, exact: bool| -> f64 {
                let (a, c) = (p(ps, exact), p(k, exact));
                a.iter().zip(&c).map(|(x, y)| x - y).sum::<f64>() / a.len().max(1) as f64
            };
            let med = |k: usize| {
                Summary::of(&column(k, &|r| r.p_success[t_idx])).map_or(f64::NAN, |s| s.median)
            };
            let (other_mean, mean_difference) = (means[b], diff(b, false));
            comparisons.push(Comparison {
                t,
                best_other: eval.strategies[b],
                mean_difference,
                relative_percent: if other_mean > 0.0 {
                    100.0 * mean_difference / other_mean
                } else {
                    f64::NAN
                },
                median_difference: med(ps) - med(b),
                exact_mean_difference: diff(be, true),
                exact_best_other: eval.strategies[be],
                psbt_at_least_w: w.map(|w| {
                    results
                        .iter()
                        .filter(|r| {
                            r.strategies[ps].p_success[t_idx]
                                >= r.strategies[w].p_success[t_idx] - 1e-12
                        })
                        .count() as f64
                        / results.len().max(1) as f64
                }),
            });
        }
    }
    EvalSummary {
        times: eval.times.clone(),
        poses: results.len(),
        strategies,
        psbt_vs_best_other: comparisons,
    }
}
