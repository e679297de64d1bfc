//! # person-search-sbt
//!
//! Stochastic behavior trees (SBT, Colledanchise & Ögren, ch. 9; Stuede et al., ICRA 2021):
//! the tree model, leaf laws and the analysis engines, after `docs/sbt-math.md`.
//!
//! The pipeline is **[`Tree`] → [`Flat`] → engine → [`Curves`]**:
//!
//! 1. A [`Tree<L>`](Tree) of [`Tree::Sequence`], [`Tree::Fallback`] and [`Tree::Leaf`] nodes, generic
//!    over its leaf; leaves implement [`LeafLaw`] ([`Law`] holds the built-in laws:
//!    [`Exponential`], [`Deterministic`], [`HybridFailure`], [`HybridSuccess`], [`Condition`],
//!    [`GridLaw`]). [`json`] reads and writes the tree JSON of docs/formats.md §6.
//! 2. [`Tree::flatten`] compiles it to a [`Flat`] successor graph: leaves in depth-first order,
//!    each with its success and failure ports. A `Flat` can also be built directly
//!    ([`Flat::new`], [`Flat::fallback_with_returns`]) for routings a tree cannot express.
//! 3. An engine computes p_s,T(t_k) and p_f,T(t_k) on t_k = kΔt ([`TimeGrid`]):
//!    - [`dtmc()`] with [`Mode::Flattened`] (the papers' chain, `dtmc`) or [`Mode::SplitPhase`]
//!      (`dtmc-exact`): a [`Chain`] whose generator's exponential is computed once by
//!      uniformization ([`expm`]) and stepped;
//!    - [`schedule()`]: Engine B, exact on the leaves' true laws ([`kernel`]);
//!    - [`monte_carlo`]: seeded sampled executions.
//!
//!    [`analyze`] runs any of them ([`Engine`]).
//! 4. Mean times: [`compose()`] (the Prop. 9.1 recursion with the closed forms or the
//!    log-domain Lemma 9.2, per control node), [`edge_reward`] (any `Flat`), [`mu_t`] (the
//!    2021 μ_T).
//!
//! Every result passes post-checks (probabilities in [0, 1], mass conserved to 1e-12, curves
//! non-decreasing); a violation is an [`SbtError`], never a silent fix.
//!
//! ```
//! use person_search_sbt::{
//!     Composition, Engine, Exponential, Law, TimeGrid, Tree, analyze, compose,
//! };
//!
//! // Sequence(A1, A2), the worked example of docs/sbt-math.md §3.
//! let a1 = Law::from(Exponential::new(0.8, Some(0.1), Some(0.5))?);
//! let a2 = Law::from(Exponential::new(0.6, Some(0.05), Some(0.2))?);
//! let tree = Tree::Sequence(vec![Tree::Leaf(a1), Tree::Leaf(a2)]);
//!
//! let (root, _nodes) = compose(&tree, Composition::ClosedForm)?;
//! assert!((root.p_success() - 0.48).abs() < 1e-12);
//! assert!((root.mtts().unwrap() - 30.0).abs() < 1e-9);
//!
//! let flat = tree.flatten()?;
//! let grid = TimeGrid::new(100.0, 1.0)?;
//! let result = analyze(&flat, &grid, Engine::Dtmc)?;
//! let (p_s, p_f) = result.curves.at(10.0).unwrap();
//! assert!((p_s - 0.111485).abs() < 1e-6 && (p_f - 0.213508).abs() < 1e-6);
//! # Ok::<(), person_search_sbt::SbtError>(())
//! ```

pub mod analysis;
pub mod chain;
pub mod compose;
pub mod curves;
pub mod dtmc;
pub mod error;
pub mod expm;
pub mod json;
pub mod kernel;
pub mod law;
pub mod montecarlo;
pub mod schedule;
pub mod tree;
pub mod tuple;

pub use analysis::{Analysis, Engine, analyze};
pub use chain::{Chain, Mode, NodeChain, StateRole};
pub use compose::{
    Averaging, Composition, Lemma92, NodeStats, closed_form, compose, edge_reward, edge_reward_by,
    flat_true_tuple, flat_tuple, lemma_9_2, mu_t,
};
pub use curves::{Curves, TimeGrid};
pub use dtmc::{chain_curves, chain_distributions, dtmc};
pub use error::{Result, SbtError};
pub use expm::{
    Generator, PoissonTerms, PoissonWeights, TransitionMatrix, poisson_terms, poisson_weights,
};
pub use json::JsonLeaf;
pub use kernel::{GeometricRun, Kernel, Pmf};
pub use law::{
    Condition, Deterministic, Exponential, GridLaw, HybridFailure, HybridSuccess, Law, LeafLaw,
    Outcome,
};
pub use montecarlo::{MonteCarlo, MonteCarloOptions, monte_carlo, sample_run};
pub use schedule::{root_pmfs, schedule};
pub use tree::{Flat, FlatLeaf, NodeKind, Port, Tree};
pub use tuple::Tuple;
