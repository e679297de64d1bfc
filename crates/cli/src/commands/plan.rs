//! `person-search plan`: the best search tree for a help location, exported for
//! BehaviorTree.CPP (`tree.xml`), as JSON (`plan.json`) and as a picture (`plan.svg`).

use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::Args;
use person_search_core::planner::{Plan, Strategy};
use person_search_io::atomic::OutputDir;
use person_search_io::plan_file::InputsJson;
use serde::Serialize;

use crate::output::json_text;

use crate::shared::config::load_config;
use crate::shared::config_flags::{ConfigFlags, PlanSections};
use crate::shared::parse::{StrategyArg, parse_point};
use crate::shared::plan_files::PlanFiles;
use crate::shared::world::{BinChoice, World, help_error};

/// `person-search plan`
#[derive(Debug, Args)]
pub struct PlanArgs {
    /// The map_server YAML file.
    #[arg(long)]
    pub map: PathBuf,
    /// The people model (JSON from `learn` or `import`).
    #[arg(long)]
    pub model: PathBuf,
    /// The help location `X,Y` in metres (map frame).
    #[arg(long, allow_hyphen_values = true)]
    pub at: String,
    /// Which time bin of the model to plan for (default: the bin with the most observed cells).
    #[command(flatten)]
    pub when: BinChoice,
    /// The strategy.
    #[arg(long, value_enum, default_value_t = StrategyArg::Psbt)]
    pub strategy: StrategyArg,
    /// Seed of the random choices (place sampling, rnd, the genetic algorithm).
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
    pub seed: u64,
    /// Configuration file (TOML; `person-search config` prints the defaults).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Every configuration key as a flag.
    #[command(flatten)]
    pub settings: ConfigFlags<PlanSections>,
    /// Print the result as JSON (schema person-search/plan-summary/1) instead of text.
    #[arg(long)]
    pub json: bool,
    /// Output folder for tree.xml, plan.json and plan.svg.
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `plan`.
pub fn run(a: &PlanArgs) -> Result<()> {
    let mut config = load_config(a.config.as_deref())?;
    a.settings.apply(&mut config, a.config.as_deref())?;
    let strategy = Strategy::from(a.strategy);
    let help = parse_point("--at", &a.at)?;
    // The output folder is checked (and its staging folder made) before the work.
    let stage = OutputDir::begin(&a.out, &PlanFiles::NAMES)?;
    let world = World::load_bin(&a.map, &a.model, &a.when, &config)?;
    let ctx = world
        .rates
        .context(&world.space, help, &config.planner)
        .map_err(|e| help_error(e, &a.at, a.config.as_deref()))?;
    let plan = ctx.plan(strategy, a.seed)?;
    let inputs = InputsJson {
        map: a.map.display().to_string(),
        model: a.model.display().to_string(),
        config: a.config.as_ref().map(|p| p.display().to_string()),
        seed: a.seed,
        robot_radius: config.map.robot_radius,
    };
    let files = PlanFiles::render(&plan, &world, &config, inputs)?;
    files.write(stage.path())?;
    stage.commit()?;
    if a.json {
        crate::out!("{}", json_text(&summary_json(&plan, &files, &a.out))?);
    } else if crate::output::quiet() {
        for w in &plan.warnings {
            eprintln!("warning: {w}");
        }
    } else {
        print_summary(&plan, &files, &a.out)?;
    }
    Ok(())
}

/// What `plan --json` prints.
#[derive(Serialize)]
struct PlanSummary {
    schema: &'static str,
    strategy: &'static str,
    candidates: usize,
    steps: Vec<String>,
    p_success_t_max: f64,
    mean_time_to_success: Option<f64>,
    exact_p_success_t_max: f64,
    warnings: Vec<String>,
    plan_ms: f64,
    out: String,
    files: [&'static str; 3],
}

fn summary_json(plan: &Plan, files: &PlanFiles, out: &Path) -> PlanSummary {
    let (p, mtts, exact) = files.headline;
    PlanSummary {
        schema: "person-search/plan-summary/1",
        strategy: plan.strategy.id(),
        candidates: plan.candidates,
        steps: plan
            .tree
            .steps
            .iter()
            .map(|&s| person_search_io::bt_xml::step_name(plan, s))
            .collect(),
        p_success_t_max: p,
        mean_time_to_success: mtts,
        exact_p_success_t_max: exact,
        warnings: plan.warnings.clone(),
        plan_ms: plan.timings.total,
        out: out.display().to_string(),
        files: PlanFiles::NAMES,
    }
}

/// Prints what `plan` did.
pub fn print_summary(plan: &Plan, files: &PlanFiles, out: &Path) -> Result<()> {
    let (p, mtts, exact) = files.headline;
    let steps: Vec<String> = plan
        .tree
        .steps
        .iter()
        .map(|&s| person_search_io::bt_xml::step_name(plan, s))
        .collect();
    crate::outln!(
        "{}: {} candidates, tree [{}] then return",
        plan.strategy.id(),
        plan.candidates,
        steps.join(", ")
    );
    crate::outln!(
        "predicted p_s,T(t_max) = {p:.4}, mean time to success {}, exact p_s,T(t_max) = {exact:.4}",
        mtts.map_or_else(|| "-".to_string(), |t| format!("{t:.1} s"))
    );
    for w in &plan.warnings {
        crate::outln!("warning: {w}");
    }
    crate::outln!(
        "planned in {:.1} ms; wrote {}/tree.xml, plan.json, plan.svg",
        plan.timings.total,
        out.display()
    );
    Ok(())
}
