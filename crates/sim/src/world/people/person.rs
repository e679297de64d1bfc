//! The persons of the truth process and their trajectories.

use person_search_core::grid::Point;

use super::path::Leg;
#[cfg(test)]
use super::path::LegPath;
#[cfg(test)]
use std::sync::Arc;

/// Time a person takes to settle on their seat (and to get up), seconds.
pub(super) const SETTLE_S: f64 = 1.0;

/// Where and when a person stayed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StayInfo {
    /// Index of the area in [`Truth::areas`](super::Truth::areas).
    pub area: usize,
    /// Index of the seat in the area.
    pub seat: usize,
    /// Where the person sat.
    pub at: Point,
    /// When they arrived at the seat.
    pub arrive: f64,
    /// When they left it.
    pub leave: f64,
}

/// A person of the truth process: appears at one time, follows a trajectory, disappears.
#[derive(Debug, Clone)]
pub struct Person {
    pub(super) id: u64,
    pub(super) flow: usize,
    pub(super) origin: usize,
    pub(super) destination: usize,
    pub(super) appear: f64,
    pub(super) vanish: f64,
    pub(super) walk_in: Leg,
    pub(super) stay: Option<StayInfo>,
    pub(super) walk_out: Option<Leg>,
}

impl Person {
    /// Index of the person in its sample (0, 1, ... in order of appearance).
    pub fn id(&self) -> u64 {
        self.id
    }

    /// Index of the person's flow in [`Truth::flows`](super::Truth::flows).
    pub fn flow(&self) -> usize {
        self.flow
    }

    /// Index of the endpoint where the person appears, in [`Truth::endpoints`](super::Truth::endpoints).
    pub fn origin(&self) -> usize {
        self.origin
    }

    /// Index of the endpoint where the person disappears.
    pub fn destination(&self) -> usize {
        self.destination
    }

    /// When the person appears, seconds.
    pub fn appear(&self) -> f64 {
        self.appear
    }

    /// When the person disappears, seconds.
    pub fn vanish(&self) -> f64 {
        self.vanish
    }

    /// Where and when the person stayed, if they did.
    pub fn stay(&self) -> Option<&StayInfo> {
        self.stay.as_ref()
    }

    /// Whether the person is present at time `t` (appear ≤ t ≤ vanish).
    pub fn is_present(&self, t: f64) -> bool {
        t >= self.appear && t <= self.vanish
    }

    /// Whether the person sits (is in their stay, not walking) at time `t`.
    pub fn is_seated(&self, t: f64) -> bool {
        self.stay.is_some_and(|s| t >= s.arrive && t <= s.leave)
    }

    /// Position at time `t` in the map frame, or `None` when the person is not present.
    ///
    /// # Complexity
    /// O(1).
    pub fn position(&self, t: f64) -> Option<Point> {
        if !self.is_present(t) {
            return None;
        }
        let Some(stay) = &self.stay else {
            return Some(self.walk_in.position(t));
        };
        if t < stay.arrive {
            return Some(self.walk_in.position(t));
        }
        if t > stay.leave {
            return Some(self.walk_out.as_ref().map_or(stay.at, |l| l.position(t)));
        }
        let settle = SETTLE_S.min(0.5 * (stay.leave - stay.arrive));
        if settle > 0.0 && t < stay.arrive + settle {
            let from = self.walk_in.end_point();
            return Some(from.lerp(stay.at, (t - stay.arrive) / settle));
        }
        if settle > 0.0 && t > stay.leave - settle {
            let to = self.walk_out.as_ref().map_or(stay.at, Leg::start_point);
            return Some(stay.at.lerp(to, (t - (stay.leave - settle)) / settle));
        }
        Some(stay.at)
    }

    /// The times at which the person starts and stops walking or sitting, in order: appear,
    /// (arrive, leave,) vanish.
    pub fn phases(&self) -> Vec<f64> {
        let mut v = vec![self.appear];
        if let Some(s) = &self.stay {
            v.push(s.arrive);
            v.push(s.leave);
        }
        v.push(self.vanish);
        v
    }
}

#[cfg(test)]
impl Person {
    /// A person standing still at `at` from `appear` to `vanish` (for tests of the robot).
    pub(crate) fn stationary(id: u64, at: Point, appear: f64, vanish: f64) -> Self {
        let path = Arc::new(LegPath {
            points: vec![at],
            normals: vec![Point::default()],
            room: vec![0.0],
            length: 0.0,
        });
        Self {
            id,
            flow: 0,
            origin: 0,
            destination: 0,
            appear,
            vanish,
            walk_in: Leg {
                path,
                reversed: false,
                t0: appear,
                speed: 1.0,
                offset: 0.0,
            },
            stay: None,
            walk_out: None,
        }
    }
}
