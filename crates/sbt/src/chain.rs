//! Continuous-time Markov chains of a tree: the flattened chains of modes F and X built from a
//! [`Flat`] graph (docs/sbt-math.md §5), and the marking chain of one control node (§3).

use crate::error::Result;
use crate::expm::Generator;
use crate::law::LeafLaw;
use crate::tree::{Flat, NodeKind, Port};
use crate::tuple::Tuple;

/// How a leaf becomes states of the chain (docs/sbt-math.md §5.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Mode {
    /// Mode F, the papers' chain: one state per action leaf, left at rate λ = 1/SJ to the
    /// success port with probability p_s and to the failure port with p_f.
    Flattened,
    /// Mode X, the split-phase chain: entering a leaf goes to phase S with probability p_s and
    /// to phase F with p_f; phase S is left at rate μ to the success port, phase F at rate ν to
    /// the failure port. Exact for the exponential law of Def. 9.7.
    SplitPhase,
}

/// What a transient state of a flattened chain stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StateRole {
    /// Mode F: the leaf with this index is running.
    Leaf(usize),
    /// Mode X: the leaf is running and will succeed.
    SuccessPhase(usize),
    /// Mode X: the leaf is running and will fail.
    FailurePhase(usize),
    /// The tree returned Success (absorbing).
    Success,
    /// The tree returned Failure (absorbing).
    Failure,
}

/// A distribution over states: (state, probability), sorted by state.
type Dist = Vec<(usize, f64)>;

fn add_scaled(out: &mut Dist, d: &Dist, w: f64) {
    if w == 0.0 {
        return;
    }
    for &(s, p) in d {
        match out.binary_search_by_key(&s, |&(k, _)| k) {
            Ok(i) => out[i].1 += w * p,
            Err(i) => out.insert(i, (s, w * p)),
        }
    }
}

/// The flattened chain of a tree in mode F or X.
///
/// States: the transient states in depth-first leaf order, then the absorbing root states
/// Success and Failure (the last two). Instantaneous leaves (conditions) and instantaneous
/// phases are vanishing states and are eliminated: their entry probability is passed on at once
/// to their successor ports (docs/sbt-math.md §5.1, §5.2). The generator is upper-triangular.
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    generator: Generator,
    initial: Vec<f64>,
    roles: Vec<StateRole>,
}

impl Chain {
    /// The chain of `flat` in the given mode, from each leaf's [`LeafLaw::tuple`].
    ///
    /// # Errors
    /// Never for a valid [`Flat`]; the `Result` reports an internal inconsistency.
    pub fn build<L: LeafLaw>(flat: &Flat<L>, mode: Mode) -> Result<Self> {
        let tuples: Vec<Tuple> = flat.leaves().iter().map(|l| l.leaf.tuple()).collect();
        Self::from_tuples(flat, &tuples, mode)
    }

    /// The chain of `flat`'s routing with the given leaf tuples (one per leaf, in order).
    ///
    /// # Errors
    /// [`SbtError::Flat`](crate::SbtError::Flat) when the number of tuples differs from the
    /// number of leaves.
    pub fn from_tuples<L>(flat: &Flat<L>, tuples: &[Tuple], mode: Mode) -> Result<Self> {
        let leaves = flat.leaves();
        if tuples.len() != leaves.len() {
            return Err(crate::SbtError::Flat(format!(
                "{} tuples for {} leaves",
                tuples.len(),
                leaves.len()
            )));
        }
        // States of each leaf, in leaf order: (success-side state, failure-side state).
        let mut roles = Vec::new();
        let mut state_of: Vec<(Option<usize>, Option<usize>)> = Vec::with_capacity(leaves.len());
        for (h, t) in tuples.iter().enumerate() {
            match mode {
                Mode::Flattened => {
                    if t.exit_rate().is_some() {
                        roles.push(StateRole::Leaf(h));
                        let s = roles.len() - 1;
                        state_of.push((Some(s), Some(s)));
                    } else {
                        state_of.push((None, None));
                    }
                }
                Mode::SplitPhase => {
                    let mut phase = |p: f64, m: Option<f64>, role: StateRole| {
                        if p > 0.0 && m.is_some_and(|m| m > 0.0) {
                            roles.push(role);
                            Some(roles.len() - 1)
                        } else {
                            None
                        }
                    };
                    let s = phase(t.p_success(), t.mtts(), StateRole::SuccessPhase(h));
                    let f = phase(t.p_failure(), t.mttf(), StateRole::FailurePhase(h));
                    state_of.push((s, f));
                }
            }
        }
        let success = roles.len();
        let failure = success + 1;
        roles.push(StateRole::Success);
        roles.push(StateRole::Failure);
        let mut generator = Generator::new(roles.len());

        // Entry distributions of the leaves, from the last one back.
        let mut entry: Vec<Dist> = vec![Vec::new(); leaves.len()];
        let port = |p: Port, entry: &[Dist]| -> Dist {
            match p {
                Port::Success => vec![(success, 1.0)],
                Port::Failure => vec![(failure, 1.0)],
                Port::Leaf(j) => entry[j].clone(),
            }
        };
        for h in (0..leaves.len()).rev() {
            let t = &tuples[h];
            let to_s = port(leaves[h].on_success, &entry);
            let to_f = port(leaves[h].on_failure, &entry);
            let (p_s, p_f) = (t.p_success(), t.p_failure());
            let mut e = Vec::new();
            match mode {
                Mode::Flattened => {
                    if let (Some(r), Some(lambda)) = (state_of[h].0, t.exit_rate()) {
                        for &(j, w) in &to_s {
                            generator.add_rate(r, j, p_s * lambda * w)?;
                        }
                        for &(j, w) in &to_f {
                            generator.add_rate(r, j, p_f * lambda * w)?;
                        }
                        e.push((r, 1.0));
                    } else {
                        add_scaled(&mut e, &to_s, p_s);
                        add_scaled(&mut e, &to_f, p_f);
                    }
                }
                Mode::SplitPhase => {
                    let (s_state, f_state) = state_of[h];
                    match (s_state, t.mu()) {
                        (Some(r), Some(mu)) => {
                            for &(j, w) in &to_s {
                                generator.add_rate(r, j, mu * w)?;
                            }
                            add_scaled(&mut e, &vec![(r, 1.0)], p_s);
                        }
                        _ => add_scaled(&mut e, &to_s, p_s),
                    }
                    match (f_state, t.nu()) {
                        (Some(r), Some(nu)) => {
                            for &(j, w) in &to_f {
                                generator.add_rate(r, j, nu * w)?;
                            }
                            add_scaled(&mut e, &vec![(r, 1.0)], p_f);
                        }
                        _ => add_scaled(&mut e, &to_f, p_f),
                    }
                }
            }
            entry[h] = e;
        }
        let mut initial = vec![0.0; roles.len()];
        for (s, p) in port(flat.entry(), &entry) {
            initial[s] += p;
        }
        Ok(Self {
            generator,
            initial,
            roles,
        })
    }

    /// The generator G (row convention).
    pub fn generator(&self) -> &Generator {
        &self.generator
    }

    /// The initial distribution π0.
    pub fn initial(&self) -> &[f64] {
        &self.initial
    }

    /// What each state stands for.
    pub fn roles(&self) -> &[StateRole] {
        &self.roles
    }

    /// Index of the absorbing Success state.
    pub fn success_state(&self) -> usize {
        self.roles.len() - 2
    }

    /// Index of the absorbing Failure state.
    pub fn failure_state(&self) -> usize {
        self.roles.len() - 1
    }

    /// Number of states.
    pub fn len(&self) -> usize {
        self.roles.len()
    }

    /// Whether the chain has no states (never: the two root states always exist).
    pub fn is_empty(&self) -> bool {
        self.roles.is_empty()
    }
}

/// The marking chain of one Sequence or Fallback node whose children have the given tuples
/// (docs/sbt-math.md §3), 2N+1 states in the order of its worked example:
///
/// - Sequence: r_1..r_N (child k running), f_1..f_N (child k failed), s;
/// - Fallback: r_1..r_N, f, s_1..s_N (child k succeeded).
///
/// Rates: `G[r_k][next] = p_{s,k}·λ_k` and `G[r_k][fail] = p_{f,k}·λ_k` with λ_k = 1/SJ_k. Children
/// must not be instantaneous (conditions have no marking with a sojourn time; use [`Chain`],
/// which eliminates them).
#[derive(Debug, Clone, PartialEq)]
pub struct NodeChain {
    /// The generator (row convention).
    pub generator: Generator,
    /// Indices of the absorbing Success states.
    pub success_states: Vec<usize>,
    /// Indices of the absorbing Failure states.
    pub failure_states: Vec<usize>,
}

impl NodeChain {
    /// The chain of a control node of `kind` over children with these tuples.
    ///
    /// # Errors
    /// [`SbtError::Flat`](crate::SbtError::Flat) when there are no children or a child is
    /// instantaneous.
    pub fn new(kind: NodeKind, children: &[Tuple]) -> Result<Self> {
        let n = children.len();
        if n == 0 {
            return Err(crate::SbtError::Flat(
                "a control node needs at least one child".to_owned(),
            ));
        }
        let mut generator = Generator::new(2 * n + 1);
        for (k, t) in children.iter().enumerate() {
            let lambda = t.exit_rate().ok_or_else(|| {
                crate::SbtError::Flat(format!(
                    "child {k} is instantaneous and has no marking of its own"
                ))
            })?;
            let (cont, stop, p_cont, p_stop) = match kind {
                NodeKind::Sequence => (
                    if k + 1 < n { k + 1 } else { 2 * n },
                    n + k,
                    t.p_success(),
                    t.p_failure(),
                ),
                NodeKind::Fallback => (
                    if k + 1 < n { k + 1 } else { n },
                    n + 1 + k,
                    t.p_failure(),
                    t.p_success(),
                ),
            };
            generator.add_rate(k, cont, p_cont * lambda)?;
            generator.add_rate(k, stop, p_stop * lambda)?;
        }
        let (success_states, failure_states) = match kind {
            NodeKind::Sequence => (vec![2 * n], (n..2 * n).collect()),
            NodeKind::Fallback => ((n + 1..=2 * n).collect(), vec![n]),
        };
        Ok(Self {
            generator,
            success_states,
            failure_states,
        })
    }

    /// The initial distribution: all mass on r_1.
    pub fn initial(&self) -> Vec<f64> {
        let mut v = vec![0.0; self.generator.len()];
        v[0] = 1.0;
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::law::{Condition, Exponential, Law};
    use crate::tree::Tree;

    #[test]
    fn conditions_are_eliminated() {
        // Sequence(C(0.3), A): mode F has states A, S, F; entering passes 0.3 to A and 0.7 to F.
        let a: Law = Exponential::new(0.8, Some(0.1), Some(0.5)).unwrap().into();
        let c: Law = Condition::new(0.3).unwrap().into();
        let flat = Tree::Sequence(vec![Tree::Leaf(c.clone()), Tree::Leaf(a)])
            .flatten()
            .unwrap();
        let chain = Chain::build(&flat, Mode::Flattened).unwrap();
        assert_eq!(
            chain.roles(),
            &[StateRole::Leaf(1), StateRole::Success, StateRole::Failure]
        );
        assert!((chain.initial()[0] - 0.3).abs() < 1e-15);
        assert!((chain.initial()[2] - 0.7).abs() < 1e-15);
        let x = Chain::build(&flat, Mode::SplitPhase).unwrap();
        assert_eq!(x.len(), 4);
        assert!((x.initial()[0] - 0.24).abs() < 1e-15);
        assert!((x.initial()[1] - 0.06).abs() < 1e-15);
        // A node chain refuses instantaneous children.
        assert!(NodeChain::new(NodeKind::Sequence, &[c.tuple()]).is_err());
        assert!(NodeChain::new(NodeKind::Sequence, &[]).is_err());
    }
}
