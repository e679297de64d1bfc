//! `psbt-opt` (issue 17): beyond the paper, the best tree of the form the runtime executes,
//! `Sequence(Fallback(c_1, …, c_m), Return)` with per-branch returns, searched over which
//! places, their order, wait or pass at each, and the wait durations, for the user's objective,
//! scored by the exact time-grid (`schedule`) engine on the actions' true laws.
//!
//! - **Trees.** An optional wait at the help location, then a sequence of distinct places, each
//!   reached by a search from the previous one and waited at or passed; a wait's timeout is one
//!   of the ladder T′ × [`WAIT_LADDER`] (clamped to at least τ + `wait_margin` on the
//!   found-person layer, `docs/found-model.md`, and at most 2·t_max or T′ if longer; levels
//!   that coincide are tried once). Every tree of
//!   PSBT's 2·3ⁿ − 1 candidates, and every baseline's tree, has this form.
//! - **Places.** P0 and PSBT's n roulette places (so PSBT's, PSBT-exact's and NW's trees are
//!   the same trees here), GM's and GC's places, then in turn local maxima of the rate field,
//!   centres of the high-rate clusters (largest rate summed within r) and further roulette
//!   samples, each at least r from the others, `opt_places` of them.
//! - **Objectives** ([`Objective`]), all from one exact curve P(t) = p_s,T(t), the
//!   probability of being back at the help location with a helper by t: `p-success`
//!   P(t_max) (the paper's); `deadline` P(D); `time` the expected time until back with a
//!   helper, E = ∫₀^{t_max} (1 − P(t)) dt + (1 − P(t_max))·t_max (a failure by t_max counts as
//!   2·t_max: the horizon plus a penalty of one more horizon), minimised subject to
//!   P(t_max) ≥ PSBT's and P(back with a helper at all) ≥ PSBT's (the `psbt` tree's, exact
//!   engine; the second over the children's whole laws, not cut at t_max), so PSBT's tree is
//!   always a feasible start and psbt-opt is never slower than it nor, in the model, less
//!   often back with a helper.
//! - **Search.** Exact enumeration with bounds when the trees number at most the budget;
//!   otherwise first-improvement local search from the best baseline tree (insert, remove,
//!   replace and swap places, relocate and reverse segments, toggle and resize waits) with
//!   seeded random restarts, until the budget of trees scored is spent. The budget counts trees
//!   (not seconds), so the result is the same on any machine and thread count.
//! - **Never worse than a baseline.** Every baseline plan is scored with the same objective
//!   on its own actions; if one scores above the search's tree (RND's places are not in the
//!   pool), it is the result.
//!
//! Scoring shares prefixes: a prefix's state is the start-time pmf of the next child on the
//! grid plus P(t_max), P(D), Σ_k P(t_k), and the probabilities of reaching the next child and
//! of being back with a helper at all (whenever); a child adds its success-and-return kernel to them
//! (O(K) each) and convolves the start pmf with its failure pmf, as in
//! [`super::candidates::ScheduleAnalyser`].

use std::time::Instant;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::candidates::ChildSpec;
use super::places::sample_places;
use super::{ActionSet, HelpContext, Place, Plan, PlannerError, SearchTree, Step, Strategy};
use crate::actions::{ActionParams, DiscRate, ReturnAction, WaitAction};

/// The wait durations `psbt-opt` chooses from, as multiples of the place's own T′.
pub const WAIT_LADDER: [f64; 4] = [0.5, 1.0, 2.0, 4.0];
/// The ladder entry of the place's own T′.
const BASE_LEVEL: u8 = 1;
/// Default budget: trees scored.
pub const DEFAULT_BUDGET: usize = 3000;
/// Largest budget accepted.
pub const MAX_BUDGET: usize = 10_000_000;
/// Most extra places beyond PSBT's n.
pub const MAX_EXTRA_PLACES: usize = 16;

/// What `psbt-opt` optimises (`[planner] objective`, `--objective`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Objective {
    /// Expected time until back with a helper (failure by t_max counts as 2·t_max), subject to
    /// p_s,T(t_max) and the probability of coming back with a helper at all no lower than
    /// PSBT's (default).
    #[default]
    Time,
    /// p_s,T(t_max), the paper's objective.
    PSuccess,
    /// p_s,T(D) for the deadline D (`[planner] deadline`, default t_max).
    Deadline,
}

impl Objective {
    /// The configuration / command-line id.
    pub fn id(self) -> &'static str {
        match self {
            Objective::Time => "time",
            Objective::PSuccess => "p-success",
            Objective::Deadline => "deadline",
        }
    }

    /// The objective of an id.
    pub fn from_id(id: &str) -> Option<Self> {
        [Objective::Time, Objective::PSuccess, Objective::Deadline]
            .into_iter()
            .find(|o| o.id() == id)
    }
}

/// What the search did, recorded in a `psbt-opt` plan (plan.json `optimiser`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OptStats {
    /// The objective.
    pub objective: Objective,
    /// The deadline D used (seconds; t_max unless set).
    pub deadline: f64,
    /// The budget (most trees scored).
    pub budget: usize,
    /// Trees scored.
    pub trees_scored: usize,
    /// Whether every tree was enumerated (with bounds) rather than searched locally.
    pub exact: bool,
    /// Candidate places in the pool, P0 included.
    pub places: usize,
    /// The chosen tree's objective value (probability, or seconds for `time`).
    pub value: f64,
    /// PSBT's value under the same objective (its tree scored the same way).
    pub psbt_value: f64,
    /// Improvement over PSBT: value − psbt_value (PSBT − value for `time`, in seconds).
    pub improvement: f64,
    /// The best baseline (other than the search's start) when it won, else `None`.
    pub baseline: Option<Strategy>,
    /// Milliseconds spent in the search (pool, kernels, scoring).
    pub search_ms: f64,
    /// Of which the pool's new places and paths.
    pub pool_ms: f64,
}

/// The objective of one tree's exact curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Eval {
    /// p_s,T(t_max).
    pub p_success: f64,
    /// p_s,T(D).
    pub p_deadline: f64,
    /// E[time until back with a helper], failure counted as t_max + penalty.
    pub expected_time: f64,
    /// P(back with a helper at all, whenever): the children's success-and-return
    /// probabilities over their whole laws, not cut at t_max.
    pub p_eventual: f64,
}

/// An objective on the grid of a plan: how trees are compared.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Goal {
    /// The objective.
    pub objective: Objective,
    /// Steps K = t_max/Δt.
    pub steps: usize,
    /// Deadline step.
    pub deadline_step: usize,
    /// Δt.
    pub dt: f64,
    /// What a failure by t_max costs beyond t_max (seconds; t_max).
    pub penalty: f64,
    /// Smallest p_s,T(t_max) accepted (`time`; 0 otherwise).
    pub p_min: f64,
    /// Smallest probability of coming back with a helper at all accepted (`time`; 0
    /// otherwise).
    pub eventual_min: f64,
}

impl Goal {
    /// The goal of `objective` with deadline `deadline` (None: t_max) on `params`' grid.
    pub fn new(objective: Objective, deadline: Option<f64>, params: &ActionParams) -> Self {
        let steps = params.steps();
        let d = deadline.unwrap_or(params.t_max);
        let deadline_step = ((d / params.dt).round() as usize).min(steps);
        Self {
            objective,
            steps,
            deadline_step,
            dt: params.dt,
            penalty: params.t_max,
            p_min: 0.0,
            eventual_min: 0.0,
        }
    }

    /// The deadline in seconds.
    pub fn deadline(&self) -> f64 {
        self.deadline_step as f64 * self.dt
    }

    /// The value to maximise: the probability, or minus the expected time.
    pub fn value(&self, e: &Eval) -> f64 {
        match self.objective {
            Objective::PSuccess => e.p_success,
            Objective::Deadline => e.p_deadline,
            Objective::Time => -e.expected_time,
        }
    }

    /// The value as reported (seconds for `time`).
    pub fn reported(&self, e: &Eval) -> f64 {
        match self.objective {
            Objective::Time => e.expected_time,
            _ => self.value(e),
        }
    }

    /// Whether the tree meets the constraints.
    pub fn feasible(&self, e: &Eval) -> bool {
        e.p_success >= self.p_min - 1e-12 && e.p_eventual >= self.eventual_min - 1e-12
    }

    /// Whether tree `a` (with `la` children) beats tree `b` (with `lb`): feasible first, then a
    /// larger value (by more than a relative 1e-12), then fewer children.
    pub fn better(&self, a: &Eval, la: usize, b: &Eval, lb: usize) -> bool {
        let (fa, fb) = (self.feasible(a), self.feasible(b));
        if fa != fb {
            return fa;
        }
        let (va, vb) = (self.value(a), self.value(b));
        let tol = tie_tolerance(va.abs().max(vb.abs()));
        if va > vb + tol {
            true
        } else if va < vb - tol {
            false
        } else {
            la < lb
        }
    }
}

/// A child's analysis on the grid: `h[q]` = P(the child and its return both succeed within q
/// steps), `hc[q]` = Σ_{r ≤ q} `h[r]`, and the failure pmf; and over the whole laws (not cut
/// at the horizon) the probabilities that the child and its return succeed, and that the child
/// fails.
#[derive(Debug, Clone, PartialEq)]
pub struct Kernel {
    h: Vec<f64>,
    hc: Vec<f64>,
    failure: Vec<f64>,
    success_all: f64,
    failure_all: f64,
}

impl Kernel {
    /// The kernel of `c` on a grid of `k` steps.
    pub fn new(c: &ChildSpec, k: usize) -> Self {
        let mut g = vec![0.0; k + 1];
        let mut cum = 0.0;
        for (q, gq) in g.iter_mut().enumerate() {
            if let Some(&s) = c.ret_law.success.get(q) {
                cum += s;
            }
            *gq = cum;
        }
        let mut h = vec![0.0; k + 1];
        for (d, &s) in c.law.success.iter().enumerate().take(k + 1) {
            if s == 0.0 {
                continue;
            }
            for q in d..=k {
                h[q] += s * g[q - d];
            }
        }
        let mut hc = h.clone();
        for q in 1..=k {
            hc[q] += hc[q - 1];
        }
        let mut failure = c.law.failure.clone();
        failure.truncate(k + 1);
        let success_all = c.law.success.iter().sum::<f64>() * c.ret_law.success.iter().sum::<f64>();
        let failure_all = c.law.failure.iter().sum::<f64>();
        Self {
            h,
            hc,
            failure,
            success_all,
            failure_all,
        }
    }
}

/// The state of a prefix of children.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    start: Vec<f64>,
    p: f64,
    pd: f64,
    area: f64,
    /// P(the next child starts at all, whenever).
    reach: f64,
    /// P(back with a helper at all) from the prefix's children.
    eventual: f64,
}

impl Goal {
    /// The empty prefix.
    pub fn root(&self) -> State {
        let mut start = vec![0.0; self.steps + 1];
        start[0] = 1.0;
        State {
            start,
            p: 0.0,
            pd: 0.0,
            area: 0.0,
            reach: 1.0,
            eventual: 0.0,
        }
    }

    /// The prefix extended by a child.
    pub fn push(&self, s: &State, kc: &Kernel) -> State {
        let k = self.steps;
        let d = self.deadline_step;
        let mut next = vec![0.0; k + 1];
        let (mut p, mut pd, mut area) = (s.p, s.pd, s.area);
        for (j, &a) in s.start.iter().enumerate() {
            if a == 0.0 {
                continue;
            }
            p += a * kc.h[k - j];
            if j <= d {
                pd += a * kc.h[d - j];
            }
            if j < k {
                area += a * kc.hc[k - 1 - j];
            }
            // next[j + e] += a·f_e for e ≤ k − j: element by element as a loop over e would
            // add them (the same sums, bit for bit), in a form the compiler vectorises.
            let m = (k + 1 - j).min(kc.failure.len());
            for (n, &f) in next[j..j + m].iter_mut().zip(&kc.failure[..m]) {
                *n += a * f;
            }
        }
        State {
            start: next,
            p,
            pd,
            area,
            reach: s.reach * kc.failure_all,
            eventual: s.eventual + s.reach * kc.success_all,
        }
    }

    /// The objective of the tree whose children are the prefix.
    pub fn eval(&self, s: &State) -> Eval {
        let p = s.p.clamp(0.0, 1.0);
        Eval {
            p_success: p,
            p_deadline: s.pd.clamp(0.0, 1.0),
            expected_time: self.dt * (self.steps as f64 - s.area) + (1.0 - p) * self.penalty,
            p_eventual: s.eventual.clamp(0.0, 1.0),
        }
    }

    /// An upper bound on [`Self::value`] over every tree that extends the prefix (the prefix
    /// included), and whether one of them can be feasible: the start mass still inside the
    /// horizon can at most all succeed at once.
    fn bound(&self, s: &State) -> (f64, bool) {
        let k = self.steps;
        let mass: f64 = s.start.iter().sum();
        let best = match self.objective {
            Objective::PSuccess => s.p + mass,
            Objective::Deadline => {
                let md: f64 = s.start[..=self.deadline_step].iter().sum();
                s.pd + md
            }
            Objective::Time => {
                let extra: f64 = s.start[..k]
                    .iter()
                    .enumerate()
                    .map(|(j, &a)| a * (k - j) as f64)
                    .sum();
                let fail = (1.0 - s.p - mass).max(0.0);
                -(self.dt * (k as f64 - s.area - extra) + fail * self.penalty)
            }
        };
        let can =
            s.p + mass >= self.p_min - 1e-12 && s.eventual + s.reach >= self.eventual_min - 1e-12;
        (best + 1e-12, can)
    }

    /// The objective of a list of children, scored from scratch.
    pub fn eval_specs(&self, children: &[ChildSpec]) -> Eval {
        let mut s = self.root();
        for c in children {
            s = self.push(&s, &Kernel::new(c, self.steps));
        }
        self.eval(&s)
    }
}

/// How close two objective values of magnitude about `v` count as a tie ([`Goal::better`]):
/// a relative 10⁻¹² (absolute below 1).
fn tie_tolerance(v: f64) -> f64 {
    1e-12 * v.abs().max(1.0)
}

/// The levels of a ladder of timeouts that `psbt-opt` tries: [`BASE_LEVEL`] and every level
/// whose timeout differs from it and from every lower level's.
fn distinct_levels(l: &[f64]) -> Vec<u8> {
    let base = BASE_LEVEL as usize;
    let same = |i: usize, j: usize| (l[i] - l[j]).abs() < 1e-9;
    (0..l.len())
        .filter(|&i| i == base || !(same(i, base) || (0..i).any(|j| same(i, j))))
        .map(|i| i as u8)
        .collect()
}

/// A child of a candidate: a search between two pool places, the search from P0 to a place as
/// the tree's first child (it starts the run: [`ActionSet::first_search_spec`]), or a wait at a
/// ladder level.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Child {
    Search(usize, usize),
    First(usize),
    Wait(usize, u8),
}

/// A candidate tree: an optional wait at P0, then the visited places with their waits.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Cand {
    /// Wait level at P0, if waiting there first.
    pub w0: Option<u8>,
    /// (place, wait level) in visiting order.
    pub visits: Vec<(usize, Option<u8>)>,
}

impl Cand {
    fn children(&self) -> Vec<Child> {
        let mut out = Vec::with_capacity(1 + 2 * self.visits.len());
        if let Some(l) = self.w0 {
            out.push(Child::Wait(0, l));
        }
        let mut last = 0;
        for &(p, w) in &self.visits {
            out.push(if out.is_empty() {
                Child::First(p)
            } else {
                Child::Search(last, p)
            });
            if let Some(l) = w {
                out.push(Child::Wait(p, l));
            }
            last = p;
        }
        out
    }

    /// Whether the tree has no child.
    pub fn is_empty(&self) -> bool {
        self.w0.is_none() && self.visits.is_empty()
    }

    /// The candidate of a tree over the pool (waits at their own T′), if it has this form.
    pub fn of_steps(steps: &[Step]) -> Option<Self> {
        let mut c = Cand {
            w0: None,
            visits: Vec::new(),
        };
        let mut last = 0;
        for (i, &s) in steps.iter().enumerate() {
            match s {
                Step::Wait { place: 0 } if i == 0 => c.w0 = Some(BASE_LEVEL),
                Step::Wait { place } => match c.visits.last_mut() {
                    Some(v) if v.0 == place && v.1.is_none() => v.1 = Some(BASE_LEVEL),
                    _ => return None,
                },
                Step::Search { from, to } => {
                    if from != last || to == 0 || c.visits.iter().any(|v| v.0 == to) {
                        return None;
                    }
                    c.visits.push((to, None));
                    last = to;
                }
            }
        }
        (!c.is_empty()).then_some(c)
    }
}

/// The search space over a pool of places: the children's kernels (computed on demand) and
/// the count of trees scored.
pub struct Space<'a> {
    actions: &'a ActionSet,
    goal: Goal,
    /// Per place, the ladder's distinct timeouts (index = level).
    ladders: Vec<Vec<f64>>,
    search: Vec<Option<Kernel>>,
    /// Per place, the kernel of the search from P0 to it as the tree's first child.
    first: Vec<Option<Kernel>>,
    wait: Vec<Vec<Option<Kernel>>>,
    /// Trees scored so far.
    pub scored: usize,
}

impl<'a> Space<'a> {
    /// The space over every place of `actions`.
    pub fn new(actions: &'a ActionSet, goal: Goal) -> Self {
        let p = actions.params();
        let n = actions.places.len();
        let ladders: Vec<Vec<f64>> = actions
            .waits
            .iter()
            .map(|w| {
                let floor = if w.delay > 0.0 {
                    w.delay + p.wait_margin
                } else {
                    p.dt
                };
                let cap = (2.0 * p.t_max).max(w.timeout).max(floor);
                WAIT_LADDER
                    .iter()
                    .map(|&m| {
                        if m == 1.0 {
                            w.timeout
                        } else {
                            (w.timeout * m).clamp(floor, cap)
                        }
                    })
                    .collect()
            })
            .collect();
        Self {
            actions,
            goal,
            wait: ladders.iter().map(|l| vec![None; l.len()]).collect(),
            ladders,
            search: vec![None; n * n],
            first: vec![None; n],
            scored: 0,
        }
    }

    /// Number of places (P0 included).
    pub fn places(&self) -> usize {
        self.actions.places.len()
    }

    /// Wait levels at a place: its own T′ (level 1) and those whose timeouts differ
    /// from it and from every lower level's (0.5·T′ clamped up to T′ is T′ again).
    pub fn levels(&self, place: usize) -> Vec<u8> {
        distinct_levels(&self.ladders[place])
    }

    /// The wait at `place` with level `level`.
    pub fn wait_action(&self, place: usize, level: u8) -> WaitAction {
        if level == BASE_LEVEL {
            self.actions.waits[place].clone()
        } else {
            self.actions
                .wait_with_timeout(place, self.ladders[place][level as usize])
        }
    }

    /// The analysis inputs of a candidate's children, in order.
    pub fn specs(&self, cand: &Cand) -> Vec<ChildSpec> {
        cand.children().into_iter().map(|c| self.spec(c)).collect()
    }

    /// The goal trees are scored by.
    pub fn goal(&self) -> &Goal {
        &self.goal
    }

    fn spec(&self, c: Child) -> ChildSpec {
        match c {
            Child::Search(from, to) => self.actions.child_spec(Step::Search { from, to }),
            Child::First(to) => self.actions.first_search_spec(0, to),
            Child::Wait(place, level) => {
                let p = self.actions.params();
                let w = self.wait_action(place, level);
                let (tuple, law) = w.tuple_and_law(p);
                let ret = ReturnAction {
                    distance: w.return_distance,
                };
                ChildSpec {
                    tuple,
                    law,
                    ret_tuple: ret.tuple(p),
                    ret_law: ret.law(p),
                }
            }
        }
    }

    fn kernel(&mut self, c: Child) -> &Kernel {
        let k = self.goal.steps;
        let n = self.places();
        let missing = match c {
            Child::Search(a, b) => self.search[a * n + b].is_none(),
            Child::First(b) => self.first[b].is_none(),
            Child::Wait(p, l) => self.wait[p][l as usize].is_none(),
        };
        if missing {
            let kc = Kernel::new(&self.spec(c), k);
            match c {
                Child::Search(a, b) => self.search[a * n + b] = Some(kc),
                Child::First(b) => self.first[b] = Some(kc),
                Child::Wait(p, l) => self.wait[p][l as usize] = Some(kc),
            }
        }
        match c {
            Child::Search(a, b) => self.search[a * n + b].as_ref(),
            Child::First(b) => self.first[b].as_ref(),
            Child::Wait(p, l) => self.wait[p][l as usize].as_ref(),
        }
        .expect("computed above")
    }

    fn push(&mut self, s: &State, c: Child) -> State {
        let goal = self.goal;
        goal.push(s, self.kernel(c))
    }

    /// Scores `cand` reusing the states of `base` (the prefix states of the tree whose
    /// children are `base_children`); returns the evaluation and the new prefix states.
    fn score(&mut self, base: &Scored, cand: &Cand) -> Scored {
        let children = cand.children();
        let lcp = children
            .iter()
            .zip(&base.children)
            .take_while(|(a, b)| a == b)
            .count();
        let mut states: Vec<State> = base.states[..=lcp].to_vec();
        for &c in &children[lcp..] {
            let next = self.push(states.last().expect("root"), c);
            states.push(next);
        }
        self.scored += 1;
        let eval = self.goal.eval(states.last().expect("root"));
        Scored {
            cand: cand.clone(),
            children,
            states,
            eval,
        }
    }

    fn empty(&self) -> Scored {
        Scored {
            cand: Cand {
                w0: None,
                visits: Vec::new(),
            },
            children: Vec::new(),
            states: vec![self.goal.root()],
            eval: self.goal.eval(&self.goal.root()),
        }
    }

    /// The steps of a candidate.
    pub fn steps(&self, cand: &Cand) -> Vec<Step> {
        cand.children()
            .into_iter()
            .map(|c| match c {
                Child::Search(from, to) => Step::Search { from, to },
                Child::First(to) => Step::Search { from: 0, to },
                Child::Wait(place, _) => Step::Wait { place },
            })
            .collect()
    }

    /// Number of trees over the pool, at most `cap` (then `cap + 1`).
    pub fn count(&self, cap: usize) -> usize {
        // Σ_k k!·e_k(c_1, …, c_m) over the places 1..m with c_p = 1 + waits at p, times the
        // choices at P0, minus the empty tree.
        let m = self.places() - 1;
        let mut e = vec![0.0_f64; m + 1];
        e[0] = 1.0;
        for p in 1..=m {
            let c = 1.0 + self.levels(p).len() as f64;
            for k in (1..=m).rev() {
                e[k] += c * e[k - 1];
            }
        }
        let mut total = 0.0;
        let mut fact = 1.0;
        for (k, ek) in e.iter().enumerate() {
            if k > 0 {
                fact *= k as f64;
            }
            total += fact * ek;
        }
        let n = (1.0 + self.levels(0).len() as f64) * total - 1.0;
        if n > cap as f64 { cap + 1 } else { n as usize }
    }

    /// Exact search: every tree, depth first with shared prefixes, subtrees cut by the
    /// objective's bound (`Goal::bound`). Returns the best and its evaluation.
    pub fn enumerate(&mut self) -> Option<(Cand, Eval)> {
        let mut best: Option<(Cand, Eval, usize)> = None;
        let root = self.goal.root();
        let mut w0s: Vec<Option<u8>> = vec![None];
        w0s.extend(self.levels(0).into_iter().map(Some));
        for w0 in w0s {
            let mut cand = Cand {
                w0,
                visits: Vec::new(),
            };
            let s = match w0 {
                Some(l) => {
                    let s = self.push(&root, Child::Wait(0, l));
                    self.consider(&cand, &s, &mut best);
                    s
                }
                None => root.clone(),
            };
            self.dfs(&mut cand, &s, &mut best);
        }
        best.map(|(c, e, _)| (c, e))
    }

    fn consider(&mut self, cand: &Cand, s: &State, best: &mut Option<(Cand, Eval, usize)>) {
        self.scored += 1;
        let e = self.goal.eval(s);
        let len = cand.children().len();
        if best
            .as_ref()
            .is_none_or(|(_, be, bl)| self.goal.better(&e, len, be, *bl))
        {
            *best = Some((cand.clone(), e, len));
        }
    }

    fn prune(&self, s: &State, best: Option<&(Cand, Eval, usize)>) -> bool {
        let Some((_, be, _)) = best else {
            return false;
        };
        let (ub, can_be_feasible) = self.goal.bound(s);
        if !can_be_feasible {
            return self.goal.feasible(be);
        }
        // The tolerance of `Goal::better`: a tree within it of the best but with fewer children
        // would beat it, so its subtree is kept.
        let v = self.goal.value(be);
        self.goal.feasible(be) && ub < v - tie_tolerance(v)
    }

    fn dfs(&mut self, cand: &mut Cand, s: &State, best: &mut Option<(Cand, Eval, usize)>) {
        if self.prune(s, best.as_ref()) {
            return;
        }
        let last = cand.visits.last().map_or(0, |v| v.0);
        for p in 1..self.places() {
            if cand.visits.iter().any(|v| v.0 == p) {
                continue;
            }
            let first = cand.w0.is_none() && cand.visits.is_empty();
            let sp = self.push(
                s,
                if first {
                    Child::First(p)
                } else {
                    Child::Search(last, p)
                },
            );
            let mut opts: Vec<Option<u8>> = vec![None];
            opts.extend(self.levels(p).into_iter().map(Some));
            for w in opts {
                cand.visits.push((p, w));
                let sw = match w {
                    Some(l) => self.push(&sp, Child::Wait(p, l)),
                    None => sp.clone(),
                };
                self.consider(cand, &sw, best);
                self.dfs(cand, &sw, best);
                cand.visits.pop();
            }
        }
    }

    /// The neighbours of a candidate, in a fixed order (changes near the end first, where
    /// scoring reuses the longest prefix).
    fn neighbours(&self, c: &Cand) -> Vec<Cand> {
        let n = self.places();
        let m = c.visits.len();
        let mut out: Vec<(usize, Cand)> = Vec::new();
        let unused: Vec<usize> = (1..n)
            .filter(|p| c.visits.iter().all(|v| v.0 != *p))
            .collect();
        let mut add = |pos: usize, x: Cand| {
            if !x.is_empty() && x != *c {
                out.push((pos, x));
            }
        };
        // Waits at P0.
        let mut w0s: Vec<Option<u8>> = vec![None];
        w0s.extend(self.levels(0).into_iter().map(Some));
        for w in w0s {
            add(0, Cand { w0: w, ..c.clone() });
        }
        for i in 0..m {
            let p = c.visits[i].0;
            // Toggle and resize the wait.
            let mut ws: Vec<Option<u8>> = vec![None];
            ws.extend(self.levels(p).into_iter().map(Some));
            for w in ws {
                let mut x = c.clone();
                x.visits[i].1 = w;
                add(i + 1, x);
            }
            // Remove.
            let mut x = c.clone();
            x.visits.remove(i);
            add(i + 1, x);
            // Replace by an unused place.
            for &u in &unused {
                let mut x = c.clone();
                x.visits[i] = (u, x.visits[i].1.map(|_| BASE_LEVEL));
                add(i + 1, x);
            }
            // Swap, relocate, reverse.
            for j in i + 1..m {
                let mut x = c.clone();
                x.visits.swap(i, j);
                add(i + 1, x);
                let mut x = c.clone();
                let v = x.visits.remove(i);
                x.visits.insert(j, v);
                add(i + 1, x);
                let mut x = c.clone();
                let v = x.visits.remove(j);
                x.visits.insert(i, v);
                add(i + 1, x);
                if j > i + 1 {
                    let mut x = c.clone();
                    x.visits[i..=j].reverse();
                    add(i + 1, x);
                }
            }
        }
        // Insert an unused place, passed or waited at.
        for pos in 0..=m {
            for &u in &unused {
                for w in [None, Some(BASE_LEVEL)] {
                    let mut x = c.clone();
                    x.visits.insert(pos, (u, w));
                    add(pos + 1, x);
                }
            }
        }
        out.sort_by_key(|x| std::cmp::Reverse(x.0));
        out.into_iter().map(|(_, x)| x).collect()
    }

    /// Local search from the best of `starts` until `budget` trees are scored: first
    /// improvement, then a seeded random kick of three moves from the best when no neighbour
    /// improves.
    pub fn local_search(&mut self, starts: &[Cand], budget: usize, seed: u64) -> (Cand, Eval) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5053_4254_4f50_5431);
        let empty = self.empty();
        let mut best: Option<Scored> = None;
        for c in starts {
            let s = self.score(&empty, c);
            if best.as_ref().is_none_or(|b| self.better(&s, b)) {
                best = Some(s);
            }
        }
        let mut best = best.expect("at least one start");
        let mut cur = best.clone();
        while self.scored < budget {
            let mut improved = false;
            for x in self.neighbours(&cur.cand) {
                if self.scored >= budget {
                    break;
                }
                let s = self.score(&cur, &x);
                if self.better(&s, &cur) {
                    cur = s;
                    improved = true;
                    break;
                }
            }
            if improved {
                if self.better(&cur, &best) {
                    best = cur.clone();
                }
                continue;
            }
            if self.scored >= budget {
                break;
            }
            // A local optimum: kick from the best.
            let mut x = best.cand.clone();
            for _ in 0..3 {
                let nb = self.neighbours(&x);
                if nb.is_empty() {
                    break;
                }
                x = nb[rng.random_range(0..nb.len())].clone();
            }
            cur = self.score(&best, &x);
            if self.better(&cur, &best) {
                best = cur.clone();
            }
        }
        (best.cand, best.eval)
    }

    fn better(&self, a: &Scored, b: &Scored) -> bool {
        self.goal
            .better(&a.eval, a.children.len(), &b.eval, b.children.len())
    }
}

/// A scored candidate with its prefix states.
#[derive(Debug, Clone)]
struct Scored {
    cand: Cand,
    children: Vec<Child>,
    states: Vec<State>,
    eval: Eval,
}

/// The extra candidate places: GM's and GC's, then in turn local maxima, high-rate cluster
/// centres and further roulette samples, each at least r from the places already chosen.
fn extra_places(
    ctx: &HelpContext<'_>,
    base: &[Place],
    baselines: &[Plan],
    seed: u64,
) -> Vec<Place> {
    let p = ctx.params();
    let r = p.actions.detection_radius;
    let want = p.opt_places;
    let pool: Vec<_> = ctx
        .cells()
        .iter()
        .filter(|c| c.distance >= r)
        .copied()
        .collect();
    let mut lists: Vec<Vec<Place>> = Vec::new();
    let as_place = |c: &super::places::AdmissibleCell| Place {
        id: String::new(),
        point: c.point,
        rate: c.rate,
        distance: c.distance,
    };
    // GM and GC.
    lists.push(
        baselines
            .iter()
            .filter(|b| matches!(b.strategy, Strategy::Gm | Strategy::Gc))
            .filter_map(|b| b.actions.places.get(1).cloned())
            .collect(),
    );
    // Local maxima (largest rate, then suppression within 2r) and cluster centres (largest
    // rate summed within r, the same suppression).
    let suppress = |mut order: Vec<usize>, key: &dyn Fn(usize) -> f64| -> Vec<Place> {
        order.sort_by(|&a, &b| {
            key(b)
                .total_cmp(&key(a))
                .then(pool[a].cell.cmp(&pool[b].cell))
        });
        let mut kept: Vec<usize> = Vec::new();
        for i in order {
            if kept.len() >= want {
                break;
            }
            if kept
                .iter()
                .all(|&k| pool[k].point.distance(pool[i].point) >= 2.0 * r)
            {
                kept.push(i);
            }
        }
        kept.into_iter().map(|i| as_place(&pool[i])).collect()
    };
    let idx: Vec<usize> = (0..pool.len()).collect();
    lists.push(suppress(idx.clone(), &|i| pool[i].rate));
    let disc: Vec<f64> = pool
        .iter()
        .map(|c| ctx.rates().disc_rate(c.point, r))
        .collect();
    lists.push(suppress(idx, &|i| disc[i]));
    // Roulette samples with seeds derived from the plan's.
    let mut roulette = Vec::new();
    for k in 0..4_u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (k + 1));
        for i in sample_places(&pool, p.places, r, &mut rng) {
            roulette.push(as_place(&pool[i]));
        }
    }
    lists.push(roulette);
    let mut out: Vec<Place> = Vec::new();
    let mut heads = vec![0usize; lists.len()];
    let far = |q: &Place, out: &[Place]| {
        base.iter()
            .chain(out.iter())
            .all(|b| b.point.distance(q.point) >= r)
    };
    // GM and GC first, then the others in turn.
    for q in &lists[0] {
        if out.len() < want && far(q, &out) {
            out.push(q.clone());
        }
    }
    heads[0] = lists[0].len();
    while out.len() < want && heads.iter().zip(&lists).any(|(h, l)| *h < l.len()) {
        for li in 1..lists.len() {
            while heads[li] < lists[li].len() {
                let q = &lists[li][heads[li]];
                heads[li] += 1;
                if far(q, &out) {
                    if out.len() < want {
                        out.push(q.clone());
                    }
                    break;
                }
            }
        }
    }
    let first = base.len();
    for (k, q) in out.iter_mut().enumerate() {
        q.id = format!("P{}", first + k);
    }
    out
}

/// The pool of places `psbt-opt` searches over, with their actions: PSBT's places (the
/// first n + 1), then the extra places.
///
/// # Errors
/// [`PlannerError`] if a path to a new place cannot be planned.
///
/// # Panics
/// If `baselines` lacks `psbt`.
pub fn pool(
    ctx: &HelpContext<'_>,
    seed: u64,
    baselines: &[Plan],
) -> Result<ActionSet, PlannerError> {
    let psbt = baselines
        .iter()
        .find(|p| p.strategy == Strategy::Psbt)
        .expect("psbt-opt needs the psbt plan");
    let extra = extra_places(ctx, &psbt.actions.places, baselines, seed);
    psbt.actions.extended(ctx, extra)
}

/// The `psbt-opt` plan from the baselines' plans (same help location and seed).
///
/// # Errors
/// [`PlannerError`] if a path to a new place cannot be planned.
///
/// # Panics
/// If `baselines` lacks `psbt`.
pub fn plan(ctx: &HelpContext<'_>, seed: u64, baselines: &[Plan]) -> Result<Plan, PlannerError> {
    let t0 = Instant::now();
    let params = ctx.params();
    let find = |s: Strategy| baselines.iter().find(|p| p.strategy == s);
    let psbt = find(Strategy::Psbt).expect("psbt-opt needs the psbt plan");
    let mut goal = Goal::new(params.objective, params.deadline, &params.actions);
    let eval_of = |g: &Goal, p: &Plan| g.eval_specs(&p.child_specs());
    if goal.objective == Objective::Time {
        let e = eval_of(&goal, psbt);
        goal.p_min = e.p_success;
        goal.eventual_min = e.p_eventual;
    }
    let pool = pool(ctx, seed, baselines)?;
    let pool_ms = t0.elapsed().as_secs_f64() * 1e3;
    let mut space = Space::new(&pool, goal);
    // The baselines' trees over the pool (PSBT's places are the pool's first; GM's and GC's
    // places are mapped by position).
    let index_of = |pl: &Place| pool.places.iter().position(|q| q.point == pl.point);
    let mut starts = Vec::new();
    for b in baselines {
        let map: Option<Vec<usize>> = b.actions.places.iter().map(index_of).collect();
        let Some(map) = map else { continue };
        let steps: Vec<Step> = b
            .tree
            .steps
            .iter()
            .map(|&s| match s {
                Step::Wait { place } => Step::Wait { place: map[place] },
                Step::Search { from, to } => Step::Search {
                    from: map[from],
                    to: map[to],
                },
            })
            .collect();
        // Only trees whose every action is the same here: PSBT's places are the pool's
        // first, GM's and GC's trees search from P0 only; RND's are scored on their own below.
        let same = b.strategy != Strategy::Rnd;
        if let (true, Some(c)) = (same, Cand::of_steps(&steps))
            && !starts.contains(&c)
        {
            starts.push(c);
        }
    }
    let budget = params.opt_budget;
    let exact = space.count(budget) <= budget;
    let (cand, eval) = if exact {
        space.enumerate().expect("the pool has a tree")
    } else {
        space.local_search(&starts, budget, seed)
    };
    // Never below a baseline under the same objective.
    let mut winner: Option<(&Plan, Eval)> = None;
    for b in baselines {
        let e = eval_of(&goal, b);
        let len = b.tree.steps.len();
        let (wl, we) = match &winner {
            Some((w, we)) => (w.tree.steps.len(), *we),
            None => (space.steps(&cand).len(), eval),
        };
        if goal.better(&e, len, &we, wl) {
            winner = Some((b, e));
        }
    }
    let psbt_eval = eval_of(&goal, psbt);
    let search_ms = t0.elapsed().as_secs_f64() * 1e3;
    let (mut out, final_eval, from_baseline) = if let Some((b, e)) = winner {
        (b.clone(), e, Some(b.strategy))
    } else {
        {
            let steps = space.steps(&cand);
            let mut actions = pool.clone();
            if let Some(l) = cand.w0 {
                actions.set_wait(0, space.wait_action(0, l));
            }
            for &(p, w) in &cand.visits {
                if let Some(l) = w {
                    actions.set_wait(p, space.wait_action(p, l));
                }
            }
            let tree = SearchTree { steps };
            let mut warnings = psbt.warnings.clone();
            warnings.retain(|w| !w.starts_with("search "));
            super::validity_warnings(&actions, &tree, &mut warnings);
            let plan = Plan {
                strategy: Strategy::PsbtOpt,
                help: psbt.help,
                requested_help: psbt.requested_help,
                bin: psbt.bin,
                order: cand.visits.iter().map(|v| v.0).collect(),
                tree,
                candidates: 0,
                actions,
                warnings,
                timings: psbt.timings,
                optimiser: None,
            };
            (plan, eval, None)
        }
    };
    let (value, psbt_value) = (goal.reported(&final_eval), goal.reported(&psbt_eval));
    out.strategy = Strategy::PsbtOpt;
    out.candidates = space.scored;
    out.optimiser = Some(OptStats {
        objective: goal.objective,
        deadline: goal.deadline(),
        budget,
        trees_scored: space.scored,
        exact,
        places: pool.places.len(),
        value,
        psbt_value,
        improvement: if goal.objective == Objective::Time {
            psbt_value - value
        } else {
            value - psbt_value
        },
        baseline: from_baseline,
        search_ms,
        pool_ms,
    });
    // The whole plan's time: the baselines' (PSBT's places and paths counted once) and the
    // search.
    // Each baseline's total counts the help-location setup; count it once.
    let setup = psbt.timings.setup;
    let shared = |s: Strategy| find(s).map_or(0.0, |p| p.timings.analysis);
    let own = |s: Strategy| find(s).map_or(0.0, |p| p.timings.total - setup);
    out.timings.analysis = search_ms;
    out.timings.total = setup
        + own(Strategy::Psbt)
        + shared(Strategy::PsbtExact)
        + shared(Strategy::Nw)
        + own(Strategy::Gm)
        + own(Strategy::Gc)
        + own(Strategy::Rnd)
        + own(Strategy::W)
        + search_ms;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coinciding_wait_levels_are_tried_once() {
        // All four distinct.
        assert_eq!(
            distinct_levels(&[50.0, 100.0, 200.0, 400.0]),
            vec![0, 1, 2, 3]
        );
        // 0.5·T′ clamped up to T′ = τ + wait_margin (a busy place on the found layer): the
        // base level only, not a copy of it at level 0.
        assert_eq!(distinct_levels(&[4.0, 4.0, 8.0, 16.0]), vec![1, 2, 3]);
        // 2·T′ and 4·T′ both at the cap 2·t_max.
        assert_eq!(
            distinct_levels(&[150.0, 300.0, 400.0, 400.0]),
            vec![0, 1, 2]
        );
        assert_eq!(distinct_levels(&[400.0; 4]), vec![1]);
    }
}
