//! Leaf laws (docs/sbt-math.md §2): what a leaf does when ticked, as an SBT tuple (for the DTMC engines
//! and the compositions), as a kernel on a time grid (for the schedule engine) and as a sampler
//! (for Monte Carlo).
//!
//! | law | outcome and duration | SBT tuple (p_s, p_f, μ, ν) |
//! |---|---|---|
//! | [`Exponential`] (Def. 9.7) | outcome first (S w.p. p_s), then Exp(μ) or Exp(ν) | as given |
//! | [`Deterministic`] (Def. 9.8) | outcome first, then exactly 1/μ or 1/ν | as given |
//! | [`HybridFailure`] (Def. 9.9 b, consistent form) | success at hazard μ; failure exactly at τ_f = 1/ν if no success before | (1 − e^{−μτ_f}, e^{−μτ_f}, μ, ν) |
//! | [`HybridSuccess`] (Def. 9.9 a, consistent form) | failure at hazard ν; success exactly at τ_s = 1/μ if no failure before | (e^{−ντ_s}, 1 − e^{−ντ_s}, μ, ν) |
//! | [`Condition`] (Assumption 9.2) | instantaneous, S w.p. p_s | (p_s, 1 − p_s, ∞, ∞) |
//! | [`GridLaw`] | success/failure pmfs on a grid t_d = d·Δt | the given tuple, or the law's own |
//!
//! The hybrid tuples are the papers' (faithful) ones: their μ (resp. ν) is a hazard, not
//! 1/E[duration | outcome]. [`LeafLaw::true_tuple`] gives the conditional means of the actual law
//! (docs/sbt-math.md §2, §11).

use rand::{Rng, RngExt};

use crate::error::{Result, SbtError};
use crate::kernel::{GeometricRun, KERNEL_MASS_TOLERANCE, Kernel, Pmf, steps_ceil};
use crate::tuple::{Tuple, check_probability, check_rate};

/// The outcome of a leaf or tree.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Outcome {
    /// The leaf returned Success.
    Success,
    /// The leaf returned Failure.
    Failure,
}

/// What the engines need to know about a leaf.
pub trait LeafLaw {
    /// The SBT tuple used by the DTMC engines and by the compositions (Lemma 9.2).
    fn tuple(&self) -> Tuple;

    /// The tuple of conditional means of the actual law (E[duration | S], E[duration | F]).
    /// Equal to [`LeafLaw::tuple`] unless the SBT tuple is not a conditional mean (hybrid laws).
    fn true_tuple(&self) -> Tuple {
        self.tuple()
    }

    /// The leaf's kernel on the grid t_d = d·`dt` (Engine B), started at local time 0.
    ///
    /// Mass after `horizon` steps may be left out of the pmfs (it is kept as
    /// [`Kernel::late_mass`]); engines pass their number of steps K.
    ///
    /// # Errors
    /// When the law cannot be expressed on this grid (a grid law on an incompatible step).
    fn kernel(&self, dt: f64, horizon: usize) -> Result<Kernel>;

    /// Draws one execution: the outcome and its duration in seconds.
    fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> (Outcome, f64);
}

impl<T: LeafLaw + ?Sized> LeafLaw for &T {
    fn tuple(&self) -> Tuple {
        (**self).tuple()
    }
    fn true_tuple(&self) -> Tuple {
        (**self).true_tuple()
    }
    fn kernel(&self, dt: f64, horizon: usize) -> Result<Kernel> {
        (**self).kernel(dt, horizon)
    }
    fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> (Outcome, f64) {
        (**self).sample(rng)
    }
}

/// A uniform draw in [0, 1).
fn uniform<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    rng.random::<f64>()
}

/// An Exp(rate) draw.
fn exponential<R: Rng + ?Sized>(rng: &mut R, rate: f64) -> f64 {
    // 1 − u ∈ (0, 1], so the logarithm is finite.
    -(-uniform(rng)).ln_1p() / rate
}

fn outcome<R: Rng + ?Sized>(rng: &mut R, p_s: f64) -> Outcome {
    if uniform(rng) < p_s {
        Outcome::Success
    } else {
        Outcome::Failure
    }
}

/// Checks a grid step.
fn check_dt(dt: f64) -> Result<()> {
    if dt.is_finite() && dt > 0.0 {
        Ok(())
    } else {
        Err(SbtError::Kernel(format!(
            "dt must be a positive number of seconds, found {dt}"
        )))
    }
}

/// `1 − e^{−x}` for x ≥ 0, accurately.
fn one_minus_exp_neg(x: f64) -> f64 {
    -(-x).exp_m1()
}

/// E[T | T < τ] for T ~ Exp(rate): 1/rate − τ/(e^{rate·τ} − 1).
fn truncated_exponential_mean(rate: f64, tau: f64) -> f64 {
    let x = rate * tau;
    if x < 1e-4 {
        // Series of τ·(1/x − 1/(e^x − 1)) = τ·(1/2 − x/12 + x³/720 − …).
        tau * (0.5 - x / 12.0 + x * x * x / 720.0)
    } else {
        1.0 / rate - tau / x.exp_m1()
    }
}

/// A point mass on the grid, or late mass when beyond the horizon.
fn place(pmf: &mut Pmf, late: &mut f64, d: usize, horizon: usize, p: f64) -> Result<()> {
    if d > horizon {
        *late += p;
        Ok(())
    } else {
        pmf.add_point(d, p)
    }
}

/// The exponential SBT action of Def. 9.7: the outcome is drawn first (S with probability p_s),
/// then the duration is Exp(μ) on success, Exp(ν) on failure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exponential {
    tuple: Tuple,
    mu: Option<f64>,
    nu: Option<f64>,
}

/// Accessors shared by the laws given as (p_s, μ, ν).
macro_rules! rate_accessors {
    () => {
        /// The success probability p_s.
        pub fn p_success(&self) -> f64 {
            self.tuple.p_success()
        }

        /// The rate μ as given (`None` if it was not).
        pub fn mu(&self) -> Option<f64> {
            self.mu
        }

        /// The rate ν as given (`None` if it was not).
        pub fn nu(&self) -> Option<f64> {
            self.nu
        }
    };
}

impl Exponential {
    /// The law (p_s, 1 − p_s, μ, ν). A rate may be `None` when its outcome has probability 0.
    ///
    /// # Errors
    /// [`SbtError::Parameter`] for a probability outside [0, 1] or a missing, non-positive or
    /// non-finite rate.
    pub fn new(p_s: f64, mu: Option<f64>, nu: Option<f64>) -> Result<Self> {
        Ok(Self {
            tuple: Tuple::action(p_s, mu, nu)?,
            mu,
            nu,
        })
    }

    rate_accessors!();
}

impl LeafLaw for Exponential {
    fn tuple(&self) -> Tuple {
        self.tuple
    }

    fn kernel(&self, dt: f64, _horizon: usize) -> Result<Kernel> {
        check_dt(dt)?;
        let mut s = Pmf::zero();
        let mut f = Pmf::zero();
        for (pmf, p, rate) in [
            (&mut s, self.tuple.p_success(), self.tuple.mu()),
            (&mut f, self.tuple.p_failure(), self.tuple.nu()),
        ] {
            if let (true, Some(rate)) = (p > 0.0, rate) {
                // s[d] = p (1 − q) q^{d−1}, d ≥ 1, q = e^{−rate·dt}.
                pmf.add_run(GeometricRun {
                    start: 1,
                    len: None,
                    first: p * one_minus_exp_neg(rate * dt),
                    ratio: (-rate * dt).exp(),
                })?;
            }
        }
        Kernel::new(dt, s, f)
    }

    fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> (Outcome, f64) {
        let o = outcome(rng, self.tuple.p_success());
        let rate = match o {
            Outcome::Success => self.tuple.mu(),
            Outcome::Failure => self.tuple.nu(),
        };
        // A rate is absent only for an outcome of probability 0, which is never drawn.
        (o, rate.map_or(0.0, |r| exponential(rng, r)))
    }
}

/// The deterministic action of Def. 9.8: the outcome is drawn first, then the duration is
/// exactly τ_s = 1/μ or τ_f = 1/ν.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Deterministic {
    tuple: Tuple,
    mu: Option<f64>,
    nu: Option<f64>,
}

impl Deterministic {
    /// The law with success probability `p_s`, success after exactly 1/μ and failure after
    /// exactly 1/ν seconds (Example 9.1: μ := 1/τ_s, ν := 1/τ_f).
    ///
    /// # Errors
    /// As [`Exponential::new`].
    pub fn new(p_s: f64, mu: Option<f64>, nu: Option<f64>) -> Result<Self> {
        Ok(Self {
            tuple: Tuple::action(p_s, mu, nu)?,
            mu,
            nu,
        })
    }

    rate_accessors!();

    /// The law from durations in seconds (`None` allowed for an outcome of probability 0).
    ///
    /// # Errors
    /// As [`Exponential::new`], for the rates 1/τ.
    pub fn from_durations(p_s: f64, tau_s: Option<f64>, tau_f: Option<f64>) -> Result<Self> {
        Self::new(p_s, tau_s.map(|t| 1.0 / t), tau_f.map(|t| 1.0 / t))
    }
}

impl LeafLaw for Deterministic {
    fn tuple(&self) -> Tuple {
        self.tuple
    }

    fn kernel(&self, dt: f64, horizon: usize) -> Result<Kernel> {
        check_dt(dt)?;
        let mut s = Pmf::zero();
        let mut f = Pmf::zero();
        let mut late = 0.0;
        for (pmf, p, tau) in [
            (&mut s, self.tuple.p_success(), self.tuple.mtts()),
            (&mut f, self.tuple.p_failure(), self.tuple.mttf()),
        ] {
            if let (true, Some(tau)) = (p > 0.0, tau) {
                place(pmf, &mut late, steps_ceil(tau, dt), horizon, p)?;
            }
        }
        Kernel::with_late_mass(dt, s, f, late)
    }

    fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> (Outcome, f64) {
        let o = outcome(rng, self.tuple.p_success());
        let t = match o {
            Outcome::Success => self.tuple.mtts(),
            Outcome::Failure => self.tuple.mttf(),
        };
        (o, t.unwrap_or(0.0))
    }
}

/// Kernel of "event at hazard `rate` before the deterministic end `tau`, else the other outcome
/// exactly at `tau`". Returns (pmf of the hazard outcome, pmf of the end outcome, late mass).
fn hazard_until(rate: f64, tau: f64, dt: f64, horizon: usize) -> Result<(Pmf, Pmf, f64)> {
    let d_end = steps_ceil(tau, dt);
    let mut hazard = Pmf::zero();
    let mut end = Pmf::zero();
    let mut late = 0.0;
    let p_end = (-rate * tau).exp();
    if d_end == 0 {
        hazard.add_point(0, one_minus_exp_neg(rate * tau))?;
        end.add_point(0, p_end)?;
        return Ok((hazard, end, late));
    }
    // Full intervals (t_{d−1}, t_d] for d = 1..d_end−1: (1 − q) q^{d−1}.
    let q = (-rate * dt).exp();
    let full = (d_end - 1).min(horizon);
    hazard.add_run(GeometricRun {
        start: 1,
        len: Some(full),
        first: one_minus_exp_neg(rate * dt),
        ratio: q,
    })?;
    // The last interval (t_{d_end−1}, τ].
    let t_last = (d_end - 1) as f64 * dt;
    let p_last = (-rate * t_last).exp() * one_minus_exp_neg(rate * (tau - t_last).max(0.0));
    if d_end > horizon {
        // Everything from t_horizon on is late.
        late += (-rate * horizon as f64 * dt).exp() - p_end;
    } else {
        hazard.add_point(d_end, p_last)?;
    }
    place(&mut end, &mut late, d_end, horizon, p_end)?;
    Ok((hazard, end, late.max(0.0)))
}

/// The hybrid action with a deterministic failure time (Def. 9.9 b), in the consistent form of
/// docs/sbt-math.md §2: success at hazard μ until τ_f = 1/ν, failure exactly at τ_f otherwise, so
/// p_s = 1 − e^{−μτ_f} and p_f = e^{−μτ_f}. This is the 2021 wait action (docs/sbt-math.md §9.1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HybridFailure {
    mu: f64,
    nu: f64,
    tau_f: f64,
}

impl HybridFailure {
    /// The law with success hazard `mu` (1/s) and failure time 1/`nu` (s).
    ///
    /// # Errors
    /// [`SbtError::Parameter`] for a non-positive or non-finite rate.
    pub fn new(mu: f64, nu: f64) -> Result<Self> {
        check_rate("mu", mu)?;
        check_rate("nu", nu)?;
        Ok(Self {
            mu,
            nu,
            tau_f: 1.0 / nu,
        })
    }

    /// The success hazard μ in 1/s.
    pub fn mu(&self) -> f64 {
        self.mu
    }

    /// ν = 1/τ_f in 1/s, as given.
    pub fn nu(&self) -> f64 {
        self.nu
    }

    /// The deterministic failure time τ_f in seconds.
    pub fn tau_f(&self) -> f64 {
        self.tau_f
    }

    /// p_s = 1 − e^{−μτ_f}.
    pub fn p_success(&self) -> f64 {
        one_minus_exp_neg(self.mu * self.tau_f)
    }

    fn probabilities(&self) -> (f64, f64) {
        let p_f = (-self.mu * self.tau_f).exp();
        (1.0 - p_f, p_f)
    }
}

impl LeafLaw for HybridFailure {
    fn tuple(&self) -> Tuple {
        let (p_s, p_f) = self.probabilities();
        Tuple::from_parts(p_s, p_f, Some(1.0 / self.mu), Some(self.tau_f))
    }

    fn true_tuple(&self) -> Tuple {
        let (p_s, p_f) = self.probabilities();
        Tuple::from_parts(
            p_s,
            p_f,
            Some(truncated_exponential_mean(self.mu, self.tau_f)),
            Some(self.tau_f),
        )
    }

    fn kernel(&self, dt: f64, horizon: usize) -> Result<Kernel> {
        check_dt(dt)?;
        let (s, f, late) = hazard_until(self.mu, self.tau_f, dt, horizon)?;
        Kernel::with_late_mass(dt, s, f, late)
    }

    fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> (Outcome, f64) {
        let t = exponential(rng, self.mu);
        if t < self.tau_f {
            (Outcome::Success, t)
        } else {
            (Outcome::Failure, self.tau_f)
        }
    }
}

/// The hybrid action with a deterministic success time (Def. 9.9 a), in the consistent form:
/// failure at hazard ν until τ_s = 1/μ, success exactly at τ_s otherwise, so p_s = e^{−ντ_s}.
/// This is the "move to P0" return of docs/sbt-math.md §9.3.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HybridSuccess {
    mu: f64,
    tau_s: f64,
    nu: f64,
}

impl HybridSuccess {
    /// The law with success time 1/`mu` (s) and failure hazard `nu` (1/s).
    ///
    /// # Errors
    /// [`SbtError::Parameter`] for a non-positive or non-finite rate.
    pub fn new(mu: f64, nu: f64) -> Result<Self> {
        check_rate("mu", mu)?;
        check_rate("nu", nu)?;
        Ok(Self {
            mu,
            tau_s: 1.0 / mu,
            nu,
        })
    }

    /// μ = 1/τ_s in 1/s, as given.
    pub fn mu(&self) -> f64 {
        self.mu
    }

    /// The deterministic success time τ_s in seconds.
    pub fn tau_s(&self) -> f64 {
        self.tau_s
    }

    /// The failure hazard ν in 1/s.
    pub fn nu(&self) -> f64 {
        self.nu
    }

    /// p_s = e^{−ντ_s}.
    pub fn p_success(&self) -> f64 {
        (-self.nu * self.tau_s).exp()
    }

    fn probabilities(&self) -> (f64, f64) {
        let p_s = (-self.nu * self.tau_s).exp();
        (p_s, 1.0 - p_s)
    }
}

impl LeafLaw for HybridSuccess {
    fn tuple(&self) -> Tuple {
        let (p_s, p_f) = self.probabilities();
        Tuple::from_parts(p_s, p_f, Some(self.tau_s), Some(1.0 / self.nu))
    }

    fn true_tuple(&self) -> Tuple {
        let (p_s, p_f) = self.probabilities();
        Tuple::from_parts(
            p_s,
            p_f,
            Some(self.tau_s),
            Some(truncated_exponential_mean(self.nu, self.tau_s)),
        )
    }

    fn kernel(&self, dt: f64, horizon: usize) -> Result<Kernel> {
        check_dt(dt)?;
        let (f, s, late) = hazard_until(self.nu, self.tau_s, dt, horizon)?;
        Kernel::with_late_mass(dt, s, f, late)
    }

    fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> (Outcome, f64) {
        let t = exponential(rng, self.nu);
        if t < self.tau_s {
            (Outcome::Failure, t)
        } else {
            (Outcome::Success, self.tau_s)
        }
    }
}

/// A condition (Assumption 9.2): returns at once, Success with probability p_s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Condition {
    p_s: f64,
}

impl Condition {
    /// A condition that succeeds with probability `p_s`.
    ///
    /// # Errors
    /// [`SbtError::Parameter`] when `p_s` is not a probability.
    pub fn new(p_s: f64) -> Result<Self> {
        check_probability("p_success", p_s)?;
        Ok(Self { p_s })
    }

    /// The success probability.
    pub fn p_success(&self) -> f64 {
        self.p_s
    }
}

impl LeafLaw for Condition {
    fn tuple(&self) -> Tuple {
        Tuple::from_parts(self.p_s, 1.0 - self.p_s, Some(0.0), Some(0.0))
    }

    fn kernel(&self, dt: f64, _horizon: usize) -> Result<Kernel> {
        check_dt(dt)?;
        Kernel::new(dt, Pmf::point(0, self.p_s)?, Pmf::point(0, 1.0 - self.p_s)?)
    }

    fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> (Outcome, f64) {
        (outcome(rng, self.p_s), 0.0)
    }
}

/// A leaf given by its success and failure pmfs on a grid t_d = d·Δt (d = 0 is the start
/// instant): the leaf returns Success exactly at t_d with probability `s[d]` and Failure exactly
/// at t_d with probability `f[d]`.
///
/// This is how the planner gives the true laws of its wait, search and return actions to the
/// schedule engine and to Monte Carlo; the DTMC engines use the leaf's SBT tuple, which is the
/// law's own conditional means unless set with [`GridLaw::with_tuple`].
#[derive(Debug, Clone, PartialEq)]
pub struct GridLaw {
    dt: f64,
    success: Vec<f64>,
    failure: Vec<f64>,
    tuple: Tuple,
    own: Tuple,
    explicit: bool,
    /// Cumulative probabilities over (d, outcome) in the order (0, S), (0, F), (1, S), …
    cumulative: Vec<f64>,
}

impl GridLaw {
    /// A grid law from its pmfs (trailing zeros may differ in length).
    ///
    /// # Errors
    /// [`SbtError::Kernel`] when `dt` is not positive, a value is negative or not finite, or
    /// the total mass differs from 1 by more than 1e-12.
    pub fn from_pmfs(dt: f64, success: Vec<f64>, failure: Vec<f64>) -> Result<Self> {
        check_dt(dt)?;
        for (name, v) in [("success", &success), ("failure", &failure)] {
            if let Some((d, x)) = v
                .iter()
                .enumerate()
                .find(|(_, x)| !(x.is_finite() && **x >= 0.0))
            {
                return Err(SbtError::Kernel(format!(
                    "{name} probability at step {d} must be finite and >= 0, found {x}"
                )));
            }
        }
        let p_s: f64 = success.iter().sum();
        let p_f: f64 = failure.iter().sum();
        if ((p_s + p_f) - 1.0).abs() > KERNEL_MASS_TOLERANCE {
            return Err(SbtError::Kernel(format!(
                "success and failure probabilities must sum to 1 (within \
                 {KERNEL_MASS_TOLERANCE:e}), found {p_s} + {p_f} = {}",
                p_s + p_f
            )));
        }
        let mean = |v: &[f64], p: f64| {
            (p > 0.0).then(|| {
                v.iter()
                    .enumerate()
                    .map(|(d, x)| d as f64 * dt * x)
                    .sum::<f64>()
                    / p
            })
        };
        let own = Tuple::from_parts(
            p_s.min(1.0),
            (1.0 - p_s).max(0.0),
            mean(&success, p_s),
            mean(&failure, p_f),
        );
        let n = success.len().max(failure.len());
        let mut cumulative = Vec::with_capacity(2 * n);
        let mut acc = 0.0;
        for d in 0..n {
            acc += success.get(d).copied().unwrap_or(0.0);
            cumulative.push(acc);
            acc += failure.get(d).copied().unwrap_or(0.0);
            cumulative.push(acc);
        }
        Ok(Self {
            dt,
            success,
            failure,
            tuple: own,
            own,
            explicit: false,
            cumulative,
        })
    }

    /// A grid law from its cumulative distribution functions `P_s(t_d)`, `P_f(t_d)`:
    /// `s[0] = P_s(t_0)` and `s[d] = P_s(t_d) − P_s(t_{d−1})` (decreases below 1e-15 count as 0).
    ///
    /// # Errors
    /// [`SbtError::Kernel`] when a CDF decreases, or as [`GridLaw::from_pmfs`].
    pub fn from_cdfs(dt: f64, success_cdf: &[f64], failure_cdf: &[f64]) -> Result<Self> {
        let diff = |name: &str, cdf: &[f64]| -> Result<Vec<f64>> {
            let mut out = Vec::with_capacity(cdf.len());
            let mut prev = 0.0;
            for (d, &c) in cdf.iter().enumerate() {
                let p = c - prev;
                if !(p.is_finite() && p >= -1e-15) {
                    return Err(SbtError::Kernel(format!(
                        "{name} CDF must be finite and non-decreasing from 0, found {c} at step \
                         {d} after {prev}"
                    )));
                }
                out.push(p.max(0.0));
                prev = c;
            }
            Ok(out)
        };
        Self::from_pmfs(
            dt,
            diff("success", success_cdf)?,
            diff("failure", failure_cdf)?,
        )
    }

    /// Sets the SBT tuple used by the DTMC engines and compositions (e.g. the paper's faithful
    /// tuple of a wait or search action), instead of the law's own conditional means.
    #[must_use]
    pub fn with_tuple(mut self, tuple: Tuple) -> Self {
        self.tuple = tuple;
        self.explicit = true;
        self
    }

    /// Whether the SBT tuple was set with [`GridLaw::with_tuple`].
    pub fn has_explicit_tuple(&self) -> bool {
        self.explicit
    }

    /// The SBT tuple of the law itself: its probabilities and conditional mean times.
    pub fn own_tuple(&self) -> Tuple {
        self.own
    }

    /// The grid step in seconds.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The success pmf.
    pub fn success(&self) -> &[f64] {
        &self.success
    }

    /// The failure pmf.
    pub fn failure(&self) -> &[f64] {
        &self.failure
    }
}

impl LeafLaw for GridLaw {
    fn tuple(&self) -> Tuple {
        self.tuple
    }

    fn true_tuple(&self) -> Tuple {
        self.own
    }

    fn kernel(&self, dt: f64, horizon: usize) -> Result<Kernel> {
        check_dt(dt)?;
        let ratio = self.dt / dt;
        let m = ratio.round();
        if !(m >= 1.0 && (ratio - m).abs() <= 1e-9 * m) {
            return Err(SbtError::Kernel(format!(
                "a leaf given on a grid of {} s cannot be analysed on a grid of {dt} s (the \
                 analysis step must divide the leaf's step)",
                self.dt
            )));
        }
        if m > horizon.max(1) as f64 {
            // Every step of the leaf lands after the horizon, except d = 0.
            let mut s = Pmf::zero();
            let mut f = Pmf::zero();
            s.add_point(0, self.success.first().copied().unwrap_or(0.0))?;
            f.add_point(0, self.failure.first().copied().unwrap_or(0.0))?;
            let late = (1.0 - s.mass() - f.mass()).max(0.0);
            return Kernel::with_late_mass(dt, s, f, late);
        }
        let m = m as usize;
        let mut s = Pmf::zero();
        let mut f = Pmf::zero();
        let mut late = 0.0;
        for (pmf, v) in [(&mut s, &self.success), (&mut f, &self.failure)] {
            for (d, &p) in v.iter().enumerate() {
                if p > 0.0 {
                    place(pmf, &mut late, d * m, horizon, p)?;
                }
            }
        }
        Kernel::with_late_mass(dt, s, f, late)
    }

    fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> (Outcome, f64) {
        let total = self.cumulative.last().copied().unwrap_or(1.0);
        let x = uniform(rng) * total;
        let i = self
            .cumulative
            .partition_point(|&c| c <= x)
            .min(self.cumulative.len().saturating_sub(1));
        let o = if i % 2 == 0 {
            Outcome::Success
        } else {
            Outcome::Failure
        };
        (o, (i / 2) as f64 * self.dt)
    }
}

/// Any of the built-in leaf laws.
#[derive(Debug, Clone, PartialEq)]
pub enum Law {
    /// [`Exponential`].
    Exponential(Exponential),
    /// [`Deterministic`].
    Deterministic(Deterministic),
    /// [`HybridSuccess`].
    HybridSuccess(HybridSuccess),
    /// [`HybridFailure`].
    HybridFailure(HybridFailure),
    /// [`Condition`].
    Condition(Condition),
    /// [`GridLaw`].
    Grid(GridLaw),
}

macro_rules! dispatch {
    ($self:expr, $l:ident => $e:expr) => {
        match $self {
            Law::Exponential($l) => $e,
            Law::Deterministic($l) => $e,
            Law::HybridSuccess($l) => $e,
            Law::HybridFailure($l) => $e,
            Law::Condition($l) => $e,
            Law::Grid($l) => $e,
        }
    };
}

impl LeafLaw for Law {
    fn tuple(&self) -> Tuple {
        dispatch!(self, l => l.tuple())
    }
    fn true_tuple(&self) -> Tuple {
        dispatch!(self, l => l.true_tuple())
    }
    fn kernel(&self, dt: f64, horizon: usize) -> Result<Kernel> {
        dispatch!(self, l => l.kernel(dt, horizon))
    }
    fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> (Outcome, f64) {
        dispatch!(self, l => l.sample(rng))
    }
}

impl Law {
    /// Whether the law is a condition.
    pub fn is_condition(&self) -> bool {
        matches!(self, Law::Condition(_))
    }
}

impl From<Exponential> for Law {
    fn from(l: Exponential) -> Self {
        Law::Exponential(l)
    }
}
impl From<Deterministic> for Law {
    fn from(l: Deterministic) -> Self {
        Law::Deterministic(l)
    }
}
impl From<HybridSuccess> for Law {
    fn from(l: HybridSuccess) -> Self {
        Law::HybridSuccess(l)
    }
}
impl From<HybridFailure> for Law {
    fn from(l: HybridFailure) -> Self {
        Law::HybridFailure(l)
    }
}
impl From<Condition> for Law {
    fn from(l: Condition) -> Self {
        Law::Condition(l)
    }
}
impl From<GridLaw> for Law {
    fn from(l: GridLaw) -> Self {
        Law::Grid(l)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn laws() -> Vec<Law> {
        vec![
            Exponential::new(0.7, Some(0.2), Some(0.9)).unwrap().into(),
            Deterministic::new(0.4, Some(0.3), Some(0.125))
                .unwrap()
                .into(),
            HybridFailure::new(0.05, 1.0 / 7.3).unwrap().into(),
            HybridSuccess::new(1.0 / 12.5, 0.01).unwrap().into(),
            Condition::new(0.25).unwrap().into(),
            GridLaw::from_pmfs(0.5, vec![0.1, 0.2], vec![0.0, 0.3, 0.4])
                .unwrap()
                .into(),
        ]
    }

    #[test]
    fn kernels_carry_all_the_mass_and_the_tuple_probability() {
        for law in laws() {
            for (dt, horizon) in [(0.5, 1000), (0.25, 1000), (0.25, 5)] {
                let k = law.kernel(dt, horizon).unwrap();
                let total = k.success().mass() + k.failure().mass() + k.late_mass();
                assert!((total - 1.0).abs() < 1e-12, "{law:?} dt {dt}: {total}");
                if k.late_mass() == 0.0 && k.success().is_finite_support() {
                    let p = law.true_tuple().p_success();
                    assert!((k.success().mass() - p).abs() < 1e-12, "{law:?}");
                }
            }
        }
    }

    #[test]
    fn hybrid_failure_kernel_splits_the_last_interval() {
        // τ_f = 7.3 s on a 1 s grid: success hazard on (0, 7.3], failure at step 8.
        let h = HybridFailure::new(0.05, 1.0 / 7.3).unwrap();
        let k = h.kernel(1.0, 100).unwrap();
        let s = k.success().to_dense(10);
        for (d, &sd) in s.iter().enumerate().take(8).skip(1) {
            let want = (-0.05 * (d - 1) as f64).exp() - (-0.05 * d as f64).exp();
            assert!((sd - want).abs() < 1e-15, "s[{d}]");
        }
        let last = (-0.05 * 7.0_f64).exp() - (-0.05 * 7.3_f64).exp();
        assert!((s[8] - last).abs() < 1e-15);
        assert_eq!(s[9], 0.0);
        assert!((k.failure().value(8) - (-0.05 * 7.3_f64).exp()).abs() < 1e-15);
    }

    #[test]
    fn truncated_exponential_mean_is_continuous_at_the_series_switch() {
        let tau: f64 = 10.0;
        // The series just below the switch agrees with the closed form evaluated there.
        let rate: f64 = 0.999e-5;
        let direct = 1.0 / rate - tau / (rate * tau).exp_m1();
        assert!((truncated_exponential_mean(rate, tau) - direct).abs() < 1e-9);
        assert!((truncated_exponential_mean(rate, tau) - tau / 2.0).abs() < 1e-3);
        // Large rates: E[T | T < τ] → 1/rate.
        assert!((truncated_exponential_mean(100.0, 10.0) - 0.01).abs() < 1e-15);
    }

    #[test]
    fn grid_law_from_cdfs_and_sampling() {
        let g = GridLaw::from_cdfs(1.0, &[0.0, 0.2, 0.5], &[0.1, 0.1, 0.5]).unwrap();
        assert!((g.success()[2] - 0.3).abs() < 1e-15 && g.success()[0] == 0.0);
        assert!((g.failure()[2] - 0.4).abs() < 1e-15 && g.failure()[0] == 0.1);
        assert!(GridLaw::from_cdfs(1.0, &[0.3, 0.2], &[0.5, 0.5]).is_err());
        assert!(GridLaw::from_pmfs(1.0, vec![0.5], vec![0.4]).is_err());
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let n = 20_000;
        let mut counts = [0_u32; 6];
        for _ in 0..n {
            let (o, t) = g.sample(&mut rng);
            let i = 2 * t as usize + usize::from(o == Outcome::Failure);
            counts[i] += 1;
        }
        let pmf = [0.0, 0.1, 0.2, 0.0, 0.3, 0.4];
        for (c, p) in counts.iter().zip(pmf) {
            let f = f64::from(*c) / f64::from(n);
            assert!((f - p).abs() < 0.015, "{counts:?}");
        }
    }

    #[test]
    fn grid_law_rejects_incompatible_grids() {
        let g = GridLaw::from_pmfs(1.0, vec![0.0, 1.0], vec![]).unwrap();
        assert!(g.kernel(0.25, 10).is_ok());
        assert!(g.kernel(0.3, 10).is_err());
        assert!(g.kernel(2.0, 10).is_err());
    }
}
