//! `person-search plan`: the best search tree for a help location, exported for
//! BehaviorTree.CPP (`tree.xml`), as JSON (`plan.json`) and as a picture (`plan.svg`).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use person_search_core::planner::{Plan, Strategy};
use person_search_io::atomic::OutputDir;
use person_search_io::bt_xml::check_frame_id;
use person_search_io::plan_file::InputsJson;

use crate::shared::config::{ObjectiveArgs, apply_objective_flags, apply_rates_flag, load_config};
use crate::shared::parse::parse_point;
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
    /// Strategy: psbt, psbt-exact, gm, gc, rnd, w, nw, psbt-opt.
    #[arg(long, default_value = "psbt")]
    pub strategy: String,
    /// Seed of the random choices (place sampling, rnd, the genetic algorithm).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Configuration file (TOML; `person-search config` prints the defaults).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Number of places n (overrides the configuration).
    #[arg(long)]
    pub places: Option<usize>,
    /// Look-ahead time t_max in seconds (overrides the configuration).
    #[arg(long, allow_negative_numbers = true)]
    pub t_max: Option<f64>,
    /// Which layer of the model to plan on: auto (the found-person layer when the model has
    /// one), found, occurrence (the paper's rates) (overrides `[planner] rates`).
    #[arg(long)]
    pub rates: Option<String>,
    /// ROS frame id of the poses and paths in tree.xml (overrides `[map] frame_id`; default
    /// `map`).
    #[arg(long)]
    pub frame_id: Option<String>,
    /// psbt-opt's objective and deadline.
    #[command(flatten)]
    pub objective: ObjectiveArgs,
    /// Output folder for tree.xml, plan.json and plan.svg.
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `plan`.
pub fn run(a: &PlanArgs) -> Result<()> {
    let mut config = load_config(a.config.as_deref())?;
    if let Some(n) = a.places {
        config.planner.places = n;
    }
    if let Some(t) = a.t_max {
        config.planner.actions.t_max = t;
    }
    apply_rates_flag(&mut config, a.rates.as_deref())?;
    if let Some(id) = &a.frame_id {
        check_frame_id(id).map_err(|e| anyhow::anyhow!("--frame-id {id:?}: {e}"))?;
        config.map.frame_id.clone_from(id);
    }
    apply_objective_flags(&mut config, &a.objective)?;
    config.validate().map_err(|e| match a.t_max {
        Some(t) if e.contains("t_max") => anyhow::anyhow!("--t-max {t}: {e}"),
        _ => anyhow::anyhow!("invalid parameters: {e}"),
    })?;
    let strategy = Strategy::from_id(&a.strategy).with_context(|| {
        format!(
            "--strategy {:?}: expected one of {}",
            a.strategy,
            Strategy::ALL.map(Strategy::id).join(", ")
        )
    })?;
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
    print_summary(&plan, &files, &a.out)?;
    Ok(())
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
