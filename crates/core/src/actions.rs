//! The atomic actions of the person search (paper §IV-A, eqs. 7–16; docs/sbt-math.md §9): wait at a
//! place, search along a path, return to the help location.
//!
//! Each action carries two descriptions:
//! - its **SBT tuple** (p_s, p_f, μ, ν), exactly as the paper defines it (faithful, including
//!   the paper's approximations, which docs/sbt-math.md §11 lists);
//! - its **true time law** under the people model, as per-step success and failure
//!   probabilities on the time grid t_k = kΔt ([`StepLaw`]), which the exact `schedule` engine
//!   and Monte Carlo use.
//!
//! Conventions for the true laws (all in local time τ since the action started):
//! - a wait succeeds with hazard μ_w and fails exactly at its timeout T′;
//! - a search succeeds with hazard μ_k on [kΔt, (k+1)Δt) (left rectangle, partial last step
//!   integrated exactly), fails by navigation with hazard v̄/l_fail, and fails when it arrives at
//!   l/v̄ without having found anyone;
//! - a return takes d/v̄, failing by navigation with hazard v̄/l_fail on the way;
//! - an event inside (t_{k−1}, t_k] is reported at step k (the grid engines snap the *next*
//!   action's start to t_k; docs/sbt-math.md §7).

use serde::{Deserialize, Serialize};

use crate::grid::Point;
use crate::model::FoundField;

/// What the actions need from a people model: the summed rate (people events per second) of the
/// admissible cells whose centre lies within `radius` of a point. Unobserved cells count 0.
pub trait DiscRate {
    /// Σ λ over the admissible cells with centre within `radius` metres of `p`.
    fn disc_rate(&self, p: Point, radius: f64) -> f64;
}

impl DiscRate for crate::model::RateField {
    fn disc_rate(&self, p: Point, radius: f64) -> f64 {
        self.disc_sum(p, radius)
    }
}

/// A uniform rate per square metre, for tests and examples (every cell of 1 m² within the disc
/// counts, approximated by the disc area).
#[derive(Debug, Clone, Copy)]
pub struct UniformRate(pub f64);

impl DiscRate for UniformRate {
    fn disc_rate(&self, _p: Point, radius: f64) -> f64 {
        self.0 * std::f64::consts::PI * radius * radius
    }
}

/// Parameters of the actions (paper §V defaults).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ActionParams {
    /// Detection radius r in metres (default: 2).
    pub detection_radius: f64,
    /// Confidence p′ of a wait (default: 0.9); must exceed 1 − e⁻¹ ≈ 0.632.
    pub confidence: f64,
    /// Time step Δt in seconds (default: 1).
    pub dt: f64,
    /// Mean distance between navigation failures l_fail in metres (default: 100).
    pub l_fail: f64,
    /// Average robot speed v̄ in m/s (default: 0.5).
    pub speed: f64,
    /// Look-ahead time t_max in seconds (default: 200); also the timeout of a wait where no one
    /// is expected (μ_w = 0).
    pub t_max: f64,
    /// On the found-person layer, a wait's timeout is at least the confirmation time τ plus
    /// this many seconds (default: 1), so that a person who is there can be confirmed.
    pub wait_margin: f64,
}

impl Default for ActionParams {
    fn default() -> Self {
        Self {
            detection_radius: 2.0,
            confidence: 0.9,
            dt: 1.0,
            l_fail: 100.0,
            speed: 0.5,
            t_max: 200.0,
            wait_margin: 1.0,
        }
    }
}

/// The step budget: t_max/Δt may be at most this many time steps (the analysers' work and
/// memory grow with it).
pub const MAX_STEPS: usize = 1_000_000;

/// The slowest accepted robot speed v̄, in m/s.
pub const MIN_SPEED: f64 = 1e-3;
/// The fastest accepted robot speed v̄, in m/s (a service robot drives at most a few m/s; far
/// beyond, the navigation hazard v̄/l_fail makes the chains' uniformization rates explode).
pub const MAX_SPEED: f64 = 20.0;
/// The largest accepted detection radius r, in metres (a person detector sees metres to tens
/// of metres; far beyond, every disc sum covers the whole map and the numbers mean nothing).
pub const MAX_DETECTION_RADIUS: f64 = 100.0;
/// The shortest accepted mean distance between navigation failures l_fail, in metres.
pub const MIN_L_FAIL: f64 = 0.1;

/// The shortest accepted distance per time step v̄·Δt, in metres: bounds the samples of a path
/// (length / (v̄·Δt)).
pub const MIN_STEP_LENGTH: f64 = 1e-3;

impl ActionParams {
    /// Checks every field; returns the name of the first invalid one with what was expected.
    ///
    /// # Errors
    /// A message naming the field.
    pub fn validate(&self) -> Result<(), String> {
        let pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("{name} = {v:?} (expected a positive number)"))
            }
        };
        pos("detection_radius", self.detection_radius)?;
        pos("dt", self.dt)?;
        pos("l_fail", self.l_fail)?;
        pos("speed", self.speed)?;
        pos("t_max", self.t_max)?;
        if !(self.wait_margin.is_finite()
            && self.wait_margin >= 0.0
            && self.wait_margin <= self.t_max)
        {
            return Err(format!(
                "wait_margin = {:?} (expected seconds in [0, t_max = {:?}])",
                self.wait_margin, self.t_max
            ));
        }
        let min_conf = 1.0 - (-1.0f64).exp();
        if !(self.confidence > min_conf && self.confidence < 1.0) {
            return Err(format!(
                "confidence = {:?} (expected a number in ({min_conf:.4}, 1), paper §IV-A)",
                self.confidence
            ));
        }
        if self.detection_radius > MAX_DETECTION_RADIUS {
            return Err(format!(
                "detection_radius = {:?} (expected at most {MAX_DETECTION_RADIUS} m)",
                self.detection_radius
            ));
        }
        if !(MIN_SPEED..=MAX_SPEED).contains(&self.speed) {
            return Err(format!(
                "speed = {:?} (expected {MIN_SPEED} to {MAX_SPEED} m/s)",
                self.speed
            ));
        }
        if self.l_fail < MIN_L_FAIL {
            return Err(format!(
                "l_fail = {:?} (expected at least {MIN_L_FAIL} m)",
                self.l_fail
            ));
        }
        let k = self.t_max / self.dt;
        if k > MAX_STEPS as f64 {
            return Err(format!(
                "t_max = {:?} with dt = {:?} gives {k:.3e} steps (expected at most {MAX_STEPS}: \
                 raise dt or lower t_max)",
                self.t_max, self.dt
            ));
        }
        if self.speed * self.dt < MIN_STEP_LENGTH {
            return Err(format!(
                "speed = {:?} with dt = {:?} moves {:?} m a step (expected at least {MIN_STEP_LENGTH} m, \
                 which bounds the samples of a path: raise dt or speed)",
                self.speed,
                self.dt,
                self.speed * self.dt
            ));
        }
        if (k - k.round()).abs() > 1e-9 {
            return Err(format!(
                "t_max = {:?} is not a multiple of dt = {:?}",
                self.t_max, self.dt
            ));
        }
        Ok(())
    }

    /// Number of grid steps K = t_max/Δt.
    pub fn steps(&self) -> usize {
        (self.t_max / self.dt).round() as usize
    }

    /// Navigation failure hazard v̄/l_fail per second.
    pub fn nav_hazard(&self) -> f64 {
        self.speed / self.l_fail
    }
}

/// An SBT tuple (p_s, p_f, μ, ν): probabilities of success and failure and the rates whose
/// inverses are the mean times to succeed and to fail. A rate is `None` when its outcome cannot
/// happen.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Tuple {
    /// Probability of success.
    pub p_success: f64,
    /// Probability of failure (1 − p_success).
    pub p_failure: f64,
    /// Success rate μ (1/MTTS), `None` when p_success = 0.
    pub mu: Option<f64>,
    /// Failure rate ν (1/MTTF), `None` when p_failure = 0.
    pub nu: Option<f64>,
}

/// The true law of an action on the time grid: `success[d]` and `failure[d]` are the
/// probabilities that the action ends with that outcome in step d, i.e. in
/// (t_{d−1}, t_d] of local time (`d = 0` is "at once"). The support ends where the action surely
/// has ended, so the total mass is 1 ([`StepLaw::truncated`] reports any shortfall).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepLaw {
    /// Per-step success probabilities.
    pub success: Vec<f64>,
    /// Per-step failure probabilities.
    pub failure: Vec<f64>,
}

impl StepLaw {
    /// Probability mass beyond the last step (the action still running at the horizon).
    pub fn truncated(&self) -> f64 {
        (1.0 - self.success.iter().sum::<f64>() - self.failure.iter().sum::<f64>()).max(0.0)
    }

    /// Total success probability within the support.
    pub fn p_success(&self) -> f64 {
        self.success.iter().sum()
    }
}

/// Wait W_i at place i (paper eqs. 7–10, docs/sbt-math.md §9.1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WaitAction {
    /// Place index (0 = the help location).
    pub place: usize,
    /// Where the robot waits.
    pub at: Point,
    /// μ_w: summed admissible rate within r, per second.
    pub mu_w: f64,
    /// Timeout T′ = −ln(1 − p′)/μ_w in seconds (t_max when μ_w = 0).
    pub timeout: f64,
    /// Path distance from the place back to the help location, in metres.
    pub return_distance: f64,
    /// Seconds after arrival before anyone can be found: the confirmation time τ on the
    /// found-person layer, 0 on the occurrence layer (the paper's wait).
    #[serde(default)]
    pub delay: f64,
    /// Chance that someone findable is already there on arrival (found at `delay`); 0 on the
    /// occurrence layer.
    #[serde(default)]
    pub present: f64,
    /// Shape α of the Gamma posterior of the rate (the posterior predictive is a Gamma mixture
    /// of exponentials, survival (1 + μ_w·u/α)^−α); `None` for a rate taken as known (the
    /// paper's exponential).
    #[serde(default)]
    pub shape: Option<f64>,
}

impl WaitAction {
    /// The wait at `at` under `rates`.
    pub fn new(
        place: usize,
        at: Point,
        rates: &dyn DiscRate,
        params: &ActionParams,
        return_distance: f64,
    ) -> Self {
        let mu_w = rates.disc_rate(at, params.detection_radius).max(0.0);
        let timeout = paper_timeout(mu_w, params);
        Self {
            place,
            at,
            mu_w,
            timeout,
            return_distance,
            delay: 0.0,
            present: 0.0,
            shape: None,
        }
    }

    /// The wait at `at` on the found-person layer (`docs/found-model.md`): nobody is found
    /// before τ; someone already there is found at τ with probability p0; after τ arrivals
    /// come at the posterior predictive of the cell's rate. The timeout T′ is the time by which
    /// someone is found with probability p′ (at least τ + `wait_margin`, at most 2·t_max);
    /// an unobserved cell expects nobody and waits t_max (at least τ + `wait_margin`).
    pub fn found(
        place: usize,
        at: Point,
        field: &FoundField,
        params: &ActionParams,
        return_distance: f64,
    ) -> Self {
        let tau = field.confirm_time();
        let mut w = Self {
            place,
            at,
            mu_w: 0.0,
            timeout: params.t_max.max(tau + params.wait_margin),
            return_distance,
            delay: tau,
            present: 0.0,
            shape: None,
        };
        let Some(f) = field.wait_at(at) else {
            return w;
        };
        w.mu_w = f.rate_after_empty();
        w.present = f.present.clamp(0.0, 1.0);
        // A shape beyond any learned one (a huge prior α0 with no spread) is the exponential.
        w.shape = f.finite_mixture_shape();
        let target = 1.0 - params.confidence;
        let floor = tau + params.wait_margin;
        let cap = (2.0 * params.t_max).max(floor);
        let rest = 1.0 - w.present;
        w.timeout = if rest <= target {
            floor
        } else if w.mu_w > 0.0 {
            // G(u) = rest⁻¹·target with G(u) = (1 + μu/α)^−α (e^(−μu) without a shape).
            let y = target / rest;
            let u = match w.shape {
                Some(shape) => shape / w.mu_w * (y.powf(-1.0 / shape) - 1.0),
                None => -y.ln() / w.mu_w,
            };
            (tau + u).clamp(floor, cap)
        } else {
            floor
        };
        w
    }

    /// Probability that nobody has been found `t` seconds after the wait started (ignoring
    /// the timeout): 1 before the delay, then (1 − p0)·G(t − delay).
    pub fn survival(&self, t: f64) -> f64 {
        if t < self.delay {
            return 1.0;
        }
        let u = t - self.delay;
        (1.0 - self.present) * crate::model::found::mixture_survival(self.mu_w * u, self.shape)
    }

    /// Whether this wait is the paper's (occurrence layer: no delay, no one already there,
    /// a known rate, and the paper's timeout T′ = −ln(1 − p′)/μ_w; a `psbt-opt` wait of another
    /// duration succeeds with 1 − e^(−μ_w·T), not p′).
    fn is_paper(&self, params: &ActionParams) -> bool {
        let paper_timeout = paper_timeout(self.mu_w, params);
        self.delay == 0.0
            && self.present == 0.0
            && self.shape.is_none()
            && (self.timeout - paper_timeout).abs() <= 1e-9 * paper_timeout.max(1.0)
    }

    /// The tuple: the paper's (p′, 1 − p′, μ_w, 1/T′) (or (0, 1, –, 1/t_max) when μ_w = 0) on
    /// the occurrence layer; on the found-person layer (p, 1 − p, 1/E[T | found], 1/T′) with
    /// p the probability of finding someone by T′ and the mean taken over the true law.
    pub fn tuple(&self, params: &ActionParams) -> Tuple {
        if !self.is_paper(params) {
            return self.tuple_of_law(&self.law(params), params);
        }
        self.paper_tuple(params)
    }

    /// The tuple and the true law, the law computed once.
    pub fn tuple_and_law(&self, params: &ActionParams) -> (Tuple, StepLaw) {
        let law = self.law(params);
        let tuple = if self.is_paper(params) {
            self.paper_tuple(params)
        } else {
            self.tuple_of_law(&law, params)
        };
        (tuple, law)
    }

    /// The found-layer tuple from the true law (see [`Self::tuple`]).
    fn tuple_of_law(&self, law: &StepLaw, params: &ActionParams) -> Tuple {
        let p = law.p_success();
        let mean: f64 = law
            .success
            .iter()
            .enumerate()
            .map(|(d, m)| d as f64 * params.dt * m)
            .sum::<f64>();
        if p > 1e-15 {
            Tuple {
                p_success: p.min(1.0),
                p_failure: (1.0 - p).max(0.0),
                mu: Some(p / mean.max(params.dt * p)),
                nu: (p < 1.0).then_some(1.0 / self.timeout),
            }
        } else {
            Tuple {
                p_success: 0.0,
                p_failure: 1.0,
                mu: None,
                nu: Some(1.0 / self.timeout),
            }
        }
    }

    /// The paper's tuple (p′, 1 − p′, μ_w, 1/T′), or (0, 1, –, 1/t_max) when μ_w = 0.
    fn paper_tuple(&self, params: &ActionParams) -> Tuple {
        if self.mu_w > 0.0 {
            Tuple {
                p_success: params.confidence,
                p_failure: 1.0 - params.confidence,
                mu: Some(self.mu_w),
                nu: Some(1.0 / self.timeout),
            }
        } else {
            Tuple {
                p_success: 0.0,
                p_failure: 1.0,
                mu: None,
                nu: Some(1.0 / self.timeout),
            }
        }
    }

    /// True law: [`Self::survival`] until T′ (hazard μ_w on the occurrence layer), failure
    /// exactly at T′ (reported in the step containing T′). Total mass 1.
    ///
    /// A wait longer than [`LAW_HORIZONS`] × t_max (the paper's T′ = ln 10/μ_w of a nearly
    /// empty cell can be years) keeps its masses but not their times beyond that horizon: what
    /// remains of its success and its failure are reported together in the step after it.
    /// Nothing is analysed that far (the engines stop at t_max, `psbt-opt` at t_max and, for
    /// coming back at all, uses only the totals), and the law stays a few thousand steps
    /// instead of ⌈T′/Δt⌉.
    pub fn law(&self, params: &ActionParams) -> StepLaw {
        let dt = params.dt;
        // The step in which T′ falls: (t_{D−1}, t_D].
        let d_end = (self.timeout / dt - 1e-12).ceil().max(1.0);
        let horizon = (LAW_HORIZONS * params.t_max / dt).ceil().max(1.0);
        if d_end > horizon + 1.0 {
            let h = horizon as usize;
            let mut success = vec![0.0; h + 2];
            let mut failure = vec![0.0; h + 2];
            for (d, s) in success.iter_mut().enumerate().take(h + 1).skip(1) {
                *s = self.survival((d - 1) as f64 * dt) - self.survival(d as f64 * dt);
            }
            let end = self.survival(self.timeout);
            success[h + 1] = (self.survival(h as f64 * dt) - end).max(0.0);
            failure[h + 1] = end;
            return StepLaw { success, failure };
        }
        let d_end = d_end as usize;
        let mut success = vec![0.0; d_end + 1];
        let mut failure = vec![0.0; d_end + 1];
        for (d, s) in success.iter_mut().enumerate().skip(1) {
            let a = ((d - 1) as f64 * dt).min(self.timeout);
            let b = (d as f64 * dt).min(self.timeout);
            *s = self.survival(a) - self.survival(b);
        }
        failure[d_end] = self.survival(self.timeout);
        StepLaw { success, failure }
    }
}

/// The cumulative hazard −ln E[e^(−ZΛ)] = ln(1 + dΛ)/d of a stretch with hazard Λ under a
/// Gamma time factor Z of mean 1 and variance d > 0; by its series where 1 + dΛ would round
/// dΛ away (a tiny d would otherwise give 0).
fn factor_hazard(l: f64, d: f64) -> f64 {
    let x = d * l;
    if x < 1e-6 {
        l * (1.0 - x * (0.5 - x / 3.0))
    } else {
        (1.0 + x).ln() / d
    }
}

/// The paper's wait timeout T′ = −ln(1 − p′)/μ_w (eq. 9), or t_max when nobody comes.
fn paper_timeout(mu_w: f64, params: &ActionParams) -> f64 {
    if mu_w > 0.0 {
        -(1.0 - params.confidence).ln() / mu_w
    } else {
        params.t_max
    }
}

/// How many horizons t_max a wait's law keeps its times for ([`WaitAction::law`]).
pub const LAW_HORIZONS: f64 = 8.0;

/// Seconds of driving over which a search's found hazards share one time factor (about 10 m
/// at v̄ = 0.5 m/s): the busy times of places farther apart are taken as independent.
pub const TIME_FACTOR_SPAN: f64 = 20.0;

/// Search S_{i→j} along a planned path (paper eqs. 11–16, docs/sbt-math.md §9.2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SearchAction {
    /// Start place index.
    pub from: usize,
    /// End place index.
    pub to: usize,
    /// Path length l in metres.
    pub length: f64,
    /// Sample points x_k at arc length v̄·kΔt, k = 0..⌈l/(v̄Δt)⌉ (the last one is the path's end).
    pub points: Vec<Point>,
    /// μ_k: summed admissible rate within r of x_k, per second.
    pub rates: Vec<f64>,
    /// Expected path distance back to the help location from where a person is found, in metres
    /// (Σ_k f_k d(x_k, P0) / Σ_k f_k; the end's distance when no one can be found).
    pub return_distance: f64,
}

impl SearchAction {
    /// The search along `polyline` (from place `from` to place `to`), with return distances
    /// `dist_to_help(x)` for every sample point.
    pub fn new(
        from: usize,
        to: usize,
        polyline: &[Point],
        rates: &dyn DiscRate,
        params: &ActionParams,
        dist_to_help: &dyn Fn(Point) -> f64,
    ) -> Self {
        let (length, points) = sample_path(polyline, params);
        let rates: Vec<f64> = points
            .iter()
            .map(|&p| rates.disc_rate(p, params.detection_radius).max(0.0))
            .collect();
        Self::with_rates(from, to, length, points, rates, params, dist_to_help)
    }

    /// The search along `polyline` on the found-person layer: the per-step rates are the
    /// hazards of the (cell, heading) the robot drives through, from the posterior predictive
    /// of each (cell, heading)'s Gamma posterior (a (cell, heading) driven through for T
    /// seconds before contributes α/Δt·ln((β + T + Δt)/(β + T)) in the next step); a heading
    /// not observed takes the cell's nearest observed headings' posterior
    /// ([`FoundField::search_at`]), and a cell with none contributes 0.
    pub fn found(
        from: usize,
        to: usize,
        polyline: &[Point],
        field: &FoundField,
        params: &ActionParams,
        dist_to_help: &dyn Fn(Point) -> f64,
    ) -> Self {
        let (length, points) = sample_path(polyline, params);
        let dt = params.dt;
        let mut spent: Vec<((usize, usize), f64)> = Vec::new();
        let mut yaw = polyline
            .windows(2)
            .find(|w| w[0].distance(w[1]) > 1e-9)
            .map_or(0.0, |w| (w[1].y - w[0].y).atan2(w[1].x - w[0].x));
        let mut rates = Vec::with_capacity(points.len());
        for k in 0..points.len() {
            if k + 1 < points.len() && points[k].distance(points[k + 1]) > 1e-9 {
                yaw = (points[k + 1].y - points[k].y).atan2(points[k + 1].x - points[k].x);
            }
            let rate = field.search_at(points[k], yaw).map_or(0.0, |sf| {
                let key = field.key(points[k], yaw).unwrap_or((0, 0));
                let i = spent
                    .iter()
                    .position(|(k2, _)| *k2 == key)
                    .unwrap_or_else(|| {
                        spent.push((key, 0.0));
                        spent.len() - 1
                    });
                let t = spent[i].1;
                spent[i].1 += dt;
                sf.alpha / dt * ((sf.beta + t + dt) / (sf.beta + t)).ln()
            });
            rates.push(rate.max(0.0));
        }
        // The time factor (see `FoundField::search_dispersion`): survival (1 + dΛ)^(−1/d) of
        // the cumulative hazard Λ of each stretch of `TIME_FACTOR_SPAN` seconds of driving
        // (stretches farther apart are taken to vary independently over the day), back to
        // per-step hazards.
        let disp = field.search_dispersion();
        if disp > 0.0 {
            let span = (TIME_FACTOR_SPAN / dt).round().max(1.0) as usize;
            let surv = |l: f64| factor_hazard(l, disp);
            for stretch in rates.chunks_mut(span) {
                let mut lambda = 0.0;
                for r in stretch {
                    let next = lambda + *r * dt;
                    *r = ((surv(next) - surv(lambda)) / dt).max(0.0);
                    lambda = next;
                }
            }
        }
        Self::with_rates(from, to, length, points, rates, params, dist_to_help)
    }

    /// The search as the first action of a run: nobody can be found in its first `quiet`
    /// seconds. The robot starts with no one in view, and the success rule needs a person in
    /// view for τ; the per-step hazards, learned from virtual passes that had been driving
    /// before, would find people whose τ seconds in view began before the start. Those steps'
    /// hazards are 0 (the step across `quiet` keeps the share after it); the hazards after
    /// them and the return distance are kept (`docs/found-model.md`, "The first search").
    #[must_use]
    pub fn from_rest(&self, quiet: f64, params: &ActionParams) -> Self {
        let dt = params.dt;
        let mut a = self.clone();
        for (k, r) in a.rates.iter_mut().enumerate() {
            let (lo, hi) = (k as f64 * dt, (k + 1) as f64 * dt);
            if hi <= quiet {
                *r = 0.0;
            } else if lo < quiet {
                *r *= (hi - quiet) / dt;
            }
        }
        a
    }

    /// The search with its sample points and per-step rates, its return distance computed.
    fn with_rates(
        from: usize,
        to: usize,
        length: f64,
        points: Vec<Point>,
        rates: Vec<f64>,
        params: &ActionParams,
        dist_to_help: &dyn Fn(Point) -> f64,
    ) -> Self {
        let mut a = Self {
            from,
            to,
            length,
            points,
            rates,
            return_distance: 0.0,
        };
        a.return_distance = a.expected_return(params, dist_to_help);
        a
    }

    /// Σ_k f_k d(x_k, P0) / Σ_k f_k over the law's success masses (the end's distance when no
    /// one can be found).
    fn expected_return(&self, params: &ActionParams, dist_to_help: &dyn Fn(Point) -> f64) -> f64 {
        let law = self.law(params);
        let mut num = 0.0;
        let mut den = 0.0;
        for (d, &f) in law.success.iter().enumerate().skip(1) {
            // Found during step d, i.e. while driving from x_{d−1}: use x_{d−1}.
            num += f * dist_to_help(self.points[d - 1]);
            den += f;
        }
        if den > 0.0 {
            num / den
        } else {
            dist_to_help(*self.points.last().unwrap_or(&Point::default()))
        }
    }

    /// Driving time l/v̄ in seconds.
    pub fn duration(&self, params: &ActionParams) -> f64 {
        self.length / params.speed
    }

    /// ν_sp = v̄/l + v̄/l_fail (the paper's failure rate; its inverse is the TSP cost).
    pub fn nu(&self, params: &ActionParams) -> f64 {
        params.speed / self.length + params.nav_hazard()
    }

    /// p_s,sp(τ) = 1 − exp(−∫₀^τ μ_sp), with μ_sp = μ_k on [t_k, t_{k+1}) (paper eq. 13, sign fixed; docs/sbt-math.md §9.2).
    pub fn p_found_by(&self, tau: f64, params: &ActionParams) -> f64 {
        let dt = params.dt;
        let mut integral = 0.0;
        for (k, &mu) in self.rates.iter().enumerate() {
            let a = k as f64 * dt;
            if a >= tau {
                break;
            }
            let b = ((k + 1) as f64 * dt).min(tau);
            integral += mu * (b - a);
        }
        // Beyond the last sample point the rate of the end point holds.
        let covered = self.rates.len() as f64 * dt;
        if tau > covered {
            integral += self.rates.last().copied().unwrap_or(0.0) * (tau - covered);
        }
        1.0 - (-integral).exp()
    }

    /// μ_sp,tot⁻¹ = min over k with μ_k > 0 of (kΔt − ln(1 − p′)/μ_k), or `None` when no rate.
    pub fn mean_time_to_find(&self, params: &ActionParams) -> Option<f64> {
        let c = -(1.0 - params.confidence).ln();
        self.rates
            .iter()
            .enumerate()
            .filter(|&(_, &mu)| mu > 0.0)
            .map(|(k, &mu)| k as f64 * params.dt + c / mu)
            .min_by(f64::total_cmp)
    }

    /// The paper's tuple (p_s,sp(1/ν_sp), 1 − p_s,sp(1/ν_sp), μ_sp,tot, ν_sp).
    pub fn tuple(&self, params: &ActionParams) -> Tuple {
        let nu = self.nu(params);
        let p = self.p_found_by(1.0 / nu, params);
        Tuple {
            p_success: p,
            p_failure: 1.0 - p,
            mu: if p > 0.0 {
                self.mean_time_to_find(params).map(|t| 1.0 / t)
            } else {
                None
            },
            nu: (p < 1.0).then_some(nu),
        }
    }

    /// The paper's validity bound exp(−l/(l_fail + l)) on p_s,sp(1/ν_sp) (paper eq. 16, docs/sbt-math.md §9.2; it is
    /// p_s + p_f ≤ 1 just before 1/ν_sp).
    pub fn validity_bound(&self, params: &ActionParams) -> f64 {
        (-self.length / (params.l_fail + self.length)).exp()
    }

    /// Whether the paper's validity condition holds.
    pub fn is_valid(&self, params: &ActionParams) -> bool {
        self.tuple(params).p_success <= self.validity_bound(params)
    }

    /// True law over the whole drive: competing hazards μ_k (finding) and v̄/l_fail (navigation)
    /// per step; what survives to l/v̄ fails on arrival. Total mass 1.
    pub fn law(&self, params: &ActionParams) -> StepLaw {
        let dt = params.dt;
        let h = params.nav_hazard();
        let duration = self.duration(params);
        let d_end = (duration / dt - 1e-12).ceil().max(1.0) as usize;
        let mut success = vec![0.0; d_end + 1];
        let mut failure = vec![0.0; d_end + 1];
        let mut alive = 1.0;
        for d in 1..=d_end {
            let a = (d - 1) as f64 * dt;
            let b = (d as f64 * dt).min(duration);
            let len = b - a;
            let mu = self.rates.get(d - 1).copied().unwrap_or(0.0);
            let total = mu + h;
            let ends = alive * (1.0 - (-total * len).exp());
            if total > 0.0 {
                success[d] = ends * mu / total;
                failure[d] = ends * h / total;
            }
            alive -= ends;
        }
        failure[d_end] += alive.max(0.0);
        StepLaw { success, failure }
    }
}

/// Return R to the help location over `distance` metres (the paper's "Move to P0", docs/sbt-math.md §9.3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ReturnAction {
    /// Path distance in metres.
    pub distance: f64,
}

impl ReturnAction {
    /// Whether the return takes no time (found at the help location).
    pub fn is_instant(&self) -> bool {
        self.distance <= 0.0
    }

    /// The tuple (e^{−l/l_fail}, 1 − e^{−l/l_fail}, v̄/l, v̄/l_fail); (1, 0, –, –) for l = 0.
    pub fn tuple(&self, params: &ActionParams) -> Tuple {
        if self.is_instant() {
            return Tuple {
                p_success: 1.0,
                p_failure: 0.0,
                mu: None,
                nu: None,
            };
        }
        let p = (-self.distance / params.l_fail).exp();
        Tuple {
            p_success: p,
            p_failure: 1.0 - p,
            mu: Some(params.speed / self.distance),
            nu: Some(params.nav_hazard()),
        }
    }

    /// True law: navigation hazard until d/v̄, success at d/v̄. Total mass 1.
    pub fn law(&self, params: &ActionParams) -> StepLaw {
        if self.is_instant() {
            return StepLaw {
                success: vec![1.0],
                failure: vec![0.0],
            };
        }
        let dt = params.dt;
        let h = params.nav_hazard();
        let duration = self.distance / params.speed;
        let d_end = (duration / dt - 1e-12).ceil().max(1.0) as usize;
        let mut success = vec![0.0; d_end + 1];
        let mut failure = vec![0.0; d_end + 1];
        for (d, f) in failure.iter_mut().enumerate().skip(1) {
            let a = (d - 1) as f64 * dt;
            let b = (d as f64 * dt).min(duration);
            *f = (-h * a).exp() - (-h * b).exp();
        }
        success[d_end] = (-h * duration).exp();
        StepLaw { success, failure }
    }
}

/// A search's path length and its sample points x_k at arc length v̄·kΔt,
/// k = 0..⌈l/(v̄Δt)⌉ (the last one is the path's end).
fn sample_path(polyline: &[Point], params: &ActionParams) -> (f64, Vec<Point>) {
    let length = polyline_length(polyline);
    let step = params.speed * params.dt;
    let n = (length / step - 1e-9).ceil().max(0.0) as usize;
    let points = (0..=n)
        .map(|k| point_at(polyline, (k as f64 * step).min(length)))
        .collect();
    (length, points)
}

/// Length of a polyline in metres.
pub fn polyline_length(points: &[Point]) -> f64 {
    points.windows(2).map(|w| w[0].distance(w[1])).sum()
}

/// The point at arc length `s` along a polyline (clamped to its ends).
pub fn point_at(points: &[Point], s: f64) -> Point {
    let Some(&first) = points.first() else {
        return Point::default();
    };
    let mut left = s.max(0.0);
    for w in points.windows(2) {
        let seg = w[0].distance(w[1]);
        if left <= seg {
            return if seg > 0.0 {
                w[0].lerp(w[1], left / seg)
            } else {
                w[0]
            };
        }
        left -= seg;
    }
    *points.last().unwrap_or(&first)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A rate field that is constant along any path (for the worked examples of docs/sbt-math.md §9).
    struct Const(f64);
    impl DiscRate for Const {
        fn disc_rate(&self, _p: Point, _r: f64) -> f64 {
            self.0
        }
    }

    fn straight(l: f64) -> Vec<Point> {
        vec![Point::new(0.0, 0.0), Point::new(l, 0.0)]
    }

    #[test]
    fn wait_example_of_sbt_math() {
        // μ_w = 0.02 s⁻¹ gives T′ = 115.129 s and ν_w = 8.6859e-3 (docs/sbt-math.md §9.1).
        let p = ActionParams::default();
        let w = WaitAction::new(0, Point::default(), &Const(0.02), &p, 0.0);
        assert!((w.timeout - 115.129_254_649_702_28).abs() < 1e-9);
        let t = w.tuple(&p);
        assert_eq!((t.p_success, t.mu), (0.9, Some(0.02)));
        assert!((t.nu.unwrap() - 8.6859e-3).abs() < 1e-7);
        // True law: p′ success by T′, then failure at step ⌈T′⌉ = 116; sums to 1.
        let law = w.law(&p);
        assert_eq!(law.failure.len(), 117);
        assert!((law.p_success() - 0.9).abs() < 1e-12);
        assert!((law.failure[116] - 0.1).abs() < 1e-12);
        assert!(law.truncated() < 1e-12);
    }

    #[test]
    fn a_nearly_empty_cell_has_a_short_law_with_the_same_masses() {
        // μ_w = 1e-9/s: T′ = 2.3e9 s, which as ⌈T′/Δt⌉ steps would be two 18 GB vectors.
        let p = ActionParams::default();
        let w = WaitAction::new(0, Point::default(), &Const(1e-9), &p, 0.0);
        assert!(w.timeout > 2e9);
        let law = w.law(&p);
        let k = (LAW_HORIZONS * p.t_max / p.dt).ceil() as usize;
        assert_eq!(law.success.len(), k + 2);
        assert!((law.p_success() - 0.9).abs() < 1e-12);
        assert!((law.failure[k + 1] - 0.1).abs() < 1e-12);
        assert!(
            (law.success.iter().sum::<f64>() + law.failure.iter().sum::<f64>() - 1.0).abs() < 1e-12
        );
        // The steps it keeps are exact: 1 − e^(−μ_w·t) by t.
        let by_100: f64 = law.success[..=100].iter().sum();
        assert!((by_100 - (1.0 - (-1e-7f64).exp())).abs() < 1e-15);
        // Its tuple stays the paper's.
        assert_eq!(w.tuple(&p).p_success, 0.9);
    }

    #[test]
    fn the_time_factor_hazard_is_accurate_for_any_spread() {
        for l in [1e-6, 1e-3, 0.5, 7.0] {
            // No spread in the limit: the hazard itself.
            assert!((factor_hazard(l, 1e-17) - l).abs() <= 1e-15 * l, "{l}");
            // Both sides of the switch to the series agree with ln_1p.
            for d in [1e-9, 1e-6 / l, 0.3, 4.0] {
                let want = (d * l).ln_1p() / d;
                assert!((factor_hazard(l, d) - want).abs() <= 1e-9 * want, "{l} {d}");
            }
        }
    }

    #[test]
    fn a_wait_of_another_duration_has_its_own_success_probability() {
        // psbt-opt's half and double waits on the occurrence layer succeed with 1 − e^(−μ_w T),
        // not p′ (the paper's tuple holds for T′ only).
        let p = ActionParams::default();
        let w = WaitAction::new(0, Point::default(), &Const(0.02), &p, 0.0);
        for (m, want) in [(0.5, 1.0 - 0.1f64.sqrt()), (1.0, 0.9), (2.0, 0.99)] {
            let v = WaitAction {
                timeout: w.timeout * m,
                ..w.clone()
            };
            let t = v.tuple(&p);
            assert!((t.p_success - want).abs() < 1e-9, "{m}: {}", t.p_success);
            assert!((t.nu.unwrap() - 1.0 / v.timeout).abs() < 1e-12);
        }
    }

    #[test]
    fn wait_without_people_times_out_at_t_max() {
        let p = ActionParams::default();
        let w = WaitAction::new(0, Point::default(), &Const(0.0), &p, 3.0);
        assert_eq!(w.timeout, 200.0);
        let t = w.tuple(&p);
        assert_eq!((t.p_success, t.p_failure, t.mu), (0.0, 1.0, None));
        assert!((t.nu.unwrap() - 1.0 / 200.0).abs() < 1e-15);
        let law = w.law(&p);
        assert_eq!(law.failure[200], 1.0);
    }

    #[test]
    fn search_example_of_sbt_math() {
        // l = 20 m, v̄ = 0.5, l_fail = 100, μ_k ≡ 0.01: 1/ν_sp = 33.33 s, p_s = 0.28347,
        // bound 0.84648, μ_tot⁻¹ = 230.26 s (docs/sbt-math.md §9.2).
        let p = ActionParams::default();
        let s = SearchAction::new(0, 1, &straight(20.0), &Const(0.01), &p, &|_| 0.0);
        assert_eq!(s.points.len(), 41);
        assert!((1.0 / s.nu(&p) - 33.333_333_333).abs() < 1e-6);
        let t = s.tuple(&p);
        assert!(
            (t.p_success - 0.283_468_689).abs() < 1e-6,
            "{}",
            t.p_success
        );
        assert!((s.validity_bound(&p) - 0.846_481_724_9).abs() < 1e-9);
        assert!(s.is_valid(&p));
        assert!((1.0 / t.mu.unwrap() - 230.258_509_3).abs() < 1e-6);
        // True law: duration 40 s, sums to one; success = μ/(μ+h) of the ended mass.
        let law = s.law(&p);
        assert_eq!(law.success.len(), 41);
        let total: f64 = law.p_success() + law.failure.iter().sum::<f64>();
        assert!((total - 1.0).abs() < 1e-12);
        let h = 0.005;
        let expect = 0.01 / (0.01 + h) * (1.0 - (-(0.01 + h) * 40.0f64).exp());
        assert!((law.p_success() - expect).abs() < 1e-12);
    }

    #[test]
    fn validity_violation_is_detected() {
        // A very busy short path: finding is nearly certain before 1/ν_sp.
        let p = ActionParams::default();
        let s = SearchAction::new(0, 1, &straight(10.0), &Const(1.0), &p, &|_| 0.0);
        assert!(!s.is_valid(&p));
    }

    #[test]
    fn search_return_distance_weights_where_people_are_found() {
        let p = ActionParams::default();
        // Return distance = distance back along the path to x = 0.
        let s = SearchAction::new(0, 1, &straight(10.0), &Const(0.1), &p, &|q: Point| q.x);
        // Early finds dominate with this rate: the expected distance is well below 5 m.
        assert!(
            s.return_distance > 0.5 && s.return_distance < 4.0,
            "{}",
            s.return_distance
        );
        let none = SearchAction::new(0, 1, &straight(10.0), &Const(0.0), &p, &|q: Point| q.x);
        assert_eq!(none.return_distance, 10.0);
        assert_eq!(none.tuple(&p).mu, None);
    }

    #[test]
    fn return_tuple_and_law() {
        let p = ActionParams::default();
        let r = ReturnAction { distance: 10.0 };
        let t = r.tuple(&p);
        assert!((t.p_success - (-0.1f64).exp()).abs() < 1e-15);
        assert_eq!(t.mu, Some(0.05));
        assert_eq!(t.nu, Some(0.005));
        let law = r.law(&p);
        assert_eq!(law.success.len(), 21);
        assert!((law.success[20] - (-0.1f64).exp()).abs() < 1e-15);
        assert!((law.p_success() + law.failure.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        let z = ReturnAction { distance: 0.0 };
        assert!(z.is_instant());
        assert_eq!(z.law(&p).success, vec![1.0]);
    }

    #[test]
    fn params_validation() {
        assert!(ActionParams::default().validate().is_ok());
        let bad = ActionParams {
            confidence: 0.5,
            ..ActionParams::default()
        };
        assert!(bad.validate().unwrap_err().contains("confidence"));
        let bad = ActionParams {
            t_max: 200.5,
            ..ActionParams::default()
        };
        assert!(bad.validate().unwrap_err().contains("multiple"));
    }

    #[test]
    fn polyline_sampling() {
        let pl = vec![
            Point::new(0.0, 0.0),
            Point::new(3.0, 0.0),
            Point::new(3.0, 4.0),
        ];
        assert_eq!(polyline_length(&pl), 7.0);
        assert_eq!(point_at(&pl, 5.0), Point::new(3.0, 2.0));
        assert_eq!(point_at(&pl, 9.0), Point::new(3.0, 4.0));
    }
}
