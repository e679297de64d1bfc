//! Everything `person-search world demo` produces, in memory.

use super::patrol::{DayLog, Patrol, PatrolParams, PerceptionParams};
use super::people::{PathCache, TruthSampler};
use super::rates::RateParams;
use super::truth::Truth;
use super::{World, WorldError};
use person_search_core::model::{
    FoundParams, FoundStats, LearnError, LearnParams, LearnStats, ModelError, ModelParams,
    PeopleModel, Pose, TrackPoint, free_cells, learn_found_from_robot, learn_from_robot,
};
use person_search_core::sight::{Sight, Sightlines};

/// Largest number of patrol days (a year).
pub const MAX_DAYS: usize = 366;

/// What to generate.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoParams {
    /// World seed (default 1).
    pub seed: u64,
    /// Patrol days, 1 to 366 (default 2, as in the paper).
    pub days: usize,
    /// The robot.
    pub patrol: PatrolParams,
    /// Its perception.
    pub perception: PerceptionParams,
    /// How to estimate the truth's expected rates (`None`: not at all).
    pub rates: Option<RateParams>,
}

impl Default for DemoParams {
    fn default() -> Self {
        Self {
            seed: 1,
            days: 2,
            patrol: PatrolParams::default(),
            perception: PerceptionParams::default(),
            rates: Some(RateParams::default()),
        }
    }
}

/// A step of [`generate_demo`], reported before it starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DemoStage {
    /// Building the map, the truth and the robot's paths.
    World,
    /// Patrolling day `day` (0-based) of `days`.
    Day {
        /// The day.
        day: usize,
        /// All days.
        days: usize,
    },
    /// Estimating the truth's expected rates over `days` simulated days.
    Rates {
        /// Simulated days.
        days: usize,
    },
}

/// The demo world with its patrol logs.
#[derive(Debug, Clone)]
pub struct Demo {
    /// The world.
    pub world: World,
    /// The truth process, with `expected` rates when they were estimated.
    pub truth: Truth,
    /// One log per patrol day.
    pub days: Vec<DayLog>,
}

impl Demo {
    /// All robot poses, sorted by time.
    pub fn poses(&self) -> impl Iterator<Item = &Pose> {
        self.days.iter().flat_map(|d| &d.poses)
    }

    /// All track rows, sorted by time, then track id.
    pub fn tracks(&self) -> impl Iterator<Item = &TrackPoint> {
        self.days.iter().flat_map(|d| &d.tracks)
    }

    /// A people model over the world's map learned from the patrol logs, as `person-search
    /// learn` would from `poses.csv` and `tracks.csv`.
    ///
    /// # Errors
    /// [`DemoLearnError`] for invalid parameters.
    pub fn learn_model(
        &self,
        model: &ModelParams,
        learn: &LearnParams,
    ) -> Result<(PeopleModel, LearnStats), DemoLearnError> {
        let grid = self.world.grid();
        let mut m = PeopleModel::over_map(grid, model)?;
        let free = free_cells(grid, m.geometry());
        let poses: Vec<Pose> = self.poses().copied().collect();
        let tracks: Vec<TrackPoint> = self.tracks().copied().collect();
        let stats = learn_from_robot(&mut m, &free, &poses, &tracks, learn, &mut |_, _| {})?;
        Ok((m, stats))
    }

    /// [`Self::learn_model`] with the found-person layer learned from the same logs (walls
    /// block the view, as for the patrol's perception and the simulator).
    ///
    /// # Errors
    /// Invalid model, learning or found-layer parameters.
    pub fn learn_model_with_found(
        &self,
        model: &ModelParams,
        learn: &LearnParams,
        found: &FoundParams,
    ) -> Result<(PeopleModel, LearnStats, FoundStats), DemoLearnError> {
        let (mut m, stats) = self.learn_model(model, learn)?;
        let grid = self.world.grid();
        let free = free_cells(grid, m.geometry());
        let poses: Vec<Pose> = self.poses().copied().collect();
        let tracks: Vec<TrackPoint> = self.tracks().copied().collect();
        let sight = Sightlines::new(grid, Sight::Walls);
        let f = learn_found_from_robot(&mut m, &sight, &free, &poses, &tracks, learn, found)?;
        Ok((m, stats, f))
    }
}

/// Why a model could not be learned from the demo logs.
#[derive(Debug, thiserror::Error)]
pub enum DemoLearnError {
    /// Invalid model parameters.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// Invalid learning parameters.
    #[error(transparent)]
    Learn(#[from] LearnError),
}

/// Generates the demo world, patrols it for `params.days` days and (optionally) estimates the
/// truth's expected rates, calling `progress` before each step.
///
/// Deterministic for `params`: every day and every step has its own random stream derived from
/// the seed.
///
/// # Errors
/// [`WorldError::BadParams`] for 0 or more than [`MAX_DAYS`] days or invalid robot parameters;
/// the other variants only if the generated world were inconsistent (a bug).
pub fn generate_demo(
    params: &DemoParams,
    mut progress: impl FnMut(DemoStage),
) -> Result<Demo, WorldError> {
    if params.days == 0 || params.days > MAX_DAYS {
        return Err(WorldError::BadParams(format!(
            "{} patrol days is invalid (expected 1 to {MAX_DAYS})",
            params.days
        )));
    }
    if let Some(r) = &params.rates
        && (r.days == 0
            || !(r.cell_size > 0.0 && r.bin_length > 0.0 && r.step > 0.0 && r.split_duration > 0.0))
    {
        return Err(WorldError::BadParams(
            "rate estimate: days, cell size, bin length, step and split duration must be \
             positive"
                .into(),
        ));
    }
    progress(DemoStage::World);
    let world = World::generate(params.seed);
    let sampler = TruthSampler::new(world.truth(), world.grid())?;
    let robot = Patrol::new(&world, params.patrol.clone(), params.perception.clone())?;
    let mut cache = PathCache::default();
    let mut days = Vec::with_capacity(params.days);
    let mut next_id = 1;
    for day in 0..params.days {
        progress(DemoStage::Day {
            day,
            days: params.days,
        });
        let log = robot.run_day(&sampler, day, params.seed, next_id, &mut cache);
        next_id = log.next_track_id;
        days.push(log);
    }
    let mut truth = world.truth().clone();
    if let Some(r) = &params.rates {
        progress(DemoStage::Rates { days: r.days });
        truth.expected = Some(sampler.expected_rates(r, params.seed));
    }
    Ok(Demo { world, truth, days })
}
