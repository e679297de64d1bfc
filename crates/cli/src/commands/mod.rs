//! One module per subcommand: load inputs (io), run the library (core), write outputs.

mod map;

use anyhow::Result;

use crate::args::{Cli, Command, MapCommand};

/// Runs a parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Map(MapCommand::Info(a)) => map::info(&a),
    }
}
