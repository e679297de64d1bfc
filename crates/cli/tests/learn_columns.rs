//! Logs with other column names or extra columns: `learn --track-columns/--pose-columns`,
//! `map from-tracks --track-columns`, and the warning for skipped columns.

use std::path::Path;

use person_search_core::grid::{GridGeometry, Occupancy, OccupancyGrid};
use person_search_core::model::{Pose, TrackPoint};
use person_search_io::logs::{write_poses, write_tracks};
use person_search_io::map::write_map;

use crate::util::{assert_clean_failure, run, s};

/// A free 10 m room, a robot turning on the spot at (5.5, 5.5) for 10 min at 10 Hz, and two
/// people passing; written under the standard column names.
fn logs(dir: &Path) -> (String, String, String) {
    let g = GridGeometry::new(100, 100, 0.1, [0.0; 3]).unwrap();
    let map = OccupancyGrid::from_cells(g, vec![Occupancy::Free; g.len()]).unwrap();
    let yaml = write_map(dir, "room", &map).unwrap();
    let poses: Vec<Pose> = (0..=6000)
        .map(|k| Pose {
            t: f64::from(k) * 0.1,
            x: 5.5,
            y: 5.5,
            yaw: Some(f64::from(k) * 0.01),
        })
        .collect();
    let mut tracks: Vec<TrackPoint> = Vec::new();
    for k in 0..=40 {
        let t = 100.0 + f64::from(k) * 0.5;
        tracks.push(TrackPoint {
            t,
            track: 1,
            x: 6.5,
            y: 5.5,
        });
        tracks.push(TrackPoint {
            t,
            track: 2,
            x: 2.0 + f64::from(k) * 0.15,
            y: 4.0,
        });
    }
    let (p, t) = (dir.join("poses.csv"), dir.join("tracks.csv"));
    write_poses(&p, &poses).unwrap();
    write_tracks(&t, &tracks).unwrap();
    (s(&yaml).to_string(), s(&p).to_string(), s(&t).to_string())
}

/// `file` with its header replaced by `header` and `,EXTRA` appended to every row.
fn renamed(file: &str, header: &str, out: &Path) -> String {
    let text = std::fs::read_to_string(file).unwrap();
    let mut lines = text.lines();
    lines.next();
    let mut o = format!("{header},quality\n");
    for l in lines {
        o.push_str(l);
        o.push_str(",0.9\n");
    }
    std::fs::write(out, o).unwrap();
    s(out).to_string()
}

#[test]
fn renamed_and_extra_columns_learn_the_same_model() {
    let dir = tempfile::tempdir().unwrap();
    let (map, poses, tracks) = logs(dir.path());
    let learn = |poses: &str, tracks: &str, out: &str, extra: &[&str]| {
        let mut args = vec![
            "learn", "--map", &map, "--poses", poses, "--tracks", tracks, "--out", out,
        ];
        args.extend_from_slice(extra);
        let r = run(&args);
        assert_eq!(r.code, Some(0), "{r:?}");
        r
    };
    let plain = dir.path().join("plain.json");
    let r = learn(&poses, &tracks, s(&plain), &["--json"]);
    assert!(!r.stderr.contains("skipped"), "{}", r.stderr);
    // Both people are kept, so a misread column would change the model.
    let summary: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    assert_eq!(summary["stats"]["tracks"]["kept"], 2, "{summary}");
    let poses2 = renamed(&poses, "stamp,px,py,theta", &dir.path().join("p2.csv"));
    let tracks2 = renamed(&tracks, "stamp,person,px,py", &dir.path().join("t2.csv"));
    let other = dir.path().join("other.json");
    let r = learn(
        &poses2,
        &tracks2,
        s(&other),
        &[
            "--pose-columns",
            "t=stamp,x=px,y=py,yaw=theta",
            "--track-columns",
            "t=stamp,track_id=person,x=px,y=py",
        ],
    );
    // The extra `quality` column of each file is named in one warning line per file.
    let warnings: Vec<&str> = r
        .stderr
        .lines()
        .filter(|l| l.contains("`quality`"))
        .collect();
    assert_eq!(warnings.len(), 2, "{}", r.stderr);
    assert!(warnings[0].starts_with("warning: "), "{}", r.stderr);
    assert!(r.stderr.contains("is skipped"), "{}", r.stderr);
    let a = std::fs::read_to_string(&plain).unwrap();
    let b = std::fs::read_to_string(&other).unwrap();
    // The model records the log files' names; everything else is the same.
    let strip = |t: &str| {
        t.replace("p2.csv", "poses.csv")
            .replace("t2.csv", "tracks.csv")
    };
    assert_eq!(strip(&a), strip(&b));
}

#[test]
fn bad_column_names_name_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let (map, poses, tracks) = logs(dir.path());
    let out = dir.path().join("m.json");
    let base = [
        "learn",
        "--map",
        &map,
        "--poses",
        &poses,
        "--tracks",
        &tracks,
        "--out",
        s(&out),
    ];
    for (flag, value, piece) in [
        ("--track-columns", "time=stamp", "\"time\" is not a field"),
        ("--track-columns", "t", "is not FIELD=COLUMN"),
        ("--pose-columns", "yaw=a,x=a", "both name the column"),
        (
            "--track-columns",
            "t=stamp",
            "missing column `stamp` (field `t`, as the column names say)",
        ),
    ] {
        let mut args = base.to_vec();
        args.extend([flag, value]);
        let r = run(&args);
        let want = if piece.starts_with("missing") {
            vec!["tracks.csv", piece]
        } else {
            vec![flag, piece]
        };
        assert_clean_failure(&r, &want);
        assert!(!out.exists());
    }
}

#[test]
fn column_flags_need_their_file() {
    let dir = tempfile::tempdir().unwrap();
    let (map, _, tracks) = logs(dir.path());
    let out = dir.path().join("m.json");
    let r = run(&[
        "learn",
        "--map",
        &map,
        "--static",
        "--tracks",
        &tracks,
        "--pose-columns",
        "yaw=theta",
        "--out",
        s(&out),
    ]);
    assert_clean_failure(&r, &["--pose-columns", "--poses"]);
    let r = run(&[
        "trials",
        "--map",
        &map,
        "--model",
        s(&out),
        "--calibration",
        "--at",
        "5,5",
        "--track-columns",
        "t=stamp",
        "--out",
        s(&dir.path().join("tr")),
    ]);
    assert_clean_failure(&r, &["--track-columns", "--replay"]);
}

#[test]
fn map_from_tracks_reads_renamed_columns() {
    let dir = tempfile::tempdir().unwrap();
    let (_, _, tracks) = logs(dir.path());
    let tracks2 = renamed(&tracks, "stamp,person,px,py", &dir.path().join("t2.csv"));
    let (a, b) = (dir.path().join("a.yaml"), dir.path().join("b.yaml"));
    let r = run(&["map", "from-tracks", &tracks, "--out", s(&a)]);
    assert_eq!(r.code, Some(0), "{r:?}");
    let r = run(&[
        "map",
        "from-tracks",
        &tracks2,
        "--track-columns",
        "t=stamp,track_id=person,x=px,y=py",
        "--out",
        s(&b),
    ]);
    assert_eq!(r.code, Some(0), "{r:?}");
    assert!(
        r.stderr.contains("`quality` holds no field"),
        "{}",
        r.stderr
    );
    assert_eq!(
        std::fs::read(dir.path().join("a.pgm")).unwrap(),
        std::fs::read(dir.path().join("b.pgm")).unwrap()
    );
}
