//! A scripted robot for conformance tests of the leaves: every leaf instance gets a script
//! "RUNNING for n ticks, then SUCCESS or FAILURE", and the robot produces exactly the events
//! that make the real leaves ([`super::leaves`]) return that script (a person found, an
//! arrival, a timeout, a navigation failure). With [`Traced`] leaves the executor records the
//! same trace as [`person_search_core::runtime::ScriptedLeaf`]s with the same scripts, which is what the
//! BehaviorTree.CPP conformance test runs in BehaviorTree.CPP itself.
//!
//! The robot's clock advances one second per tick ([`ScriptedRobot::advance`]). For a leaf with
//! the script (n, outcome):
//! - a wait needs the timeout n s for FAILURE (see [`ScriptedRobot::wait_timeout`]); for
//!   SUCCESS a person is reported n s after it started;
//! - a search: SUCCESS: a person n s after the start while driving; FAILURE: the navigation
//!   arrives (n even) or fails (n odd) n s after the start;
//! - the return: it arrives (SUCCESS) or fails (FAILURE) n s after the start.

use std::collections::BTreeMap;

use rand::{Rng, RngExt};

use super::leaves::{LeafKind, SearchLeaf};
use super::robot::{Found, NavFailure, NavGoal, NavState, Robot, RobotPose};
use person_search_core::runtime::{Status, TickLeaf, Trace};

/// A leaf's script: RUNNING `running` times, then `outcome`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Script {
    /// Number of RUNNING ticks.
    pub running: u32,
    /// The final status (SUCCESS or FAILURE).
    pub outcome: Status,
}

impl Script {
    /// A random script, as the conformance tests draw them: 0 to 3 RUNNING ticks, then SUCCESS
    /// with probability `p_success`, FAILURE otherwise.
    pub fn random<R: Rng + ?Sized>(rng: &mut R, p_success: f64) -> Self {
        let running = rng.random_range(0..4);
        let outcome = if rng.random::<f64>() < p_success {
            Status::Success
        } else {
            Status::Failure
        };
        Self { running, outcome }
    }

    /// The script as the list of statuses a [`person_search_core::runtime::ScriptedLeaf`] replays.
    pub fn statuses(&self) -> Vec<Status> {
        let mut v = vec![Status::Running; self.running as usize];
        v.push(self.outcome);
        v
    }
}

/// The robot of a scripted world (see the module documentation).
#[derive(Debug, Clone, Default)]
pub struct ScriptedRobot {
    /// The clock, seconds (one per tick).
    pub now: f64,
    /// The trace of leaf ticks and halts, as [`person_search_core::runtime::ScriptedLeaf`] writes it.
    pub trace: Trace,
    scripts: BTreeMap<String, (LeafKind, Script)>,
    current: Option<String>,
    started: BTreeMap<String, f64>,
    navigating: Option<String>,
}

impl ScriptedRobot {
    /// A robot with one script per leaf name (leaves without one fail at once).
    pub fn new(scripts: impl IntoIterator<Item = (String, LeafKind, Script)>) -> Self {
        Self {
            scripts: scripts.into_iter().map(|(n, k, s)| (n, (k, s))).collect(),
            ..Self::default()
        }
    }

    /// The timeout a wait needs to follow `script`.
    pub fn wait_timeout(script: Script) -> f64 {
        match script.outcome {
            Status::Failure => f64::from(script.running),
            _ => f64::from(script.running) + 1000.0,
        }
    }

    /// Advances the clock by one tick.
    pub fn advance(&mut self) {
        self.now += 1.0;
    }

    fn script(&self, name: &str) -> (LeafKind, Script) {
        self.scripts.get(name).copied().unwrap_or((
            LeafKind::Return,
            Script {
                running: 0,
                outcome: Status::Failure,
            },
        ))
    }

    fn elapsed(&self, name: &str) -> f64 {
        self.now - self.started.get(name).copied().unwrap_or(self.now)
    }

    fn start_current(&mut self) {
        if let Some(c) = &self.current {
            self.started.insert(c.clone(), self.now);
        }
    }
}

impl Robot for ScriptedRobot {
    fn now(&self) -> f64 {
        self.now
    }

    fn pose(&self) -> RobotPose {
        RobotPose::default()
    }

    fn navigate(&mut self, _goal: &NavGoal<'_>) {
        self.start_current();
        self.navigating.clone_from(&self.current);
    }

    fn navigation(&self) -> NavState {
        let Some(name) = &self.navigating else {
            return NavState::Idle;
        };
        let (kind, s) = self.script(name);
        if self.elapsed(name) < f64::from(s.running) {
            return NavState::Driving;
        }
        match (kind, s.outcome) {
            (LeafKind::Search, Status::Failure) if s.running % 2 == 0 => {
                NavState::Arrived { at: self.now }
            }
            (LeafKind::Search | LeafKind::Return | LeafKind::Wait, Status::Failure) => {
                NavState::Failed {
                    at: self.now,
                    reason: NavFailure::Aborted,
                }
            }
            (LeafKind::Return | LeafKind::Wait, _) => NavState::Arrived { at: self.now },
            (LeafKind::Search, _) => NavState::Driving,
        }
    }

    fn stop(&mut self) {
        self.navigating = None;
    }

    fn wait_at(&mut self, _place: RobotPose) {
        self.start_current();
        self.navigating = None;
    }

    fn person_found(&self) -> Option<Found> {
        let name = self.current.as_ref()?;
        let (kind, s) = self.script(name);
        let finds =
            matches!(kind, LeafKind::Wait | LeafKind::Search) && s.outcome == Status::Success;
        (finds && self.elapsed(name) >= f64::from(s.running)).then(|| Found {
            person: 1,
            time: self.now,
            position: self.pose().position,
        })
    }
}

/// A leaf that writes the executor's trace into a [`ScriptedRobot`] and tells it which leaf is
/// being ticked.
#[derive(Debug, Clone, PartialEq)]
pub struct Traced(pub SearchLeaf);

impl TickLeaf<ScriptedRobot> for Traced {
    fn tick(&mut self, robot: &mut ScriptedRobot, start: bool) -> Status {
        let name = self.0.name().to_string();
        robot.trace.push(if start {
            format!("+{name}")
        } else {
            name.clone()
        });
        robot.current = Some(name);
        let s = self.0.tick(robot, start);
        robot.current = None;
        s
    }

    fn halt(&mut self, robot: &mut ScriptedRobot) {
        robot.trace.push(format!("!{}", self.0.name()));
        self.0.halt(robot);
    }
}

/// The tree with every leaf [`Traced`] and every wait's timeout set so that it follows its
/// script (`script_of(name)`).
pub fn traced(
    tree: &person_search_sbt::Tree<SearchLeaf>,
    script_of: impl Fn(&str) -> Script,
) -> person_search_sbt::Tree<Traced> {
    tree.map(&mut |leaf: &SearchLeaf| {
        let mut leaf = leaf.clone();
        if let SearchLeaf::Wait(w) = &mut leaf {
            w.timeout = ScriptedRobot::wait_timeout(script_of(&w.name));
        }
        Traced(leaf)
    })
}
