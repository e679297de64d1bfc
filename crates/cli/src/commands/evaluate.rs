//! `person-search evaluate`: the strategies compared from many start poses under the model
//! (paper Fig. 5 and 6).

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use person_search_io::atomic::{OutputDir, write_atomic};
use person_search_sim::evaluate::{EvalParams, EvalSummary, evaluate, summarize};

use crate::shared::config::load_config;
use crate::shared::config_flags::{ConfigFlags, PlanSections};
use crate::shared::evaluation_files::render;
use crate::shared::parse::{StrategyArg, parse_strategies};
use crate::shared::threads::check_threads;
use crate::shared::world::{BinChoice, World};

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
    #[arg(long, default_value_t = 500, allow_negative_numbers = true)]
    pub starts: usize,
    /// Seed of the start poses and of every plan.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
    pub seed: u64,
    /// Strategies to compare, comma-separated (default: all).
    #[arg(long, value_enum, value_delimiter = ',')]
    pub strategies: Option<Vec<StrategyArg>>,
    /// Configuration file (TOML).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Every configuration key of `[map]` and `[planner]` as a flag (`--t-max`, `--places`, …).
    #[command(flatten)]
    pub settings: ConfigFlags<PlanSections>,
    /// Print the summary as JSON (schema person-search/evaluate-summary/1) instead of text.
    #[arg(long)]
    pub json: bool,
    /// Worker threads, 1 to 256 (default: all cores); results do not depend on it.
    #[arg(long, allow_negative_numbers = true)]
    pub threads: Option<usize>,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `evaluate`.
pub fn run(a: &EvaluateArgs) -> Result<()> {
    let mut config = load_config(a.config.as_deref())?;
    a.settings.apply(&mut config, a.config.as_deref())?;
    let strategies = parse_strategies(a.strategies.as_deref())?;
    if a.starts == 0 || a.starts > person_search_sim::evaluate::MAX_STARTS {
        bail!(
            "--starts {}: expected 1 to {} start poses",
            a.starts,
            person_search_sim::evaluate::MAX_STARTS
        );
    }
    check_threads(a.threads)?;
    // The output folder is checked (and its staging folder made) before the work.
    let stage = OutputDir::begin(&a.out, &crate::shared::evaluation_files::NAMES)?;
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
    if !crate::output::show_progress() {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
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
    for (name, text) in &files {
        write_atomic(&stage.path().join(name), text.as_bytes())?;
    }
    stage.commit()?;
    if a.json {
        #[derive(serde::Serialize)]
        struct Printed<'a> {
            schema: &'static str,
            seconds: f64,
            out: String,
            files: [&'static str; 6],
            summary: &'a EvalSummary,
        }
        crate::out!(
            "{}",
            crate::output::json_text(&Printed {
                schema: "person-search/evaluate-summary/1",
                seconds: elapsed,
                out: a.out.display().to_string(),
                files: crate::shared::evaluation_files::NAMES,
                summary: &summary,
            })?
        );
    } else {
        print_summary(&summary, elapsed, &a.out)?;
    }
    Ok(())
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
