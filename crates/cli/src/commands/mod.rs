//! One module per subcommand: load inputs (io), run the library (core), write outputs.

pub mod analyze;
pub mod demo;
pub mod evaluate;
pub mod import;
pub mod learn;
mod map;
pub mod model;
pub mod plan;
pub mod trials;
pub mod world;

use anyhow::Result;

use crate::args::{Cli, Command, MapCommand};

/// Runs a parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Demo(a) => demo::run(&a),
        Command::Map(MapCommand::Info(a)) => map::info(&a),
        Command::Map(MapCommand::FromTracks(a)) => map::from_tracks(&a),
        Command::Analyze(a) => analyze::run(&a),
        Command::Learn(a) => learn::run(&a),
        Command::Plan(a) => plan::run(&a),
        Command::Evaluate(a) => evaluate::run(&a),
        Command::Trials(a) => trials::run(&a),
        Command::Config => {
            crate::out!(
                "{}",
                person_search_sim::files::config::Config::defaults_toml()
            );
            Ok(())
        }
        Command::Import(c) => import::run(&c),
        Command::Model(model::ModelCommand::Info(a)) => model::info(&a),
        Command::Model(model::ModelCommand::Query(a)) => model::query(&a),
        Command::Model(model::ModelCommand::Render(a)) => model::render(&a),
        Command::World(c) => world::run(&c),
    }
}
