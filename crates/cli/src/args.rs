//! Command-line arguments (clap derive). Validation beyond types happens in the commands.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

/// Plan how a service robot finds a person to help it, and bring them back.
#[derive(Debug, Parser)]
#[command(name = "person-search", version, about, long_about = None)]
pub struct Cli {
    /// Print no summaries and no progress: only errors, warnings and what --json asks for.
    #[arg(long, short, global = true)]
    pub quiet: bool,
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands, in pipeline order: data in, the model, plans, their evaluation.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// The whole pipeline on the built-in demo world, with an HTML report (index.html).
    Demo(crate::commands::demo::DemoArgs),
    /// The built-in demo world alone: a university ground floor, its people and a patrolling
    /// robot's logs.
    #[command(subcommand)]
    World(crate::commands::world::WorldCommand),
    /// Import data: public datasets (ETH/UCY, Edinburgh, the ATC rate grid) or a robot's ROS bag.
    #[command(subcommand)]
    Import(crate::commands::import::ImportCommand),
    /// Inspect ROS map_server maps, or make one from people tracks.
    #[command(subcommand)]
    Map(MapCommand),
    /// Learn the people model from robot logs (or a fixed sensor's tracks).
    Learn(crate::commands::learn::LearnArgs),
    /// Inspect a people model: info, query a point, render a heat map.
    #[command(subcommand)]
    Model(crate::commands::model::ModelCommand),
    /// Plan the search tree for a help location: tree.xml (BehaviorTree.CPP), plan.json, plan.svg.
    Plan(crate::commands::plan::PlanArgs),
    /// Analyse a behavior tree (tree JSON or plan.json): success and failure probability over
    /// time, mean times.
    Analyze(crate::commands::analyze::AnalyzeArgs),
    /// Compare the strategies from many start poses under the model (paper Fig. 5 and 6).
    Evaluate(crate::commands::evaluate::EvaluateArgs),
    /// Simulated field trials: every strategy plans online and runs K times per help location
    /// (paper Table I, Fig. 8 and 9): runs.csv, table.json, table.md, time.svg.
    Trials(crate::commands::trials::TrialsArgs),
    /// Print the configuration (TOML, commented): the defaults, or what --config and the flags
    /// give.
    Config(ConfigArgs),
}

/// `person-search config`
#[derive(Debug, Args)]
pub struct ConfigArgs {
    /// A configuration file to start from (default: the defaults).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Every configuration key as a flag (alpha0, beta0, confirm_time, detection_radius, dt,
    /// l_fail and speed with their section as prefix: --found-speed, --planner-speed, …).
    #[command(flatten)]
    pub settings:
        crate::shared::config_flags::ConfigFlags<crate::shared::config_flags::AllSections>,
}

/// `person-search map ...`
#[derive(Debug, Subcommand)]
pub enum MapCommand {
    /// Size, resolution, origin, free/occupied/unknown counts and the planning space of a map.
    Info(MapInfoArgs),
    /// A map for a track dataset that ships none: free over the tracks' bounding box plus a
    /// margin, with an occupied ring of one cell around it (walls unknown, nothing blocks the
    /// view). Writes MAP.yaml and MAP.pgm beside it.
    FromTracks(MapFromTracksArgs),
}

/// `person-search map info`
#[derive(Debug, Args)]
pub struct MapInfoArgs {
    /// The map_server YAML file.
    pub map: PathBuf,
    /// Robot radius in metres for the planning space (obstacles and unknown space are inflated
    /// by it).
    #[arg(long, default_value_t = 0.3, allow_negative_numbers = true)]
    pub robot_radius: f64,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// `person-search map from-tracks`
#[derive(Debug, Args)]
pub struct MapFromTracksArgs {
    /// People tracks CSV `t,track_id,x,y` (e.g. from `import eth-ucy|edinburgh`).
    pub tracks: PathBuf,
    /// Where the tracks CSV's fields are, when its columns are named differently:
    /// `FIELD=COLUMN,…` for the fields t, track_id, x, y (e.g. `t=stamp,track_id=person`).
    /// Columns that hold no field are skipped, with a warning.
    #[arg(long, value_name = "FIELD=COLUMN,…")]
    pub track_columns: Option<String>,
    /// The map_server YAML file to write (the PGM image goes beside it, same name).
    #[arg(long)]
    pub out: PathBuf,
    /// Cell side (resolution) in metres.
    #[arg(long, default_value_t = 0.1, allow_negative_numbers = true)]
    pub cell: f64,
    /// Free space added around the tracks' bounding box on every side, metres.
    #[arg(long, default_value_t = 2.0, allow_negative_numbers = true)]
    pub margin: f64,
}
