//! What learning takes: the log records (robot poses, track points), the parameters of learning
//! and its errors. Shared by [`super::learn`] and [`super::tracks`] (track segmentation), which
//! both import it, so neither imports the other's inputs.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::{ModelError, check_number};

/// A robot pose from the log, map frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Time, seconds.
    pub t: f64,
    /// x, metres.
    pub x: f64,
    /// y, metres.
    pub y: f64,
    /// Heading, radians, when the log has it (not used: the detector sees all around, §III-B).
    pub yaw: Option<f64>,
}

/// One point of a people track, map frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrackPoint {
    /// Time, seconds.
    pub t: f64,
    /// Track id (the tracker's id; a track is every point with this id).
    pub track: u64,
    /// x, metres.
    pub x: f64,
    /// y, metres.
    pub y: f64,
}

/// Parameters of learning (plain data; `Default` gives the paper's values, docs/design.md §2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LearnParams {
    /// Observation step Δσ in seconds (default: 1).
    pub step: f64,
    /// Training range in metres: cells whose centre is this close to the robot are observed,
    /// and tracks must be this close to count (default: 5).
    pub training_range: f64,
    /// Longest interval between two poses, in seconds, over which the pose is interpolated;
    /// across a longer gap nothing is observed (default: 2).
    pub max_pose_gap: f64,
    /// A track counts only if observed (within range) for at least this many seconds
    /// (default: 3).
    pub min_track_duration: f64,
    /// A track segment ends when the person is more than this many metres from the segment's
    /// first point (default: 1).
    pub segment_distance: f64,
    /// A track segment ends when it has lasted this many seconds (default: 20).
    pub segment_duration: f64,
    /// Seconds added to every log time before time bins are assigned: 0 when the logs hold
    /// seconds since midnight or Unix time (UTC time of day), or the time of day of the log's
    /// zero when they hold time since a start (default: 0).
    pub time_offset: f64,
}

impl Default for LearnParams {
    fn default() -> Self {
        Self {
            step: 1.0,
            training_range: 5.0,
            max_pose_gap: 2.0,
            min_track_duration: 3.0,
            segment_distance: 1.0,
            segment_duration: 20.0,
            time_offset: 0.0,
        }
    }
}

/// The shortest accepted learning step [`LearnParams::step`], seconds.
pub const MIN_STEP: f64 = 0.01;

/// The largest [`LearnParams::time_offset`], seconds (about 317 years: beyond it adding the
/// offset to a log time loses the log's sub-second precision).
pub const MAX_TIME_OFFSET: f64 = 1e10;

impl LearnParams {
    /// Checks every field.
    ///
    /// # Errors
    /// [`LearnError::Param`] naming the first invalid field.
    pub fn validate(&self) -> Result<(), LearnError> {
        let check = |name, v, positive| check_number(name, v, positive).map_err(LearnError::Param);
        check("step", self.step, true)?;
        if self.step < MIN_STEP {
            // Each step visits every cell in view: a microsecond step makes a day of logs
            // 10¹¹ steps.
            return Err(LearnError::Param(ModelError::BadParam {
                name: "step",
                value: self.step,
                expected: "at least 0.01 seconds",
            }));
        }
        check("training_range", self.training_range, true)?;
        check("max_pose_gap", self.max_pose_gap, false)?;
        check("min_track_duration", self.min_track_duration, false)?;
        check("segment_distance", self.segment_distance, true)?;
        check("segment_duration", self.segment_duration, true)?;
        if !(0.0..=MAX_TIME_OFFSET).contains(&self.time_offset) {
            return Err(LearnError::Param(ModelError::BadParam {
                name: "time_offset",
                value: self.time_offset,
                expected: "seconds in [0, 1e10]",
            }));
        }
        Ok(())
    }
}

/// Errors of learning.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum LearnError {
    /// A parameter is invalid.
    #[error("{0}")]
    Param(ModelError),
    /// No poses were given for robot learning.
    #[error("no robot poses: robot learning needs at least one pose")]
    NoPoses,
    /// Nothing defines the span of static learning.
    #[error("no track points and no span: static learning needs one of them")]
    NoSpan,
    /// A static span that is not a finite, ordered interval.
    #[error("static span [{start}, {end}] is invalid (expected finite start <= end)")]
    BadSpan {
        /// Start, seconds.
        start: f64,
        /// End, seconds.
        end: f64,
    },
    /// A pose with a non-finite value.
    #[error("pose {index} (0-based) has a non-finite time or position")]
    BadPose {
        /// Index in the pose list.
        index: usize,
    },
    /// Poses not in strictly increasing time order.
    #[error(
        "pose {index} (0-based) at t = {t} s is not after the previous pose (t = {previous} s)"
    )]
    UnsortedPoses {
        /// Index in the pose list.
        index: usize,
        /// Its time.
        t: f64,
        /// The previous pose's time.
        previous: f64,
    },
    /// A track point with a non-finite value.
    #[error("track point {index} (0-based) has a non-finite time or position")]
    BadTrackPoint {
        /// Index in the track point list.
        index: usize,
    },
    /// A track whose points go back in time.
    #[error("track {track}: point {index} (0-based) is earlier than the track's previous point")]
    UnsortedTrack {
        /// Track id.
        track: u64,
        /// Index in the track point list.
        index: usize,
    },
    /// The mask has the wrong length.
    #[error("the observed-cell mask has {got} entries, expected {expected} (one per model cell)")]
    MaskLength {
        /// Its length.
        got: usize,
        /// Model cells.
        expected: usize,
    },
    /// Too many steps (a span of more than 2^40 steps is certainly a unit mistake).
    #[error("the logs span {steps} observation steps (more than 2^40): wrong time unit or step?")]
    TooManySteps {
        /// Number of steps.
        steps: f64,
    },
}
