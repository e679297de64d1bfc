//! The planner's parameters and choices (strategy, engine, rate layer, place order) and its
//! errors.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::actions::ActionParams;
use crate::grid::Point;
use crate::model::{FoundField, PeopleModel, RateField};
use crate::planning::{PlanError, PlanningSpace};

use super::{HelpContext, opt};
use crate::tsp::{self, GaParams};

/// How the place order is found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TspMethod {
    /// Exact for up to [`tsp::MAX_EXACT`] places, the genetic algorithm beyond (default).
    #[default]
    Auto,
    /// Held–Karp.
    Exact,
    /// The paper's genetic algorithm.
    Ga,
}

/// The strategies of docs/design.md §8.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Strategy {
    /// Person Search Behavior Tree, chosen with the paper's `dtmc` analysis.
    Psbt,
    /// PSBT chosen with the exact `schedule` analysis.
    PsbtExact,
    /// Greedy to the global maximum: search to the admissible cell of largest λ, wait there.
    Gm,
    /// Greedy to a close maximum: of the n_λ cells of largest λ, the nearest by path.
    Gc,
    /// Uniform random sampling of goals, TSP order, each waited at or not at random.
    Rnd,
    /// Wait at the help location.
    W,
    /// Never wait: PSBT's places and order, searched through.
    Nw,
    /// Beyond the paper: places, order, waits and wait durations searched for the chosen
    /// objective with the exact engine ([`opt`]).
    PsbtOpt,
}

impl Strategy {
    /// All strategies, in the order the reports list them. `trials` numbers a strategy's
    /// random stream by its place here, so reordering this list changes every trial's runs.
    pub const ALL: [Strategy; 8] = [
        Strategy::Psbt,
        Strategy::PsbtExact,
        Strategy::Gm,
        Strategy::Gc,
        Strategy::Rnd,
        Strategy::W,
        Strategy::Nw,
        Strategy::PsbtOpt,
    ];

    /// The strategies of the paper (and `psbt-exact`): every one but `psbt-opt`, which starts
    /// from their trees.
    pub const BASELINES: [Strategy; 7] = [
        Strategy::Psbt,
        Strategy::PsbtExact,
        Strategy::Gm,
        Strategy::Gc,
        Strategy::Rnd,
        Strategy::W,
        Strategy::Nw,
    ];

    /// The command-line id (`psbt`, `psbt-exact`, `gm`, `gc`, `rnd`, `w`, `nw`, `psbt-opt`).
    pub fn id(self) -> &'static str {
        match self {
            Strategy::Psbt => "psbt",
            Strategy::PsbtExact => "psbt-exact",
            Strategy::Gm => "gm",
            Strategy::Gc => "gc",
            Strategy::Rnd => "rnd",
            Strategy::W => "w",
            Strategy::Nw => "nw",
            Strategy::PsbtOpt => "psbt-opt",
        }
    }

    /// The strategy of an id.
    pub fn from_id(id: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.id() == id)
    }

    /// The paper's name.
    pub fn name(self) -> &'static str {
        match self {
            Strategy::Psbt => "Person Search Behavior Tree",
            Strategy::PsbtExact => "PSBT chosen with the exact schedule engine",
            Strategy::Gm => "greedy planning to the global maximum",
            Strategy::Gc => "greedy planning to a close maximum",
            Strategy::Rnd => "uniform random sampling of goals",
            Strategy::W => "wait at the help location",
            Strategy::Nw => "never wait",
            Strategy::PsbtOpt => "PSBT optimised for the objective (places, order, waits)",
        }
    }

    /// Which analysis predicts this strategy's success (the paper analyses every strategy with
    /// its DTMC method; `psbt-exact` uses the exact engine).
    pub fn engine(self) -> Engine {
        if matches!(self, Strategy::PsbtExact | Strategy::PsbtOpt) {
            Engine::Schedule
        } else {
            Engine::Dtmc
        }
    }
}

impl std::fmt::Display for Strategy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.id())
    }
}

/// Analysis engines the planner uses to rank trees.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Engine {
    /// The paper's flattened CTMC (mode F).
    Dtmc,
    /// The exact time-grid engine fed with the actions' true laws.
    Schedule,
}

impl Engine {
    /// The command-line id.
    pub fn id(self) -> &'static str {
        match self {
            Engine::Dtmc => "dtmc",
            Engine::Schedule => "schedule",
        }
    }
}

impl From<Engine> for person_search_sbt::Engine {
    fn from(e: Engine) -> Self {
        match e {
            Engine::Dtmc => person_search_sbt::Engine::Dtmc,
            Engine::Schedule => person_search_sbt::Engine::Schedule,
        }
    }
}

/// The most places a plan samples (2·3¹⁴ − 1 ≈ 9.6 million candidates).
pub const MAX_PLACES: usize = 14;

/// Which layer of the people model the planner uses (`[planner] rates`, `--rates`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RatesChoice {
    /// The found-person layer when the model has one, else the occurrence layer (default).
    #[default]
    Auto,
    /// The found-person layer (`docs/found-model.md`); an error when the model has none.
    Found,
    /// The paper's occurrence layer: λ summed over the disc, T′ = −ln(1 − p′)/μ_w.
    Occurrence,
}

impl RatesChoice {
    /// The configuration / command-line id.
    pub fn id(self) -> &'static str {
        match self {
            RatesChoice::Auto => "auto",
            RatesChoice::Found => "found",
            RatesChoice::Occurrence => "occurrence",
        }
    }

    /// The variant of an id.
    pub fn from_id(id: &str) -> Option<Self> {
        [
            RatesChoice::Auto,
            RatesChoice::Found,
            RatesChoice::Occurrence,
        ]
        .into_iter()
        .find(|c| c.id() == id)
    }
}

/// One time bin of the model as the planner uses it: the occurrence rates, or the found-person
/// layer.
#[derive(Debug, Clone, PartialEq)]
pub enum PlanRates {
    /// The paper's occurrence rates.
    Occurrence(RateField),
    /// The found-person layer.
    Found(FoundField),
}

impl PlanRates {
    /// Bin `bin` of `model` under `choice`.
    ///
    /// # Errors
    /// [`PlannerError::NoFoundLayer`] for [`RatesChoice::Found`] and a model without the layer.
    ///
    /// # Panics
    /// If `bin` is out of range.
    pub fn of(model: &PeopleModel, bin: usize, choice: RatesChoice) -> Result<Self, PlannerError> {
        match choice {
            RatesChoice::Occurrence => Ok(PlanRates::Occurrence(model.rate_field(bin))),
            RatesChoice::Found => model
                .found_field(bin)
                .map(PlanRates::Found)
                .ok_or(PlannerError::NoFoundLayer),
            RatesChoice::Auto => Ok(model.found_field(bin).map_or_else(
                || PlanRates::Occurrence(model.rate_field(bin)),
                PlanRates::Found,
            )),
        }
    }

    /// The rate field places are chosen by: the occurrence rates, or the found layer's scores.
    pub fn field(&self) -> &RateField {
        match self {
            PlanRates::Occurrence(r) => r,
            PlanRates::Found(f) => f.scores(),
        }
    }

    /// The found-person layer, when planning on it.
    pub fn found(&self) -> Option<&FoundField> {
        match self {
            PlanRates::Occurrence(_) => None,
            PlanRates::Found(f) => Some(f),
        }
    }

    /// `found` or `occurrence`.
    pub fn layer(&self) -> &'static str {
        match self {
            PlanRates::Occurrence(_) => "occurrence",
            PlanRates::Found(_) => "found",
        }
    }

    /// The planning context of a help location on these rates.
    ///
    /// # Errors
    /// As [`HelpContext::new`] and [`HelpContext::with_found`].
    pub fn context<'a>(
        &'a self,
        space: &'a PlanningSpace,
        help: Point,
        params: &'a PlannerParams,
    ) -> Result<HelpContext<'a>, PlannerError> {
        match self {
            PlanRates::Occurrence(r) => HelpContext::new(space, r, help, params),
            PlanRates::Found(f) => HelpContext::with_found(space, f, help, params),
        }
    }
}

/// Parameters of planning (paper §V defaults), plain data.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlannerParams {
    /// Which layer of the model to plan on (default: auto, the found-person layer when the
    /// model has one).
    pub rates: RatesChoice,
    /// Action parameters (r, p′, Δt, l_fail, v̄, t_max).
    pub actions: ActionParams,
    /// Number of places n to sample (default: 6).
    pub places: usize,
    /// n_λ of the `gc` baseline (default: 50).
    pub n_lambda: usize,
    /// Largest path distance from the help location of a place, in metres (default: 40).
    pub max_distance: f64,
    /// How far the help location may be moved to reach free space, in metres (default: 1).
    pub max_snap: f64,
    /// Place-order solver (default: auto).
    pub tsp: TspMethod,
    /// What `psbt-opt` optimises (default: `time`, subject to PSBT's p_s,T(t_max) and its
    /// probability of coming back with a helper at all).
    pub objective: opt::Objective,
    /// The deadline D of the `deadline` objective, in seconds (default: t_max).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub deadline: Option<f64>,
    /// `psbt-opt`'s budget: the most trees it scores (deterministic; default 3000).
    pub opt_budget: usize,
    /// `psbt-opt`'s extra candidate places beyond PSBT's n (default 8).
    pub opt_places: usize,
    /// Genetic-algorithm parameters for `tsp = ga`.
    #[serde(skip)]
    pub ga: GaParams,
}

impl Default for PlannerParams {
    fn default() -> Self {
        Self {
            rates: RatesChoice::Auto,
            actions: ActionParams::default(),
            places: 6,
            n_lambda: 50,
            max_distance: 40.0,
            max_snap: 1.0,
            tsp: TspMethod::Auto,
            objective: opt::Objective::default(),
            deadline: None,
            opt_budget: opt::DEFAULT_BUDGET,
            opt_places: 8,
            ga: GaParams::default(),
        }
    }
}

impl PlannerParams {
    /// Checks every field.
    ///
    /// # Errors
    /// A message naming the first invalid field and what was expected.
    pub fn validate(&self) -> Result<(), String> {
        self.actions.validate()?;
        if self.places > 12 && self.tsp == TspMethod::Exact {
            return Err(format!(
                "places = {} with tsp = exact (the exact solver takes at most {})",
                self.places,
                tsp::MAX_EXACT
            ));
        }
        if self.places > MAX_PLACES {
            return Err(format!(
                "places = {} (expected at most {MAX_PLACES}: the candidates grow as 2·3ⁿ, and \
                 n = 13 already takes seconds)",
                self.places
            ));
        }
        if self.n_lambda == 0 {
            return Err("n_lambda = 0 (expected at least 1)".into());
        }
        if let Some(d) = self.deadline {
            let t_max = self.actions.t_max;
            let dt = self.actions.dt;
            // The objective is read on the grid step round(D/Δt): a deadline below Δt/2 would be
            // step 0, where nothing can have succeeded.
            if !(d.is_finite() && d >= dt && d <= t_max) {
                return Err(format!(
                    "deadline = {d} (expected seconds in [dt = {dt}, t_max = {t_max}])"
                ));
            }
        }
        if !(1..=opt::MAX_BUDGET).contains(&self.opt_budget) {
            return Err(format!(
                "opt_budget = {} (expected 1 to {} trees)",
                self.opt_budget,
                opt::MAX_BUDGET
            ));
        }
        if self.opt_places > opt::MAX_EXTRA_PLACES {
            return Err(format!(
                "opt_places = {} (expected at most {})",
                self.opt_places,
                opt::MAX_EXTRA_PLACES
            ));
        }
        for (name, v) in [
            ("max_distance", self.max_distance),
            ("max_snap", self.max_snap),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} = {v} (expected a number of metres >= 0)"));
            }
        }
        Ok(())
    }
}

/// Errors of planning.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum PlannerError {
    /// A parameter is invalid.
    #[error("invalid planner parameter: {0}")]
    Params(String),
    /// The help location cannot be used (the message starts with "help location").
    #[error("{0}")]
    Help(PlanError),
    /// The rate field does not cover the map.
    #[error(
        "the model's grid does not cover the map: model spans {model_min}–{model_max}, map \
         spans {map_min}–{map_max}"
    )]
    Coverage {
        /// Lower-left of the model.
        model_min: Point,
        /// Upper-right of the model.
        model_max: Point,
        /// Lower-left of the map.
        map_min: Point,
        /// Upper-right of the map.
        map_max: Point,
    },
    /// A path between two places could not be planned (should not happen: places are reachable
    /// by construction).
    #[error("no path between places {from} and {to}")]
    NoPath {
        /// From place.
        from: usize,
        /// To place.
        to: usize,
    },
    /// The TSP solver failed.
    #[error("place order: {0}")]
    Tsp(tsp::TspError),
    /// Planning on the found-person layer was asked for, but the model has none.
    #[error(
        "the model has no found-person layer (learn the model again with `learn`, or plan with \
         --rates occurrence)"
    )]
    NoFoundLayer,
}
