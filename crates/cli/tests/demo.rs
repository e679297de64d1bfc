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
    check_every_figure(&out);

    // Trials: the table the page shows is table.json's.
    let table = json(&out.join("trials/table.json"));
    let trows = report["trials"].as_array().unwrap();
    let jrows = table["rows"].as_array().unwrap();
    assert_eq!(trows.len(), 16);
    assert_eq!(jrows.len(), 16);
    for (a, b) in trows.iter().zip(jrows) {
        assert_eq!(a["trials"], 20);
        assert_eq!(a["p_success"], b["p_success"], "{a} vs {b}");
        assert_eq!(
            a["p_success_by_t_max"], b["p_success_by_t_max"],
            "{a} vs {b}"
        );
        assert!(a["p_success_by_t_max"].as_f64().unwrap() <= a["p_success"].as_f64().unwrap());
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

/// What one SVG says about itself: the text of its axis labels, its legend entries, whether it
/// has a scale bar, and the notes standing in for empty groups.
#[derive(Debug, Default)]
struct FigureParts {
    x_label: String,
    y_label: String,
    legend_texts: usize,
    scale_bar: bool,
    map_image: bool,
    empty_notes: Vec<String>,
}

/// Parses an SVG with quick-xml (well-formed: every tag closed with its own name, attributes
/// quoted, entities known) and collects its [`FigureParts`].
fn figure_parts(path: &Path) -> FigureParts {
    use quick_xml::events::Event;
    let text = std::fs::read_to_string(path).unwrap();
    let mut reader = quick_xml::Reader::from_str(&text);
    let mut parts = FigureParts::default();
    // Classes of the open elements, innermost last.
    let mut open: Vec<String> = Vec::new();
    let mut roots = 0;
    let class_of = |e: &quick_xml::events::BytesStart| -> String {
        e.try_get_attribute("class")
            .unwrap_or_else(|err| panic!("{}: {err}", path.display()))
            .map(|a| a.value.to_string())
            .unwrap_or_default()
    };
    loop {
        match reader.read_event() {
            Err(e) => panic!("{}: not well-formed XML: {e}", path.display()),
            Ok(Event::Eof) => break,
            Ok(Event::Start(e)) => {
                if open.is_empty() {
                    roots += 1;
                    assert_eq!(e.name().0, "svg", "{}", path.display());
                }
                let class = class_of(&e);
                parts.scale_bar |= class == "scale-bar";
                open.push(class);
            }
            Ok(Event::Empty(e)) => {
                parts.map_image |= e.name().0 == "image";
                parts.scale_bar |= class_of(&e) == "scale-bar";
            }
            Ok(Event::End(_)) => {
                open.pop();
            }
            Ok(Event::Text(t)) => {
                let t = t.xml10_content().trim().to_string();
                if t.is_empty() {
                    continue;
                }
                match open.last().map(String::as_str) {
                    Some("x-label") => parts.x_label = t,
                    Some("y-label") => parts.y_label = t,
                    Some("empty-note") => parts.empty_notes.push(t),
                    _ => {}
                }
                if open.iter().any(|c| c == "legend") {
                    parts.legend_texts += 1;
                }
            }
            Ok(_) => {}
        }
    }
    assert!(open.is_empty(), "{}: unclosed elements", path.display());
    assert_eq!(roots, 1, "{}: one <svg> root", path.display());
    parts
}

/// Every SVG the demo wrote parses, and every figure explains itself: plots have both axis
/// labels, map pictures a scale bar in metres, and all of them a legend.
fn check_every_figure(out: &Path) {
    let svgs: Vec<String> = files_under(out)
        .into_iter()
        .filter(|f| Path::new(f).extension().is_some_and(|e| e == "svg"))
        .collect();
    // 3 heat maps + the day map, 16 plans, 3 evaluation figures, 2 trials figures.
    assert_eq!(svgs.len(), 4 + 16 + 3 + 2, "{svgs:?}");
    for rel in &svgs {
        let parts = figure_parts(&out.join(rel));
        assert!(parts.legend_texts >= 1, "{rel}: no legend");
        if parts.map_image {
            assert!(parts.scale_bar, "{rel}: a map without a scale bar");
        } else {
            assert!(!parts.x_label.is_empty(), "{rel}: no x axis label");
            assert!(!parts.y_label.is_empty(), "{rel}: no y axis label");
        }
        for note in &parts.empty_notes {
            assert!(note.contains(": no "), "{rel}: {note}");
        }
    }
    // The long-tailed times are on log axes.
    for rel in ["evaluation/mtts.svg", "trials/time.svg"] {
        assert!(
            figure_parts(&out.join(rel)).y_label.ends_with("log scale"),
            "{rel}"
        );
    }
}

/// The stored digest of `demo --quick`: one `sha256  relative/path` line per output file.
const DIGEST: &str = "tests/data/demo_quick.digest";

/// Keys whose values are wall-clock times, dropped from every JSON file before hashing:
/// plan.json's `timings_ms` and psbt-opt's `optimiser.search_ms` / `optimiser.pool_ms`, and
/// demo.json's per-plan `plan_ms`.
const TIMING_KEYS: [&str; 4] = ["timings_ms", "plan_ms", "search_ms", "pool_ms"];

fn drop_timing_keys(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(m) => {
            for k in TIMING_KEYS {
                m.remove(k);
            }
            m.values_mut().for_each(drop_timing_keys);
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(drop_timing_keys),
        _ => {}
    }
}

/// Drops the CSV column `name` (the files have no quoted commas in their header or in
/// that column's rows: every column of results.csv is a number or an id).
fn drop_csv_column(text: &str, name: &str) -> String {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let Some(k) = header.iter().position(|h| *h == name) else {
        return text.to_string();
    };
    let mut out = String::new();
    for line in std::iter::once(header.join(",")).chain(lines.map(str::to_string)) {
        let mut cells: Vec<&str> = line.split(',').collect();
        if k < cells.len() {
            cells.remove(k);
        }
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    out
}

/// Blanks (to `_`) the cells of every HTML table column headed by one of `names` (the
/// report's tables are `<table><thead><tr><th>…</th>…</tr></thead><tbody><tr><td>…</td>…`
/// with no attributes on the cells).
fn blank_html_columns(html: &str, names: &[&str]) -> String {
    let mut out = String::new();
    let mut rest = html;
    while let Some(start) = rest.find("<table>") {
        let end = rest[start..]
            .find("</table>")
            .map_or(rest.len(), |e| start + e + "</table>".len());
        out.push_str(&rest[..start]);
        let table = &rest[start..end];
        let (head, body) = table.split_once("</thead>").unwrap_or((table, ""));
        let heads: Vec<&str> = head
            .split("<th>")
            .skip(1)
            .map(|c| c.split("</th>").next().unwrap_or(""))
            .collect();
        let blank: Vec<usize> = (0..heads.len())
            .filter(|&k| names.contains(&heads[k]))
            .collect();
        if blank.is_empty() {
            out.push_str(table);
        } else {
            out.push_str(head);
            out.push_str("</thead>");
            let rows: Vec<String> = body
                .split("<tr>")
                .map(|row| {
                    let mut cells: Vec<String> = row.split("<td>").map(str::to_string).collect();
                    for &k in &blank {
                        if let Some(c) = cells.get_mut(k + 1) {
                            let tail = c.find("</td>").map_or("", |e| &c[e..]).to_string();
                            *c = format!("_{tail}");
                        }
                    }
                    cells.join("<td>")
                })
                .collect();
            out.push_str(&rows.join("<tr>"));
        }
        rest = &rest[end..];
    }
    out.push_str(rest);
    out
}

/// The bytes of one output file with its wall-clock times removed.
///
/// - `*.json`: the [`TIMING_KEYS`] anywhere, and demo.json's top-level `seconds` (the stage
///   times), are dropped; the rest is hashed as compact JSON.
/// - `evaluation/results.csv`: the `plan_ms` column is dropped.
/// - `index.html`: the header's `made in N s` becomes `made in _ s`, and the cells of the
///   `plan ms` (plan tables) and `seconds` (stage times) columns become `_`.
///
/// Every other file is hashed as written: `demo --quick` twice, and with
/// `RAYON_NUM_THREADS=1` and `2`, differs only in these places.
pub(crate) fn without_timings(rel: &str, bytes: Vec<u8>) -> Vec<u8> {
    if Path::new(rel).extension().is_some_and(|e| e == "json") {
        let mut v: serde_json::Value =
            serde_json::from_slice(&bytes).unwrap_or_else(|e| panic!("{rel}: {e}"));
        drop_timing_keys(&mut v);
        if rel == "demo.json"
            && let Some(m) = v.as_object_mut()
        {
            m.remove("seconds");
        }
        return serde_json::to_vec(&v).unwrap();
    }
    if rel == "evaluation/results.csv" || rel == "results.csv" {
        let text = String::from_utf8(bytes).unwrap();
        return drop_csv_column(&text, "plan_ms").into_bytes();
    }
    if rel == "index.html" {
        let mut text = String::from_utf8(bytes).unwrap();
        if let Some(k) = text.find("made in ") {
            let from = k + "made in ".len();
            if let Some(n) = text[from..].find(" s") {
                text.replace_range(from..from + n, "_");
            }
        }
        return blank_html_columns(&text, &["plan ms", "seconds"]).into_bytes();
    }
    bytes
}

/// Every file under `dir` as `/`-separated relative paths, sorted.
pub(crate) fn files_under(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap();
                let parts: Vec<String> = rel
                    .components()
                    .map(|c| c.as_os_str().to_string_lossy().into_owned())
                    .collect();
                out.push(parts.join("/"));
            }
        }
    }
    out.sort();
    out
}

/// `demo --quick` writes the same bytes as when the digest was stored, wall-clock times
/// removed (see [`without_timings`]): a whole-pipeline check that a refactoring changed no
/// behaviour. The output does not depend on the number of worker threads (checked with
/// `RAYON_NUM_THREADS=1` and `2`).
///
/// Only commits that change behaviour on purpose update the digest, and say so in their
/// message. To regenerate it: `UPDATE_DIGEST=1 cargo test -p person-search --test tests
/// demo::quick_demo_digest`, which rewrites `crates/cli/tests/data/demo_quick.digest`.
#[test]
fn quick_demo_digest() {
    use sha2::{Digest, Sha256};
    use std::fmt::Write as _;

    let dir = tempfile::tempdir().unwrap();
    // A relative --out, so the paths written into the files (trials/table.*) are the same
    // in every run.
    let r = crate::util::run_in(Some(dir.path()), &["demo", "--quick", "--out", "demo"]);
    assert_eq!(r.code, Some(0), "{r:?}");
    let out = dir.path().join("demo");
    let mut digest = String::new();
    for rel in files_under(&out) {
        let bytes = without_timings(&rel, std::fs::read(out.join(&rel)).unwrap());
        for byte in Sha256::digest(&bytes) {
            let _ = write!(digest, "{byte:02x}");
        }
        let _ = writeln!(digest, "  {rel}");
    }
    let stored_path = Path::new(env!("CARGO_MANIFEST_DIR")).join(DIGEST);
    if std::env::var_os("UPDATE_DIGEST").is_some_and(|v| v == "1") {
        std::fs::write(&stored_path, &digest).unwrap();
        return;
    }
    let stored = std::fs::read_to_string(&stored_path).unwrap_or_default();
    if stored == digest {
        return;
    }
    let parse = |text: &str| -> std::collections::BTreeMap<String, String> {
        text.lines()
            .filter_map(|l| l.split_once("  "))
            .map(|(h, p)| (p.to_string(), h.to_string()))
            .collect()
    };
    let (want, got) = (parse(&stored), parse(&digest));
    let mut report = String::new();
    for (p, h) in &got {
        match want.get(p) {
            None => {
                let _ = writeln!(report, "  new file {p}");
            }
            Some(w) if w != h => {
                let _ = writeln!(report, "  differs  {p}");
            }
            Some(_) => {}
        }
    }
    for p in want.keys().filter(|p| !got.contains_key(*p)) {
        let _ = writeln!(report, "  missing  {p}");
    }
    panic!(
        "demo --quick output differs from {DIGEST}:\n{report}\
         If the change of behaviour is on purpose, regenerate the digest with\n  \
         UPDATE_DIGEST=1 cargo test -p person-search --test tests demo::quick_demo_digest\n\
         and say so in the commit message."
    );
}

#[test]
fn demo_passes_its_layer_and_objective_flags_to_every_stage_and_refuses_bad_ones() {
    let dir = tempfile::tempdir().unwrap();
    // Bad values fail before anything is generated or written.
    for (args, parts) in [
        (
            &["--rates", "bogus"][..],
            &["--rates", "possible values: auto, found, occurrence"][..],
        ),
        (
            &["--objective", "fast"][..],
            &["--objective", "possible values: time, p-success, deadline"][..],
        ),
        (&["--deadline", "900"][..], &["--deadline 900", "t_max"][..]),
    ] {
        let out = dir.path().join("bad");
        let mut argv = vec!["demo", "--quick", "--out", out.to_str().unwrap()];
        argv.extend_from_slice(args);
        let r = run(&argv);
        crate::util::assert_clean_failure(&r, parts);
        assert!(!out.exists(), "{args:?} left {}", out.display());
    }
    // The occurrence layer and the p-success objective reach the plans and the trials.
    let out = dir.path().join("demo");
    let r = run(&[
        "demo",
        "--quick",
        "--rates",
        "occurrence",
        "--objective",
        "deadline",
        "--deadline",
        "120",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(r.code, Some(0), "{r:?}");
    for place in ["stor", "cafe"] {
        let plan = json(&out.join(format!("plans/{place}/psbt-opt/plan.json")));
        assert_eq!(plan["parameters"]["rates"], "occurrence");
        assert_eq!(plan["optimiser"]["objective"], "deadline");
        assert_eq!(plan["optimiser"]["deadline"], 120.0);
    }
    // The trials got the same flags: `trials` run by hand with them on the demo's files
    // writes the same runs.csv (and without them, another one).
    let p = |f: &str| out.join(f).to_str().unwrap().to_string();
    let trials = |extra: &[&str], to: &str| {
        let mut argv: Vec<String> = [
            "trials",
            "--map",
            &p("world/map.yaml"),
            "--model",
            &p("model/model_day.json"),
            "--truth",
            &p("world/truth.json"),
            "--places",
            &p("world/places.json"),
            "--at",
            "stor",
            "--at",
            "cafe",
            "--hours",
            "08:00-18:00",
            "--runs",
            "20",
            "--seed",
            "1",
            "--out",
            to,
        ]
        .iter()
        .map(ToString::to_string)
        .collect();
        argv.extend(extra.iter().map(ToString::to_string));
        let args: Vec<&str> = argv.iter().map(String::as_str).collect();
        let r = run(&args);
        assert_eq!(r.code, Some(0), "{r:?}");
        std::fs::read_to_string(Path::new(to).join("runs.csv")).unwrap()
    };
    let demo_runs = std::fs::read_to_string(out.join("trials/runs.csv")).unwrap();
    let same = dir.path().join("same");
    let flags = [
        "--rates",
        "occurrence",
        "--objective",
        "deadline",
        "--deadline",
        "120",
    ];
    assert_eq!(trials(&flags, same.to_str().unwrap()), demo_runs);
    let default = dir.path().join("default");
    assert_ne!(trials(&[], default.to_str().unwrap()), demo_runs);
}
