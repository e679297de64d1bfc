//! `person-search demo --quick` end to end: every output exists, parses, and agrees with the
//! others (the page shows what the files say).

use std::path::Path;

use person_search_io::bt_xml::read_tree;
use person_search_io::logs::{read_poses, read_tracks};
use person_search_io::map::load_map;
use person_search_io::model_file::read_model;

use crate::util::run;

fn json(path: &Path) -> serde_json::Value {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_slice(&bytes).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn quick_demo_writes_a_consistent_report() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    let r = run(&["demo", "--quick", "--out", out.to_str().unwrap()]);
    assert_eq!(r.code, Some(0), "{r:?}");
    assert!(r.stdout.contains("index.html"), "{}", r.stdout);

    // The world: the files a user would bring.
    let map = load_map(&out.join("world/map.yaml")).unwrap();
    assert_eq!(
        (map.grid.geometry().width(), map.grid.geometry().height()),
        (1000, 500)
    );
    let poses = read_poses(&out.join("world/poses.csv")).unwrap();
    let tracks = read_tracks(&out.join("world/tracks.csv")).unwrap();
    let report = json(&out.join("demo.json"));
    assert_eq!(report["schema"], "person-search/demo/1");
    assert_eq!(report["world"]["poses"], poses.len());
    assert_eq!(report["world"]["track_rows"], tracks.len());
    let places = json(&out.join("world/places.json"));
    assert!(
        places
            .as_array()
            .unwrap()
            .iter()
            .any(|p| p["name"] == "stor")
    );

    // Models.
    let (hourly, _) = read_model(&out.join("model/model.json")).unwrap();
    let (day, _) = read_model(&out.join("model/model_day.json")).unwrap();
    assert_eq!(hourly.bins().count(), 24);
    assert_eq!(day.bins().count(), 1);
    assert_eq!(
        report["world"]["observed_cells_day_model"],
        day.observed_count(0)
    );

    // Plans: every row of demo.json has its three files, with the same numbers.
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    let rows = report["plans"].as_array().unwrap();
    assert_eq!(rows.len(), 2 * 8);
    for row in rows {
        let d = out.join(row["dir"].as_str().unwrap());
        let plan = json(&d.join("plan.json"));
        assert_eq!(plan["strategy"], row["strategy"]);
        assert_eq!(
            plan["prediction"]["p_success_at_t_max"],
            row["p_success_t_max"]
        );
        assert_eq!(
            plan["exact"]["p_success_at_t_max"],
            row["exact_p_success_t_max"]
        );
        read_tree(&std::fs::read_to_string(d.join("tree.xml")).unwrap()).unwrap();
        assert!(
            std::fs::read_to_string(d.join("plan.svg"))
                .unwrap()
                .contains("<svg")
        );
        // The page's table shows the plan's prediction.
        let p = plan["prediction"]["p_success_at_t_max"].as_f64().unwrap();
        assert!(
            html.contains(&format!("{p:.3}")),
            "{}: {p:.3} not on the page",
            d.display()
        );
        if row["strategy"] == "psbt" {
            // The PSBT tree on the page is the tree of plan.json.
            for leaf in plan["tree"]["children"][0]["children"].as_array().unwrap() {
                let name = leaf["name"].as_str().unwrap();
                assert!(html.contains(name), "{name} not on the page");
            }
        }
    }

    // Evaluation: the medians shown are the summary's.
    let summary = json(&out.join("evaluation/summary.json"));
    assert_eq!(summary["summary"]["poses"], 60);
    let medians = report["evaluation_medians_140s"].as_array().unwrap();
    for (k, st) in summary["summary"]["strategies"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
    {
        assert_eq!(medians[k][0], st["strategy"]);
        assert_eq!(medians[k][1], st["p_success"][6]["median"]);
    }
    let csv = std::fs::read_to_string(out.join("evaluation/results.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 60 * 8);
    for f in ["success.svg", "success_exact.svg", "mtts.svg"] {
        let svg = std::fs::read_to_string(out.join("evaluation").join(f)).unwrap();
        assert!(svg.starts_with("<svg"), "{f}");
    }

    // Trials: the table the page shows is table.json's.
    let table = json(&out.join("trials/table.json"));
    let trows = report["trials"].as_array().unwrap();
    let jrows = table["rows"].as_array().unwrap();
    assert_eq!(trows.len(), 16);
    assert_eq!(jrows.len(), 16);
    for (a, b) in trows.iter().zip(jrows) {
        assert_eq!(a["trials"], 20);
        assert_eq!(a["p_success"], b["p_success"], "{a} vs {b}");
    }
    let runs = std::fs::read_to_string(out.join("trials/runs.csv")).unwrap();
    assert_eq!(runs.lines().count(), 1 + 20 * 8 * 2);

    // Calibration: the files are in trials/, and demo.json and the page show their numbers.
    let cal = json(&out.join("trials/calibration.json"));
    assert_eq!(cal["schema"], "person-search/calibration/1");
    let facts = &report["calibration"];
    assert_eq!(facts["t_max"], 200.0);
    assert_eq!(facts["checkpoints"], cal["checkpoints"]);
    assert_eq!(facts["brier_exact"], cal["overall"]["brier_exact"]);
    assert_eq!(
        facts["mean_abs_gap_t_max"],
        cal["overall"]["mean_abs_gap_t_max"]
    );
    let frows = facts["rows"].as_array().unwrap();
    let cells = cal["cells"].as_array().unwrap();
    assert_eq!((frows.len(), cells.len()), (16, 16));
    for (a, c) in frows.iter().zip(cells) {
        let last = &c["checkpoints"][3];
        assert_eq!((&a["place"], &a["strategy"]), (&c["place"], &c["strategy"]));
        assert_eq!(a["exact_p_success"], last["exact_mean"]);
        assert_eq!(a["realised"], last["share"]);
        let shown = format!(
            "{:.2} [{:.2}, {:.2}]",
            last["share"].as_f64().unwrap(),
            last["ci99"]["lo"].as_f64().unwrap(),
            last["ci99"]["hi"].as_f64().unwrap()
        );
        assert!(html.contains(&shown), "{shown} not on the page");
    }
    for f in ["calibration.md", "calibration.svg"] {
        assert!(out.join("trials").join(f).is_file(), "{f}");
    }
    assert!(html.contains("Reliability: 320 runs binned by the exact p_s,T(200 s)"));

    // The page: every section, inline figures, nothing fetched from the network.
    for id in [
        "world",
        "plans",
        "evaluation",
        "trials",
        "calibration",
        "files",
    ] {
        assert!(html.contains(&format!("<section id=\"{id}\">")), "{id}");
    }
    assert!(html.matches("<svg").count() >= 10);
    for bad in [
        "<script",
        "<link",
        "src=\"http",
        "href=\"http",
        "@import",
        "url(http",
    ] {
        assert!(!html.contains(bad), "the page references {bad}");
    }
}
