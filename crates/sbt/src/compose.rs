//! Composing tuples (p_s, p_f, μ, ν) (docs/sbt-math.md §4).
//!
//! Four ways that agree wherever they all apply (tested on random trees):
//!
//! - [`closed_form`]: the N-ary closed forms of §4.1 for one Sequence or Fallback node;
//! - [`lemma_9_2`]: the book's Lemma 9.2 as printed (§4.2), on the node's marking chain, in the
//!   log domain: path times are carried as ln h, never as e^t;
//! - [`edge_reward`]: the edge-reward form of §4.3 on any forward-only graph, including the
//!   routed [`Flat`] graphs a plain tree cannot express;
//! - [`compose`]: the recursion of Prop. 9.1 (§4.4), bottom-up over a [`Tree`] with either of the
//!   first two at each control node.
//!
//! [`mu_t`] is the 2021 paper's μ_T (§4.5, paper eq. 3) with tuples that may vary with time.

use serde::Serialize;

use crate::curves::TimeGrid;
use crate::error::{Result, SbtError};
use crate::law::LeafLaw;
use crate::tree::{Flat, NodeKind, Port, Tree, path_string};
use crate::tuple::Tuple;

/// The closed forms of docs/sbt-math.md §4.1 for a control node over children with the given tuples.
///
/// Sequence: p_s = Π p_{s,j}, MTTS = Σ t_{s,j}, MTTF = Σ_k P_k p_{f,k}(S_k + t_{f,k}) / p_f with
/// P_k = Π_{j<k} p_{s,j} and S_k = Σ_{j<k} t_{s,j}; Fallback symmetrically. Children after one
/// that can never pass control on (p = 0) are unreachable and contribute nothing. An empty
/// Sequence succeeds at once and an empty Fallback fails at once.
pub fn closed_form(kind: NodeKind, children: &[Tuple]) -> Tuple {
    // "Pass" is the outcome that hands control to the next child, "stop" the other one.
    let pass = |c: &Tuple| match kind {
        NodeKind::Sequence => (c.p_success(), c.mtts()),
        NodeKind::Fallback => (c.p_failure(), c.mttf()),
    };
    let stop = |c: &Tuple| match kind {
        NodeKind::Sequence => (c.p_failure(), c.mttf()),
        NodeKind::Fallback => (c.p_success(), c.mtts()),
    };
    let mut reach = 1.0;
    let mut elapsed = 0.0;
    let mut p_stop = 0.0;
    let mut e_stop = 0.0;
    for c in children {
        let (ps, ts) = stop(c);
        if ps > 0.0 {
            let w = reach * ps;
            p_stop += w;
            e_stop += w * (elapsed + ts.unwrap_or(0.0));
        }
        let (pp, tp) = pass(c);
        if pp == 0.0 {
            reach = 0.0;
            break;
        }
        reach *= pp;
        elapsed += tp.unwrap_or(0.0);
    }
    let p_pass = reach;
    let t_pass = (p_pass > 0.0).then_some(elapsed);
    let t_stop = (p_stop > 0.0).then(|| e_stop / p_stop);
    match kind {
        NodeKind::Sequence => Tuple::from_parts(p_pass, 1.0 - p_pass, t_pass, t_stop),
        NodeKind::Fallback => Tuple::from_parts(1.0 - p_pass, p_pass, t_stop, t_pass),
    }
}

/// `ln(e^a + e^b)` with `−∞` for "no path".
fn log_sum_exp(a: f64, b: f64) -> f64 {
    if a == f64::NEG_INFINITY {
        return b;
    }
    if b == f64::NEG_INFINITY {
        return a;
    }
    let (hi, lo) = if a >= b { (a, b) } else { (b, a) };
    hi + (lo - hi).exp().ln_1p()
}

/// Log-domain matrix product: `(A ⊗ B)[i][j] = ln Σ_k e^{A[i][k] + B[k][j]}`.
fn log_matmul(a: &[Vec<f64>], b: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let cols = b.first().map_or(0, Vec::len);
    a.iter()
        .map(|row| {
            (0..cols)
                .map(|j| {
                    row.iter()
                        .zip(b)
                        .fold(f64::NEG_INFINITY, |acc, (&x, brow)| {
                            log_sum_exp(acc, x + brow[j])
                        })
                })
                .collect()
        })
        .collect()
}

/// Plain matrix product.
fn matmul(a: &[Vec<f64>], b: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let cols = b.first().map_or(0, Vec::len);
    a.iter()
        .map(|row| {
            (0..cols)
                .map(|j| row.iter().zip(b).map(|(&x, brow)| x * brow[j]).sum())
                .collect()
        })
        .collect()
}

/// The matrices of Lemma 9.2 for one control node (docs/sbt-math.md §4.2), in the [to, from] layout:
/// rows are absorbing states, columns are the transient states r_1..r_N (column 0 is the
/// initial state).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Lemma92 {
    /// The node's kind.
    pub kind: NodeKind,
    /// U^F = R_F U: absorption probabilities in each failure state.
    pub u_failure: Vec<Vec<f64>>,
    /// U^S = R_S U: absorption probabilities in each success state.
    pub u_success: Vec<Vec<f64>>,
    /// ln H^F = ln(A_F Σ_i A_Tⁱ): path times to each failure state (`None` = no path, h = 0).
    pub log_h_failure: Vec<Vec<Option<f64>>>,
    /// ln H^S: path times to each success state.
    pub log_h_success: Vec<Vec<Option<f64>>>,
    /// The node's tuple: p = Σ_i u_{i1}, MTT = Σ_i u_{i1} ln h_{i1} / Σ_i u_{i1}.
    pub tuple: Tuple,
}

/// Lemma 9.2 as printed, for a control node over children with these tuples (docs/sbt-math.md §4.2).
///
/// Canonical ordering (9.43): transient r_1..r_N, then the failure states, then the success
/// states; Pᵀ = [[T, 0, 0], [R_F, I, 0], [R_S, 0, I]]. U = Σ Tⁱ = (I − T)^{−1} by forward
/// substitution. The book's H = A Σ Aⁱ with a_ij = e^{t_ij} is computed in the log domain
/// (log-sum-exp products), so ln h is the path time itself and nothing overflows. Transit
/// times: a success edge of child h takes t_{s,h} = 1/μ_h, a failure edge t_{f,h} = 1/ν_h.
pub fn lemma_9_2(kind: NodeKind, children: &[Tuple]) -> Lemma92 {
    let n = children.len();
    let ninf = f64::NEG_INFINITY;
    let log_t = |t: Option<f64>| t.unwrap_or(ninf);
    // Transient block T and its log transit times.
    let mut t = vec![vec![0.0; n]; n];
    let mut lat = vec![vec![ninf; n]; n];
    // Absorbing blocks.
    let (n_f, n_s) = match kind {
        NodeKind::Sequence => (n, 1),
        NodeKind::Fallback => (1, n),
    };
    let mut rf = vec![vec![0.0; n]; n_f];
    let mut laf = vec![vec![ninf; n]; n_f];
    let mut rs = vec![vec![0.0; n]; n_s];
    let mut las = vec![vec![ninf; n]; n_s];
    for (k, c) in children.iter().enumerate() {
        let (p_pass, t_pass, p_stop, t_stop) = match kind {
            NodeKind::Sequence => (c.p_success(), c.mtts(), c.p_failure(), c.mttf()),
            NodeKind::Fallback => (c.p_failure(), c.mttf(), c.p_success(), c.mtts()),
        };
        // The "pass" edge goes to r_{k+1}, or for the last child to the node's own outcome.
        if k + 1 < n {
            t[k + 1][k] = p_pass;
            lat[k + 1][k] = log_t(t_pass);
        }
        match kind {
            NodeKind::Sequence => {
                rf[k][k] = p_stop;
                laf[k][k] = log_t(t_stop);
                if k + 1 == n {
                    rs[0][k] = p_pass;
                    las[0][k] = log_t(t_pass);
                }
            }
            NodeKind::Fallback => {
                rs[k][k] = p_stop;
                las[k][k] = log_t(t_stop);
                if k + 1 == n {
                    rf[0][k] = p_pass;
                    laf[0][k] = log_t(t_pass);
                }
            }
        }
    }
    // U = (I − T)^{−1}: U[i][j] = δ_ij + Σ_{k<i} T[i][k] U[k][j] (T strictly lower).
    let mut u: Vec<Vec<f64>> = Vec::with_capacity(n);
    for (i, ti) in t.iter().enumerate() {
        let row: Vec<f64> = (0..n)
            .map(|j| {
                let identity = if i == j { 1.0 } else { 0.0 };
                identity + ti.iter().zip(&u).map(|(&tik, uk)| tik * uk[j]).sum::<f64>()
            })
            .collect();
        u.push(row);
    }
    // Σ_{i ≥ 0} A_Tⁱ in the log domain; A_T is nilpotent.
    let mut sum = vec![vec![ninf; n]; n];
    for (i, row) in sum.iter_mut().enumerate() {
        row[i] = 0.0;
    }
    let mut power = sum.clone();
    for _ in 0..n {
        power = log_matmul(&power, &lat);
        if power.iter().flatten().all(|&x| x == ninf) {
            break;
        }
        for (srow, prow) in sum.iter_mut().zip(&power) {
            for (s, &p) in srow.iter_mut().zip(prow) {
                *s = log_sum_exp(*s, p);
            }
        }
    }
    let u_failure = matmul(&rf, &u);
    let u_success = matmul(&rs, &u);
    let opt = |m: Vec<Vec<f64>>| -> Vec<Vec<Option<f64>>> {
        m.into_iter()
            .map(|r| r.into_iter().map(|x| (x > ninf).then_some(x)).collect())
            .collect()
    };
    let log_h_failure = opt(log_matmul(&laf, &sum));
    let log_h_success = opt(log_matmul(&las, &sum));
    let summarise = |uu: &[Vec<f64>], lh: &[Vec<Option<f64>>]| {
        let mut p = 0.0;
        let mut e = 0.0;
        for (ur, lr) in uu.iter().zip(lh) {
            let w = ur.first().copied().unwrap_or(0.0);
            if w > 0.0 {
                p += w;
                e += w * lr.first().copied().flatten().unwrap_or(0.0);
            }
        }
        (p, (p > 0.0).then(|| e / p))
    };
    let (p_s, mtts) = summarise(&u_success, &log_h_success);
    let (p_f, mttf) = summarise(&u_failure, &log_h_failure);
    let tuple = if n == 0 {
        closed_form(kind, children)
    } else {
        Tuple::from_parts(p_s, p_f, mtts, mttf)
    };
    Lemma92 {
        kind,
        u_failure,
        u_success,
        log_h_failure,
        log_h_success,
        tuple,
    }
}

/// The edge-reward form of docs/sbt-math.md §4.3 on a forward-only graph with the given leaf tuples:
/// x_j = Pr(visit j) (forward pass), B_A(k) = Pr(absorb in A | at k) (backward pass),
/// E[T·1_A] = Σ_{edges j→k} x_j P_jk t_jk B_A(k) and MTT_A = E[T·1_A] / B_A(entry).
///
/// Exact for the mean conditional durations whatever the routing, so it covers the routed
/// [`Flat`] graphs (e.g. [`Flat::fallback_with_returns`]).
///
/// # Errors
/// [`SbtError::Flat`] when the number of tuples differs from the number of leaves.
pub fn edge_reward<L>(flat: &Flat<L>, tuples: &[Tuple]) -> Result<Tuple> {
    let n = flat.len();
    if tuples.len() != n {
        return Err(SbtError::Flat(format!(
            "{} tuples for {n} leaves",
            tuples.len()
        )));
    }
    Ok(edge_reward_by(flat, |h| tuples[h]))
}

/// [`edge_reward`] with the tuple of leaf `h` given by `tuple_of(h)`.
pub fn edge_reward_by<L>(flat: &Flat<L>, tuple_of: impl Fn(usize) -> Tuple) -> Tuple {
    let n = flat.len();
    let tuples: Vec<Tuple> = (0..n).map(tuple_of).collect();
    let leaves = flat.leaves();
    // Backward: B_S, B_F of each leaf.
    let mut b = vec![(0.0, 0.0); n];
    let absorb = |p: Port, b: &[(f64, f64)]| match p {
        Port::Success => (1.0, 0.0),
        Port::Failure => (0.0, 1.0),
        Port::Leaf(j) => b[j],
    };
    for h in (0..n).rev() {
        let (ss, sf) = absorb(leaves[h].on_success, &b);
        let (fs, ff) = absorb(leaves[h].on_failure, &b);
        let (p_s, p_f) = (tuples[h].p_success(), tuples[h].p_failure());
        b[h] = (p_s * ss + p_f * fs, p_s * sf + p_f * ff);
    }
    // Forward: visit probabilities and the rewards.
    let mut x = vec![0.0; n];
    if let Port::Leaf(j) = flat.entry() {
        x[j] = 1.0;
    }
    let (mut e_s, mut e_f) = (0.0, 0.0);
    for h in 0..n {
        let xh = x[h];
        if xh == 0.0 {
            continue;
        }
        let tu = &tuples[h];
        for (p, t, port) in [
            (tu.p_success(), tu.mtts(), leaves[h].on_success),
            (tu.p_failure(), tu.mttf(), leaves[h].on_failure),
        ] {
            if p == 0.0 {
                continue;
            }
            let w = xh * p;
            if let Port::Leaf(j) = port {
                x[j] += w;
            }
            let (bs, bf) = absorb(port, &b);
            let t = t.unwrap_or(0.0);
            e_s += w * t * bs;
            e_f += w * t * bf;
        }
    }
    let (p_s, p_f) = absorb(flat.entry(), &b);
    Tuple::from_parts(
        p_s,
        p_f,
        (p_s > 0.0).then(|| e_s / p_s),
        (p_f > 0.0).then(|| e_f / p_f),
    )
}

/// The root tuple of a flattened graph from its leaves' SBT tuples ([`LeafLaw::tuple`]), by
/// the edge-reward form.
pub fn flat_tuple<L: LeafLaw>(flat: &Flat<L>) -> Tuple {
    edge_reward_by(flat, |h| flat.leaves()[h].leaf.tuple())
}

/// The root tuple of a flattened graph from its leaves' true conditional means
/// ([`LeafLaw::true_tuple`]).
pub fn flat_true_tuple<L: LeafLaw>(flat: &Flat<L>) -> Tuple {
    edge_reward_by(flat, |h| flat.leaves()[h].leaf.true_tuple())
}

/// Which per-node composition [`compose`] applies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Composition {
    /// The closed forms of §4.1 ([`closed_form`]).
    #[default]
    ClosedForm,
    /// Lemma 9.2 in the log domain ([`lemma_9_2`]).
    Lemma92,
}

/// The tuple of one control node of a tree.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NodeStats {
    /// Child indices from the root (empty for the root).
    pub path: Vec<usize>,
    /// The path as in the tree JSON, `children[0].children[1]` (empty for the root).
    pub path_string: String,
    /// The node's kind.
    pub kind: NodeKind,
    /// The node's tuple.
    pub tuple: Tuple,
}

/// The recursion of Prop. 9.1 (docs/sbt-math.md §4.4): every control node's tuple from its children's,
/// bottom-up, with leaves' [`LeafLaw::tuple`]. Returns the root's tuple and the control nodes in
/// pre-order (root first).
///
/// # Errors
/// [`SbtError::Structure`] when [`Tree::validate`] fails.
pub fn compose<L: LeafLaw>(tree: &Tree<L>, method: Composition) -> Result<(Tuple, Vec<NodeStats>)> {
    fn walk<L: LeafLaw>(
        t: &Tree<L>,
        method: Composition,
        path: &mut Vec<usize>,
        out: &mut Vec<NodeStats>,
    ) -> Tuple {
        let (kind, children) = match t {
            Tree::Leaf(l) => return l.tuple(),
            Tree::Sequence(c) => (NodeKind::Sequence, c),
            Tree::Fallback(c) => (NodeKind::Fallback, c),
        };
        let me = out.len();
        out.push(NodeStats {
            path: path.clone(),
            path_string: path_string(path),
            kind,
            tuple: Tuple::from_parts(0.0, 1.0, None, None),
        });
        let tuples: Vec<Tuple> = children
            .iter()
            .enumerate()
            .map(|(i, c)| {
                path.push(i);
                let r = walk(c, method, path, out);
                path.pop();
                r
            })
            .collect();
        let tuple = match method {
            Composition::ClosedForm => closed_form(kind, &tuples),
            Composition::Lemma92 => lemma_9_2(kind, &tuples).tuple,
        };
        out[me].tuple = tuple;
        tuple
    }
    tree.validate()?;
    let mut out = Vec::new();
    let root = walk(tree, method, &mut Vec::new(), &mut out);
    Ok((root, out))
}

/// How [`mu_t`] averages over the time steps κ (docs/sbt-math.md §4.5, paper eq. 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize)]
pub enum Averaging {
    /// μ_T = [mean_κ MTTS(κ)]^{−1} (the recommended reading of `avg(·)^{−1}`).
    #[default]
    InverseOfMean,
    /// μ_T = mean_κ 1/MTTS(κ).
    MeanOfInverse,
}

/// The 2021 paper's μ_T (paper eq. 3, docs/sbt-math.md §4.5): MTTS(κ) is the root's mean time to success with every
/// leaf tuple frozen at t_κ = κΔt (`tuple_at(t_κ, leaf index, leaf)`), κ = 0..K, skipping κ where
/// the root cannot succeed; the values are averaged as `averaging` says. With time-invariant
/// tuples this is exactly 1/MTTS. Returns `None` when the root can succeed at no κ, and `+∞`
/// when the root is instantaneous.
pub fn mu_t<L>(
    flat: &Flat<L>,
    grid: &TimeGrid,
    mut tuple_at: impl FnMut(f64, usize, &L) -> Tuple,
    averaging: Averaging,
) -> Option<f64> {
    let mut acc = 0.0;
    let mut count = 0_usize;
    let mut tuples = Vec::with_capacity(flat.len());
    for k in 0..=grid.steps() {
        let t = grid.time(k);
        tuples.clear();
        tuples.extend(
            flat.leaves()
                .iter()
                .enumerate()
                .map(|(h, l)| tuple_at(t, h, &l.leaf)),
        );
        let root = edge_reward_by(flat, |h| tuples[h]);
        let Some(m) = root.mtts() else { continue };
        count += 1;
        acc += match averaging {
            Averaging::InverseOfMean => m,
            Averaging::MeanOfInverse => 1.0 / m,
        };
    }
    if count == 0 {
        return None;
    }
    let mean = acc / count as f64;
    Some(match averaging {
        Averaging::InverseOfMean => 1.0 / mean,
        Averaging::MeanOfInverse => mean,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_sum_exp_is_exact_with_one_path_and_stable_with_many() {
        let ninf = f64::NEG_INFINITY;
        assert_eq!(log_sum_exp(ninf, 22.0), 22.0);
        assert_eq!(log_sum_exp(22.0, ninf), 22.0);
        assert_eq!(log_sum_exp(ninf, ninf), ninf);
        // ln(e^1000 + e^1000) = 1000 + ln 2, where e^1000 overflows.
        assert!((log_sum_exp(1000.0, 1000.0) - (1000.0 + 2.0_f64.ln())).abs() < 1e-12);
    }

    #[test]
    fn empty_nodes_are_identities() {
        let s = closed_form(NodeKind::Sequence, &[]);
        assert_eq!((s.p_success(), s.mtts()), (1.0, Some(0.0)));
        let f = closed_form(NodeKind::Fallback, &[]);
        assert_eq!((f.p_failure(), f.mttf()), (1.0, Some(0.0)));
        assert_eq!(lemma_9_2(NodeKind::Fallback, &[]).tuple, f);
    }
}
