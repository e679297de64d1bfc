//! `person-search trials` end to end: the seven files and their consistency (the calibration
//! files recomputed from runs.csv, calibration.svg parsed as XML), determinism
//! whatever the thread count, every people source (model rates, calibration, replay, the demo
//! truth, a real dataset), bad input, and the executable trees' tick order checked in
//! BehaviorTree.CPP itself.

use std::fmt::Write as _;
use std::path::Path;

use person_search_core::grid::Point;
use person_search_core::planner::{HelpContext, PlannerParams, Strategy};
use person_search_core::planning::PlanningSpace;
use person_search_core::runtime::Executor;
use person_search_io::bt_xml::{from_plan, write_tree};
use person_search_sbt::Tree;
use person_search_sim::execution::leaves::{LeafKind, SearchLeaf, executable_tree};
use person_search_sim::execution::scripted::{Script, ScriptedRobot, traced};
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
        // Back by t_max: what p̄_s,T(t_max) predicts (runs.csv rounds t_r to milliseconds).
        let t_max = table["t_max"].as_f64().unwrap();
        let by = ok.iter().filter(|&&t| t <= t_max + 1e-3).count();
        let p_by = tr["p_success_by_t_max"].as_f64().unwrap();
        assert!(
            (p_by - by as f64 / runs as f64).abs() < 1e-12,
            "{p_by} against {by}"
        );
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
    check_calibration(dir, places * strategies);
    table
}

fn close(a: f64, b: f64, tol: f64, what: &str) {
    assert!((a - b).abs() <= tol, "{what}: {a} vs {b}");
}

/// The texts and the number of `<circle>` elements of an SVG document, parsed as XML (panics
/// when it is not well-formed or its root is not `svg`).
fn svg_texts(svg: &str) -> (Vec<String>, usize) {
    use quick_xml::events::Event;
    let mut reader = quick_xml::Reader::from_str(svg);
    let (mut texts, mut circles, mut depth, mut root) = (Vec::new(), 0, 0usize, None);
    let mut current: Option<String> = None;
    loop {
        match reader.read_event().expect("well-formed SVG") {
            Event::Start(e) => {
                let name = e.name().0.to_string();
                root.get_or_insert_with(|| name.clone());
                if name == "text" {
                    current = Some(String::new());
                }
                depth += 1;
            }
            Event::Empty(e) => {
                circles += usize::from(e.name().0 == "circle");
            }
            Event::End(e) => {
                depth -= 1;
                if e.name().0 == "text" {
                    texts.push(current.take().unwrap());
                }
            }
            Event::Text(t) => {
                if let Some(c) = current.as_mut() {
                    c.push_str(&t);
                }
            }
            Event::GeneralRef(r) => {
                if let Some(c) = current.as_mut() {
                    c.push_str(match &*r {
                        "lt" => "<",
                        "gt" => ">",
                        "amp" => "&",
                        "quot" => "\"",
                        _ => "'",
                    });
                }
            }
            Event::Eof => break,
            _ => {}
        }
    }
    assert_eq!(depth, 0, "unbalanced SVG");
    assert_eq!(root.as_deref(), Some("svg"));
    (texts, circles)
}

/// Checks calibration.json, calibration.md and calibration.svg against runs.csv: the realised
/// shares, means, Brier scores and reliability bins recomputed from its columns; returns
/// calibration.json.
fn check_calibration(dir: &Path, cells: usize) -> serde_json::Value {
    let (header, rows) = read_runs(dir);
    let cal: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("calibration.json")).unwrap())
            .unwrap();
    assert_eq!(cal["schema"], "person-search/calibration/1");
    assert_eq!(cal["interval"], "wilson");
    let checkpoints: Vec<f64> = cal["checkpoints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let t_max = cal["t_max"].as_f64().unwrap();
    assert_eq!(checkpoints.last().copied(), Some(t_max));
    let (cp, cs, cok, ctr) = (
        column(&header, "place"),
        column(&header, "strategy"),
        column(&header, "success"),
        column(&header, "t_r"),
    );
    let num = |r: &Vec<String>, name: &str| -> f64 { r[column(&header, name)].parse().unwrap() };
    let back_by = |r: &Vec<String>, t: f64| r[cok] == "1" && r[ctr].parse::<f64>().unwrap() <= t;
    // The last checkpoint's columns are the t_max predictions.
    let last = t_max.to_string();
    for r in &rows {
        assert_eq!(
            r[column(&header, &format!("exact_p_s_{last}"))],
            r[column(&header, "exact_p_s")]
        );
        assert_eq!(
            r[column(&header, &format!("predicted_p_s_{last}"))],
            r[column(&header, "predicted_p_s")]
        );
    }
    let brier = |rs: &[&Vec<String>], col: &str| {
        rs.iter()
            .map(|r| (num(r, col) - f64::from(u8::from(back_by(r, t_max)))).powi(2))
            .sum::<f64>()
            / rs.len() as f64
    };
    let check_rows = |rs: &[&Vec<String>], json: &serde_json::Value| -> Vec<f64> {
        assert_eq!(json["runs"], rs.len());
        let n = rs.len() as f64;
        let mut gaps = Vec::new();
        for (k, &t) in checkpoints.iter().enumerate() {
            let row = &json["checkpoints"][k];
            assert_eq!(row["t"].as_f64().unwrap(), t);
            let realised = rs.iter().filter(|r| back_by(r, t)).count();
            assert_eq!(row["realised"], realised, "at {t} s");
            let share = realised as f64 / n;
            close(row["share"].as_f64().unwrap(), share, 1e-12, "share");
            let tc = t.to_string();
            let mean = |c: &str| rs.iter().map(|r| num(r, c)).sum::<f64>() / n;
            let exact = row["exact_mean"].as_f64().unwrap();
            close(exact, mean(&format!("exact_p_s_{tc}")), 1e-6, "exact mean");
            let own = row["predicted_mean"].as_f64().unwrap();
            close(own, mean(&format!("predicted_p_s_{tc}")), 1e-6, "own mean");
            close(row["gap"].as_f64().unwrap(), exact - share, 1e-12, "gap");
            let (lo, hi) = (
                row["ci99"]["lo"].as_f64().unwrap(),
                row["ci99"]["hi"].as_f64().unwrap(),
            );
            let (lo95, hi95) = (
                row["ci95"]["lo"].as_f64().unwrap(),
                row["ci95"]["hi"].as_f64().unwrap(),
            );
            assert!(
                lo <= lo95 && lo95 <= share && share <= hi95 && hi95 <= hi,
                "{row}"
            );
            assert_eq!(row["exact_in_ci99"], lo <= exact && exact <= hi);
            assert_eq!(row["predicted_in_ci99"], lo <= own && own <= hi);
            gaps.push((exact - share).abs());
        }
        close(
            json["brier_exact"].as_f64().unwrap(),
            brier(rs, "exact_p_s"),
            1e-5,
            "brier",
        );
        close(
            json["brier_predicted"].as_f64().unwrap(),
            brier(rs, "predicted_p_s"),
            1e-5,
            "brier own",
        );
        gaps
    };
    let json_cells = cal["cells"].as_array().unwrap();
    assert_eq!(json_cells.len(), cells);
    let mut all_gaps: Vec<Vec<f64>> = Vec::new();
    for c in json_cells {
        let mine: Vec<&Vec<String>> = rows
            .iter()
            .filter(|r| r[cp] == c["place"].as_str().unwrap() && r[cs] == c["strategy"])
            .collect();
        all_gaps.push(check_rows(&mine, c));
    }
    for st in cal["strategies"].as_array().unwrap() {
        let mine: Vec<&Vec<String>> = rows.iter().filter(|r| r[cs] == st["strategy"]).collect();
        check_rows(&mine, st);
    }
    let overall = &cal["overall"];
    assert_eq!(overall["runs"], rows.len());
    assert_eq!(overall["cells"], cells);
    let every: Vec<&Vec<String>> = rows.iter().collect();
    close(
        overall["brier_exact"].as_f64().unwrap(),
        brier(&every, "exact_p_s"),
        1e-5,
        "brier",
    );
    for k in 0..checkpoints.len() {
        let m = all_gaps.iter().map(|g| g[k]).sum::<f64>() / cells as f64;
        close(
            overall["mean_abs_gap"][k].as_f64().unwrap(),
            m,
            1e-9,
            "mean |gap|",
        );
    }
    assert_eq!(
        overall["mean_abs_gap_t_max"],
        overall["mean_abs_gap"][checkpoints.len() - 1]
    );
    // Reliability bins by the exact p_s,T(t_max) of runs.csv.
    let mut bins = [(0usize, 0usize); 10];
    for r in &rows {
        let k = ((num(r, "exact_p_s") * 10.0).floor() as usize).min(9);
        bins[k].0 += 1;
        bins[k].1 += usize::from(back_by(r, t_max));
    }
    let rel = cal["reliability"]["rows"].as_array().unwrap();
    let expected: Vec<(usize, usize, usize)> = bins
        .iter()
        .enumerate()
        .filter(|(_, b)| b.0 > 0)
        .map(|(k, b)| (k, b.0, b.1))
        .collect();
    let got: Vec<(usize, usize, usize)> = rel
        .iter()
        .map(|b| {
            (
                b["index"].as_u64().unwrap() as usize,
                b["runs"].as_u64().unwrap() as usize,
                b["realised"].as_u64().unwrap() as usize,
            )
        })
        .collect();
    assert_eq!(got, expected);
    // calibration.md: one row per cell and per strategy, the checkpoints in the header.
    let md = std::fs::read_to_string(dir.join("calibration.md")).unwrap();
    let head: String = std::iter::once("| Place | Method | Runs |".to_string())
        .chain(checkpoints.iter().map(|t| format!(" p_s,T({t} s) |")))
        .collect();
    assert!(md.contains(&head), "{md}");
    let strategies = cal["strategies"].as_array().unwrap().len();
    assert_eq!(
        md.lines().filter(|l| l.starts_with("| ")).count(),
        (1 + cells) + (1 + strategies) + (1 + rel.len()),
        "{md}"
    );
    assert!(md.contains("## How to read this"));
    // calibration.svg: valid XML, axis labels, legend, one point and count per bin.
    let svg = std::fs::read_to_string(dir.join("calibration.svg")).unwrap();
    let (texts, circles) = svg_texts(&svg);
    for label in [
        format!("mean exact predicted p_s,T({t_max} s) of the bin"),
        format!("share found and back by {t_max} s"),
        "perfect calibration".to_string(),
        "realised share per bin, 95 % interval".to_string(),
    ] {
        assert!(texts.contains(&label), "{label:?} not in {texts:?}");
    }
    assert_eq!(circles, rel.len() + 1);
    for b in rel {
        assert!(texts.contains(&format!("n={}", b["runs"])), "{texts:?}");
    }
    cal
}

#[test]
fn trials_with_model_people_write_consistent_deterministic_files() {
    let tmp = tempfile::tempdir().unwrap();
    let (map, model) = small_world(tmp.path());
    let go_with = |threads: &str, out: &Path, extra: &[&str]| {
        let mut args = vec![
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
        ];
        args.extend_from_slice(extra);
        run(&args)
    };
    let go = |threads: &str, out: &Path| go_with(threads, out, &[]);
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
    for f in [
        "runs.csv",
        "table.json",
        "table.md",
        "time.svg",
        "calibration.json",
        "calibration.md",
        "calibration.svg",
    ] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f} differs between 1 and 2 threads"
        );
    }
    // --json prints table.json and calibration.json as written, and the run count.
    let c = tmp.path().join("c");
    let r = go_with("1", &c, &["--json"]);
    assert_eq!(r.code, Some(0), "{r:?}");
    let printed: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    assert_eq!(printed["schema"], "person-search/trials-summary/1");
    assert_eq!(printed["runs"], 24);
    let written = |f: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(c.join(f)).unwrap()).unwrap()
    };
    assert_eq!(printed["table"], written("table.json"));
    assert_eq!(printed["calibration"], written("calibration.json"));
    assert_eq!(
        std::fs::read(a.join("runs.csv")).unwrap(),
        std::fs::read(c.join("runs.csv")).unwrap()
    );
    // A simulated robot unlike the one planned for is named, key by key, in the printed
    // summary and in the files.
    let cfg = tmp.path().join("sim.toml");
    std::fs::write(&cfg, "[simulation]\nspeed = 0.7\nl_fail = 50\n").unwrap();
    let d = tmp.path().join("d");
    let r = go_with("1", &d, &["--config", s(&cfg)]);
    assert_eq!(r.code, Some(0), "{r:?}");
    let table = std::fs::read_to_string(d.join("table.md")).unwrap();
    for piece in [
        "[simulation] speed = 0.7 m/s, but the plans assume [planner.actions] speed = 0.5 m/s",
        "[simulation] l_fail = 50 m, but the plans assume [planner.actions] l_fail = 100 m",
    ] {
        assert!(r.stdout.contains(piece), "{piece:?} not in {}", r.stdout);
        assert!(table.contains(piece), "{piece:?} not in table.md");
    }
}

#[test]
fn trials_write_calibration_files_that_agree_with_runs_csv() {
    let tmp = tempfile::tempdir().unwrap();
    let (map, model) = small_world(tmp.path());
    let out = tmp.path().join("cal");
    let r = run(&[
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
        "12",
        "--strategies",
        "psbt,gm,w",
        "--checkpoints",
        "120, 40",
        "--out",
        s(&out),
    ]);
    assert_eq!(r.code, Some(0), "{r:?}");
    assert!(
        r.stdout
            .contains("calibration: mean |exact p_s,T(200 s) - share back by 200 s| = "),
        "{}",
        r.stdout
    );
    assert!(
        r.stdout
            .contains("calibration.json, calibration.md, calibration.svg")
    );
    check_outputs(&out, 12, 2, 3);
    // The checkpoints given, sorted, with t_max added; runs.csv keeps its old columns first.
    let cal = check_calibration(&out, 6);
    assert_eq!(cal["checkpoints"], serde_json::json!([40.0, 120.0, 200.0]));
    let (header, _) = read_runs(&out);
    assert_eq!(header[23], "tree");
    assert_eq!(
        header[24..],
        [
            "predicted_p_s_40",
            "exact_p_s_40",
            "predicted_p_s_120",
            "exact_p_s_120",
            "predicted_p_s_200",
            "exact_p_s_200"
        ]
    );
    // The summary line shows the file's numbers.
    let gap = cal["overall"]["mean_abs_gap_t_max"].as_f64().unwrap();
    let brier = cal["overall"]["brier_exact"].as_f64().unwrap();
    assert!(
        r.stdout
            .contains(&format!("= {gap:.3} over 6 place x method cells")),
        "{}",
        r.stdout
    );
    assert!(
        r.stdout
            .contains(&format!("Brier score {brier:.3} (exact)")),
        "{}",
        r.stdout
    );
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
    // The model with every rate a million times higher (α × 10¹², β × 10⁶: the same variance,
    // so the same cells observed), as --truth: too many people to simulate.
    let crowd = tmp.path().join("crowd.json");
    let mut v: serde_json::Value = serde_json::from_slice(&std::fs::read(&model).unwrap()).unwrap();
    for (key, factor) in [("alpha", 1e12), ("beta", 1e6)] {
        for bin in v[key].as_array_mut().unwrap() {
            for a in bin.as_array_mut().unwrap() {
                *a = serde_json::json!(a.as_f64().unwrap() * factor);
            }
        }
    }
    std::fs::write(&crowd, serde_json::to_string(&v).unwrap()).unwrap();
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
    // The usual world and help location with --calibration people, and `extra` flags.
    let cal = |extra: &[&str]| -> Vec<String> {
        let mut v = vec!["--map", m, "--model", md, "--calibration", "--at", "3,3"];
        v.extend_from_slice(extra);
        base(&v)
    };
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
            vec!["invalid value 'xx' for '--strategies"],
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
            vec!["invalid value 'x' for '--sight", "walls, all, none"],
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
        (
            base(&[
                "--map",
                m,
                "--model",
                md,
                "--calibration",
                "--at",
                "3,3",
                "--checkpoints",
                "0,100",
            ]),
            vec!["--checkpoints 0,100", "0 s is out of range", "t_max = 200"],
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
                "--checkpoints",
                "50,250",
            ]),
            vec!["--checkpoints 50,250", "250 s is out of range"],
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
                "--checkpoints",
                "-5",
            ]),
            vec!["--checkpoints -5", "out of range"],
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
                "--checkpoints",
                "50,soon",
            ]),
            vec!["--checkpoints 50,soon", "\"soon\" is not a number"],
        ),
        (
            base(&[
                "--map", m, "--model", md, "--truth", md, "--at", "3,3", "--dwell", "1e12",
            ]),
            vec!["--dwell 1000000000000", "(0, 86400]"],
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
                "--dwell",
                "5",
            ]),
            vec!["--dwell 5", "applies to a model given as --truth"],
        ),
        (
            base(&[
                "--map",
                m,
                "--model",
                md,
                "--truth",
                s(&crowd),
                "--at",
                "3,3",
            ]),
            vec![
                "crowd.json",
                "as --truth its busiest time bin",
                "at most 1000 per second",
            ],
        ),
        (
            cal(&["--hours", "8-9"]),
            vec!["--hours \"8-9\"", "HH:MM-HH:MM"],
        ),
        (
            cal(&["--speed", "1e5"]),
            vec!["--speed", "expected at most 20 m/s"],
        ),
        (
            cal(&["--planner-speed", "1e9"]),
            vec!["--planner-speed", "0.001 to 20 m/s"],
        ),
        (
            cal(&["--wait-margin", "1e9"]),
            vec!["--wait-margin", "[0, t_max"],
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
