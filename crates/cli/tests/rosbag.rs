//! `import rosbag` end to end: a fixture bag (crates/io/tests/data/rosbag/, written by
//! scripts/make-rosbag-fixtures.py) imported, then `learn` on the output; bad bags fail with one
//! `error:` line or a counted `warning:`.

use crate::util::{assert_clean_failure, io_fixtures, run, s};

fn bag(name: &str) -> std::path::PathBuf {
    io_fixtures().join("rosbag").join(name)
}

#[test]
fn import_rosbag_then_learn() {
    for name in ["patrol_mcap", "patrol_db3", "patrol_lz4.bag"] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("logs");
        let r = run(&["import", "rosbag", s(&bag(name)), "--out", s(&out)]);
        assert_eq!(r.code, Some(0), "{r:?}");
        assert!(r.stdout.contains("pose topic: /amcl_pose"), "{}", r.stdout);
        assert!(r.stdout.contains("people topic: /"), "{}", r.stdout);
        assert!(r.stdout.contains("map topic: /map"), "{}", r.stdout);
        assert!(r.stdout.contains("20 poses"), "{}", r.stdout);
        assert!(r.stdout.contains("87 points of 7 tracks"), "{}", r.stdout);
        assert!(!r.stderr.contains("warning"), "{}", r.stderr);
        for f in ["poses.csv", "tracks.csv", "map.yaml", "map.pgm"] {
            assert!(out.join(f).is_file(), "{name}: {f}");
        }
        let model = dir.path().join("model.json");
        let r = run(&[
            "learn",
            "--map",
            s(&out.join("map.yaml")),
            "--poses",
            s(&out.join("poses.csv")),
            "--tracks",
            s(&out.join("tracks.csv")),
            "--out",
            s(&model),
        ]);
        assert_eq!(r.code, Some(0), "{name}: {r:?}");
        // The same model as learned from the source logs and map the bag was written from
        // (all but the `source` line, which names the input files).
        let src_model = dir.path().join("source_model.json");
        let r = run(&[
            "learn",
            "--map",
            s(&bag("source_map.yaml")),
            "--poses",
            s(&bag("source_poses.csv")),
            "--tracks",
            s(&bag("source_tracks.csv")),
            "--out",
            s(&src_model),
        ]);
        assert_eq!(r.code, Some(0), "{r:?}");
        let load = |p: &std::path::Path| {
            let mut v: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
            v.as_object_mut().unwrap().remove("source");
            v
        };
        assert_eq!(load(&model), load(&src_model), "{name}");
    }
}

#[test]
fn import_rosbag_tf_prints_choices_and_counted_warnings() {
    let dir = tempfile::tempdir().unwrap();
    let r = run(&[
        "import",
        "rosbag",
        s(&bag("tf.bag")),
        "--out",
        s(dir.path()),
        "--pose-topic",
        "/tf",
    ]);
    assert_eq!(r.code, Some(0), "{r:?}");
    assert!(
        r.stdout
            .contains("pose topic: tf ('base_link' in 'map' from /tf, /tf_static)"),
        "{}",
        r.stdout
    );
    assert!(
        r.stdout.contains("also found /person_poses"),
        "{}",
        r.stdout
    );
    assert!(r.stdout.contains("map topic: none"), "{}", r.stdout);
    assert!(
        r.stderr
            .contains("skipped 1 people messages on /people: no transform from 'camera' to 'map'"),
        "{}",
        r.stderr
    );
    assert!(!dir.path().join("map.yaml").exists());
}

#[test]
fn import_rosbag_bad_inputs_fail_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let full = std::fs::read(bag("patrol_mcap/patrol_mcap.mcap")).unwrap();
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &full[..full.len() / 2]).unwrap();
    let r = run(&["import", "rosbag", s(&cut), "--out", s(&out)]);
    assert_clean_failure(&r, &["cut.mcap", "truncated"]);
    let full = std::fs::read(bag("patrol.bag")).unwrap();
    let cut = dir.path().join("cut.bag");
    std::fs::write(&cut, &full[..full.len() / 2]).unwrap();
    let r = run(&["import", "rosbag", s(&cut), "--out", s(&out)]);
    assert_clean_failure(&r, &["cut.bag", "truncated"]);
    let r = run(&[
        "import",
        "rosbag",
        s(&bag("tf_mcap")),
        "--out",
        s(&out),
        "--people-topic",
        "/chatter",
    ]);
    assert_clean_failure(&r, &["--people-topic /chatter", "std_msgs/msg/String"]);
    let r = run(&[
        "import",
        "rosbag",
        s(&bag("tf_mcap")),
        "--out",
        s(&out),
        "--frame",
        "world",
    ]);
    assert_clean_failure(
        &r,
        &[
            "no robot pose on /odom can be put in the frame 'world'",
            "'odom' to 'world'",
        ],
    );
    let r = run(&["import", "rosbag", "/dev/null", "--out", s(&out)]);
    assert_clean_failure(&r, &["/dev/null"]);
    // Nothing was written by the failures.
    assert!(!out.join("poses.csv").exists());
}
