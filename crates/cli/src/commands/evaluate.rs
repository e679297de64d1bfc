//! `person-search evaluate`: the strategies compared from many start poses under the model
//! (paper Fig. 5 and 6).

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use person_search_core::evaluate::{EvalParams, EvalSummary, evaluate, summarize};
use person_search_core::planner::Strategy;
use person_search_io::atomic::{create_dir, write_atomic};
use person_search_io::eval_file::{
    SUMMARY_SCHEMA, SummaryJson, paper_medians, results_csv, summary_md,
};
use person_search_report::plan_svg::strategy_colour;
use person_search_report::plots::{BoxPlotOptions, BoxSeries, box_plot};

use crate::commands::model::BinChoice;
use crate::commands::plan::{World, load_config};
use crate::output::json_text;

/// `person-search evaluate`
#[derive(Debug, Args)]
pub struct EvaluateArgs {
    /// The map_server YAML file.
    #[arg(long)]
    pub map: PathBuf,
    /// The people model.
    #[arg(long)]
    pub model: PathBuf,
    /// Which time bin of the model (default: the bin with the most observed cells).
    #[command(flatten)]
    pub when: BinChoice,
    /// Number of start poses.
    #[arg(long, default_value_t = 500)]
    pub starts: usize,
    /// Seed of the start poses and of every plan.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Strategies to compare, comma-separated (default: all).
    #[arg(long, value_delimiter = ',')]
    pub strategies: Option<Vec<String>>,
    /// Configuration file (TOML).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Which layer of the model to plan on: auto (the found-person layer when the model has
    /// one), found, occurrence (the paper's rates) (overrides `[planner] rates`).
    #[arg(long)]
    pub rates: Option<String>,
    /// psbt-opt's objective and deadline.
    #[command(flatten)]
    pub objective: crate::commands::plan::ObjectiveArgs,
    /// Worker threads, 1 to 256 (default: all cores); results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
}

/// Parses a list of strategy ids.
pub fn parse_strategies(ids: Option<&[String]>) -> Result<Vec<Strategy>> {
    let Some(ids) = ids else {
        return Ok(Strategy::ALL.to_vec());
    };
    let mut out = Vec::new();
    for id in ids {
        let s = Strategy::from_id(id.trim()).with_context(|| {
            format!(
                "--strategies: unknown strategy {id:?} (expected some of {})",
                Strategy::ALL.map(Strategy::id).join(", ")
            )
        })?;
        if !out.contains(&s) {
            out.push(s);
        }
    }
    if out.is_empty() {
        bail!("--strategies: no strategy given");
    }
    Ok(out)
}

/// Box plots of p_s,T at the report times per strategy (`exact` picks the schedule values).
pub fn success_figure(
    summary_times: &[f64],
    results: &[person_search_core::evaluate::PoseResult],
    strategies: &[Strategy],
    exact: bool,
    title: &str,
) -> String {
    let series = strategies
        .iter()
        .enumerate()
        .map(|(k, s)| BoxSeries {
            label: s.id().to_string(),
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
            x_label: "time t".into(),
            y_label: "p_s,T(t)".into(),
            y_range: Some((0.0, 1.0)),
            ..BoxPlotOptions::default()
        },
    )
}

fn mtts_figure(
    results: &[person_search_core::evaluate::PoseResult],
    strategies: &[Strategy],
    title: &str,
) -> String {
    let series = strategies
        .iter()
        .enumerate()
        .map(|(k, s)| BoxSeries {
            label: s.id().to_string(),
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
            y_label: "seconds".into(),
            ..BoxPlotOptions::default()
        },
    )
}

/// Runs `evaluate`.
pub fn run(a: &EvaluateArgs) -> Result<()> {
    let mut config = load_config(a.config.as_deref())?;
    crate::commands::plan::apply_rates_flag(&mut config, a.rates.as_deref())?;
    crate::commands::plan::apply_objective_flags(&mut config, &a.objective)?;
    let strategies = parse_strategies(a.strategies.as_deref())?;
    if a.starts == 0 || a.starts > person_search_core::evaluate::MAX_STARTS {
        bail!(
            "--starts {}: expected 1 to {} start poses",
            a.starts,
            person_search_core::evaluate::MAX_STARTS
        );
    }
    crate::commands::check_threads(a.threads)?;
    let world = World::load(&a.map, &a.model, &a.when, &config)?;
    let eval = EvalParams {
        starts: a.starts,
        seed: a.seed,
        strategies,
        ..EvalParams::default()
    };
    let bar = ProgressBar::new(a.starts as u64).with_style(
        ProgressStyle::with_template("evaluate {bar:40} {pos}/{len} poses {elapsed} (eta {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let t0 = std::time::Instant::now();
    let run_eval = || {
        evaluate(&world.space, &world.rates, &config.planner, &eval, &|n| {
            bar.set_position(n as u64);
        })
    };
    let results = match a.threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .context("cannot start the worker threads")?
            .install(run_eval),
        None => run_eval(),
    }?;
    bar.finish_and_clear();
    let elapsed = t0.elapsed().as_secs_f64();
    let summary = summarize(&results, &eval);
    let files = render(&results, &summary, &eval, &config, world.bin)?;
    create_dir(&a.out)?;
    for (name, text) in &files {
        write_atomic(&a.out.join(name), text.as_bytes())?;
    }
    print_summary(&summary, elapsed, &a.out)?;
    Ok(())
}

/// The evaluation's files as (name, contents).
pub fn render(
    results: &[person_search_core::evaluate::PoseResult],
    summary: &EvalSummary,
    eval: &EvalParams,
    config: &person_search_io::config::Config,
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
    Ok(vec![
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
    ])
}

fn print_summary(summary: &EvalSummary, elapsed: f64, out: &std::path::Path) -> Result<()> {
    let k = summary.times.len().saturating_sub(1);
    crate::outln!(
        "{} start poses in {elapsed:.1} s; p_s,T({} s) medians:",
        summary.poses,
        summary.times.get(k).copied().unwrap_or(0.0)
    );
    for st in &summary.strategies {
        if let Some(b) = st.p_success.get(k) {
            crate::outln!(
                "  {:<11} {:.3} [{:.3}, {:.3}]   exact {:.3}",
                st.strategy.id(),
                b.median,
                b.q1,
                b.q3,
                st.exact_p_success.get(k).map_or(f64::NAN, |e| e.median)
            );
        }
    }
    if let Some(c) = summary.psbt_vs_best_other.last() {
        crate::outln!(
            "  psbt − {} = {:+.4} on average ({:+.1} %)",
            c.best_other.id(),
            c.mean_difference,
            c.relative_percent
        );
    }
    crate::outln!(
        "wrote {}/results.csv, summary.json, summary.md, success.svg, success_exact.svg, mtts.svg",
        out.display()
    );
    Ok(())
}
