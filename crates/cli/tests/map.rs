//! `person-search map info` and `map from-tracks`.

use person_search_core::grid::{Occupancy, Point};
use person_search_io::map::load_map;

use crate::util::{assert_clean_failure, io_fixtures, run, s, shared_data};

#[test]
fn map_info_json_on_a_fixture() {
    let y = io_fixtures().join("room_p5.yaml");
    let r = run(&["map", "info", y.to_str().unwrap(), "--json"]);
    assert_eq!(r.code, Some(0), "{r:?}");
    let v: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    assert_eq!(v["schema"], "person-search/map-info/1");
    assert_eq!(v["width"], 4);
    assert_eq!(v["height"], 3);
    assert_eq!(v["resolution"], 0.5);
    assert_eq!(v["origin"], serde_json::json!([1.0, -2.0, 0.0]));
    assert_eq!(v["cells"]["free"], 5);
    assert_eq!(v["cells"]["occupied"], 4);
    assert_eq!(v["cells"]["unknown"], 3);
    assert_eq!(v["free_area_m2"], 1.25);
    assert_eq!(v["mode"], "trinary");
    // A 4 × 3 map has no interior cell: nothing is passable.
    assert_eq!(v["planning"]["passable_cells"], 0);
}

#[test]
fn map_info_text() {
    let y = io_fixtures().join("room_p2.yaml");
    let r = run(&["map", "info", y.to_str().unwrap()]);
    assert_eq!(r.code, Some(0), "{r:?}");
    assert!(r.stdout.contains("4 x 3 cells at 0.5 m"), "{}", r.stdout);
    assert!(r.stdout.contains("free 5"), "{}", r.stdout);
}

#[test]
fn map_info_bad_inputs() {
    let r = run(&["map", "info", "/nonexistent/map.yaml"]);
    assert_clean_failure(&r, &["/nonexistent/map.yaml", "cannot read"]);
    let dir = tempfile::tempdir().unwrap();
    let y = dir.path().join("m.yaml");
    std::fs::write(&y, "image: m.pgm\nresolution: -1\norigin: [0,0,0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n").unwrap();
    let r = run(&["map", "info", y.to_str().unwrap()]);
    assert_clean_failure(&r, &["m.yaml", "resolution"]);
    let ok = io_fixtures().join("room_p5.yaml");
    let r = run(&["map", "info", ok.to_str().unwrap(), "--robot-radius", "-2"]);
    assert_clean_failure(&r, &["--robot-radius"]);
}

#[test]
fn map_info_on_every_real_map() {
    let Some(data) = shared_data("map_info_on_every_real_map") else {
        return;
    };
    for (file, w, h) in [
        ("atc_copa_map/atc_map.yaml", 2800, 1200),
        ("mit_racecar_maps/building_31.yaml", 693, 648),
        ("willow_garage_map/willow-2010-02-18-0.10.yaml", 566, 608),
        ("eth_ucy/eth/map_world.yaml", 280, 240),
        ("eth_ucy/hotel/map_world.yaml", 150, 220),
    ] {
        let p = data.join(file);
        let r = run(&["map", "info", p.to_str().unwrap(), "--json"]);
        assert_eq!(r.code, Some(0), "{file}: {r:?}");
        let v: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
        assert_eq!(
            (v["width"].as_u64(), v["height"].as_u64()),
            (Some(w), Some(h)),
            "{file}"
        );
        assert!(
            v["planning"]["passable_cells"].as_u64().unwrap() > 0,
            "{file}"
        );
    }
}

/// A small tracks file: two people, corners at (-3.27, 1.05) and (4.9, 6.0).
fn write_small_tracks(dir: &std::path::Path) -> std::path::PathBuf {
    let t = dir.join("tracks.csv");
    std::fs::write(
        &t,
        "t,track_id,x,y\n0,1,-3.27,1.05\n0.4,1,-2.0,2.0\n0.4,2,4.9,6.0\n0.8,2,4.0,5.5\n1.2,1,0.3,3.0\n",
    )
    .unwrap();
    t
}

#[test]
fn map_from_tracks_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let t = write_small_tracks(dir.path());
    let y = dir.path().join("out/forum.yaml");
    let r = run(&[
        "map",
        "from-tracks",
        s(&t),
        "--out",
        s(&y),
        "--cell",
        "0.1",
        "--margin",
        "2",
    ]);
    assert_eq!(r.code, Some(0), "{r:?}");
    assert!(r.stdout.contains("forum.yaml"), "{}", r.stdout);
    assert!(r.stdout.contains("origin [-5.4, -1.1, 0]"), "{}", r.stdout);
    assert!(dir.path().join("out/forum.pgm").is_file());

    // `map info` loads it: a grid over the box plus 2 m (and the ring), origin on the cell grid.
    let r = run(&["map", "info", s(&y), "--json"]);
    assert_eq!(r.code, Some(0), "{r:?}");
    let v: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    assert_eq!(v["resolution"], 0.1);
    assert_eq!(v["origin"], serde_json::json!([-5.4, -1.1, 0.0]));
    let (w, h) = (v["width"].as_u64().unwrap(), v["height"].as_u64().unwrap());
    assert_eq!((w, h), (125, 93));
    assert_eq!(v["cells"]["unknown"], 0);
    assert_eq!(v["cells"]["occupied"].as_u64(), Some(2 * (w + h) - 4));
    assert_eq!(v["planning"]["regions"], 1);

    let map = load_map(&y).unwrap();
    let grid = &map.grid;
    let g = *grid.geometry();
    // Every cell within the margin of a track point's box is free, and so every track point.
    for (x, yy) in [
        (-3.27, 1.05),
        (4.9, 6.0),
        (0.3, 3.0),
        (-5.25, -0.93),
        (6.88, 7.98),
    ] {
        assert_eq!(grid.at(Point::new(x, yy)), Occupancy::Free, "({x}, {yy})");
    }
    // The border ring is occupied, everything inside it free.
    for k in 0..g.len() {
        let (i, j) = g.coords(k);
        let ring = i == 0 || j == 0 || i + 1 == g.width() || j + 1 == g.height();
        let want = if ring {
            Occupancy::Occupied
        } else {
            Occupancy::Free
        };
        assert_eq!(grid.get(i, j), want, "cell ({i}, {j})");
    }
}

#[test]
fn map_from_tracks_covers_a_real_dataset() {
    let Some(data) = shared_data("map_from_tracks_covers_a_real_dataset") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let scene = data.join("eth_ucy/zara01/obsmat.txt");
    let r = run(&["import", "eth-ucy", s(&scene), "--out", s(dir.path())]);
    assert_eq!(r.code, Some(0), "{r:?}");
    let t = dir.path().join("tracks.csv");
    let y = dir.path().join("map.yaml");
    let r = run(&["map", "from-tracks", s(&t), "--out", s(&y)]);
    assert_eq!(r.code, Some(0), "{r:?}");
    let map = load_map(&y).unwrap();
    let points = person_search_io::logs::read_tracks(&t).unwrap();
    assert!(!points.is_empty());
    for p in &points {
        assert_eq!(
            map.grid.at(Point::new(p.x, p.y)),
            Occupancy::Free,
            "({}, {})",
            p.x,
            p.y
        );
    }
    // The robot's planning space holds every track point at least 2 m from the border.
    let space = person_search_core::planning::PlanningSpace::new(&map.grid, 0.3).unwrap();
    assert_eq!(space.region_sizes().len(), 1);
}

#[test]
fn map_from_tracks_bad_inputs_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let t = write_small_tracks(dir.path());
    let out = dir.path().join("m.yaml");
    let o = s(&out);
    let cases: &[(&[&str], &[&str])] = &[
        (&["--cell", "0"], &["--cell", "0"]),
        (&["--cell", "-0.1"], &["--cell"]),
        (&["--cell", "NaN"], &["--cell", "NaN"]),
        (&["--cell", "inf"], &["--cell"]),
        (&["--margin", "-1"], &["--margin"]),
        (&["--margin", "inf"], &["--margin"]),
        (&["--margin", "NaN"], &["--margin"]),
        // 15 m at 0.1 mm: over the grid side limit.
        (&["--cell", "0.0001"], &["tracks.csv", "--cell", "32768"]),
        (&["--margin", "1e12"], &["tracks.csv", "--margin"]),
    ];
    for (extra, parts) in cases {
        let mut args = vec!["map", "from-tracks", s(&t), "--out", o];
        args.extend_from_slice(extra);
        let r = run(&args);
        assert_clean_failure(&r, parts);
    }
    // No points: a header only, an empty file, a missing file.
    let empty = dir.path().join("empty.csv");
    std::fs::write(&empty, "t,track_id,x,y\n").unwrap();
    let r = run(&["map", "from-tracks", s(&empty), "--out", o]);
    assert_clean_failure(&r, &["empty.csv"]);
    let blank = dir.path().join("blank.csv");
    std::fs::write(&blank, "").unwrap();
    let r = run(&["map", "from-tracks", s(&blank), "--out", o]);
    assert_clean_failure(&r, &["blank.csv"]);
    let missing = dir.path().join("missing.csv");
    let r = run(&["map", "from-tracks", s(&missing), "--out", o]);
    assert_clean_failure(&r, &["missing.csv", "cannot read"]);
    // A non-finite coordinate.
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "t,track_id,x,y\n0,1,inf,2\n").unwrap();
    let r = run(&["map", "from-tracks", s(&bad), "--out", o]);
    assert_clean_failure(&r, &["bad.csv"]);
    // --out names a folder.
    let r = run(&["map", "from-tracks", s(&t), "--out", s(dir.path())]);
    assert_clean_failure(&r, &["--out"]);
    assert!(!out.exists());
    assert!(!dir.path().join("m.pgm").exists());
}
