//! Sparse upper-triangular CTMC generators and their exponentials by uniformization
//! (docs/sbt-math.md §6).
//!
//! For a generator G (row convention: `G[i][j] ≥ 0` is the rate i → j, rows sum to 0) with
//! Λ ≥ max_i |G_ii| and P = I + G/Λ (row-stochastic),
//!
//! ```text
//! exp(Gᵀ h) v = Σ_{n ≥ 0} e^{−Λh} (Λh)ⁿ / n! · (Pᵀ)ⁿ v
//! ```
//!
//! Every term is non-negative, so no cancellation occurs. The Poisson weights are computed
//! recursively and cut once the neglected mass, bounded by a geometric series, is below a
//! tolerance relative to the kept mass (default 1e-14; [`poisson_terms`]); they are
//! then renormalised to sum to 1, so the result stays exactly stochastic. When Λh exceeds
//! [`MAX_POISSON_MEAN`] the step is split into 2^p sub-steps (and the matrix squared p times),
//! because e^{−Λh} would underflow.
//!
//! The generators built from a [`Flat`](crate::Flat) graph are upper-triangular (states in
//! depth-first order, control only moves right), and [`Generator`] stores only the strictly upper
//! part by rows, so `Pᵀ v` costs O(nnz).

use crate::error::{Result, SbtError};

/// Default truncation tolerance of the Poisson series.
pub const DEFAULT_TOLERANCE: f64 = 1e-14;

/// Largest Poisson mean Λh handled in one uniformization step; larger steps are split.
pub const MAX_POISSON_MEAN: f64 = 20.0;

/// Largest number of halvings of a step (Λh up to 20·2^60).
const MAX_SQUARINGS: u32 = 60;

/// Largest number of states for the dense matrix exponential [`Generator::expm`].
pub const MAX_DENSE_STATES: usize = 4096;

/// Truncated and renormalised Poisson weights `w_n ∝ e^{−x} xⁿ/n!`, n = 0..N.
#[derive(Debug, Clone, PartialEq)]
pub struct PoissonWeights {
    /// The weights, renormalised to sum to 1.
    pub weights: Vec<f64>,
    /// The mass 1 − Σ_{n ≤ N} e^{−x} xⁿ/n! that was cut off before renormalising.
    pub truncated: f64,
}

/// Unnormalised Poisson probabilities `w_n = e^{−x} xⁿ/n!`, n = 0..=N, truncated where the
/// remaining mass is negligible relative to the kept mass. The one implementation of the
/// truncation: [`poisson_weights`] (the uniformization steps) and the planner's candidate
/// analysis both use it.
#[derive(Debug, Clone, PartialEq)]
pub struct PoissonTerms {
    /// `w_0..=w_N` (not renormalised; entries below the smallest normal double are 0).
    pub terms: Vec<f64>,
    /// Σ of the terms, in index order.
    pub sum: f64,
    /// A rigorous upper bound on the neglected mass Σ_{n > N} w_n (up to rounding of the
    /// terms themselves): `w_N · x/(N + 1 − x)`, the geometric series the ratios
    /// `w_{n+1}/w_n = x/(n + 1) ≤ x/(N + 1)` are dominated by.
    pub tail_bound: f64,
}

/// ln n! by Stirling's series (exact to about 1e-15 relative for n ≥ 10; summed for n < 10).
fn ln_factorial(n: u64) -> f64 {
    if n < 10 {
        return (2..=n).map(|k| (k as f64).ln()).sum();
    }
    let x = n as f64;
    let inv = 1.0 / x;
    let inv2 = inv * inv;
    x * x.ln() - x
        + 0.5 * (std::f64::consts::TAU * x).ln()
        + inv * (1.0 / 12.0 - inv2 * (1.0 / 360.0 - inv2 * (1.0 / 1260.0 - inv2 / 1680.0)))
}

/// The Poisson probabilities `e^{−x} xⁿ/n!` for n = 0..=N, where N is the first index with
/// N ≥ x whose neglected mass is at most `rel_tol` times the kept mass, judged by the
/// geometric tail bound (see [`PoissonTerms::tail_bound`]), never by `1 − Σ w_n`: that
/// difference is lost to rounding below about 1e-16, so a test `1 − Σ ≤ tol` with a tolerance
/// near or below the double spacing at 1 may never hold.
///
/// For `e^{−x}` representable (x ≤ 700) the terms follow the recursion
/// `w_{n+1} = w_n·x/(n + 1)` from `w_0 = e^{−x}`; for larger x they start from the mode
/// `⌊x⌋` (its logarithm by Stirling's series) and recurse down and up, so any finite x ≥ 0
/// works. The count is capped at x + 40√x + 100 (a tail far below any double).
///
/// `x` must be finite and ≥ 0 and `rel_tol` positive (the callers check).
pub fn poisson_terms(x: f64, rel_tol: f64) -> PoissonTerms {
    debug_assert!(x.is_finite() && x >= 0.0 && rel_tol > 0.0);
    if x == 0.0 {
        return PoissonTerms {
            terms: vec![1.0],
            sum: 1.0,
            tail_bound: 0.0,
        };
    }
    let cap = (x + 40.0 * x.sqrt() + 100.0) as usize;
    let w0 = (-x).exp();
    let (mut terms, mut w, mut n) = if w0 >= f64::MIN_POSITIVE {
        (vec![w0], w0, 0_usize)
    } else {
        // Start at the mode and recurse downwards (w_{n−1} = w_n·n/x) until underflow.
        let m = x.floor() as usize;
        let wm = (-x + m as f64 * x.ln() - ln_factorial(m as u64)).exp();
        let mut t = vec![0.0; m + 1];
        t[m] = wm;
        let mut v = wm;
        for k in (1..=m).rev() {
            v *= k as f64 / x;
            if v < f64::MIN_POSITIVE {
                break;
            }
            t[k - 1] = v;
        }
        (t, wm, m)
    };
    let mut sum: f64 = terms.iter().sum();
    loop {
        // Every later ratio w_{k+1}/w_k = x/(k + 1) is at most r = x/(n + 1) < 1 once n + 1 > x.
        let tail_bound = if (n + 1) as f64 > x {
            w * x / ((n + 1) as f64 - x)
        } else {
            f64::INFINITY
        };
        if (n as f64 >= x && tail_bound <= rel_tol * sum) || n >= cap {
            return PoissonTerms {
                terms,
                sum,
                tail_bound: tail_bound.min(1.0),
            };
        }
        n += 1;
        w *= x / n as f64;
        terms.push(w);
        sum += w;
    }
}

/// Poisson weights for uniformization: `e^{−x} xⁿ/n!` for n = 0..N (the truncation of
/// [`poisson_terms`] with relative tolerance `tol`), renormalised to sum to 1.
///
/// Use x ≤ ~700 (e^{−x} must not underflow; the engines keep x ≤ [`MAX_POISSON_MEAN`]).
///
/// # Errors
/// [`SbtError::Generator`] when `x` is negative, not finite or so large that e^{−x} underflows,
/// or `tol` is not in (0, 1).
pub fn poisson_weights(x: f64, tol: f64) -> Result<PoissonWeights> {
    if !(x.is_finite() && x >= 0.0) {
        return Err(SbtError::Generator(format!(
            "poisson mean must be finite and >= 0, found {x}"
        )));
    }
    if !(tol > 0.0 && tol < 1.0) {
        return Err(SbtError::Generator(format!(
            "truncation tolerance must be in (0, 1), found {tol}"
        )));
    }
    if (-x).exp() == 0.0 {
        return Err(SbtError::Generator(format!(
            "poisson mean {x} is too large for one uniformization step (e^-x underflows)"
        )));
    }
    let PoissonTerms {
        mut terms,
        sum,
        tail_bound,
    } = poisson_terms(x, tol);
    let truncated = ((1.0 - sum).max(0.0)).min(tail_bound);
    for w in &mut terms {
        *w /= sum;
    }
    Ok(PoissonWeights {
        weights: terms,
        truncated,
    })
}

/// A CTMC generator whose off-diagonal rates all point to larger state indices
/// (upper-triangular, row convention), stored sparsely by rows.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Generator {
    rows: Vec<Vec<(usize, f64)>>,
}

impl Generator {
    /// A generator of `n` states with no transitions.
    pub fn new(n: usize) -> Self {
        Self {
            rows: vec![Vec::new(); n],
        }
    }

    /// Adds `rate` to the transition `from → to` (merging with an existing entry).
    ///
    /// # Errors
    /// [`SbtError::Generator`] when `to ≤ from`, an index is out of range, or the rate is
    /// negative or not finite.
    pub fn add_rate(&mut self, from: usize, to: usize, rate: f64) -> Result<()> {
        let n = self.rows.len();
        if from >= n || to >= n {
            return Err(SbtError::Generator(format!(
                "transition {from} -> {to} is out of range for {n} states"
            )));
        }
        if to <= from {
            return Err(SbtError::Generator(format!(
                "transition {from} -> {to} does not point to a larger state index"
            )));
        }
        if !(rate.is_finite() && rate >= 0.0) {
            return Err(SbtError::Generator(format!(
                "rate of {from} -> {to} must be finite and >= 0, found {rate}"
            )));
        }
        if rate == 0.0 {
            return Ok(());
        }
        let row = &mut self.rows[from];
        match row.binary_search_by_key(&to, |&(j, _)| j) {
            Ok(i) => row[i].1 += rate,
            Err(i) => row.insert(i, (to, rate)),
        }
        Ok(())
    }

    /// Number of states.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether there are no states.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// The off-diagonal entries of row `i`: `(j, G[i][j])` with `j > i`, sorted by `j`.
    pub fn row(&self, i: usize) -> &[(usize, f64)] {
        &self.rows[i]
    }

    /// The diagonal entry `G[i][i] = −Σ_{j≠i} G[i][j]`.
    pub fn diagonal(&self, i: usize) -> f64 {
        -self.rows[i].iter().map(|&(_, r)| r).sum::<f64>()
    }

    /// The entry `G[i][j]`.
    pub fn entry(&self, i: usize, j: usize) -> f64 {
        if i == j {
            return self.diagonal(i);
        }
        self.rows[i]
            .binary_search_by_key(&j, |&(k, _)| k)
            .map_or(0.0, |k| self.rows[i][k].1)
    }

    /// The dense matrix G (rows = from, columns = to).
    pub fn to_dense(&self) -> Vec<Vec<f64>> {
        let n = self.len();
        (0..n)
            .map(|i| (0..n).map(|j| self.entry(i, j)).collect())
            .collect()
    }

    /// Number of stored off-diagonal entries.
    pub fn nnz(&self) -> usize {
        self.rows.iter().map(Vec::len).sum()
    }

    /// The uniformization rate Λ = max_i |G_ii|.
    pub fn max_exit_rate(&self) -> f64 {
        (0..self.len())
            .map(|i| -self.diagonal(i))
            .fold(0.0, f64::max)
    }

    /// `out = Pᵀ v` with P = I + G/Λ, for Λ ≥ max |G_ii|, where `v` is zero before index
    /// `first` (so is `out`: transitions only go to larger indices).
    fn apply_uniformized(
        &self,
        lambda: f64,
        keep: &[f64],
        first: usize,
        v: &[f64],
        out: &mut [f64],
    ) {
        for i in first..v.len() {
            out[i] = v[i] * keep[i];
        }
        for (i, row) in self.rows.iter().enumerate().skip(first) {
            let vi = v[i] / lambda;
            if vi == 0.0 {
                continue;
            }
            for &(j, r) in row {
                out[j] += r * vi;
            }
        }
    }

    /// `1 + G_ii/Λ` for every state, computed as `(Λ + G_ii)/Λ` so that it is exactly 0 at the
    /// fastest state and never negative.
    fn keep_factors(&self, lambda: f64) -> Vec<f64> {
        (0..self.len())
            .map(|i| (lambda + self.diagonal(i)) / lambda)
            .collect()
    }

    fn step_plan(&self, t: f64) -> Result<(f64, u32)> {
        if !(t.is_finite() && t >= 0.0) {
            return Err(SbtError::Generator(format!(
                "time step must be finite and >= 0, found {t}"
            )));
        }
        let lambda = self.max_exit_rate();
        let mut squarings = 0_u32;
        let mut x = lambda * t;
        if !x.is_finite() {
            return Err(SbtError::Generator(format!(
                "exit rate {lambda} times step {t} is not finite"
            )));
        }
        while x > MAX_POISSON_MEAN {
            x /= 2.0;
            squarings += 1;
            if squarings > MAX_SQUARINGS {
                return Err(SbtError::Generator(format!(
                    "exit rate {lambda} times step {t} is too stiff for uniformization"
                )));
            }
        }
        Ok((lambda, squarings))
    }

    /// `exp(Gᵀ t) v` by uniformization (vector only; cost O(nnz·(Λt + √(Λt) + c))).
    ///
    /// # Errors
    /// [`SbtError::Generator`] when `t` is negative or not finite, Λt is not finite or above
    /// 20·2^60, `v` has the wrong length, or `tol` is not in (0, 1).
    pub fn expm_vec(&self, t: f64, v: &[f64], tol: f64) -> Result<Vec<f64>> {
        if v.len() != self.len() {
            return Err(SbtError::Generator(format!(
                "vector of length {} for a generator of {} states",
                v.len(),
                self.len()
            )));
        }
        let (lambda, squarings) = self.step_plan(t)?;
        if lambda == 0.0 || t == 0.0 {
            return Ok(v.to_vec());
        }
        if squarings > 16 {
            // Too many sub-steps for the vector form: square the matrix instead.
            let e = self.expm(t, tol)?;
            let mut out = vec![0.0; v.len()];
            e.apply(v, &mut out);
            return Ok(out);
        }
        let pieces = 1_u64 << squarings;
        let h = t / pieces as f64;
        let w = poisson_weights(lambda * h, tol)?;
        let keep = self.keep_factors(lambda);
        let mut cur = v.to_vec();
        let mut term = vec![0.0; v.len()];
        let mut next = vec![0.0; v.len()];
        for _ in 0..pieces {
            let mut acc: Vec<f64> = cur.iter().map(|x| x * w.weights[0]).collect();
            term.copy_from_slice(&cur);
            for &wn in &w.weights[1..] {
                self.apply_uniformized(lambda, &keep, 0, &term, &mut next);
                std::mem::swap(&mut term, &mut next);
                for (a, x) in acc.iter_mut().zip(&term) {
                    *a += wn * x;
                }
            }
            cur = acc;
        }
        Ok(cur)
    }

    /// The transition matrix `E = exp(Gᵀ t)` by uniformization, column by column, with
    /// sub-steps and squaring when Λt > [`MAX_POISSON_MEAN`]. Columns of absorbing states (zero
    /// rows of G) are exact unit vectors.
    ///
    /// # Errors
    /// [`SbtError::Generator`] when `t` is negative or not finite, Λt is not finite or above
    /// 20·2^60, `tol` is not in (0, 1), or there are more than [`MAX_DENSE_STATES`] states.
    pub fn expm(&self, t: f64, tol: f64) -> Result<TransitionMatrix> {
        let n = self.len();
        if n > MAX_DENSE_STATES {
            return Err(SbtError::Generator(format!(
                "{n} states are more than the {MAX_DENSE_STATES} the dense exponential handles"
            )));
        }
        let (lambda, squarings) = self.step_plan(t)?;
        // Dense [to][from], lower-triangular.
        let mut e = vec![0.0; n * n];
        if lambda == 0.0 || t == 0.0 {
            for i in 0..n {
                e[i * n + i] = 1.0;
            }
            return Ok(TransitionMatrix::from_dense(n, &e));
        }
        let h = t / f64::from(2_u32).powi(squarings as i32);
        let w = poisson_weights(lambda * h, tol)?;
        let keep = self.keep_factors(lambda);
        let mut term = vec![0.0; n];
        let mut next = vec![0.0; n];
        let mut col = vec![0.0; n];
        for from in 0..n {
            if self.rows[from].is_empty() {
                e[from * n + from] = 1.0;
                continue;
            }
            term[from..].fill(0.0);
            next[from..].fill(0.0);
            col[from..].fill(0.0);
            term[from] = 1.0;
            col[from] = w.weights[0];
            for &wn in &w.weights[1..] {
                self.apply_uniformized(lambda, &keep, from, &term, &mut next);
                std::mem::swap(&mut term, &mut next);
                for (c, x) in col[from..].iter_mut().zip(&term[from..]) {
                    *c += wn * x;
                }
            }
            for (to, c) in col.iter().enumerate().skip(from) {
                e[to * n + from] = *c;
            }
        }
        for _ in 0..squarings {
            e = lower_triangular_square(n, &e);
        }
        Ok(TransitionMatrix::from_dense(n, &e))
    }
}

/// `A·A` for a dense lower-triangular n×n matrix (row-major).
fn lower_triangular_square(n: usize, a: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; n * n];
    for i in 0..n {
        for k in 0..=i {
            let aik = a[i * n + k];
            if aik == 0.0 {
                continue;
            }
            for j in 0..=k {
                out[i * n + j] += aik * a[k * n + j];
            }
        }
    }
    out
}

/// A transition matrix `E = exp(Gᵀ h)`, `E[to][from]`, non-zero only for `from ≤ to` and `to`
/// reachable from `from`.
///
/// Stored by rows in skyline form: row `to` holds the entries for `from` in
/// `first[to]..=to` (the first non-zero column up to the diagonal) contiguously, so a step
/// `π ← E π` is one contiguous dot product per state, computed with four independent partial
/// sums.
///
/// `π(t + h) = E π(t)`; [`TransitionMatrix::apply_in_place`] does this without a second buffer
/// (rows are processed from the last, and row `to` only reads entries `≤ to`, which are not yet
/// overwritten).
#[derive(Debug, Clone, PartialEq)]
pub struct TransitionMatrix {
    n: usize,
    /// First stored column of each row.
    first: Vec<usize>,
    /// Offset of each row's values in `vals` (n + 1 entries).
    offset: Vec<usize>,
    vals: Vec<f64>,
}

/// Σ a_i b_i with four independent partial sums (a fixed order: deterministic).
#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let ca = a.chunks_exact(4);
    let cb = b.chunks_exact(4);
    let (ra, rb) = (ca.remainder(), cb.remainder());
    let mut s = [0.0_f64; 4];
    for (x, y) in ca.zip(cb) {
        s[0] += x[0] * y[0];
        s[1] += x[1] * y[1];
        s[2] += x[2] * y[2];
        s[3] += x[3] * y[3];
    }
    let mut t = (s[0] + s[1]) + (s[2] + s[3]);
    for (x, y) in ra.iter().zip(rb) {
        t += x * y;
    }
    t
}

impl TransitionMatrix {
    /// From a dense row-major lower-triangular matrix (`e[to * n + from]`).
    fn from_dense(n: usize, e: &[f64]) -> Self {
        let mut first = Vec::with_capacity(n);
        let mut offset = Vec::with_capacity(n + 1);
        let mut vals = Vec::new();
        offset.push(0);
        for to in 0..n {
            let row = &e[to * n..=to * n + to];
            let lo = row.iter().position(|&x| x != 0.0).unwrap_or(to);
            first.push(lo);
            vals.extend_from_slice(&row[lo..]);
            offset.push(vals.len());
        }
        Self {
            n,
            first,
            offset,
            vals,
        }
    }

    /// Number of states.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether there are no states.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Number of stored entries (the skyline, zeros inside it included).
    pub fn nnz(&self) -> usize {
        self.vals.len()
    }

    /// The entry `E[to][from]`.
    pub fn get(&self, to: usize, from: usize) -> f64 {
        if to >= self.n || from > to || from < self.first[to] {
            return 0.0;
        }
        self.vals[self.offset[to] + from - self.first[to]]
    }

    /// The dense matrix `E[to][from]`.
    pub fn to_dense(&self) -> Vec<Vec<f64>> {
        (0..self.n)
            .map(|to| (0..self.n).map(|from| self.get(to, from)).collect())
            .collect()
    }

    /// `out = E v`.
    ///
    /// # Panics
    /// When `v` or `out` does not have [`TransitionMatrix::len`] entries.
    pub fn apply(&self, v: &[f64], out: &mut [f64]) {
        assert!(
            v.len() == self.n && out.len() == self.n,
            "dimension mismatch"
        );
        for (to, o) in out.iter_mut().enumerate() {
            let row = &self.vals[self.offset[to]..self.offset[to + 1]];
            *o = dot(row, &v[self.first[to]..=to]);
        }
    }

    /// `v ← E v` in place (the same arithmetic as [`TransitionMatrix::apply`]).
    ///
    /// # Panics
    /// When `v` does not have [`TransitionMatrix::len`] entries.
    pub fn apply_in_place(&self, v: &mut [f64]) {
        assert!(v.len() == self.n, "dimension mismatch");
        for to in (0..self.n).rev() {
            let row = &self.vals[self.offset[to]..self.offset[to + 1]];
            v[to] = dot(row, &v[self.first[to]..=to]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Σ_{n > N} w_n / w_N = Σ_{k ≥ 1} Π_{j=1..k} x/(N + j), summed to convergence (the exact
    /// relative tail, independent of the geometric bound).
    fn exact_relative_tail(x: f64, n: usize) -> f64 {
        let (mut term, mut sum, mut k) = (1.0_f64, 0.0_f64, 1_usize);
        loop {
            term *= x / (n + k) as f64;
            sum += term;
            if term < sum * 1e-20 {
                return sum;
            }
            k += 1;
        }
    }

    #[test]
    fn poisson_truncation_stops_where_the_exact_tail_is_below_tolerance() {
        for &x in &[0.5, 3.0, 20.0, 84.0, 150.0, 432.0, 699.0, 800.0, 2000.0] {
            for &tol in &[1e-8, 1e-14, 1e-16, 1e-18] {
                let t = poisson_terms(x, tol);
                let n = t.terms.len() - 1;
                // The exact neglected mass is below tol (relative to the kept mass) ...
                let tail = t.terms[n] * exact_relative_tail(x, n);
                assert!(
                    tail <= tol * t.sum,
                    "x {x} tol {tol}: tail {tail:e} at N = {n}"
                );
                assert!(t.tail_bound >= tail * (1.0 - 1e-12));
                // ... and stopping one or two jumps earlier would not do: N is the first index
                // where the exact tail is small enough, or the one after it (the geometric
                // bound is within a factor (N + 1)/(N + 1 − x) of the exact tail).
                let first_ok = (0..=n)
                    .find(|&m| {
                        m as f64 >= x && {
                            let kept: f64 = t.terms[..=m].iter().sum();
                            t.terms[m] * exact_relative_tail(x, m) <= tol * kept
                        }
                    })
                    .unwrap();
                assert!(
                    n <= first_ok + 1,
                    "x {x} tol {tol}: N = {n}, exact first {first_ok}"
                );
                // The kept mass is 1 up to the tolerance and rounding.
                assert!((t.sum + tail - 1.0).abs() < 1e-12, "x {x}: sum {}", t.sum);
            }
        }
        // The old test `1 − Σ ≤ 1e-16` never held at x = 150 and ran to the safety bound
        // x + 40√x + 50 = 690; the relative test stops near x + 9√x.
        let n = poisson_terms(150.0, 1e-16).terms.len() - 1;
        assert!(n < 150 + 10 * 13, "{n}");
    }

    #[test]
    fn large_means_start_at_the_mode() {
        // Around the threshold both branches give the same pmf (relative 1e-12).
        let a = poisson_terms(700.0, 1e-16);
        let b = poisson_terms(750.0, 1e-16);
        assert!((a.sum - 1.0).abs() < 1e-12 && (b.sum - 1.0).abs() < 1e-12);
        // w_n for x = 750 at n = 750 from ln w = −x + n ln x − ln n!, by direct summation.
        let ln_fact: f64 = (2..=750).map(|k| f64::from(k).ln()).sum();
        let want = (-750.0 + 750.0 * 750.0_f64.ln() - ln_fact).exp();
        assert!((b.terms[750] / want - 1.0).abs() < 1e-11);
        assert_eq!(poisson_terms(0.0, 1e-16).terms, vec![1.0]);
    }

    #[test]
    fn triangular_square_matches_dense_product() {
        let n = 4;
        let a: Vec<f64> = (0..n * n)
            .map(|k| {
                let (i, j) = (k / n, k % n);
                if j <= i {
                    0.1 * (1 + i + 2 * j) as f64
                } else {
                    0.0
                }
            })
            .collect();
        let sq = lower_triangular_square(n, &a);
        for i in 0..n {
            for j in 0..n {
                let want: f64 = (0..n).map(|k| a[i * n + k] * a[k * n + j]).sum();
                assert!((sq[i * n + j] - want).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn in_place_step_equals_out_of_place() {
        let mut g = Generator::new(4);
        g.add_rate(0, 1, 0.3).unwrap();
        g.add_rate(0, 3, 0.1).unwrap();
        g.add_rate(1, 2, 0.2).unwrap();
        g.add_rate(1, 3, 0.05).unwrap();
        g.add_rate(0, 1, 0.1).unwrap();
        assert_eq!(g.entry(0, 1), 0.4);
        assert!((g.diagonal(0) + 0.5).abs() < 1e-15);
        assert_eq!(g.nnz(), 4);
        let e = g.expm(2.0, DEFAULT_TOLERANCE).unwrap();
        let v = [0.7, 0.3, 0.0, 0.0];
        let mut out = [0.0; 4];
        e.apply(&v, &mut out);
        let mut w = v;
        e.apply_in_place(&mut w);
        for (a, b) in out.iter().zip(&w) {
            assert!((a - b).abs() < 1e-16);
        }
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        // exp(−0.5·2) stays in state 0.
        assert!((w[0] - 0.7 * (-1.0_f64).exp()).abs() < 1e-15);
        // Zero time and zero rates are the identity.
        let id = g.expm(0.0, DEFAULT_TOLERANCE).unwrap();
        assert_eq!(id.nnz(), 4);
        assert_eq!(
            Generator::new(2)
                .expm(3.0, DEFAULT_TOLERANCE)
                .unwrap()
                .get(1, 1),
            1.0
        );
    }
}
