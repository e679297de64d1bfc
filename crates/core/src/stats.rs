//! Small descriptive statistics used by the evaluation and trial reports: summaries and
//! quantiles, Spearman correlation, binomial (Wilson score) intervals, the Brier score and
//! reliability-diagram bins.

use serde::Serialize;

/// The `q`-quantile (0 ≤ q ≤ 1) of sorted data by linear interpolation between order
/// statistics (the "type 7" definition of R and NumPy's default). `None` for no data.
pub fn quantile_sorted(sorted: &[f64], q: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let h = (sorted.len() - 1) as f64 * q.clamp(0.0, 1.0);
    let lo = h.floor() as usize;
    let hi = h.ceil() as usize;
    Some(sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo]))
}

/// Summary of a sample: count, mean, standard deviation (n − 1), quartiles, extremes, and the
/// box-plot whiskers (the most extreme data within 1.5 IQR of the quartiles).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Summary {
    /// Number of values.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (0 for n < 2).
    pub std: f64,
    /// Smallest value.
    pub min: f64,
    /// First quartile.
    pub q1: f64,
    /// Median.
    pub median: f64,
    /// Third quartile.
    pub q3: f64,
    /// Largest value.
    pub max: f64,
    /// Lower whisker.
    pub whisker_low: f64,
    /// Upper whisker.
    pub whisker_high: f64,
}

impl Summary {
    /// The summary of `values` (NaN values are ignored); `None` when there are none.
    pub fn of(values: &[f64]) -> Option<Self> {
        let mut v: Vec<f64> = values.iter().copied().filter(|x| !x.is_nan()).collect();
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        let n = v.len();
        let mean = v.iter().sum::<f64>() / n as f64;
        let std = if n > 1 {
            (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        let q1 = quantile_sorted(&v, 0.25)?;
        let median = quantile_sorted(&v, 0.5)?;
        let q3 = quantile_sorted(&v, 0.75)?;
        let iqr = q3 - q1;
        let whisker_low = v
            .iter()
            .copied()
            .find(|&x| x >= q1 - 1.5 * iqr)
            .unwrap_or(v[0]);
        let whisker_high = v
            .iter()
            .rev()
            .copied()
            .find(|&x| x <= q3 + 1.5 * iqr)
            .unwrap_or(v[n - 1]);
        Some(Self {
            n,
            mean,
            std,
            min: v[0],
            q1,
            median,
            q3,
            max: v[n - 1],
            whisker_low,
            whisker_high,
        })
    }
}

/// Spearman's rank correlation of two equally long samples (average ranks for ties); `None`
/// when shorter than 2 or when either sample is constant.
pub fn spearman(a: &[f64], b: &[f64]) -> Option<f64> {
    if a.len() != b.len() || a.len() < 2 {
        return None;
    }
    let ra = ranks(a);
    let rb = ranks(b);
    pearson(&ra, &rb)
}

fn ranks(v: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&i, &j| v[i].total_cmp(&v[j]));
    let mut r = vec![0.0; v.len()];
    let mut k = 0;
    while k < idx.len() {
        let mut m = k;
        while m + 1 < idx.len() && v[idx[m + 1]] == v[idx[k]] {
            m += 1;
        }
        let avg = (k + m) as f64 / 2.0 + 1.0;
        for &i in &idx[k..=m] {
            r[i] = avg;
        }
        k = m + 1;
    }
    r
}

fn pearson(a: &[f64], b: &[f64]) -> Option<f64> {
    let n = a.len() as f64;
    let ma = a.iter().sum::<f64>() / n;
    let mb = b.iter().sum::<f64>() / n;
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    (saa > 0.0 && sbb > 0.0).then(|| sab / (saa * sbb).sqrt())
}

/// The standard normal quantile z with P(|Z| ≤ z) = 0.95 (two-sided 95 %).
pub const Z_95: f64 = 1.959_963_984_540_054;

/// The standard normal quantile z with P(|Z| ≤ z) = 0.99 (two-sided 99 %).
pub const Z_99: f64 = 2.575_829_303_548_900_4;

/// A closed interval `[lo, hi]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Interval {
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
}

impl Interval {
    /// Whether `v` lies in `[lo, hi]`.
    pub fn contains(&self, v: f64) -> bool {
        self.lo <= v && v <= self.hi
    }
}

/// The Wilson score interval of a binomial proportion: `successes` of `n` trials, two-sided
/// with normal quantile `z` ([`Z_95`], [`Z_99`]); without continuity correction (R's
/// `prop.test(k, n, correct = FALSE)`, Newcombe 1998 method 3). It stays inside [0, 1] and is
/// not degenerate at 0 or n successes. `None` when `n = 0` or `successes > n`.
pub fn wilson_interval(successes: usize, n: usize, z: f64) -> Option<Interval> {
    if n == 0 || successes > n {
        return None;
    }
    let n_f = n as f64;
    let p = successes as f64 / n_f;
    let z2 = z * z;
    let d = 1.0 + z2 / n_f;
    let centre = (p + z2 / (2.0 * n_f)) / d;
    let half = z * (p * (1.0 - p) / n_f + z2 / (4.0 * n_f * n_f)).sqrt() / d;
    // The ends are exactly 0 and 1 at 0 and n successes (not a rounding error away).
    let lo = if successes == 0 { 0.0 } else { centre - half };
    let hi = if successes == n { 1.0 } else { centre + half };
    Some(Interval {
        lo: lo.clamp(0.0, 1.0),
        hi: hi.clamp(0.0, 1.0),
    })
}

/// The Brier score of probability forecasts against binary outcomes: the mean of
/// (p − o)² with o = 1 for an outcome that happened. `None` for no forecasts or unequal
/// lengths.
pub fn brier_score(forecasts: &[f64], outcomes: &[bool]) -> Option<f64> {
    if forecasts.is_empty() || forecasts.len() != outcomes.len() {
        return None;
    }
    let sum: f64 = forecasts
        .iter()
        .zip(outcomes)
        .map(|(&p, &o)| (p - f64::from(u8::from(o))).powi(2))
        .sum();
    Some(sum / forecasts.len() as f64)
}

/// One bin of the reliability diagram.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReliabilityBin {
    /// Bin index (0-based).
    pub index: usize,
    /// Lower end of the bin (included).
    pub lo: f64,
    /// Upper end of the bin (excluded, except for the last bin, which includes 1).
    pub hi: f64,
    /// Number of runs in the bin.
    pub runs: usize,
    /// Mean forecast of the bin's runs.
    pub mean_forecast: f64,
    /// Runs whose outcome happened.
    pub realised: usize,
    /// `realised / runs`.
    pub share: f64,
    /// 95 % Wilson score interval of the share.
    pub ci95: Interval,
}

/// The bin of forecast `f` (clamped to [0, 1]) among `bins` ≥ 1 equal bins of
/// [`reliability_bins`]: ⌊f · bins⌋, with 1 in the last bin.
pub fn reliability_bin_index(f: f64, bins: usize) -> usize {
    ((f.clamp(0.0, 1.0) * bins as f64).floor() as usize).min(bins.max(1) - 1)
}

/// The reliability diagram of probability `forecasts` against `outcomes`: `bins` equal bins
/// on [0, 1] (a forecast f falls in bin ⌊f · bins⌋, 1 in the last), each with its number of
/// forecasts, their mean, the realised share and its 95 % Wilson interval; empty bins are left
/// out. Forecasts outside [0, 1] are clamped; NaN forecasts are skipped.
///
/// # Panics
/// If `forecasts` and `outcomes` differ in length.
pub fn reliability_bins(forecasts: &[f64], outcomes: &[bool], bins: usize) -> Vec<ReliabilityBin> {
    assert_eq!(forecasts.len(), outcomes.len(), "one outcome per forecast");
    let bins = bins.max(1);
    let mut sums = vec![(0usize, 0.0f64, 0usize); bins];
    for (&f, &o) in forecasts.iter().zip(outcomes) {
        if f.is_nan() {
            continue;
        }
        let f = f.clamp(0.0, 1.0);
        let k = reliability_bin_index(f, bins);
        sums[k].0 += 1;
        sums[k].1 += f;
        sums[k].2 += usize::from(o);
    }
    sums.iter()
        .enumerate()
        .filter(|(_, s)| s.0 > 0)
        .map(|(k, &(n, sum, realised))| ReliabilityBin {
            index: k,
            lo: k as f64 / bins as f64,
            hi: (k + 1) as f64 / bins as f64,
            runs: n,
            mean_forecast: sum / n as f64,
            realised,
            share: realised as f64 / n as f64,
            ci95: wilson_interval(realised, n, Z_95).expect("a non-empty bin"),
        })
        .collect()
}

/// The 97.5 % quantile of Student's t distribution with `df` ≥ 1 degrees of freedom (the
/// half-width factor of a two-sided 95 % interval): tabulated to three decimals up to 30, and
/// beyond by the Cornish–Fisher expansion in 1/df (within 10⁻⁵ there).
///
/// # Panics
/// If `df` is 0.
pub fn student_t_975(df: usize) -> f64 {
    const TABLE: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    assert!(df >= 1, "Student's t needs at least one degree of freedom");
    if df <= TABLE.len() {
        return TABLE[df - 1];
    }
    let (z, v) = (Z_95, df as f64);
    let (z3, z5, z7) = (z.powi(3), z.powi(5), z.powi(7));
    z + (z3 + z) / (4.0 * v)
        + (5.0 * z5 + 16.0 * z3 + 3.0 * z) / (96.0 * v * v)
        + (3.0 * z7 + 19.0 * z5 + 17.0 * z3 - 15.0 * z) / (384.0 * v * v * v)
}

/// A mean with a 95 % interval that takes the values of one cluster as correlated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClusteredMean {
    /// The mean of all values.
    pub mean: f64,
    /// Its cluster-robust standard error.
    pub se: f64,
    /// Number of distinct clusters.
    pub clusters: usize,
    /// mean ± t(clusters − 1) · se.
    pub ci95: Interval,
}

/// The mean of `values` with a cluster-robust (CR1 sandwich) standard error, values with the
/// same `cluster` id counted as one correlated group:
/// se² = C/(C − 1) · Σ_c (Σ_{i∈c} (x_i − x̄))² / n², and the interval x̄ ± t_{C−1} · se.
/// With every value its own cluster this is the usual s/√n; copies of a value within its
/// cluster change nothing. `None` with fewer than two clusters (no spread between them).
///
/// # Panics
/// If the slices differ in length.
pub fn clustered_mean(values: &[f64], cluster: &[usize]) -> Option<ClusteredMean> {
    assert_eq!(values.len(), cluster.len(), "one cluster id per value");
    let n = values.len();
    if n == 0 {
        return None;
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    let mut sums: std::collections::BTreeMap<usize, f64> = std::collections::BTreeMap::new();
    for (&x, &c) in values.iter().zip(cluster) {
        *sums.entry(c).or_insert(0.0) += x - mean;
    }
    let c = sums.len();
    if c < 2 {
        return None;
    }
    let ss: f64 = sums.values().map(|s| s * s).sum();
    let se = (c as f64 / (c as f64 - 1.0) * ss).sqrt() / n as f64;
    let half = student_t_975(c - 1) * se;
    Some(ClusteredMean {
        mean,
        se,
        clusters: c,
        ci95: Interval {
            lo: mean - half,
            hi: mean + half,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quartiles_match_numpy() {
        // numpy.percentile([1, 2, 3, 4, 10], [25, 50, 75]) = [2, 3, 4].
        let s = Summary::of(&[10.0, 2.0, 4.0, 1.0, 3.0]).unwrap();
        assert_eq!((s.q1, s.median, s.q3), (2.0, 3.0, 4.0));
        assert_eq!((s.min, s.max, s.n), (1.0, 10.0, 5));
        // IQR 2: the upper whisker stops at 4 (10 > 4 + 3 is an outlier).
        assert_eq!((s.whisker_low, s.whisker_high), (1.0, 4.0));
        assert!((s.mean - 4.0).abs() < 1e-12);
        assert!((s.std - 12.5f64.sqrt()).abs() < 1e-12);
        // Interpolation: [1, 2, 3, 4] → q1 = 1.75.
        let t = Summary::of(&[1.0, 2.0, 3.0, 4.0]).unwrap();
        assert_eq!((t.q1, t.median, t.q3), (1.75, 2.5, 3.25));
        assert!(Summary::of(&[]).is_none());
        assert!(Summary::of(&[f64::NAN]).is_none());
    }

    #[test]
    fn spearman_rank_correlation() {
        let a = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert!((spearman(&a, &[2.0, 4.0, 6.0, 8.0, 100.0]).unwrap() - 1.0).abs() < 1e-12);
        assert!((spearman(&a, &[5.0, 4.0, 3.0, 2.0, 1.0]).unwrap() + 1.0).abs() < 1e-12);
        // With ties: scipy.stats.spearmanr([1,2,2,3], [1,3,2,4]) = 0.9486832980505138.
        let r = spearman(&[1.0, 2.0, 2.0, 3.0], &[1.0, 3.0, 2.0, 4.0]).unwrap();
        assert!((r - 0.948_683_298_050_513_8).abs() < 1e-12);
        assert!(spearman(&[1.0, 1.0], &[1.0, 2.0]).is_none());
    }

    #[test]
    fn wilson_intervals_match_published_values() {
        // Newcombe (1998), Statistics in Medicine 17, Table I, method 3 (Wilson score without
        // continuity correction), 95 %, four decimals.
        for (k, n, lo, hi) in [
            (81, 263, 0.2553, 0.3662),
            (15, 148, 0.0624, 0.1605),
            (0, 20, 0.0, 0.1611),
            (1, 29, 0.0061, 0.1718),
        ] {
            let i = wilson_interval(k, n, Z_95).unwrap();
            assert!(
                (i.lo - lo).abs() < 5e-5 && (i.hi - hi).abs() < 5e-5,
                "{k}/{n}: {i:?}"
            );
        }
        // R: prop.test(7, 10, correct = FALSE)$conf.int = 0.3967781 0.8922087.
        let i = wilson_interval(7, 10, Z_95).unwrap();
        assert!((i.lo - 0.396_778_1).abs() < 1e-7 && (i.hi - 0.892_208_7).abs() < 1e-7);
        // 99 %: prop.test(7, 10, conf.level = 0.99, correct = FALSE) = 0.3200247 0.9204337.
        let i = wilson_interval(7, 10, Z_99).unwrap();
        assert!((i.lo - 0.320_024_7).abs() < 1e-7 && (i.hi - 0.920_433_7).abs() < 1e-7);
        assert!(i.contains(0.7) && !i.contains(0.95));
        // The ends at 0 and n successes are exact.
        assert_eq!(wilson_interval(10, 10, Z_95).unwrap().hi, 1.0);
        assert_eq!(wilson_interval(0, 10, Z_99).unwrap().lo, 0.0);
        assert!(wilson_interval(0, 0, Z_95).is_none());
        assert!(wilson_interval(3, 2, Z_95).is_none());
    }

    #[test]
    fn brier_score_by_hand() {
        // (0.9 − 1)² + (0.2 − 0)² + (0.5 − 1)² = 0.01 + 0.04 + 0.25 = 0.30, mean 0.1.
        let b = brier_score(&[0.9, 0.2, 0.5], &[true, false, true]).unwrap();
        assert!((b - 0.1).abs() < 1e-15);
        assert_eq!(brier_score(&[1.0, 0.0], &[true, false]), Some(0.0));
        assert!(brier_score(&[], &[]).is_none());
        assert!(brier_score(&[0.5], &[true, false]).is_none());
    }

    #[test]
    fn student_t_quantiles() {
        assert_eq!(student_t_975(1), 12.706);
        assert_eq!(student_t_975(10), 2.228);
        // Tables: t(0.975; 40) = 2.0211, t(0.975; 100) = 1.9840, t(0.975; 1000) = 1.9623.
        assert!((student_t_975(40) - 2.0211).abs() < 1e-4);
        assert!((student_t_975(100) - 1.9840).abs() < 1e-4);
        assert!((student_t_975(1000) - 1.9623).abs() < 1e-4);
        // The expansion continues the table.
        assert!((student_t_975(31) - 2.0395).abs() < 1e-4);
    }

    #[test]
    fn a_clustered_mean_of_singletons_is_the_usual_one_and_copies_add_nothing() {
        let x = [0.1, -0.4, 0.3, 0.9, -0.2, 0.0];
        let ids: Vec<usize> = (0..x.len()).collect();
        let m = clustered_mean(&x, &ids).unwrap();
        let mean = x.iter().sum::<f64>() / 6.0;
        let s2 = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / 5.0;
        assert!((m.mean - mean).abs() < 1e-15);
        assert!((m.se - (s2 / 6.0).sqrt()).abs() < 1e-15);
        assert_eq!(m.clusters, 6);
        assert!((m.ci95.hi - m.mean - 2.571 * m.se).abs() < 1e-12);
        // Every value three times in its own cluster: the same mean and error.
        let x3: Vec<f64> = x.iter().flat_map(|&v| [v, v, v]).collect();
        let ids3: Vec<usize> = ids.iter().flat_map(|&c| [c, c, c]).collect();
        let m3 = clustered_mean(&x3, &ids3).unwrap();
        assert!((m3.mean - m.mean).abs() < 1e-15 && (m3.se - m.se).abs() < 1e-15);
        // One cluster: no interval.
        assert_eq!(clustered_mean(&x, &[7; 6]), None);
        assert_eq!(clustered_mean(&[], &[]), None);
    }
}
