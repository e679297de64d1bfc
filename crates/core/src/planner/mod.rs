//! The planner (paper §IV, docs/design.md §6–§8): from a help location, a people model and a map to
//! the behavior tree the robot should run.
//!
//! ```text
//! HelpContext::new   snap P0, one Dijkstra field from P0, the admissible cells
//!   └─ strategy       places (sampled / greedy / random), their order (open TSP)
//!        └─ ActionSet  A* paths between places, wait / search actions, return distances
//!             └─ tree  PSBT: the best of the 2·3ⁿ − 1 candidates (candidates.rs);
//!                      baselines: one fixed tree of the same form
//! ```
//!
//! Every tree has the form `Sequence(Fallback(c_1, …, c_m), Return)`: a [`SearchTree`] lists
//! the Fallback children as [`Step`]s; the return is implied, and for analysis the success of
//! child k is followed by a return over child k's own return distance (docs/sbt-math.md §10).

pub mod analysis;
pub mod candidates;
pub mod opt;
mod params;
pub mod places;

use std::borrow::Cow;
use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::actions::{ActionParams, ReturnAction, SearchAction, StepLaw, Tuple, WaitAction};
use crate::grid::Point;
use crate::model::{FoundField, RateField};
use crate::planning::{AStar, DistanceField, PlannedPath, PlanningSpace, Snapped};
use crate::tsp::{self, OpenTsp};

pub use params::{
    Engine, PlanRates, PlannerError, PlannerParams, RatesChoice, Strategy, TspMethod,
};

use candidates::{ChildSpec, Score};
use places::{AdmissibleCell, admissible_cells, sample_places, sample_uniform};

/// A place of a plan: index 0 is the help location.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Place {
    /// Name used in the exported tree: `P0`, `P1`, …
    pub id: String,
    /// Position in the map frame.
    pub point: Point,
    /// Admissible rate λ of the place's model cell (events per second; P0: its own cell's).
    pub rate: f64,
    /// Path distance from the help location, in metres.
    pub distance: f64,
}

/// A Fallback child of a person-search tree.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Step {
    /// Wait at a place (index into the plan's places).
    Wait {
        /// Place index.
        place: usize,
    },
    /// Search along the path between two places.
    Search {
        /// From place index.
        from: usize,
        /// To place index.
        to: usize,
    },
}

/// A person-search tree: `Sequence(Fallback(steps…), Return)`.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct SearchTree {
    /// The Fallback children in order.
    pub steps: Vec<Step>,
}

impl SearchTree {
    /// The wait-at-the-help-location tree `[W_0]`.
    pub fn wait_only() -> Self {
        Self {
            steps: vec![Step::Wait { place: 0 }],
        }
    }

    /// Number of action leaves, the return included.
    pub fn leaves(&self) -> usize {
        self.steps.len() + 1
    }
}

/// Everything the strategies share for one help location: the snapped help location, the
/// Dijkstra field from it, the admissible cells of the rate field.
#[derive(Debug, Clone)]
pub struct HelpContext<'a> {
    space: &'a PlanningSpace,
    rates: &'a RateField,
    found: Option<&'a FoundField>,
    params: &'a PlannerParams,
    help: Snapped,
    requested: Point,
    field: DistanceField,
    cells: Vec<AdmissibleCell>,
    warnings: Vec<String>,
    setup_ms: f64,
}

impl<'a> HelpContext<'a> {
    /// Prepares planning from `help` (moved at most `max_snap` into free space, with a
    /// warning).
    ///
    /// # Errors
    /// Invalid parameters, a help location outside the map or in a wall, or a model grid that
    /// does not cover the map.
    pub fn new(
        space: &'a PlanningSpace,
        rates: &'a RateField,
        help: Point,
        params: &'a PlannerParams,
    ) -> Result<Self, PlannerError> {
        Self::build(space, rates, None, help, params)
    }

    /// Prepares planning on the found-person layer: places are ranked by the layer's scores,
    /// waits and searches use its laws (`docs/found-model.md`).
    ///
    /// # Errors
    /// As [`Self::new`], and a detection radius that differs from the one the layer was learned
    /// with.
    pub fn with_found(
        space: &'a PlanningSpace,
        found: &'a FoundField,
        help: Point,
        params: &'a PlannerParams,
    ) -> Result<Self, PlannerError> {
        let (r_model, r_plan) = (
            found.params().detection_radius,
            params.actions.detection_radius,
        );
        if (r_model - r_plan).abs() > 1e-9 {
            return Err(PlannerError::Params(format!(
                "detection_radius = {r_plan} m, but the model's found-person layer was learned for \
                 r = {r_model} m (learn again with that r, or plan with --rates occurrence)"
            )));
        }
        Self::build(space, found.scores(), Some(found), help, params)
    }

    fn build(
        space: &'a PlanningSpace,
        rates: &'a RateField,
        found: Option<&'a FoundField>,
        help: Point,
        params: &'a PlannerParams,
    ) -> Result<Self, PlannerError> {
        let t0 = Instant::now();
        params.validate().map_err(PlannerError::Params)?;
        check_coverage(space, rates)?;
        let snapped = space
            .snap("help location", help, params.max_snap, None)
            .map_err(PlannerError::Help)?;
        let mut warnings = Vec::new();
        if snapped.moved > 0.0 {
            warnings.push(format!(
                "the help location {help} is not in free space for the robot; moved {:.2} m to {}",
                snapped.moved, snapped.point
            ));
        }
        let field = DistanceField::compute_within(space, snapped.cell, params.max_distance);
        let cells = admissible_cells(rates, space, &field, params.max_distance);
        if cells.is_empty() {
            warnings.push(format!(
                "no admissible cell (observed, rate > 0, reachable within {} m) for time bin {}: \
                 the only plan is to wait at the help location",
                params.max_distance,
                rates.bin()
            ));
        }
        Ok(Self {
            space,
            rates,
            found,
            params,
            help: snapped,
            requested: help,
            field,
            cells,
            warnings,
            setup_ms: t0.elapsed().as_secs_f64() * 1e3,
        })
    }

    /// The help location as used (snapped to free space).
    pub fn help(&self) -> Point {
        self.help.point
    }

    /// The help location as requested.
    pub fn requested_help(&self) -> Point {
        self.requested
    }

    /// The Dijkstra field from the help location.
    pub fn field(&self) -> &DistanceField {
        &self.field
    }

    /// The admissible cells.
    pub fn cells(&self) -> &[AdmissibleCell] {
        &self.cells
    }

    /// The planner parameters.
    pub fn params(&self) -> &PlannerParams {
        self.params
    }

    /// The rate field: the occurrence rates, or the found-person layer's scores.
    pub fn rates(&self) -> &RateField {
        self.rates
    }

    /// The found-person layer the actions use, when planning on it.
    pub fn found(&self) -> Option<&FoundField> {
        self.found
    }

    /// The planning space.
    pub fn space(&self) -> &PlanningSpace {
        self.space
    }

    /// Path distance from a point to the help location (metres); points off the reachable
    /// space use their nearest reachable cell within 1 m, else the straight-line distance.
    pub fn distance_to_help(&self, p: Point) -> f64 {
        if let Some(d) = self.field.distance_at(p) {
            return d;
        }
        let region = self.space.component(self.help.cell);
        self.space
            .snap("point", p, 1.0, Some(region))
            .ok()
            .and_then(|s| self.field.distance_m(s.cell).map(|d| d + s.moved))
            .unwrap_or_else(|| p.distance(self.help.point))
    }

    fn place_from_cell(id: usize, c: &AdmissibleCell) -> Place {
        Place {
            id: format!("P{id}"),
            point: c.point,
            rate: c.rate,
            distance: c.distance,
        }
    }

    fn help_place(&self) -> Place {
        Place {
            id: "P0".into(),
            point: self.help.point,
            rate: self.rates.rate_at(self.help.point),
            distance: 0.0,
        }
    }

    /// Plans with one strategy; the random choices (place sampling, `rnd`'s waits, the GA)
    /// come from `seed`. `psbt`, `psbt-exact` and `nw` with the same seed use the same places
    /// and order.
    ///
    /// # Errors
    /// [`PlannerError`] if a path or the tour cannot be computed.
    pub fn plan(&self, strategy: Strategy, seed: u64) -> Result<Plan, PlannerError> {
        if strategy == Strategy::PsbtOpt {
            let baselines = self.plan_all(&Strategy::BASELINES, seed)?;
            return opt::plan(self, seed, &baselines);
        }
        let prepared = self.prepare(strategy, seed)?;
        Ok(self.finish(strategy, prepared))
    }

    /// Plans with several strategies and one seed, computing the places, paths and tour that
    /// `psbt`, `psbt-exact` and `nw` share only once. The plans equal those of [`Self::plan`]
    /// (their timings count the shared work in each plan).
    ///
    /// # Errors
    /// As [`Self::plan`].
    pub fn plan_all(&self, strategies: &[Strategy], seed: u64) -> Result<Vec<Plan>, PlannerError> {
        let mut shared: Option<Prepared> = None;
        let mut out = Vec::with_capacity(strategies.len());
        for &s in strategies {
            if s == Strategy::PsbtOpt {
                // psbt-opt starts from every baseline's tree: reuse those planned already.
                let mut baselines = Vec::with_capacity(Strategy::BASELINES.len());
                for b in Strategy::BASELINES {
                    match out.iter().find(|p: &&Plan| p.strategy == b) {
                        Some(p) => baselines.push(p.clone()),
                        None => baselines.push(self.plan(b, seed)?),
                    }
                }
                out.push(opt::plan(self, seed, &baselines)?);
                continue;
            }
            let prepared = if matches!(s, Strategy::Psbt | Strategy::PsbtExact | Strategy::Nw) {
                if shared.is_none() {
                    shared = Some(self.prepare(s, seed)?);
                }
                shared.clone().expect("prepared above")
            } else {
                self.prepare(s, seed)?
            };
            out.push(self.finish(s, prepared));
        }
        Ok(out)
    }

    /// Places, paths and order of a strategy.
    fn prepare(&self, strategy: Strategy, seed: u64) -> Result<Prepared, PlannerError> {
        let t0 = Instant::now();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let p = self.params;
        let mut timings = Timings {
            setup: self.setup_ms,
            ..Timings::default()
        };
        // Places (index 0 = help location) and which of them the tree visits, in order.
        let (places, order) = match strategy {
            Strategy::W => (vec![self.help_place()], Vec::new()),
            Strategy::Gm | Strategy::Gc => {
                let pick = if strategy == Strategy::Gm {
                    self.cells
                        .iter()
                        .max_by(|a, b| a.rate.total_cmp(&b.rate).then(b.cell.cmp(&a.cell)))
                } else {
                    let mut top: Vec<&AdmissibleCell> = self.cells.iter().collect();
                    top.sort_by(|a, b| b.rate.total_cmp(&a.rate).then(a.cell.cmp(&b.cell)));
                    top.truncate(p.n_lambda);
                    top.into_iter()
                        .min_by(|a, b| a.distance.total_cmp(&b.distance).then(a.cell.cmp(&b.cell)))
                };
                let mut places = vec![self.help_place()];
                // A maximum within r of the help location is watched by waiting there.
                if let Some(c) = pick.filter(|c| c.distance >= p.actions.detection_radius) {
                    places.push(Self::place_from_cell(1, c));
                }
                let order = (1..places.len()).collect();
                (places, order)
            }
            Strategy::Psbt
            | Strategy::PsbtExact
            | Strategy::Nw
            | Strategy::Rnd
            | Strategy::PsbtOpt => {
                // Cells within r of the help location are what W_0 already watches; a place
                // there would only duplicate it (and give a search of length ~0).
                let pool: Vec<AdmissibleCell> = self
                    .cells
                    .iter()
                    .filter(|c| c.distance >= p.actions.detection_radius)
                    .copied()
                    .collect();
                let r = p.actions.detection_radius;
                let picks = if strategy == Strategy::Rnd {
                    sample_uniform(&pool, p.places, r, &mut rng)
                } else {
                    sample_places(&pool, p.places, r, &mut rng)
                };
                let mut places = vec![self.help_place()];
                for (k, &i) in picks.iter().enumerate() {
                    places.push(Self::place_from_cell(k + 1, &pool[i]));
                }
                (places, Vec::new())
            }
        };
        // Paths between all places (A* between sampled places; from P0 by the field).
        let t_paths = Instant::now();
        let actions = ActionSet::new(self, places)?;
        timings.paths = t_paths.elapsed().as_secs_f64() * 1e3;
        let t_tsp = Instant::now();
        let order = if matches!(
            strategy,
            Strategy::Psbt | Strategy::PsbtExact | Strategy::Nw | Strategy::Rnd
        ) {
            actions.tour(p, &mut rng)?
        } else {
            order
        };
        timings.tsp = t_tsp.elapsed().as_secs_f64() * 1e3;
        timings.total = t0.elapsed().as_secs_f64() * 1e3;
        Ok(Prepared {
            actions,
            order,
            rng,
            timings,
        })
    }

    /// The tree of a strategy over prepared places.
    fn finish(&self, strategy: Strategy, prepared: Prepared) -> Plan {
        let t0 = Instant::now();
        let Prepared {
            actions,
            order,
            mut rng,
            mut timings,
        } = prepared;
        let p = self.params;
        let mut warnings = self.warnings.clone();
        let t_an = Instant::now();
        let (tree, candidates) = match strategy {
            Strategy::W => (SearchTree::wait_only(), 1),
            Strategy::Gm | Strategy::Gc => {
                if order.is_empty() {
                    (SearchTree::wait_only(), 1)
                } else {
                    let steps = vec![Step::Search { from: 0, to: 1 }, Step::Wait { place: 1 }];
                    (SearchTree { steps }, 1)
                }
            }
            Strategy::Nw => (tour_tree(&order, |_| false), 1),
            Strategy::Rnd => (
                tour_tree(&order, |_| rand::RngExt::random::<bool>(&mut rng)),
                1,
            ),
            Strategy::Psbt | Strategy::PsbtExact => {
                let best = actions.best_candidate(&order, strategy.engine(), p);
                (best.tree, best.candidates)
            }
            Strategy::PsbtOpt => unreachable!("psbt-opt is planned by opt::plan"),
        };
        timings.analysis = t_an.elapsed().as_secs_f64() * 1e3;
        validity_warnings(&actions, &tree, &mut warnings);
        timings.total += timings.setup + t0.elapsed().as_secs_f64() * 1e3;
        Plan {
            strategy,
            help: self.help.point,
            requested_help: self.requested,
            bin: self.rates.bin(),
            order,
            tree,
            candidates,
            actions,
            warnings,
            timings,
            optimiser: None,
        }
    }
}

/// Warnings for the searches of `tree` that break the paper's validity condition.
fn validity_warnings(actions: &ActionSet, tree: &SearchTree, warnings: &mut Vec<String>) {
    let p = actions.params();
    for (i, s) in tree.steps.iter().enumerate() {
        if let Step::Search { from, to } = *s {
            // As the analysis sees it (a tree's first search has its own law).
            let a = actions.analysed_search(i == 0, from, to);
            if !a.is_valid(p) {
                warnings.push(format!(
                    "search {}→{}: p_s,sp(1/ν_sp) = {:.4} exceeds the paper's validity bound \
                     exp(−l/(l_fail + l)) = {:.4} (l = {:.1} m)",
                    actions.places[from].id,
                    actions.places[to].id,
                    a.tuple(p).p_success,
                    a.validity_bound(p),
                    a.length
                ));
            }
        }
    }
}

/// The tree that searches to every place of `order` in turn and waits at the places where
/// `wait(place)` says so; W alone when `order` is empty.
fn tour_tree(order: &[usize], mut wait: impl FnMut(usize) -> bool) -> SearchTree {
    let mut steps = Vec::new();
    let mut last = 0;
    for &i in order {
        steps.push(Step::Search { from: last, to: i });
        if wait(i) {
            steps.push(Step::Wait { place: i });
        }
        last = i;
    }
    if steps.is_empty() {
        SearchTree::wait_only()
    } else {
        SearchTree { steps }
    }
}

/// Places, paths and order of a strategy, before its tree is chosen.
#[derive(Debug, Clone)]
struct Prepared {
    actions: ActionSet,
    order: Vec<usize>,
    rng: ChaCha8Rng,
    timings: Timings,
}

fn check_coverage(space: &PlanningSpace, rates: &RateField) -> Result<(), PlannerError> {
    let (map_min, map_max) = space.geometry().world_bounds();
    let (model_min, model_max) = rates.geometry().world_bounds();
    // The model must cover the map up to one model cell (its grid is aligned with the origin).
    let slack = rates.geometry().resolution();
    let covers = model_min.x <= map_min.x + slack
        && model_min.y <= map_min.y + slack
        && model_max.x >= map_max.x - slack
        && model_max.y >= map_max.y - slack;
    if covers {
        Ok(())
    } else {
        Err(PlannerError::Coverage {
            model_min,
            model_max,
            map_min,
            map_max,
        })
    }
}

thread_local! {
    /// The A* buffers of this thread's pairwise paths.
    static ASTAR: std::cell::RefCell<Option<AStar>> = const { std::cell::RefCell::new(None) };
}

/// The actions over a set of places: paths between every pair, waits at every place, searches
/// along every path (in both directions, computed on demand), and their return distances.
#[derive(Debug, Clone)]
pub struct ActionSet {
    /// The places; index 0 is the help location.
    pub places: Vec<Place>,
    /// Path between places i < j (flat upper triangle, see [`Self::path`]).
    paths: Vec<PlannedPath>,
    /// Wait at each place.
    pub waits: Vec<WaitAction>,
    /// Searches by (from, to), filled for the pairs the trees may use.
    searches: Vec<Option<SearchAction>>,
    params: ActionParams,
    /// Seconds at the start of a run in which nobody can be found: the found layer's τ (a tree's
    /// first search starts with no one in view, [`SearchAction::from_rest`]), 0 on the
    /// occurrence layer (the paper's model).
    quiet_start: f64,
}

impl ActionSet {
    fn new(ctx: &HelpContext<'_>, places: Vec<Place>) -> Result<Self, PlannerError> {
        let n = places.len();
        let pairs: Vec<(usize, usize)> = (0..n)
            .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
            .collect();
        let paths = Self::pair_paths(ctx, &places, &pairs)?;
        Ok(Self::assemble(ctx, places, paths, None))
    }

    /// This set with `extra` places appended (indices from `places.len()` on): the paths
    /// between the existing places are kept, the new pairs are planned as `ActionSet::new` does,
    /// so every action over the existing places is the same.
    ///
    /// # Errors
    /// [`PlannerError::NoPath`] if a new pair has no path.
    pub fn extended(&self, ctx: &HelpContext<'_>, extra: Vec<Place>) -> Result<Self, PlannerError> {
        let old = self.places.len();
        let mut places = self.places.clone();
        places.extend(extra);
        let n = places.len();
        let pairs: Vec<(usize, usize)> = (0..n)
            .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
            .filter(|&(_, j)| j >= old)
            .collect();
        let mut fresh = Self::pair_paths(ctx, &places, &pairs)?.into_iter();
        let mut paths = Vec::with_capacity(n * n.saturating_sub(1) / 2);
        for i in 0..n {
            for j in i + 1..n {
                if j < old {
                    paths.push(self.planned_path(i, j).clone());
                } else {
                    paths.push(fresh.next().expect("one path per new pair"));
                }
            }
        }
        Ok(Self::assemble(ctx, places, paths, Some(self)))
    }

    /// The paths of `pairs` (i < j) between `places`.
    fn pair_paths(
        ctx: &HelpContext<'_>,
        places: &[Place],
        pairs: &[(usize, usize)],
    ) -> Result<Vec<PlannedPath>, PlannerError> {
        let space = ctx.space;
        let g = *space.geometry();
        // The pairs' paths, in parallel over contiguous chunks (one A* buffer each); the
        // result is in pair order whatever the number of threads.
        let one = |astar: &mut AStar, i: usize, j: usize| -> Result<PlannedPath, PlannerError> {
            let path = if i == 0 {
                // From the help location: descend the Dijkstra field (no search needed).
                let to = g
                    .index_of(places[j].point)
                    .ok_or(PlannerError::NoPath { from: i, to: j })?;
                let mut grid = ctx
                    .field
                    .path_to_source(space, to)
                    .ok_or(PlannerError::NoPath { from: i, to: j })?;
                grid.cells.reverse();
                PlannedPath::new(&g, grid, 0.0, 0.0)
            } else {
                let a = g.index_of(places[i].point);
                let b = g.index_of(places[j].point);
                let grid = a
                    .zip(b)
                    .and_then(|(a, b)| astar.search(space, a, b))
                    .ok_or(PlannerError::NoPath { from: i, to: j })?;
                PlannedPath::new(&g, grid, 0.0, 0.0)
            };
            Ok(path)
        };
        // Few pairs (n ≤ 7 places) are faster on this thread than with a pool to wake.
        let chunk = if pairs.len() < 36 {
            pairs.len().max(1)
        } else {
            pairs.len().div_ceil(rayon::current_num_threads()).max(6)
        };
        let paths = {
            use rayon::prelude::*;
            pairs
                .par_chunks(chunk)
                .map(|c| {
                    // One A* buffer per thread, kept between plans (a query resets only the
                    // cells it touched; a buffer of another size is replaced by `search`).
                    ASTAR.with_borrow_mut(|slot| {
                        let astar = slot.get_or_insert_with(|| AStar::new(g.len()));
                        c.iter().map(|&(i, j)| one(astar, i, j)).collect::<Vec<_>>()
                    })
                })
                .collect::<Vec<_>>()
                .into_iter()
                .flatten()
                .collect::<Result<Vec<PlannedPath>, PlannerError>>()?
        };
        Ok(paths)
    }

    /// The set over `places` with their `paths` (in [`Self::pair_index`] order); the waits and
    /// searches among the first places of `reuse` are taken from it.
    fn assemble(
        ctx: &HelpContext<'_>,
        places: Vec<Place>,
        paths: Vec<PlannedPath>,
        reuse: Option<&ActionSet>,
    ) -> Self {
        let n = places.len();
        let old = reuse.map_or(0, |r| r.places.len());
        let params = ctx.params.actions;
        let waits = places
            .iter()
            .enumerate()
            .map(|(k, pl)| match (reuse, ctx.found) {
                (Some(r), _) if k < old => r.waits[k].clone(),
                (_, Some(f)) => WaitAction::found(k, pl.point, f, &params, pl.distance),
                (_, None) => WaitAction::new(k, pl.point, ctx.rates, &params, pl.distance),
            })
            .collect();
        let mut searches = vec![None; n * n];
        if let Some(r) = reuse {
            for from in 0..old {
                for to in 0..old {
                    searches[from * n + to].clone_from(&r.searches[from * old + to]);
                }
            }
        }
        let mut set = Self {
            places,
            paths,
            waits,
            searches,
            params,
            quiet_start: ctx.found.map_or(0.0, FoundField::confirm_time),
        };
        for from in 0..n {
            for to in 0..n {
                if from != to {
                    set.ensure_search(ctx, from, to);
                }
            }
        }
        set
    }

    /// The wait at `place` with timeout `timeout` instead of its own T′ (`psbt-opt`'s wait
    /// durations); everything else as [`Self::waits`]`[place]`.
    pub fn wait_with_timeout(&self, place: usize, timeout: f64) -> WaitAction {
        WaitAction {
            timeout,
            ..self.waits[place].clone()
        }
    }

    /// Replaces the wait at `place` (a `psbt-opt` plan keeps the durations it chose).
    pub fn set_wait(&mut self, place: usize, wait: WaitAction) {
        self.waits[place] = wait;
    }

    fn pair_index(&self, i: usize, j: usize) -> usize {
        let (a, b) = if i < j { (i, j) } else { (j, i) };
        let n = self.places.len();
        // Row a of the upper triangle starts after Σ_{r<a} (n − 1 − r) entries.
        a * (2 * n - a - 1) / 2 + (b - a - 1)
    }

    /// The path from place `i` to place `j` as a polyline (reversed when i > j).
    pub fn path(&self, i: usize, j: usize) -> Vec<Point> {
        let p = &self.paths[self.pair_index(i, j)];
        let mut pts = p.points.clone();
        if i > j {
            pts.reverse();
        }
        pts
    }

    /// The planned path between places `i` and `j` (stored once per unordered pair, from the
    /// smaller index).
    pub fn planned_path(&self, i: usize, j: usize) -> &PlannedPath {
        &self.paths[self.pair_index(i, j)]
    }

    /// Path length between two places, in metres.
    pub fn length(&self, i: usize, j: usize) -> f64 {
        self.paths[self.pair_index(i, j)].length
    }

    fn ensure_search(&mut self, ctx: &HelpContext<'_>, from: usize, to: usize) {
        let n = self.places.len();
        if self.searches[from * n + to].is_none() {
            let pts = self.path(from, to);
            let dist = |q| ctx.distance_to_help(q);
            let s = match ctx.found {
                Some(f) => SearchAction::found(from, to, &pts, f, &self.params, &dist),
                None => SearchAction::new(from, to, &pts, ctx.rates, &self.params, &dist),
            };
            self.searches[from * n + to] = Some(s);
        }
    }

    /// The search from place `from` to place `to`.
    ///
    /// # Panics
    /// If the pair was not prepared (every ordered pair of distinct places is).
    pub fn search(&self, from: usize, to: usize) -> &SearchAction {
        self.searches[from * self.places.len() + to]
            .as_ref()
            .expect("every ordered pair of places has a search")
    }

    /// The open-TSP order of the places 1..n from P0, with costs 1/ν_sp(i→j).
    fn tour<R: rand::Rng + ?Sized>(
        &self,
        params: &PlannerParams,
        rng: &mut R,
    ) -> Result<Vec<usize>, PlannerError> {
        let n = self.places.len();
        if n <= 1 {
            return Ok(Vec::new());
        }
        let cost: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| {
                        if i == j {
                            0.0
                        } else {
                            1.0 / self.search(i, j).nu(&self.params)
                        }
                    })
                    .collect()
            })
            .collect();
        let problem = OpenTsp::new(&cost).map_err(PlannerError::Tsp)?;
        let exact = match params.tsp {
            TspMethod::Exact => true,
            TspMethod::Ga => false,
            TspMethod::Auto => n - 1 <= tsp::MAX_EXACT,
        };
        let tour = if exact {
            tsp::held_karp(&problem)
        } else {
            tsp::genetic(&problem, &params.ga, rng)
        }
        .map_err(PlannerError::Tsp)?;
        Ok(tour.order)
    }

    /// The action parameters.
    pub fn params(&self) -> &ActionParams {
        &self.params
    }

    /// The analysis inputs of a tree's Fallback children, in order: [`Self::child_spec`] of
    /// each, but a first child that is a search starts a run and finds nobody in its first τ
    /// seconds ([`Self::first_search_spec`]).
    pub fn child_specs(&self, steps: &[Step]) -> Vec<ChildSpec> {
        steps
            .iter()
            .enumerate()
            .map(|(i, &s)| match s {
                Step::Search { from, to } if i == 0 => self.first_search_spec(from, to),
                _ => self.child_spec(s),
            })
            .collect()
    }

    /// The analysis inputs of the search `from → to` as a tree's first child
    /// ([`Self::analysed_search`]).
    pub fn first_search_spec(&self, from: usize, to: usize) -> ChildSpec {
        self.search_spec(&self.analysed_search(true, from, to))
    }

    /// The search `from → to` as the analysis sees it: as a tree's first child (`first`) on
    /// the found layer nobody is found in its first τ seconds ([`SearchAction::from_rest`]);
    /// otherwise, and on the occurrence layer, [`Self::search`] itself.
    pub fn analysed_search(&self, first: bool, from: usize, to: usize) -> Cow<'_, SearchAction> {
        let s = self.search(from, to);
        if first && self.quiet_start > 0.0 {
            Cow::Owned(s.from_rest(self.quiet_start, &self.params))
        } else {
            Cow::Borrowed(s)
        }
    }

    /// The analysis inputs of one step: its tuple and law, and those of its return.
    pub fn child_spec(&self, step: Step) -> ChildSpec {
        match step {
            Step::Wait { place } => {
                let p = &self.params;
                let w = &self.waits[place];
                let (tuple, law) = w.tuple_and_law(p);
                Self::spec(tuple, law, w.return_distance, p)
            }
            Step::Search { from, to } => self.search_spec(self.search(from, to)),
        }
    }

    /// The analysis inputs of a search action and its return.
    fn search_spec(&self, s: &SearchAction) -> ChildSpec {
        let p = &self.params;
        Self::spec(s.tuple(p), s.law(p), s.return_distance, p)
    }

    /// An action's analysis inputs with those of its return over `distance`.
    fn spec(tuple: Tuple, law: StepLaw, distance: f64, p: &ActionParams) -> ChildSpec {
        let ret = ReturnAction { distance };
        ChildSpec {
            tuple,
            law,
            ret_tuple: ret.tuple(p),
            ret_law: ret.law(p),
        }
    }

    /// The best of the 2·3ⁿ − 1 candidate trees over `order` (docs/sbt-math.md §10): largest p_s,T(t_max),
    /// then larger μ_T, then fewer leaves; the first found in the enumeration order wins the
    /// remaining ties.
    pub fn best_candidate(&self, order: &[usize], engine: Engine, params: &PlannerParams) -> Best {
        let choice = candidates::choose(self, order, engine, params, candidates::Search::Pruned);
        Best {
            tree: SearchTree {
                steps: choice.steps,
            },
            score: choice.score,
            candidates: choice.candidates,
        }
    }
}

/// The chosen candidate.
#[derive(Debug, Clone, PartialEq)]
pub struct Best {
    /// The tree.
    pub tree: SearchTree,
    /// Its score under the ranking engine.
    pub score: Score,
    /// How many candidates were compared.
    pub candidates: usize,
}

/// Wall-clock times of a plan, in milliseconds.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Timings {
    /// Help-location setup: snapping, the Dijkstra field, admissible cells.
    pub setup: f64,
    /// Paths between places and the actions along them.
    pub paths: f64,
    /// Place order.
    pub tsp: f64,
    /// Candidate analysis and choice.
    pub analysis: f64,
    /// Everything.
    pub total: f64,
}

/// A plan: the chosen tree and everything it was made from.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The strategy.
    pub strategy: Strategy,
    /// The help location used.
    pub help: Point,
    /// The help location requested.
    pub requested_help: Point,
    /// The model's time bin.
    pub bin: usize,
    /// Visiting order of the places (indices ≥ 1) considered by the strategy.
    pub order: Vec<usize>,
    /// The chosen tree.
    pub tree: SearchTree,
    /// Number of candidate trees compared.
    pub candidates: usize,
    /// Places, paths and actions.
    pub actions: ActionSet,
    /// Warnings for the user.
    pub warnings: Vec<String>,
    /// Timings.
    pub timings: Timings,
    /// What `psbt-opt`'s search did (`None` for the other strategies).
    pub optimiser: Option<opt::OptStats>,
}

impl Plan {
    /// The analysis inputs of every child of the tree, in order.
    pub fn child_specs(&self) -> Vec<ChildSpec> {
        self.actions.child_specs(&self.tree.steps)
    }
}
