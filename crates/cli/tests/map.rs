//! `person-search map info`.

use crate::util::{assert_clean_failure, io_fixtures, run, shared_data};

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
