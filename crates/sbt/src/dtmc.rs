//! The DTMC engines (modes F and X): π(t_k) of the flattened chain, with E = exp(GᵀΔt) computed
//! once by uniformization and then stepped, π_{k+1} = E π_k (docs/sbt-math.md §6). Exact at the grid
//! points; E is column-stochastic, so errors do not grow.

use crate::chain::{Chain, Mode};
use crate::curves::{Curves, MASS_TOLERANCE, TimeGrid, check_distribution};
use crate::error::Result;
use crate::expm::DEFAULT_TOLERANCE;
use crate::law::LeafLaw;
use crate::tree::Flat;

/// p_s,T(t_k) and p_f,T(t_k) of `flat` in mode F ([`Mode::Flattened`], the `dtmc` engine) or X
/// ([`Mode::SplitPhase`], the `dtmc-exact` engine).
///
/// # Errors
/// [`SbtError::Numerical`](crate::SbtError::Numerical) when a post-check fails (a state
/// probability clearly negative, `|Σπ − 1| > 1e-12`, a decreasing curve).
///
/// # Example
/// ```
/// use person_search_sbt::{Exponential, Law, Mode, TimeGrid, Tree, dtmc};
/// let a1 = Law::from(Exponential::new(0.8, Some(0.1), Some(0.5))?);
/// let a2 = Law::from(Exponential::new(0.6, Some(0.05), Some(0.2))?);
/// let flat = Tree::Sequence(vec![Tree::Leaf(a1), Tree::Leaf(a2)]).into_flat()?;
/// let curves = dtmc(&flat, &TimeGrid::new(10.0, 1.0)?, Mode::Flattened)?;
/// assert!((curves.at(5.0).unwrap().0 - 0.037423).abs() < 1e-6);
/// # Ok::<(), person_search_sbt::SbtError>(())
/// ```
pub fn dtmc<L: LeafLaw>(flat: &Flat<L>, grid: &TimeGrid, mode: Mode) -> Result<Curves> {
    chain_curves(&Chain::build(flat, mode)?, grid)
}

/// The curves of a chain: the probabilities of its absorbing Success and Failure states.
///
/// # Errors
/// As [`dtmc`].
pub fn chain_curves(chain: &Chain, grid: &TimeGrid) -> Result<Curves> {
    let (s, f) = (chain.success_state(), chain.failure_state());
    let mut p_s = Vec::with_capacity(grid.steps() + 1);
    let mut p_f = Vec::with_capacity(grid.steps() + 1);
    propagate(chain, grid, |_, pi| {
        p_s.push(pi[s]);
        p_f.push(pi[f]);
    })?;
    Curves::new(*grid, p_s, p_f)
}

/// The full state distributions π(t_k), k = 0..K, of a chain.
///
/// # Errors
/// As [`dtmc`].
pub fn chain_distributions(chain: &Chain, grid: &TimeGrid) -> Result<Vec<Vec<f64>>> {
    let mut out = Vec::with_capacity(grid.steps() + 1);
    propagate(chain, grid, |_, pi| out.push(pi.to_vec()))?;
    Ok(out)
}

/// Steps π through the grid, calling `visit(k, π(t_k))` after the checks of each step.
///
/// E has no negative entry (uniformization adds non-negative terms), so π cannot become
/// negative; every step checks `|Σπ − 1| ≤ 1e-12` (and NaN), and the full
/// [`check_distribution`] (which also clamps and reports negatives) runs on π0, on any step
/// whose sum is off, and on the last step.
fn propagate(chain: &Chain, grid: &TimeGrid, mut visit: impl FnMut(usize, &[f64])) -> Result<()> {
    let e = chain.generator().expm(grid.dt(), DEFAULT_TOLERANCE)?;
    let mut pi = chain.initial().to_vec();
    check_distribution(&mut pi, 0.0)?;
    visit(0, &pi);
    let steps = grid.steps();
    for k in 1..=steps {
        e.apply_in_place(&mut pi);
        let sum: f64 = pi.iter().sum();
        let sum_ok = (sum - 1.0).abs() <= MASS_TOLERANCE;
        if k == steps || !sum_ok {
            check_distribution(&mut pi, grid.time(k))?;
        }
        visit(k, &pi);
    }
    Ok(())
}
