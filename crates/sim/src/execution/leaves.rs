//! The three leaves of a person-search tree, with BehaviorTree.CPP `StatefulActionNode`
//! semantics (the first tick after being idle starts the action, later ticks check on it), and
//! the executable form of a [`Plan`]'s tree.
//!
//! | leaf | starts | SUCCESS | FAILURE |
//! |---|---|---|---|
//! | [`WaitForPerson`] | [`Robot::wait_at`] the place | a person is found by the timeout | the timeout T′ has passed |
//! | [`SearchPath`] | [`Robot::navigate`] along the planned path | a person is found before the robot arrives | arrival without a person, or a navigation failure |
//! | [`ReturnTo`] | [`Robot::navigate`] to the help location | arrival | a navigation failure |
//!
//! A leaf decides on the first tick at which the robot reports the deciding event; a person
//! found at time t counts for a wait when t ≤ start + T′ and for a search when t is not after
//! the navigation ended, so a person the robot reports in the same control period as the
//! timeout or the arrival is ordered by the event times, not by the tick. A leaf halted while
//! RUNNING stops the robot.
//!
//! Every leaf keeps a [`LeafRecord`] of its last execution (start, end, outcome), which the
//! trials read after a run.

use person_search_sbt::Tree;

use super::robot::{Found, NavFailure, NavGoal, NavState, Robot, RobotPose};
use person_search_core::grid::Point;
use person_search_core::planner::{Plan, Step};
use person_search_core::runtime::{Status, TickLeaf};

/// Slack of the time comparisons, seconds (absorbs rounding of clocks that add up Δt).
const TIME_EPS: f64 = 1e-9;

/// Name of the return leaf (as in the exported BehaviorTree.CPP XML).
pub const RETURN_NAME: &str = "R_P0";

/// How a leaf's last execution ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LeafOutcome {
    /// A person was found (wait or search).
    Found(Found),
    /// The wait timed out.
    TimedOut,
    /// The search arrived at its goal without finding anyone.
    Arrived,
    /// Navigation failed (search or return).
    NavigationFailed(NavFailure),
    /// The return arrived at the help location.
    Returned,
    /// The leaf was halted while running.
    Halted,
}

impl LeafOutcome {
    /// A short name for reports.
    pub fn id(&self) -> &'static str {
        match self {
            LeafOutcome::Found(_) => "found",
            LeafOutcome::TimedOut => "timeout",
            LeafOutcome::Arrived => "arrived",
            LeafOutcome::NavigationFailed(f) => f.id(),
            LeafOutcome::Returned => "returned",
            LeafOutcome::Halted => "halted",
        }
    }
}

/// What a leaf did the last time it ran.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LeafRecord {
    /// How many times it was started.
    pub starts: u32,
    /// Robot time of the last start.
    pub started: Option<f64>,
    /// Robot time of the tick at which it last finished.
    pub ended: Option<f64>,
    /// How it last finished.
    pub outcome: Option<LeafOutcome>,
}

impl LeafRecord {
    fn start(&mut self, now: f64) {
        self.starts += 1;
        self.started = Some(now);
        self.ended = None;
        self.outcome = None;
    }

    fn finish(&mut self, now: f64, outcome: LeafOutcome) {
        self.ended = Some(now);
        self.outcome = Some(outcome);
    }
}

/// Wait at a place for a person, at most `timeout` seconds.
#[derive(Debug, Clone, PartialEq)]
pub struct WaitForPerson {
    /// Instance name (`W_P2`).
    pub name: String,
    /// Where to wait (normally where the robot already is).
    pub place: RobotPose,
    /// Timeout T′ in seconds.
    pub timeout: f64,
    /// The last execution.
    pub record: LeafRecord,
}

impl WaitForPerson {
    /// A wait named `name` at `place` with timeout `timeout` seconds.
    pub fn new(name: impl Into<String>, place: RobotPose, timeout: f64) -> Self {
        Self {
            name: name.into(),
            place,
            timeout,
            record: LeafRecord::default(),
        }
    }
}

impl<R: Robot + ?Sized> TickLeaf<R> for WaitForPerson {
    fn tick(&mut self, robot: &mut R, start: bool) -> Status {
        if start {
            robot.wait_at(self.place);
            self.record.start(robot.now());
        }
        let now = robot.now();
        let deadline = self.record.started.unwrap_or(now) + self.timeout;
        if let Some(found) = robot.person_found()
            && found.time <= deadline + TIME_EPS
        {
            self.record.finish(now, LeafOutcome::Found(found));
            return Status::Success;
        }
        if now >= deadline - TIME_EPS {
            self.record.finish(now, LeafOutcome::TimedOut);
            return Status::Failure;
        }
        Status::Running
    }

    fn halt(&mut self, robot: &mut R) {
        robot.stop();
        self.record.finish(robot.now(), LeafOutcome::Halted);
    }
}

/// Drive along a planned path to `goal`, looking for a person on the way.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchPath {
    /// Instance name (`S_P0_P2`).
    pub name: String,
    /// The planned path, start first.
    pub path: Vec<Point>,
    /// The goal (the path's end).
    pub goal: Point,
    /// The last execution.
    pub record: LeafRecord,
}

impl SearchPath {
    /// A search named `name` along `path` (its last point is the goal).
    pub fn new(name: impl Into<String>, path: Vec<Point>) -> Self {
        let goal = path.last().copied().unwrap_or_default();
        Self {
            name: name.into(),
            path,
            goal,
            record: LeafRecord::default(),
        }
    }
}

impl<R: Robot + ?Sized> TickLeaf<R> for SearchPath {
    fn tick(&mut self, robot: &mut R, start: bool) -> Status {
        if start {
            robot.navigate(&NavGoal {
                goal: self.goal,
                path: Some(&self.path),
            });
            self.record.start(robot.now());
        }
        let now = robot.now();
        let nav = robot.navigation();
        let ended = match nav {
            NavState::Arrived { at } | NavState::Failed { at, .. } => Some(at),
            NavState::Idle => Some(now),
            NavState::Driving => None,
        };
        if let Some(found) = robot.person_found()
            && ended.is_none_or(|end| found.time <= end + TIME_EPS)
        {
            robot.stop();
            self.record.finish(now, LeafOutcome::Found(found));
            return Status::Success;
        }
        let outcome = match nav {
            NavState::Driving => return Status::Running,
            NavState::Arrived { .. } => LeafOutcome::Arrived,
            NavState::Failed { reason, .. } => LeafOutcome::NavigationFailed(reason),
            // The robot dropped the goal on its own: count it as a navigation failure.
            NavState::Idle => LeafOutcome::NavigationFailed(NavFailure::Aborted),
        };
        self.record.finish(now, outcome);
        Status::Failure
    }

    fn halt(&mut self, robot: &mut R) {
        robot.stop();
        self.record.finish(robot.now(), LeafOutcome::Halted);
    }
}

/// Drive back to the help location (the paper's "Move to P0").
#[derive(Debug, Clone, PartialEq)]
pub struct ReturnTo {
    /// Instance name (`R_P0`).
    pub name: String,
    /// The help location.
    pub goal: Point,
    /// The last execution.
    pub record: LeafRecord,
}

impl ReturnTo {
    /// A return named `name` to `goal`.
    pub fn new(name: impl Into<String>, goal: Point) -> Self {
        Self {
            name: name.into(),
            goal,
            record: LeafRecord::default(),
        }
    }
}

impl<R: Robot + ?Sized> TickLeaf<R> for ReturnTo {
    fn tick(&mut self, robot: &mut R, start: bool) -> Status {
        if start {
            robot.navigate(&NavGoal {
                goal: self.goal,
                path: None,
            });
            self.record.start(robot.now());
        }
        let now = robot.now();
        let outcome = match robot.navigation() {
            NavState::Driving => return Status::Running,
            NavState::Arrived { .. } => {
                self.record.finish(now, LeafOutcome::Returned);
                return Status::Success;
            }
            NavState::Failed { reason, .. } => LeafOutcome::NavigationFailed(reason),
            NavState::Idle => LeafOutcome::NavigationFailed(NavFailure::Aborted),
        };
        self.record.finish(now, outcome);
        Status::Failure
    }

    fn halt(&mut self, robot: &mut R) {
        robot.stop();
        self.record.finish(robot.now(), LeafOutcome::Halted);
    }
}

/// What kind of leaf.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum LeafKind {
    /// [`WaitForPerson`].
    Wait,
    /// [`SearchPath`].
    Search,
    /// [`ReturnTo`].
    Return,
}

impl LeafKind {
    /// `wait`, `search` or `return`.
    pub fn id(self) -> &'static str {
        match self {
            LeafKind::Wait => "wait",
            LeafKind::Search => "search",
            LeafKind::Return => "return",
        }
    }
}

/// Any of the three leaves (the leaf type of an executable person-search tree).
#[derive(Debug, Clone, PartialEq)]
pub enum SearchLeaf {
    /// A wait.
    Wait(WaitForPerson),
    /// A search.
    Search(SearchPath),
    /// The return.
    Return(ReturnTo),
}

impl SearchLeaf {
    /// The instance name.
    pub fn name(&self) -> &str {
        match self {
            SearchLeaf::Wait(l) => &l.name,
            SearchLeaf::Search(l) => &l.name,
            SearchLeaf::Return(l) => &l.name,
        }
    }

    /// The kind.
    pub fn kind(&self) -> LeafKind {
        match self {
            SearchLeaf::Wait(_) => LeafKind::Wait,
            SearchLeaf::Search(_) => LeafKind::Search,
            SearchLeaf::Return(_) => LeafKind::Return,
        }
    }

    /// The last execution.
    pub fn record(&self) -> &LeafRecord {
        match self {
            SearchLeaf::Wait(l) => &l.record,
            SearchLeaf::Search(l) => &l.record,
            SearchLeaf::Return(l) => &l.record,
        }
    }
}

impl<R: Robot + ?Sized> TickLeaf<R> for SearchLeaf {
    fn tick(&mut self, robot: &mut R, start: bool) -> Status {
        match self {
            SearchLeaf::Wait(l) => l.tick(robot, start),
            SearchLeaf::Search(l) => l.tick(robot, start),
            SearchLeaf::Return(l) => l.tick(robot, start),
        }
    }

    fn halt(&mut self, robot: &mut R) {
        match self {
            SearchLeaf::Wait(l) => l.halt(robot),
            SearchLeaf::Search(l) => l.halt(robot),
            SearchLeaf::Return(l) => l.halt(robot),
        }
    }
}

/// The leaf name of a step (`W_P2`, `S_P0_P2`): the exported XML's own function, so the
/// simulated leaves and the exported tree's are named alike by construction.
pub use person_search_io::bt_xml::step_name;

/// The executable tree of a plan, of the same shape as the exported BehaviorTree.CPP XML:
/// `Sequence(Fallback(steps…), ReturnTo(P0))`. Waits get the plan's timeout T′ and face along
/// the end of the search that led to them (yaw 0 at the help location); searches get the
/// planned A* paths.
pub fn executable_tree(plan: &Plan) -> Tree<SearchLeaf> {
    let places = &plan.actions.places;
    let mut children = Vec::with_capacity(plan.tree.steps.len());
    let mut heading = 0.0;
    for &step in &plan.tree.steps {
        let name = step_name(plan, step);
        match step {
            Step::Wait { place } => {
                let pose = RobotPose {
                    position: places[place].point,
                    yaw: heading,
                };
                let timeout = plan.actions.waits[place].timeout;
                children.push(Tree::Leaf(SearchLeaf::Wait(WaitForPerson::new(
                    name, pose, timeout,
                ))));
            }
            Step::Search { from, to } => {
                let path = plan.actions.path(from, to);
                if let [.., a, b] = path.as_slice() {
                    heading = (b.y - a.y).atan2(b.x - a.x);
                }
                children.push(Tree::Leaf(SearchLeaf::Search(SearchPath::new(name, path))));
            }
        }
    }
    Tree::Sequence(vec![
        Tree::Fallback(children),
        Tree::Leaf(SearchLeaf::Return(ReturnTo::new(RETURN_NAME, plan.help))),
    ])
}
