//! A tick-based executor of behavior trees with BehaviorTree.CPP v4 semantics (docs/design.md §9).
//!
//! - `Sequence` ticks its children left to right within one tick; a child returning RUNNING
//!   makes the Sequence return RUNNING, and the next tick resumes at that child (earlier
//!   children are not ticked again); a FAILURE resets the Sequence and fails it; when every
//!   child has succeeded, the Sequence resets and succeeds.
//! - `Fallback` is the mirror image: it moves on after a FAILURE and succeeds at the first
//!   SUCCESS.
//! - When a control node finishes, it halts its children: a leaf still RUNNING gets
//!   [`TickLeaf::halt`] (never the case in our trees, where only one leaf runs at a time, but
//!   handled).
//! - A leaf is *started* by its first tick after being idle and keeps its own state while
//!   RUNNING (BehaviorTree.CPP's `StatefulActionNode`: `onStart`, then `onRunning`).
//!
//! The same executor runs the simulator's leaves and scripted leaves in tests; a real robot
//! would implement [`TickLeaf`] over its navigation stack and people tracker.

use person_search_sbt::Tree;

/// What a node returns when ticked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Status {
    /// Finished successfully.
    Success,
    /// Finished with failure.
    Failure,
    /// Still working; tick again.
    Running,
}

/// A leaf the executor ticks, with access to a context `C` (the robot).
pub trait TickLeaf<C: ?Sized> {
    /// Ticks the leaf. `start` is true on the first tick after the leaf was idle (the leaf
    /// should begin its action), false while it is RUNNING.
    fn tick(&mut self, ctx: &mut C, start: bool) -> Status;

    /// Stops the leaf while it is RUNNING (its parent finished or was halted).
    fn halt(&mut self, ctx: &mut C);
}

#[derive(Debug, Clone)]
enum Node<L> {
    Sequence {
        children: Vec<usize>,
        current: usize,
    },
    Fallback {
        children: Vec<usize>,
        current: usize,
    },
    Leaf {
        leaf: L,
        running: bool,
    },
}

/// A behavior tree ready to be ticked.
#[derive(Debug, Clone)]
pub struct Executor<L> {
    nodes: Vec<Node<L>>,
    root: usize,
    ticks: u64,
}

impl<L> Executor<L> {
    /// An executor of `tree` (leaves are moved in).
    pub fn new(tree: Tree<L>) -> Self {
        let mut nodes = Vec::new();
        let root = Self::add(&mut nodes, tree);
        Self {
            nodes,
            root,
            ticks: 0,
        }
    }

    fn add(nodes: &mut Vec<Node<L>>, tree: Tree<L>) -> usize {
        match tree {
            Tree::Leaf(leaf) => {
                nodes.push(Node::Leaf {
                    leaf,
                    running: false,
                });
                nodes.len() - 1
            }
            Tree::Sequence(children) => {
                let ids = children.into_iter().map(|c| Self::add(nodes, c)).collect();
                nodes.push(Node::Sequence {
                    children: ids,
                    current: 0,
                });
                nodes.len() - 1
            }
            Tree::Fallback(children) => {
                let ids = children.into_iter().map(|c| Self::add(nodes, c)).collect();
                nodes.push(Node::Fallback {
                    children: ids,
                    current: 0,
                });
                nodes.len() - 1
            }
        }
    }

    /// Number of root ticks so far.
    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    /// The leaves in depth-first order.
    pub fn leaves(&self) -> impl Iterator<Item = &L> {
        let mut order = Vec::new();
        self.collect_leaves(self.root, &mut order);
        order.into_iter().filter_map(|k| match &self.nodes[k] {
            Node::Leaf { leaf, .. } => Some(leaf),
            _ => None,
        })
    }

    fn collect_leaves(&self, id: usize, out: &mut Vec<usize>) {
        match &self.nodes[id] {
            Node::Leaf { .. } => out.push(id),
            Node::Sequence { children, .. } | Node::Fallback { children, .. } => {
                for &c in children {
                    self.collect_leaves(c, out);
                }
            }
        }
    }

    /// Ticks the root once.
    pub fn tick<C: ?Sized>(&mut self, ctx: &mut C) -> Status
    where
        L: TickLeaf<C>,
    {
        self.ticks += 1;
        let root = self.root;
        self.tick_node(root, ctx)
    }

    /// Ticks until the root returns SUCCESS or FAILURE or `max_ticks` ticks have passed,
    /// calling `between(ctx)` after every RUNNING tick (e.g. to advance a simulator's clock).
    /// Returns the final status (RUNNING if the limit was hit).
    pub fn run<C: ?Sized>(
        &mut self,
        ctx: &mut C,
        max_ticks: u64,
        mut between: impl FnMut(&mut C),
    ) -> Status
    where
        L: TickLeaf<C>,
    {
        for _ in 0..max_ticks {
            match self.tick(ctx) {
                Status::Running => between(ctx),
                done => return done,
            }
        }
        Status::Running
    }

    /// Halts the whole tree (stops a running leaf, resets every control node).
    pub fn halt<C: ?Sized>(&mut self, ctx: &mut C)
    where
        L: TickLeaf<C>,
    {
        let root = self.root;
        self.halt_node(root, ctx);
    }

    fn tick_node<C: ?Sized>(&mut self, id: usize, ctx: &mut C) -> Status
    where
        L: TickLeaf<C>,
    {
        match &mut self.nodes[id] {
            Node::Leaf { leaf, running } => {
                let s = leaf.tick(ctx, !*running);
                *running = s == Status::Running;
                s
            }
            Node::Sequence { .. } => self.tick_control(id, ctx, Status::Success),
            Node::Fallback { .. } => self.tick_control(id, ctx, Status::Failure),
        }
    }

    /// Sequence (`pass` = SUCCESS) and Fallback (`pass` = FAILURE): a child returning `pass`
    /// moves on to the next child in the same tick; the other outcome ends the node.
    fn tick_control<C: ?Sized>(&mut self, id: usize, ctx: &mut C, pass: Status) -> Status
    where
        L: TickLeaf<C>,
    {
        loop {
            let child = match &self.nodes[id] {
                Node::Sequence { children, current } | Node::Fallback { children, current } => {
                    children.get(*current).copied()
                }
                Node::Leaf { .. } => unreachable!("control node expected"),
            };
            let Some(child) = child else {
                // Every child passed.
                self.reset_control(id, ctx);
                return pass;
            };
            match self.tick_node(child, ctx) {
                Status::Running => return Status::Running,
                s if s == pass => {
                    if let Node::Sequence { current, .. } | Node::Fallback { current, .. } =
                        &mut self.nodes[id]
                    {
                        *current += 1;
                    }
                }
                other => {
                    self.reset_control(id, ctx);
                    return other;
                }
            }
        }
    }

    fn reset_control<C: ?Sized>(&mut self, id: usize, ctx: &mut C)
    where
        L: TickLeaf<C>,
    {
        let children = match &mut self.nodes[id] {
            Node::Sequence { children, current } | Node::Fallback { children, current } => {
                *current = 0;
                children.clone()
            }
            Node::Leaf { .. } => return,
        };
        for c in children {
            self.halt_node(c, ctx);
        }
    }

    fn halt_node<C: ?Sized>(&mut self, id: usize, ctx: &mut C)
    where
        L: TickLeaf<C>,
    {
        match &mut self.nodes[id] {
            Node::Leaf { leaf, running } => {
                if *running {
                    leaf.halt(ctx);
                    *running = false;
                }
            }
            Node::Sequence { .. } | Node::Fallback { .. } => self.reset_control(id, ctx),
        }
    }
}

/// A leaf that replays a script of statuses, for tests and for conformance checks against
/// BehaviorTree.CPP: each tick consumes the next status (an exhausted script returns FAILURE),
/// and every tick is recorded in the shared trace as `(name, start)`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScriptedLeaf {
    /// Instance name (what the trace records).
    pub name: String,
    /// Statuses to return, in order.
    pub script: Vec<Status>,
    /// How many were used.
    pub used: usize,
}

impl ScriptedLeaf {
    /// A leaf named `name` returning `script` on its successive ticks.
    pub fn new(name: impl Into<String>, script: Vec<Status>) -> Self {
        Self {
            name: name.into(),
            script,
            used: 0,
        }
    }
}

/// The trace of a scripted run: every leaf tick as `name` (`+name` when it started the leaf),
/// and halts as `!name`.
pub type Trace = Vec<String>;

impl TickLeaf<Trace> for ScriptedLeaf {
    fn tick(&mut self, trace: &mut Trace, start: bool) -> Status {
        trace.push(if start {
            format!("+{}", self.name)
        } else {
            self.name.clone()
        });
        let s = self
            .script
            .get(self.used)
            .copied()
            .unwrap_or(Status::Failure);
        self.used += 1;
        s
    }

    fn halt(&mut self, trace: &mut Trace) {
        trace.push(format!("!{}", self.name));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use Status::{Failure as F, Running as R, Success as S};

    fn leaf(name: &str, script: &[Status]) -> Tree<ScriptedLeaf> {
        Tree::Leaf(ScriptedLeaf::new(name, script.to_vec()))
    }

    fn run(tree: Tree<ScriptedLeaf>) -> (Status, Trace, u64) {
        let mut ex = Executor::new(tree);
        let mut trace = Trace::new();
        let s = ex.run(&mut trace, 100, |_| {});
        (s, trace, ex.ticks())
    }

    #[test]
    fn psbt_shape_wait_fails_search_finds_return_succeeds() {
        // Sequence(Fallback(W0, S01, W1), R): W0 runs 2 ticks then fails, S01 runs then finds.
        let t = Tree::Sequence(vec![
            Tree::Fallback(vec![
                leaf("W0", &[R, R, F]),
                leaf("S01", &[R, S]),
                leaf("W1", &[S]),
            ]),
            leaf("R", &[R, S]),
        ]);
        let (s, trace, ticks) = run(t);
        assert_eq!(s, S);
        assert_eq!(trace, ["+W0", "W0", "W0", "+S01", "S01", "+R", "R"]);
        assert_eq!(ticks, 5);
    }

    #[test]
    fn everything_fails() {
        let t = Tree::Sequence(vec![
            Tree::Fallback(vec![leaf("W0", &[F]), leaf("S01", &[R, F])]),
            leaf("R", &[S]),
        ]);
        let (s, trace, _) = run(t);
        assert_eq!(s, F);
        assert_eq!(trace, ["+W0", "+S01", "S01"]);
    }

    #[test]
    fn failed_return_fails_the_tree() {
        let t = Tree::Sequence(vec![
            Tree::Fallback(vec![leaf("W0", &[S])]),
            leaf("R", &[R, F]),
        ]);
        let (s, trace, _) = run(t);
        assert_eq!(s, F);
        assert_eq!(trace, ["+W0", "+R", "R"]);
    }

    #[test]
    fn running_child_is_resumed_not_restarted() {
        // A Sequence inside a Fallback: the first child is not ticked again while the second
        // one runs.
        let t = Tree::Fallback(vec![
            Tree::Sequence(vec![leaf("A", &[S]), leaf("B", &[R, R, F])]),
            leaf("C", &[S]),
        ]);
        let (s, trace, _) = run(t);
        assert_eq!(s, S);
        assert_eq!(trace, ["+A", "+B", "B", "B", "+C"]);
    }

    #[test]
    fn halting_a_running_tree_halts_the_running_leaf() {
        let t = Tree::Sequence(vec![leaf("A", &[R, R, R])]);
        let mut ex = Executor::new(t);
        let mut trace = Trace::new();
        assert_eq!(ex.tick(&mut trace), R);
        ex.halt(&mut trace);
        assert_eq!(trace, ["+A", "!A"]);
        // After a halt the leaf starts afresh.
        assert_eq!(ex.tick(&mut trace), R);
        assert_eq!(trace.last().unwrap(), "+A");
    }

    #[test]
    fn tree_can_be_run_again_after_finishing() {
        let t = Tree::Sequence(vec![leaf("A", &[S, R, S]), leaf("B", &[S, S])]);
        let mut ex = Executor::new(t);
        let mut trace = Trace::new();
        assert_eq!(ex.tick(&mut trace), S);
        assert_eq!(ex.tick(&mut trace), R);
        assert_eq!(ex.tick(&mut trace), S);
        assert_eq!(trace, ["+A", "+B", "+A", "A", "+B"]);
        assert_eq!(ex.leaves().count(), 2);
    }
}
