//! The configuration file: `config` prints defaults that parse back; `learn` and `trials` read
//! their sections; command-line flags override the file.

use std::fmt::Write as _;

use person_search_io::model_file::read_model;

use crate::plan::small_world;
use crate::util::run;

#[test]
fn printed_defaults_are_a_valid_config() {
    let r = run(&["config"]);
    assert_eq!(r.code, Some(0), "{r:?}");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("c.toml");
    std::fs::write(&path, &r.stdout).unwrap();
    let c = person_search_sim::files::config::read_config(&path).unwrap();
    assert_eq!(c, person_search_sim::files::config::Config::default());
    for section in [
        "[map]",
        "[model]",
        "[learn]",
        "[planner]",
        "[planner.actions]",
        "[simulation]",
    ] {
        assert!(r.stdout.contains(section), "{section}");
    }
}

#[test]
fn learn_and_trials_read_the_file_and_flags_win() {
    let dir = tempfile::tempdir().unwrap();
    let (map, model) = small_world(dir.path());
    // Tracks of one person sitting at (15, 5) for a minute, seen by a fixed camera.
    let tracks = dir.path().join("tracks.csv");
    let mut csv = String::from("t,track_id,x,y\n");
    for k in 0..60 {
        let _ = writeln!(csv, "{}.0,1,15.0,5.0", 36_000 + k);
    }
    std::fs::write(&tracks, csv).unwrap();
    let cfg = dir.path().join("c.toml");
    std::fs::write(
        &cfg,
        "[model]\ncell_size = 2.0\nbin_length = 86400.0\n[simulation]\nsight = \"none\"\nmax_time = 600.0\n",
    )
    .unwrap();
    let learned = dir.path().join("m.json");
    let base = |extra: &[&'static str]| -> Vec<String> {
        let mut v: Vec<&str> = vec![
            "learn",
            "--map",
            map.to_str().unwrap(),
            "--tracks",
            tracks.to_str().unwrap(),
            "--static",
            "--out",
            learned.to_str().unwrap(),
            "--config",
            cfg.to_str().unwrap(),
        ];
        v.extend_from_slice(extra);
        v.into_iter().map(String::from).collect()
    };
    let argv = |v: &[String]| run(&v.iter().map(String::as_str).collect::<Vec<_>>());
    let r = argv(&base(&[]));
    assert_eq!(r.code, Some(0), "{r:?}");
    let (m, _) = read_model(&learned).unwrap();
    assert_eq!(m.geometry().resolution(), 2.0);
    assert_eq!(m.bins().count(), 1);
    let r = argv(&base(&["--cell-size", "0.5"]));
    assert_eq!(r.code, Some(0), "{r:?}");
    let (m, _) = read_model(&learned).unwrap();
    assert_eq!(m.geometry().resolution(), 0.5);
    // trials: [simulation] from the file, --max-time from the flag.
    let out = dir.path().join("t");
    let r = run(&[
        "trials",
        "--map",
        map.to_str().unwrap(),
        "--model",
        model.to_str().unwrap(),
        "--calibration",
        "--at",
        "5,5",
        "--runs",
        "2",
        "--strategies",
        "w",
        "--max-time",
        "900",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(r.code, Some(0), "{r:?}");
    let table: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("table.json")).unwrap()).unwrap();
    assert_eq!(table["simulation"]["sight"], "none");
    assert_eq!(table["simulation"]["max_time"], 900.0);
}
