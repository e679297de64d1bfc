//! The output files of an evaluation (`evaluate`, and the evaluation of `demo`).

use anyhow::Result;
use person_search_core::planner::Strategy;
use person_search_report::plan_svg::strategy_colour;
use person_search_report::plots::{BoxPlotOptions, BoxSeries, box_plot};
use person_search_sim::evaluate::{EvalParams, EvalSummary};
use person_search_sim::files::eval_file::{
    SUMMARY_SCHEMA, SummaryJson, paper_medians, results_csv, summary_md,
};
use person_search_sim::files::trials_file::method_name;

use crate::output::json_text;

/// Box plots of p_s,T at the report times per strategy (`exact` picks the schedule values).
pub fn success_figure(
    summary_times: &[f64],
    results: &[person_search_sim::evaluate::PoseResult],
    strategies: &[Strategy],
    exact: bool,
    title: &str,
) -> String {
    let series = strategies
        .iter()
        .enumerate()
        .map(|(k, s)| BoxSeries {
            label: method_name(*s).to_string(),
            colour: strategy_colour(s.id()).to_string(),
            samples: (0..summary_times.len())
                .map(|t| {
                    results
                        .iter()
                        .map(|r| {
                            let sr = &r.strategies[k];
                            if exact {
                                sr.exact_p_success[t]
                            } else {
                                sr.p_success[t]
                            }
                        })
                        .collect()
                })
                .collect(),
        })
        .collect::<Vec<_>>();
    box_plot(
        &series,
        &BoxPlotOptions {
            title: title.to_string(),
            categories: summary_times.iter().map(|t| format!("{t:.0} s")).collect(),
            x_label: "time t (s)".into(),
            y_label: "p_s,T(t)".into(),
            // Headroom, so that boxes at 0 and 1 are not drawn on the frame.
            y_range: Some((-0.02, 1.04)),
            ..BoxPlotOptions::default()
        },
    )
}

fn mtts_figure(
    results: &[person_search_sim::evaluate::PoseResult],
    strategies: &[Strategy],
    title: &str,
) -> String {
    let series = strategies
        .iter()
        .enumerate()
        .map(|(k, s)| BoxSeries {
            label: method_name(*s).to_string(),
            colour: strategy_colour(s.id()).to_string(),
            samples: vec![
                results
                    .iter()
                    .filter_map(|r| r.strategies[k].mtts)
                    .collect(),
                results
                    .iter()
                    .filter_map(|r| r.strategies[k].exact_mtts)
                    .collect(),
            ],
        })
        .collect::<Vec<_>>();
    box_plot(
        &series,
        &BoxPlotOptions {
            title: title.to_string(),
            categories: vec![
                "μ_T⁻¹ by the strategy's engine".into(),
                "exact mean time to success".into(),
            ],
            x_label: "analysis".into(),
            y_label: "expected time to success (s), log scale".into(),
            log_y: true,
            empty_note: "no pose with a finite time".into(),
            ..BoxPlotOptions::default()
        },
    )
}

/// The evaluation's files as (name, contents).
pub fn render(
    results: &[person_search_sim::evaluate::PoseResult],
    summary: &EvalSummary,
    eval: &EvalParams,
    config: &person_search_sim::files::config::Config,
    bin: usize,
) -> Result<Vec<(&'static str, String)>> {
    let json = json_text(&SummaryJson {
        schema: SUMMARY_SCHEMA,
        evaluation: eval,
        planner: serde_json::to_value(&config.planner)?,
        time_bin: bin,
        summary,
        paper_medians_140s: paper_medians(),
    })?;
    let n = summary.poses;
    let files = vec![
        ("results.csv", results_csv(results, eval)),
        ("summary.json", json),
        (
            "summary.md",
            summary_md(
                summary,
                eval,
                &format!("Model-based evaluation, time bin {bin}"),
            ),
        ),
        (
            "success.svg",
            success_figure(
                &eval.times,
                results,
                &eval.strategies,
                false,
                &format!("p_s,T(t) from {n} start poses (each strategy's engine; paper Fig. 5)"),
            ),
        ),
        (
            "success_exact.svg",
            success_figure(
                &eval.times,
                results,
                &eval.strategies,
                true,
                &format!("exact p_s,T(t) of the same trees from {n} start poses (schedule engine)"),
            ),
        ),
        (
            "mtts.svg",
            mtts_figure(
                results,
                &eval.strategies,
                &format!("expected time to success from {n} start poses (paper Fig. 6)"),
            ),
        ),
    ];
    debug_assert!(files.iter().map(|f| f.0).eq(NAMES));
    Ok(files)
}

/// The names of the files [`render`] returns, in order.
pub const NAMES: [&str; 6] = [
    "results.csv",
    "summary.json",
    "summary.md",
    "success.svg",
    "success_exact.svg",
    "mtts.svg",
];
