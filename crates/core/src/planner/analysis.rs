//! Analysis of one plan's tree with the SBT engines (`person_search_sbt`): the routed chain
//! `c_1, R_1, c_2, R_2, …` of docs/sbt-math.md §10, every action a [`GridLaw`] (its true law on the grid)
//! carrying the paper's SBT tuple for the DTMC engines; an instantaneous return (found at the
//! help location) is a condition that always succeeds.

use person_search_sbt::{
    Analysis, Condition, Engine, Flat, GridLaw, Law, SbtError, TimeGrid, Tuple as SbtTuple, analyze,
};

use crate::actions::{ActionParams, StepLaw, Tuple};

use super::Plan;
use super::candidates::ChildSpec;

/// The SBT tuple of an action tuple.
///
/// # Errors
/// [`SbtError`] when the tuple is invalid (cannot happen for the planner's actions).
pub fn sbt_tuple(t: &Tuple) -> Result<SbtTuple, SbtError> {
    SbtTuple::new(t.p_success, t.p_failure, t.mu, t.nu)
}

/// The leaf law of an action: its step law with the paper's tuple, or a condition for an
/// instantaneous action.
///
/// # Errors
/// [`SbtError`] for an invalid law.
pub fn leaf_law(tuple: &Tuple, law: &StepLaw, dt: f64) -> Result<Law, SbtError> {
    if tuple.mu.is_none() && tuple.nu.is_none() && tuple.p_success == 1.0 {
        return Ok(Law::Condition(Condition::new(1.0)?));
    }
    Ok(Law::Grid(
        GridLaw::from_pmfs(dt, law.success.clone(), law.failure.clone())?
            .with_tuple(sbt_tuple(tuple)?),
    ))
}

/// The routed flat chain of a list of children.
///
/// # Errors
/// [`SbtError`] for an empty list or an invalid law.
pub fn routed_flat(children: &[ChildSpec], params: &ActionParams) -> Result<Flat<Law>, SbtError> {
    let pairs = children
        .iter()
        .map(|c| {
            Ok((
                leaf_law(&c.tuple, &c.law, params.dt)?,
                leaf_law(&c.ret_tuple, &c.ret_law, params.dt)?,
            ))
        })
        .collect::<Result<Vec<_>, SbtError>>()?;
    Flat::fallback_with_returns(pairs)
}

/// What an engine says of a tree: the curves on t_k = kΔt up to t_max and the mean time to
/// success.
pub type Prediction = Analysis;

impl Plan {
    /// The routed flat chain of the plan's tree.
    ///
    /// # Errors
    /// [`SbtError`] (cannot happen for a planned tree).
    pub fn flat(&self) -> Result<Flat<Law>, SbtError> {
        routed_flat(&self.child_specs(), self.actions.params())
    }

    /// Analyses the plan's tree with `engine` over [0, t_max].
    ///
    /// # Errors
    /// [`SbtError`] from the engine's post-checks.
    pub fn analyse(&self, engine: Engine) -> Result<Prediction, SbtError> {
        let p = self.actions.params();
        let grid = TimeGrid::new(p.t_max, p.dt)?;
        analyze(&self.flat()?, &grid, engine)
    }

    /// The strategy's own prediction (its engine) and the exact one (`schedule`); one analysis
    /// when the strategy's engine is the exact one.
    ///
    /// # Errors
    /// [`SbtError`] from the engines' post-checks.
    pub fn predictions(&self) -> Result<(Prediction, Prediction), SbtError> {
        let p = self.actions.params();
        let grid = TimeGrid::new(p.t_max, p.dt)?;
        let flat = self.flat()?;
        let exact = analyze(&flat, &grid, Engine::Schedule)?;
        let own = match self.strategy.engine().into() {
            Engine::Schedule => exact.clone(),
            engine => analyze(&flat, &grid, engine)?,
        };
        Ok((own, exact))
    }
}
