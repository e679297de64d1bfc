//! The robot interface the search leaves act through.
//!
//! It is deliberately small, so that a real robot can implement it over its navigation stack
//! and people tracker; the simulator ([`super::sim::Simulator`]) is one implementation, the
//! scripted robots of the tests another.
//!
//! | method | simulator | a ROS 2 robot (Nav2 + a people tracker) |
//! |---|---|---|
//! | [`Robot::now`] | simulated clock | `node.now()` in seconds |
//! | [`Robot::pose`] | simulated pose | `map → base_link` from tf2 |
//! | [`Robot::navigate`] | follows the path, or its own A* route | `FollowPath` (Nav2 controller) with the given path, or `NavigateToPose` to the goal |
//! | [`Robot::navigation`] | progress, arrival, failure | the action's feedback and result |
//! | [`Robot::stop`] | stands still | cancel the Nav2 goal |
//! | [`Robot::wait_at`] | stands still | cancel, face the place's yaw |
//! | [`Robot::person_found`] | a person within r for ≥ 3 s | a confirmed track of the tracker (e.g. SPENCER) within r for ≥ 3 s |
//!
//! All methods are non-blocking: the leaves call them from the executor's tick, and the robot
//! does its work between ticks.

use person_search_core::grid::Point;

/// A robot pose in the map frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RobotPose {
    /// Position, metres.
    pub position: Point,
    /// Heading, radians, counter-clockwise from +x.
    pub yaw: f64,
}

/// A navigation request.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavGoal<'a> {
    /// Where to go (map frame).
    pub goal: Point,
    /// The route to follow, start first, ending at `goal` (a search leaf's planned A* path).
    /// A robot follows it when it starts where the robot is (within its own tolerance) and
    /// plans its own route to `goal` otherwise, e.g. after a navigation failure left it
    /// elsewhere. `None`: the robot plans its own route.
    pub path: Option<&'a [Point]>,
}

/// Why a navigation failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum NavFailure {
    /// The robot could not go on (blocked, localisation lost, a recovery that gave up: the
    /// paper's failures at the hazard 1/l_fail per metre).
    Aborted,
    /// No route to the goal exists.
    NoRoute,
}

impl NavFailure {
    /// A short name for reports (`navigation`, `no-route`).
    pub fn id(self) -> &'static str {
        match self {
            NavFailure::Aborted => "navigation",
            NavFailure::NoRoute => "no-route",
        }
    }
}

/// The state of the robot's navigation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NavState {
    /// No navigation requested since the last [`Robot::stop`] / [`Robot::wait_at`].
    Idle,
    /// Driving towards the goal.
    Driving,
    /// Arrived at the goal at time `at` (seconds).
    Arrived {
        /// Arrival time.
        at: f64,
    },
    /// Gave up at time `at`.
    Failed {
        /// When.
        at: f64,
        /// Why.
        reason: NavFailure,
    },
}

/// A person the robot has found: tracked within the detection radius for the confirmation time
/// (3 s, paper §V-B).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Found {
    /// The tracker's id of the person.
    pub person: u64,
    /// When the person counted as found (the confirmation time was reached), seconds.
    pub time: f64,
    /// Where the person was then (map frame).
    pub position: Point,
}

/// What the search leaves need from a robot.
pub trait Robot {
    /// The robot's clock, seconds.
    fn now(&self) -> f64;

    /// The robot's current pose.
    fn pose(&self) -> RobotPose;

    /// Starts driving to `goal` (replacing any previous navigation); see [`NavGoal::path`].
    fn navigate(&mut self, goal: &NavGoal<'_>);

    /// The state of the last navigation.
    fn navigation(&self) -> NavState;

    /// Cancels any navigation; the robot stands still ([`NavState::Idle`]).
    fn stop(&mut self);

    /// Cancels any navigation and stands by at `place` to wait for a person: normally the
    /// robot is already there (the search before the wait drove it there); a robot that is
    /// elsewhere (a navigation failure stopped it on the way) waits where it is.
    fn wait_at(&mut self, place: RobotPose);

    /// The person currently found, if any: tracked continuously within the detection radius
    /// for at least the confirmation time (and still tracked). When several are, the one
    /// found first.
    fn person_found(&self) -> Option<Found>;
}
