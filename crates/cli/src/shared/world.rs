//! The world a command plans in: map, planning space, model and the chosen bin's rates.

use std::path::Path;

use anyhow::{Context, Result, bail};
use clap::Args;
use person_search_core::model::{PeopleModel, TimeBins};
use person_search_core::planner::PlanRates;
use person_search_core::planning::PlanningSpace;
use person_search_io::map::{LoadedMap, load_map};
use person_search_io::model_file::{read_model, read_model_bin};
use person_search_sim::files::config::Config;

use crate::shared::parse::parse_time_of_day;

/// Which time bin: `--time HH:MM` or `--bin K`.
#[derive(Debug, Args)]
#[group(multiple = false)]
pub struct BinChoice {
    /// Time of day (HH:MM or HH:MM:SS, or seconds within the period); its bin is used.
    #[arg(long, allow_hyphen_values = true)]
    pub time: Option<String>,
    /// Time bin index.
    #[arg(long, allow_negative_numbers = true)]
    pub bin: Option<usize>,
}

impl BinChoice {
    /// The chosen bin, or the bin with the most observed cells (the earliest on ties) when
    /// neither flag is given.
    pub fn resolve_or_busiest(&self, model: &PeopleModel) -> Result<usize> {
        Ok(match self.resolve(model)? {
            Some(b) => b,
            None => (0..model.bins().count())
                .rev()
                .max_by_key(|&b| model.observed_count(b))
                .unwrap_or(0),
        })
    }

    /// The chosen bin, or `None` when neither flag is given.
    pub fn resolve(&self, model: &PeopleModel) -> Result<Option<usize>> {
        self.resolve_in(model.bins())
    }

    /// [`Self::resolve`] given only the model's time bins.
    pub fn resolve_in(&self, bins: &TimeBins) -> Result<Option<usize>> {
        let n = bins.count();
        match (&self.time, self.bin) {
            (Some(t), _) => {
                let period = bins.period();
                let v = parse_time_of_day(t).with_context(|| format!("--time {t}"))?;
                if !(0.0..period).contains(&v) {
                    bail!(
                        "--time {t}: expected a time of day in [0, {period}) s (the model's \
                         period) or HH:MM[:SS]"
                    );
                }
                Ok(Some(bins.bin_of(v)))
            }
            (None, Some(k)) if k < n => Ok(Some(k)),
            (None, Some(k)) => bail!(
                "--bin {k} is out of range (the model has bins 0 to {})",
                n - 1
            ),
            (None, None) => Ok(None),
        }
    }
}

/// Refuses a model whose grid does not cover the map (up to one model cell), naming both files.
fn check_covers(space: &PlanningSpace, model: &PeopleModel, map: &Path, file: &Path) -> Result<()> {
    let (map_min, map_max) = space.geometry().world_bounds();
    let (model_min, model_max) = model.geometry().world_bounds();
    let slack = model.geometry().resolution();
    let covers = model_min.x <= map_min.x + slack
        && model_min.y <= map_min.y + slack
        && model_max.x >= map_max.x - slack
        && model_max.y >= map_max.y - slack;
    if !covers {
        bail!(
            "{}: the model's grid does not cover the map {}: the model spans {model_min}–{model_max}, \
             the map {map_min}–{map_max} (expected a model learned or imported over this map)",
            file.display(),
            map.display()
        );
    }
    Ok(())
}

/// The error of a help location given with `--at TEXT`: names the flag, and the configuration
/// file when its values (robot radius, snapping distance) may be why the location was refused.
pub fn help_error(
    e: person_search_core::planner::PlannerError,
    at: &str,
    config: Option<&Path>,
) -> anyhow::Error {
    use person_search_core::planner::PlannerError;
    use person_search_core::planning::PlanError;
    match &e {
        PlannerError::Help(PlanError::NotFree { .. }) => match config {
            Some(c) => anyhow::anyhow!(
                "--at {at}: {e} ([map] robot_radius and [planner] max_snap from {})",
                c.display()
            ),
            None => anyhow::anyhow!("--at {at}: {e}"),
        },
        PlannerError::Help(_) => anyhow::anyhow!("--at {at}: {e}"),
        _ => e.into(),
    }
}

/// Map, planning space, model and the rate field of the chosen bin, with the checks shared by
/// `plan`, `evaluate` and `trials`.
pub struct World {
    /// The map.
    pub map: LoadedMap,
    /// Its planning space.
    pub space: PlanningSpace,
    /// The model (from [`Self::load_bin`]: only the chosen bin's α and β, the other bins hold
    /// the prior).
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
        Self::load_with(map, model, when, config, false)
    }

    /// Loads what planning in the chosen bin needs: when `--bin` or `--time` names a bin, the
    /// model's other bins are checked but not kept ([`read_model_bin`]); the same plans and
    /// errors as [`Self::load`].
    pub fn load_bin(map: &Path, model: &Path, when: &BinChoice, config: &Config) -> Result<Self> {
        Self::load_with(map, model, when, config, true)
    }

    fn load_with(
        map: &Path,
        model: &Path,
        when: &BinChoice,
        config: &Config,
        one_bin: bool,
    ) -> Result<Self> {
        let loaded = load_map(map)?;
        let space = PlanningSpace::new(&loaded.grid, config.map.robot_radius)?;
        let model_path = model;
        let (model, _) = if one_bin {
            read_model_bin(model_path, &|bins| when.resolve_in(bins).ok().flatten())?
        } else {
            read_model(model_path)?
        };
        check_covers(&space, &model, map, model_path)?;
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
