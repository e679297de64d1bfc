//! The configuration file: every parameter of person-search in one TOML file (docs/formats.md §5), all
//! keys optional, defaults the paper's. `person-search config` prints the defaults as a
//! documented file to start from.
//!
//! ```toml
//! [map]
//! robot_radius = 0.3        # m; obstacles and unknown space are inflated by it
//! frame_id = "map"          # ROS frame id of the poses and paths in tree.xml
//!
//! [model]                   # the people occurrence model
//! cell_size = 1.0           # m
//! bin_length = 3600.0       # s
//! period = 86400.0          # s
//! alpha0 = 1.0
//! beta0 = 1.0
//! max_variance = 0.000277…  # s⁻²; cells with a larger posterior variance are unobserved
//!
//! [learn]                   # learning from logs
//! step = 1.0                # s
//! training_range = 5.0      # m
//! …
//!
//! [found]                   # the found-person layer (docs/found-model.md)
//! confirm_time = 3.0        # s within r and in view to count as found (τ)
//! detection_radius = 2.0    # m (must equal [planner.actions] detection_radius)
//! min_exposure = 60.0       # s of watching after which a cell counts as observed
//! …
//!
//! [planner]
//! rates = "auto"            # "auto" | "found" | "occurrence"
//! places = 6
//! n_lambda = 50
//! max_distance = 40.0       # m
//! max_snap = 1.0            # m
//! tsp = "auto"              # "auto" | "exact" | "ga"
//! objective = "time"        # psbt-opt: "time" | "p-success" | "deadline"
//! # deadline = 200.0        # s, of objective = "deadline" (default t_max)
//! opt_budget = 3000         # psbt-opt: most trees scored (deterministic)
//! opt_places = 8            # psbt-opt: candidate places beyond PSBT's n
//!
//! [planner.actions]
//! detection_radius = 2.0    # m
//! confidence = 0.9
//! dt = 1.0                  # s
//! l_fail = 100.0            # m
//! speed = 0.5               # m/s
//! t_max = 200.0             # s
//!
//! [simulation]              # the simulated robot of `trials` (person-search-sim)
//! dt = 0.1                  # s
//! speed = 0.5               # m/s
//! l_fail = 100.0            # m
//! confirm_time = 3.0        # s within r to count as found
//! fov_deg = 360.0
//! sight = "walls"           # "walls" | "all" | "none"
//! max_time = 1800.0         # s
//! ```
//!
//! `learn` reads `[model]`, `[learn]` and `[found]`, `plan` and `evaluate` read `[map]` and `[planner]`,
//! `trials` all of them; command-line flags override the file.
//!
//! The `[simulation]` section belongs to the simulator (`person-search-sim`), which this crate
//! does not depend on: [`Config`] is generic over it ([`SimulationSection`]). `Config` alone
//! (`Config<NoSimulation>`, what [`read_config`] returns) is the planning configuration: it
//! accepts a `[simulation]` section without reading it, and [`Config::defaults_toml`] leaves it
//! out. `person_search_sim::files::config::Config` is `Config<SimParams>`, the whole file.

use std::fmt::Debug;
use std::path::Path;

use person_search_core::model::{FoundParams, LearnParams, ModelParams};
use person_search_core::planner::PlannerParams;
use serde::de::{DeserializeOwned, IgnoredAny};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use thiserror::Error;

/// Map-related parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MapParams {
    /// Robot radius in metres (default: 0.3): obstacles and unknown space are inflated by it.
    pub robot_radius: f64,
    /// The map's ROS frame id (default: `map`; a map_server YAML has none), written into the
    /// PoseStamped and Path ports of `tree.xml`.
    pub frame_id: String,
}

impl Default for MapParams {
    fn default() -> Self {
        Self {
            robot_radius: 0.3,
            frame_id: crate::bt_xml::DEFAULT_FRAME_ID.into(),
        }
    }
}

/// The `[simulation]` section of a configuration, owned by the crate that simulates.
pub trait SimulationSection:
    Debug + Clone + PartialEq + Default + Serialize + DeserializeOwned
{
    /// Checks the section.
    ///
    /// # Errors
    /// A message naming the first invalid key.
    fn validate(&self) -> Result<(), String>;

    /// Whether the section is left out of written configurations (default: no).
    fn is_skipped(&self) -> bool {
        false
    }
}

/// `[simulation]` as a program without the simulator reads it: accepted whatever it holds,
/// never checked, never written.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct NoSimulation;

impl Serialize for NoSimulation {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_unit()
    }
}

impl<'de> Deserialize<'de> for NoSimulation {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        IgnoredAny::deserialize(deserializer).map(|_| NoSimulation)
    }
}

impl SimulationSection for NoSimulation {
    fn validate(&self) -> Result<(), String> {
        Ok(())
    }

    fn is_skipped(&self) -> bool {
        true
    }
}

/// The whole configuration, with the `[simulation]` section `S` ([`NoSimulation`]: the
/// planning configuration).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(
    default,
    deny_unknown_fields,
    bound(
        serialize = "S: SimulationSection",
        deserialize = "S: SimulationSection"
    )
)]
pub struct Config<S = NoSimulation> {
    /// `[map]`.
    pub map: MapParams,
    /// `[model]`.
    pub model: ModelParams,
    /// `[learn]`.
    pub learn: LearnParams,
    /// `[found]`: the found-person layer `learn` adds to the model.
    pub found: FoundParams,
    /// `[planner]` and `[planner.actions]`.
    pub planner: PlannerParams,
    /// `[simulation]`: the simulated robot and its perception in `trials` (its detection radius
    /// is always `[planner.actions] detection_radius`).
    #[serde(skip_serializing_if = "SimulationSection::is_skipped")]
    pub simulation: S,
}

/// Why a configuration file was refused.
#[derive(Debug, Error)]
pub enum ConfigError {
    /// The file cannot be read.
    #[error("{file}: cannot read the file: {cause}")]
    Io {
        /// The file.
        file: String,
        /// The cause.
        cause: std::io::Error,
    },
    /// Not valid TOML or an unknown/ill-typed key.
    #[error("{file}: {message}")]
    Syntax {
        /// The file.
        file: String,
        /// The parser's message (names the key and line).
        message: String,
    },
    /// A value is out of range.
    #[error("{file}: {message}")]
    Invalid {
        /// The file.
        file: String,
        /// What is wrong.
        message: String,
    },
}

/// The largest accepted robot radius, in metres (`[map] robot_radius`): a service robot is at
/// most a few metres across, and the inflation's work grows with the radius squared.
pub const MAX_ROBOT_RADIUS: f64 = 10.0;

impl<S: SimulationSection> Config<S> {
    /// Checks every section.
    ///
    /// # Errors
    /// A message naming the section and key.
    pub fn validate(&self) -> Result<(), String> {
        let r = self.map.robot_radius;
        if !(r.is_finite() && (0.0..=MAX_ROBOT_RADIUS).contains(&r)) {
            return Err(format!(
                "[map] robot_radius = {r} (expected metres in [0, {MAX_ROBOT_RADIUS}])"
            ));
        }
        crate::bt_xml::check_frame_id(&self.map.frame_id)
            .map_err(|e| format!("[map] frame_id: {e}"))?;
        self.model.validate().map_err(|e| format!("[model] {e}"))?;
        self.learn.validate().map_err(|e| format!("[learn] {e}"))?;
        self.found.validate().map_err(|e| format!("[found] {e}"))?;
        // The action keys first, under their own section's name.
        self.planner
            .actions
            .validate()
            .map_err(|e| format!("[planner.actions] {e}"))?;
        self.planner
            .validate()
            .map_err(|e| format!("[planner] {e}"))?;
        self.simulation
            .validate()
            .map_err(|e| format!("[simulation] {e}"))?;
        Ok(())
    }

    /// The defaults as TOML text.
    pub fn defaults_toml() -> String {
        let body = toml::to_string_pretty(&Self::default()).unwrap_or_default();
        format!(
            "# person-search configuration: every key is optional; these are the defaults (the\n\
             # paper's values). Units: metres, seconds, events per second.\n\n{body}"
        )
    }

    /// Reads and validates a configuration file.
    ///
    /// # Errors
    /// [`ConfigError`] naming the file and the key.
    pub fn read(path: &Path) -> Result<Self, ConfigError> {
        let file = path.display().to_string();
        let text = crate::input::read_text_limited(path, crate::input::InputKind::Config).map_err(
            |cause| ConfigError::Io {
                file: file.clone(),
                cause,
            },
        )?;
        Self::parse(&file, &text)
    }

    /// Parses and validates configuration text (`file` names it in errors).
    ///
    /// # Errors
    /// [`ConfigError`] naming the file and the key.
    pub fn parse(file: &str, text: &str) -> Result<Self, ConfigError> {
        let config: Self = toml::from_str(text).map_err(|e| ConfigError::Syntax {
            file: file.to_string(),
            message: e.to_string().replace('\n', " ").trim().to_string(),
        })?;
        config.validate().map_err(|message| ConfigError::Invalid {
            file: file.to_string(),
            message,
        })?;
        Ok(config)
    }
}

/// The kind of value a configuration key holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KeyKind {
    /// A number (TOML float; integers are accepted).
    Float,
    /// A non-negative integer.
    Integer,
    /// Free text.
    Text,
    /// One of a closed set of words.
    Choice(&'static [&'static str]),
}

/// One key of the configuration: where it lives, what it holds, what it means.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConfigKey {
    /// The TOML table: `map`, `model`, `learn`, `found`, `planner`, `planner.actions` or
    /// `simulation`.
    pub section: &'static str,
    /// The key within it.
    pub key: &'static str,
    /// What it holds.
    pub kind: KeyKind,
    /// One line: what it means, with its unit.
    pub doc: &'static str,
}

impl ConfigKey {
    /// The command-line flag that sets it in a command reading `sections`, without the leading
    /// `--`: the key with `-` for `_`, prefixed by its section (`planner` for
    /// `[planner.actions]`) when another of those sections has a key of the same name
    /// (`trials --planner-speed` and `--simulation-speed`; `plan --speed`).
    pub fn flag(&self, sections: &[&str]) -> String {
        let name = self.key.replace('_', "-");
        let twins = KEYS
            .iter()
            .filter(|k| k.key == self.key && sections.contains(&k.section))
            .count();
        if twins > 1 {
            let section = self.section.split('.').next().unwrap_or(self.section);
            format!("{section}-{name}")
        } else {
            name
        }
    }
}

/// Every section of the configuration, in file order.
pub const SECTIONS: [&str; 7] = [
    "map",
    "model",
    "learn",
    "found",
    "planner",
    "planner.actions",
    "simulation",
];

const RATES: &[&str] = &["auto", "found", "occurrence"];
const TSP: &[&str] = &["auto", "exact", "ga"];
const OBJECTIVES: &[&str] = &["time", "p-success", "deadline"];
const SIGHT: &[&str] = &["walls", "all", "none"];

/// Every key of the configuration, in the order `person-search config` prints them.
pub const KEYS: &[ConfigKey] = &[
    key(
        "map",
        "robot_radius",
        KeyKind::Float,
        "m; obstacles and unknown space are inflated by it",
    ),
    key(
        "map",
        "frame_id",
        KeyKind::Text,
        "ROS frame id of the poses and paths in tree.xml",
    ),
    key(
        "model",
        "cell_size",
        KeyKind::Float,
        "m, side of a model cell",
    ),
    key(
        "model",
        "bin_length",
        KeyKind::Float,
        "s, length of a time bin",
    ),
    key(
        "model",
        "period",
        KeyKind::Float,
        "s, period of the bins (86400: bins are times of day)",
    ),
    key(
        "model",
        "alpha0",
        KeyKind::Float,
        "prior shape of the occurrence rates",
    ),
    key(
        "model",
        "beta0",
        KeyKind::Float,
        "s, prior rate of the occurrence rates",
    ),
    key(
        "model",
        "max_variance",
        KeyKind::Float,
        "s⁻²; a cell with a larger posterior variance is unobserved",
    ),
    key("learn", "step", KeyKind::Float, "s, observation step"),
    key(
        "learn",
        "training_range",
        KeyKind::Float,
        "m; cells and tracks this close to the robot are observed",
    ),
    key(
        "learn",
        "max_pose_gap",
        KeyKind::Float,
        "s, longest pose gap interpolated over",
    ),
    key(
        "learn",
        "min_track_duration",
        KeyKind::Float,
        "s; shorter tracks are dropped",
    ),
    key(
        "learn",
        "segment_distance",
        KeyKind::Float,
        "m; a track piece ends after this distance",
    ),
    key(
        "learn",
        "segment_duration",
        KeyKind::Float,
        "s; a track piece ends after this time",
    ),
    key(
        "learn",
        "time_offset",
        KeyKind::Float,
        "s (or HH:MM on the command line), time of day of the logs' t = 0",
    ),
    key(
        "found",
        "confirm_time",
        KeyKind::Float,
        "s within r and in view to count as found (τ)",
    ),
    key(
        "found",
        "detection_radius",
        KeyKind::Float,
        "m, r of the found-person layer (plan with the same r)",
    ),
    key(
        "found",
        "speed",
        KeyKind::Float,
        "m/s of the virtual searching robot",
    ),
    key(
        "found",
        "min_exposure",
        KeyKind::Float,
        "s of watching after which a cell counts as observed",
    ),
    key(
        "found",
        "alpha0",
        KeyKind::Float,
        "prior shape of the found rates",
    ),
    key(
        "found",
        "beta0",
        KeyKind::Float,
        "s, prior rate of the found rates",
    ),
    key(
        "found",
        "lead",
        KeyKind::Float,
        "s; seen this soon after a watch starts counts as already there",
    ),
    key(
        "found",
        "max_gap",
        KeyKind::Float,
        "s, longest gap within a track still seen throughout",
    ),
    key(
        "found",
        "join_gap",
        KeyKind::Float,
        "s, track stitching: longest break bridged (0: off)",
    ),
    key(
        "found",
        "join_distance",
        KeyKind::Float,
        "m, track stitching: farthest jump bridged",
    ),
    key(
        "found",
        "flicker",
        KeyKind::Float,
        "s out of view still counted as seen",
    ),
    key(
        "found",
        "sample",
        KeyKind::Float,
        "s, replay step of the virtual observers",
    ),
    key(
        "planner",
        "rates",
        KeyKind::Choice(RATES),
        "layer planned on: auto (found when the model has it), found, occurrence",
    ),
    key(
        "planner",
        "places",
        KeyKind::Integer,
        "number of sampled places n",
    ),
    key(
        "planner",
        "n_lambda",
        KeyKind::Integer,
        "cells of largest rate the gc baseline chooses among",
    ),
    key(
        "planner",
        "max_distance",
        KeyKind::Float,
        "m, farthest path distance of a place from the help location",
    ),
    key(
        "planner",
        "max_snap",
        KeyKind::Float,
        "m the help location may be moved to reach free space",
    ),
    key(
        "planner",
        "tsp",
        KeyKind::Choice(TSP),
        "place-order solver: auto, exact (Held–Karp), ga (the paper's)",
    ),
    key(
        "planner",
        "objective",
        KeyKind::Choice(OBJECTIVES),
        "what psbt-opt optimises: time, p-success, deadline",
    ),
    key(
        "planner",
        "deadline",
        KeyKind::Float,
        "s, the deadline of objective = \"deadline\" (default t_max)",
    ),
    key(
        "planner",
        "opt_budget",
        KeyKind::Integer,
        "psbt-opt: most trees scored (deterministic)",
    ),
    key(
        "planner",
        "opt_places",
        KeyKind::Integer,
        "psbt-opt: candidate places beyond PSBT's n",
    ),
    key(
        "planner.actions",
        "detection_radius",
        KeyKind::Float,
        "m, r: a person this close is found",
    ),
    key(
        "planner.actions",
        "confidence",
        KeyKind::Float,
        "p′ of a wait's timeout (above 1 − 1/e ≈ 0.632)",
    ),
    key(
        "planner.actions",
        "dt",
        KeyKind::Float,
        "s, time step Δt of the analysis",
    ),
    key(
        "planner.actions",
        "l_fail",
        KeyKind::Float,
        "m, mean distance between navigation failures",
    ),
    key(
        "planner.actions",
        "speed",
        KeyKind::Float,
        "m/s, average robot speed v̄",
    ),
    key(
        "planner.actions",
        "t_max",
        KeyKind::Float,
        "s, look-ahead time (a multiple of dt)",
    ),
    key(
        "planner.actions",
        "wait_margin",
        KeyKind::Float,
        "s a found-layer wait lasts beyond τ at least",
    ),
    key(
        "simulation",
        "dt",
        KeyKind::Float,
        "s, simulation step (at most 0.1)",
    ),
    key(
        "simulation",
        "speed",
        KeyKind::Float,
        "m/s of the simulated robot",
    ),
    key(
        "simulation",
        "l_fail",
        KeyKind::Float,
        "m, mean distance between simulated navigation failures",
    ),
    key(
        "simulation",
        "confirm_time",
        KeyKind::Float,
        "s within r and in view to count as found",
    ),
    key(
        "simulation",
        "fov_deg",
        KeyKind::Float,
        "degrees of field of view, centred on the heading",
    ),
    key(
        "simulation",
        "sight",
        KeyKind::Choice(SIGHT),
        "what blocks the view: walls, all (every occupied cell), none",
    ),
    key(
        "simulation",
        "max_time",
        KeyKind::Float,
        "s; a run still going then fails",
    ),
    key(
        "simulation",
        "rejoin",
        KeyKind::Float,
        "m a planned path may start from the robot and still be followed",
    ),
];

const fn key(
    section: &'static str,
    key: &'static str,
    kind: KeyKind,
    doc: &'static str,
) -> ConfigKey {
    ConfigKey {
        section,
        key,
        kind,
        doc,
    }
}

/// The key `key` of table `section`.
pub fn find_key(section: &str, key: &str) -> Option<&'static ConfigKey> {
    KEYS.iter().find(|k| k.section == section && k.key == key)
}

impl<S: SimulationSection> Config<S> {
    /// Sets one key from its text (as a flag gives it), then checks the whole configuration
    /// can still be read (types, choices). Range checks are left to [`Config::validate`].
    ///
    /// # Errors
    /// What is wrong with the value, without the key's name.
    pub fn set(&mut self, key: &ConfigKey, text: &str) -> Result<(), String> {
        let text = text.trim();
        let value = match key.kind {
            KeyKind::Float => toml::Value::Float(
                text.parse::<f64>()
                    .map_err(|_| format!("{text:?} is not a number"))?,
            ),
            KeyKind::Integer => toml::Value::Integer(
                text.parse::<u32>()
                    .map_err(|e| match e.kind() {
                        std::num::IntErrorKind::PosOverflow => {
                            format!("{text:?} is too large (expected at most {})", u32::MAX)
                        }
                        _ => format!("{text:?} is not a whole number >= 0"),
                    })?
                    .into(),
            ),
            KeyKind::Text => toml::Value::String(text.to_string()),
            KeyKind::Choice(words) => {
                if !words.contains(&text) {
                    return Err(format!("{text:?}: expected one of {}", words.join(", ")));
                }
                toml::Value::String(text.to_string())
            }
        };
        let mut doc = toml::Value::try_from(&*self).map_err(|e| e.to_string())?;
        let mut table = &mut doc;
        for part in key.section.split('.') {
            table = table
                .as_table_mut()
                .and_then(|t| t.get_mut(part))
                .ok_or_else(|| format!("no table [{}]", key.section))?;
        }
        table
            .as_table_mut()
            .ok_or_else(|| format!("[{}] is not a table", key.section))?
            .insert(key.key.to_string(), value);
        *self = doc
            .try_into()
            .map_err(|e: toml::de::Error| e.message().to_string())?;
        Ok(())
    }

    /// The configuration as TOML with a comment after every key saying what it means (what
    /// `person-search config` prints). `deadline`, unset by default, is printed commented out.
    pub fn commented_toml(&self) -> String {
        use std::fmt::Write as _;
        let body = toml::to_string_pretty(self).unwrap_or_default();
        let mut out = String::from(
            "# person-search configuration. Every key is optional; `person-search config` prints\n\
             # the defaults (the paper's values) or, with --config and flags, the configuration\n\
             # they give. Every key can also be set by a flag of the same name, --KEY with - for\n\
             # _, in the commands that read its section (`learn`: model, learn, found; `plan`,\n\
             # `evaluate`: map, planner; `trials`: map, planner, simulation); where a command\n\
             # reads two keys of one name the section is a prefix: trials --planner-speed,\n\
             # --simulation-speed. Units: metres, seconds, events per second.\n",
        );
        let mut section = String::new();
        let width = body
            .lines()
            .filter(|l| !l.starts_with('['))
            .map(|l| l.chars().count())
            .max()
            .unwrap_or(0)
            .max(24);
        for line in body.lines() {
            let trimmed = line.trim();
            if let Some(name) = trimmed.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
                section = name.to_string();
                out.push('\n');
                out.push_str(line);
                out.push('\n');
                continue;
            }
            if trimmed.is_empty() {
                continue;
            }
            let name = trimmed.split('=').next().unwrap_or("").trim();
            let doc = find_key(&section, name).map_or("", |k| k.doc);
            let pad = width.saturating_sub(line.chars().count());
            let _ = writeln!(out, "{line}{}  # {doc}", " ".repeat(pad));
            if section == "planner" && name == "objective" && self.planner.deadline.is_none() {
                let line = format!("# deadline = {:?}", self.planner.actions.t_max);
                let doc = find_key("planner", "deadline").map_or("", |k| k.doc);
                let pad = width.saturating_sub(line.chars().count());
                let _ = writeln!(out, "{line}{}  # {doc}", " ".repeat(pad));
            }
        }
        out
    }
}

/// Reads and validates the planning configuration (`[simulation]` accepted unread).
///
/// # Errors
/// [`ConfigError`] naming the file and the key.
pub fn read_config(path: &Path) -> Result<Config, ConfigError> {
    Config::read(path)
}

/// Parses and validates the planning configuration (`file` names it in errors).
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
    fn defaults_round_trip() {
        let text = <Config>::defaults_toml();
        let back = parse_config("defaults.toml", &text).unwrap();
        assert_eq!(back, Config::default());
        assert!(text.contains("[planner.actions]"));
        assert!(text.contains("t_max = 200.0"));
        assert!(!text.contains("[simulation]"));
    }

    #[test]
    fn the_simulation_section_is_accepted_unread() {
        let c = parse_config(
            "c.toml",
            "[planner]\nplaces = 4\n[simulation]\ndt = 0.5\nsight = \"glass\"\nanything = 1\n",
        )
        .unwrap();
        assert_eq!(c.planner.places, 4);
        assert_eq!(c.simulation, NoSimulation);
    }

    #[test]
    fn partial_files_keep_the_other_defaults() {
        let c = parse_config(
            "c.toml",
            "[planner]\nplaces = 4\n[planner.actions]\nspeed = 0.8\n[map]\nrobot_radius = 0.25\n\
             frame_id = \"odom\"\n",
        )
        .unwrap();
        assert_eq!(c.planner.places, 4);
        assert_eq!(c.planner.actions.speed, 0.8);
        assert_eq!(c.planner.actions.t_max, 200.0);
        assert_eq!(c.map.robot_radius, 0.25);
        assert_eq!(c.map.frame_id, "odom");
        assert_eq!(c.model, ModelParams::default());
    }

    #[test]
    fn bad_files_name_the_key() {
        let cases = [
            ("[planner]\nplaces = \"six\"\n", "places"),
            ("[planner]\nplace = 6\n", "place"),
            ("[planer]\n", "planer"),
            ("[planner.actions]\nconfidence = 0.5\n", "confidence"),
            ("[planner.actions]\nt_max = 200.5\n", "t_max"),
            ("[map]\nrobot_radius = -1\n", "robot_radius"),
            ("[map]\nrobot_radius = 10.5\n", "robot_radius"),
            (
                "[planner.actions]\ndetection_radius = 1e308\n",
                "[planner.actions] detection_radius",
            ),
            ("[planner.actions]\nspeed = -1\n", "[planner.actions] speed"),
            ("[map]\nframe_id = \"a;b\"\n", "frame_id"),
            ("[model]\ncell_size = 0\n", "cell_size"),
            ("[learn]\nstep = -1\n", "step"),
            ("not toml at all [", "c.toml"),
            ("[planner]\nobjective = \"fast\"\n", "objective"),
            ("[planner]\ndeadline = 300\n", "deadline"),
            ("[planner]\nopt_budget = 0\n", "opt_budget"),
        ];
        for (text, key) in cases {
            let err = parse_config("c.toml", text).unwrap_err().to_string();
            assert!(err.starts_with("c.toml: "), "{err}");
            assert!(err.contains(key), "{text:?}: {err}");
            assert_eq!(err.lines().count(), 1, "{err}");
        }
    }
}
