//! Monte Carlo: sampled executions of the leaf laws on a [`Flat`] graph.
//!
//! Run `i` draws from `ChaCha8Rng::seed_from_u64(seed)` on stream `i`
//! ([`ChaCha8Rng::set_stream`]), so every run's randomness depends only on `(seed, i)` and the
//! results never depend on how runs are split or ordered.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::curves::{Curves, TimeGrid};
use crate::error::{Result, SbtError};
use crate::law::{LeafLaw, Outcome};
use crate::tree::{Flat, Port};

/// Options of a Monte Carlo run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct MonteCarloOptions {
    /// Number of sampled executions (default: 100 000).
    pub runs: usize,
    /// Seed (default: 1).
    pub seed: u64,
}

impl Default for MonteCarloOptions {
    fn default() -> Self {
        Self {
            runs: 100_000,
            seed: 1,
        }
    }
}

/// The result of a Monte Carlo run: empirical curves with standard errors, and estimates of
/// the outcome probabilities and conditional mean times.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MonteCarlo {
    /// Empirical p_s,T(t_k) and p_f,T(t_k) (fraction of runs finished by t_k with each outcome).
    pub curves: Curves,
    /// Standard error √(p(1−p)/N) of each success value.
    pub se_success: Vec<f64>,
    /// Standard error of each failure value.
    pub se_failure: Vec<f64>,
    /// The options used.
    pub options: MonteCarloOptions,
    /// Number of runs that returned Success.
    pub successes: usize,
    /// Estimated probability of eventual success.
    pub p_success: f64,
    /// Its standard error.
    pub p_success_se: f64,
    /// Mean duration of the successful runs (seconds), `None` without any.
    pub mtts: Option<f64>,
    /// Its standard error, `None` with fewer than two successful runs.
    pub mtts_se: Option<f64>,
    /// Mean duration of the failed runs (seconds), `None` without any.
    pub mttf: Option<f64>,
    /// Its standard error, `None` with fewer than two failed runs.
    pub mttf_se: Option<f64>,
}

/// One sampled execution of `flat`: the root's outcome and the time it took.
pub fn sample_run<L: LeafLaw, R: Rng + ?Sized>(flat: &Flat<L>, rng: &mut R) -> (Outcome, f64) {
    let mut t = 0.0;
    let mut port = flat.entry();
    loop {
        match port {
            Port::Success => return (Outcome::Success, t),
            Port::Failure => return (Outcome::Failure, t),
            Port::Leaf(h) => {
                let leaf = &flat.leaves()[h];
                let (o, d) = leaf.leaf.sample(rng);
                t += d;
                port = match o {
                    Outcome::Success => leaf.on_success,
                    Outcome::Failure => leaf.on_failure,
                };
            }
        }
    }
}

/// Mean and standard error of a sum and sum of squares over `n` samples.
fn mean_se(n: usize, sum: f64, sum_sq: f64) -> (Option<f64>, Option<f64>) {
    if n == 0 {
        return (None, None);
    }
    let nf = n as f64;
    let mean = sum / nf;
    if n < 2 {
        return (Some(mean), None);
    }
    let var = ((sum_sq - nf * mean * mean) / (nf - 1.0)).max(0.0);
    (Some(mean), Some((var / nf).sqrt()))
}

/// Samples `options.runs` executions of `flat` and summarises them on `grid`.
///
/// # Errors
/// [`SbtError::Option`] when `runs` is 0, or a post-check error of the curves.
pub fn monte_carlo<L: LeafLaw>(
    flat: &Flat<L>,
    grid: &TimeGrid,
    options: MonteCarloOptions,
) -> Result<MonteCarlo> {
    if options.runs == 0 {
        return Err(SbtError::Option(
            "monte carlo needs at least one run".to_owned(),
        ));
    }
    let k1 = grid.steps() + 1;
    let dt = grid.dt();
    let mut hist_s = vec![0_u64; k1];
    let mut hist_f = vec![0_u64; k1];
    let (mut ns, mut nf) = (0_usize, 0_usize);
    let (mut sum_s, mut sq_s, mut sum_f, mut sq_f) = (0.0, 0.0, 0.0, 0.0);
    let base = ChaCha8Rng::seed_from_u64(options.seed);
    for i in 0..options.runs {
        let mut rng = base.clone();
        rng.set_stream(i as u64);
        let (o, t) = sample_run(flat, &mut rng);
        // The first grid index k with t_k ≥ t.
        let mut k = (t / dt).ceil();
        if k >= 1.0 && (k - 1.0) * dt >= t {
            k -= 1.0;
        } else if k * dt < t {
            k += 1.0;
        }
        let k = k as usize;
        let (hist, n, sum, sq) = match o {
            Outcome::Success => (&mut hist_s, &mut ns, &mut sum_s, &mut sq_s),
            Outcome::Failure => (&mut hist_f, &mut nf, &mut sum_f, &mut sq_f),
        };
        if k < k1 {
            hist[k] += 1;
        }
        *n += 1;
        *sum += t;
        *sq += t * t;
    }
    let runs = options.runs as f64;
    let cdf = |h: &[u64]| {
        let mut acc = 0_u64;
        h.iter()
            .map(|&c| {
                acc += c;
                acc as f64 / runs
            })
            .collect::<Vec<_>>()
    };
    let se = |p: &[f64]| {
        p.iter()
            .map(|&p| (p * (1.0 - p) / runs).sqrt())
            .collect::<Vec<_>>()
    };
    let cs = cdf(&hist_s);
    let cf = cdf(&hist_f);
    let (se_success, se_failure) = (se(&cs), se(&cf));
    let p_success = ns as f64 / runs;
    let (mtts, mtts_se) = mean_se(ns, sum_s, sq_s);
    let (mttf, mttf_se) = mean_se(nf, sum_f, sq_f);
    Ok(MonteCarlo {
        curves: Curves::new(*grid, cs, cf)?,
        se_success,
        se_failure,
        options,
        successes: ns,
        p_success,
        p_success_se: (p_success * (1.0 - p_success) / runs).sqrt(),
        mtts,
        mtts_se,
        mttf,
        mttf_se,
    })
}
