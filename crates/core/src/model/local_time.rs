//! Local time of day for learning (`learn --tz ZONE`): Unix times turned into local wall-clock
//! seconds with an IANA time zone (daylight saving included), so that the time-of-day bins are
//! the zone's hours.
//!
//! Each log time `t` (Unix seconds) becomes `t + offset(t)`, the zone's UTC offset at that
//! instant (from the time-zone database bundled with `jiff`, so results do not depend on the
//! machine). Between transitions durations are unchanged. At the start of daylight saving local
//! time jumps forward an hour: consecutive poses simply lie an hour apart in local time (the
//! learner treats that as a pose gap, so at most one pose interval of observation is lost). At
//! the end, local time repeats an hour: the robot's poses and the track points of the repeated
//! hour are dropped (the second pass), so that times stay increasing; [`LocalLogs`] counts them.

use jiff::Timestamp;
use jiff::tz::TimeZone;
use thiserror::Error;

use super::{Pose, TrackPoint};

/// Why a time zone could not be used.
#[derive(Debug, Error)]
pub enum LocalTimeError {
    /// The name is not in the time-zone database.
    #[error("{name:?} is not an IANA time zone name (for example Europe/Berlin or UTC): {reason}")]
    UnknownZone {
        /// The name given.
        name: String,
        /// The database's message.
        reason: String,
    },
    /// A log time the zone cannot convert.
    #[error("t = {t} is outside the range of the time-zone database (Unix seconds expected)")]
    OutOfRange {
        /// The time.
        t: f64,
    },
}

/// A time zone for time-of-day bins.
#[derive(Debug, Clone)]
pub struct LocalClock {
    name: String,
    zone: TimeZone,
}

/// Logs in local wall-clock seconds.
#[derive(Debug, Clone)]
pub struct LocalLogs {
    /// The poses, local times strictly increasing.
    pub poses: Vec<Pose>,
    /// The track points, local times non-decreasing.
    pub tracks: Vec<TrackPoint>,
    /// Poses dropped in a repeated hour (end of daylight saving).
    pub dropped_poses: usize,
    /// Track points dropped in a repeated hour.
    pub dropped_points: usize,
}

impl LocalClock {
    /// The zone of an IANA name (`Europe/Berlin`, `UTC`, …).
    ///
    /// # Errors
    /// [`LocalTimeError::UnknownZone`].
    pub fn new(name: &str) -> Result<Self, LocalTimeError> {
        let zone = TimeZone::get(name).map_err(|e| LocalTimeError::UnknownZone {
            name: name.to_string(),
            reason: e.to_string(),
        })?;
        Ok(Self {
            name: name.to_string(),
            zone,
        })
    }

    /// The zone's name as given.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The UTC offset in seconds at Unix time `t`.
    ///
    /// # Errors
    /// [`LocalTimeError::OutOfRange`] for a time the database cannot convert.
    pub fn offset(&self, t: f64) -> Result<f64, LocalTimeError> {
        let second = t.floor();
        if !second.is_finite() || second.abs() > 1e15 {
            return Err(LocalTimeError::OutOfRange { t });
        }
        let ts =
            Timestamp::from_second(second as i64).map_err(|_| LocalTimeError::OutOfRange { t })?;
        Ok(f64::from(self.zone.to_offset(ts).seconds()))
    }

    /// Local wall-clock seconds of Unix time `t`.
    ///
    /// # Errors
    /// As [`LocalClock::offset`].
    pub fn local(&self, t: f64) -> Result<f64, LocalTimeError> {
        Ok(t + self.offset(t)?)
    }

    /// The logs in local time (see the module documentation). `poses` must be in strictly
    /// increasing and `tracks` in non-decreasing Unix time, as the CSV readers give them.
    ///
    /// # Errors
    /// As [`LocalClock::offset`].
    pub fn localise(
        &self,
        poses: &[Pose],
        tracks: &[TrackPoint],
    ) -> Result<LocalLogs, LocalTimeError> {
        let mut out_poses = Vec::with_capacity(poses.len());
        let mut dropped_poses = 0;
        let mut last = f64::NEG_INFINITY;
        for p in poses {
            let t = self.local(p.t)?;
            if t <= last {
                dropped_poses += 1;
                continue;
            }
            last = t;
            out_poses.push(Pose { t, ..*p });
        }
        let mut out_tracks = Vec::with_capacity(tracks.len());
        let mut dropped_points = 0;
        let mut last = f64::NEG_INFINITY;
        let mut last_unix = f64::NEG_INFINITY;
        for p in tracks {
            let t = self.local(p.t)?;
            // Several people share a stamp: equal Unix times stay; a local time going back
            // (the repeated hour) is dropped.
            if t < last || (t == last && p.t != last_unix) {
                dropped_points += 1;
                continue;
            }
            last = t;
            last_unix = p.t;
            out_tracks.push(TrackPoint { t, ..*p });
        }
        Ok(LocalLogs {
            poses: out_poses,
            tracks: out_tracks,
            dropped_poses,
            dropped_points,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn berlin_winter_summer_and_the_transitions() {
        let berlin = LocalClock::new("Europe/Berlin").unwrap();
        // 2026-01-15 12:00 UTC: 13:00 in Berlin (CET, +1 h); 2026-07-15 12:00 UTC: 14:00 (CEST).
        assert_eq!(berlin.offset(1_768_478_400.0).unwrap(), 3600.0);
        assert_eq!(berlin.offset(1_784_116_800.0).unwrap(), 7200.0);
        assert_eq!(LocalClock::new("UTC").unwrap().offset(1e9).unwrap(), 0.0);
        assert!(LocalClock::new("Mars/Olympus").is_err());
        // 2026-10-25 01:00 UTC: CEST ends, local 03:00 → 02:00. Poses every 30 min from
        // 00:00 UTC (02:00 local) to 02:00 UTC (03:00 local): 00:30 UTC (02:30 CEST) is
        // followed by 01:00 UTC (02:00 CET) and 01:30 UTC (02:30 CET): those two are dropped.
        let start = 1_792_886_400.0; // 2026-10-25 00:00 UTC
        let poses: Vec<Pose> = (0..5)
            .map(|k| Pose {
                t: start + 1800.0 * f64::from(k),
                x: 0.0,
                y: 0.0,
                yaw: None,
            })
            .collect();
        let l = berlin.localise(&poses, &[]).unwrap();
        assert_eq!(l.dropped_poses, 2);
        let times: Vec<f64> = l.poses.iter().map(|p| p.t - start).collect();
        assert_eq!(times, vec![7200.0, 9000.0, 10_800.0]);
    }
}
