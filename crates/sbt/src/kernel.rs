//! Leaf kernels on a time grid, and the truncated convolutions of Engine B (docs/sbt-math.md §7).
//!
//! A leaf kernel holds, for a leaf started at local time 0, the probabilities
//! `s[d] = Pr(returns Success in (t_{d−1}, t_d])` and `f[d]` likewise, on the grid
//! `t_d = d·Δt` (`d = 0` is the start instant, used by conditions and instantaneous leaves).
//!
//! Each of `s` and `f` is a [`Pmf`]: a dense head of arbitrary values plus any number of
//! [`GeometricRun`]s `c·r^{d−a}` for `d = a..a+len` (`len` possibly infinite). The runs make the
//! kernels of exponential and hybrid leaves exact with O(1) storage, and convolving a start-time
//! pmf with a run costs O(K) through the recursion `W[k] = r·W[k−1] + c·x[k−a] − c·r^len·x[k−a−len]`
//! instead of O(K·len).

use crate::error::{Result, SbtError};

/// Tolerance on the total mass of a kernel (`Σ s + Σ f = 1`).
pub const KERNEL_MASS_TOLERANCE: f64 = 1e-12;

/// Runs shorter than this are expanded into the dense head (a direct convolution is cheaper).
const SHORT_RUN: usize = 8;

/// Largest index of a point mass in a dense head (a guard against absurd allocations).
pub const MAX_INDEX: usize = crate::curves::MAX_STEPS;

/// A geometric run `p[d] = first · ratio^{d − start}` for `d ∈ [start, start + len)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeometricRun {
    /// First index of the run.
    pub start: usize,
    /// Number of terms; `None` for an infinite run.
    pub len: Option<usize>,
    /// Value at `d = start`.
    pub first: f64,
    /// Ratio between consecutive terms, in [0, 1).
    pub ratio: f64,
}

impl GeometricRun {
    /// Sum of all terms.
    pub fn mass(&self) -> f64 {
        let r = self.ratio;
        match self.len {
            None => self.first / (1.0 - r),
            Some(n) => self.first * geometric_sum(r, n),
        }
    }

    /// Sum of `d·p[d]` over the run (for conditional means), in grid steps.
    pub fn first_moment(&self) -> f64 {
        // Σ_{m<n} (a+m) c r^m = c (a S0 + S1), S0 = Σ r^m, S1 = Σ m r^m.
        let r = self.ratio;
        let a = self.start as f64;
        let (s0, s1) = match self.len {
            None => (1.0 / (1.0 - r), r / ((1.0 - r) * (1.0 - r))),
            Some(n) => {
                let mut s0 = 0.0;
                let mut s1 = 0.0;
                let mut p = 1.0;
                for m in 0..n {
                    s0 += p;
                    s1 += m as f64 * p;
                    p *= r;
                    if p == 0.0 {
                        break;
                    }
                }
                (s0, s1)
            }
        };
        self.first * (a * s0 + s1)
    }

    /// The value at index `d`.
    pub fn value(&self, d: usize) -> f64 {
        if d < self.start || self.len.is_some_and(|n| d >= self.start + n) {
            return 0.0;
        }
        self.first * powi(self.ratio, d - self.start)
    }

    /// Adds the truncated convolution `out[k] += Σ_d p[d]·x[k−d]` for `k < out.len()`, in O(K).
    fn convolve_add(&self, x: &[f64], x_first: usize, out: &mut [f64]) {
        let k_len = out.len();
        let a = self.start;
        if self.first == 0.0 || a + x_first >= k_len {
            return;
        }
        let c = self.first;
        let r = self.ratio;
        let drop = self.len.map(|n| (n, c * powi(r, n)));
        let mut w = 0.0_f64;
        for (k, o) in out.iter_mut().enumerate().take(k_len).skip(a + x_first) {
            // W[k] = Σ_{m<len} c r^m x[k−a−m]
            w = r * w + c * x.get(k - a).copied().unwrap_or(0.0);
            if let Some((n, c_rn)) = drop
                && k >= a + n
            {
                w -= c_rn * x.get(k - a - n).copied().unwrap_or(0.0);
                if w < 0.0 {
                    w = 0.0;
                }
            }
            *o += w;
        }
    }
}

/// `Σ_{m<n} r^m = (1 − r^n)/(1 − r)`, without cancellation for `r` near 1.
fn geometric_sum(r: f64, n: usize) -> f64 {
    if n == 0 {
        return 0.0;
    }
    if r == 0.0 {
        return 1.0;
    }
    // 1 − r^n = −expm1(n·ln r) and ln r = ln_1p(r − 1), where r − 1 is exact for r ≥ 1/2.
    -(n as f64 * (r - 1.0).ln_1p()).exp_m1() / (1.0 - r)
}

/// `r^n` for a `usize` exponent (saturating to 0 for huge n when r < 1).
fn powi(r: f64, n: usize) -> f64 {
    match i32::try_from(n) {
        Ok(n) => r.powi(n),
        Err(_) => {
            if r < 1.0 {
                0.0
            } else {
                r
            }
        }
    }
}

/// A probability mass function on grid indices `d = 0, 1, 2, …`: a dense head plus geometric
/// runs (see the module documentation).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Pmf {
    head: Vec<f64>,
    runs: Vec<GeometricRun>,
}

impl Pmf {
    /// The zero pmf.
    pub fn zero() -> Self {
        Self::default()
    }

    /// A pmf given densely: `p[d] = values[d]`.
    ///
    /// # Errors
    /// [`SbtError::Kernel`] when a value is negative or not finite.
    pub fn dense(values: Vec<f64>) -> Result<Self> {
        if let Some((d, v)) = values
            .iter()
            .enumerate()
            .find(|(_, v)| !(v.is_finite() && **v >= 0.0))
        {
            return Err(SbtError::Kernel(format!(
                "probability at step {d} must be finite and >= 0, found {v}"
            )));
        }
        Ok(Self {
            head: values,
            runs: Vec::new(),
        })
    }

    /// A point mass `p` at index `d`.
    ///
    /// # Errors
    /// [`SbtError::Kernel`] when `p` is negative or not finite, or `d` > [`MAX_INDEX`].
    pub fn point(d: usize, p: f64) -> Result<Self> {
        let mut pmf = Self::zero();
        pmf.add_point(d, p)?;
        Ok(pmf)
    }

    /// Adds a point mass `p` at index `d`.
    ///
    /// # Errors
    /// [`SbtError::Kernel`] when `p` is negative or not finite, or `d` > [`MAX_INDEX`].
    pub fn add_point(&mut self, d: usize, p: f64) -> Result<()> {
        if d > MAX_INDEX {
            return Err(SbtError::Kernel(format!(
                "step {d} is beyond the largest supported index {MAX_INDEX}"
            )));
        }
        if !(p.is_finite() && p >= 0.0) {
            return Err(SbtError::Kernel(format!(
                "probability at step {d} must be finite and >= 0, found {p}"
            )));
        }
        if p == 0.0 {
            return Ok(());
        }
        if self.head.len() <= d {
            self.head.resize(d + 1, 0.0);
        }
        self.head[d] += p;
        Ok(())
    }

    /// Adds a geometric run. Short runs are expanded into the dense head.
    ///
    /// # Errors
    /// [`SbtError::Kernel`] when `first` is negative or not finite, or `ratio` is not in
    /// [0, 1).
    pub fn add_run(&mut self, run: GeometricRun) -> Result<()> {
        if !(run.first.is_finite() && run.first >= 0.0) {
            return Err(SbtError::Kernel(format!(
                "geometric run value must be finite and >= 0, found {}",
                run.first
            )));
        }
        if !(run.ratio.is_finite() && (0.0..1.0).contains(&run.ratio)) {
            return Err(SbtError::Kernel(format!(
                "geometric run ratio must be in [0, 1), found {}",
                run.ratio
            )));
        }
        if run.first == 0.0 || run.len == Some(0) {
            return Ok(());
        }
        match run.len {
            Some(n) if n < SHORT_RUN => {
                let mut v = run.first;
                for d in run.start..run.start + n {
                    self.add_point(d, v)?;
                    v *= run.ratio;
                }
                Ok(())
            }
            _ => {
                self.runs.push(run);
                Ok(())
            }
        }
    }

    /// The dense head (values before and besides the runs).
    pub fn head(&self) -> &[f64] {
        &self.head
    }

    /// The geometric runs.
    pub fn runs(&self) -> &[GeometricRun] {
        &self.runs
    }

    /// The value at index `d`.
    pub fn value(&self, d: usize) -> f64 {
        self.head.get(d).copied().unwrap_or(0.0) + self.runs.iter().map(|r| r.value(d)).sum::<f64>()
    }

    /// The values at `d = 0..n` as a dense vector.
    pub fn to_dense(&self, n: usize) -> Vec<f64> {
        (0..n).map(|d| self.value(d)).collect()
    }

    /// Total mass `Σ_d p[d]`.
    pub fn mass(&self) -> f64 {
        self.head.iter().sum::<f64>() + self.runs.iter().map(GeometricRun::mass).sum::<f64>()
    }

    /// First moment `Σ_d d·p[d]`, in grid steps.
    pub fn first_moment(&self) -> f64 {
        self.head
            .iter()
            .enumerate()
            .map(|(d, p)| d as f64 * p)
            .sum::<f64>()
            + self
                .runs
                .iter()
                .map(GeometricRun::first_moment)
                .sum::<f64>()
    }

    /// The first index with positive probability, `None` for the zero pmf.
    pub fn support_start(&self) -> Option<usize> {
        let h = self.head.iter().position(|&p| p > 0.0);
        let r = self
            .runs
            .iter()
            .filter(|r| r.first > 0.0)
            .map(|r| r.start)
            .min();
        match (h, r) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }

    /// Whether the pmf is finitely supported (no infinite run).
    pub fn is_finite_support(&self) -> bool {
        self.runs.iter().all(|r| r.len.is_some())
    }

    /// Adds the truncated convolution `out[k] += Σ_{d ≤ k} p[d]·x[k−d]` for `k < out.len()`.
    ///
    /// `x_first` is the first index where `x` may be non-zero (a lower bound; 0 is always
    /// correct). Cost: O((K − x_first)·nnz(head) + K·#runs).
    pub fn convolve_add(&self, x: &[f64], x_first: usize, out: &mut [f64]) {
        convolve_add(&self.head, x, x_first, out);
        for run in &self.runs {
            run.convolve_add(x, x_first, out);
        }
    }

    /// Truncated convolution `(p ⊛ x)[k]` for `k < x.len()`.
    pub fn convolve(&self, x: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; x.len()];
        self.convolve_add(x, 0, &mut out);
        out
    }
}

/// Adds the truncated convolution of two dense sequences: `out[k] += Σ_{d ≤ k} p[d]·x[k−d]` for
/// `k < out.len()`, skipping zero entries of `p` and the leading `x_first` entries of `x` (which
/// must be zero).
///
/// Cost O(nnz(p)·(K − x_first)); the inner loop is a contiguous multiply-add.
pub fn convolve_add(p: &[f64], x: &[f64], x_first: usize, out: &mut [f64]) {
    let k_len = out.len();
    for (d, &pd) in p.iter().enumerate() {
        if pd == 0.0 {
            continue;
        }
        let lo = d + x_first;
        if lo >= k_len {
            break;
        }
        let hi = k_len.min(d + x.len());
        if lo >= hi {
            continue;
        }
        let src = &x[lo - d..hi - d];
        for (o, &xv) in out[lo..hi].iter_mut().zip(src) {
            *o += pd * xv;
        }
    }
}

/// The kernel of a leaf on a grid of step `dt`: success and failure pmfs over local grid steps,
/// plus the mass that falls after the horizon the kernel was built for (see
/// [`LeafLaw::kernel`](crate::LeafLaw::kernel)).
#[derive(Debug, Clone, PartialEq)]
pub struct Kernel {
    dt: f64,
    success: Pmf,
    failure: Pmf,
    late: f64,
}

impl Kernel {
    /// A kernel from its two pmfs (no mass left out).
    ///
    /// # Errors
    /// [`SbtError::Kernel`] when `dt` is not positive and finite, or the total mass differs from
    /// 1 by more than [`KERNEL_MASS_TOLERANCE`].
    pub fn new(dt: f64, success: Pmf, failure: Pmf) -> Result<Self> {
        Self::with_late_mass(dt, success, failure, 0.0)
    }

    /// A kernel whose pmfs stop at a horizon, with `late` the probability of ending after it.
    ///
    /// # Errors
    /// [`SbtError::Kernel`] when `dt` is not positive and finite, `late` is negative, or the
    /// total mass (pmfs plus `late`) differs from 1 by more than [`KERNEL_MASS_TOLERANCE`].
    pub fn with_late_mass(dt: f64, success: Pmf, failure: Pmf, late: f64) -> Result<Self> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SbtError::Kernel(format!(
                "dt must be a positive number of seconds, found {dt}"
            )));
        }
        if !(late.is_finite() && late >= 0.0) {
            return Err(SbtError::Kernel(format!(
                "mass after the horizon must be finite and >= 0, found {late}"
            )));
        }
        let total = success.mass() + failure.mass() + late;
        if (total - 1.0).abs() > KERNEL_MASS_TOLERANCE {
            return Err(SbtError::Kernel(format!(
                "success and failure probabilities must sum to 1 (within \
                 {KERNEL_MASS_TOLERANCE:e}), found {total}"
            )));
        }
        Ok(Self {
            dt,
            success,
            failure,
            late,
        })
    }

    /// The grid step in seconds.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The success pmf `s[d]`.
    pub fn success(&self) -> &Pmf {
        &self.success
    }

    /// The failure pmf `f[d]`.
    pub fn failure(&self) -> &Pmf {
        &self.failure
    }

    /// The probability of ending after the horizon (not in either pmf).
    pub fn late_mass(&self) -> f64 {
        self.late
    }
}

/// The number of grid steps `d` with `(d−1)·dt < t ≤ d·dt`, i.e. `⌈t/dt⌉`, where a ratio within
/// 1e-9 (relative) of an integer counts as that integer (so that 10 s on a 0.1 s grid is exactly
/// 100 steps, not 101).
pub fn steps_ceil(t: f64, dt: f64) -> usize {
    let x = t / dt;
    let r = x.round();
    if (x - r).abs() <= 1e-9 * r.max(1.0) {
        r as usize
    } else {
        x.ceil() as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dense_convolution(p: &[f64], x: &[f64]) -> Vec<f64> {
        (0..x.len())
            .map(|k| {
                (0..=k)
                    .map(|d| p.get(d).copied().unwrap_or(0.0) * x[k - d])
                    .sum()
            })
            .collect()
    }

    #[test]
    fn geometric_runs_convolve_like_their_dense_values() {
        let x: Vec<f64> = (0..60)
            .map(|k| {
                if k < 3 {
                    0.0
                } else {
                    1.0 / (1.0 + f64::from(k))
                }
            })
            .collect();
        for len in [None, Some(8), Some(25), Some(100)] {
            let mut pmf = Pmf::zero();
            pmf.add_run(GeometricRun {
                start: 2,
                len,
                first: 0.3,
                ratio: 0.9,
            })
            .unwrap();
            pmf.add_point(0, 0.05).unwrap();
            pmf.add_point(4, 0.1).unwrap();
            let dense = pmf.to_dense(60);
            let want = dense_convolution(&dense, &x);
            let mut got = vec![0.0; 60];
            pmf.convolve_add(&x, 3, &mut got);
            for (k, (g, w)) in got.iter().zip(&want).enumerate() {
                assert!((g - w).abs() < 1e-14, "len {len:?} k {k}: {g} vs {w}");
            }
        }
    }

    #[test]
    fn short_runs_are_expanded_into_the_head() {
        let mut pmf = Pmf::zero();
        pmf.add_run(GeometricRun {
            start: 1,
            len: Some(3),
            first: 0.5,
            ratio: 0.5,
        })
        .unwrap();
        assert!(pmf.runs().is_empty());
        assert_eq!(pmf.head(), &[0.0, 0.5, 0.25, 0.125]);
        assert_eq!(pmf.support_start(), Some(1));
        assert!(pmf.is_finite_support());
    }

    #[test]
    fn masses_and_moments() {
        let run = GeometricRun {
            start: 1,
            len: None,
            first: 0.2,
            ratio: 0.8,
        };
        assert!((run.mass() - 1.0).abs() < 1e-15);
        // Σ_{d ≥ 1} d·0.2·0.8^{d−1} = 1/0.2 = 5.
        assert!((run.first_moment() - 5.0).abs() < 1e-12);
        let finite = GeometricRun {
            len: Some(400),
            ..run
        };
        let direct: f64 = (0..400).map(|m| 0.2 * 0.8_f64.powi(m)).sum();
        assert!((finite.mass() - direct).abs() < 1e-15);
        // r near 1: no cancellation in (1 − r^n)/(1 − r).
        let near = geometric_sum(1.0 - 1e-9, 1000);
        assert!((near - 999.999_500_000_166).abs() < 1e-6, "{near}");
    }

    #[test]
    fn steps_are_snapped_to_integers() {
        assert_eq!(steps_ceil(10.0, 0.1), 100);
        assert_eq!(steps_ceil(10.05, 0.1), 101);
        assert_eq!(steps_ceil(0.0, 1.0), 0);
        assert_eq!(steps_ceil(2.5, 1.0), 3);
        assert_eq!(steps_ceil(115.129, 1.0), 116);
    }

    #[test]
    fn kernels_check_their_mass() {
        let e = Kernel::new(
            1.0,
            Pmf::point(1, 0.5).unwrap(),
            Pmf::point(2, 0.4).unwrap(),
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid kernel: success and failure probabilities must sum to 1 (within 1e-12), \
             found 0.9"
        );
        assert!(Kernel::new(0.0, Pmf::point(0, 1.0).unwrap(), Pmf::zero()).is_err());
        assert!(Pmf::dense(vec![0.5, -0.1]).is_err());
        assert!(
            Pmf::zero()
                .add_run(GeometricRun {
                    start: 0,
                    len: None,
                    first: 0.1,
                    ratio: 1.0
                })
                .is_err()
        );
    }
}
