//! `person-search plan` end to end: the three files, their consistency, determinism, and every
//! bad input.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use person_search_core::grid::GridGeometry;
use person_search_core::model::{ModelParams, PeopleModel};
use person_search_io::bt_xml::{XmlNode, read_tree};
use person_search_io::map::write_map;
use person_search_io::model_file::{ModelMeta, write_model};

use crate::util::{assert_clean_failure, run, small_floor, small_rate};

/// A 20 m × 10 m floor at 0.1 m (wall with a door at x = 10) and a model learned "by hand":
/// busy on the right, quiet on the left, observed everywhere for an hour in bin 9.
pub fn small_world(dir: &Path) -> (PathBuf, PathBuf) {
    let grid = small_floor();
    let map = write_map(dir, "map", &grid).unwrap();
    let mut model = PeopleModel::over_map(&grid, &ModelParams::default()).unwrap();
    for cell in 0..model.cell_count() {
        let c = model.geometry().index_centre(cell);
        let rate = small_rate(c.x);
        model.observe(cell, 9, 3600.0, (rate * 3600.0).round());
    }
    let model_path = dir.join("model.json");
    write_model(
        &model_path,
        &model,
        &ModelMeta {
            source: "test".into(),
            learning: None,
        },
    )
    .unwrap();
    (map, model_path)
}

fn leaf_names(n: &XmlNode, out: &mut Vec<String>) {
    match n {
        XmlNode::Sequence { children, .. } | XmlNode::Fallback { children, .. } => {
            for c in children {
                leaf_names(c, out);
            }
        }
        XmlNode::Action { name, .. } => out.push(name.clone().unwrap()),
    }
}

fn plan_args<'a>(map: &'a str, model: &'a str, out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec!["plan", "--map", map, "--model", model, "--out", out];
    v.extend_from_slice(extra);
    v
}

#[test]
fn plan_writes_consistent_files() {
    let dir = tempfile::tempdir().unwrap();
    let (map, model) = small_world(dir.path());
    let out = dir.path().join("out");
    let (m, mo, o) = (
        map.to_str().unwrap(),
        model.to_str().unwrap(),
        out.to_str().unwrap(),
    );
    let r = run(&plan_args(
        m,
        mo,
        o,
        &["--at", "2.5,2.5", "--bin", "9", "--seed", "3"],
    ));
    assert_eq!(r.code, Some(0), "{r:?}");
    assert!(r.stdout.contains("candidates"), "{}", r.stdout);
    let xml = std::fs::read_to_string(out.join("tree.xml")).unwrap();
    let tree = read_tree(&xml).unwrap();
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("plan.json")).unwrap()).unwrap();
    let svg = std::fs::read_to_string(out.join("plan.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    assert_eq!(plan["schema"], "person-search/plan/1");
    assert_eq!(plan["strategy"], "psbt");
    assert_eq!(plan["time_bin"], 9);
    let places = plan["places"].as_array().unwrap().len();
    assert!(places >= 2);
    assert_eq!(
        plan["candidates"].as_u64().unwrap(),
        2 * 3u64.pow(places as u32 - 1) - 1
    );
    // The XML and the JSON tree name the same leaves in the same order.
    let mut xml_names = Vec::new();
    leaf_names(&tree.root, &mut xml_names);
    let fb = plan["tree"]["children"][0]["children"].as_array().unwrap();
    let mut json_names: Vec<String> = fb
        .iter()
        .map(|l| l["name"].as_str().unwrap().to_string())
        .collect();
    json_names.push(
        plan["tree"]["children"][1]["name"]
            .as_str()
            .unwrap()
            .to_string(),
    );
    assert_eq!(xml_names, json_names);
    // Predictions: 201 points, probabilities, monotone, p_s(t_max) as stated.
    for key in ["prediction", "exact"] {
        let p = &plan[key];
        let ps: Vec<f64> = p["p_success"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert_eq!(ps.len(), 201, "{key}");
        assert!(ps.windows(2).all(|w| w[1] >= w[0] - 1e-12), "{key}");
        assert!(ps.iter().all(|&x| (0.0..=1.0).contains(&x)), "{key}");
        assert_eq!(p["p_success_at_t_max"].as_f64().unwrap(), ps[200]);
    }
    assert_eq!(plan["prediction"]["engine"], "dtmc");
    assert_eq!(plan["exact"]["engine"], "schedule");
    // `analyze` on the plan's tree reproduces the dtmc prediction (routes honoured).
    let tree_file = dir.path().join("tree.json");
    std::fs::write(&tree_file, serde_json::to_vec(&plan["tree"]).unwrap()).unwrap();
    let a = run(&["analyze", tree_file.to_str().unwrap(), "--json"]);
    assert_eq!(a.code, Some(0), "{a:?}");
    let av: serde_json::Value = serde_json::from_str(&a.stdout).unwrap();
    let got = av["engine"]["p_success_at_t_max"].as_f64().unwrap();
    let want = plan["prediction"]["p_success_at_t_max"].as_f64().unwrap();
    assert!((got - want).abs() < 1e-12, "{got} vs {want}");
    let mtts = av["root"]["mtts"].as_f64().unwrap();
    let want = plan["prediction"]["mean_time_to_success"].as_f64().unwrap();
    assert!((mtts - want).abs() < 1e-9, "{mtts} vs {want}");
}

#[test]
fn plan_is_deterministic_except_timings() {
    let dir = tempfile::tempdir().unwrap();
    let (map, model) = small_world(dir.path());
    let mut outputs = Vec::new();
    for k in 0..2 {
        let out = dir.path().join(format!("out{k}"));
        let r = run(&plan_args(
            map.to_str().unwrap(),
            model.to_str().unwrap(),
            out.to_str().unwrap(),
            &["--at", "3,7", "--seed", "9", "--strategy", "psbt-exact"],
        ));
        assert_eq!(r.code, Some(0), "{r:?}");
        let mut plan: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("plan.json")).unwrap()).unwrap();
        plan.as_object_mut().unwrap().remove("timings_ms");
        outputs.push((
            std::fs::read(out.join("tree.xml")).unwrap(),
            std::fs::read(out.join("plan.svg")).unwrap(),
            plan,
        ));
    }
    assert_eq!(outputs[0], outputs[1]);
}

#[test]
fn every_strategy_plans() {
    let dir = tempfile::tempdir().unwrap();
    let (map, model) = small_world(dir.path());
    for s in ["psbt", "psbt-exact", "gm", "gc", "rnd", "w", "nw"] {
        let out = dir.path().join(s);
        let r = run(&plan_args(
            map.to_str().unwrap(),
            model.to_str().unwrap(),
            out.to_str().unwrap(),
            &["--at", "5,5", "--strategy", s],
        ));
        assert_eq!(r.code, Some(0), "{s}: {r:?}");
        let plan: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("plan.json")).unwrap()).unwrap();
        assert_eq!(plan["strategy"], s);
    }
}

#[test]
fn bad_plan_inputs_fail_cleanly_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let (map, model) = small_world(dir.path());
    let (m, mo) = (map.to_str().unwrap(), model.to_str().unwrap());
    // A model over a different (smaller) area: does not cover the map.
    let small = GridGeometry::new(5, 5, 1.0, [0.0; 3]).unwrap();
    let tiny = PeopleModel::new(small, &ModelParams::default()).unwrap();
    let tiny_path = dir.path().join("tiny.json");
    write_model(
        &tiny_path,
        &tiny,
        &ModelMeta {
            source: "test".into(),
            learning: None,
        },
    )
    .unwrap();
    let strict = dir.path().join("strict.toml");
    std::fs::write(&strict, "[planner]\nmax_snap = 0.1\n").unwrap();
    let bad_config = dir.path().join("bad.toml");
    std::fs::write(&bad_config, "[planner]\nplaces = \"many\"\n").unwrap();
    let cases: Vec<(Vec<String>, Vec<&str>)> = vec![
        (
            vec![
                "--at".into(),
                "10,2".into(),
                "--config".into(),
                strict.display().to_string(),
            ],
            vec!["help location", "not in free space"],
        ),
        (
            vec!["--at".into(), "50,2".into()],
            vec!["help location", "outside the map"],
        ),
        (vec!["--at".into(), "2;2".into()], vec!["--at", "X,Y"]),
        (
            vec![
                "--at".into(),
                "2,2".into(),
                "--strategy".into(),
                "best".into(),
            ],
            vec!["--strategy", "psbt-exact"],
        ),
        (
            vec!["--at".into(), "2,2".into(), "--bin".into(), "30".into()],
            vec!["--bin 30"],
        ),
        (
            vec!["--at".into(), "2,2".into(), "--time".into(), "25:99".into()],
            vec!["25:99"],
        ),
        (
            vec!["--at".into(), "2,2".into(), "--places".into(), "40".into()],
            vec!["places"],
        ),
        (
            vec!["--at".into(), "2,2".into(), "--t-max".into(), "-5".into()],
            vec!["t_max"],
        ),
        (
            vec![
                "--at".into(),
                "2,2".into(),
                "--config".into(),
                bad_config.display().to_string(),
            ],
            vec!["bad.toml", "places"],
        ),
        (
            vec![
                "--at".into(),
                "2,2".into(),
                "--config".into(),
                "/nonexistent/c.toml".into(),
            ],
            vec!["/nonexistent/c.toml"],
        ),
    ];
    for (k, (extra, parts)) in cases.iter().enumerate() {
        let out = dir.path().join(format!("out{k}"));
        let o = out.to_str().unwrap();
        let extra: Vec<&str> = extra.iter().map(String::as_str).collect();
        let r = run(&plan_args(m, mo, o, &extra));
        assert_clean_failure(&r, parts);
        assert!(!out.exists(), "case {k} created {o}");
    }
    // Missing or wrong files.
    let out = dir.path().join("outx");
    let o = out.to_str().unwrap();
    let r = run(&plan_args("/nonexistent/m.yaml", mo, o, &["--at", "2,2"]));
    assert_clean_failure(&r, &["/nonexistent/m.yaml"]);
    let r = run(&plan_args(
        m,
        "/nonexistent/model.json",
        o,
        &["--at", "2,2"],
    ));
    assert_clean_failure(&r, &["/nonexistent/model.json"]);
    let r = run(&plan_args(
        m,
        tiny_path.to_str().unwrap(),
        o,
        &["--at", "2,2"],
    ));
    assert_clean_failure(&r, &["does not cover the map"]);
    assert!(!out.exists());
}

/// The parts of a plan.json that describe the plan (no timings or parameters), with every
/// 20th point of the curves, as stored in `tests/data/occurrence_plans_v0_1.json`.
fn plan_digest(plan: &serde_json::Value) -> serde_json::Value {
    let mut out = serde_json::Map::new();
    for k in [
        "strategy",
        "help_location",
        "places",
        "order",
        "tree",
        "candidates",
        "warnings",
    ] {
        out.insert(k.into(), plan[k].clone());
    }
    for k in ["prediction", "exact"] {
        let thinned: serde_json::Map<String, serde_json::Value> = plan[k]
            .as_object()
            .unwrap()
            .iter()
            .map(|(kk, v)| {
                let v = match v.as_array() {
                    Some(a) => serde_json::Value::Array(a.iter().step_by(20).cloned().collect()),
                    None => v.clone(),
                };
                (kk.clone(), v)
            })
            .collect();
        out.insert(k.into(), serde_json::Value::Object(thinned));
    }
    serde_json::Value::Object(out)
}

/// `--rates occurrence` (and `auto` on a model without the found-person layer) plans exactly
/// as version 0.1 did before the layer existed: the stored plans were made by that version
/// from the same map and model, for every strategy at two help locations.
#[test]
fn occurrence_rates_reproduce_the_plans_made_before_the_found_layer() {
    let golden: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/occurrence_plans_v0_1.json"),
        )
        .unwrap(),
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let (map, model) = small_world(dir.path());
    let mut compared = 0;
    for (at, tag) in [("3,5", "3_5"), ("14,2", "14_2")] {
        for s in ["psbt", "psbt-exact", "gm", "gc", "rnd", "w", "nw"] {
            for rates in ["occurrence", "auto"] {
                let out = dir.path().join(format!("{s}_{tag}_{rates}"));
                let r = run(&[
                    "plan",
                    "--map",
                    map.to_str().unwrap(),
                    "--model",
                    model.to_str().unwrap(),
                    "--at",
                    at,
                    "--strategy",
                    s,
                    "--bin",
                    "9",
                    "--rates",
                    rates,
                    "--out",
                    out.to_str().unwrap(),
                ]);
                assert_eq!(r.code, Some(0), "{s} at {at}: {}", r.stderr);
                let plan: serde_json::Value =
                    serde_json::from_str(&std::fs::read_to_string(out.join("plan.json")).unwrap())
                        .unwrap();
                assert_eq!(
                    plan_digest(&plan),
                    golden[format!("{s}_{tag}")],
                    "{s} at {at} with --rates {rates}"
                );
                compared += 1;
            }
        }
    }
    assert_eq!(compared, 28);
}

/// The found-person layer's bad inputs: `--rates found` with a model without the layer, an
/// unknown `--rates`, and `learn` with τ ≤ 0, r ≤ 0 or a negative exposure threshold: one
/// `error:` line naming the file or flag, nothing written.
#[test]
fn found_layer_bad_inputs_fail_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let (map, model) = small_world(dir.path());
    let (m, mo) = (map.to_str().unwrap(), model.to_str().unwrap());
    let out = dir.path().join("out");
    let o = out.to_str().unwrap();
    let r = run(&plan_args(m, mo, o, &["--at", "3,5", "--rates", "found"]));
    assert_clean_failure(&r, &[mo, "no found-person layer", "--rates occurrence"]);
    let r = run(&plan_args(
        m,
        mo,
        o,
        &["--at", "3,5", "--rates", "sometimes"],
    ));
    assert_clean_failure(
        &r,
        &[
            "--rates",
            "sometimes",
            "possible values: auto, found, occurrence",
        ],
    );
    assert!(!out.exists());
    // learn: a short track log over the floor.
    let tracks = dir.path().join("tracks.csv");
    let mut text = String::from("t,track_id,x,y\n");
    for k in 0..50 {
        let _ = writeln!(
            text,
            "{},1,{},5",
            f64::from(k) * 0.2,
            12.0 + 0.02 * f64::from(k)
        );
    }
    std::fs::write(&tracks, text).unwrap();
    let learned = dir.path().join("learned.json");
    for (flag, value, pieces) in [
        (
            "--confirm-time",
            "0",
            vec!["--confirm-time", "confirm_time", "positive"],
        ),
        ("--confirm-time", "nan", vec!["--confirm-time"]),
        (
            "--detection-radius",
            "-2",
            vec!["--detection-radius", "positive"],
        ),
        ("--min-exposure", "-1", vec!["--min-exposure", ">= 0"]),
    ] {
        let r = run(&[
            "learn",
            "--map",
            m,
            "--tracks",
            tracks.to_str().unwrap(),
            "--static",
            flag,
            value,
            "--out",
            learned.to_str().unwrap(),
        ]);
        assert_clean_failure(&r, &pieces);
        assert!(!learned.exists(), "{flag} {value}");
    }
    // The same log learns, with the layer, and plans on it by default.
    let r = run(&[
        "learn",
        "--map",
        m,
        "--tracks",
        tracks.to_str().unwrap(),
        "--static",
        "--out",
        learned.to_str().unwrap(),
    ]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(r.stdout.contains("found:"), "{}", r.stdout);
    let text = std::fs::read_to_string(&learned).unwrap();
    assert!(text.contains("\"found\": {"));
}

/// psbt-opt: a plan with each objective records it in plan.json's `optimiser` (absent from
/// the other strategies' plans); bad `--objective` / `--deadline` fail with one line naming
/// the flag, and a bad `[planner] objective` names the key.
#[test]
fn psbt_opt_plans_record_their_objective_and_bad_objectives_fail_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let (map, model) = small_world(dir.path());
    let (m, mo) = (map.to_str().unwrap(), model.to_str().unwrap());
    for (objective, deadline) in [
        ("time", None),
        ("p-success", None),
        ("deadline", Some("60")),
    ] {
        let out = dir.path().join(format!("opt_{objective}"));
        let o = out.to_str().unwrap();
        let mut extra = vec![
            "--at",
            "3,5",
            "--strategy",
            "psbt-opt",
            "--objective",
            objective,
        ];
        if let Some(d) = deadline {
            extra.extend(["--deadline", d]);
        }
        let r = run(&plan_args(m, mo, o, &extra));
        assert_eq!(r.code, Some(0), "{objective}: {}", r.stderr);
        let plan: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("plan.json")).unwrap()).unwrap();
        assert_eq!(plan["strategy"], "psbt-opt");
        let opt = &plan["optimiser"];
        assert_eq!(opt["objective"], objective);
        assert_eq!(
            opt["deadline"],
            deadline.map_or(200.0, |d| d.parse().unwrap())
        );
        assert_eq!(opt["budget"], 3000);
        assert!(opt["trees_scored"].as_u64().unwrap() >= 1);
        assert!(opt["improvement"].as_f64().unwrap() >= -1e-9, "{opt}");
    }
    let out = dir.path().join("psbt");
    let r = run(&plan_args(m, mo, out.to_str().unwrap(), &["--at", "3,5"]));
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("plan.json")).unwrap()).unwrap();
    assert!(plan.get("optimiser").is_none());
    let out = dir.path().join("bad");
    let o = out.to_str().unwrap();
    let r = run(&plan_args(
        m,
        mo,
        o,
        &["--at", "3,5", "--objective", "fast"],
    ));
    assert_clean_failure(
        &r,
        &[
            "--objective",
            "fast",
            "possible values: time, p-success, deadline",
        ],
    );
    let r = run(&plan_args(m, mo, o, &["--at", "3,5", "--deadline", "300"]));
    assert_clean_failure(&r, &["--deadline", "300"]);
    let r = run(&plan_args(m, mo, o, &["--at", "3,5", "--deadline", "-1"]));
    assert_clean_failure(&r, &["--deadline", "-1"]);
    let config = dir.path().join("c.toml");
    std::fs::write(&config, "[planner]\nobjective = \"fast\"\n").unwrap();
    let r = run(&plan_args(
        m,
        mo,
        o,
        &["--at", "3,5", "--config", config.to_str().unwrap()],
    ));
    assert_clean_failure(&r, &["objective"]);
    assert!(!out.exists());
}
