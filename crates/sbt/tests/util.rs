//! Shared helpers: leaf constructors, seeded random trees, comparisons.

use person_search_sbt::{
    Condition, Deterministic, Exponential, HybridFailure, HybridSuccess, Law, NodeKind, Tree,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// An exponential action (p_s, μ, ν).
pub fn exp(p_s: f64, mu: f64, nu: f64) -> Law {
    Exponential::new(p_s, Some(mu), Some(nu)).unwrap().into()
}

/// A deterministic action (p_s, τ_s, τ_f).
pub fn det(p_s: f64, tau_s: f64, tau_f: f64) -> Law {
    Deterministic::from_durations(p_s, Some(tau_s), Some(tau_f))
        .unwrap()
        .into()
}

/// A condition.
pub fn cond(p_s: f64) -> Law {
    Condition::new(p_s).unwrap().into()
}

/// A1 of docs/sbt-math.md §3.
pub fn a1() -> Law {
    exp(0.8, 0.1, 0.5)
}

/// A2 of docs/sbt-math.md §3.
pub fn a2() -> Law {
    exp(0.6, 0.05, 0.2)
}

/// Sequence(A1, A2).
pub fn seq2() -> Tree<Law> {
    Tree::Sequence(vec![Tree::Leaf(a1()), Tree::Leaf(a2())])
}

/// Fallback(A1, A2).
pub fn fb2() -> Tree<Law> {
    Tree::Fallback(vec![Tree::Leaf(a1()), Tree::Leaf(a2())])
}

/// `|a − b| ≤ tol`, with a readable message.
#[track_caller]
pub fn assert_close(a: f64, b: f64, tol: f64, what: &str) {
    assert!(
        (a - b).abs() <= tol,
        "{what}: got {a}, expected {b} (difference {:e} > {tol:e})",
        (a - b).abs()
    );
}

/// Relative closeness for mean times.
#[track_caller]
pub fn assert_rel(a: f64, b: f64, tol: f64, what: &str) {
    assert!(
        (a - b).abs() <= tol * b.abs().max(1.0),
        "{what}: got {a}, expected {b}"
    );
}

/// Options for [`random_tree`].
#[derive(Clone, Copy)]
pub struct RandomTree {
    /// Largest number of leaves.
    pub max_leaves: usize,
    /// Probability that a leaf is a condition.
    pub conditions: f64,
    /// Use only exponential laws for actions (otherwise deterministic and hybrid too).
    pub exponential_only: bool,
    /// Set ν = μ on every exponential action.
    pub equal_rates: bool,
    /// Probability that an action's p_s is exactly 0 or 1.
    pub extremes: f64,
}

impl Default for RandomTree {
    fn default() -> Self {
        Self {
            max_leaves: 20,
            conditions: 0.15,
            exponential_only: true,
            equal_rates: false,
            extremes: 0.1,
        }
    }
}

fn random_leaf(rng: &mut ChaCha8Rng, o: RandomTree) -> Law {
    if rng.random::<f64>() < o.conditions {
        return cond(rng.random_range(0.0..=1.0));
    }
    let p = if rng.random::<f64>() < o.extremes {
        if rng.random::<bool>() { 1.0 } else { 0.0 }
    } else {
        rng.random_range(0.05..0.95)
    };
    let mu = rng.random_range(0.02..2.0);
    let nu = if o.equal_rates {
        mu
    } else {
        rng.random_range(0.02..2.0)
    };
    if o.exponential_only {
        return exp(p, mu, nu);
    }
    match rng.random_range(0..4) {
        0 => exp(p, mu, nu),
        1 => Deterministic::new(p, Some(mu), Some(nu)).unwrap().into(),
        2 => HybridFailure::new(mu, nu).unwrap().into(),
        _ => HybridSuccess::new(mu, nu).unwrap().into(),
    }
}

fn random_subtree(rng: &mut ChaCha8Rng, leaves: usize, depth: usize, o: RandomTree) -> Tree<Law> {
    if leaves == 1 && (depth > 0 || rng.random::<f64>() < 0.5) {
        return Tree::Leaf(random_leaf(rng, o));
    }
    // Split the leaves among 1..=4 children.
    let n = rng.random_range(1..=leaves.min(4));
    let mut sizes = vec![1; n];
    for _ in n..leaves {
        let i = rng.random_range(0..n);
        sizes[i] += 1;
    }
    let kind = if rng.random::<bool>() {
        NodeKind::Sequence
    } else {
        NodeKind::Fallback
    };
    let children = sizes
        .into_iter()
        .map(|s| random_subtree(rng, s, depth + 1, o))
        .collect();
    Tree::node(kind, children)
}

/// A random tree of 1..=max_leaves leaves, seeded.
pub fn random_tree(seed: u64, o: RandomTree) -> Tree<Law> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let leaves = rng.random_range(1..=o.max_leaves);
    random_subtree(&mut rng, leaves, 0, o)
}

/// The subtree at a path of child indices.
pub fn subtree<'a, L>(t: &'a Tree<L>, path: &[usize]) -> &'a Tree<L> {
    path.iter().fold(t, |t, &i| match t {
        Tree::Sequence(c) | Tree::Fallback(c) => &c[i],
        Tree::Leaf(_) => panic!("path goes through a leaf"),
    })
}
