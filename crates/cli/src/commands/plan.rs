//! `person-search plan`: the best search tree for a help location, exported for
//! BehaviorTree.CPP (`tree.xml`), as JSON (`plan.json`) and as a picture (`plan.svg`).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use person_search_core::grid::Point;
use person_search_core::model::PeopleModel;
use person_search_core::planner::opt::Objective;
use person_search_core::planner::{Plan, PlanRates, RatesChoice, Strategy};
use person_search_core::planning::PlanningSpace;
use person_search_io::atomic::{create_dir, write_atomic};
use person_search_io::bt_xml::{ExportOptions, check_frame_id, export, facing_yaws, write_tree};
use person_search_io::config::{Config, read_config};
use person_search_io::map::{LoadedMap, load_map};
use person_search_io::model_file::read_model;
use person_search_io::plan_file::{InputsJson, plan_json};
use person_search_report::plan_svg::{PlanPictureOptions, plan_picture};
use person_search_sbt::Engine;

use crate::commands::model::BinChoice;
use crate::output::json_text;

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

/// Parses `X,Y`.
pub fn parse_point(flag: &str, text: &str) -> Result<Point> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let [x, y] = parts.as_slice() else {
        bail!("{flag} {text:?}: expected two numbers X,Y in metres (e.g. 12.5,-3)");
    };
    let (Ok(x), Ok(y)) = (x.parse::<f64>(), y.parse::<f64>()) else {
        bail!("{flag} {text:?}: expected two numbers X,Y in metres (e.g. 12.5,-3)");
    };
    if !(x.is_finite() && y.is_finite()) {
        bail!("{flag} {text:?}: coordinates must be finite");
    }
    Ok(Point::new(x, y))
}

/// Applies `--rates auto|found|occurrence` to the configuration.
pub fn apply_rates_flag(config: &mut Config, flag: Option<&str>) -> Result<()> {
    if let Some(text) = flag {
        config.planner.rates = RatesChoice::from_id(text.trim())
            .with_context(|| format!("--rates {text:?}: expected auto, found or occurrence"))?;
    }
    Ok(())
}

/// `--objective` and `--deadline` (what `psbt-opt` optimises).
#[derive(Debug, Clone, Default, Args)]
pub struct ObjectiveArgs {
    /// What psbt-opt optimises: time (expected time until back with a helper, with
    /// p_s,T(t_max) no lower than PSBT's), p-success (p_s,T(t_max)), deadline (p_s,T(D))
    /// (overrides `[planner] objective`).
    #[arg(long)]
    pub objective: Option<String>,
    /// The deadline D in seconds of `--objective deadline` (default t_max; overrides
    /// `[planner] deadline`).
    #[arg(long, allow_negative_numbers = true)]
    pub deadline: Option<f64>,
}

/// Applies `--objective` and `--deadline` to the configuration (after `--t-max`).
pub fn apply_objective_flags(config: &mut Config, a: &ObjectiveArgs) -> Result<()> {
    if let Some(text) = &a.objective {
        config.planner.objective = Objective::from_id(text.trim()).with_context(|| {
            format!("--objective {text:?}: expected time, p-success or deadline")
        })?;
    }
    if let Some(d) = a.deadline {
        let t_max = config.planner.actions.t_max;
        if !(d.is_finite() && d > 0.0 && d <= t_max) {
            bail!("--deadline {d}: expected seconds in (0, t_max = {t_max}]");
        }
        config.planner.deadline = Some(d);
    }
    Ok(())
}

/// The configuration from `--config` (or the defaults).
pub fn load_config(path: Option<&Path>) -> Result<Config> {
    match path {
        Some(p) => Ok(read_config(p)?),
        None => Ok(Config::default()),
    }
}

/// Map, planning space, model and the rate field of the chosen bin, with the checks shared by
/// `plan`, `evaluate` and `trials`.
pub struct World {
    /// The map.
    pub map: LoadedMap,
    /// Its planning space.
    pub space: PlanningSpace,
    /// The model.
    pub model: PeopleModel,
    /// The chosen bin.
    pub bin: usize,
    /// The chosen bin's rates: the found-person layer or the occurrence rates
    /// (`[planner] rates`).
    pub rates: PlanRates,
}

impl World {
    /// Loads everything.
    pub fn load(map: &Path, model: &Path, when: &BinChoice, config: &Config) -> Result<Self> {
        let loaded = load_map(map)?;
        let space = PlanningSpace::new(&loaded.grid, config.map.robot_radius)?;
        let model_path = model;
        let (model, _) = read_model(model_path)?;
        let bin = when.resolve_or_busiest(&model)?;
        let rates = PlanRates::of(&model, bin, config.planner.rates)
            .with_context(|| format!("{}", model_path.display()))?;
        Ok(Self {
            map: loaded,
            space,
            model,
            bin,
            rates,
        })
    }

    /// Observed mask of the chosen bin (for pictures): of the layer planned on.
    pub fn observed(&self) -> Vec<bool> {
        match (&self.rates, self.model.found()) {
            (PlanRates::Found(_), Some(layer)) => (0..self.model.cell_count())
                .map(|c| layer.wait(c, self.bin).observed)
                .collect(),
            _ => (0..self.model.cell_count())
                .map(|c| self.model.is_observed(c, self.bin))
                .collect(),
        }
    }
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
    let world = World::load(&a.map, &a.model, &a.when, &config)?;
    let ctx = world.rates.context(&world.space, help, &config.planner)?;
    let plan = ctx.plan(strategy, a.seed)?;
    let inputs = InputsJson {
        map: a.map.display().to_string(),
        model: a.model.display().to_string(),
        config: a.config.as_ref().map(|p| p.display().to_string()),
        seed: a.seed,
        robot_radius: config.map.robot_radius,
    };
    let files = PlanFiles::render(&plan, &world, &config, inputs)?;
    create_dir(&a.out)?;
    files.write(&a.out)?;
    print_summary(&plan, &files, &a.out)?;
    Ok(())
}

/// The three output files of a plan, rendered in memory (written only once all succeed).
pub struct PlanFiles {
    /// tree.xml
    pub xml: Vec<u8>,
    /// plan.json
    pub json: String,
    /// plan.svg
    pub svg: String,
    /// The strategy's prediction at t_max and its mean time to success.
    pub headline: (f64, Option<f64>, f64),
}

impl PlanFiles {
    /// Renders the files of `plan` made in `world` with `config`; `inputs` is the provenance
    /// written into plan.json.
    pub fn render(plan: &Plan, world: &World, config: &Config, inputs: InputsJson) -> Result<Self> {
        let (prediction, exact) = plan.predictions().context("analysing the chosen tree")?;
        let engine = Engine::from(plan.strategy.engine());
        let p_tmax = prediction.curves.final_success();
        let headline = (
            p_tmax,
            prediction.mean_time_to_success(),
            exact.curves.final_success(),
        );
        let t_max = config.planner.actions.t_max;
        let comment = format!(
            "person-search plan: strategy {}, time bin {}, help location ({:.3}, {:.3}); \
             predicted p_s,T({t_max} s) = {p_tmax:.4} ({}), exact {:.4}",
            plan.strategy.id(),
            plan.bin,
            plan.help.x,
            plan.help.y,
            engine.name(),
            headline.2
        );
        let export_options = ExportOptions {
            frame_id: config.map.frame_id.clone(),
            wait_yaws: facing_yaws(
                plan,
                world.rates.field(),
                config.planner.actions.detection_radius,
            ),
        };
        let xml = write_tree(&export(plan, &export_options), Some(&comment));
        let parameters = serde_json::to_value(&config.planner)?;
        let json = json_text(&plan_json(plan, &prediction, &exact, parameters, inputs))?;
        let title = format!(
            "{} from {} at bin {}: p_s,T({t_max} s) = {p_tmax:.3} ({}), exact {:.3}",
            plan.strategy.id(),
            plan.actions.places[0].id,
            plan.bin,
            engine.name(),
            headline.2
        );
        let svg = plan_picture(
            &world.map.grid,
            world.rates.field(),
            &world.observed(),
            plan,
            &PlanPictureOptions {
                title,
                detection_radius: config.planner.actions.detection_radius,
                ..PlanPictureOptions::default()
            },
        );
        Ok(Self {
            xml,
            json,
            svg,
            headline,
        })
    }

    /// Writes the files into `dir` (each atomically).
    pub fn write(&self, dir: &Path) -> Result<()> {
        write_atomic(&dir.join("tree.xml"), &self.xml)?;
        write_atomic(&dir.join("plan.json"), self.json.as_bytes())?;
        write_atomic(&dir.join("plan.svg"), self.svg.as_bytes())?;
        Ok(())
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
