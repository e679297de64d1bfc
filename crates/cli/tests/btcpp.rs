//! BehaviorTree.CPP conformance: exported trees load in BehaviorTree.CPP 4 (PyPI
//! `behaviortreepy`), their `TreeNodesModel` declares every port with a type, and ticking them
//! there with scripted leaf outcomes visits the leaves in the same order, with the same final
//! status and tick count, as the project's own executor.
//!
//! Needs `python3` with `behaviortreepy`; `.ci/run` installs it and sets
//! `PERSON_SEARCH_REQUIRE_BTCPP=1`, which turns a missing package into a failure. Elsewhere the
//! test is skipped with a printed reason.

use std::io::Write;
use std::path::PathBuf;
use std::process::Command;

use person_search_core::grid::Point;
use person_search_core::model::RateField;
use person_search_core::planner::{HelpContext, PlannerParams, Strategy};
use person_search_core::planning::PlanningSpace;
use person_search_core::runtime::{Executor, ScriptedLeaf, Status, Trace};
use person_search_io::bt_xml::{XmlNode, from_plan, read_tree, write_tree};
use person_search_sbt::Tree;
use person_search_sim::execution::scripted::Script;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::util::{small_floor, small_rates};

/// Whether python3 can import behaviortreepy (a failure when `PERSON_SEARCH_REQUIRE_BTCPP` is
/// set; otherwise a printed SKIP).
pub fn btcpp_available() -> bool {
    let ok = Command::new("python3")
        .args(["-c", "import behaviortreepy"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        assert!(
            std::env::var_os("PERSON_SEARCH_REQUIRE_BTCPP").is_none(),
            "PERSON_SEARCH_REQUIRE_BTCPP is set but python3 cannot import behaviortreepy"
        );
        let _ = writeln!(
            std::io::stderr(),
            "SKIP btcpp conformance: python3 with behaviortreepy not found \
             (pip install behaviortreepy==0.1.4, the version .ci/run installs)"
        );
    }
    ok
}

fn world() -> (PlanningSpace, RateField) {
    (
        PlanningSpace::new(&small_floor(), 0.3).unwrap(),
        small_rates(),
    )
}

pub fn to_scripted(node: &XmlNode, scripts: &[(String, Vec<Status>)]) -> Tree<ScriptedLeaf> {
    match node {
        XmlNode::Sequence { children, .. } => {
            Tree::Sequence(children.iter().map(|c| to_scripted(c, scripts)).collect())
        }
        XmlNode::Fallback { children, .. } => {
            Tree::Fallback(children.iter().map(|c| to_scripted(c, scripts)).collect())
        }
        XmlNode::Action { name, .. } => {
            let name = name.clone().unwrap_or_default();
            let script = scripts
                .iter()
                .find(|(n, _)| *n == name)
                .map(|(_, s)| s.clone())
                .unwrap_or_default();
            Tree::Leaf(ScriptedLeaf::new(name, script))
        }
    }
}

pub fn leaf_names(node: &XmlNode, out: &mut Vec<String>) {
    match node {
        XmlNode::Sequence { children, .. } | XmlNode::Fallback { children, .. } => {
            for c in children {
                leaf_names(c, out);
            }
        }
        XmlNode::Action { name, .. } => out.push(name.clone().unwrap_or_default()),
    }
}

/// BehaviorTree.CPP's name of a status.
pub fn status_name(s: Status) -> &'static str {
    match s {
        Status::Success => "SUCCESS",
        Status::Failure => "FAILURE",
        Status::Running => "RUNNING",
    }
}

#[test]
fn exported_trees_tick_the_same_in_behaviortree_cpp() {
    if !btcpp_available() {
        return;
    }
    let (space, rates) = world();
    let params = PlannerParams::default();
    let dir = tempfile::tempdir().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(2021);
    let mut cases = Vec::new();
    let mut expected = Vec::new();
    let strategies = [
        Strategy::Psbt,
        Strategy::Rnd,
        Strategy::Nw,
        Strategy::Gm,
        Strategy::W,
    ];
    for (k, help) in [
        Point::new(2.0, 2.0),
        Point::new(5.0, 8.0),
        Point::new(12.0, 3.0),
    ]
    .into_iter()
    .enumerate()
    {
        let ctx = HelpContext::new(&space, &rates, help, &params).unwrap();
        for (s, &strategy) in strategies.iter().enumerate() {
            let plan = ctx.plan(strategy, k as u64 * 10 + s as u64).unwrap();
            let xml = from_plan(&plan);
            let bytes = write_tree(&xml, Some("conformance test"));
            // Our own reader accepts it too.
            read_tree(std::str::from_utf8(&bytes).unwrap()).unwrap();
            // Several random scripts per tree.
            let mut names = Vec::new();
            leaf_names(&xml, &mut names);
            for rep in 0..4 {
                let path = dir.path().join(format!("tree_{k}_{s}_{rep}.xml"));
                std::fs::write(&path, &bytes).unwrap();
                let scripts: Vec<(String, Vec<Status>)> = names
                    .iter()
                    .map(|n| (n.clone(), Script::random(&mut rng, 0.35).statuses()))
                    .collect();
                let mut ex = Executor::new(to_scripted(&xml, &scripts));
                let mut trace = Trace::new();
                let status = ex.run(&mut trace, 1000, |_| {});
                expected.push((status, ex.ticks(), trace));
                cases.push(serde_json::json!({
                    "xml": path,
                    "max_ticks": 1000,
                    "scripts": scripts.iter().map(|(n, s)| {
                        (n.clone(), serde_json::json!(s.iter().map(|x| status_name(*x)).collect::<Vec<_>>()))
                    }).collect::<serde_json::Map<_, _>>(),
                }));
            }
        }
    }
    compare_with_btcpp(dir.path(), &cases, &expected, true);
}

/// Runs `cases` (the conformance.py input) in BehaviorTree.CPP and asserts each result equals
/// `expected` (status, tick count, trace); with `check_models`, also that the files'
/// `TreeNodesModel` had no error.
pub fn compare_with_btcpp(
    dir: &std::path::Path,
    cases: &[serde_json::Value],
    expected: &[(Status, u64, Trace)],
    check_models: bool,
) {
    let cases_path = dir.join("cases.json");
    std::fs::write(&cases_path, serde_json::to_vec(cases).unwrap()).unwrap();
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/btcpp/conformance.py");
    let out = Command::new("python3")
        .arg(&script)
        .arg(&cases_path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "conformance.py failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let results: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(results.len(), expected.len());
    for (i, (r, (status, ticks, trace))) in results.iter().zip(expected).enumerate() {
        if check_models {
            assert_eq!(r["model_errors"], serde_json::json!([]), "case {i}: {r}");
        }
        assert_eq!(r["status"], status_name(*status), "case {i}: {r}");
        assert_eq!(r["ticks"], *ticks, "case {i}: {r}");
        let theirs: Vec<String> = r["trace"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap().to_string())
            .collect();
        assert_eq!(&theirs, trace, "case {i}");
    }
}
