//! The analysis time grid and the probability curves the engines return, with their
//! post-checks (docs/sbt-math.md §6).

use serde::Serialize;

use crate::error::{Result, SbtError};

/// Largest number of grid steps K accepted.
pub const MAX_STEPS: usize = 10_000_000;

/// Values this far below 0 are rounding and are clamped to 0; further below is an error.
pub const NEGATIVE_TOLERANCE: f64 = 1e-15;

/// Tolerance of `|Σπ − 1|` and of decreases of a curve.
pub const MASS_TOLERANCE: f64 = 1e-12;

/// The grid t_k = k·Δt, k = 0..K, with K = t_max/Δt.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TimeGrid {
    dt: f64,
    steps: usize,
}

impl TimeGrid {
    /// The grid from its horizon and step, both in seconds.
    ///
    /// # Errors
    /// [`SbtError::Grid`] when `dt` is not positive and finite, `t_max` is negative or not
    /// finite, `t_max` is not a multiple of `dt` (within 1e-9 relative), or K > [`MAX_STEPS`].
    pub fn new(t_max: f64, dt: f64) -> Result<Self> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SbtError::Grid(format!(
                "dt must be a positive number of seconds, found {dt}"
            )));
        }
        if !(t_max.is_finite() && t_max >= 0.0) {
            return Err(SbtError::Grid(format!(
                "t_max must be a number of seconds >= 0, found {t_max}"
            )));
        }
        let x = t_max / dt;
        if x > MAX_STEPS as f64 {
            return Err(SbtError::Grid(format!(
                "t_max / dt = {x} steps is more than the {MAX_STEPS} allowed"
            )));
        }
        let k = x.round();
        if (x - k).abs() > 1e-9 * k.max(1.0) {
            return Err(SbtError::Grid(format!(
                "t_max {t_max} s is not a multiple of dt {dt} s"
            )));
        }
        Ok(Self {
            dt,
            steps: k as usize,
        })
    }

    /// The grid with `steps` steps of `dt` seconds.
    ///
    /// # Errors
    /// As [`TimeGrid::new`].
    pub fn with_steps(steps: usize, dt: f64) -> Result<Self> {
        if steps > MAX_STEPS {
            return Err(SbtError::Grid(format!(
                "{steps} steps is more than the {MAX_STEPS} allowed"
            )));
        }
        Self::new(steps as f64 * dt, dt)
    }

    /// The step Δt in seconds.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The number of steps K (the grid has K + 1 points).
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// The horizon t_max = K·Δt.
    pub fn t_max(&self) -> f64 {
        self.time(self.steps)
    }

    /// The time t_k = k·Δt.
    pub fn time(&self, k: usize) -> f64 {
        k as f64 * self.dt
    }

    /// All grid times t_0..t_K.
    pub fn times(&self) -> Vec<f64> {
        (0..=self.steps).map(|k| self.time(k)).collect()
    }

    /// The index k with t_k = `t` (within 1e-9 relative), if `t` is a grid point.
    pub fn index_of(&self, t: f64) -> Option<usize> {
        let x = t / self.dt;
        let k = x.round();
        ((x - k).abs() <= 1e-9 * k.max(1.0) && k >= 0.0 && k as usize <= self.steps)
            .then_some(k as usize)
    }
}

/// The probabilities p_s,T(t_k) and p_f,T(t_k) that the tree has returned Success or Failure by
/// time t_k, on a [`TimeGrid`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Curves {
    grid: TimeGrid,
    p_success: Vec<f64>,
    p_failure: Vec<f64>,
}

impl Curves {
    /// Checked curves: each value is clamped to 0 if within [`NEGATIVE_TOLERANCE`] below it,
    /// and decreases of at most [`MASS_TOLERANCE`] (rounding) are flattened.
    ///
    /// # Errors
    /// [`SbtError::Numerical`] when a curve has the wrong length, a value is NaN, clearly
    /// negative or above 1, a curve decreases by more than [`MASS_TOLERANCE`], or
    /// p_s + p_f exceeds 1 by more than [`MASS_TOLERANCE`].
    pub fn new(grid: TimeGrid, mut p_success: Vec<f64>, mut p_failure: Vec<f64>) -> Result<Self> {
        let n = grid.steps() + 1;
        for (name, c) in [("success", &mut p_success), ("failure", &mut p_failure)] {
            if c.len() != n {
                return Err(SbtError::Numerical(format!(
                    "{name} curve has {} points for a grid of {n}",
                    c.len()
                )));
            }
            let mut prev = 0.0_f64;
            for (k, v) in c.iter_mut().enumerate() {
                let t = grid.time(k);
                if v.is_nan() || *v < -NEGATIVE_TOLERANCE || *v > 1.0 + MASS_TOLERANCE {
                    return Err(SbtError::Numerical(format!(
                        "{name} probability {v} at t = {t} s is not in [0, 1]"
                    )));
                }
                if *v < prev - MASS_TOLERANCE {
                    return Err(SbtError::Numerical(format!(
                        "{name} probability decreases from {prev} to {v} at t = {t} s"
                    )));
                }
                *v = v.clamp(prev, 1.0);
                prev = *v;
            }
        }
        for (k, (s, f)) in p_success.iter().zip(&p_failure).enumerate() {
            if s + f > 1.0 + MASS_TOLERANCE {
                return Err(SbtError::Numerical(format!(
                    "success {s} + failure {f} exceeds 1 at t = {} s",
                    grid.time(k)
                )));
            }
        }
        Ok(Self {
            grid,
            p_success,
            p_failure,
        })
    }

    /// The time grid.
    pub fn grid(&self) -> &TimeGrid {
        &self.grid
    }

    /// The grid times t_0..t_K.
    pub fn times(&self) -> Vec<f64> {
        self.grid.times()
    }

    /// p_s,T(t_k), k = 0..K.
    pub fn p_success(&self) -> &[f64] {
        &self.p_success
    }

    /// p_f,T(t_k), k = 0..K.
    pub fn p_failure(&self) -> &[f64] {
        &self.p_failure
    }

    /// (p_s,T, p_f,T) at grid time `t`, if `t` is a grid point.
    pub fn at(&self, t: f64) -> Option<(f64, f64)> {
        self.grid
            .index_of(t)
            .map(|k| (self.p_success[k], self.p_failure[k]))
    }

    /// p_s,T(t_max).
    pub fn final_success(&self) -> f64 {
        self.p_success.last().copied().unwrap_or(0.0)
    }

    /// p_f,T(t_max).
    pub fn final_failure(&self) -> f64 {
        self.p_failure.last().copied().unwrap_or(0.0)
    }
}

/// Clamps tiny negatives of a state vector to 0 and checks that it sums to 1.
///
/// # Errors
/// [`SbtError::Numerical`] when an entry is NaN or below −[`NEGATIVE_TOLERANCE`], or
/// `|Σπ − 1| > MASS_TOLERANCE`.
pub fn check_distribution(pi: &mut [f64], t: f64) -> Result<()> {
    let mut sum = 0.0;
    let mut min = f64::INFINITY;
    for &v in pi.iter() {
        sum += v;
        min = min.min(v);
    }
    // NaN makes `sum` NaN; a negative entry shows in `min`.
    if min < 0.0 || sum.is_nan() {
        sum = 0.0;
        for (i, v) in pi.iter_mut().enumerate() {
            if v.is_nan() || *v < -NEGATIVE_TOLERANCE {
                return Err(SbtError::Numerical(format!(
                    "state {i} has probability {v} at t = {t} s"
                )));
            }
            *v = v.max(0.0);
            sum += *v;
        }
    }
    if (sum - 1.0).abs() > MASS_TOLERANCE {
        return Err(SbtError::Numerical(format!(
            "state probabilities sum to {sum} at t = {t} s (expected 1 within {MASS_TOLERANCE:e})"
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grids() {
        let g = TimeGrid::new(200.0, 1.0).unwrap();
        assert_eq!(g.steps(), 200);
        assert_eq!(g.index_of(5.0), Some(5));
        assert_eq!(g.index_of(5.5), None);
        assert_eq!(g.index_of(201.0), None);
        assert_eq!(TimeGrid::new(1.0, 0.1).unwrap().steps(), 10);
        for (t, dt, msg) in [
            (
                10.0,
                0.0,
                "invalid time grid: dt must be a positive number of seconds, found 0",
            ),
            (
                10.0,
                f64::NAN,
                "invalid time grid: dt must be a positive number of seconds, found NaN",
            ),
            (
                -1.0,
                1.0,
                "invalid time grid: t_max must be a number of seconds >= 0, found -1",
            ),
            (
                10.5,
                1.0,
                "invalid time grid: t_max 10.5 s is not a multiple of dt 1 s",
            ),
            (
                1e9,
                1e-3,
                "invalid time grid: t_max / dt = 1000000000000 steps is more than the 10000000 \
                 allowed",
            ),
        ] {
            assert_eq!(TimeGrid::new(t, dt).unwrap_err().to_string(), msg);
        }
    }

    #[test]
    fn curve_checks() {
        let g = TimeGrid::new(2.0, 1.0).unwrap();
        // Rounding is smoothed.
        let c = Curves::new(g, vec![0.0, -1e-16, 0.5], vec![0.0, 0.2, 0.2 - 1e-14]).unwrap();
        assert_eq!(c.p_success(), &[0.0, 0.0, 0.5]);
        assert_eq!(c.p_failure(), &[0.0, 0.2, 0.2]);
        // Real violations are errors.
        for (s, f, msg) in [
            (
                vec![0.0, 0.3, 0.2],
                vec![0.0; 3],
                "numerical check failed: success probability decreases from 0.3 to 0.2 at t = 2 s",
            ),
            (
                vec![0.0, -1e-9, 0.0],
                vec![0.0; 3],
                "numerical check failed: success probability -0.000000001 at t = 1 s is not in [0, 1]",
            ),
            (
                vec![0.0, 0.6, 0.7],
                vec![0.0, 0.3, 0.4],
                "numerical check failed: success 0.7 + failure 0.4 exceeds 1 at t = 2 s",
            ),
            (
                vec![0.0, f64::NAN, 0.7],
                vec![0.0; 3],
                "numerical check failed: success probability NaN at t = 1 s is not in [0, 1]",
            ),
            (
                vec![0.0; 2],
                vec![0.0; 3],
                "numerical check failed: success curve has 2 points for a grid of 3",
            ),
        ] {
            assert_eq!(Curves::new(g, s, f).unwrap_err().to_string(), msg);
        }
    }

    #[test]
    fn distribution_checks() {
        let mut pi = vec![0.5, 0.5 + 1e-13, -1e-16];
        check_distribution(&mut pi, 0.0).unwrap();
        assert_eq!(pi[2], 0.0);
        let mut lost = vec![0.5, 0.49];
        assert!(
            check_distribution(&mut lost, 3.0)
                .unwrap_err()
                .to_string()
                .contains("sum to 0.99 at t = 3 s")
        );
        let mut neg = vec![1.1, -0.1];
        assert!(check_distribution(&mut neg, 0.0).is_err());
    }
}
