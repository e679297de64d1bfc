//! Seed derivation and the few distributions the demo world needs.
//!
//! Every random stream of the world is its own ChaCha8 generator seeded from `(seed, labels…)`
//! through [`sub_seed`], so that no output depends on the order in which independent parts are
//! generated (or on threads).

use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Stream label of the building layout.
pub(crate) const STREAM_LAYOUT: u64 = 0x4c41_594f_5554;
/// Stream label of the people of a day of the patrol.
pub(crate) const STREAM_PEOPLE: u64 = 0x5045_4f50_4c45;
/// Stream label of the robot's decisions.
pub(crate) const STREAM_PATROL: u64 = 0x5041_5452_4f4c;
/// Stream label of the robot's perception.
pub(crate) const STREAM_PERCEPTION: u64 = 0x5045_5243_4550;
/// Stream label of the Monte Carlo estimate of the truth rates.
pub(crate) const STREAM_RATES: u64 = 0x5241_5445_5321;

/// SplitMix64 finaliser: a bijective mix of 64 bits.
pub(crate) fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A seed derived from a base seed and a list of labels (stream, day, index, ...).
pub(crate) fn sub_seed(seed: u64, labels: &[u64]) -> u64 {
    labels
        .iter()
        .fold(splitmix(seed), |acc, &l| splitmix(splitmix(acc) ^ l))
}

/// A generator for the stream `(seed, labels…)`.
pub(crate) fn sub_rng(seed: u64, labels: &[u64]) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(sub_seed(seed, labels))
}

/// A signed day index as a label.
pub(crate) fn day_label(day: i64) -> u64 {
    day as u64
}

/// Uniform in [0, 1).
pub(crate) fn unit<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    rng.random::<f64>()
}

/// Uniform in [lo, hi) (`lo` when the interval is empty).
pub(crate) fn uniform<R: Rng + ?Sized>(rng: &mut R, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * unit(rng)
}

/// Standard normal (Box–Muller, one value per call).
pub(crate) fn normal<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    // 1 - u lies in (0, 1], so the logarithm is finite.
    let u1 = 1.0 - unit(rng);
    let u2 = unit(rng);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Exponential with mean 1.
pub(crate) fn exp1<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    -(1.0 - unit(rng)).ln()
}

/// Whether an event of probability `p` happens (p is clamped to [0, 1]).
pub(crate) fn chance<R: Rng + ?Sized>(rng: &mut R, p: f64) -> bool {
    unit(rng) < p
}

/// An index drawn from cumulative weights (the last entry is the total).
pub(crate) fn pick_cumulative(cumulative: &[f64], u: f64) -> usize {
    let total = cumulative.last().copied().unwrap_or(0.0);
    let target = u * total;
    cumulative
        .iter()
        .position(|&c| target < c)
        .unwrap_or(cumulative.len().saturating_sub(1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sub_seeds_differ_and_repeat() {
        assert_eq!(sub_seed(1, &[2, 3]), sub_seed(1, &[2, 3]));
        assert_ne!(sub_seed(1, &[2, 3]), sub_seed(1, &[3, 2]));
        assert_ne!(sub_seed(1, &[2]), sub_seed(2, &[2]));
        assert_ne!(sub_seed(0, &[]), sub_seed(0, &[0]));
    }

    #[test]
    fn normal_and_exp_moments() {
        let mut rng = sub_rng(7, &[1]);
        let n = 20_000;
        let xs: Vec<f64> = (0..n).map(|_| normal(&mut rng)).collect();
        let mean = xs.iter().sum::<f64>() / f64::from(n);
        let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / f64::from(n);
        assert!(mean.abs() < 0.03, "mean {mean}");
        assert!((var - 1.0).abs() < 0.05, "variance {var}");
        let es: f64 = (0..n).map(|_| exp1(&mut rng)).sum::<f64>() / f64::from(n);
        assert!((es - 1.0).abs() < 0.03, "exp mean {es}");
    }

    #[test]
    fn cumulative_pick() {
        let c = [1.0, 1.0, 4.0];
        assert_eq!(pick_cumulative(&c, 0.0), 0);
        assert_eq!(pick_cumulative(&c, 0.24), 0);
        assert_eq!(pick_cumulative(&c, 0.25), 2);
        assert_eq!(pick_cumulative(&c, 0.999), 2);
    }
}
