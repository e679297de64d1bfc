//! Fast analysis of all candidate trees (docs/sbt-math.md §10): the 2·3ⁿ − 1 trees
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
//!   cancellation. μ_T is the closed form of docs/sbt-math.md §4.1 along the routed paths.
//! - [`ScheduleAnalyser`] (exact, the schedule engine of docs/sbt-math.md §7): the state is the start-time pmf of
//!   the next child on the grid; a push convolves it with the child's failure kernel and adds the
//!   success that completes (with the return) by t_max, using per-child kernels precomputed once.
//!
//! Both are checked in tests against independent whole-chain computations.

use super::{ActionSet, Engine, PlannerParams, Step};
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

/// Closed-form success statistics along the routed paths (docs/sbt-math.md §4.1, §4.4): the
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

/// Relative tolerance of the Poisson truncation of [`DtmcAnalyser`]: the jumps stop once the
/// neglected Poisson mass is below 1e-16 of the kept mass (judged by a rigorous tail bound,
/// [`person_search_sbt::poisson_terms`]), so p_s,T(t_max) loses at most that much.
pub const POISSON_TOLERANCE: f64 = 1e-16;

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
        let weights = person_search_sbt::poisson_terms(lambda * t_max, POISSON_TOLERANCE).terms;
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

/// How [`choose`] searches the candidates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Search {
    /// Branch-and-bound in parallel ([`best_tree`]).
    Pruned,
    /// Every candidate, one thread ([`best_tree_full`]).
    Full,
}

/// The best of the 2·3ⁿ − 1 candidate trees over `order` (docs/sbt-math.md §10): largest p_s,T(t_max),
/// then larger μ_T, then fewer leaves; the first found in the enumeration order wins the
/// remaining ties. Both searches give the same choice.
pub fn choose(
    actions: &ActionSet,
    order: &[usize],
    engine: Engine,
    params: &PlannerParams,
    search: Search,
) -> Choice {
    fn run<A: Incremental>(an: &A, cs: &CandidateSteps, search: Search) -> Choice {
        match search {
            Search::Pruned => best_tree(an, cs),
            Search::Full => best_tree_full(an, cs),
        }
    }
    let mut all = vec![Step::Wait { place: 0 }];
    let mut last_pairs = vec![0];
    last_pairs.extend_from_slice(order);
    for (a, &i) in last_pairs.iter().enumerate() {
        for &j in &order[a.min(order.len())..] {
            if j != i {
                all.push(Step::Search { from: i, to: j });
            }
        }
    }
    for &i in order {
        all.push(Step::Wait { place: i });
    }
    let mut specs: Vec<ChildSpec> = all.iter().map(|&s| actions.child_spec(s)).collect();
    let cs = CandidateSteps::new(order, |s| {
        all.iter()
            .position(|&t| t == s)
            .expect("every step of the enumeration was prepared")
    });
    // A search from P0 as the tree's first child starts the run (nobody found in its first τ
    // seconds on the found layer): its own pool entries.
    let first: Vec<usize> = order
        .iter()
        .map(|&j| {
            specs.push(actions.first_search_spec(0, j));
            specs.len() - 1
        })
        .collect();
    let cs = cs.with_first(first);
    match engine {
        Engine::Dtmc => {
            let an = DtmcAnalyser::new(&specs, params.actions.t_max);
            run(
                &DtmcPool {
                    analyser: &an,
                    pool: &specs,
                },
                &cs,
                search,
            )
        }
        Engine::Schedule => {
            let an = ScheduleAnalyser::new(params.actions.steps(), params.actions.dt);
            let kernels: Vec<ChildKernel> = specs.iter().map(|c| an.kernel(c)).collect();
            run(
                &SchedulePool {
                    analyser: &an,
                    kernels: &kernels,
                },
                &cs,
                search,
            )
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Choosing the best candidate: full enumeration (the reference) and branch-and-bound.
// ---------------------------------------------------------------------------------------------

/// An incremental analyser over a pool of children (indices into the pool), with what
/// branch-and-bound needs.
pub trait Incremental: Sync {
    /// The state of a prefix.
    type State: Clone + Send + Sync;
    /// The empty prefix.
    fn root(&self) -> Self::State;
    /// The prefix extended by pool child `child`.
    fn push(&self, s: &Self::State, child: usize) -> Self::State;
    /// The score of the tree whose children are the prefix.
    fn score(&self, s: &Self::State) -> Score;
    /// `u[q]`: the probability that pool child `child`, started alone at time 0, succeeds and
    /// its return completes within the time index `q` of [`Self::gain_bound`] (one value for
    /// an analyser that only bounds at the horizon).
    fn solo(&self, child: usize) -> Vec<f64>;
    /// An upper bound on what any extension of `s` can add to p_s,T(t_max), given `u`: the
    /// elementwise `1 − Π(1 − solo(d))` over every child d that may follow (see
    /// [`best_tree`]).
    fn gain_bound(&self, s: &Self::State, u: &[f64]) -> f64;
}

/// [`DtmcAnalyser`] over a pool of children.
#[derive(Debug, Clone, Copy)]
pub struct DtmcPool<'a> {
    /// The analyser.
    pub analyser: &'a DtmcAnalyser,
    /// The children.
    pub pool: &'a [ChildSpec],
}

impl Incremental for DtmcPool<'_> {
    type State = DtmcState;
    fn root(&self) -> DtmcState {
        self.analyser.root()
    }
    fn push(&self, s: &DtmcState, child: usize) -> DtmcState {
        self.analyser.push(s, &self.pool[child])
    }
    fn score(&self, s: &DtmcState) -> Score {
        self.analyser.score(s)
    }
    fn solo(&self, child: usize) -> Vec<f64> {
        let s = self.analyser.push(&self.analyser.root(), &self.pool[child]);
        vec![s.p]
    }
    fn gain_bound(&self, s: &DtmcState, u: &[f64]) -> f64 {
        self.analyser.reach_by_horizon(s) * u[0]
    }
}

/// [`ScheduleAnalyser`] over a pool of precomputed child kernels.
#[derive(Debug, Clone, Copy)]
pub struct SchedulePool<'a> {
    /// The analyser.
    pub analyser: &'a ScheduleAnalyser,
    /// The children's kernels.
    pub kernels: &'a [ChildKernel],
}

impl Incremental for SchedulePool<'_> {
    type State = ScheduleState;
    fn root(&self) -> ScheduleState {
        self.analyser.root()
    }
    fn push(&self, s: &ScheduleState, child: usize) -> ScheduleState {
        self.analyser.push(s, &self.kernels[child])
    }
    fn score(&self, s: &ScheduleState) -> Score {
        self.analyser.score(s)
    }
    fn solo(&self, child: usize) -> Vec<f64> {
        self.kernels[child].h.clone()
    }
    fn gain_bound(&self, s: &ScheduleState, u: &[f64]) -> f64 {
        let k = self.analyser.k;
        s.start
            .iter()
            .enumerate()
            .filter(|&(_, &a)| a > 0.0)
            .map(|(j, &a)| a * u[k - j])
            .sum()
    }
}

impl DtmcAnalyser {
    /// P(the child after the prefix is entered by t_max): Σ_k P(entered at jump k)·P(N ≥ k)
    /// with N the Poisson jump count over the horizon (1 for the empty prefix).
    pub fn reach_by_horizon(&self, s: &DtmcState) -> f64 {
        if s.x.is_empty() {
            return 1.0;
        }
        let n = self.jumps();
        let mut acc = 0.0;
        for k in 1..=n {
            acc += s.x[k - 1] * self.tail[k];
        }
        s.f_last * acc
    }
}

/// The candidates' children: W_0 and, per place of the tour, its search from each possible
/// predecessor and its wait, as indices into the analyser's pool.
#[derive(Debug, Clone)]
pub struct CandidateSteps {
    /// The tour: place indices (≥ 1) in visiting order.
    pub order: Vec<usize>,
    /// Pool index of W_0.
    pub w0: usize,
    /// `search[a][l]`: pool index of the search from `[0, order…][a]` to `order[l]` (a ≤ l).
    pub search: Vec<Vec<usize>>,
    /// `wait[l]`: pool index of the wait at `order[l]`.
    pub wait: Vec<usize>,
    /// `first[l]`: pool index of the search from the help location to `order[l]` as the tree's
    /// first child (no wait at P0 before it), which starts the run; `search[0]` unless set
    /// ([`Self::with_first`]).
    pub first: Vec<usize>,
}

impl CandidateSteps {
    /// The steps of `order` with pool indices given by `index` (called for W_0, every search
    /// `last → order[l]` with `last` the help location or an earlier place, and every wait).
    pub fn new(order: &[usize], mut index: impl FnMut(Step) -> usize) -> Self {
        let n = order.len();
        let w0 = index(Step::Wait { place: 0 });
        let mut search = vec![Vec::new(); n + 1];
        for (a, row) in search.iter_mut().enumerate() {
            let from = if a == 0 { 0 } else { order[a - 1] };
            *row = (0..n)
                .map(|l| {
                    if l + 1 > a {
                        index(Step::Search { from, to: order[l] })
                    } else {
                        usize::MAX
                    }
                })
                .collect();
        }
        let wait = order
            .iter()
            .map(|&p| index(Step::Wait { place: p }))
            .collect();
        Self {
            order: order.to_vec(),
            w0,
            first: search[0].clone(),
            search,
            wait,
        }
    }

    /// The same steps with `first` as the pool indices of the first searches (see
    /// [`Self::first`]).
    ///
    /// # Panics
    /// If `first` does not have one index per place.
    #[must_use]
    pub fn with_first(mut self, first: Vec<usize>) -> Self {
        assert_eq!(first.len(), self.order.len(), "one first search per place");
        self.first = first;
        self
    }

    /// Pool index of the search from the prefix's last place (position `last` in
    /// `[0, order…]`) to `order[level]`; `prefix_empty`: the tree has no child yet (then a
    /// search from P0 is the first child, [`Self::first`]).
    fn search_index(&self, last: usize, level: usize, prefix_empty: bool) -> usize {
        if last == 0 && prefix_empty {
            self.first[level]
        } else {
            self.search[last][level]
        }
    }

    /// Number of candidate trees, 2·3ⁿ − 1.
    pub fn count(&self) -> usize {
        2 * 3usize.pow(self.order.len() as u32) - 1
    }
}

/// The chosen candidate and how it was found.
#[derive(Debug, Clone, PartialEq)]
pub struct Choice {
    /// Its Fallback children.
    pub steps: Vec<Step>,
    /// Its score.
    pub score: Score,
    /// Number of candidate trees it was chosen from (2·3ⁿ − 1, pruned ones included).
    pub candidates: usize,
    /// Number of trees actually analysed (pushed); equals `candidates` without pruning. With
    /// pruning it depends on how soon the threads found good trees, so it may vary between
    /// runs (the choice does not).
    pub analysed: usize,
}

/// The ranking of the candidates: larger p_s,T(t_max), then larger μ_T (both compared with a
/// tolerance of 1e-12), then fewer leaves; offered in enumeration order, a candidate replaces
/// the best so far only when it is better, so the first found wins the remaining ties.
const TIE_EPS: f64 = 1e-12;

fn better(score: Score, len: usize, best: Score, best_len: usize) -> bool {
    let eps = TIE_EPS;
    if score.p_success > best.p_success + eps {
        true
    } else if score.p_success + eps < best.p_success {
        false
    } else if score.mu > best.mu * (1.0 + eps) + eps {
        true
    } else if score.mu * (1.0 + eps) + eps < best.mu {
        false
    } else {
        len < best_len
    }
}

/// The fold of the ranking over candidates offered in enumeration order.
#[derive(Debug, Clone)]
struct Fold {
    steps: Vec<Step>,
    score: Score,
    /// Smallest p_success of the best so far after the first candidate (for the certificate
    /// of [`best_tree`]).
    low: f64,
}

impl Fold {
    fn new() -> Self {
        Self {
            steps: vec![Step::Wait { place: 0 }],
            score: Score {
                p_success: -1.0,
                mu: 0.0,
            },
            low: f64::INFINITY,
        }
    }

    fn offer(&mut self, score: Score, steps: &[Step]) {
        if better(score, steps.len(), self.score, self.steps.len()) {
            self.score = score;
            self.steps.clear();
            self.steps.extend_from_slice(steps);
            self.low = self.low.min(score.p_success);
        }
    }
}

/// Depth-first enumeration of the candidates: W_0 in or out, then each place in order skipped,
/// searched through, or searched to and waited at. Every non-empty tree is offered to `visit`
/// exactly once, right after its last child was pushed. `descend(state, level, last)` is asked
/// before a subtree of later places is entered (`last`: position in `[0, order…]` of the last
/// place searched to) and may refuse it.
fn walk<A: Incremental>(
    an: &A,
    cs: &CandidateSteps,
    level: usize,
    last: usize,
    state: &A::State,
    steps: &mut Vec<Step>,
    descend: &mut impl FnMut(&A::State, usize, usize) -> bool,
    visit: &mut impl FnMut(&A::State, &[Step]),
) {
    let Some(&i) = cs.order.get(level) else {
        return;
    };
    if !descend(state, level, last) {
        return;
    }
    let from = if last == 0 { 0 } else { cs.order[last - 1] };
    // Skip place i.
    walk(an, cs, level + 1, last, state, steps, descend, visit);
    // Search through to i.
    let through = an.push(state, cs.search_index(last, level, steps.is_empty()));
    steps.push(Step::Search { from, to: i });
    visit(&through, steps);
    walk(
        an,
        cs,
        level + 1,
        level + 1,
        &through,
        steps,
        descend,
        visit,
    );
    // Search to i and wait there.
    let waited = an.push(&through, cs.wait[level]);
    steps.push(Step::Wait { place: i });
    visit(&waited, steps);
    walk(an, cs, level + 1, level + 1, &waited, steps, descend, visit);
    steps.pop();
    steps.pop();
}

/// The best candidate by full enumeration of all 2·3ⁿ − 1 trees (one thread; the reference
/// [`best_tree`] is tested against).
pub fn best_tree_full<A: Incremental>(an: &A, cs: &CandidateSteps) -> Choice {
    let mut fold = Fold::new();
    let mut steps = Vec::new();
    let mut analysed = 0;
    let mut visit = |s: &A::State, st: &[Step]| {
        analysed += 1;
        fold.offer(an.score(s), st);
    };
    let root = an.root();
    walk(
        an,
        cs,
        0,
        0,
        &root,
        &mut steps,
        &mut |_, _, _| true,
        &mut visit,
    );
    let w0 = an.push(&root, cs.w0);
    steps.push(Step::Wait { place: 0 });
    visit(&w0, &steps);
    walk(
        an,
        cs,
        0,
        0,
        &w0,
        &mut steps,
        &mut |_, _, _| true,
        &mut visit,
    );
    Choice {
        steps: fold.steps,
        score: fold.score,
        candidates: cs.count(),
        analysed,
    }
}

/// Candidates kept within this much of the best p_s,T(t_max) found so far; the rest cannot be
/// chosen (see [`best_tree`]).
const KEEP_WITHIN: f64 = 1e-9;
/// Absolute slack added to every bound for the rounding of the analysers' sums.
const BOUND_SLACK: f64 = 1e-11;

/// `rest[level][last]`: `u_R = 1 − Π_{c ∈ R}(1 − solo(c))`, elementwise, over the children R
/// that can follow a prefix at `level` whose last place is `last` (searches from `last` or a
/// later place to a later place, waits at later places).
fn rest_bounds<A: Incremental>(an: &A, cs: &CandidateSteps) -> Vec<Vec<Vec<f64>>> {
    let n = cs.order.len();
    let mut cache = std::collections::BTreeMap::new();
    let mut get = |c: usize| -> Vec<f64> { cache.entry(c).or_insert_with(|| an.solo(c)).clone() };
    let len = get(cs.w0).len();
    let mut out = vec![vec![Vec::new(); n + 1]; n + 1];
    for (level, row) in out.iter_mut().enumerate() {
        // Children among the later places themselves: searches between them, their waits.
        let mut miss = vec![1.0; len];
        let mul = |u: &[f64], miss: &mut Vec<f64>| {
            for (m, &x) in miss.iter_mut().zip(u) {
                *m *= 1.0 - x.clamp(0.0, 1.0);
            }
        };
        for l in level..n {
            mul(&get(cs.wait[l]), &mut miss);
            for a in level + 1..=l {
                mul(&get(cs.search[a][l]), &mut miss);
            }
        }
        for (last, slot) in row.iter_mut().enumerate().take(level + 1) {
            let mut m = miss.clone();
            for l in level..n {
                mul(&get(cs.search[last][l]), &mut m);
                // From P0 the next search may be the tree's first child: both laws count.
                if last == 0 && cs.first[l] != cs.search[0][l] {
                    mul(&get(cs.first[l]), &mut m);
                }
            }
            *slot = m.iter().map(|&x| 1.0 - x).collect();
        }
    }
    out
}

/// What [`best_tree`] splits the enumeration into, in enumeration order: a tree above the split
/// depth, or the subtree below a prefix (state, level, last, steps).
enum Item<S> {
    Tree(Score, Vec<Step>),
    Task(S, usize, usize, Vec<Step>),
}

/// The best candidate by branch-and-bound, in parallel over prefixes: the same tree (and score)
/// as [`best_tree_full`], whatever the number of threads.
///
/// **The bound.** Take a prefix (c_1 … c_m) and any extension (c_1 … c_m, d_1 … d_r) with the
/// d_j drawn from the children R that can follow it. The extension succeeds by t_max only if
/// control reaches d_1 by t_max (probability `reach`) and then some d_j, started at its own
/// start time τ_j ≥ τ_1, succeeds with its return within t_max − τ_j ≤ t_max. Every child's
/// run is independent of the others and of when it starts (both engines compose independent,
/// time-homogeneous leaf laws, whatever those laws are: exponential tuples, the schedule's
/// arbitrary step pmfs, the found-person layer's delayed Gamma-mixture waits), so with
/// s_d(t) = P(d alone succeeds with its return within t),
///
/// ```text
/// p(extension) − p(prefix) ≤ E[1{τ_1 ≤ t_max} · (1 − Π_{d ∈ R}(1 − s_d(t_max − τ_1)))]
/// ```
///
/// The schedule engine evaluates this on the grid (`Σ_j start[j]·u_R[K − j]`); the dtmc engine
/// uses s_d(t_max), P(τ_1 ≤ t_max)·u_R. A subtree is pruned when p(prefix) + bound is below the
/// best p_s,T(t_max) found so far minus 1e-9.
///
/// **The same choice.** The ranking (p_s,T(t_max), then μ_T, then fewer leaves) compares with a tolerance, so it is not a
/// total order, and the choice is a fold in enumeration order. Every tree with p ≥ p* − 1e-9
/// (p* the largest p) is analysed and kept, in enumeration order (tasks are joined in order);
/// the fold over them equals the fold over all trees when the first kept tree and every best
/// of the fold are at least 2·10⁻¹² above p* − 1e-9: the others, below p* − 1e-9, then never
/// beat the best so far. This is checked; if it fails (a chain of 500 near-ties), the full
/// enumeration decides.
pub fn best_tree<A: Incremental>(an: &A, cs: &CandidateSteps) -> Choice {
    use rayon::prelude::*;
    use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
    let n = cs.order.len();
    if n < 3 {
        return best_tree_full(an, cs);
    }
    let rest = rest_bounds(an, cs);
    // Best p so far (non-negative doubles order like their bits).
    let best_bits = AtomicU64::new(0);
    let analysed = AtomicUsize::new(0);
    let raise = |p: f64| {
        if p > 0.0 {
            best_bits.fetch_max(p.to_bits(), Ordering::Relaxed);
        }
    };
    let best_p = || f64::from_bits(best_bits.load(Ordering::Relaxed));
    // Tasks: the subtrees at a fixed depth, in enumeration order, with the trees above them.
    let depth = if n >= 10 { 4 } else { (n - 2).min(3) };
    let mut items: Vec<Item<A::State>> = Vec::new();
    {
        fn split<A: Incremental>(
            an: &A,
            cs: &CandidateSteps,
            depth: usize,
            level: usize,
            last: usize,
            state: &A::State,
            steps: &mut Vec<Step>,
            items: &mut Vec<Item<A::State>>,
        ) {
            if level == depth {
                items.push(Item::Task(state.clone(), level, last, steps.clone()));
                return;
            }
            let i = cs.order[level];
            let from = if last == 0 { 0 } else { cs.order[last - 1] };
            split(an, cs, depth, level + 1, last, state, steps, items);
            let through = an.push(state, cs.search_index(last, level, steps.is_empty()));
            steps.push(Step::Search { from, to: i });
            items.push(Item::Tree(an.score(&through), steps.clone()));
            split(an, cs, depth, level + 1, level + 1, &through, steps, items);
            let waited = an.push(&through, cs.wait[level]);
            steps.push(Step::Wait { place: i });
            items.push(Item::Tree(an.score(&waited), steps.clone()));
            split(an, cs, depth, level + 1, level + 1, &waited, steps, items);
            steps.pop();
            steps.pop();
        }
        let root = an.root();
        let mut steps = Vec::new();
        split(an, cs, depth, 0, 0, &root, &mut steps, &mut items);
        let w0 = an.push(&root, cs.w0);
        steps.push(Step::Wait { place: 0 });
        items.push(Item::Tree(an.score(&w0), steps.clone()));
        split(an, cs, depth, 0, 0, &w0, &mut steps, &mut items);
    }
    for it in &items {
        if let Item::Tree(s, _) = it {
            raise(s.p_success);
            analysed.fetch_add(1, Ordering::Relaxed);
        }
    }
    // Each task: its kept trees (p ≥ best so far − KEEP_WITHIN at the time), in order.
    let task = |it: &Item<A::State>| match it {
        Item::Tree(s, st) => vec![(*s, st.clone())],
        Item::Task(state, level, last, prefix) => {
            let mut out: Vec<(Score, Vec<Step>)> = Vec::new();
            let mut steps = prefix.clone();
            let mut count = 0usize;
            let mut visit = |s: &A::State, st: &[Step]| {
                count += 1;
                let sc = an.score(s);
                let b = best_p();
                if sc.p_success >= b - KEEP_WITHIN {
                    raise(sc.p_success);
                    out.push((sc, st.to_vec()));
                    if out.len() >= 64 && out.len().is_power_of_two() {
                        let b = best_p();
                        out.retain(|(s, _)| s.p_success >= b - KEEP_WITHIN);
                    }
                }
            };
            let mut descend = |s: &A::State, level: usize, last: usize| {
                let p = an.score(s).p_success;
                let bound = p + an.gain_bound(s, &rest[level][last]) * (1.0 + 1e-9);
                bound + BOUND_SLACK >= best_p() - KEEP_WITHIN
            };
            walk(
                an,
                cs,
                *level,
                *last,
                state,
                &mut steps,
                &mut descend,
                &mut visit,
            );
            analysed.fetch_add(count, Ordering::Relaxed);
            out
        }
    };
    // Small searches (n < 8) are faster on this thread than with a pool to wake; the result
    // is the same either way.
    let kept: Vec<Vec<(Score, Vec<Step>)>> = if n >= 8 {
        items.par_iter().map(task).collect()
    } else {
        items.iter().map(task).collect()
    };
    let p_star = best_p();
    let threshold = p_star - KEEP_WITHIN;
    let mut fold = Fold::new();
    let mut first = None;
    for (s, st) in kept.iter().flatten() {
        if s.p_success >= threshold {
            first.get_or_insert(s.p_success);
            fold.offer(*s, st);
        }
    }
    let margin = 2.0 * TIE_EPS;
    let certified =
        first.is_some_and(|p| p >= threshold + margin) && fold.low >= threshold + margin;
    if !certified {
        return best_tree_full(an, cs);
    }
    Choice {
        steps: fold.steps,
        score: fold.score,
        candidates: cs.count(),
        analysed: analysed.into_inner(),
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
            let w = person_search_sbt::poisson_terms(a, POISSON_TOLERANCE).terms;
            let s: f64 = w.iter().sum();
            assert!((s - 1.0).abs() < 1e-12, "a = {a}: {s}");
        }
    }

    #[test]
    fn the_jump_count_stops_where_the_exact_poisson_tail_is_negligible() {
        // One child with sojourn 1/Λ: Λ·t_max = 0.75·200 = 150.
        let c = exp_child(0.5, 0.75, 0.75, None);
        let an = DtmcAnalyser::new(std::slice::from_ref(&c), 200.0);
        let n = an.jumps();
        let a = 150.0_f64;
        // The exact tail Σ_{k > n} e^{−a} a^k/k!, by the ratio series from w_n.
        let ln_fact: f64 = (2..=n).map(|k| (k as f64).ln()).sum();
        let w_n = (-a + n as f64 * a.ln() - ln_fact).exp();
        let (mut term, mut tail) = (w_n, 0.0);
        for k in n + 1..n + 400 {
            term *= a / k as f64;
            tail += term;
        }
        assert!(tail <= POISSON_TOLERANCE, "tail {tail:e} after {n} jumps");
        // The old cut-off ran to a + 40√a + 50 = 690 jumps; about a + 9√a suffice.
        assert!(n < 150 + 10 * 13, "{n} jumps");
        let ln_fact_prev: f64 = (2..n - 1).map(|k| (k as f64).ln()).sum();
        let w_prev = (-a + (n - 2) as f64 * a.ln() - ln_fact_prev).exp();
        assert!(
            w_prev > POISSON_TOLERANCE * 0.1,
            "two jumps fewer would do: {w_prev:e}"
        );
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

    /// A random child: random tuples (dtmc) and random step pmfs (schedule), some of them
    /// heavy-tailed or delayed, with total mass ≤ 1 (the rest runs past the horizon).
    fn random_child(rng: &mut rand_chacha::ChaCha8Rng, k: usize) -> ChildSpec {
        use rand::RngExt;
        let tuple = |rng: &mut rand_chacha::ChaCha8Rng| {
            let ps: f64 = rng.random_range(0.0..1.0_f64).powi(2);
            Tuple {
                p_success: ps,
                p_failure: 1.0 - ps,
                mu: Some(10f64.powf(rng.random_range(-3.0..0.0))),
                nu: Some(10f64.powf(rng.random_range(-3.0..0.0))),
            }
        };
        let law = |rng: &mut rand_chacha::ChaCha8Rng, len: usize| {
            let delay = rng.random_range(0..len / 2 + 1);
            let mut success = vec![0.0; len];
            let mut failure = vec![0.0; len];
            let total: f64 = rng.random_range(0.2..1.0);
            let mut w = Vec::new();
            for d in delay..len {
                w.push((
                    d,
                    rng.random_range(0.0..1.0_f64).powi(3),
                    rng.random_range(0.0..1.0),
                ));
            }
            let z: f64 = w.iter().map(|x| x.1).sum::<f64>().max(1e-300);
            for (d, m, split) in w {
                success[d] = total * m / z * split;
                failure[d] = total * m / z * (1.0 - split);
            }
            StepLaw { success, failure }
        };
        let instant = rng.random_range(0.0..1.0) < 0.2;
        let t = tuple(rng);
        let len = rng.random_range(2..k);
        let l = law(rng, len);
        let (ret_tuple, ret_law) = if instant {
            (
                Tuple {
                    p_success: 1.0,
                    p_failure: 0.0,
                    mu: None,
                    nu: None,
                },
                StepLaw {
                    success: vec![1.0],
                    failure: vec![0.0],
                },
            )
        } else {
            let len = rng.random_range(2..k / 2);
            (tuple(rng), law(rng, len))
        };
        ChildSpec {
            tuple: t,
            law: l,
            ret_tuple,
            ret_law,
        }
    }

    #[test]
    fn branch_and_bound_chooses_the_full_enumerations_tree_on_random_laws() {
        use rand::{RngExt, SeedableRng};
        let mut pruned = 0;
        for seed in 0..60_u64 {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let n = rng.random_range(3..=7_usize);
            let k = 40;
            let order: Vec<usize> = (1..=n).collect();
            let mut steps = Vec::new();
            let cs = CandidateSteps::new(&order, |s| {
                steps.push(s);
                steps.len() - 1
            });
            let mut pool: Vec<ChildSpec> = Vec::new();
            for _ in &steps {
                // Some children repeat an earlier one exactly: ties the ranking must break the
                // same way.
                if !pool.is_empty() && rng.random_range(0.0..1.0) < 0.25 {
                    let j = rng.random_range(0..pool.len());
                    pool.push(pool[j].clone());
                } else {
                    pool.push(random_child(&mut rng, k));
                }
            }
            // Every other seed, a tree's first search has laws of its own (the found layer's
            // search from rest).
            let cs = if seed % 2 == 1 {
                let first = (0..n)
                    .map(|_| {
                        pool.push(random_child(&mut rng, k));
                        pool.len() - 1
                    })
                    .collect();
                cs.with_first(first)
            } else {
                cs
            };
            let t_max = rng.random_range(5.0..60.0);
            let dtmc = DtmcAnalyser::new(&pool, t_max);
            let an = DtmcPool {
                analyser: &dtmc,
                pool: &pool,
            };
            let (full, bb) = (best_tree_full(&an, &cs), best_tree(&an, &cs));
            assert_eq!(full.steps, bb.steps, "dtmc, seed {seed}");
            assert_eq!(full.score, bb.score, "dtmc, seed {seed}");
            assert_eq!(full.candidates, bb.candidates);
            pruned += full.analysed - bb.analysed;
            let sched = ScheduleAnalyser::new(k, 1.0);
            let kernels: Vec<ChildKernel> = pool.iter().map(|c| sched.kernel(c)).collect();
            let an = SchedulePool {
                analyser: &sched,
                kernels: &kernels,
            };
            let (full, bb) = (best_tree_full(&an, &cs), best_tree(&an, &cs));
            assert_eq!(full.steps, bb.steps, "schedule, seed {seed}");
            assert_eq!(full.score, bb.score, "schedule, seed {seed}");
            pruned += full.analysed - bb.analysed;
        }
        assert!(pruned > 0, "the bound never pruned");
    }

    #[test]
    fn the_bound_holds_for_every_extension_on_random_laws() {
        use rand::{RngExt, SeedableRng};
        for seed in 100..130_u64 {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let n = rng.random_range(2..=5_usize);
            let k = 30;
            let order: Vec<usize> = (1..=n).collect();
            let mut count = 0;
            let cs = CandidateSteps::new(&order, |_| {
                count += 1;
                count - 1
            });
            let mut pool: Vec<ChildSpec> = (0..count).map(|_| random_child(&mut rng, k)).collect();
            let first = (0..n)
                .map(|_| {
                    pool.push(random_child(&mut rng, k));
                    pool.len() - 1
                })
                .collect();
            let cs = cs.with_first(first);
            let sched = ScheduleAnalyser::new(k, 1.0);
            let kernels: Vec<ChildKernel> = pool.iter().map(|c| sched.kernel(c)).collect();
            let dtmc = DtmcAnalyser::new(&pool, 25.0);
            check_bound(
                &SchedulePool {
                    analyser: &sched,
                    kernels: &kernels,
                },
                &cs,
            );
            check_bound(
                &DtmcPool {
                    analyser: &dtmc,
                    pool: &pool,
                },
                &cs,
            );
        }
    }

    /// For every prefix node of the enumeration: p(prefix) + gain bound ≥ p of every tree of
    /// its subtree.
    fn check_bound<A: Incremental>(an: &A, cs: &CandidateSteps) {
        // Check (prefix bound ≥ subtree maximum) at every node of the enumeration.
        // `w0`: the prefix begins with the wait at P0 (then a search from P0 is not the
        // tree's first child).
        fn max_below<A: Incremental>(
            an: &A,
            cs: &CandidateSteps,
            rest: &[Vec<Vec<f64>>],
            level: usize,
            last: usize,
            s: &A::State,
            w0: bool,
        ) -> f64 {
            let mut best = f64::NEG_INFINITY;
            let mut steps = prefix(w0);
            walk(
                an,
                cs,
                level,
                last,
                s,
                &mut steps,
                &mut |st, lv, la| {
                    let b = an.score(st).p_success + an.gain_bound(st, &rest[lv][la]);
                    let m = max_below_inner(an, cs, lv, la, st, w0);
                    assert!(m <= b + 1e-12, "bound {b} < subtree max {m}");
                    true
                },
                &mut |st, _| best = best.max(an.score(st).p_success),
            );
            best
        }
        fn max_below_inner<A: Incremental>(
            an: &A,
            cs: &CandidateSteps,
            level: usize,
            last: usize,
            s: &A::State,
            w0: bool,
        ) -> f64 {
            let mut best = f64::NEG_INFINITY;
            let mut steps = prefix(w0);
            walk(
                an,
                cs,
                level,
                last,
                s,
                &mut steps,
                &mut |_, _, _| true,
                &mut |st, _| {
                    best = best.max(an.score(st).p_success);
                },
            );
            best
        }
        fn prefix(w0: bool) -> Vec<Step> {
            if w0 {
                vec![Step::Wait { place: 0 }]
            } else {
                Vec::new()
            }
        }
        let rest = rest_bounds(an, cs);
        let root = an.root();
        max_below(an, cs, &rest, 0, 0, &root, false);
        let w0 = an.push(&root, cs.w0);
        max_below(an, cs, &rest, 0, 0, &w0, true);
    }

    #[test]
    fn path_stats_match_sbt_math_fallback_example() {
        // FB2 of docs/sbt-math.md §3 with instantaneous returns: p_s = .92, MTTS = 11.5652174.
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
