//! `person-search trials` end to end: the four files and their consistency, determinism
//! whatever the thread count, every people source (model rates, calibration, replay, the demo
//! truth, a real dataset), bad input, and the executable trees' tick order checked in
//! BehaviorTree.CPP itself.

use std::fmt::Write as _;
use std::path::Path;

use person_search_core::execution::leaves::{LeafKind, SearchLeaf, executable_tree};
use person_search_core::execution::scripted::{Script, ScriptedRobot, traced};
use person_search_core::grid::Point;
use person_search_core::planner::{HelpContext, PlannerParams, Strategy};
use person_search_core::planning::PlanningSpace;
use person_search_core::runtime::Executor;
use person_search_io::bt_xml::{from_plan, write_tree};
use person_search_sbt::Tree;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::btcpp::{btcpp_available, compare_with_btcpp, status_name};
use crate::plan::small_world;
use crate::util::{assert_clean_failure, run, s, shared_data, small_floor, small_rates};

/// Reads runs.csv as (header, rows of fields).
fn read_runs(dir: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(dir.join("runs.csv")).unwrap();
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    (header, rows)
}

fn column(header: &[String], name: &str) -> usize {
    header.iter().position(|h| h == name).unwrap()
}

/// Checks the four files of a trials folder against each other; returns table.json.
fn check_outputs(dir: &Path, runs: usize, places: usize, strategies: usize) -> serde_json::Value {
    let (header, rows) = read_runs(dir);
    assert_eq!(rows.len(), runs * places * strategies);
    for r in &rows {
        assert_eq!(r.len(), header.len(), "{r:?}");
    }
    let table: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("table.json")).unwrap()).unwrap();
    assert_eq!(table["schema"], "person-search/trials/1");
    let table_rows = table["rows"].as_array().unwrap();
    assert_eq!(table_rows.len(), places * strategies);
    let (cp, cs, cok, ctr) = (
        column(&header, "place"),
        column(&header, "strategy"),
        column(&header, "success"),
        column(&header, "t_r"),
    );
    for tr in table_rows {
        let mine: Vec<&Vec<String>> = rows
            .iter()
            .filter(|r| r[cp] == tr["place"].as_str().unwrap() && r[cs] == tr["strategy"])
            .collect();
        assert_eq!(mine.len(), runs);
        assert_eq!(tr["trials"], runs);
        let ok: Vec<f64> = mine
            .iter()
            .filter(|r| r[cok] == "1")
            .map(|r| r[ctr].parse().unwrap())
            .collect();
        assert_eq!(tr["successes"], ok.len());
        let p = tr["p_success"].as_f64().unwrap();
        assert!((p - ok.len() as f64 / runs as f64).abs() < 1e-12);
        if ok.is_empty() {
            assert!(tr["t_r"].is_null());
        } else {
            let mean = ok.iter().sum::<f64>() / ok.len() as f64;
            // runs.csv rounds to milliseconds.
            assert!((tr["t_r"]["mean"].as_f64().unwrap() - mean).abs() < 1e-3);
        }
        let ends = &tr["ends"];
        let total: u64 = ["returned", "search-failed", "return-failed", "time-limit"]
            .iter()
            .map(|k| ends[k].as_u64().unwrap())
            .sum();
        assert_eq!(total as usize, runs);
    }
    let md = std::fs::read_to_string(dir.join("table.md")).unwrap();
    assert!(md.contains("| Place | Method | Trials | P |"), "{md}");
    assert_eq!(
        md.lines().filter(|l| l.starts_with("| ")).count(),
        2 * (1 + places * strategies)
    );
    let svg = std::fs::read_to_string(dir.join("time.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    table
}

#[test]
fn trials_with_model_people_write_consistent_deterministic_files() {
    let tmp = tempfile::tempdir().unwrap();
    let (map, model) = small_world(tmp.path());
    let go = |threads: &str, out: &Path| {
        run(&[
            "trials",
            "--map",
            s(&map),
            "--model",
            s(&model),
            "--truth",
            s(&model),
            "--at",
            "3,3",
            "--at",
            "busy=15,6",
            "--runs",
            "4",
            "--strategies",
            "psbt,nw,w",
            "--seed",
            "2",
            "--threads",
            threads,
            "--out",
            s(out),
        ])
    };
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    let r = go("1", &a);
    assert_eq!(r.code, Some(0), "{r:?}");
    assert!(r.stdout.contains("24 runs in"), "{}", r.stdout);
    // Piped: no progress bar.
    assert!(r.stderr.is_empty(), "{}", r.stderr);
    let table = check_outputs(&a, 4, 2, 3);
    assert_eq!(table["people"], "model");
    assert_eq!(table["places"][0]["name"], "3;3");
    assert_eq!(table["places"][1]["name"], "busy");
    // The model was observed in bin 9 only: every run starts between 09:00 and 10:00.
    let (header, rows) = read_runs(&a);
    let bin = column(&header, "bin");
    assert!(rows.iter().all(|r| r[bin] == "9"));
    let r = go("2", &b);
    assert_eq!(r.code, Some(0), "{r:?}");
    for f in ["runs.csv", "table.json", "table.md", "time.svg"] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f} differs between 1 and 2 threads"
        );
    }
}

#[test]
fn trials_with_calibration_people_and_a_replayed_log() {
    let tmp = tempfile::tempdir().unwrap();
    let (map, model) = small_world(tmp.path());
    let out = tmp.path().join("cal");
    let r = run(&[
        "trials",
        "--map",
        s(&map),
        "--model",
        s(&model),
        "--calibration",
        "--at",
        "15,6",
        "--runs",
        "5",
        "--strategies",
        "w,gm",
        "--bin",
        "9",
        "--out",
        s(&out),
    ]);
    assert_eq!(r.code, Some(0), "{r:?}");
    let table = check_outputs(&out, 5, 1, 2);
    assert_eq!(table["people"], "calibration");
    // A log of people standing 1.5 m from the help location in turns (60 s each, 60 s apart),
    // replayed from its start: waiting there finds the first one 3 s after the start.
    let log = tmp.path().join("log.csv");
    let mut text = String::from("t,track_id,x,y\n");
    for k in 0..10 {
        let t0 = 1000.0 + 120.0 * f64::from(k);
        let _ = write!(text, "{t0},{k},16.5,6\n{},{k},16.5,6\n", t0 + 60.0);
    }
    std::fs::write(&log, text).unwrap();
    let out = tmp.path().join("replay");
    let r = run(&[
        "trials",
        "--map",
        s(&map),
        "--model",
        s(&model),
        "--replay",
        s(&log),
        "--replay-offset",
        "0",
        "--bin",
        "9",
        "--at",
        "15,6",
        "--runs",
        "3",
        "--strategies",
        "w",
        "--out",
        s(&out),
    ]);
    assert_eq!(r.code, Some(0), "{r:?}");
    let table = check_outputs(&out, 3, 1, 1);
    assert_eq!(table["people"], "replay");
    let (header, rows) = read_runs(&out);
    for row in &rows {
        assert_eq!(row[column(&header, "start_s")], "1000");
        assert_eq!(row[column(&header, "found_by")], "W_P0");
        let found: f64 = row[column(&header, "found_after")].parse().unwrap();
        assert!((found - 3.0).abs() < 0.11, "{found}");
        // Found at the help location: the return takes no time.
        let tr: f64 = row[column(&header, "t_r")].parse().unwrap();
        assert!((tr - found).abs() < 0.11, "{tr}");
    }
}

#[test]
fn trials_refuse_bad_input_without_writing_anything() {
    let tmp = tempfile::tempdir().unwrap();
    let (map, model) = small_world(tmp.path());
    let out = tmp.path().join("out");
    let bad_model = tmp.path().join("bad_model.json");
    std::fs::write(
        &bad_model,
        "{\"schema\": \"person-search/model/1\", \"grid\": 3}",
    )
    .unwrap();
    let other = tmp.path().join("other.json");
    std::fs::write(&other, "{\"schema\": \"something/else\"}").unwrap();
    let off_map = tmp.path().join("off.csv");
    std::fs::write(&off_map, "t,track_id,x,y\n0,1,100,100\n1,1,101,100\n").unwrap();
    let strict = tmp.path().join("strict.toml");
    std::fs::write(&strict, "[planner]\nmax_snap = 0.0\n").unwrap();
    let missing = tmp.path().join("missing.yaml");
    let base = |extra: &[&str]| -> Vec<String> {
        let mut v: Vec<String> = ["trials", "--out", s(&out)]
            .iter()
            .map(ToString::to_string)
            .collect();
        v.extend(extra.iter().map(ToString::to_string));
        v
    };
    let m = s(&map);
    let md = s(&model);
    let cases: Vec<(Vec<String>, Vec<&str>)> = vec![
        (
            base(&[
                "--map",
                s(&missing),
                "--model",
                md,
                "--calibration",
                "--at",
                "3,3",
            ]),
            vec!["missing.yaml"],
        ),
        (
            base(&[
                "--map",
                m,
                "--model",
                s(&bad_model),
                "--calibration",
                "--at",
                "3,3",
            ]),
            vec!["bad_model.json"],
        ),
        (
            base(&[
                "--map",
                m,
                "--model",
                md,
                "--truth",
                s(&other),
                "--at",
                "3,3",
            ]),
            vec!["other.json", "--truth expects"],
        ),
        (
            base(&[
                "--map",
                m,
                "--model",
                md,
                "--truth",
                s(&missing),
                "--at",
                "3,3",
            ]),
            vec!["missing.yaml", "cannot read"],
        ),
        (
            base(&[
                "--map",
                m,
                "--model",
                md,
                "--replay",
                s(&off_map),
                "--at",
                "3,3",
            ]),
            vec!["--replay", "off.csv", "none of the 2 track points"],
        ),
        (
            base(&[
                "--map",
                m,
                "--model",
                md,
                "--calibration",
                "--at",
                "10,8",
                "--config",
                s(&strict),
            ]),
            vec!["10;8: help location (10.000, 8.000)", "not in free space"],
        ),
        (
            base(&["--map", m, "--model", md, "--calibration", "--at", "40,3"]),
            vec!["40;3: help location (40.000, 3.000)", "outside the map"],
        ),
        (
            base(&[
                "--map",
                m,
                "--model",
                md,
                "--calibration",
                "--at",
                "3,3",
                "--runs",
                "0",
            ]),
            vec!["--runs 0"],
        ),
        (
            base(&[
                "--map",
                m,
                "--model",
                md,
                "--calibration",
                "--at",
                "3,3",
                "--strategies",
                "psbt,xx",
            ]),
            vec!["unknown strategy \"xx\""],
        ),
        (
            base(&["--map", m, "--model", md, "--calibration", "--at", "3;3"]),
            vec!["--at \"3;3\""],
        ),
        (
            base(&[
                "--map",
                m,
                "--model",
                md,
                "--calibration",
                "--at",
                "3,3",
                "--dt",
                "0.5",
            ]),
            vec!["--dt", "(0, 0.1]"],
        ),
        (
            base(&[
                "--map",
                m,
                "--model",
                md,
                "--calibration",
                "--at",
                "3,3",
                "--sight",
                "x",
            ]),
            vec!["--sight \"x\""],
        ),
        (
            base(&[
                "--map",
                m,
                "--model",
                md,
                "--calibration",
                "--at",
                "3,3",
                "--bin",
                "30",
            ]),
            vec!["--bin 30"],
        ),
        (
            base(&["--map", m, "--model", md, "--at", "3,3"]),
            vec!["--truth", "--replay", "--calibration"],
        ),
        (
            base(&[
                "--map",
                m,
                "--model",
                md,
                "--calibration",
                "--replay",
                s(&off_map),
                "--at",
                "3,3",
            ]),
            vec!["cannot be used with"],
        ),
    ];
    for (args, parts) in &cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let r = run(&args);
        assert_clean_failure(&r, parts);
        assert!(!out.exists(), "{args:?} created the output folder");
    }
}

#[test]
fn trials_on_the_demo_world() {
    let tmp = tempfile::tempdir().unwrap();
    let w = tmp.path().join("w");
    let r = run(&[
        "world",
        "demo",
        "--days",
        "1",
        "--rate-days",
        "0",
        "--out",
        s(&w),
    ]);
    assert_eq!(r.code, Some(0), "{r:?}");
    let model = tmp.path().join("model.json");
    let r = run(&[
        "learn",
        "--map",
        s(&w.join("map.yaml")),
        "--tracks",
        s(&w.join("tracks.csv")),
        "--poses",
        s(&w.join("poses.csv")),
        "--out",
        s(&model),
    ]);
    assert_eq!(r.code, Some(0), "{r:?}");
    let out = tmp.path().join("trials");
    let r = run(&[
        "trials",
        "--map",
        s(&w.join("map.yaml")),
        "--model",
        s(&model),
        "--truth",
        s(&w.join("truth.json")),
        "--places",
        s(&w.join("places.json")),
        "--at",
        "stor",
        "--at",
        "cafe",
        "--time",
        "12:30",
        "--runs",
        "2",
        "--strategies",
        "psbt,gm,nw",
        "--out",
        s(&out),
    ]);
    assert_eq!(r.code, Some(0), "{r:?}");
    let table = check_outputs(&out, 2, 2, 3);
    assert_eq!(table["people"], "truth");
    assert_eq!(table["places"][0]["name"], "stor");
    let (header, rows) = read_runs(&out);
    assert!(rows.iter().all(|r| r[column(&header, "bin")] == "12"));
    // A bare name needs --places, and must be in it.
    let r = run(&[
        "trials",
        "--map",
        s(&w.join("map.yaml")),
        "--model",
        s(&model),
        "--calibration",
        "--places",
        s(&w.join("places.json")),
        "--at",
        "kitchen",
        "--out",
        s(&tmp.path().join("x")),
    ]);
    assert_clean_failure(&r, &["--at \"kitchen\"", "no such place", "stor"]);
}

#[test]
fn trials_replay_the_eth_dataset_on_its_map() {
    let Some(data) = shared_data("trials_replay_the_eth_dataset_on_its_map") else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let scene = data.join("eth_ucy/eth");
    let map = scene.join("map_world.yaml");
    let r = run(&["import", "eth-ucy", s(&scene), "--out", s(tmp.path())]);
    assert_eq!(r.code, Some(0), "{r:?}");
    let tracks = tmp.path().join("tracks.csv");
    let model = tmp.path().join("model.json");
    let r = run(&[
        "learn",
        "--map",
        s(&map),
        "--tracks",
        s(&tracks),
        "--static",
        "--out",
        s(&model),
    ]);
    assert_eq!(r.code, Some(0), "{r:?}");
    let out = tmp.path().join("trials");
    let r = run(&[
        "trials",
        "--map",
        s(&map),
        "--model",
        s(&model),
        "--replay",
        s(&tracks),
        "--at",
        "entrance=5,5",
        "--runs",
        "6",
        "--strategies",
        "psbt,gm,w,nw",
        "--out",
        s(&out),
    ]);
    assert_eq!(r.code, Some(0), "{r:?}");
    let table = check_outputs(&out, 6, 1, 4);
    assert_eq!(table["people"], "replay");
    // Real pedestrians are found: the proactive strategies succeed in some runs.
    let found: u64 = table["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["successes"].as_u64().unwrap())
        .sum();
    assert!(found > 0, "{table}");
    // Start times are log times within the recording (52 s … 825 s).
    let (header, rows) = read_runs(&out);
    for row in &rows {
        let t: f64 = row[column(&header, "start_s")].parse().unwrap();
        assert!((52.0..=826.0).contains(&t), "{t}");
    }
}

// ---------------------------------------------------------------------------------------------
// BehaviorTree.CPP: the executable trees, acting through a scripted robot, tick like the
// exported XML in BehaviorTree.CPP with the same scripted leaf outcomes.

#[test]
fn executable_trees_tick_like_behaviortree_cpp() {
    if !btcpp_available() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let space = PlanningSpace::new(&small_floor(), 0.3).unwrap();
    let rates = small_rates();
    let params = PlannerParams::default();
    let mut rng = ChaCha8Rng::seed_from_u64(88);
    let mut cases = Vec::new();
    let mut expected = Vec::new();
    for (k, help) in [Point::new(2.0, 2.0), Point::new(12.0, 3.0)]
        .into_iter()
        .enumerate()
    {
        let ctx = HelpContext::new(&space, &rates, help, &params).unwrap();
        for strategy in [Strategy::Psbt, Strategy::Rnd, Strategy::Gm, Strategy::W] {
            let plan = ctx.plan(strategy, 5).unwrap();
            let tree: Tree<SearchLeaf> = executable_tree(&plan);
            let names: Vec<(String, LeafKind)> = tree
                .leaves()
                .into_iter()
                .map(|l| (l.name().to_string(), l.kind()))
                .collect();
            let path = tmp.path().join(format!("t{k}_{}.xml", strategy.id()));
            std::fs::write(&path, write_tree(&from_plan(&plan), None)).unwrap();
            for _ in 0..5 {
                let scripts: Vec<(String, LeafKind, Script)> = names
                    .iter()
                    .map(|(n, kind)| (n.clone(), *kind, Script::random(&mut rng, 0.35)))
                    .collect();
                let script_of = |name: &str| {
                    scripts
                        .iter()
                        .find(|(n, _, _)| n == name)
                        .map(|s| s.2)
                        .unwrap()
                };
                let mut ex = Executor::new(traced(&tree, script_of));
                let mut robot = ScriptedRobot::new(scripts.clone());
                let status = ex.run(&mut robot, 1000, ScriptedRobot::advance);
                expected.push((status, ex.ticks(), robot.trace.clone()));
                cases.push(serde_json::json!({
                    "xml": path,
                    "max_ticks": 1000,
                    "scripts": scripts.iter().map(|(n, _, sc)| {
                        (n.clone(), serde_json::json!(sc.statuses().iter().map(|x| status_name(*x)).collect::<Vec<_>>()))
                    }).collect::<serde_json::Map<_, _>>(),
                }));
            }
        }
    }
    assert_eq!(cases.len(), 40);
    // These trees come from the same exporter as the conformance test's, whose TreeNodesModel
    // checks cover them; here the point is the leaves acting through a robot.
    compare_with_btcpp(tmp.path(), &cases, &expected, false);
}
