//! `person-search analyze`.

#![expect(
    clippy::unreadable_literal,
    reason = "reference values are copied digit for digit from docs/sbt-math.md"
)]

use std::path::PathBuf;

use crate::util::{assert_clean_failure, run, s};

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
    // docs/sbt-math.md §5.2, mode F, t = 5 and 10.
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
        r.stdout.contains(
            "3 leaves as written, returns included, 1 of them a condition; 2 control nodes"
        ),
        "{}",
        r.stdout
    );
    assert!(
        r.stdout
            .contains("p_success 0.920000  p_failure 0.080000  MTTS 11.565 s"),
        "{}",
        r.stdout
    );
    // One set of root numbers: the root is not repeated in the table of control nodes.
    assert!(!r.stdout.contains("(root)"), "{}", r.stdout);
    assert_eq!(
        r.stdout.lines().filter(|l| l.starts_with("root:")).count(),
        1
    );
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
            &["--runs 0", "expected 1 to 100000000 Monte Carlo runs"],
        ),
        (
            &["--engine", "montecarlo", "--runs", "1000000000000"],
            &["--runs 1000000000000", "expected 1 to 100000000"],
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

/// `analyze plan.json` reads the whole plan file and reproduces the plan's own predictions:
/// `--engine dtmc` its `prediction`, `--engine schedule` its `exact` (from `true_laws`), in
/// p_s,T(t_max), the whole curve and the mean time to success; it prints one set of root
/// numbers and counts the leaves of the tree as written.
#[test]
fn analyze_plan_json_reproduces_prediction_and_exact() {
    let dir = tempfile::tempdir().unwrap();
    let (map, model) = crate::plan::small_world(dir.path());
    let out = dir.path().join("out");
    let r = run(&[
        "plan",
        "--map",
        s(&map),
        "--model",
        s(&model),
        "--out",
        s(&out),
        "--at",
        "2.5,2.5",
        "--bin",
        "9",
        "--seed",
        "3",
    ]);
    assert_eq!(r.code, Some(0), "{r:?}");
    let plan_path = out.join("plan.json");
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&plan_path).unwrap()).unwrap();
    let children = plan["tree"]["children"][0]["children"]
        .as_array()
        .unwrap()
        .len();
    assert!(children >= 2, "{children}");
    for (engine, key) in [("dtmc", "prediction"), ("schedule", "exact")] {
        let v = json(&["analyze", s(&plan_path), "--engine", engine, "--json"]);
        assert_eq!(v["input"], "plan");
        assert_eq!(v["routed"], true);
        assert_eq!(v["leaves"], children + 1, "the children and the return");
        assert_eq!(v["engine"]["name"], plan[key]["engine"]);
        let want = plan[key]["p_success_at_t_max"].as_f64().unwrap();
        assert!(
            close(&v["engine"]["p_success_at_t_max"], want, 1e-9),
            "{engine}: {} vs {want}",
            v["engine"]["p_success_at_t_max"]
        );
        let want_curve = plan[key]["p_success"].as_array().unwrap();
        let got_curve = v["curve"]["p_success"].as_array().unwrap();
        assert_eq!(got_curve.len(), want_curve.len(), "{engine}");
        for (k, (g, w)) in got_curve.iter().zip(want_curve).enumerate() {
            assert!(
                close(g, w.as_f64().unwrap(), 1e-9),
                "{engine} at {k}: {g} vs {w}"
            );
        }
        let want = plan[key]["mean_time_to_success"].as_f64().unwrap();
        assert!(
            close(&v["engine"]["mtts"], want, 1e-9),
            "{engine}: {} vs {want}",
            v["engine"]["mtts"]
        );
        assert!(
            close(&v["root"]["mtts"], want, 1e-9),
            "{engine}: {} vs {want}",
            v["root"]["mtts"]
        );
        // The table's root node is the routed chain's, as the root is.
        if engine == "dtmc" {
            assert_eq!(v["nodes"][0]["path"], "");
            assert!(
                close(&v["nodes"][0]["mtts"], want, 1e-9),
                "{}",
                v["nodes"][0]
            );
            assert!(close(
                &v["nodes"][0]["p_success"],
                v["root"]["p_success"].as_f64().unwrap(),
                1e-12
            ));
        }
        // Text: one root line, one MTTS, the leaves as written.
        let r = run(&["analyze", s(&plan_path), "--engine", engine]);
        assert_eq!(r.code, Some(0), "{r:?}");
        assert_eq!(
            r.stdout.lines().filter(|l| l.starts_with("root:")).count(),
            1,
            "{}",
            r.stdout
        );
        let mtts_lines = r
            .stdout
            .lines()
            .filter(|l| l.contains("MTTS") && !l.contains("MTTS [s]"))
            .count();
        assert_eq!(mtts_lines, 1, "{}", r.stdout);
        assert!(!r.stdout.contains("(root)"), "{}", r.stdout);
        let leaves = format!(
            "the plan's tree; {} leaves as written, returns included",
            children + 1
        );
        assert!(r.stdout.contains(&leaves), "{}", r.stdout);
        assert!(
            r.stdout.contains(&format!("engine:  {engine} ")),
            "{}",
            r.stdout
        );
    }
}

#[test]
fn analyze_rejects_files_that_are_neither_tree_nor_plan() {
    let dir = tempfile::tempdir().unwrap();
    let model = write(
        &dir,
        "model.json",
        r#"{"schema": "person-search/model/2", "cells": []}"#,
    );
    let r = run(&["analyze", s(&model)]);
    assert_clean_failure(
        &r,
        &["model.json: schema \"person-search/model/2\" is not a plan"],
    );
    let plan = write(&dir, "plan.json", r#"{"schema": "person-search/plan/1"}"#);
    let r = run(&["analyze", s(&plan)]);
    assert_clean_failure(&r, &["plan.json: tree: missing"]);
    let plan = write(
        &dir,
        "plan2.json",
        r#"{"schema": "person-search/plan/1", "tree": {"type": "sequence", "children": [
            {"type": "action", "name": "a", "p_success": 1.5, "mu": 1, "nu": 1}]}}"#,
    );
    let r = run(&["analyze", s(&plan)]);
    assert_clean_failure(&r, &["plan2.json: tree.children[0].p_success"]);
}
