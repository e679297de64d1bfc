//! Behavior trees as plain data, and their flattened successor graph (docs/sbt-math.md §5.1).

use serde::Serialize;

use crate::error::{Result, SbtError};

/// Deepest nesting of control nodes accepted (a guard against stack exhaustion).
pub const MAX_DEPTH: usize = 256;

/// A behavior tree of Sequence and Fallback nodes over leaves of type `L` (bonsai style).
///
/// - `Sequence(children)` ticks its children left to right and fails at the first failure;
/// - `Fallback(children)` ticks its children left to right and succeeds at the first success;
/// - `Leaf(l)` is an action or a condition, described by a [`LeafLaw`](crate::LeafLaw).
///
/// Control nodes must have at least one child ([`Tree::validate`]).
#[derive(Debug, Clone, PartialEq)]
pub enum Tree<L> {
    /// A Sequence node.
    Sequence(Vec<Tree<L>>),
    /// A Fallback (selector) node.
    Fallback(Vec<Tree<L>>),
    /// A leaf.
    Leaf(L),
}

/// The kind of a control node.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum NodeKind {
    /// Sequence: succeeds when all children succeed.
    Sequence,
    /// Fallback: succeeds when one child succeeds.
    Fallback,
}

impl NodeKind {
    /// The JSON name, `"sequence"` or `"fallback"`.
    pub fn name(self) -> &'static str {
        match self {
            NodeKind::Sequence => "sequence",
            NodeKind::Fallback => "fallback",
        }
    }
}

/// Formats a node path (child indices from the root) as in error messages:
/// `children[0].children[1]`; the root is the empty string.
pub fn path_string(path: &[usize]) -> String {
    let mut s = String::new();
    for (i, c) in path.iter().enumerate() {
        if i > 0 {
            s.push('.');
        }
        s.push_str("children[");
        s.push_str(&c.to_string());
        s.push(']');
    }
    s
}

impl<L> Tree<L> {
    /// The control node's kind and children, or `None` for a leaf.
    pub fn control(&self) -> Option<(NodeKind, &[Tree<L>])> {
        match self {
            Tree::Sequence(c) => Some((NodeKind::Sequence, c)),
            Tree::Fallback(c) => Some((NodeKind::Fallback, c)),
            Tree::Leaf(_) => None,
        }
    }

    /// A control node of the given kind.
    pub fn node(kind: NodeKind, children: Vec<Tree<L>>) -> Self {
        match kind {
            NodeKind::Sequence => Tree::Sequence(children),
            NodeKind::Fallback => Tree::Fallback(children),
        }
    }

    /// Number of leaves.
    pub fn leaf_count(&self) -> usize {
        match self {
            Tree::Leaf(_) => 1,
            Tree::Sequence(c) | Tree::Fallback(c) => c.iter().map(Tree::leaf_count).sum(),
        }
    }

    /// Number of control nodes.
    pub fn control_count(&self) -> usize {
        match self {
            Tree::Leaf(_) => 0,
            Tree::Sequence(c) | Tree::Fallback(c) => {
                1 + c.iter().map(Tree::control_count).sum::<usize>()
            }
        }
    }

    /// The leaves in depth-first left-to-right order.
    pub fn leaves(&self) -> Vec<&L> {
        fn walk<'a, L>(t: &'a Tree<L>, out: &mut Vec<&'a L>) {
            match t {
                Tree::Leaf(l) => out.push(l),
                Tree::Sequence(c) | Tree::Fallback(c) => c.iter().for_each(|c| walk(c, out)),
            }
        }
        let mut out = Vec::new();
        walk(self, &mut out);
        out
    }

    /// The leaves in depth-first left-to-right order, by value.
    pub fn into_leaves(self) -> Vec<L> {
        fn walk<L>(t: Tree<L>, out: &mut Vec<L>) {
            match t {
                Tree::Leaf(l) => out.push(l),
                Tree::Sequence(c) | Tree::Fallback(c) => c.into_iter().for_each(|c| walk(c, out)),
            }
        }
        let mut out = Vec::new();
        walk(self, &mut out);
        out
    }

    /// The same tree with every leaf mapped by `f`.
    pub fn map<M>(&self, f: &mut impl FnMut(&L) -> M) -> Tree<M> {
        match self {
            Tree::Leaf(l) => Tree::Leaf(f(l)),
            Tree::Sequence(c) => Tree::Sequence(c.iter().map(|c| c.map(f)).collect()),
            Tree::Fallback(c) => Tree::Fallback(c.iter().map(|c| c.map(f)).collect()),
        }
    }

    /// Checks the structure: every control node has a child, nesting is at most
    /// [`MAX_DEPTH`] control nodes deep.
    ///
    /// # Errors
    /// [`SbtError::Structure`] naming the path of the first offending node.
    pub fn validate(&self) -> Result<()> {
        fn walk<L>(t: &Tree<L>, path: &mut Vec<usize>) -> Result<()> {
            let Some((kind, children)) = t.control() else {
                return Ok(());
            };
            if path.len() >= MAX_DEPTH {
                return Err(SbtError::Structure {
                    path: path_string(path),
                    message: format!("control nodes nested deeper than {MAX_DEPTH} levels"),
                });
            }
            if children.is_empty() {
                return Err(SbtError::Structure {
                    path: path_string(path),
                    message: format!("a {} node needs at least one child", kind.name()),
                });
            }
            for (i, c) in children.iter().enumerate() {
                path.push(i);
                walk(c, path)?;
                path.pop();
            }
            Ok(())
        }
        walk(self, &mut Vec::new())
    }

    /// The successor ports of the leaves (in depth-first order) and the entry port.
    fn ports(&self) -> Result<(Vec<(Port, Port)>, Port)> {
        fn compile<L>(
            t: &Tree<L>,
            first: usize,
            s: Port,
            f: Port,
            out: &mut [(Port, Port)],
        ) -> Port {
            match t {
                Tree::Leaf(_) => {
                    out[first] = (s, f);
                    Port::Leaf(first)
                }
                Tree::Sequence(c) | Tree::Fallback(c) => {
                    let is_seq = matches!(t, Tree::Sequence(_));
                    let mut offsets = Vec::with_capacity(c.len());
                    let mut o = first;
                    for child in c {
                        offsets.push(o);
                        o += child.leaf_count();
                    }
                    // Right to left: Sequence chains successes, Fallback chains failures.
                    let mut next = if is_seq { s } else { f };
                    for (child, &o) in c.iter().zip(&offsets).rev() {
                        next = if is_seq {
                            compile(child, o, next, f, out)
                        } else {
                            compile(child, o, s, next, out)
                        };
                    }
                    next
                }
            }
        }
        self.validate()?;
        let mut out = vec![(Port::Success, Port::Failure); self.leaf_count()];
        let entry = compile(self, 0, Port::Success, Port::Failure, &mut out);
        Ok((out, entry))
    }

    /// Compiles the tree into its flattened successor graph (docs/sbt-math.md §5.1), cloning the leaves.
    ///
    /// # Errors
    /// [`SbtError::Structure`] when [`Tree::validate`] fails.
    pub fn flatten(&self) -> Result<Flat<L>>
    where
        L: Clone,
    {
        let (ports, entry) = self.ports()?;
        let leaves = self.leaves().into_iter().cloned().collect::<Vec<_>>();
        Ok(Flat::from_parts(leaves, ports, entry))
    }

    /// Compiles the tree into its flattened successor graph, moving the leaves.
    ///
    /// # Errors
    /// [`SbtError::Structure`] when [`Tree::validate`] fails.
    pub fn into_flat(self) -> Result<Flat<L>> {
        let (ports, entry) = self.ports()?;
        Ok(Flat::from_parts(self.into_leaves(), ports, entry))
    }
}

/// Where control goes when a leaf returns: another leaf, or the root's outcome.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum Port {
    /// The leaf with this depth-first index is ticked next.
    Leaf(usize),
    /// The tree returns Success.
    Success,
    /// The tree returns Failure.
    Failure,
}

/// One leaf of a [`Flat`] graph with its successor ports σ_S and σ_F.
#[derive(Debug, Clone, PartialEq)]
pub struct FlatLeaf<L> {
    /// The leaf.
    pub leaf: L,
    /// σ_S: where control goes when the leaf succeeds.
    pub on_success: Port,
    /// σ_F: where control goes when the leaf fails.
    pub on_failure: Port,
}

/// The flattened successor graph of a tree (docs/sbt-math.md §5.1): the leaves in depth-first
/// left-to-right order, each with its successor ports, and the entry port.
///
/// Successors point forward only (to a larger leaf index or to a root port), so the leaf order
/// is a topological order and every chain built from it is upper-triangular. Besides
/// [`Tree::flatten`], a `Flat` can be built directly ([`Flat::new`]), which expresses routings a
/// plain tree cannot, e.g. [`Flat::fallback_with_returns`].
#[derive(Debug, Clone, PartialEq)]
pub struct Flat<L> {
    leaves: Vec<FlatLeaf<L>>,
    entry: Port,
}

impl<L> Flat<L> {
    fn from_parts(leaves: Vec<L>, ports: Vec<(Port, Port)>, entry: Port) -> Self {
        Self {
            leaves: leaves
                .into_iter()
                .zip(ports)
                .map(|(leaf, (on_success, on_failure))| FlatLeaf {
                    leaf,
                    on_success,
                    on_failure,
                })
                .collect(),
            entry,
        }
    }

    /// A flattened graph built directly.
    ///
    /// # Errors
    /// [`SbtError::Flat`] when the entry or a successor names a leaf out of range, or a successor
    /// of leaf `h` names a leaf `j ≤ h`.
    pub fn new(leaves: Vec<FlatLeaf<L>>, entry: Port) -> Result<Self> {
        let n = leaves.len();
        if let Port::Leaf(j) = entry
            && j >= n
        {
            return Err(SbtError::Flat(format!(
                "the entry names leaf {j}, but there are {n} leaves"
            )));
        }
        for (h, l) in leaves.iter().enumerate() {
            for (what, p) in [("success", l.on_success), ("failure", l.on_failure)] {
                if let Port::Leaf(j) = p {
                    if j >= n {
                        return Err(SbtError::Flat(format!(
                            "leaf {h}: its {what} successor names leaf {j}, but there are {n} \
                             leaves"
                        )));
                    }
                    if j <= h {
                        return Err(SbtError::Flat(format!(
                            "leaf {h}: its {what} successor names leaf {j}; successors must \
                             point forward (to a larger index or to a root port)"
                        )));
                    }
                }
            }
        }
        Ok(Self { leaves, entry })
    }

    /// The routed chain `Sequence(Fallback(c_1..c_N), Return)` where the return's law depends
    /// on which child succeeded: leaves c_1, R_1, c_2, R_2, … with σ_S(c_k) = R_k,
    /// σ_F(c_k) = c_{k+1} (the last fails the root), σ_S(R_k) = root Success and
    /// σ_F(R_k) = root Failure.
    ///
    /// # Errors
    /// [`SbtError::Flat`] when `pairs` is empty.
    pub fn fallback_with_returns(pairs: Vec<(L, L)>) -> Result<Self> {
        let n = pairs.len();
        if n == 0 {
            return Err(SbtError::Flat(
                "a fallback with returns needs at least one child".to_owned(),
            ));
        }
        let mut leaves = Vec::with_capacity(2 * n);
        for (k, (c, r)) in pairs.into_iter().enumerate() {
            let next = if k + 1 < n {
                Port::Leaf(2 * k + 2)
            } else {
                Port::Failure
            };
            leaves.push(FlatLeaf {
                leaf: c,
                on_success: Port::Leaf(2 * k + 1),
                on_failure: next,
            });
            leaves.push(FlatLeaf {
                leaf: r,
                on_success: Port::Success,
                on_failure: Port::Failure,
            });
        }
        Self::new(leaves, Port::Leaf(0))
    }

    /// The leaves with their ports, in order.
    pub fn leaves(&self) -> &[FlatLeaf<L>] {
        &self.leaves
    }

    /// Number of leaves.
    pub fn len(&self) -> usize {
        self.leaves.len()
    }

    /// Whether there are no leaves (the entry is then a root port).
    pub fn is_empty(&self) -> bool {
        self.leaves.is_empty()
    }

    /// The entry port (where the first tick goes).
    pub fn entry(&self) -> Port {
        self.entry
    }

    /// The same graph with every leaf mapped by `f` (ports unchanged).
    pub fn map<M>(&self, mut f: impl FnMut(usize, &L) -> M) -> Flat<M> {
        Flat {
            leaves: self
                .leaves
                .iter()
                .enumerate()
                .map(|(h, l)| FlatLeaf {
                    leaf: f(h, &l.leaf),
                    on_success: l.on_success,
                    on_failure: l.on_failure,
                })
                .collect(),
            entry: self.entry,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Port::{Failure as F, Leaf as L, Success as S};
    use super::*;

    #[test]
    fn flatten_wires_sequence_and_fallback_ports() {
        // Fallback(Sequence(a, b), c, Sequence(d, Fallback(e, f)))
        let t = Tree::Fallback(vec![
            Tree::Sequence(vec![Tree::Leaf('a'), Tree::Leaf('b')]),
            Tree::Leaf('c'),
            Tree::Sequence(vec![
                Tree::Leaf('d'),
                Tree::Fallback(vec![Tree::Leaf('e'), Tree::Leaf('f')]),
            ]),
        ]);
        let flat = t.flatten().unwrap();
        let ports: Vec<(char, Port, Port)> = flat
            .leaves()
            .iter()
            .map(|l| (l.leaf, l.on_success, l.on_failure))
            .collect();
        assert_eq!(
            ports,
            vec![
                ('a', L(1), L(2)),
                ('b', S, L(2)),
                ('c', S, L(3)),
                ('d', L(4), F),
                ('e', S, L(5)),
                ('f', S, F),
            ]
        );
        assert_eq!(flat.entry(), L(0));
        assert_eq!(t.clone().into_flat().unwrap(), flat);
    }

    #[test]
    fn structure_errors_name_the_node() {
        let t: Tree<u8> = Tree::Sequence(vec![Tree::Leaf(1), Tree::Fallback(vec![])]);
        assert_eq!(
            t.flatten().unwrap_err().to_string(),
            "children[1]: a fallback node needs at least one child"
        );
        let mut deep: Tree<u8> = Tree::Leaf(0);
        for _ in 0..=MAX_DEPTH {
            deep = Tree::Sequence(vec![deep]);
        }
        assert!(
            deep.validate()
                .unwrap_err()
                .to_string()
                .ends_with("control nodes nested deeper than 256 levels")
        );
        assert_eq!(path_string(&[0, 2]), "children[0].children[2]");
        assert_eq!(path_string(&[]), "");
    }

    #[test]
    fn flat_graphs_are_validated() {
        let leaf = |s, f| FlatLeaf {
            leaf: (),
            on_success: s,
            on_failure: f,
        };
        let back = Flat::new(
            vec![
                leaf(Port::Leaf(1), Port::Failure),
                leaf(Port::Leaf(0), Port::Failure),
            ],
            Port::Leaf(0),
        );
        assert_eq!(
            back.unwrap_err().to_string(),
            "invalid flattened tree: leaf 1: its success successor names leaf 0; successors \
             must point forward (to a larger index or to a root port)"
        );
        let out = Flat::new(vec![leaf(Port::Success, Port::Leaf(5))], Port::Leaf(0));
        assert!(
            out.unwrap_err()
                .to_string()
                .contains("names leaf 5, but there are 1")
        );
        assert!(Flat::<()>::new(vec![], Port::Leaf(0)).is_err());
        assert!(Flat::<()>::new(vec![], Port::Success).unwrap().is_empty());
        assert!(Flat::<()>::fallback_with_returns(vec![]).is_err());
    }

    #[test]
    fn fallback_with_returns_routes_each_success_to_its_return() {
        let f = Flat::fallback_with_returns(vec![(1, 10), (2, 20), (3, 30)]).unwrap();
        let got: Vec<(i32, Port, Port)> = f
            .leaves()
            .iter()
            .map(|l| (l.leaf, l.on_success, l.on_failure))
            .collect();
        assert_eq!(
            got,
            vec![
                (1, L(1), L(2)),
                (10, S, F),
                (2, L(3), L(4)),
                (20, S, F),
                (3, L(5), F),
                (30, S, F),
            ]
        );
    }
}
