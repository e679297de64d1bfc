//! The whole configuration file, `[simulation]` included (docs/formats.md §5).
//!
//! [`person_search_io::config::Config`] is generic over its `[simulation]` section; here that
//! section is [`SimParams`], read and checked. Every other section, the defaults and the error
//! messages are those of `person_search_io::config`.

use std::path::Path;

use person_search_io::config::SimulationSection;
pub use person_search_io::config::{ConfigError, MapParams};

use crate::execution::sim::SimParams;

/// The configuration with its `[simulation]` section.
pub type Config = person_search_io::config::Config<SimParams>;

impl SimulationSection for SimParams {
    fn validate(&self) -> Result<(), String> {
        SimParams::validate(self)
    }
}

/// Reads and validates a configuration file.
///
/// # Errors
/// [`ConfigError`] naming the file and the key.
pub fn read_config(path: &Path) -> Result<Config, ConfigError> {
    Config::read(path)
}

/// Parses and validates configuration text (`file` names it in errors).
///
/// # Errors
/// [`ConfigError`] naming the file and the key.
pub fn parse_config(file: &str, text: &str) -> Result<Config, ConfigError> {
    Config::parse(file, text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_round_trip_with_the_simulation() {
        let text = Config::defaults_toml();
        let back = parse_config("defaults.toml", &text).unwrap();
        assert_eq!(back, Config::default());
        assert!(text.contains("[simulation]"));
        assert!(text.contains("max_time = 1800.0"));
    }

    #[test]
    fn bad_simulation_keys_are_named() {
        for (text, key) in [
            ("[simulation]\ndt = 0.5\n", "dt"),
            ("[simulation]\nsight = \"glass\"\n", "sight"),
            ("[simulation]\nspeed = 0.5\nfast = true\n", "fast"),
        ] {
            let err = parse_config("c.toml", text).unwrap_err().to_string();
            assert!(err.starts_with("c.toml: "), "{err}");
            assert!(err.contains(key), "{text:?}: {err}");
            assert_eq!(err.lines().count(), 1, "{err}");
        }
    }
}
