//! `import rosbag` end to end: a fixture bag (crates/io/tests/data/rosbag/, written by
//! scripts/make-rosbag-fixtures.py) imported, then `learn` on the output; bad bags fail with one
//! `error:` line or a counted `warning:`.

use crate::util::{assert_clean_failure, io_fixtures, run, run_limited, s};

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

/// A ROS 1 record: header fields, then data.
fn record(fields: &[(&str, &[u8])], data: &[u8]) -> Vec<u8> {
    let mut h = Vec::new();
    for (name, value) in fields {
        let len = (name.len() + 1 + value.len()) as u32;
        h.extend_from_slice(&len.to_le_bytes());
        h.extend_from_slice(name.as_bytes());
        h.push(b'=');
        h.extend_from_slice(value);
    }
    let mut r = Vec::new();
    r.extend_from_slice(&(h.len() as u32).to_le_bytes());
    r.extend_from_slice(&h);
    r.extend_from_slice(&(data.len() as u32).to_le_bytes());
    r.extend_from_slice(data);
    r
}

#[test]
fn hostile_ros1_chunks_fail_within_limits() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let cases: [(&str, &[u8], u32, &str); 4] = [
        // lz4 and bz2 chunks claiming ~1 GiB from a few garbage bytes
        ("lz4", b"garbage!", (1 << 30) - 1, "cannot be decompressed"),
        ("bz2", b"garbage!", (1 << 30) - 1, "cannot be decompressed"),
        // over the 1 GiB limit
        ("none", b"x", u32::MAX, "over the 1 GiB limit"),
        ("zstd", b"x", 1, "compression \"zstd\""),
    ];
    for (compression, data, size, message) in cases {
        let mut bag = b"#ROSBAG V2.0\n".to_vec();
        bag.extend(record(
            &[("op", &[0x03]), ("index_pos", &0u64.to_le_bytes())],
            &[b' '; 16],
        ));
        bag.extend(record(
            &[
                ("op", &[0x05]),
                ("compression", compression.as_bytes()),
                ("size", &size.to_le_bytes()),
            ],
            data,
        ));
        let p = dir.path().join(format!("{compression}.bag"));
        std::fs::write(&p, &bag).unwrap();
        let r = run_limited(&["import", "rosbag", s(&p), "--out", s(&out)], None);
        assert_clean_failure(&r, &[&format!("{compression}.bag"), message]);
    }
    // A record header claiming 4 GiB in a small file.
    let mut bag = b"#ROSBAG V2.0\n".to_vec();
    bag.extend_from_slice(&u32::MAX.to_le_bytes());
    bag.extend_from_slice(b"op=");
    let p = dir.path().join("huge.bag");
    std::fs::write(&p, &bag).unwrap();
    let r = run_limited(&["import", "rosbag", s(&p), "--out", s(&out)], None);
    assert_clean_failure(&r, &["huge.bag", "past the end of the file"]);
    // An MCAP record (a header, op 0x01) claiming 2^60 bytes.
    let mut mcap = b"\x89MCAP0\r\n".to_vec();
    mcap.push(0x01);
    mcap.extend_from_slice(&(1u64 << 60).to_le_bytes());
    mcap.extend_from_slice(&[0; 32]);
    let p = dir.path().join("huge.mcap");
    std::fs::write(&p, &mcap).unwrap();
    let r = run_limited(&["import", "rosbag", s(&p), "--out", s(&out)], None);
    assert_clean_failure(&r, &["huge.mcap"]);
}
