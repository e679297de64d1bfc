//! The whole chain on real data (skipped with a printed reason when `../shared/data` is absent):
//! ATC map + imported ATC rates → plan; ETH `eth` and `hotel` tracks → import → learn → plan.

use std::path::Path;

use crate::util::{run, shared_data};

fn plan_ok(map: &Path, model: &Path, at: &str, extra: &[&str], out: &Path) -> serde_json::Value {
    let mut args = vec![
        "plan",
        "--map",
        map.to_str().unwrap(),
        "--model",
        model.to_str().unwrap(),
        "--at",
        at,
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let r = run(&args);
    assert_eq!(r.code, Some(0), "{r:?}");
    let plan: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("plan.json")).unwrap()).unwrap();
    let p = plan["prediction"]["p_success_at_t_max"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&p));
    assert!(
        plan["places"].as_array().unwrap().len() >= 2,
        "{}: no place sampled",
        out.display()
    );
    plan
}

#[test]
fn plan_on_the_atc_map_with_imported_rates() {
    let Some(data) = shared_data("plan_on_the_atc_map_with_imported_rates") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let atc = data.join("atc_copa_map");
    let r = run(&[
        "import",
        "atc-grid",
        atc.join("grid_atc_50cm_60min_train_xy.csv")
            .to_str()
            .unwrap(),
        "--map",
        atc.join("atc_map_pgm.yaml").to_str().unwrap(),
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert_eq!(r.code, Some(0), "{r:?}");
    let plan = plan_ok(
        &atc.join("atc_map_pgm.yaml"),
        &dir.path().join("model.json"),
        "15,-10",
        &["--bin", "5"],
        &dir.path().join("plan"),
    );
    assert_eq!(plan["time_bin"], 5);
    assert_eq!(plan["candidates"], 1457);
    // Places lie inside the rate grid's sub-area (x 3.5…28, y −20…2).
    for p in plan["places"].as_array().unwrap().iter().skip(1) {
        let (x, y) = (p["x"].as_f64().unwrap(), p["y"].as_f64().unwrap());
        assert!(
            (3.0..=28.5).contains(&x) && (-20.5..=2.5).contains(&y),
            "{p}"
        );
    }
}

#[test]
fn plan_on_eth_and_hotel_with_learned_models() {
    let Some(data) = shared_data("plan_on_eth_and_hotel_with_learned_models") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    for (scene, at) in [("eth", "2,3"), ("hotel", "0,-3")] {
        let d = dir.path().join(scene);
        let src = data.join("eth_ucy").join(scene);
        let r = run(&[
            "import",
            "eth-ucy",
            src.join("obsmat.txt").to_str().unwrap(),
            "--out",
            d.to_str().unwrap(),
        ]);
        assert_eq!(r.code, Some(0), "{r:?}");
        let map = src.join("map_world.yaml");
        let model = d.join("model.json");
        let r = run(&[
            "learn",
            "--map",
            map.to_str().unwrap(),
            "--tracks",
            d.join("tracks.csv").to_str().unwrap(),
            "--static",
            "--out",
            model.to_str().unwrap(),
        ]);
        assert_eq!(r.code, Some(0), "{r:?}");
        let plan = plan_ok(&map, &model, at, &[], &d.join("plan"));
        assert_eq!(plan["strategy"], "psbt");
    }
}
