//! One flag per configuration key: `--KEY` (with `-` for `_`) sets `[section] KEY` in the
//! commands that read that section; where a command reads two keys of the same name the section
//! is a prefix (`trials --planner-speed`, `--simulation-speed`). The flags are made from
//! [`person_search_io::config::KEYS`], so a new key gets its flag. Older flag names stay
//! accepted as hidden aliases.

use std::marker::PhantomData;
use std::path::Path;
use std::sync::OnceLock;

use anyhow::{Result, anyhow};
use clap::builder::PossibleValuesParser;
use clap::{Arg, ArgMatches, Command, FromArgMatches};
use person_search_io::config::{ConfigKey, KEYS, KeyKind, SECTIONS};
use person_search_sim::files::config::Config;

use crate::shared::parse::parse_time_of_day;

/// Which sections a command reads, and its flag names that differ from the rule.
pub trait Sections {
    /// The sections.
    const SECTIONS: &'static [&'static str];
    /// `(section, key, alias)`: hidden older names.
    const ALIASES: &'static [(&'static str, &'static str, &'static str)] = &[];
    /// `(section, key, flag)`: a flag name instead of the rule's (where the rule's name is taken
    /// by another flag of the command).
    const RENAMES: &'static [(&'static str, &'static str, &'static str)] = &[];
}

/// `learn`: `[model]`, `[learn]`, `[found]`.
#[derive(Debug, Clone, Copy)]
pub struct LearnSections;
impl Sections for LearnSections {
    const SECTIONS: &'static [&'static str] = &["model", "learn", "found"];
    const ALIASES: &'static [(&'static str, &'static str, &'static str)] = &[
        ("model", "alpha0", "prior-alpha"),
        ("model", "beta0", "prior-beta"),
        ("learn", "training_range", "range"),
        ("learn", "time_offset", "start-time"),
    ];
}

/// `plan` and `evaluate`: `[map]`, `[planner]`, `[planner.actions]`.
#[derive(Debug, Clone, Copy)]
pub struct PlanSections;
impl Sections for PlanSections {
    const SECTIONS: &'static [&'static str] = &["map", "planner", "planner.actions"];
}

/// `trials`: `[map]`, `[planner]`, `[planner.actions]`, `[simulation]`.
#[derive(Debug, Clone, Copy)]
pub struct TrialsSections;
impl Sections for TrialsSections {
    const SECTIONS: &'static [&'static str] = &["map", "planner", "planner.actions", "simulation"];
    const ALIASES: &'static [(&'static str, &'static str, &'static str)] = &[
        ("simulation", "dt", "dt"),
        ("simulation", "speed", "speed"),
        ("simulation", "l_fail", "l-fail"),
        ("simulation", "confirm_time", "confirm"),
        ("simulation", "fov_deg", "fov"),
    ];
    // `--places` is the places.json of `--at NAME`.
    const RENAMES: &'static [(&'static str, &'static str, &'static str)] =
        &[("planner", "places", "planner-places")];
}

/// `config`: every section.
#[derive(Debug, Clone, Copy)]
pub struct AllSections;
impl Sections for AllSections {
    const SECTIONS: &'static [&'static str] = &SECTIONS;
}

/// The flag of `key` in a command reading `S`'s sections, without `--`.
pub fn flag_of<S: Sections>(key: &ConfigKey) -> String {
    S::RENAMES
        .iter()
        .find(|(s, k, _)| *s == key.section && *k == key.key)
        .map_or_else(|| key.flag(S::SECTIONS), |(_, _, f)| (*f).to_string())
}

/// The flag of `key` as the user spelled it on this command line (an older alias, if that is
/// what was given), else [`flag_of`]; for error messages.
pub fn spelled<S: Sections>(key: &ConfigKey) -> String {
    let canonical = flag_of::<S>(key);
    let aliases = S::ALIASES
        .iter()
        .filter(|(s, k, _)| *s == key.section && *k == key.key)
        .map(|(_, _, a)| (*a).to_string());
    let args: Vec<String> = std::env::args().collect();
    std::iter::once(canonical.clone())
        .chain(aliases)
        .find(|name| {
            let long = format!("--{name}");
            args.iter()
                .any(|a| *a == long || a.starts_with(&format!("{long}=")))
        })
        .unwrap_or(canonical)
}

/// The keys of `S`'s sections.
fn keys_of<S: Sections>() -> impl Iterator<Item = &'static ConfigKey> {
    KEYS.iter().filter(|k| S::SECTIONS.contains(&k.section))
}

/// A string that lives as long as the program (clap wants `&'static str` names), made once per
/// distinct text.
fn intern(text: String) -> &'static str {
    static TABLE: OnceLock<std::sync::Mutex<Vec<&'static str>>> = OnceLock::new();
    let mut table = TABLE
        .get_or_init(Default::default)
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    if let Some(s) = table.iter().find(|s| **s == text) {
        return s;
    }
    let s: &'static str = Box::leak(text.into_boxed_str());
    table.push(s);
    s
}

/// The clap id of a key's flag.
fn id_of(key: &ConfigKey) -> &'static str {
    intern(format!("config:{}.{}", key.section, key.key))
}

/// The configuration keys a command's flags set, in the order of [`KEYS`].
#[derive(Debug, Clone)]
pub struct ConfigFlags<S> {
    /// `(key, text given)` of every flag given.
    pub set: Vec<(&'static ConfigKey, String)>,
    sections: PhantomData<S>,
}

impl<S> Default for ConfigFlags<S> {
    fn default() -> Self {
        Self {
            set: Vec::new(),
            sections: PhantomData,
        }
    }
}

impl<S: Sections> FromArgMatches for ConfigFlags<S> {
    fn from_arg_matches(matches: &ArgMatches) -> Result<Self, clap::Error> {
        let mut out = Self::default();
        out.update_from_arg_matches(matches)?;
        Ok(out)
    }

    fn update_from_arg_matches(&mut self, matches: &ArgMatches) -> Result<(), clap::Error> {
        for key in keys_of::<S>() {
            if let Some(v) = matches.get_one::<String>(id_of(key)) {
                self.set.retain(|(k, _)| k != &key);
                self.set.push((key, v.clone()));
            }
        }
        Ok(())
    }
}

impl<S: Sections> clap::Args for ConfigFlags<S> {
    fn augment_args(cmd: Command) -> Command {
        let mut cmd = cmd;
        for key in keys_of::<S>() {
            let flag = intern(flag_of::<S>(key));
            let section = if key.section == "planner.actions" {
                "planner.actions"
            } else {
                key.section
            };
            let mut arg = Arg::new(id_of(key))
                .long(flag)
                .help(format!("{} ([{section}] {})", key.doc, key.key))
                .help_heading("Configuration (each flag overrides its key of --config)")
                .allow_hyphen_values(true);
            arg = match key.kind {
                KeyKind::Float => arg.value_name(if key.key == "time_offset" {
                    "SECONDS|HH:MM"
                } else {
                    "NUMBER"
                }),
                KeyKind::Integer => arg.value_name("N"),
                KeyKind::Text => arg.value_name("TEXT"),
                KeyKind::Choice(words) => arg
                    .value_name("WORD")
                    .value_parser(PossibleValuesParser::new(words.iter().copied())),
            };
            for (_, _, alias) in S::ALIASES
                .iter()
                .filter(|(s, k, _)| *s == key.section && *k == key.key)
            {
                arg = arg.visible_alias(*alias);
            }
            cmd = cmd.arg(arg);
        }
        cmd
    }

    fn augment_args_for_update(cmd: Command) -> Command {
        Self::augment_args(cmd)
    }
}

impl<S: Sections> ConfigFlags<S> {
    /// The text given for `[section] key`, if its flag was given.
    pub fn get(&self, section: &str, key: &str) -> Option<&str> {
        self.set
            .iter()
            .find(|(k, _)| k.section == section && k.key == key)
            .map(|(_, v)| v.as_str())
    }

    /// Sets every given key in `config`, then validates it. Errors name the flag (or, for a
    /// value from the file, `file` and the key).
    pub fn apply(&self, config: &mut Config, file: Option<&Path>) -> Result<()> {
        self.set_all(config)?;
        self.validate(config, file)
    }

    /// Validates `config` after [`Self::set_all`], naming the flag of a bad value.
    pub fn validate(&self, config: &Config, file: Option<&Path>) -> Result<()> {
        config.validate().map_err(|m| self.blame(&m, file))
    }

    /// Sets every given key in `config` (types and choices checked, ranges not yet).
    pub fn set_all(&self, config: &mut Config) -> Result<()> {
        for (key, text) in &self.set {
            let flag = spelled::<S>(key);
            let value = if key.key == "time_offset" {
                parse_time_of_day(text)
                    .map_err(|e| anyhow!("--{flag} {text:?}: {e}"))?
                    .to_string()
            } else {
                text.clone()
            };
            config
                .set(key, &value)
                .map_err(|e| anyhow!("--{flag} {text}: {e}"))?;
        }
        Ok(())
    }

    /// The error of a validation message `[section] text`: the flag of the set key it names
    /// first, else the file, else "invalid parameters".
    pub fn blame(&self, message: &str, file: Option<&Path>) -> anyhow::Error {
        let (section, rest) = message
            .strip_prefix('[')
            .and_then(|m| m.split_once("] "))
            .unwrap_or(("", message));
        let is_word = |text: &str, at: usize, len: usize| {
            let b = text.as_bytes();
            let edge = |c: u8| !(c.is_ascii_alphanumeric() || c == b'_');
            (at == 0 || edge(b[at - 1])) && (at + len == b.len() || edge(b[at + len]))
        };
        let named = self
            .set
            .iter()
            // "[planner.actions] speed …" names its own section; a "[planner] …" message may
            // also name keys of the sections below it (a deadline against t_max).
            .filter(|(k, _)| k.section == section || k.section.split('.').next() == Some(section))
            .filter_map(|(k, v)| {
                rest.match_indices(k.key)
                    .map(|(at, _)| at)
                    .find(|&at| is_word(rest, at, k.key.len()))
                    .map(|at| (at, k, v))
            })
            .min_by_key(|(at, _, _)| *at);
        match (named, file) {
            (Some((_, k, v)), _) => anyhow!("--{} {v}: {message}", spelled::<S>(k)),
            (None, Some(f)) => anyhow!("{}: {message}", f.display()),
            (None, None) => anyhow!("invalid parameters: {message}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_follow_the_keys_and_are_unique_per_command() {
        fn check<S: Sections>() -> Vec<String> {
            let flags: Vec<String> = keys_of::<S>().map(flag_of::<S>).collect();
            let mut sorted = flags.clone();
            sorted.sort();
            sorted.dedup();
            assert_eq!(sorted.len(), flags.len(), "{flags:?}");
            flags
        }
        let plan = check::<PlanSections>();
        assert!(plan.contains(&"t-max".to_string()) && plan.contains(&"speed".to_string()));
        let trials = check::<TrialsSections>();
        assert!(trials.contains(&"planner-speed".to_string()));
        assert!(trials.contains(&"simulation-speed".to_string()));
        assert!(trials.contains(&"planner-places".to_string()));
        let learn = check::<LearnSections>();
        assert!(learn.contains(&"model-alpha0".to_string()));
        assert!(learn.contains(&"confirm-time".to_string()));
        check::<AllSections>();
    }
}
