//! The files of `person-search trials` (docs/formats.md §11): `runs.csv` (one row per run), `table.json`
//! and `table.md` (the paper's Table I), `calibration.json` and `calibration.md` (the
//! predictions against the realised outcomes).
//!
//! # `runs.csv`
//! One row per run, place by place, run by run, the strategies interleaved (run i of every
//! strategy started at the same time in the same world). Columns:
//!
//! | column | meaning |
//! |---|---|
//! | `place`, `x`, `y` | help location name and position (m, map frame, as used) |
//! | `strategy` | `psbt`, `psbt-exact`, `gm`, `gc`, `rnd`, `w`, `nw` |
//! | `run` | run index (0-based) |
//! | `start_s`, `start` | clock time of the start: seconds since 00:00 of day 0 (a replay: log seconds), and as `d<day> HH:MM:SS` |
//! | `bin` | model time bin the plan was made for |
//! | `success` | `1` when the tree returned SUCCESS (found a person and returned), else `0` |
//! | `t_r` | seconds from the start until back at the help location (successes only) |
//! | `found_after` | seconds from the start until the person was found (empty when no one was) |
//! | `found_by`, `found_kind` | the leaf that found the person (`W_P2`, `S_P0_P1`) and its kind (`wait`, `search`) |
//! | `person` | the simulator's id of the found person |
//! | `end` | `returned`, `search-failed` (every wait and search failed), `return-failed`, `time-limit` |
//! | `cause` | how the deciding leaf ended: `returned`, `timeout`, `arrived`, `navigation`, `no-route`, `halted` |
//! | `duration` | seconds until the tree returned (t_r for a success) |
//! | `distance_m` | metres driven |
//! | `leaves` | leaves started |
//! | `predicted_p_s`, `predicted_mtts` | the strategy's own prediction (its engine): p_s,T(t_max) and μ_r⁻¹ (s) |
//! | `exact_p_s`, `exact_mtts` | the same from the exact `schedule` engine |
//! | `tree` | the Fallback children of the executed tree, space-separated (the return `R_P0` follows) |
//! | `predicted_p_s_<t>`, `exact_p_s_<t>` | for each checkpoint t (seconds, e.g. `predicted_p_s_50`; by default 50, 100, 150, 200): the plan's p_s,T(t) by the strategy's own engine and by `schedule` (the last checkpoint is t_max, equal to `predicted_p_s` and `exact_p_s`) |
//!
//! The realised outcome the calibration compares with p_s,T(t) is "found a person and back at
//! the help location by t": `success` = 1 and `t_r` ≤ t.
//!
//! Times are rounded to milliseconds, probabilities to 10⁻⁶. Nothing depends on the wall
//! clock or the number of threads.
//!
//! # `table.json`
//! `{"schema": "person-search/trials/1", "people", "inputs", "runs", "seed", "strategies",
//! "start_times", "days", "t_max", "simulation", "places": [{name, x, y}], "rows": [...],
//! "warnings"}`; each row: `place`, `strategy`, `method`, `trials`, `successes`, `p_success`
//! (found and back before the run limit), `p_success_by_t_max` (found and back by t_max, what
//! p̄_s,T(t_max) predicts), `t_r` (summary of the successful runs: `n, mean, std, min, q1, median, q3, max,
//! whisker_low, whisker_high`, or null), `model {engine, mu_r_inv, p_s_t_max}` (summaries
//! over the runs' plans; the paper's μ̄_r⁻¹ and p̄_s,T(t_max) are their `mean` ± `std`),
//! `exact {mu_r_inv, p_s_t_max}` (the same from `schedule`), `ends {returned, search-failed,
//! return-failed, time-limit}`, `found {waiting, searching}`, `distance_m` (summary).
//!
//! # `table.md`
//! The paper's Table I (place, method, trials, P, t̄_r ± std, μ̄_r⁻¹ ± std,
//! p̄_s,T(t_max) ± std, plus the share back by t_max beside the exact p̄_s,T(t_max) it is
//! predicted by), then how the runs ended.
//!
//! # `calibration.json`
//! `{"schema": "person-search/calibration/1", "people", "runs", "seed", "t_max", "interval":
//! "wilson", "outcome", "checkpoints": [t, …], "cells": [...], "strategies": [...], "overall",
//! "reliability"}` (see [`crate::execution::calibration`]):
//! - each of `cells` (one per place and strategy): `place`, `strategy`, `method`, `engine` (the
//!   strategy's own), `runs`, `brier_exact`, `brier_predicted` (at t_max), `checkpoints`: one
//!   row per checkpoint with `t`, `runs`, `predicted_mean` (own engine), `exact_mean`,
//!   `realised` (runs found and back by t), `share`, `ci95` and `ci99` (`{lo, hi}`, Wilson score
//!   intervals of the share), `gap` (exact_mean − share), `exact_in_ci99`,
//!   `predicted_in_ci99`;
//! - each of `strategies`: the same pooled over the places (`strategy`, `method`, `engine`,
//!   `runs`, `brier_exact`, `brier_predicted`, `checkpoints`), plus `mean_abs_gap` (the mean
//!   |gap| over the strategy's cells, one per checkpoint);
//! - `overall`: `runs`, `cells`, `mean_abs_gap` (over all cells, one per checkpoint),
//!   `mean_abs_gap_t_max`, `brier_exact`, `brier_predicted` (over all runs);
//! - `reliability`: `bins` (10), `forecast` and `outcome` (what is binned and counted), `rows`:
//!   the non-empty bins of the exact p_s,T(t_max) over all runs, each `index`, `lo`, `hi`,
//!   `runs`, `mean_forecast`, `realised`, `share`, `ci95`.
//!
//! # `calibration.md`
//! Per place and method, for each checkpoint: mean predicted p_s,T(t) (exact in brackets) vs
//! the realised share found and back by t with its 99 % interval, and the Brier scores at
//! t_max; the same pooled per method; the overall numbers; the reliability bins; and how to
//! read them.

use std::fmt::Write as _;

use crate::execution::calibration::{Calibration, CheckpointRow, RELIABILITY_BINS, ReliabilityBin};
use crate::execution::sim::SimParams;
use crate::execution::trials::{StartTimes, TableRow, Trials};
use person_search_core::planner::Strategy;
use person_search_core::stats::Summary;
use serde::Serialize;

/// Schema id of `table.json`.
pub const TABLE_SCHEMA: &str = "person-search/trials/1";

/// Schema id of `calibration.json`.
pub const CALIBRATION_SCHEMA: &str = "person-search/calibration/1";

/// What the trials were run with (for the headers of the files).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrialsMeta {
    /// Where the people came from: `truth`, `model`, `replay`, `calibration`.
    pub people: String,
    /// Input files by role (`map`, `model`, `truth`, `replay`).
    pub inputs: Vec<(String, String)>,
    /// Runs per strategy and place.
    pub runs: usize,
    /// Seed.
    pub seed: u64,
    /// Strategies.
    pub strategies: Vec<Strategy>,
    /// Start times, as text (e.g. `bin 12 (12:00-13:00)`, `observed bins 8-17`).
    pub start_times: String,
    /// Days the start times are spread over.
    pub days: u32,
    /// The planner's t_max, seconds.
    pub t_max: f64,
    /// Period of the model's time bins, seconds (for clock times).
    pub period: f64,
    /// The simulated robot.
    pub simulation: SimParams,
}

/// The table name of a strategy (`PSBT`, `PSBT-exact`, `GM`, …).
pub fn method_name(s: Strategy) -> &'static str {
    match s {
        Strategy::Psbt => "PSBT",
        Strategy::PsbtExact => "PSBT-exact",
        Strategy::Gm => "GM",
        Strategy::Gc => "GC",
        Strategy::Rnd => "RND",
        Strategy::W => "W",
        Strategy::Nw => "NW",
        Strategy::PsbtOpt => "PSBT-OPT",
    }
}

/// A start-times description for [`TrialsMeta::start_times`].
pub fn start_times_text(start: StartTimes, bin_length: f64, observed: &[usize]) -> String {
    match start {
        StartTimes::Bin(k) => format!(
            "bin {k} ({}-{})",
            clock(k as f64 * bin_length),
            clock((k + 1) as f64 * bin_length)
        ),
        StartTimes::Observed => {
            let list: Vec<String> = observed.iter().map(ToString::to_string).collect();
            format!("observed bins {}", list.join(","))
        }
    }
}

fn clock(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    format!("{:02}:{:02}", s / 3600, (s % 3600) / 60)
}

fn clock_of(t: f64, period: f64) -> String {
    let day = (t / period).floor();
    let s = t - day * period;
    let whole = s.floor() as u64;
    format!(
        "d{} {:02}:{:02}:{:02}",
        day as i64,
        whole / 3600,
        (whole % 3600) / 60,
        whole % 60
    )
}

fn ms(v: f64) -> String {
    let r = (v * 1000.0).round() / 1000.0;
    if r == 0.0 { "0".into() } else { r.to_string() }
}

fn prob(v: f64) -> String {
    let r = (v * 1e6).round() / 1e6;
    if r == 0.0 { "0".into() } else { r.to_string() }
}

fn opt(v: Option<f64>, f: fn(f64) -> String) -> String {
    v.map_or_else(String::new, f)
}

/// The text of `runs.csv`.
pub fn runs_csv(trials: &Trials, meta: &TrialsMeta) -> String {
    let mut s = String::from(
        "place,x,y,strategy,run,start_s,start,bin,success,t_r,found_after,found_by,found_kind,\
         person,end,cause,duration,distance_m,leaves,predicted_p_s,predicted_mtts,exact_p_s,\
         exact_mtts,tree",
    );
    for &t in &trials.checkpoints {
        let _ = write!(s, ",predicted_p_s_{t},exact_p_s_{t}", t = ms(t));
    }
    s.push('\n');
    for r in &trials.records {
        let place = &trials.places[r.place];
        let o = &r.outcome;
        let _ = write!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            place.name,
            ms(place.point.x),
            ms(place.point.y),
            r.strategy.id(),
            r.run,
            ms(r.start),
            clock_of(r.start, meta.period),
            r.bin,
            u8::from(o.success),
            if o.success {
                ms(o.duration)
            } else {
                String::new()
            },
            opt(o.found_after, ms),
            o.found_by.as_ref().map_or("", |f| f.0.as_str()),
            o.found_by.as_ref().map_or("", |f| f.1.id()),
            o.person.map_or_else(String::new, |p| p.to_string()),
            o.end.id(),
            o.cause,
            ms(o.duration),
            ms(o.distance),
            o.leaves_started,
            prob(r.predicted.p_success),
            opt(r.predicted.mtts, ms),
            prob(r.exact.p_success),
            opt(r.exact.mtts, ms),
            r.tree,
        );
        for (own, exact) in r.predicted_at.iter().zip(&r.exact_at) {
            let _ = write!(s, ",{},{}", prob(*own), prob(*exact));
        }
        s.push('\n');
    }
    s
}

#[derive(Serialize)]
struct PlaceJson<'a> {
    name: &'a str,
    x: f64,
    y: f64,
}

#[derive(Serialize)]
struct ModelJson {
    engine: &'static str,
    mu_r_inv: Option<Summary>,
    p_s_t_max: Option<Summary>,
}

#[derive(Serialize)]
struct ExactJson {
    mu_r_inv: Option<Summary>,
    p_s_t_max: Option<Summary>,
}

#[derive(Serialize)]
struct EndsJson {
    returned: usize,
    #[serde(rename = "search-failed")]
    search_failed: usize,
    #[serde(rename = "return-failed")]
    return_failed: usize,
    #[serde(rename = "time-limit")]
    time_limit: usize,
}

#[derive(Serialize)]
struct FoundJson {
    waiting: usize,
    searching: usize,
}

#[derive(Serialize)]
struct RowJson<'a> {
    place: &'a str,
    strategy: &'static str,
    method: &'static str,
    trials: usize,
    successes: usize,
    p_success: f64,
    p_success_by_t_max: f64,
    t_r: Option<Summary>,
    model: ModelJson,
    exact: ExactJson,
    ends: EndsJson,
    found: FoundJson,
    distance_m: Option<Summary>,
}

#[derive(Serialize)]
struct TableJson<'a> {
    schema: &'static str,
    people: &'a str,
    inputs: serde_json::Map<String, serde_json::Value>,
    runs: usize,
    seed: u64,
    strategies: Vec<&'static str>,
    start_times: &'a str,
    days: u32,
    t_max: f64,
    simulation: &'a SimParams,
    places: Vec<PlaceJson<'a>>,
    rows: Vec<RowJson<'a>>,
    warnings: &'a [String],
}

/// The text of `table.json`.
///
/// # Errors
/// If a value cannot be encoded (a non-finite number).
pub fn table_json(
    trials: &Trials,
    rows: &[TableRow],
    meta: &TrialsMeta,
) -> Result<String, serde_json::Error> {
    let doc = TableJson {
        schema: TABLE_SCHEMA,
        people: &meta.people,
        inputs: meta
            .inputs
            .iter()
            .map(|(k, v)| (k.clone(), serde_json::Value::String(v.clone())))
            .collect(),
        runs: meta.runs,
        seed: meta.seed,
        strategies: meta.strategies.iter().map(|s| s.id()).collect(),
        start_times: &meta.start_times,
        days: meta.days,
        t_max: meta.t_max,
        simulation: &meta.simulation,
        places: trials
            .places
            .iter()
            .map(|p| PlaceJson {
                name: &p.name,
                x: p.point.x,
                y: p.point.y,
            })
            .collect(),
        rows: rows
            .iter()
            .map(|r| RowJson {
                place: &trials.places[r.place].name,
                strategy: r.strategy.id(),
                method: method_name(r.strategy),
                trials: r.trials,
                successes: r.successes,
                p_success: r.p_success,
                p_success_by_t_max: r.p_by_t_max,
                t_r: r.t_r,
                model: ModelJson {
                    engine: r.strategy.engine().id(),
                    mu_r_inv: r.mu_r_inv,
                    p_s_t_max: r.p_s_tmax,
                },
                exact: ExactJson {
                    mu_r_inv: r.exact_mtts,
                    p_s_t_max: r.exact_p_s_tmax,
                },
                ends: EndsJson {
                    returned: r.ends[0],
                    search_failed: r.ends[1],
                    return_failed: r.ends[2],
                    time_limit: r.ends[3],
                },
                found: FoundJson {
                    waiting: r.found_waiting,
                    searching: r.found_searching,
                },
                distance_m: r.distance,
            })
            .collect(),
        warnings: &trials.warnings,
    };
    let mut s = serde_json::to_string_pretty(&doc)?;
    s.push('\n');
    Ok(s)
}

fn mean_std(s: Option<&Summary>, decimals: usize) -> String {
    s.map_or_else(
        || "–".to_string(),
        |s| format!("{:.d$} ± {:.d$}", s.mean, s.std, d = decimals),
    )
}

/// The text of `table.md`.
pub fn table_md(trials: &Trials, rows: &[TableRow], meta: &TrialsMeta) -> String {
    let mut s = String::from("# Simulated field trials (the paper's Table I)\n\n");
    let inputs: Vec<String> = meta
        .inputs
        .iter()
        .map(|(k, v)| format!("{k} `{v}`"))
        .collect();
    let _ = writeln!(
        s,
        "People: **{}**; {} runs per method and place, seed {}, start times: {} over {} day(s); \
         robot {} m/s, l_fail {} m, r = {} m, found after {} s in view (field of view {}°, \
         sight {}), time step {} s, runs stopped after {} s.\n\nInputs: {}.\n",
        meta.people,
        meta.runs,
        meta.seed,
        meta.start_times,
        meta.days,
        meta.simulation.speed,
        meta.simulation.l_fail,
        meta.simulation.detection_radius,
        meta.simulation.confirm_time,
        meta.simulation.fov_deg,
        meta.simulation.sight.id(),
        meta.simulation.dt,
        meta.simulation.max_time,
        inputs.join(", ")
    );
    let t_max = meta.t_max;
    let _ = writeln!(
        s,
        "| Place | Method | Trials | P | t̄_r [s] | μ̄_r⁻¹ [s] | p̄_s,T({t_max} s) | back by {t_max} s | exact p̄_s,T({t_max} s) |"
    );
    s.push_str("|---|---|---:|---:|---:|---:|---:|---:|---:|\n");
    for r in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.1} % | {} | {} | {} | {:.1} % | {} |",
            trials.places[r.place].name,
            method_name(r.strategy),
            r.trials,
            100.0 * r.p_success,
            mean_std(r.t_r.as_ref(), 1),
            mean_std(r.mu_r_inv.as_ref(), 1),
            mean_std(r.p_s_tmax.as_ref(), 2),
            100.0 * r.p_by_t_max,
            mean_std(r.exact_p_s_tmax.as_ref(), 2),
        );
    }
    s.push_str(
        "\nP: the share of runs found a person and back at the help location before the run \
         limit; back by t_max: the share back by t_max, which p̄_s,T(t_max) predicts. t̄_r: \
         mean ± std over the successful runs (found a person and back at the help location). \
         μ̄_r⁻¹ and p̄_s,T: the model's estimates (the strategy's engine; `dtmc` as in the \
         paper, `schedule` for PSBT-exact) averaged over the runs' plans; exact: the \
         `schedule` engine.\n\n## How the runs ended\n\n",
    );
    s.push_str(
        "| Place | Method | returned | search failed | return failed | time limit | found waiting | found searching | distance [m] |\n",
    );
    s.push_str("|---|---|---:|---:|---:|---:|---:|---:|---:|\n");
    for r in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            trials.places[r.place].name,
            method_name(r.strategy),
            r.ends[0],
            r.ends[1],
            r.ends[2],
            r.ends[3],
            r.found_waiting,
            r.found_searching,
            mean_std(r.distance.as_ref(), 1),
        );
    }
    if !trials.warnings.is_empty() {
        s.push_str("\n## Warnings\n\n");
        for w in &trials.warnings {
            let _ = writeln!(s, "- {w}");
        }
    }
    s
}

#[derive(Serialize)]
struct CalibrationCellJson<'a> {
    place: &'a str,
    strategy: &'static str,
    method: &'static str,
    engine: &'static str,
    runs: usize,
    brier_exact: f64,
    brier_predicted: f64,
    checkpoints: &'a [CheckpointRow],
}

#[derive(Serialize)]
struct CalibrationStrategyJson<'a> {
    strategy: &'static str,
    method: &'static str,
    engine: &'static str,
    runs: usize,
    brier_exact: f64,
    brier_predicted: f64,
    mean_abs_gap: &'a [f64],
    checkpoints: &'a [CheckpointRow],
}

#[derive(Serialize)]
struct CalibrationOverallJson<'a> {
    runs: usize,
    cells: usize,
    mean_abs_gap: &'a [Option<f64>],
    mean_abs_gap_t_max: Option<f64>,
    brier_exact: Option<f64>,
    brier_predicted: Option<f64>,
}

#[derive(Serialize)]
struct ReliabilityJson<'a> {
    bins: usize,
    forecast: &'static str,
    outcome: &'static str,
    rows: &'a [ReliabilityBin],
}

#[derive(Serialize)]
struct CalibrationJson<'a> {
    schema: &'static str,
    people: &'a str,
    runs: usize,
    seed: u64,
    t_max: f64,
    interval: &'static str,
    outcome: &'static str,
    checkpoints: &'a [f64],
    cells: Vec<CalibrationCellJson<'a>>,
    strategies: Vec<CalibrationStrategyJson<'a>>,
    overall: CalibrationOverallJson<'a>,
    reliability: ReliabilityJson<'a>,
}

/// The text of `calibration.json`.
///
/// # Errors
/// If a value cannot be encoded (a non-finite number).
pub fn calibration_json(
    trials: &Trials,
    cal: &Calibration,
    meta: &TrialsMeta,
) -> Result<String, serde_json::Error> {
    let doc = CalibrationJson {
        schema: CALIBRATION_SCHEMA,
        people: &meta.people,
        runs: meta.runs,
        seed: meta.seed,
        t_max: meta.t_max,
        interval: "wilson",
        outcome: "found a person and back at the help location by t (success and t_r <= t)",
        checkpoints: &cal.checkpoints,
        cells: cal
            .cells
            .iter()
            .map(|c| CalibrationCellJson {
                place: &trials.places[c.place].name,
                strategy: c.strategy.id(),
                method: method_name(c.strategy),
                engine: c.strategy.engine().id(),
                runs: c.runs,
                brier_exact: c.brier_exact,
                brier_predicted: c.brier_predicted,
                checkpoints: &c.checkpoints,
            })
            .collect(),
        strategies: cal
            .strategies
            .iter()
            .map(|c| CalibrationStrategyJson {
                strategy: c.strategy.id(),
                method: method_name(c.strategy),
                engine: c.strategy.engine().id(),
                runs: c.runs,
                brier_exact: c.brier_exact,
                brier_predicted: c.brier_predicted,
                mean_abs_gap: &c.mean_abs_gap,
                checkpoints: &c.checkpoints,
            })
            .collect(),
        overall: CalibrationOverallJson {
            runs: cal.overall.runs,
            cells: cal.overall.cells,
            mean_abs_gap: &cal.overall.mean_abs_gap,
            mean_abs_gap_t_max: cal.mean_abs_gap_t_max(),
            brier_exact: cal.overall.brier_exact,
            brier_predicted: cal.overall.brier_predicted,
        },
        reliability: ReliabilityJson {
            bins: RELIABILITY_BINS,
            forecast: "exact (schedule) p_s,T(t_max)",
            outcome: "found a person and back at the help location by t_max",
            rows: &cal.reliability,
        },
    };
    let mut s = serde_json::to_string_pretty(&doc)?;
    s.push('\n');
    Ok(s)
}

/// One checkpoint cell of `calibration.md`: `own (exact) vs share [99 % CI]`, with `✗` when
/// the exact mean lies outside the 99 % interval.
fn calibration_cell(r: &CheckpointRow) -> String {
    format!(
        "{:.2} ({:.2}) vs {:.2} [{:.2}, {:.2}]{}",
        r.predicted_mean,
        r.exact_mean,
        r.share,
        r.ci99.lo,
        r.ci99.hi,
        if r.exact_in_ci99 { "" } else { " ✗" }
    )
}

fn opt_fixed(v: Option<f64>, decimals: usize) -> String {
    v.map_or_else(|| "–".to_string(), |x| format!("{x:.decimals$}"))
}

/// The text of `calibration.md`.
pub fn calibration_md(trials: &Trials, cal: &Calibration, meta: &TrialsMeta) -> String {
    let mut s = String::from("# Calibration: predicted p_s,T(t) against the trials\n\n");
    let _ = writeln!(
        s,
        "People: **{}**; {} runs per method and place, seed {}; t_max = {} s. Realised: the \
         share of runs that found a person and were back at the help location by t (success \
         and t_r ≤ t); intervals: Wilson score.\n",
        meta.people, meta.runs, meta.seed, meta.t_max
    );
    let cps: Vec<String> = cal
        .checkpoints
        .iter()
        .map(|t| format!("p_s,T({t} s)"))
        .collect();
    let header = |first: &[&str], last: &[&str]| {
        let cols: Vec<String> = first
            .iter()
            .map(ToString::to_string)
            .chain(cps.iter().cloned())
            .chain(last.iter().map(ToString::to_string))
            .collect();
        let align: Vec<&str> = cols
            .iter()
            .enumerate()
            .map(|(k, _)| if k < first.len() { "---" } else { "---:" })
            .collect();
        format!("| {} |\n|{}|\n", cols.join(" | "), align.join("|"))
    };
    s.push_str(&header(
        &["Place", "Method", "Runs"],
        &["Brier exact", "Brier own"],
    ));
    for c in &cal.cells {
        let cells: Vec<String> = c.checkpoints.iter().map(calibration_cell).collect();
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {:.3} | {:.3} |",
            trials.places[c.place].name,
            method_name(c.strategy),
            c.runs,
            cells.join(" | "),
            c.brier_exact,
            c.brier_predicted
        );
    }
    s.push_str("\n## Pooled per method (all places)\n\n");
    s.push_str(&header(
        &["Method", "Runs"],
        &["mean abs gap (t_max)", "Brier exact", "Brier own"],
    ));
    for c in &cal.strategies {
        let cells: Vec<String> = c.checkpoints.iter().map(calibration_cell).collect();
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.3} | {:.3} | {:.3} |",
            method_name(c.strategy),
            c.runs,
            cells.join(" | "),
            c.mean_abs_gap.last().copied().unwrap_or(0.0),
            c.brier_exact,
            c.brier_predicted
        );
    }
    let gaps: Vec<String> = cal
        .checkpoints
        .iter()
        .zip(&cal.overall.mean_abs_gap)
        .map(|(t, g)| format!("{} at {t} s", opt_fixed(*g, 3)))
        .collect();
    let _ = writeln!(
        s,
        "\nOverall ({} runs, {} place × method cells): mean |gap| {}; Brier score at t_max {} \
         (exact), {} (own engine).",
        cal.overall.runs,
        cal.overall.cells,
        gaps.join(", "),
        opt_fixed(cal.overall.brier_exact, 3),
        opt_fixed(cal.overall.brier_predicted, 3)
    );
    let _ = writeln!(
        s,
        "\n## Reliability (all runs, binned by the exact p_s,T({} s))\n\n\
         | Bin | Runs | mean prediction | realised [95 % CI] |\n|---|---:|---:|---:|",
        meta.t_max
    );
    for b in &cal.reliability {
        let _ = writeln!(
            s,
            "| [{:.1}, {:.1}{} | {} | {:.3} | {:.3} [{:.3}, {:.3}] |",
            b.lo,
            b.hi,
            if b.index + 1 == RELIABILITY_BINS {
                "]"
            } else {
                ")"
            },
            b.runs,
            b.mean_forecast,
            b.share,
            b.ci95.lo,
            b.ci95.hi
        );
    }
    s.push_str(
        "\n## How to read this\n\nEach cell is `predicted (exact) vs realised [99 % interval]`: \
         the mean over the runs' plans of the predicted probability p_s,T(t) that the tree has \
         found a person and is back at the help location by t, by the method's own engine \
         (`dtmc` as in the paper, `schedule` for PSBT-exact) and, in brackets, by the exact \
         `schedule` engine; then the share of the runs that really were back by t, with its 99 % \
         Wilson score interval. A well-calibrated model puts its prediction inside the interval; \
         `✗` marks an exact mean outside it, i.e. a miss that the number of runs cannot explain \
         by chance. The gap is exact mean − realised share: positive means the model promised \
         more than the simulated world gave (for instance when people pass by too quickly to be \
         found). The Brier score is the mean squared difference between each run's predicted \
         p_s,T(t_max) and its outcome (1 back by t_max, else 0): 0 is perfect, always \
         predicting 0.5 gives 0.25; it rewards both calibration and telling runs apart. The \
         reliability table bins all runs by their exact prediction: for a calibrated model each \
         bin's realised share is close to its mean prediction (calibration.svg).\n",
    );
    s
}
