//! `rosbag`: the fixture bags of `scripts/make-rosbag-fixtures.py` (committed under
//! tests/data/rosbag/) imported back: the patrol slice in every storage gives the source CSVs
//! (to 1 µs and 1 mm) and the source map; the tf bags give poses and people computed by hand;
//! bad bags give one clear error or a counted warning. When python3 has `rosbags`, the bags are
//! also regenerated and must import to the same logs (`PERSON_SEARCH_REQUIRE_ROSBAGS=1`, set by
//! `.ci/run`, turns a missing package into a failure).

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use person_search_core::model::{Pose, TrackPoint};
use person_search_io::logs::{
    parse_poses, parse_tracks, poses_csv, read_poses, read_tracks, tracks_csv,
};
use person_search_io::map::load_map;
use person_search_io::rosbag::{BagError, BagImport, ImportOptions, import_bag};

use crate::util::fixtures;

fn dir() -> PathBuf {
    fixtures().join("rosbag")
}

/// The patrol bags, in every storage and as file or folder.
const PATROL: [&str; 7] = [
    "patrol_mcap",
    "patrol_mcap/patrol_mcap.mcap",
    "patrol_db3",
    "patrol_db3/patrol_db3.db3",
    "patrol.bag",
    "patrol_lz4.bag",
    "patrol_bz2.bag",
];

const T0: f64 = 1_766_000_000.0;

fn import(path: &Path, opts: &ImportOptions) -> Result<BagImport, BagError> {
    import_bag(path, opts, &mut |_, _| {})
}

fn import_ok(path: &Path) -> BagImport {
    import(path, &ImportOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

fn assert_poses_close(got: &[Pose], want: &[Pose], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: pose count");
    for (g, w) in got.iter().zip(want) {
        assert!((g.t - w.t).abs() <= 1e-6, "{what}: t {} vs {}", g.t, w.t);
        assert!((g.x - w.x).abs() <= 1e-3, "{what}: x {} vs {}", g.x, w.x);
        assert!((g.y - w.y).abs() <= 1e-3, "{what}: y {} vs {}", g.y, w.y);
        let (gy, wy) = (g.yaw.unwrap(), w.yaw.unwrap());
        let d = (gy - wy + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        assert!(d.abs() <= 1e-6, "{what}: yaw {gy} vs {wy}");
    }
}

fn assert_tracks_close(got: &[TrackPoint], want: &[TrackPoint], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: track point count");
    // Compared in (time, track) order: the import sorts so, the source need not.
    let key = |p: &TrackPoint| ((p.t * 1e3).round() as i64, p.track);
    let mut g: Vec<TrackPoint> = got.to_vec();
    let mut w: Vec<TrackPoint> = want.to_vec();
    g.sort_by_key(key);
    w.sort_by_key(key);
    for (g, w) in g.iter().zip(&w) {
        assert_eq!(g.track, w.track, "{what}: track id at t = {}", w.t);
        assert!((g.t - w.t).abs() <= 1e-6, "{what}: t {} vs {}", g.t, w.t);
        assert!((g.x - w.x).abs() <= 1e-3, "{what}: x {} vs {}", g.x, w.x);
        assert!((g.y - w.y).abs() <= 1e-3, "{what}: y {} vs {}", g.y, w.y);
    }
}

#[test]
fn patrol_bags_give_the_source_logs_and_map() {
    let poses = read_poses(&dir().join("source_poses.csv")).unwrap();
    let tracks = read_tracks(&dir().join("source_tracks.csv")).unwrap();
    assert_eq!((poses.len(), tracks.len()), (20, 87));
    let map = load_map(&dir().join("source_map.yaml")).unwrap();
    for bag in PATROL {
        let got = import_ok(&dir().join(bag));
        assert!(got.warnings.is_empty(), "{bag}: {:?}", got.warnings);
        assert_poses_close(&got.poses, &poses, bag);
        assert_tracks_close(&got.tracks, &tracks, bag);
        // Through the CSV writers and readers (what `learn` gets) the values stay.
        let p = Path::new("poses.csv");
        let back = parse_poses(p, poses_csv(&got.poses).as_bytes()).unwrap();
        assert_eq!(back, got.poses, "{bag}");
        let back = parse_tracks(p, tracks_csv(&got.tracks).as_bytes()).unwrap();
        assert_eq!(back, got.tracks, "{bag}");
        // The map round trip: the same geometry and cells.
        let m = got.map.as_ref().unwrap_or_else(|| panic!("{bag}: no map"));
        assert_eq!(m.geometry(), map.grid.geometry(), "{bag}");
        assert_eq!(m.cells(), map.grid.cells(), "{bag}");
        let topic_line = |what: &str| {
            got.notes
                .iter()
                .find(|n| n.starts_with(what))
                .cloned()
                .unwrap_or_default()
        };
        assert!(
            topic_line("pose topic:").contains("/amcl_pose"),
            "{:?}",
            got.notes
        );
        assert!(topic_line("map topic:").contains("/map"), "{:?}", got.notes);
    }
}

#[test]
fn header_stamps_are_kept_to_the_nanosecond() {
    use person_search_io::rosbag::seconds;
    // 1 766 029 270.123456789 s: the double nearest to it, within 1 µs.
    let t = seconds(1_766_029_270_123_456_789);
    assert!(((t - 1_766_029_270.0) - 0.123_456_789).abs() < 3e-7, "{t}");
    assert!((seconds(-1) + 1e-9).abs() < 1e-15);
    // The bags' receive times are 40 ms after the stamps: stamps, not bag times, are used.
    let got = import_ok(&dir().join("patrol.bag"));
    assert_eq!(got.poses[0].t, 1_766_029_270.0);
}

/// The pose of base_link in map at T0 + s seconds, by hand: map → odom moves linearly from
/// (1, 0, yaw 0) at 0 s to (1, 2, yaw π/2) at 10 s; odom → base_footprint is (0.5 s, 0);
/// base_footprint → base_link is the static (0.1, 0).
fn by_hand(s: f64) -> (f64, f64, f64) {
    let (ox, oy, yaw) = (1.0, 0.2 * s, std::f64::consts::PI / 20.0 * s);
    let bx = 0.5 * s + 0.1;
    (ox + bx * yaw.cos(), oy + bx * yaw.sin(), yaw)
}

#[test]
fn tf_gives_map_frame_poses_and_people() {
    let from_tf = ImportOptions {
        pose_topic: Some("/tf".into()),
        ..ImportOptions::default()
    };
    // Poses from tf, and from /odom (chosen by itself: Odometry comes before tf) in the odom
    // frame put in map with tf: the same numbers.
    for (bag, opts) in [
        ("tf_mcap", &from_tf),
        ("tf.bag", &from_tf),
        ("tf_mcap", &ImportOptions::default()),
        ("tf.bag", &ImportOptions::default()),
    ] {
        let got = import(&dir().join(bag), opts).unwrap();
        assert_eq!(got.poses.len(), 11, "{bag}: one pose per odom stamp");
        for (k, p) in got.poses.iter().enumerate() {
            let (x, y, yaw) = by_hand(k as f64);
            assert!((p.t - (T0 + k as f64)).abs() < 1e-6, "{bag}: {}", p.t);
            assert!(
                (p.x - x).abs() < 1e-9 && (p.y - y).abs() < 1e-9,
                "{bag} {k}: {p:?}"
            );
            assert!((p.yaw.unwrap() - yaw).abs() < 1e-9, "{bag} {k}: {p:?}");
        }
        // At 5 s: map → odom (1, 1, π/4) (interpolated), base_link at (2.6, 0) in odom:
        // (1 + 2.6/√2, 1 + 2.6/√2) = (2.838478, 2.838478).
        let p5 = got.poses[5];
        assert!((p5.x - 2.838_478).abs() < 1e-6 && (p5.y - 2.838_478).abs() < 1e-6);
        // The person at (1, 0) in the laser frame (base_link → laser: (0.2, 0), yaw π) is at
        // (−0.8, 0) in base_link, (1.8, 0) in odom, (1 + 1.8/√2, 1 + 1.8/√2) in map.
        assert_eq!(got.tracks.len(), 1, "{bag}: {:?}", got.tracks);
        let q = got.tracks[0];
        assert_eq!(q.track, 7);
        assert!((q.t - (T0 + 5.0)).abs() < 1e-6);
        assert!(
            (q.x - 2.272_792).abs() < 1e-6 && (q.y - 2.272_792).abs() < 1e-6,
            "{q:?}"
        );
        // The person in the camera frame has no transform: a counted warning.
        assert_eq!(
            got.warnings,
            vec![
                "skipped 1 people messages on /people: no transform from 'camera' to 'map'"
                    .to_string()
            ],
            "{bag}"
        );
        if opts.pose_topic.is_some() {
            assert!(
                got.notes[0]
                    .starts_with("pose topic: tf ('base_link' in 'map' from /tf, /tf_static)"),
                "{:?}",
                got.notes
            );
        } else {
            assert!(
                got.notes[0].starts_with("pose topic: /odom (nav_msgs/"),
                "{:?}",
                got.notes
            );
        }
        assert!(
            got.notes[1].contains("also found /person_poses"),
            "{:?}",
            got.notes
        );
        assert!(got.map.is_none());
    }
}

#[test]
fn pose_array_people_get_one_track_each() {
    let opts = ImportOptions {
        people_topic: Some("/person_poses".into()),
        ..ImportOptions::default()
    };
    let got = import(&dir().join("tf_mcap"), &opts).unwrap();
    // (1, 0) and (0, 1) in base_link at 5 s: (3.6, 0) and (2.6, 1) in odom; in map
    // (1 + 3.6/√2, 1 + 3.6/√2) and (1 + 1.6/√2, 1 + 3.6/√2).
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let want = [
        (0, 1.0 + 3.6 * h, 1.0 + 3.6 * h),
        (1, 1.0 + 1.6 * h, 1.0 + 3.6 * h),
    ];
    assert_eq!(got.tracks.len(), 2);
    for (p, (id, x, y)) in got.tracks.iter().zip(want) {
        assert_eq!(p.track, id);
        assert!((p.x - x).abs() < 1e-9 && (p.y - y).abs() < 1e-9, "{p:?}");
    }
    assert!(
        got.notes
            .iter()
            .any(|n| n.contains("each of its poses is its own track"))
    );
}

fn error_text(path: &Path, opts: &ImportOptions) -> String {
    match import(path, opts) {
        Ok(_) => panic!("{}: expected an error", path.display()),
        Err(e) => e.to_string(),
    }
}

/// A copy of the first `keep` (a fraction) of a bag file in a temp folder.
fn truncated(src: &Path, name: &str, keep: f64, tmp: &Path) -> PathBuf {
    let bytes = std::fs::read(src).unwrap();
    let p = tmp.join(name);
    std::fs::write(&p, &bytes[..(bytes.len() as f64 * keep) as usize]).unwrap();
    p
}

#[test]
fn truncated_bags_fail_with_the_file_named() {
    let tmp = tempfile::tempdir().unwrap();
    let o = ImportOptions::default();
    for keep in [0.3, 0.6, 0.99] {
        let mcap = truncated(
            &dir().join("patrol_mcap/patrol_mcap.mcap"),
            "cut.mcap",
            keep,
            tmp.path(),
        );
        let e = error_text(&mcap, &o);
        assert!(e.contains("cut.mcap") && e.contains("truncated"), "{e}");
        let bag = truncated(&dir().join("patrol.bag"), "cut.bag", keep, tmp.path());
        let e = error_text(&bag, &o);
        assert!(e.contains("cut.bag") && e.contains("truncated"), "{e}");
        let lz4 = truncated(
            &dir().join("patrol_lz4.bag"),
            "cut_lz4.bag",
            keep,
            tmp.path(),
        );
        let e = error_text(&lz4, &o);
        assert!(e.contains("cut_lz4.bag"), "{e}");
    }
    let db3 = truncated(
        &dir().join("patrol_db3/patrol_db3.db3"),
        "cut.db3",
        0.5,
        tmp.path(),
    );
    let e = error_text(&db3, &o);
    assert!(e.contains("cut.db3"), "{e}");
    // Not a bag at all, and an empty folder.
    let e = error_text(&dir().join("source_poses.csv"), &o);
    assert!(e.contains("not a ROS bag"), "{e}");
    // Text named like an MCAP file: the magic bytes are named, not the decoder's words.
    let text = std::fs::read(dir().join("source_poses.csv")).unwrap();
    let fake = tmp.path().join("fake.mcap");
    std::fs::write(&fake, &text[..text.len().min(4096)]).unwrap();
    let e = error_text(&fake, &o);
    assert!(
        e.contains("fake.mcap") && e.contains("not an MCAP file"),
        "{e}"
    );
    let empty = tempfile::tempdir().unwrap();
    let e = error_text(empty.path(), &o);
    assert!(e.contains("not a ROS 2 bag"), "{e}");
    let e = error_text(Path::new("/dev/null"), &o);
    assert!(
        e.contains("not a regular file") || e.contains("not a ROS bag"),
        "{e}"
    );
}

#[test]
fn corrupt_bytes_never_panic() {
    // Every 97th byte flipped in turn: the import returns (Ok or Err), never panics.
    let tmp = tempfile::tempdir().unwrap();
    for (src, name) in [
        ("tf.bag", "x.bag"),
        ("tf_mcap/tf_mcap.mcap", "x.mcap"),
        ("patrol_lz4.bag", "y.bag"),
    ] {
        let bytes = std::fs::read(dir().join(src)).unwrap();
        for k in (0..bytes.len()).step_by(97) {
            let mut b = bytes.clone();
            b[k] ^= 0xA5;
            let p = tmp.path().join(name);
            std::fs::write(&p, &b).unwrap();
            let _ = import(&p, &ImportOptions::default());
        }
    }
}

#[test]
fn unknown_types_and_missing_topics_are_named() {
    let tf = dir().join("tf_mcap");
    let e = error_text(
        &tf,
        &ImportOptions {
            people_topic: Some("/chatter".into()),
            ..ImportOptions::default()
        },
    );
    assert!(
        e.contains("--people-topic /chatter") && e.contains("std_msgs/msg/String"),
        "{e}"
    );
    let e = error_text(
        &dir().join("tf.bag"),
        &ImportOptions {
            pose_topic: Some("/chatter".into()),
            ..ImportOptions::default()
        },
    );
    assert!(
        e.contains("--pose-topic /chatter") && e.contains("std_msgs/String"),
        "{e}"
    );
    let e = error_text(
        &tf,
        &ImportOptions {
            map_topic: Some("/nope".into()),
            ..ImportOptions::default()
        },
    );
    assert!(
        e.contains("--map-topic /nope: no such topic") && e.contains("/people"),
        "{e}"
    );
}

#[test]
fn missing_tf_links_are_named() {
    // Robot poses from tf into a frame tf does not have.
    let e = error_text(
        &dir().join("tf_mcap"),
        &ImportOptions {
            frame: "world".into(),
            pose_topic: Some("/tf".into()),
            ..ImportOptions::default()
        },
    );
    assert!(
        e.contains("no transform from 'base_link' to 'world'"),
        "{e}"
    );
    assert!(
        e.contains("frames in tf: base_footprint, base_link, laser, map, odom"),
        "{e}"
    );
    // Odometry in 'odom' wanted in 'world'.
    let e = error_text(
        &dir().join("tf.bag"),
        &ImportOptions {
            frame: "world".into(),
            ..ImportOptions::default()
        },
    );
    assert!(
        e.contains("no robot pose on /odom can be put in the frame 'world' (11 messages; no transform from 'odom' to 'world')"),
        "{e}"
    );
    // amcl poses in 'map' wanted in 'odom', with no tf in the bag.
    let e = error_text(
        &dir().join("patrol_db3"),
        &ImportOptions {
            frame: "odom".into(),
            ..ImportOptions::default()
        },
    );
    assert!(
        e.contains("no robot pose on /amcl_pose can be put in the frame 'odom'")
            && e.contains("no transform from 'map' to 'odom'"),
        "{e}"
    );
}

/// Whether python3 can import rosbags (a failure when `PERSON_SEARCH_REQUIRE_ROSBAGS` is set;
/// otherwise a printed SKIP).
fn rosbags_available() -> bool {
    let ok = Command::new("python3")
        .args(["-c", "import rosbags"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        assert!(
            std::env::var_os("PERSON_SEARCH_REQUIRE_ROSBAGS").is_none(),
            "PERSON_SEARCH_REQUIRE_ROSBAGS is set but python3 cannot import rosbags"
        );
        let _ = writeln!(
            std::io::stderr(),
            "SKIP rosbag fixture regeneration: python3 with rosbags not found \
             (pip install rosbags==0.11.9)"
        );
    }
    ok
}

#[test]
fn regenerated_bags_import_to_the_same_logs() {
    if !rosbags_available() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let script =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scripts/make-rosbag-fixtures.py");
    let out = Command::new("python3")
        .arg(&script)
        .arg(tmp.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for bag in PATROL.iter().chain(&["tf_mcap", "tf.bag"]) {
        let committed = import_ok(&dir().join(bag));
        let fresh = import_ok(&tmp.path().join(bag));
        assert_eq!(
            poses_csv(&fresh.poses),
            poses_csv(&committed.poses),
            "{bag}"
        );
        assert_eq!(
            tracks_csv(&fresh.tracks),
            tracks_csv(&committed.tracks),
            "{bag}"
        );
        assert_eq!(
            fresh.map.as_ref().map(|m| m.cells().to_vec()),
            committed.map.as_ref().map(|m| m.cells().to_vec()),
            "{bag}"
        );
    }
}
