//! End-to-end runs of `learn`, `import` and `model info|query|render`, and their bad-input
//! messages.

use std::path::{Path, PathBuf};

use person_search_core::grid::{GridGeometry, Occupancy, OccupancyGrid};
use person_search_core::model::{Pose, TrackPoint};
use person_search_io::logs::{write_poses, write_tracks};
use person_search_io::map::write_map;

use crate::util::{run, s, shared_data};

/// A 20 m × 10 m free room; the robot stands at (5.5, 5.5) from 08:00 for 600 s (10 Hz); a
/// person sits in the cell of (6.5, 5.5) four times for 5 s.
fn fixture(dir: &Path) -> (PathBuf, PathBuf, PathBuf) {
    let g = GridGeometry::new(200, 100, 0.1, [0.0, 0.0, 0.0]).unwrap();
    let map = OccupancyGrid::from_cells(g, vec![Occupancy::Free; g.len()]).unwrap();
    let map_yaml = write_map(dir, "room", &map).unwrap();
    let poses: Vec<Pose> = (0..=6000)
        .map(|k| Pose {
            t: 28_800.0 + f64::from(k) * 0.1,
            x: 5.5,
            y: 5.5,
            yaw: Some(0.0),
        })
        .collect();
    let mut tracks = Vec::new();
    for (n, start) in [100.0, 200.0, 300.0, 400.0].iter().enumerate() {
        for k in 0..=10 {
            tracks.push(TrackPoint {
                t: 28_800.0 + start + f64::from(k) * 0.5,
                track: n as u64,
                x: 6.5,
                y: 5.5,
            });
        }
    }
    let p = dir.join("poses.csv");
    let t = dir.join("tracks.csv");
    write_poses(&p, &poses).unwrap();
    write_tracks(&t, &tracks).unwrap();
    (map_yaml, p, t)
}

#[test]
fn learn_query_info_render() {
    let dir = tempfile::tempdir().unwrap();
    let (map, poses, tracks) = fixture(dir.path());
    let model = dir.path().join("model.json");
    let r = run(&[
        "learn",
        "--map",
        s(&map),
        "--tracks",
        s(&tracks),
        "--poses",
        s(&poses),
        "--out",
        s(&model),
        "--json",
    ]);
    assert_eq!(r.code, Some(0), "{r:?}");
    assert!(
        !r.stderr.contains("robot poses lie outside"),
        "{}",
        r.stderr
    );
    let summary: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    assert_eq!(summary["stats"]["counted_events"], 4);
    // Poses that jump off the map are learned from, with a warning that counts them.
    let text = std::fs::read_to_string(&poses).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    for line in lines.iter_mut().skip(1).take(3) {
        let t = line.split(',').next().unwrap().to_string();
        *line = format!("{t},-500,-500,0");
    }
    let jumped = dir.path().join("jumped.csv");
    std::fs::write(&jumped, lines.join("\n") + "\n").unwrap();
    let other = dir.path().join("other.json");
    let r = run(&[
        "learn",
        "--map",
        s(&map),
        "--tracks",
        s(&tracks),
        "--poses",
        s(&jumped),
        "--out",
        s(&other),
    ]);
    assert_eq!(r.code, Some(0), "{r:?}");
    assert!(
        r.stderr
            .contains("3 of 6001 robot poses lie outside the map"),
        "{}",
        r.stderr
    );
    assert_eq!(summary["grid"], serde_json::json!([20, 10]));
    // 600 s observed at 08:00: α = 1 + 4, β = 1 + 600.
    let r = run(&[
        "model",
        "query",
        s(&model),
        "--at",
        "6.9,5.1",
        "--time",
        "08:30",
        "--json",
    ]);
    assert_eq!(r.code, Some(0), "{r:?}");
    let q: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    assert_eq!(
        (q["bin"].as_u64(), q["alpha"].as_f64(), q["beta"].as_f64()),
        (Some(8), Some(5.0), Some(601.0))
    );
    assert_eq!(q["observed"], true);
    assert!((q["rate"].as_f64().unwrap() - 5.0 / 601.0).abs() < 1e-15);
    assert!((q["variance"].as_f64().unwrap() - 5.0 / 601.0 / 601.0).abs() < 1e-15);
    assert_eq!(q["cell"]["i"], 6);
    // Every bin when none is chosen; bin 9 was never observed.
    let r = run(&["model", "query", s(&model), "--at", "6.9,5.1", "--json"]);
    assert_eq!(r.code, Some(0), "{r:?}");
    let q: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    assert_eq!(q["bins"].as_array().unwrap().len(), 24);
    assert_eq!(q["bins"][9]["observed"], false);
    assert_eq!(q["bins"][9]["admissible_rate"], 0.0);
    // The found layer's chance of a find is shown only where it is observed (elsewhere the
    // planner expects nobody, whatever the prior would say).
    let f9 = &q["bins"][9]["found"];
    assert_eq!(f9["observed"], false, "{f9}");
    assert!(f9["p_found_60s"].is_null(), "{f9}");
    let mut searched = false;
    for b in q["bins"].as_array().unwrap() {
        let f = &b["found"];
        assert_eq!(
            f["observed"].as_bool(),
            Some(!f["p_found_60s"].is_null()),
            "{f}"
        );
        // The search hazards are the planner's: every heading has one when any heading of
        // the cell is observed (the others borrow the nearest), none otherwise.
        let rates = f["search_rates"].as_array().unwrap();
        let own = f["search_observed"].as_array().unwrap();
        assert_eq!((rates.len(), own.len()), (8, 8), "{f}");
        let any = own.iter().any(|o| o.as_bool() == Some(true));
        assert!(rates.iter().all(|r| r.is_null() != any), "{f}");
        searched |= any;
    }
    assert!(searched, "some bin has observed search headings");
    // Without --json: a table, one row per bin (bin 8: α = 5, β = 601 s, observed).
    let r = run(&["model", "query", s(&model), "--at", "6.9,5.1"]);
    assert_eq!(r.code, Some(0), "{r:?}");
    assert!(r.stdout.contains("cell (6, 5)"), "{}", r.stdout);
    let row8: Vec<&str> = r
        .stdout
        .lines()
        .find(|l| l.trim_start().starts_with("8 08:00"))
        .expect("a row for bin 8")
        .split_whitespace()
        .collect();
    assert_eq!(&row8[4..8], ["5.00", "601", "600", "yes"], "{}", r.stdout);
    let table_rows = r
        .stdout
        .lines()
        .filter(|l| {
            l.split_whitespace()
                .next()
                .is_some_and(|w| w.parse::<u32>().is_ok())
        })
        .count();
    assert_eq!(table_rows, 24, "{}", r.stdout);
    let r = run(&["model", "info", s(&model), "--json"]);
    assert_eq!(r.code, Some(0), "{r:?}");
    let info: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    assert_eq!(info["bins"], 24);
    // 81 cell centres lie within 5 m of a cell centre; one of them (row 10) is off the grid.
    assert_eq!(info["per_bin"][8]["observed_cells"], 80);
    let r = run(&["model", "info", s(&model)]);
    assert_eq!(r.code, Some(0), "{r:?}");
    assert!(r.stdout.contains("08:00"), "{}", r.stdout);
    let svg = dir.path().join("heat.svg");
    let r = run(&[
        "model",
        "render",
        s(&model),
        "--map",
        s(&map),
        "--bin",
        "8",
        "--out",
        s(&svg),
    ]);
    assert_eq!(r.code, Some(0), "{r:?}");
    let a = std::fs::read(&svg).unwrap();
    assert!(a.starts_with(b"<svg"));
    let r = run(&[
        "model",
        "render",
        s(&model),
        "--map",
        s(&map),
        "--out",
        s(&svg),
    ]);
    assert_eq!(r.code, Some(0), "{r:?}");
    assert_eq!(
        std::fs::read(&svg).unwrap(),
        a,
        "default bin = the most observed one; same bytes"
    );
}

#[test]
fn bad_input_gives_one_clear_message() {
    let dir = tempfile::tempdir().unwrap();
    let (map, poses, tracks) = fixture(dir.path());
    let model = dir.path().join("model.json");
    assert!(
        run(&[
            "learn",
            "--map",
            s(&map),
            "--tracks",
            s(&tracks),
            "--poses",
            s(&poses),
            "--out",
            s(&model)
        ])
        .code
            == Some(0)
    );
    let far = dir.path().join("far.csv");
    std::fs::write(&far, "t,track_id,x,y\n0,1,500,500\n1,1,500,500\n").unwrap();
    let unsorted = dir.path().join("unsorted.csv");
    std::fs::write(&unsorted, "t,track_id,x,y\n5,1,1,1\n4,1,1,1\n").unwrap();
    let corrupt = dir.path().join("corrupt.json");
    let text = std::fs::read_to_string(&model)
        .unwrap()
        .replacen("\"bins\": 24", "\"bins\": 23", 1);
    std::fs::write(&corrupt, text).unwrap();
    let m = s(&model);
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (
            vec![
                "learn",
                "--map",
                s(&map),
                "--tracks",
                s(&far),
                "--poses",
                s(&poses),
                "--out",
                "x.json",
            ],
            vec!["far.csv", "no track point lies on the map"],
        ),
        (
            vec![
                "learn",
                "--map",
                s(&map),
                "--tracks",
                s(&unsorted),
                "--static",
                "--out",
                "x.json",
            ],
            vec!["unsorted.csv: line 3", "sorted by time"],
        ),
        (
            vec![
                "learn",
                "--tracks",
                s(&tracks),
                "--poses",
                s(&poses),
                "--out",
                "x.json",
            ],
            vec!["--map is required with --poses"],
        ),
        (
            vec![
                "learn",
                "--map",
                s(&map),
                "--tracks",
                s(&tracks),
                "--poses",
                s(&poses),
                "--out",
                "x.json",
                "--bin-length",
                "0",
            ],
            vec!["bin_length"],
        ),
        (
            vec![
                "learn",
                "--map",
                s(&map),
                "--tracks",
                s(&tracks),
                "--poses",
                s(&poses),
                "--out",
                "x.json",
                "--start-time",
                "26:00",
            ],
            vec!["--start-time", "26:00"],
        ),
        (
            vec!["model", "query", m, "--at", "500,5"],
            vec!["outside the model's grid"],
        ),
        (vec!["model", "query", m, "--at", "5"], vec!["--at", "X,Y"]),
        (
            vec!["model", "query", m, "--at", "5,5", "--bin", "24"],
            vec!["--bin 24 is out of range", "0 to 23"],
        ),
        (
            vec!["model", "info", s(&corrupt)],
            vec!["corrupt.json", "time.bins", "is 23"],
        ),
        (
            vec!["model", "info", "/nonexistent/m.json"],
            vec!["/nonexistent/m.json", "cannot read"],
        ),
    ];
    for (k, (args, pieces)) in cases.iter().enumerate() {
        let r = run(args);
        assert_ne!(r.code, Some(0), "case {k} succeeded");
        assert_eq!(
            r.stderr.lines().count(),
            1,
            "case {k}: one line: {}",
            r.stderr
        );
        for p in pieces {
            assert!(r.stderr.contains(p), "case {k}: {:?} lacks {p:?}", r.stderr);
        }
    }
    assert!(!Path::new("x.json").exists());
}

#[test]
fn real_eth_import_then_learn() {
    let Some(data) = shared_data("real_eth_import_then_learn") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("eth");
    let scene = data.join("eth_ucy/eth");
    let r = run(&["import", "eth-ucy", s(&scene), "--out", s(&out)]);
    assert_eq!(r.code, Some(0), "{r:?}");
    assert!(
        r.stdout
            .contains("8908 points of 360 pedestrians, t = frame / 15 (inferred"),
        "{}",
        r.stdout
    );
    let model = dir.path().join("eth.json");
    let map = scene.join("map_world.yaml");
    let r = run(&[
        "learn",
        "--map",
        s(&map),
        "--tracks",
        s(&out.join("tracks.csv")),
        "--static",
        "--out",
        s(&model),
    ]);
    assert_eq!(r.code, Some(0), "{r:?}");
    let r = run(&["model", "info", s(&model), "--json"]);
    assert_eq!(r.code, Some(0), "{r:?}");
    let info: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    assert_eq!(info["per_bin"][0]["observed_cells"], 538);
    let atc = data.join("atc_copa_map");
    let r = run(&[
        "import",
        "atc-grid",
        s(&atc.join("grid_atc_50cm_60min_train_xy.csv")),
        "--map",
        s(&atc.join("atc_map_pgm.yaml")),
        "--out",
        s(&dir.path().join("atc")),
    ]);
    assert_eq!(r.code, Some(0), "{r:?}");
    assert!(
        r.stdout
            .contains("76456 rows, 280 x 120 cells of 0.5 m, 120 hourly bins"),
        "{}",
        r.stdout
    );
}
