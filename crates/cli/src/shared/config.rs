//! The configuration (`--config`) and the flags that override it in several commands.

use std::path::Path;

use anyhow::{Context, Result, bail};
use clap::Args;
use person_search_core::planner::RatesChoice;
use person_search_core::planner::opt::Objective;
use person_search_sim::files::config::{Config, read_config};

/// The configuration from `--config` (or the defaults).
pub fn load_config(path: Option<&Path>) -> Result<Config> {
    match path {
        Some(p) => Ok(read_config(p)?),
        None => Ok(Config::default()),
    }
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
    /// p_s,T(t_max) and the chance of coming back with a helper at all no lower than
    /// PSBT's), p-success (p_s,T(t_max)), deadline (p_s,T(D))
    /// (overrides `[planner] objective`).
    #[arg(long, value_parser = ["time", "p-success", "deadline"])]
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
        let (t_max, dt) = (config.planner.actions.t_max, config.planner.actions.dt);
        // Read on the grid step round(D/Δt): below Δt it could be step 0, where nothing has
        // succeeded yet.
        if !(d.is_finite() && d >= dt && d <= t_max) {
            bail!("--deadline {d}: expected seconds in [dt = {dt}, t_max = {t_max}]");
        }
        config.planner.deadline = Some(d);
    }
    Ok(())
}
