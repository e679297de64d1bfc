//! One entry point over the four engines.

use serde::Serialize;

use crate::chain::Mode;
use crate::compose::{flat_true_tuple, flat_tuple};
use crate::curves::{Curves, TimeGrid};
use crate::dtmc::dtmc;
use crate::error::Result;
use crate::law::LeafLaw;
use crate::montecarlo::{MonteCarlo, MonteCarloOptions, monte_carlo};
use crate::schedule::schedule;
use crate::tree::Flat;
use crate::tuple::Tuple;

/// An analysis engine (docs/sbt-math.md §5–§8).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Engine {
    /// `dtmc`: the papers' flattened chain, mode F.
    Dtmc,
    /// `dtmc-exact`: the split-phase chain, mode X (exact for exponential leaves).
    DtmcExact,
    /// `schedule`: Engine B on the leaves' true laws.
    Schedule,
    /// `montecarlo`: sampled executions of the leaves' true laws.
    MonteCarlo(MonteCarloOptions),
}

impl Engine {
    /// The engine's command-line name.
    pub fn name(&self) -> &'static str {
        match self {
            Engine::Dtmc => "dtmc",
            Engine::DtmcExact => "dtmc-exact",
            Engine::Schedule => "schedule",
            Engine::MonteCarlo(_) => "montecarlo",
        }
    }
}

/// What an engine says about a tree.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Analysis {
    /// The engine that produced it.
    pub engine: Engine,
    /// p_s,T(t_k) and p_f,T(t_k).
    pub curves: Curves,
    /// The root's outcome probabilities and mean times under the engine's model: the SBT
    /// tuples' composition for `dtmc` and `dtmc-exact` (the papers' μ_T = 1/MTTS), the leaves'
    /// true conditional means for `schedule`, the sample estimates for `montecarlo`.
    pub tuple: Tuple,
    /// The Monte Carlo details (standard errors), for `montecarlo`.
    pub monte_carlo: Option<MonteCarlo>,
}

impl Analysis {
    /// The mean time to success (seconds), `None` when the tree cannot succeed.
    pub fn mean_time_to_success(&self) -> Option<f64> {
        self.tuple.mtts()
    }
}

/// Runs `engine` on `flat` over `grid`.
///
/// # Errors
/// The engine's errors: numerical post-checks, leaf kernels that do not fit the grid, zero
/// Monte Carlo runs.
pub fn analyze<L: LeafLaw>(flat: &Flat<L>, grid: &TimeGrid, engine: Engine) -> Result<Analysis> {
    let (curves, tuple, mc) = match engine {
        Engine::Dtmc => (dtmc(flat, grid, Mode::Flattened)?, flat_tuple(flat), None),
        Engine::DtmcExact => (dtmc(flat, grid, Mode::SplitPhase)?, flat_tuple(flat), None),
        Engine::Schedule => (schedule(flat, grid)?, flat_true_tuple(flat), None),
        Engine::MonteCarlo(options) => {
            let mc = monte_carlo(flat, grid, options)?;
            let t = Tuple::from_parts(mc.p_success, 1.0 - mc.p_success, mc.mtts, mc.mttf);
            (mc.curves.clone(), t, Some(mc))
        }
    };
    Ok(Analysis {
        engine,
        curves,
        tuple,
        monte_carlo: mc,
    })
}
