//! `learn --tz ZONE`: Unix times binned by local time of day, daylight saving included.

use std::path::Path;

use person_search_core::grid::{GridGeometry, Occupancy, OccupancyGrid};
use person_search_core::model::{Pose, TrackPoint};
use person_search_io::logs::{write_poses, write_tracks};
use person_search_io::map::write_map;

use crate::util::{assert_clean_failure, run, s};

/// 2026-01-15 12:00 UTC (13:00 in Berlin, CET) and 2026-07-15 12:00 UTC (14:00, CEST).
const WINTER: f64 = 1_768_478_400.0;
const SUMMER: f64 = 1_784_116_800.0;

/// A free room; the robot stands at (5.5, 5.5) for 10 min from `start` (10 Hz) and sees one
/// person sit at (6.5, 5.5) for 5 s.
fn logs(dir: &Path, start: f64) -> (String, String, String) {
    let g = GridGeometry::new(100, 100, 0.1, [0.0; 3]).unwrap();
    let map = OccupancyGrid::from_cells(g, vec![Occupancy::Free; g.len()]).unwrap();
    let yaml = write_map(dir, "room", &map).unwrap();
    let poses: Vec<Pose> = (0..=6000)
        .map(|k| Pose {
            t: start + f64::from(k) * 0.1,
            x: 5.5,
            y: 5.5,
            yaw: Some(0.0),
        })
        .collect();
    let tracks: Vec<TrackPoint> = (0..=10)
        .map(|k| TrackPoint {
            t: start + 100.0 + f64::from(k) * 0.5,
            track: 1,
            x: 6.5,
            y: 5.5,
        })
        .collect();
    let (p, t) = (dir.join("poses.csv"), dir.join("tracks.csv"));
    write_poses(&p, &poses).unwrap();
    write_tracks(&t, &tracks).unwrap();
    (s(&yaml).to_string(), s(&p).to_string(), s(&t).to_string())
}

/// The hour bins with observed cells.
fn observed_bins(dir: &Path, start: f64, tz: Option<&str>) -> Vec<usize> {
    let (map, poses, tracks) = logs(dir, start);
    let model = dir.join("model.json");
    let mut args = vec![
        "learn",
        "--map",
        &map,
        "--poses",
        &poses,
        "--tracks",
        &tracks,
        "--out",
        s(&model),
        "--json",
    ];
    if let Some(z) = tz {
        args.extend(["--tz", z]);
    }
    let r = run(&args);
    assert_eq!(r.code, Some(0), "{r:?}");
    let v: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    v["observed_cells_per_bin"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
        .filter(|(_, n)| n.as_u64().unwrap_or(0) > 0)
        .map(|(b, _)| b)
        .collect()
}

#[test]
fn berlin_bins_differ_in_winter_and_summer() {
    let dir = tempfile::tempdir().unwrap();
    // UTC (the default): 12:00 both times.
    assert_eq!(observed_bins(dir.path(), WINTER, None), vec![12]);
    assert_eq!(observed_bins(dir.path(), SUMMER, None), vec![12]);
    // Berlin: 13:00 in winter, 14:00 in summer.
    assert_eq!(
        observed_bins(dir.path(), WINTER, Some("Europe/Berlin")),
        vec![13]
    );
    assert_eq!(
        observed_bins(dir.path(), SUMMER, Some("Europe/Berlin")),
        vec![14]
    );
    assert_eq!(observed_bins(dir.path(), SUMMER, Some("UTC")), vec![12]);
}

#[test]
fn tz_is_printed_and_checked() {
    let dir = tempfile::tempdir().unwrap();
    let (map, poses, tracks) = logs(dir.path(), WINTER);
    let model = dir.path().join("m.json");
    let base = [
        "learn",
        "--map",
        &map,
        "--poses",
        &poses,
        "--tracks",
        &tracks,
        "--out",
        s(&model),
    ];
    let r = run(&base);
    assert_eq!(r.code, Some(0), "{r:?}");
    assert!(
        r.stdout.contains("bins by time of day in UTC"),
        "{}",
        r.stdout
    );
    let mut args = base.to_vec();
    args.extend(["--tz", "Europe/Berlin"]);
    let r = run(&args);
    assert!(
        r.stdout.contains("local time of day in Europe/Berlin"),
        "{}",
        r.stdout
    );
    let mut args = base.to_vec();
    args.extend(["--tz", "Mars/Olympus"]);
    assert_clean_failure(&run(&args), &["--tz", "Mars/Olympus"]);
    let mut args = base.to_vec();
    args.extend(["--tz", "UTC", "--start-time", "08:00"]);
    assert_clean_failure(&run(&args), &["--tz and --start-time"]);
}
