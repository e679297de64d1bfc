//! The SBT tuple (p_s, p_f, μ, ν) of a leaf or a subtree (docs/sbt-math.md §1).

use serde::Serialize;

use crate::error::{Result, SbtError};

/// Tolerance of `|p_s + p_f − 1|` (docs/sbt-math.md §1).
pub const PROBABILITY_SUM_TOLERANCE: f64 = 1e-12;

/// The SBT tuple of a leaf or subtree: probabilities of the two outcomes and the mean durations
/// given each outcome.
///
/// The tuple is stored as mean times, MTTS = E[duration | Success] = 1/μ and
/// MTTF = E[duration | Failure] = 1/ν, because a condition (or a node made of conditions only)
/// takes no time: its mean times are 0 and its rates would be infinite.
///
/// A mean time is `None` exactly when its outcome has probability 0 (docs/sbt-math.md §1, §4.1: it is
/// undefined and never used, since it always appears multiplied by that probability).
///
/// Invariants (checked by every constructor): p_s, p_f ∈ [0, 1], |p_s + p_f − 1| ≤ 1e-12, mean
/// times finite and ≥ 0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Tuple {
    p_s: f64,
    p_f: f64,
    mtts: Option<f64>,
    mttf: Option<f64>,
}

/// Checks that `p` is a probability.
pub(crate) fn check_probability(name: &'static str, p: f64) -> Result<()> {
    if p.is_finite() && (0.0..=1.0).contains(&p) {
        Ok(())
    } else {
        Err(SbtError::Parameter {
            name,
            message: format!("expected a probability in [0, 1], found {p}"),
        })
    }
}

/// Checks that `r` is a positive finite rate.
pub(crate) fn check_rate(name: &'static str, r: f64) -> Result<()> {
    if r.is_finite() && r > 0.0 {
        Ok(())
    } else {
        Err(SbtError::Parameter {
            name,
            message: format!("expected a positive finite rate (1/s), found {r}"),
        })
    }
}

/// Checks `|p_s + p_f − 1| ≤ 1e-12`.
pub(crate) fn check_sum(p_s: f64, p_f: f64) -> Result<()> {
    let sum = p_s + p_f;
    if (sum - 1.0).abs() <= PROBABILITY_SUM_TOLERANCE {
        Ok(())
    } else {
        Err(SbtError::Parameter {
            name: "p_failure",
            message: format!(
                "p_success + p_failure must be 1 (within {PROBABILITY_SUM_TOLERANCE:e}), found \
                 {p_s} + {p_f} = {sum}"
            ),
        })
    }
}

/// A rate for an outcome of probability `p`: required (and positive finite) when `p > 0`,
/// ignored when `p = 0`. Returns the mean time 1/rate, or `None` when `p = 0`.
fn mean_from_rate(name: &'static str, p: f64, rate: Option<f64>) -> Result<Option<f64>> {
    match rate {
        Some(r) => {
            check_rate(name, r)?;
            Ok((p > 0.0).then_some(1.0 / r))
        }
        None if p > 0.0 => Err(SbtError::Parameter {
            name,
            message: format!("missing rate: required because the outcome has probability {p} > 0"),
        }),
        None => Ok(None),
    }
}

fn mean_from_time(name: &'static str, p: f64, t: Option<f64>) -> Result<Option<f64>> {
    match t {
        Some(t) if t.is_finite() && t >= 0.0 => Ok((p > 0.0).then_some(t)),
        Some(t) => Err(SbtError::Parameter {
            name,
            message: format!("expected a finite mean time >= 0 s, found {t}"),
        }),
        None if p > 0.0 => Err(SbtError::Parameter {
            name,
            message: format!(
                "missing mean time: required because the outcome has probability {p} > 0"
            ),
        }),
        None => Ok(None),
    }
}

impl Tuple {
    /// A tuple from probabilities and rates, as in the book: μ = 1/MTTS and ν = 1/MTTF.
    ///
    /// A rate may be `None` only when its outcome has probability 0; a rate given for an
    /// outcome of probability 0 is checked and then dropped.
    ///
    /// # Errors
    /// [`SbtError::Parameter`] when a probability is outside [0, 1], the probabilities do not
    /// sum to 1 within 1e-12, or a rate is missing, non-positive or not finite.
    pub fn new(p_s: f64, p_f: f64, mu: Option<f64>, nu: Option<f64>) -> Result<Self> {
        check_probability("p_success", p_s)?;
        check_probability("p_failure", p_f)?;
        check_sum(p_s, p_f)?;
        Ok(Self {
            p_s,
            p_f,
            mtts: mean_from_rate("mu", p_s, mu)?,
            mttf: mean_from_rate("nu", p_f, nu)?,
        })
    }

    /// A tuple of an action from its success probability and rates (p_f = 1 − p_s).
    ///
    /// # Errors
    /// As [`Tuple::new`].
    pub fn action(p_s: f64, mu: Option<f64>, nu: Option<f64>) -> Result<Self> {
        check_probability("p_success", p_s)?;
        Self::new(p_s, 1.0 - p_s, mu, nu)
    }

    /// A tuple from probabilities and mean times (0 = instantaneous).
    ///
    /// # Errors
    /// [`SbtError::Parameter`] when a probability is invalid, or a mean time is missing for an
    /// outcome of positive probability, negative or not finite.
    pub fn from_means(p_s: f64, p_f: f64, mtts: Option<f64>, mttf: Option<f64>) -> Result<Self> {
        check_probability("p_success", p_s)?;
        check_probability("p_failure", p_f)?;
        check_sum(p_s, p_f)?;
        Ok(Self {
            p_s,
            p_f,
            mtts: mean_from_time("mtts", p_s, mtts)?,
            mttf: mean_from_time("mttf", p_f, mttf)?,
        })
    }

    /// The tuple of a condition: instantaneous, success with probability `p_s`.
    ///
    /// # Errors
    /// [`SbtError::Parameter`] when `p_s` is not a probability.
    pub fn condition(p_s: f64) -> Result<Self> {
        check_probability("p_success", p_s)?;
        Ok(Self::from_parts(p_s, 1.0 - p_s, Some(0.0), Some(0.0)))
    }

    /// Builds a tuple from already checked parts (normalising the undefined mean times).
    pub(crate) fn from_parts(p_s: f64, p_f: f64, mtts: Option<f64>, mttf: Option<f64>) -> Self {
        Self {
            p_s,
            p_f,
            mtts: if p_s > 0.0 { mtts } else { None },
            mttf: if p_f > 0.0 { mttf } else { None },
        }
    }

    /// Probability of eventually returning Success.
    pub fn p_success(&self) -> f64 {
        self.p_s
    }

    /// Probability of eventually returning Failure.
    pub fn p_failure(&self) -> f64 {
        self.p_f
    }

    /// Mean time to success E[duration | Success] in seconds; `None` when p_s = 0.
    pub fn mtts(&self) -> Option<f64> {
        self.mtts
    }

    /// Mean time to failure E[duration | Failure] in seconds; `None` when p_f = 0.
    pub fn mttf(&self) -> Option<f64> {
        self.mttf
    }

    /// Success rate μ = 1/MTTS in 1/s; `None` when p_s = 0, `+∞` when instantaneous.
    pub fn mu(&self) -> Option<f64> {
        self.mtts.map(|t| 1.0 / t)
    }

    /// Failure rate ν = 1/MTTF in 1/s; `None` when p_f = 0, `+∞` when instantaneous.
    pub fn nu(&self) -> Option<f64> {
        self.mttf.map(|t| 1.0 / t)
    }

    /// Mean duration SJ = p_s·MTTS + p_f·MTTF (Lemma 9.1, eq. 9.41), with 0·undefined := 0.
    pub fn sojourn(&self) -> f64 {
        self.p_s * self.mtts.unwrap_or(0.0) + self.p_f * self.mttf.unwrap_or(0.0)
    }

    /// Exit rate λ = 1/SJ of the single-phase (mode F) state of this leaf; `None` when the leaf
    /// is instantaneous (SJ = 0).
    pub fn exit_rate(&self) -> Option<f64> {
        let sj = self.sojourn();
        (sj > 0.0).then(|| 1.0 / sj)
    }

    /// Whether the leaf takes no time whatever its outcome (a condition).
    pub fn is_instantaneous(&self) -> bool {
        self.sojourn() == 0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation_messages() {
        let cases = [
            (
                Tuple::new(1.2, -0.2, Some(1.0), Some(1.0)),
                "p_success: expected a probability in [0, 1], found 1.2",
            ),
            (
                Tuple::new(0.5, 0.6, Some(1.0), Some(1.0)),
                "p_failure: p_success + p_failure must be 1 (within 1e-12), found 0.5 + 0.6 = 1.1",
            ),
            (
                Tuple::action(0.5, Some(0.0), Some(1.0)),
                "mu: expected a positive finite rate (1/s), found 0",
            ),
            (
                Tuple::action(0.5, Some(1.0), Some(f64::INFINITY)),
                "nu: expected a positive finite rate (1/s), found inf",
            ),
            (
                Tuple::action(0.5, None, Some(1.0)),
                "mu: missing rate: required because the outcome has probability 0.5 > 0",
            ),
            (
                Tuple::action(f64::NAN, Some(1.0), Some(1.0)),
                "p_success: expected a probability in [0, 1], found NaN",
            ),
            (
                Tuple::from_means(0.5, 0.5, Some(-1.0), Some(1.0)),
                "mtts: expected a finite mean time >= 0 s, found -1",
            ),
        ];
        for (r, msg) in cases {
            assert_eq!(r.unwrap_err().to_string(), msg);
        }
    }

    #[test]
    fn rates_of_impossible_outcomes_are_dropped() {
        let t = Tuple::action(1.0, Some(0.5), None).unwrap();
        assert_eq!(t.mttf(), None);
        assert_eq!(t.nu(), None);
        assert_eq!(t.mtts(), Some(2.0));
        let t = Tuple::action(0.0, Some(0.5), Some(0.25)).unwrap();
        assert_eq!(t.mtts(), None);
        assert_eq!(t.sojourn(), 4.0);
        assert_eq!(t.exit_rate(), Some(0.25));
    }

    #[test]
    fn conditions_are_instantaneous() {
        let c = Tuple::condition(0.3).unwrap();
        assert!(c.is_instantaneous());
        assert_eq!(c.exit_rate(), None);
        assert_eq!(c.mtts(), Some(0.0));
        assert_eq!(c.mu(), Some(f64::INFINITY));
        assert!(Tuple::condition(1.5).is_err());
    }
}
