//! `person-search analyze`.

#![expect(
    clippy::unreadable_literal,
    reason = "reference values are copied digit for digit from SBT-MATH.md"
)]

use std::path::PathBuf;

use crate::util::{assert_clean_failure, run};

const SEQ2: &str = r#"{"type": "sequence", "children": [
  {"type": "action", "name": "A1", "p_success": 0.8, "mu": 0.1, "nu": 0.5},
  {"type": "action", "name": "A2", "p_success": 0.6, "mu": 0.05, "nu": 0.2}]}"#;

const NESTED: &str = r#"{"type": "sequence", "children": [
  {"type": "fallback", "children": [
    {"type": "action", "name": "A1", "p_success": 0.8, "mu": 0.1, "nu": 0.5},
    {"type": "action", "name": "A2", "p_success": 0.6, "mu": 0.05, "nu": 0.2}]},
  {"type": "condition", "name": "C", "p_success": 1.0}]}"#;

fn write(dir: &tempfile::TempDir, name: &str, text: &str) -> PathBuf {
    let p = dir.path().join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn json(args: &[&str]) -> serde_json::Value {
    let r = run(args);
    assert_eq!(r.code, Some(0), "{r:?}");
    serde_json::from_str(&r.stdout).unwrap()
}

fn close(v: &serde_json::Value, x: f64, tol: f64) -> bool {
    (v.as_f64().unwrap() - x).abs() <= tol
}

#[test]
fn analyze_json_on_the_worked_example() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(&dir, "seq.json", SEQ2);
    let v = json(&["analyze", p.to_str().unwrap(), "--json"]);
    assert_eq!(v["schema"], "person-search/analysis/1");
    assert!(close(&v["root"]["p_success"], 0.48, 1e-12));
    assert!(close(&v["root"]["p_failure"], 0.52, 1e-12));
    assert!(close(&v["root"]["mtts"], 30.0, 1e-9));
    assert!(close(&v["root"]["mttf"], 10.0, 1e-9));
    assert!(close(&v["root"]["mu"], 1.0 / 30.0, 1e-12));
    assert!(close(&v["root"]["nu"], 0.1, 1e-12));
    assert_eq!(v["nodes"].as_array().unwrap().len(), 1);
    assert_eq!(v["nodes"][0]["path"], "");
    assert_eq!(v["nodes"][0]["type"], "sequence");
    assert_eq!(v["engine"]["name"], "dtmc");
    assert!(close(&v["engine"]["mu_t"], 1.0 / 30.0, 1e-12));
    let t = v["curve"]["t"].as_array().unwrap();
    assert_eq!(t.len(), 201);
    assert!(close(&t[200], 200.0, 0.0));
    // SBT-MATH §2.9, mode F, t = 5 and 10.
    assert!(close(&v["curve"]["p_success"][5], 0.037423, 1e-6));
    assert!(close(&v["curve"]["p_failure"][5], 0.114663, 1e-6));
    assert!(close(&v["curve"]["p_success"][10], 0.111485, 1e-6));
    // Mode X.
    let v = json(&[
        "analyze",
        p.to_str().unwrap(),
        "--engine",
        "dtmc-exact",
        "--t-max",
        "30",
        "--dt",
        "0.5",
        "--json",
    ]);
    assert_eq!(v["curve"]["t"].as_array().unwrap().len(), 61);
    assert!(close(&v["curve"]["p_success"][60], 0.289693, 1e-6));
    assert!(close(&v["curve"]["p_failure"][60], 0.488929, 1e-6));
}

#[test]
fn analyze_nested_tree_lists_every_control_node() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(&dir, "nested.json", NESTED);
    let v = json(&[
        "analyze",
        p.to_str().unwrap(),
        "--engine",
        "schedule",
        "--json",
    ]);
    let nodes = v["nodes"].as_array().unwrap();
    assert_eq!(nodes.len(), 2);
    assert_eq!(nodes[1]["path"], "children[0]");
    assert_eq!(nodes[1]["type"], "fallback");
    assert!(close(&nodes[1]["p_success"], 0.92, 1e-12));
    assert!(close(&nodes[1]["mtts"], 11.5652174, 1e-7));
    assert!(close(&v["root"]["p_success"], 0.92, 1e-12));
    assert_eq!(v["engine"]["name"], "schedule");
}

#[test]
fn analyze_montecarlo_is_deterministic() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(&dir, "seq.json", SEQ2);
    let args = [
        "analyze",
        p.to_str().unwrap(),
        "--engine",
        "montecarlo",
        "--runs",
        "20000",
        "--seed",
        "7",
        "--t-max",
        "100",
        "--json",
    ];
    let a = run(&args);
    let b = run(&args);
    assert_eq!(a.code, Some(0), "{a:?}");
    assert_eq!(a.stdout, b.stdout, "same seed, same bytes");
    let v: serde_json::Value = serde_json::from_str(&a.stdout).unwrap();
    assert_eq!(v["engine"]["runs"], 20000);
    // Mode X (exact for these leaves) at t = 30 s: 0.289693, within 3σ.
    let p30 = v["curve"]["p_success"][30].as_f64().unwrap();
    let se30 = v["curve"]["se_success"][30].as_f64().unwrap();
    assert!((p30 - 0.289693).abs() <= 3.0 * se30, "{p30} ± {se30}");
    let mtts = v["engine"]["mtts"].as_f64().unwrap();
    let se = v["engine"]["mtts_se"].as_f64().unwrap();
    assert!((mtts - 30.0).abs() <= 3.0 * se, "{mtts} ± {se}");
}

#[test]
fn analyze_text_summary() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(&dir, "nested.json", NESTED);
    let r = run(&["analyze", p.to_str().unwrap()]);
    assert_eq!(r.code, Some(0), "{r:?}");
    assert!(
        r.stdout.contains("3 leaves, 2 control nodes"),
        "{}",
        r.stdout
    );
    assert!(
        r.stdout
            .contains("p_success 0.920000  p_failure 0.080000  MTTS 11.565 s"),
        "{}",
        r.stdout
    );
    assert!(r.stdout.contains("(root)"), "{}", r.stdout);
    assert!(r.stdout.contains("children[0]"), "{}", r.stdout);
    assert!(r.stdout.contains("engine:  dtmc"), "{}", r.stdout);
}

#[test]
fn analyze_bad_flags_and_inputs() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(&dir, "seq.json", SEQ2);
    let ps = p.to_str().unwrap();
    let cases: &[(&[&str], &[&str])] = &[
        (&["--dt", "0"], &["--dt 0 is invalid"]),
        (&["--dt", "-1"], &["--dt -1 is invalid"]),
        (&["--dt", "NaN"], &["--dt NaN is invalid"]),
        (&["--t-max", "0"], &["--t-max 0 is invalid"]),
        (
            &["--t-max", "10.5"],
            &["--t-max 10.5 is not a multiple of --dt 1"],
        ),
        (
            &["--t-max", "1e9", "--dt", "1e-3"],
            &["more than the 10000000 allowed"],
        ),
        (
            &["--engine", "montecarlo", "--runs", "0"],
            &["--runs 0 is invalid"],
        ),
        (&["--engine", "magic"], &["invalid value 'magic'"]),
    ];
    for (extra, parts) in cases {
        let mut args = vec!["analyze", ps];
        args.extend_from_slice(extra);
        let r = run(&args);
        assert_clean_failure(&r, parts);
    }
    let r = run(&["analyze", "/nonexistent/tree.json"]);
    assert_clean_failure(&r, &["cannot read /nonexistent/tree.json"]);
    let bad = write(
        &dir,
        "bad.json",
        r#"{"type": "sequence", "children": [{"type": "fallback", "children": [
            {"type": "action", "name": "a", "p_success": 0.5, "mu": 1, "nu": 1},
            {"type": "action", "name": "b", "p_success": 1.2, "mu": 1, "nu": 1}]}]}"#,
    );
    let r = run(&["analyze", bad.to_str().unwrap()]);
    assert_clean_failure(
        &r,
        &["children[0].children[1].p_success: expected a probability in [0, 1], found 1.2"],
    );
    assert_eq!(r.stderr.lines().count(), 1, "one line: {}", r.stderr);
    let empty = write(&dir, "empty.json", "");
    let r = run(&["analyze", empty.to_str().unwrap()]);
    assert_clean_failure(&r, &["empty.json: invalid JSON"]);
}
