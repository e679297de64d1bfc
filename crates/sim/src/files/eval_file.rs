//! The files of `person-search evaluate` (docs/formats.md §10): `results.csv` (one row per start pose and
//! strategy), `summary.json` and `summary.md`.
//!
//! `results.csv` columns: `pose, x, y, strategy, engine`, then `p_s_<t>` for every report time
//! (the strategy's engine), `mtts` (μ_T⁻¹, s), `p_s_t_max`, then the same three groups prefixed
//! `exact_` (the `schedule` engine), then `steps`, `waits` and `plan_ms`. Every value except
//! `plan_ms` (wall-clock time) is deterministic for a seed, whatever the number of threads.

use std::fmt::Write as _;

use crate::evaluate::{EvalParams, EvalSummary, PoseResult};
use person_search_core::planner::Strategy;
use serde::Serialize;

/// Schema id of `summary.json`.
pub const SUMMARY_SCHEMA: &str = "person-search/evaluation/1";

fn time_label(t: f64) -> String {
    if t.fract() == 0.0 {
        format!("{t:.0}")
    } else {
        format!("{t}")
    }
}

fn opt(v: Option<f64>) -> String {
    v.map_or_else(String::new, |x| x.to_string())
}

/// The text of `results.csv`.
pub fn results_csv(results: &[PoseResult], eval: &EvalParams) -> String {
    let mut s = String::from("pose,x,y,strategy,engine");
    for prefix in ["", "exact_"] {
        for &t in &eval.times {
            let _ = write!(s, ",{prefix}p_s_{}", time_label(t));
        }
        let _ = write!(s, ",{prefix}mtts,{prefix}p_s_t_max");
    }
    s.push_str(",exact_expected_time,steps,waits,plan_ms\n");
    for r in results {
        for sr in &r.strategies {
            let engine = sr.strategy.engine().id();
            let _ = write!(
                s,
                "{},{},{},{},{engine}",
                r.index,
                r.point.x,
                r.point.y,
                sr.strategy.id()
            );
            for v in &sr.p_success {
                let _ = write!(s, ",{v}");
            }
            let _ = write!(s, ",{},{}", opt(sr.mtts), sr.p_success_t_max);
            for v in &sr.exact_p_success {
                let _ = write!(s, ",{v}");
            }
            let _ = write!(
                s,
                ",{},{},{},{},{},{:.3}",
                opt(sr.exact_mtts),
                sr.exact_p_success_t_max,
                sr.exact_expected_time,
                sr.steps,
                sr.waits,
                sr.plan_ms
            );
            s.push('\n');
        }
    }
    s
}

/// `summary.json`: the schema, the evaluation parameters and the summary.
#[derive(Debug, Clone, Serialize)]
pub struct SummaryJson<'a> {
    /// [`SUMMARY_SCHEMA`].
    pub schema: &'static str,
    /// Parameters of the evaluation.
    pub evaluation: &'a EvalParams,
    /// Planner parameters.
    pub planner: serde_json::Value,
    /// The model's time bin.
    pub time_bin: usize,
    /// The summary.
    pub summary: &'a EvalSummary,
    /// The paper's Fig. 5 medians at 140 s, for reference.
    pub paper_medians_140s: serde_json::Value,
}

/// The paper's Fig. 5 medians at 140 s (PSBT 0.655, GM 0.622, NW 0.582, GC 0.538, W 0.321,
/// RND 0.193).
pub fn paper_medians() -> serde_json::Value {
    serde_json::json!({
        "psbt": 0.655, "gm": 0.622, "nw": 0.582, "gc": 0.538, "w": 0.321, "rnd": 0.193
    })
}

fn paper_median(s: Strategy) -> Option<f64> {
    match s {
        Strategy::Psbt => Some(0.655),
        Strategy::Gm => Some(0.622),
        Strategy::Nw => Some(0.582),
        Strategy::Gc => Some(0.538),
        Strategy::W => Some(0.321),
        Strategy::Rnd => Some(0.193),
        Strategy::PsbtExact | Strategy::PsbtOpt => None,
    }
}

/// The text of `summary.md`.
pub fn summary_md(summary: &EvalSummary, eval: &EvalParams, title: &str) -> String {
    let mut s = format!("# {title}\n\n");
    let _ = writeln!(
        s,
        "{} start poses, seed {}. p_s,T(t) by each strategy's engine (`dtmc`, the paper's \
         analysis, for all but `psbt-exact`): median [first quartile, third quartile].\n",
        summary.poses, eval.seed
    );
    let header = |s: &mut String| {
        s.push_str("| strategy |");
        for &t in &summary.times {
            let _ = write!(s, " {} s |", time_label(t));
        }
        s.push_str(" μ_T⁻¹ (s) |\n|---|");
        for _ in &summary.times {
            s.push_str("---|");
        }
        s.push_str("---|\n");
    };
    header(&mut s);
    for st in &summary.strategies {
        let _ = write!(s, "| {} |", st.strategy.id());
        for b in &st.p_success {
            let _ = write!(s, " {:.3} [{:.3}, {:.3}] |", b.median, b.q1, b.q3);
        }
        match &st.mtts {
            Some(m) => {
                let _ = writeln!(s, " {:.1} [{:.1}, {:.1}] |", m.median, m.q1, m.q3);
            }
            None => s.push_str(" – |\n"),
        }
    }
    s.push_str(
        "\nExact values (`schedule` engine on the actions' true laws) of the same trees:\n\n",
    );
    header(&mut s);
    for st in &summary.strategies {
        let _ = write!(s, "| {} |", st.strategy.id());
        for b in &st.exact_p_success {
            let _ = write!(s, " {:.3} [{:.3}, {:.3}] |", b.median, b.q1, b.q3);
        }
        match &st.exact_mtts {
            Some(m) => {
                let _ = writeln!(s, " {:.1} [{:.1}, {:.1}] |", m.median, m.q1, m.q3);
            }
            None => s.push_str(" – |\n"),
        }
    }
    if !summary.psbt_vs_best_other.is_empty() {
        s.push_str(
            "\nPSBT minus the best other strategy (by mean; `psbt-exact` excluded), mean over \
             poses of the per-pose difference:\n\n| t | best other | PSBT − other | relative | \
             median difference | exact: best other | exact: PSBT − other | PSBT ≥ W |\n\
             |---|---|---|---|---|---|---|---|\n",
        );
        for c in &summary.psbt_vs_best_other {
            let _ = writeln!(
                s,
                "| {} s | {} | {:+.4} | {:+.1} % | {:+.4} | {} | {:+.4} | {} |",
                time_label(c.t),
                c.best_other.id(),
                c.mean_difference,
                c.relative_percent,
                c.median_difference,
                c.exact_best_other.id(),
                c.exact_mean_difference,
                c.psbt_at_least_w.map_or_else(
                    || "–".to_string(),
                    |f| format!("{:.1} % of poses", 100.0 * f)
                )
            );
        }
    }
    // The paper's medians at 140 s next to ours.
    if let Some(k140) = summary.times.iter().position(|&t| t == 140.0) {
        s.push_str(
            "\nMedians at 140 s next to the paper's Fig. 5 (its university floor and model):\n\n\
             | strategy | here | paper |\n|---|---|---|\n",
        );
        for st in &summary.strategies {
            let here = st.p_success.get(k140).map_or(f64::NAN, |b| b.median);
            let paper =
                paper_median(st.strategy).map_or_else(|| "–".to_string(), |p| format!("{p:.3}"));
            let _ = writeln!(s, "| {} | {here:.3} | {paper} |", st.strategy.id());
        }
    }
    s
}
