//! Fast analysis of all candidate trees (SPEC §5): the 2·3ⁿ − 1 trees
//! `Sequence(Fallback(c_1, …, c_m), Return)`, with the return routed by which child succeeded.
//!
//! Candidates share prefixes: the trees are enumerated depth first over the places in tour
//! order, each child is pushed once onto the prefix it extends, and only the new child's work
//! is done. Two incremental analysers give p_s,T(t_max) and μ_T of every candidate:
//!
//! - [`DtmcAnalyser`] (the paper's method, mode F): the chain is uniformized once with a rate Λ
//!   that covers every state of every candidate; the probability of success at t_max is
//!   Σ_n Poisson(n; Λ·t_max)·P(absorbed in S by jump n). The jump-count distributions of a new
//!   child and its return follow from the previous child's by one recurrence each, so a push
//!   costs O(N) with N ≈ Λ·t_max + 6√(Λ·t_max) jumps. All terms are non-negative: no
//!   cancellation. μ_T is the closed form of SBT-MATH §3.2 along the routed paths.
//! - [`ScheduleAnalyser`] (exact, Engine B of SBT-MATH §4.4): the state is the start-time pmf of
//!   the next child on the grid; a push convolves it with the child's failure kernel and adds the
//!   success that completes (with the return) by t_max, using per-child kernels precomputed once.
//!
//! Both are checked in tests against independent whole-chain computations.

use crate::actions::{StepLaw, Tuple};

/// One Fallback child with the return that follows its success.
#[derive(Debug, Clone, PartialEq)]
pub struct ChildSpec {
    /// SBT tuple of the child (mode F analysis).
    pub tuple: Tuple,
    /// True law of the child on the grid (schedule analysis).
    pub law: StepLaw,
    /// SBT tuple of its return.
    pub ret_tuple: Tuple,
    /// True law of its return.
    pub ret_law: StepLaw,
}

/// Mean sojourn time p_s/μ + p_f/ν of a tuple (0·∞ := 0), 0 for an instantaneous leaf.
pub fn sojourn(t: &Tuple) -> f64 {
    let a = match t.mu {
        Some(mu) if t.p_success > 0.0 => t.p_success / mu,
        _ => 0.0,
    };
    let b = match t.nu {
        Some(nu) if t.p_failure > 0.0 => t.p_failure / nu,
        _ => 0.0,
    };
    a + b
}

/// Mean time to success 1/μ of a tuple (0 when instantaneous or impossible).
fn t_success(t: &Tuple) -> f64 {
    match t.mu {
        Some(mu) if t.p_success > 0.0 => 1.0 / mu,
        _ => 0.0,
    }
}

/// Mean time to failure 1/ν of a tuple (0 when instantaneous or impossible).
fn t_failure(t: &Tuple) -> f64 {
    match t.nu {
        Some(nu) if t.p_failure > 0.0 => 1.0 / nu,
        _ => 0.0,
    }
}

/// What an analyser says of one candidate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Score {
    /// p_s,T(t_max).
    pub p_success: f64,
    /// μ_T: inverse mean time to success (0 when success is impossible).
    pub mu: f64,
}

/// Closed-form success statistics along the routed paths (SBT-MATH §3.2, §3.4): the
/// probability that the tree succeeds, and Σ P_k·T_k over the success paths.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PathStats {
    /// Π p_f of the children so far (probability the next child is reached).
    reach: f64,
    /// Σ t_f of the children so far (time at which the next child starts on its path).
    t_reach: f64,
    /// Σ_k P_k over success paths.
    p: f64,
    /// Σ_k P_k·T_k over success paths.
    pt: f64,
}

impl PathStats {
    /// The empty prefix.
    pub fn root() -> Self {
        Self {
            reach: 1.0,
            ..Self::default()
        }
    }

    /// The prefix extended by `c`.
    #[must_use]
    pub fn push(&self, c: &ChildSpec) -> Self {
        let ps = self.reach * c.tuple.p_success * c.ret_tuple.p_success;
        let time = self.t_reach + t_success(&c.tuple) + t_success(&c.ret_tuple);
        Self {
            reach: self.reach * c.tuple.p_failure,
            t_reach: self.t_reach + t_failure(&c.tuple),
            p: self.p + ps,
            pt: self.pt + ps * time,
        }
    }

    /// Eventual success probability of the tree.
    pub fn p_success(&self) -> f64 {
        self.p
    }

    /// Mean time to success (MTTS), `None` when success is impossible.
    pub fn mtts(&self) -> Option<f64> {
        (self.p > 0.0).then(|| self.pt / self.p)
    }

    /// μ_T = 1/MTTS (0 when success is impossible).
    pub fn mu(&self) -> f64 {
        self.mtts()
            .map_or(0.0, |t| if t > 0.0 { 1.0 / t } else { f64::INFINITY })
    }
}

/// Poisson probabilities w_n = e^{−a} aⁿ/n! for n = 0..N, with N the first index past the mean
/// where the remaining tail is below `tol`. Computed in the log domain, so any `a` works.
pub fn poisson_weights(a: f64, tol: f64) -> Vec<f64> {
    if a <= 0.0 {
        return vec![1.0];
    }
    let mut out = Vec::new();
    let mut ln_w = -a;
    let mut cum = 0.0;
    let mut n = 0usize;
    loop {
        let w = ln_w.exp();
        out.push(w);
        cum += w;
        n += 1;
        if (n as f64) > a && 1.0 - cum <= tol {
            break;
        }
        // Stop safely far in the tail even if rounding keeps 1 − cum above tol.
        if (n as f64) > a + 40.0 * a.sqrt() + 50.0 {
            break;
        }
        ln_w += (a / n as f64).ln();
    }
    out
}

/// Incremental mode-F analysis by uniformization over the whole horizon.
#[derive(Debug, Clone)]
pub struct DtmcAnalyser {
    lambda: f64,
    /// tail[j] = Σ_{n ≥ j} w_n.
    tail: Vec<f64>,
}

/// The state of a prefix for [`DtmcAnalyser`].
#[derive(Debug, Clone)]
pub struct DtmcState {
    /// x[n]: probability the uniformized jump chain is in the last child after n jumps
    /// (empty for the root).
    x: Vec<f64>,
    /// Failure jump probability p_f·λ/Λ of the last child.
    f_last: f64,
    /// p_s,T(t_max) accumulated over the children.
    p: f64,
    stats: PathStats,
}

impl DtmcAnalyser {
    /// An analyser for children drawn from `children`, over horizon `t_max` seconds.
    pub fn new(children: &[ChildSpec], t_max: f64) -> Self {
        let mut lambda: f64 = 0.0;
        for c in children {
            for t in [&c.tuple, &c.ret_tuple] {
                let sj = sojourn(t);
                if sj > 0.0 {
                    lambda = lambda.max(1.0 / sj);
                }
            }
        }
        let weights = poisson_weights(lambda * t_max, 1e-16);
        let mut tail = vec![0.0; weights.len() + 1];
        for j in (0..weights.len()).rev() {
            tail[j] = tail[j + 1] + weights[j];
        }
        Self { lambda, tail }
    }

    /// Largest number of uniformized jumps considered (N; weights cover n = 0..=N).
    pub fn jumps(&self) -> usize {
        self.tail.len() - 2
    }

    /// The empty prefix.
    pub fn root(&self) -> DtmcState {
        DtmcState {
            x: Vec::new(),
            f_last: 0.0,
            p: 0.0,
            stats: PathStats::root(),
        }
    }

    /// The prefix extended by child `c`.
    pub fn push(&self, s: &DtmcState, c: &ChildSpec) -> DtmcState {
        let n = self.jumps();
        let sj = sojourn(&c.tuple);
        let rate = if sj > 0.0 { 1.0 / sj } else { 0.0 };
        let stay = 1.0 - rate / self.lambda;
        // Entry: the first child starts with mass 1; a later one is entered by the previous
        // child's failure jumps.
        let mut x = vec![0.0; n + 1];
        if s.x.is_empty() {
            x[0] = 1.0;
            for k in 1..=n {
                x[k] = stay * x[k - 1];
            }
        } else {
            for k in 1..=n {
                x[k] = stay * x[k - 1] + s.f_last * s.x[k - 1];
            }
        }
        let to_return = c.tuple.p_success * rate / self.lambda;
        let p_new = if sojourn(&c.ret_tuple) > 0.0 {
            let r_rate = 1.0 / sojourn(&c.ret_tuple);
            let r_stay = 1.0 - r_rate / self.lambda;
            let to_success = c.ret_tuple.p_success * r_rate / self.lambda;
            // y[k]: in the return after k jumps; success jump from there at k → absorbed by
            // jump k + 1, counted with weight Σ_{n ≥ k+1} w_n.
            let mut y = 0.0;
            let mut acc = 0.0;
            for k in 1..=n {
                y = r_stay * y + to_return * x[k - 1];
                acc += y * self.tail[k + 1];
            }
            to_success * acc
        } else {
            // Instantaneous return: absorbed with the child's success jump (times its p_s).
            let mut acc = 0.0;
            for k in 1..=n {
                acc += x[k - 1] * self.tail[k];
            }
            to_return * c.ret_tuple.p_success * acc
        };
        DtmcState {
            x,
            f_last: c.tuple.p_failure * rate / self.lambda,
            p: s.p + p_new,
            stats: s.stats.push(c),
        }
    }

    /// The score of the tree whose children are the prefix.
    pub fn score(&self, s: &DtmcState) -> Score {
        Score {
            p_success: s.p.clamp(0.0, 1.0),
            mu: s.stats.mu(),
        }
    }
}

/// Incremental exact analysis on the time grid (Engine B).
#[derive(Debug, Clone)]
pub struct ScheduleAnalyser {
    k: usize,
    dt: f64,
}

/// Per-child precomputation for [`ScheduleAnalyser`]: for q = 0..K, the probability that the
/// child and then its return both succeed within q steps, and the same weighted by the time
/// taken.
#[derive(Debug, Clone, PartialEq)]
pub struct ChildKernel {
    h: Vec<f64>,
    ht: Vec<f64>,
    failure: Vec<f64>,
}

/// The state of a prefix for [`ScheduleAnalyser`].
#[derive(Debug, Clone)]
pub struct ScheduleState {
    /// Start-time pmf of the next child, steps 0..=K.
    start: Vec<f64>,
    /// p_s,T(t_max) so far.
    p: f64,
    /// E[T · 1{success by t_max}] so far.
    pt: f64,
}

impl ScheduleAnalyser {
    /// An analyser on the grid of `steps` steps of `dt` seconds.
    pub fn new(steps: usize, dt: f64) -> Self {
        Self { k: steps, dt }
    }

    /// Precomputes a child's kernel (O(K · support)).
    pub fn kernel(&self, c: &ChildSpec) -> ChildKernel {
        let k = self.k;
        // Return success CDF (probability and time-weighted) by step q.
        let mut g = vec![0.0; k + 1];
        let mut gt = vec![0.0; k + 1];
        let mut cum = 0.0;
        let mut cumt = 0.0;
        for q in 0..=k {
            if let Some(&s) = c.ret_law.success.get(q) {
                cum += s;
                cumt += s * q as f64 * self.dt;
            }
            g[q] = cum;
            gt[q] = cumt;
        }
        let mut h = vec![0.0; k + 1];
        let mut ht = vec![0.0; k + 1];
        for (d, &s) in c.law.success.iter().enumerate().take(k + 1) {
            if s == 0.0 {
                continue;
            }
            let td = d as f64 * self.dt;
            for q in d..=k {
                h[q] += s * g[q - d];
                ht[q] += s * (td * g[q - d] + gt[q - d]);
            }
        }
        let mut failure = c.law.failure.clone();
        failure.truncate(k + 1);
        ChildKernel { h, ht, failure }
    }

    /// The empty prefix: the first child starts at t = 0.
    pub fn root(&self) -> ScheduleState {
        let mut start = vec![0.0; self.k + 1];
        start[0] = 1.0;
        ScheduleState {
            start,
            p: 0.0,
            pt: 0.0,
        }
    }

    /// The prefix extended by a child with precomputed kernel `kc`.
    pub fn push(&self, s: &ScheduleState, kc: &ChildKernel) -> ScheduleState {
        let k = self.k;
        let mut p = s.p;
        let mut pt = s.pt;
        let mut next = vec![0.0; k + 1];
        for (j, &a) in s.start.iter().enumerate() {
            if a == 0.0 {
                continue;
            }
            p += a * kc.h[k - j];
            pt += a * (j as f64 * self.dt * kc.h[k - j] + kc.ht[k - j]);
            for (d, &f) in kc.failure.iter().enumerate() {
                if j + d > k {
                    break;
                }
                next[j + d] += a * f;
            }
        }
        ScheduleState { start: next, p, pt }
    }

    /// The score of the tree whose children are the prefix: exact p_s,T(t_max) and the inverse
    /// of the mean time to success among successes by t_max.
    pub fn score(&self, s: &ScheduleState) -> Score {
        Score {
            p_success: s.p.clamp(0.0, 1.0),
            mu: if s.p > 0.0 && s.pt > 0.0 {
                s.p / s.pt
            } else {
                0.0
            },
        }
    }
}

#[cfg(test)]
#[expect(
    clippy::needless_range_loop,
    reason = "the reference computations are dense matrix and convolution loops, clearer with indices"
)]
mod tests {
    use super::*;

    fn exp_child(ps: f64, mu: f64, nu: f64, r: Option<(f64, f64, f64)>) -> ChildSpec {
        let tuple = Tuple {
            p_success: ps,
            p_failure: 1.0 - ps,
            mu: Some(mu),
            nu: Some(nu),
        };
        let ret_tuple = match r {
            Some((p, m, n)) => Tuple {
                p_success: p,
                p_failure: 1.0 - p,
                mu: Some(m),
                nu: Some(n),
            },
            None => Tuple {
                p_success: 1.0,
                p_failure: 0.0,
                mu: None,
                nu: None,
            },
        };
        ChildSpec {
            tuple,
            law: StepLaw {
                success: vec![0.0],
                failure: vec![0.0],
            },
            ret_tuple,
            ret_law: StepLaw {
                success: vec![1.0],
                failure: vec![0.0],
            },
        }
    }

    /// Dense mode-F generator of the routed chain and p_s(t) by a Taylor series with scaling
    /// and squaring (independent of the uniformization above).
    fn dense_p_success(children: &[ChildSpec], t: f64) -> f64 {
        // States: c_1, R_1, c_2, R_2, ..., S, F.
        let m = children.len();
        let n = 2 * m + 2;
        let (s_abs, f_abs) = (2 * m, 2 * m + 1);
        let mut g = vec![vec![0.0; n]; n];
        for (k, c) in children.iter().enumerate() {
            let ck = 2 * k;
            let rk = 2 * k + 1;
            let lam = 1.0 / sojourn(&c.tuple);
            let fail_to = if k + 1 < m { 2 * (k + 1) } else { f_abs };
            let succ_to = if sojourn(&c.ret_tuple) > 0.0 {
                rk
            } else {
                s_abs
            };
            let p_ret = if succ_to == s_abs {
                c.ret_tuple.p_success
            } else {
                1.0
            };
            g[ck][succ_to] += c.tuple.p_success * lam * p_ret;
            g[ck][f_abs] += c.tuple.p_success * lam * (1.0 - p_ret);
            g[ck][fail_to] += c.tuple.p_failure * lam;
            g[ck][ck] -= lam;
            if succ_to == rk {
                let lr = 1.0 / sojourn(&c.ret_tuple);
                g[rk][s_abs] += c.ret_tuple.p_success * lr;
                g[rk][f_abs] += c.ret_tuple.p_failure * lr;
                g[rk][rk] -= lr;
            }
        }
        // π(t) = π0 exp(G t) (row vector); scaling and squaring of a Taylor series.
        let mut s = 0;
        let norm: f64 = (0..n).map(|i| -g[i][i]).fold(0.0, f64::max) * t;
        while norm / f64::from(1u32 << s) > 0.5 {
            s += 1;
        }
        let h = t / f64::from(1u32 << s);
        let mut e = vec![vec![0.0; n]; n];
        let mut term: Vec<Vec<f64>> = (0..n)
            .map(|i| (0..n).map(|j| if i == j { 1.0 } else { 0.0 }).collect())
            .collect();
        for i in 0..n {
            e[i][i] = 1.0;
        }
        for k in 1..30 {
            let mut next = vec![vec![0.0; n]; n];
            for i in 0..n {
                for l in 0..n {
                    if term[i][l] != 0.0 {
                        for j in 0..n {
                            next[i][j] += term[i][l] * g[l][j] * h / f64::from(k);
                        }
                    }
                }
            }
            term = next;
            for i in 0..n {
                for j in 0..n {
                    e[i][j] += term[i][j];
                }
            }
        }
        for _ in 0..s {
            let mut sq = vec![vec![0.0; n]; n];
            for i in 0..n {
                for l in 0..n {
                    for j in 0..n {
                        sq[i][j] += e[i][l] * e[l][j];
                    }
                }
            }
            e = sq;
        }
        e[0][s_abs]
    }

    #[test]
    fn poisson_weights_sum_to_one() {
        for a in [0.0, 0.3, 5.0, 200.0, 2000.0] {
            let w = poisson_weights(a, 1e-16);
            let s: f64 = w.iter().sum();
            assert!((s - 1.0).abs() < 1e-12, "a = {a}: {s}");
        }
    }

    #[test]
    fn dtmc_prefix_sharing_matches_dense_chain() {
        let pool = [
            exp_child(0.9, 0.02, 1.0 / 115.0, None),
            exp_child(0.28, 1.0 / 230.0, 0.03, Some((0.9, 0.05, 0.005))),
            exp_child(0.9, 0.1, 1.0 / 23.0, Some((0.85, 0.03, 0.005))),
            exp_child(0.5, 0.2, 0.2, Some((0.99, 1.0, 0.005))),
            exp_child(0.0001, 0.01, 0.05, Some((0.95, 0.1, 0.005))),
        ];
        let an = DtmcAnalyser::new(&pool, 200.0);
        // Every ordered selection of up to 4 children from the pool (with repeats).
        let mut checked = 0;
        let mut stack = vec![(an.root(), Vec::<usize>::new())];
        while let Some((state, seq)) = stack.pop() {
            if !seq.is_empty() {
                let children: Vec<ChildSpec> = seq.iter().map(|&i| pool[i].clone()).collect();
                let want = dense_p_success(&children, 200.0);
                let got = an.score(&state).p_success;
                assert!((got - want).abs() < 1e-10, "{seq:?}: {got} vs {want}");
                checked += 1;
            }
            if seq.len() < 4 {
                for (i, c) in pool.iter().enumerate() {
                    let mut s2 = seq.clone();
                    s2.push(i);
                    stack.push((an.push(&state, c), s2));
                }
            }
        }
        assert_eq!(checked, 5 + 25 + 125 + 625);
    }

    #[test]
    fn path_stats_match_sbt_math_fallback_example() {
        // FB2 of SBT-MATH §2.9 with instantaneous returns: p_s = .92, MTTS = 11.5652174.
        let a = exp_child(0.8, 0.1, 0.5, None);
        let b = exp_child(0.6, 0.05, 0.2, None);
        let s = PathStats::root().push(&a).push(&b);
        assert!((s.p_success() - 0.92).abs() < 1e-12);
        assert!((s.mtts().unwrap() - 11.565_217_391_3).abs() < 1e-9);
    }

    fn law_child(success: Vec<f64>, failure: Vec<f64>, ret: (Vec<f64>, Vec<f64>)) -> ChildSpec {
        let mut c = exp_child(0.5, 1.0, 1.0, None);
        c.law = StepLaw { success, failure };
        c.ret_law = StepLaw {
            success: ret.0,
            failure: ret.1,
        };
        c
    }

    /// Direct evaluation of a routed chain on the grid (no prefix sharing, no precomputed
    /// kernels): propagate the start pmf leaf by leaf and convolve explicitly.
    fn direct_schedule(children: &[ChildSpec], k: usize) -> f64 {
        let mut start = vec![0.0; k + 1];
        start[0] = 1.0;
        let mut p = 0.0;
        for c in children {
            let mut out_s = vec![0.0; k + 1];
            let mut out_f = vec![0.0; k + 1];
            for j in 0..=k {
                for d in 0..c.law.success.len() {
                    if j + d <= k {
                        out_s[j + d] += start[j] * c.law.success[d];
                        out_f[j + d] += start[j] * c.law.failure[d];
                    }
                }
            }
            for j in 0..=k {
                for (e, &r) in c.ret_law.success.iter().enumerate() {
                    if j + e <= k {
                        p += out_s[j] * r;
                    }
                }
            }
            start = out_f;
        }
        p
    }

    #[test]
    fn schedule_prefix_sharing_matches_direct_convolution() {
        let pool = [
            law_child(
                vec![0.0, 0.1, 0.2, 0.1],
                vec![0.0, 0.0, 0.1, 0.5],
                (vec![1.0], vec![0.0]),
            ),
            law_child(
                vec![0.0, 0.05, 0.05, 0.05, 0.05, 0.05],
                vec![0.0, 0.01, 0.01, 0.01, 0.01, 0.71],
                (vec![0.0, 0.0, 0.0, 0.9], vec![0.0, 0.04, 0.03, 0.03]),
            ),
            law_child(
                vec![0.0; 9],
                {
                    let mut f = vec![0.0; 9];
                    f[8] = 1.0;
                    f
                },
                (vec![0.0, 0.95], vec![0.0, 0.05]),
            ),
        ];
        let k = 20;
        let an = ScheduleAnalyser::new(k, 1.0);
        let kernels: Vec<ChildKernel> = pool.iter().map(|c| an.kernel(c)).collect();
        let mut stack = vec![(an.root(), Vec::<usize>::new())];
        let mut checked = 0;
        while let Some((state, seq)) = stack.pop() {
            if !seq.is_empty() {
                let children: Vec<ChildSpec> = seq.iter().map(|&i| pool[i].clone()).collect();
                let want = direct_schedule(&children, k);
                let got = an.score(&state).p_success;
                assert!((got - want).abs() < 1e-14, "{seq:?}: {got} vs {want}");
                checked += 1;
            }
            if seq.len() < 5 {
                for (i, kc) in kernels.iter().enumerate() {
                    let mut s2 = seq.clone();
                    s2.push(i);
                    stack.push((an.push(&state, kc), s2));
                }
            }
        }
        assert_eq!(checked, 3 + 9 + 27 + 81 + 243);
    }
}
