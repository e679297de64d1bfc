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

use person_search_core::grid::{GridGeometry, Occupancy, OccupancyGrid, Point};
use person_search_core::model::RateField;
use person_search_core::planner::{HelpContext, PlannerParams, Strategy};
use person_search_core::planning::PlanningSpace;
use person_search_core::runtime::{Executor, ScriptedLeaf, Status, Trace};
use person_search_io::bt_xml::{XmlNode, from_plan, read_tree, write_tree};
use person_search_sbt::Tree;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn btcpp_available() -> bool {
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
             (pip install behaviortreepy)"
        );
    }
    ok
}

/// A small floor: 20 m × 10 m at 0.1 m with a wall and a door, busy on the right.
fn world() -> (PlanningSpace, RateField) {
    let g = GridGeometry::new(200, 100, 0.1, [0.0; 3]).unwrap();
    let mut cells = vec![Occupancy::Free; g.len()];
    for j in 0..100 {
        for i in 0..200 {
            let c = g.cell_centre(i, j);
            let outer = c.x < 0.2 || c.x > 19.8 || c.y < 0.2 || c.y > 9.8;
            let wall = (9.9..=10.1).contains(&c.x) && !(4.0..=5.5).contains(&c.y);
            if outer || wall {
                cells[g.index(i, j)] = Occupancy::Occupied;
            }
        }
    }
    let grid = OccupancyGrid::from_cells(g, cells).unwrap();
    let mg = GridGeometry::new(20, 10, 1.0, [0.0; 3]).unwrap();
    let rates = (0..mg.len())
        .map(|k| {
            let c = mg.index_centre(k);
            0.0005 + 0.01 * (-(c.x - 16.0).powi(2) / 6.0).exp()
        })
        .collect();
    (
        PlanningSpace::new(&grid, 0.3).unwrap(),
        RateField::new(mg, 0, rates),
    )
}

fn to_scripted(node: &XmlNode, scripts: &[(String, Vec<Status>)]) -> Tree<ScriptedLeaf> {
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

fn leaf_names(node: &XmlNode, out: &mut Vec<String>) {
    match node {
        XmlNode::Sequence { children, .. } | XmlNode::Fallback { children, .. } => {
            for c in children {
                leaf_names(c, out);
            }
        }
        XmlNode::Action { name, .. } => out.push(name.clone().unwrap_or_default()),
    }
}

fn status_name(s: Status) -> &'static str {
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
                    .map(|n| {
                        let running = rng.random_range(0..4);
                        let mut v = vec![Status::Running; running];
                        v.push(if rng.random::<f64>() < 0.35 {
                            Status::Success
                        } else {
                            Status::Failure
                        });
                        (n.clone(), v)
                    })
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
    let cases_path = dir.path().join("cases.json");
    std::fs::write(&cases_path, serde_json::to_vec(&cases).unwrap()).unwrap();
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
    for (i, (r, (status, ticks, trace))) in results.iter().zip(&expected).enumerate() {
        assert_eq!(r["model_errors"], serde_json::json!([]), "case {i}: {r}");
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
