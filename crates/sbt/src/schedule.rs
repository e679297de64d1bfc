//! Engine B, the exact age-grid engine (docs/sbt-math.md §7): start-time pmfs of the leaves, pushed
//! through the leaf kernels in depth-first order.
//!
//! ```text
//! a_entry[0] = 1
//! for h in depth-first order:  outS_h = a_h ⊛ s_h  → added to a_{σ_S(h)}  (same for F)
//! p_s,T(t_k) = Σ_{i ≤ k} a_{root S}[i]
//! ```
//!
//! Exact for leaves whose durations are multiples of Δt (deterministic, grid-given); otherwise
//! each start is snapped to the next grid point (an error of at most path length × Δt).
//! Convolutions cost O(K) per geometric run (exponential and hybrid leaves) and
//! O(K·nnz) for dense kernels.

use crate::curves::{Curves, TimeGrid};
use crate::error::{Result, SbtError};

/// Largest number of (leaf, grid point) cells the schedule engine allocates (1 GiB of f64).
pub const MAX_CELLS: usize = 1 << 27;
use crate::law::LeafLaw;
use crate::tree::{Flat, Port};

/// p_s,T(t_k) and p_f,T(t_k) of `flat` under the leaves' true laws ([`LeafLaw::kernel`]).
///
/// # Errors
/// A leaf's kernel error (e.g. a grid law on an incompatible step), [`SbtError::Option`] when
/// (leaves + 2) × (K + 1) exceeds [`MAX_CELLS`], or [`SbtError::Numerical`] when a post-check
/// fails.
pub fn schedule<L: LeafLaw>(flat: &Flat<L>, grid: &TimeGrid) -> Result<Curves> {
    let (root_s, root_f) = root_pmfs(flat, grid)?;
    let cumulate = |v: Vec<f64>| {
        let mut acc = 0.0;
        v.into_iter()
            .map(|x| {
                acc += x;
                acc
            })
            .collect::<Vec<_>>()
    };
    Curves::new(*grid, cumulate(root_s), cumulate(root_f))
}

/// The pmfs of the times at which the root returns Success and Failure:
/// `rootS[k] = Pr(root returns S at t_k)` (after snapping), k = 0..K.
///
/// # Errors
/// As [`schedule`].
pub fn root_pmfs<L: LeafLaw>(flat: &Flat<L>, grid: &TimeGrid) -> Result<(Vec<f64>, Vec<f64>)> {
    let k1 = grid.steps() + 1;
    let n = flat.len();
    if (n + 2).saturating_mul(k1) > MAX_CELLS {
        return Err(SbtError::Option(format!(
            "{n} leaves over {k1} grid points need more than {MAX_CELLS} start-time cells; use a \
             coarser dt or a shorter t_max"
        )));
    }
    // Slots 0..n are the leaves' start pmfs, n is root Success, n + 1 root Failure.
    let slot = |p: Port| match p {
        Port::Leaf(j) => j,
        Port::Success => n,
        Port::Failure => n + 1,
    };
    let mut buf = vec![0.0; (n + 2) * k1];
    let mut first = vec![usize::MAX; n + 2];
    let e = slot(flat.entry());
    buf[e * k1] = 1.0;
    first[e] = 0;
    for (h, leaf) in flat.leaves().iter().enumerate() {
        let start = first[h];
        if start == usize::MAX || start >= k1 {
            continue;
        }
        let kernel = leaf.leaf.kernel(grid.dt(), grid.steps())?;
        let (lo, hi) = buf.split_at_mut((h + 1) * k1);
        let a = &lo[h * k1..];
        for (pmf, port) in [
            (kernel.success(), leaf.on_success),
            (kernel.failure(), leaf.on_failure),
        ] {
            let Some(support) = pmf.support_start() else {
                continue;
            };
            let t = slot(port);
            let target = &mut hi[(t - h - 1) * k1..(t - h) * k1];
            pmf.convolve_add(a, start, target);
            first[t] = first[t].min(start + support);
        }
    }
    let root_s = buf[n * k1..(n + 1) * k1].to_vec();
    let root_f = buf[(n + 1) * k1..].to_vec();
    Ok((root_s, root_f))
}
