//! The demo world's files: byte-identical for a seed, readable by the project's own readers.

use std::path::Path;

use person_search_io::logs::{read_poses, read_tracks};
use person_search_io::map::load_map;
use person_search_sim::files::world::{read_places, read_truth, write_demo};
use person_search_sim::world::{DemoParams, PatrolParams, RateParams, generate_demo};

const FILES: [&str; 6] = [
    "map.yaml",
    "map.pgm",
    "truth.json",
    "places.json",
    "poses.csv",
    "tracks.csv",
];

/// One working day shortened to 11:30-12:30 (the lunch hour), with a one-day rate estimate.
fn params(seed: u64) -> DemoParams {
    DemoParams {
        seed,
        days: 1,
        patrol: PatrolParams {
            start_s: 11.5 * 3600.0,
            end_s: 12.5 * 3600.0,
            ..PatrolParams::default()
        },
        rates: Some(RateParams {
            days: 1,
            ..RateParams::default()
        }),
        ..DemoParams::default()
    }
}

fn bytes(dir: &Path) -> Vec<Vec<u8>> {
    FILES
        .iter()
        .map(|f| std::fs::read(dir.join(f)).unwrap())
        .collect()
}

#[test]
fn same_seed_same_bytes_and_the_files_parse() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b, c) = (
        tmp.path().join("a"),
        tmp.path().join("b/nested"),
        tmp.path().join("c"),
    );
    let demo = generate_demo(&params(1), |_| {}).unwrap();
    let files = write_demo(&a, &demo).unwrap();
    write_demo(&b, &generate_demo(&params(1), |_| {}).unwrap()).unwrap();
    write_demo(&c, &generate_demo(&params(2), |_| {}).unwrap()).unwrap();
    let (ba, bb, bc) = (bytes(&a), bytes(&b), bytes(&c));
    for (k, name) in FILES.iter().enumerate() {
        assert_eq!(
            ba[k], bb[k],
            "{name} differs between two runs with the same seed"
        );
        assert!(!ba[k].is_empty(), "{name} is empty");
    }
    for name in [
        "map.pgm",
        "truth.json",
        "places.json",
        "poses.csv",
        "tracks.csv",
    ] {
        let k = FILES.iter().position(|f| *f == name).unwrap();
        assert_ne!(ba[k], bc[k], "{name} is the same for seeds 1 and 2");
    }

    // The map reads back as the same grid.
    let map = load_map(&files.map).unwrap();
    assert_eq!(&map.grid, demo.world.grid());
    assert_eq!(map.meta.resolution, 0.05);

    // The logs parse with the model's own readers and give back the same rows.
    let poses = read_poses(&files.poses).unwrap();
    let tracks = read_tracks(&files.tracks).unwrap();
    assert_eq!(poses, demo.days[0].poses);
    assert_eq!(tracks, demo.days[0].tracks);
    assert_eq!(poses.len(), 36_001);
    assert!(tracks.len() > 1000, "{} track rows", tracks.len());

    // The CSV text is plain: a header, then rows with a few decimals.
    let text = String::from_utf8(ba[4].clone()).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t,x,y,yaw"));
    assert_eq!(lines.next().unwrap().split(',').count(), 4);
    let text = String::from_utf8(ba[5].clone()).unwrap();
    assert!(text.starts_with("t,track_id,x,y\n"));
    for line in text.lines().skip(1).take(2000) {
        let cols: Vec<&str> = line.split(',').collect();
        assert_eq!(cols.len(), 4, "{line}");
        assert!(cols[1].parse::<u64>().is_ok(), "{line}");
        for v in [cols[0], cols[2], cols[3]] {
            let decimals = v.split('.').nth(1).map_or(0, str::len);
            assert!(decimals <= 3, "{v} in {line}");
        }
    }

    // truth.json and places.json read back to the same values.
    let truth = read_truth(&files.truth).unwrap();
    assert_eq!(truth, demo.truth);
    assert!(truth.expected.is_some());
    let places = read_places(&files.places).unwrap();
    assert_eq!(places, demo.world.places());
    for name in ["stor", "cafe"] {
        assert!(places.iter().any(|p| p.name == name), "{name} missing");
    }
}

#[test]
fn a_damaged_truth_file_is_refused_with_its_name() {
    let tmp = tempfile::tempdir().unwrap();
    let demo = generate_demo(
        &DemoParams {
            rates: None,
            ..params(3)
        },
        |_| {},
    )
    .unwrap();
    let files = write_demo(tmp.path(), &demo).unwrap();
    let text = std::fs::read_to_string(&files.truth).unwrap();
    assert!(!text.contains("\"expected\""));
    let broken = text.replacen(
        "\"endpoint\": \"entrance_w\"",
        "\"endpoint\": \"entrance_x\"",
        1,
    );
    std::fs::write(&files.truth, broken).unwrap();
    let e = read_truth(&files.truth).unwrap_err().to_string();
    assert!(e.contains("truth.json") && e.contains("entrance_x"), "{e}");
    let e = read_truth(&tmp.path().join("missing.json"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing.json"), "{e}");
}
