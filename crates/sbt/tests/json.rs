//! The tree JSON of docs/formats.md §6: round trips, and one clear message for every kind of bad input.

use person_search_sbt::json::{parse_tree, tree_from_value, tree_to_string, tree_to_value};
use person_search_sbt::{
    Composition, GridLaw, HybridFailure, JsonLeaf, Law, LeafLaw, Tree, Tuple, compose,
};

use crate::util::{assert_close, cond, det, exp};

const TREE_EXAMPLE: &str = r#"{"type": "sequence", "children": [
  {"type": "fallback", "children": [
    {"type": "action", "name": "A1", "p_success": 0.8, "mu": 0.1, "nu": 0.5},
    {"type": "action", "name": "A2", "p_success": 0.6, "mu": 0.05, "nu": 0.2}]}]}"#;

#[test]
fn reads_the_spec_example() {
    let t = parse_tree(TREE_EXAMPLE).unwrap();
    let (root, nodes) = compose(&t, Composition::ClosedForm).unwrap();
    assert_close(root.p_success(), 0.92, 1e-12, "p_s");
    assert_close(root.mtts().unwrap(), 11.5652174, 1e-7, "MTTS");
    assert_eq!(nodes.len(), 2);
    assert_eq!(nodes[1].path_string, "children[0]");
    let leaves = t.leaves();
    assert_eq!(leaves[0].name, "A1");
    assert!(matches!(leaves[1].law, Law::Exponential(_)));
}

#[test]
fn round_trips_every_law_and_extra_keys() {
    let mut planner_leaf = JsonLeaf::new(
        "W_3",
        HybridFailure::new(0.02, 0.02 / -(0.1_f64).ln()).unwrap(),
    );
    planner_leaf
        .extra
        .insert("place".to_owned(), serde_json::json!({"id": 3, "x": 1.5}));
    let grid = GridLaw::from_pmfs(0.5, vec![0.0, 0.25, 0.25], vec![0.1, 0.0, 0.0, 0.4]).unwrap();
    let grid_tuple = grid
        .clone()
        .with_tuple(Tuple::action(0.5, Some(0.01), Some(0.3)).unwrap());
    let tree = Tree::Sequence(vec![
        Tree::Fallback(vec![
            Tree::Leaf(JsonLeaf::new("e", exp(0.8, 0.1, 0.5))),
            Tree::Leaf(JsonLeaf::new("never", exp(0.0, 0.1, 0.5))),
            Tree::Leaf(JsonLeaf::new(
                "no-nu",
                person_search_sbt::Exponential::new(1.0, Some(0.3), None).unwrap(),
            )),
            Tree::Leaf(planner_leaf),
            Tree::Leaf(JsonLeaf::new("d", det(0.3, 4.0, 2.5))),
            Tree::Leaf(JsonLeaf::new(
                "r",
                person_search_sbt::HybridSuccess::new(0.025, 0.005).unwrap(),
            )),
            Tree::Leaf(JsonLeaf::new("g", grid)),
            Tree::Leaf(JsonLeaf::new("g2", grid_tuple)),
        ]),
        Tree::Leaf(JsonLeaf::new("c", cond(0.25))),
    ]);
    let text = tree_to_string(&tree).unwrap();
    let back = parse_tree(&text).unwrap();
    assert_eq!(back, tree);
    // The same bytes every time, "type" first.
    assert_eq!(tree_to_string(&back).unwrap(), text);
    assert!(text.starts_with("{\n  \"type\": \"sequence\",\n  \"children\": ["));
    assert!(text.contains("\"law\": \"hybrid-failure\""));
    assert!(text.contains("\"place\": {"));
    // Through serde_json::Value too.
    let v = tree_to_value(&tree).unwrap();
    assert_eq!(tree_from_value(&v).unwrap(), tree);
    // Tuples survive.
    let g2 = &back.leaves()[7].law;
    assert_close(g2.tuple().mu().unwrap(), 0.01, 1e-15, "grid SBT μ");
}

#[test]
fn hybrid_leaf_with_its_implied_probability() {
    let t = parse_tree(
        r#"{"type": "action", "name": "W", "law": "hybrid-failure",
            "p_success": 0.9, "mu": 0.02, "nu": 0.008685889638065036, "timeout": 115.13}"#,
    )
    .unwrap();
    let Tree::Leaf(l) = &t else { panic!() };
    assert_close(l.tuple().p_success(), 0.9, 1e-12, "p_s");
    assert_eq!(l.extra["timeout"], serde_json::json!(115.13));
}

/// (input, the one expected message).
const BAD: &[(&str, &str)] = &[
    (
        "",
        "invalid JSON: EOF while parsing a value at line 1 column 0",
    ),
    (
        "{",
        "invalid JSON: EOF while parsing an object at line 1 column 1",
    ),
    (
        r#"{"type": "sequence", "children": []} x"#,
        "invalid JSON: trailing characters at line 1 column 38",
    ),
    (
        r#"{"type": "action", "name": "a", "p_success": NaN}"#,
        "invalid JSON: expected value at line 1 column 46",
    ),
    (
        r#"{"type": "action", "name": "a", "p_success": 1e999}"#,
        "invalid JSON: number out of range at line 1 column 50",
    ),
    ("[]", "expected a tree node (a JSON object), found an array"),
    (
        "3",
        "expected a tree node (a JSON object), found the number 3",
    ),
    (
        r#"{"children": []}"#,
        "type: missing (expected \"sequence\", \"fallback\", \"action\" or \"condition\")",
    ),
    (
        r#"{"type": 1}"#,
        "type: expected a string, found the number 1",
    ),
    (
        r#"{"type": "selector", "children": []}"#,
        "type: expected \"sequence\", \"fallback\", \"action\" or \"condition\", found \"selector\"",
    ),
    (
        r#"{"type": "sequence"}"#,
        "children: missing (a sequence node needs an array of child nodes)",
    ),
    (
        r#"{"type": "fallback", "children": {}}"#,
        "children: expected an array of child nodes, found an object",
    ),
    (
        r#"{"type": "sequence", "children": []}"#,
        "children: a sequence node needs at least one child",
    ),
    (
        r#"{"type": "sequence", "children": [{"type": "fallback", "children": []}]}"#,
        "children[0].children: a fallback node needs at least one child",
    ),
    (
        r#"{"type": "sequence", "children": [null]}"#,
        "children[0]: expected a tree node (a JSON object), found null",
    ),
    (
        r#"{"type": "sequence", "chlidren": []}"#,
        "chlidren: unknown key on a sequence node (expected type, children and name)",
    ),
    (
        r#"{"type": "sequence", "name": 5, "children": []}"#,
        "name: expected a string, found the number 5",
    ),
    (
        r#"{"type": "sequence", "children": [{"type": "fallback", "children": [
            {"type": "action", "name": "a", "p_success": 0.5, "mu": 1, "nu": 1},
            {"type": "action", "name": "b", "p_success": 1.2, "mu": 1, "nu": 1}]}]}"#,
        "children[0].children[1].p_success: expected a probability in [0, 1], found 1.2",
    ),
    (
        r#"{"type": "action", "name": "a", "p_success": -0.1, "mu": 1, "nu": 1}"#,
        "p_success: expected a probability in [0, 1], found -0.1",
    ),
    (
        r#"{"type": "action", "name": "a", "mu": 1, "nu": 1}"#,
        "p_success: missing (a probability in [0, 1])",
    ),
    (
        r#"{"type": "action", "name": "a", "p_success": "0.5", "mu": 1, "nu": 1}"#,
        "p_success: expected a number, found the string \"0.5\"",
    ),
    (
        r#"{"type": "action", "p_success": 0.5, "mu": 1, "nu": 1}"#,
        "name: missing (expected a string)",
    ),
    (
        r#"{"type": "action", "name": ["a"], "p_success": 0.5, "mu": 1, "nu": 1}"#,
        "name: expected a string, found an array",
    ),
    (
        r#"{"type": "action", "name": "a", "p_success": 0.5, "mu": 0, "nu": 1}"#,
        "mu: expected a positive finite rate (1/s), found 0",
    ),
    (
        r#"{"type": "action", "name": "a", "p_success": 0.5, "mu": 1, "nu": -2}"#,
        "nu: expected a positive finite rate (1/s), found -2",
    ),
    (
        r#"{"type": "action", "name": "a", "p_success": 0.5, "mu": 1}"#,
        "nu: missing rate: required because the outcome has probability 0.5 > 0",
    ),
    (
        r#"{"type": "action", "name": "a", "p_success": 0.5, "mu": true, "nu": 1}"#,
        "mu: expected a number, found a boolean (true)",
    ),
    (
        r#"{"type": "action", "name": "a", "p_success": 0.5, "p_failure": 0.6, "mu": 1, "nu": 1}"#,
        "p_failure: p_success + p_failure must be 1 (within 1e-12), found 0.5 + 0.6 = 1.1",
    ),
    (
        r#"{"type": "action", "name": "a", "law": "gaussian", "p_success": 0.5}"#,
        "law: expected \"exponential\", \"deterministic\", \"hybrid-success\", \"hybrid-failure\" or \"grid\", found \"gaussian\"",
    ),
    (
        r#"{"type": "action", "name": "a", "law": "hybrid-failure", "p_success": 0.5, "mu": 0.02}"#,
        "nu: missing (a positive rate, required for law \"hybrid-failure\")",
    ),
    (
        r#"{"type": "action", "name": "a", "law": "hybrid-failure", "p_success": 0.5, "mu": 0.02, "nu": 0.01}"#,
        "p_success: inconsistent with mu and nu for law \"hybrid-failure\": expected 1 - exp(-mu/nu) = 0.8646647167633873, found 0.5",
    ),
    (
        r#"{"type": "action", "name": "a", "p_success": 0.5, "mu": 1, "nu": 1, "dt": 1}"#,
        "dt: not allowed unless law is \"grid\"",
    ),
    (
        r#"{"type": "action", "name": "a", "p_success": 0.5, "mu": 1, "nu": 1, "children": []}"#,
        "children: not allowed on an action (only sequence and fallback nodes have children)",
    ),
    (
        r#"{"type": "action", "name": "g", "law": "grid", "dt": 1, "success_pmf": [0.5, "x"], "failure_pmf": [0.5]}"#,
        "success_pmf[1]: expected a number, found the string \"x\"",
    ),
    (
        r#"{"type": "action", "name": "g", "law": "grid", "dt": 1, "success_pmf": [0.5, -0.1], "failure_pmf": [0.5]}"#,
        "success_pmf[1]: expected a probability >= 0, found -0.1",
    ),
    (
        r#"{"type": "action", "name": "g", "law": "grid", "dt": 1, "success_pmf": [0.5], "failure_pmf": [0.4]}"#,
        "success and failure probabilities must sum to 1 (within 1e-12), found 0.5 + 0.4 = 0.9",
    ),
    (
        r#"{"type": "action", "name": "g", "law": "grid", "dt": 0, "success_pmf": [1], "failure_pmf": []}"#,
        "dt: expected a positive number of seconds, found 0",
    ),
    (
        r#"{"type": "action", "name": "g", "law": "grid", "dt": 1, "failure_pmf": [1]}"#,
        "success_pmf: missing (an array of probabilities, one per grid step)",
    ),
    (
        r#"{"type": "condition", "name": "c", "p_success": 2}"#,
        "p_success: expected a probability in [0, 1], found 2",
    ),
    (
        r#"{"type": "condition", "name": "c"}"#,
        "p_success: missing (a probability in [0, 1])",
    ),
    (
        r#"{"type": "condition", "name": "c", "p_success": 0.5, "mu": 1}"#,
        "mu: not allowed on a condition (conditions take no time)",
    ),
];

#[test]
fn bad_input_gives_one_clear_message() {
    for (input, expected) in BAD {
        let e = parse_tree(input).expect_err(input).to_string();
        assert_eq!(&e, expected, "input: {input}");
        assert!(!e.contains('\n'), "one line: {e}");
    }
}

#[test]
fn deep_nesting_is_refused() {
    let nest = |depth: usize| {
        let mut s = String::new();
        for _ in 0..depth {
            s.push_str(r#"{"type": "sequence", "children": ["#);
        }
        s.push_str(r#"{"type": "condition", "name": "c", "p_success": 1}"#);
        for _ in 0..depth {
            s.push_str("]}");
        }
        s
    };
    assert!(parse_tree(&nest(49)).is_ok());
    let e = parse_tree(&nest(55)).unwrap_err().to_string();
    assert!(
        e.ends_with("children[0]: control nodes nested deeper than 50 levels"),
        "{e}"
    );
    let e = parse_tree(&nest(10_000)).unwrap_err().to_string();
    assert!(
        e.starts_with("invalid JSON: recursion limit exceeded"),
        "{e}"
    );
}

#[test]
fn every_truncation_and_corruption_is_an_error_not_a_panic() {
    let text = tree_to_string(&parse_tree(TREE_EXAMPLE).unwrap()).unwrap();
    let text = text.trim_end();
    for (i, _) in text.char_indices() {
        let r = parse_tree(&text[..i]);
        assert!(r.is_err(), "prefix of {i} bytes parsed");
    }
    // Replace each value-ish character in turn.
    let bytes = text.as_bytes();
    for i in 0..bytes.len() {
        for c in [b'0', b'-', b'"', b'}', b'9'] {
            let mut b = bytes.to_vec();
            b[i] = c;
            if let Ok(s) = std::str::from_utf8(&b) {
                let _ = parse_tree(s);
            }
        }
    }
}
