//! Calibration of the trials' predictions: does a plan that predicts p_s,T(t) = 0.8 find a
//! person and bring them back by t in 80 % of the runs?
//!
//! For each checkpoint time t of [`Trials::checkpoints`] and each help location and strategy
//! (a *cell*), [`calibrate`] compares the mean predicted p_s,T(t) over the cell's runs (the
//! strategy's own engine and the exact `schedule` engine) with the realised share of runs that
//! found a person and were back at the help location by t ([`RunRecord::returned_by`]), with
//! its 95 % and 99 % Wilson score intervals ([`wilson_interval`]). The gap is
//! exact mean − realised share (positive: the model is over-confident). Runs are also pooled per
//! strategy over the help locations and over everything.
//!
//! The Brier score at t_max is the mean of (p − o)² over the runs, p the predicted
//! p_s,T(t_max) and o = 1 when the run was back by t_max; 0 is perfect, always predicting 0.5
//! scores 0.25.
//!
//! The reliability diagram ([`reliability_bins`]) bins all runs by their exact predicted
//! p_s,T(t_max) into equal bins on [0, 1] and compares each bin's mean prediction with its
//! realised frequency.
//!
//! Everything is computed sequentially in record order, so it is as deterministic as the
//! records.

use serde::Serialize;

use super::trials::{RunRecord, Trials};
use person_search_core::planner::Strategy;
use person_search_core::stats::{Interval, Z_95, Z_99, brier_score, wilson_interval};
pub use person_search_core::stats::{ReliabilityBin, reliability_bins};

/// Number of bins of the reliability diagram.
pub const RELIABILITY_BINS: usize = 10;

/// Predicted against realised at one checkpoint time, over a set of runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CheckpointRow {
    /// The time t, seconds.
    pub t: f64,
    /// Number of runs.
    pub runs: usize,
    /// Mean of the strategy's own predicted p_s,T(t) (its engine).
    pub predicted_mean: f64,
    /// Mean of the exact (`schedule`) p_s,T(t).
    pub exact_mean: f64,
    /// Runs that found a person and were back at the help location by t.
    pub realised: usize,
    /// `realised / runs`.
    pub share: f64,
    /// 95 % Wilson score interval of the share.
    pub ci95: Interval,
    /// 99 % Wilson score interval of the share.
    pub ci99: Interval,
    /// `exact_mean − share` (positive: the exact prediction is over-confident).
    pub gap: f64,
    /// Whether `exact_mean` lies in `ci99`.
    pub exact_in_ci99: bool,
    /// Whether `predicted_mean` lies in `ci99`.
    pub predicted_in_ci99: bool,
}

/// The calibration of one help location and strategy.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CellCalibration {
    /// Help location index.
    pub place: usize,
    /// Strategy.
    pub strategy: Strategy,
    /// Number of runs.
    pub runs: usize,
    /// One row per checkpoint.
    pub checkpoints: Vec<CheckpointRow>,
    /// Brier score of the exact p_s,T(t_max).
    pub brier_exact: f64,
    /// Brier score of the strategy's own p_s,T(t_max).
    pub brier_predicted: f64,
}

/// The calibration of one strategy, its runs pooled over the help locations.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StrategyCalibration {
    /// Strategy.
    pub strategy: Strategy,
    /// Number of runs (over all help locations).
    pub runs: usize,
    /// One row per checkpoint, over the pooled runs.
    pub checkpoints: Vec<CheckpointRow>,
    /// Mean |gap| over this strategy's cells, per checkpoint.
    pub mean_abs_gap: Vec<f64>,
    /// Brier score of the exact p_s,T(t_max) over the pooled runs.
    pub brier_exact: f64,
    /// Brier score of the own p_s,T(t_max) over the pooled runs.
    pub brier_predicted: f64,
}

/// Calibration over every run of the trials.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OverallCalibration {
    /// Number of runs.
    pub runs: usize,
    /// Number of (help location, strategy) cells with runs.
    pub cells: usize,
    /// Mean |gap| over the cells, per checkpoint (`None` without cells).
    pub mean_abs_gap: Vec<Option<f64>>,
    /// Brier score of the exact p_s,T(t_max) over all runs (`None` without runs).
    pub brier_exact: Option<f64>,
    /// Brier score of the own p_s,T(t_max) over all runs (`None` without runs).
    pub brier_predicted: Option<f64>,
}

/// The calibration of a set of trials.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Calibration {
    /// The checkpoint times, seconds (the last one is t_max).
    pub checkpoints: Vec<f64>,
    /// One entry per help location and strategy with runs, in place order, then strategy
    /// order.
    pub cells: Vec<CellCalibration>,
    /// One entry per strategy with runs, in strategy order.
    pub strategies: Vec<StrategyCalibration>,
    /// Over everything.
    pub overall: OverallCalibration,
    /// The non-empty bins of the reliability diagram over all runs ([`RELIABILITY_BINS`] bins
    /// of the exact p_s,T(t_max); outcome: back by t_max).
    pub reliability: Vec<ReliabilityBin>,
}

impl Calibration {
    /// The overall mean |gap| at t_max (the last checkpoint).
    pub fn mean_abs_gap_t_max(&self) -> Option<f64> {
        self.overall.mean_abs_gap.last().copied().flatten()
    }
}

/// Predicted against realised at checkpoint `k` (time `t`) over `runs` (at least one).
fn checkpoint_row(runs: &[&RunRecord], k: usize, t: f64) -> CheckpointRow {
    let n = runs.len();
    let nf = n as f64;
    let predicted_mean = runs.iter().map(|r| r.predicted_at[k]).sum::<f64>() / nf;
    let exact_mean = runs.iter().map(|r| r.exact_at[k]).sum::<f64>() / nf;
    let realised = runs.iter().filter(|r| r.returned_by(t)).count();
    let share = realised as f64 / nf;
    let ci = |z| wilson_interval(realised, n, z).expect("at least one run");
    let (ci95, ci99) = (ci(Z_95), ci(Z_99));
    CheckpointRow {
        t,
        runs: n,
        predicted_mean,
        exact_mean,
        realised,
        share,
        ci95,
        ci99,
        gap: exact_mean - share,
        exact_in_ci99: ci99.contains(exact_mean),
        predicted_in_ci99: ci99.contains(predicted_mean),
    }
}

/// The rows of every checkpoint and the two Brier scores at t_max over `runs` (at least one).
fn rows_and_brier(runs: &[&RunRecord], checkpoints: &[f64]) -> (Vec<CheckpointRow>, f64, f64) {
    let rows = checkpoints
        .iter()
        .enumerate()
        .map(|(k, &t)| checkpoint_row(runs, k, t))
        .collect();
    let (exact, own, outcome) = at_t_max(runs.iter().copied(), checkpoints);
    (
        rows,
        brier_score(&exact, &outcome).expect("at least one run"),
        brier_score(&own, &outcome).expect("at least one run"),
    )
}

/// The exact and own p_s,T(t_max) and the outcome "back by t_max" of the runs.
fn at_t_max<'a>(
    runs: impl Iterator<Item = &'a RunRecord>,
    checkpoints: &[f64],
) -> (Vec<f64>, Vec<f64>, Vec<bool>) {
    let t_max = checkpoints.last().copied().unwrap_or(0.0);
    let mut v = (Vec::new(), Vec::new(), Vec::new());
    for r in runs {
        v.0.push(r.exact_at.last().copied().unwrap_or(r.exact.p_success));
        v.1.push(
            r.predicted_at
                .last()
                .copied()
                .unwrap_or(r.predicted.p_success),
        );
        v.2.push(r.returned_by(t_max));
    }
    v
}

fn mean(v: impl Iterator<Item = f64>) -> Option<f64> {
    let (mut s, mut n) = (0.0, 0usize);
    for x in v {
        s += x;
        n += 1;
    }
    (n > 0).then(|| s / n as f64)
}

/// The calibration of `trials` for `strategies` (in report order); help locations and
/// strategies without runs are left out.
pub fn calibrate(trials: &Trials, strategies: &[Strategy]) -> Calibration {
    let checkpoints = &trials.checkpoints;
    let mut cells = Vec::new();
    for p in 0..trials.places.len() {
        for &s in strategies {
            let runs = trials.runs_of(p, s);
            if runs.is_empty() {
                continue;
            }
            let (rows, brier_exact, brier_predicted) = rows_and_brier(&runs, checkpoints);
            cells.push(CellCalibration {
                place: p,
                strategy: s,
                runs: runs.len(),
                checkpoints: rows,
                brier_exact,
                brier_predicted,
            });
        }
    }
    let abs_gaps = |of: &dyn Fn(&CellCalibration) -> bool| -> Vec<Option<f64>> {
        (0..checkpoints.len())
            .map(|k| {
                mean(
                    cells
                        .iter()
                        .filter(|c| of(c))
                        .map(|c| c.checkpoints[k].gap.abs()),
                )
            })
            .collect()
    };
    let mut pooled = Vec::new();
    for &s in strategies {
        let runs: Vec<&RunRecord> = trials.records.iter().filter(|r| r.strategy == s).collect();
        if runs.is_empty() {
            continue;
        }
        let (rows, brier_exact, brier_predicted) = rows_and_brier(&runs, checkpoints);
        pooled.push(StrategyCalibration {
            strategy: s,
            runs: runs.len(),
            checkpoints: rows,
            mean_abs_gap: abs_gaps(&|c| c.strategy == s)
                .into_iter()
                .map(|g| g.unwrap_or(0.0))
                .collect(),
            brier_exact,
            brier_predicted,
        });
    }
    let all = trials
        .records
        .iter()
        .filter(|r| strategies.contains(&r.strategy));
    let (exact, own, outcome) = at_t_max(all, checkpoints);
    let overall = OverallCalibration {
        runs: outcome.len(),
        cells: cells.len(),
        mean_abs_gap: abs_gaps(&|_| true),
        brier_exact: brier_score(&exact, &outcome),
        brier_predicted: brier_score(&own, &outcome),
    };
    Calibration {
        checkpoints: checkpoints.clone(),
        cells,
        strategies: pooled,
        overall,
        reliability: reliability_bins(&exact, &outcome, RELIABILITY_BINS),
    }
}
