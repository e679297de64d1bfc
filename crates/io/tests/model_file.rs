//! The model file: write → read round trip, and every corruption refused naming the field.

use std::path::Path;

use person_search_core::grid::GridGeometry;
use person_search_core::model::{FoundLayer, FoundParams, LearnParams, ModelParams, PeopleModel};
use person_search_io::model_file::{
    ModelFileError, ModelMeta, model_json, parse_model, read_model, write_model,
};

/// A model with awkward values everywhere (deterministic xorshift, no RNG crate needed).
fn awkward_model() -> PeopleModel {
    let g = GridGeometry::new(7, 5, 0.5, [-3.25, 12.0, 2.9]).unwrap();
    let params = ModelParams {
        cell_size: 0.5,
        bin_length: 1800.0,
        period: 7200.0,
        alpha0: 0.7,
        beta0: 1.3,
        max_variance: 1e-3,
    };
    let mut m = PeopleModel::new(g, &params).unwrap();
    let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    for bin in 0..4 {
        for cell in 0..g.len() {
            if next() < 0.7 {
                m.observe(
                    cell,
                    bin,
                    next() * 1e4,
                    (next() * 50.0).floor() + next() * 1e-9,
                );
            }
        }
    }
    m
}

fn meta() -> ModelMeta {
    ModelMeta {
        source: "test \"quoted\" ünïcode".into(),
        learning: Some(LearnParams {
            time_offset: 28_800.0,
            ..LearnParams::default()
        }),
    }
}

#[test]
fn round_trip_is_identical() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("model.json");
    let m = awkward_model();
    write_model(&f, &m, &meta()).unwrap();
    let (back, back_meta) = read_model(&f).unwrap();
    assert_eq!(back, m);
    assert_eq!(back_meta, meta());
    // Bit-identical values and byte-identical files.
    for (a, b) in m.alpha_values().iter().zip(back.alpha_values().iter()) {
        assert_eq!(a.to_bits(), b.to_bits());
    }
    let again = dir.path().join("again.json");
    write_model(&again, &back, &back_meta).unwrap();
    assert_eq!(std::fs::read(&f).unwrap(), std::fs::read(&again).unwrap());
    // An imported model (no learning parameters) too.
    let plain = ModelMeta::default();
    let (b2, m2) = parse_model(Path::new("x.json"), &model_json(&m, &plain)).unwrap();
    assert_eq!((b2, m2), (m, plain));
}

#[test]
fn an_infinite_variance_threshold_round_trips_as_null() {
    // `learn --max-variance inf` (every cell admitted): JSON has no infinity, so it is written
    // as null and read back as infinity, by both readers.
    let g = GridGeometry::new(3, 2, 1.0, [0.0, 0.0, 0.0]).unwrap();
    let params = ModelParams {
        bin_length: 43_200.0,
        max_variance: f64::INFINITY,
        ..ModelParams::default()
    };
    let mut m = PeopleModel::new(g, &params).unwrap();
    m.observe(1, 1, 99.0, 3.0);
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("model.json");
    write_model(&f, &m, &meta()).unwrap();
    let text = std::fs::read_to_string(&f).unwrap();
    assert!(text.contains("\"max_variance\": null"), "{text}");
    let (back, _) = read_model(&f).unwrap();
    assert_eq!(back.params().max_variance, f64::INFINITY);
    assert_eq!(back, m);
    let (one, _) = person_search_io::model_file::read_model_bin(&f, &|_| Some(1)).unwrap();
    assert_eq!(one.params().max_variance, f64::INFINITY);
}

#[test]
fn the_text_is_the_documented_format() {
    let g = GridGeometry::new(2, 1, 1.0, [0.0, 0.0, 0.0]).unwrap();
    let params = ModelParams {
        bin_length: 43_200.0,
        ..ModelParams::default()
    };
    let mut m = PeopleModel::new(g, &params).unwrap();
    m.observe(1, 1, 99.0, 3.0);
    let text = model_json(&m, &ModelMeta::default());
    let want = "{\n  \"schema\": \"person-search/model/2\",\n  \"source\": \"\",\n  \"grid\": \
                {\"width\": 2, \"height\": 1, \"cell_size\": 1, \"origin\": [0,0,0]},\n  \
                \"time\": {\"bins\": 2, \"bin_length\": 43200, \"period\": 86400},\n  \
                \"prior\": {\"alpha\": 1, \"beta\": 1},\n  \"max_variance\": \
                0.0002777777777777778,\n  \"learning\": null,\n  \"alpha\": [\n    [1,1],\n    \
                [1,4]\n  ],\n  \"beta\": [\n    [1,1],\n    [1,100]\n  ]\n}\n";
    assert_eq!(text, want);
    // The same file as version 1 wrote it still loads, to the same model.
    let v1 = want.replace("person-search/model/2", "person-search/model/1");
    let (back, _) = parse_model(Path::new("v1.json"), &v1).unwrap();
    assert_eq!(back, m);
    assert!(back.found().is_none());
}

/// A model with a found-person layer of awkward counts.
fn found_model() -> PeopleModel {
    let mut m = awkward_model();
    let g = *m.geometry();
    let mut layer = FoundLayer::new(FoundParams::default(), g.len(), 4).unwrap();
    for bin in 0..4 {
        for cell in 0..g.len() {
            let k = (bin * 31 + cell * 7) as f64;
            let c = layer.at_mut(cell, bin);
            c.wait_exposure = 10.0 * k + 0.125;
            c.wait_present = 0.3 * k;
            c.wait_n = (k / 9.0).floor();
            for d in 0..8 {
                c.search_n[d] = ((k + d as f64) / 5.0).floor();
                c.search_exposure[d] = 2.0 * (k + d as f64) + 1.0 / 3.0;
            }
        }
    }
    layer
        .finish(
            vec![0.0, 0.5, 1.25, 1.0 / 3.0],
            vec![0.0, 0.5, 1.25, 1.0 / 3.0],
        )
        .unwrap();
    m.set_found(layer).unwrap();
    m
}

#[test]
fn the_found_layer_round_trips_and_is_checked() {
    let m = found_model();
    let text = model_json(&m, &meta());
    assert!(text.contains("\"schema\": \"person-search/model/2\""));
    let (back, _) = parse_model(Path::new("f.json"), &text).unwrap();
    assert_eq!(back, m);
    assert_eq!(model_json(&back, &meta()), text, "byte-identical rewrite");
    let value: serde_json::Value = serde_json::from_str(&text).unwrap();
    let edit = |f: &dyn Fn(&mut serde_json::Value)| {
        let mut v = value.clone();
        f(&mut v);
        serde_json::to_string(&v).unwrap()
    };
    let cases: Vec<(String, Vec<&str>)> = vec![
        (
            edit(&|v| v["found"]["wait_n"][2][3] = (-1.0).into()),
            vec!["f.json", "found.wait_n[2][3]", ">= 0"],
        ),
        (
            edit(&|v| v["found"]["search_exposure"][1][7][4] = "x".into()),
            vec!["f.json", "field `found`", "invalid type"],
        ),
        (
            edit(&|v| v["found"]["wait_present"][0][5] = 1e9.into()),
            vec![
                "f.json",
                "found.wait_present",
                "at most found.wait_exposure",
            ],
        ),
        (
            edit(&|v| v["found"]["params"]["confirm_time"] = 0.into()),
            vec!["f.json", "found.params.confirm_time", "positive"],
        ),
        (
            edit(&|v| {
                v["found"]["params"]
                    .as_object_mut()
                    .unwrap()
                    .remove("flicker");
            }),
            vec!["f.json", "found.params", "has no `flicker`", "confirm_time"],
        ),
        (
            edit(&|v| v["found"]["params"]["tau"] = 3.into()),
            vec!["f.json", "found.params", "unknown field `tau`"],
        ),
        (
            edit(&|v| v["found"]["wait_dispersion"] = serde_json::json!([0, 0])),
            vec!["f.json", "found.wait_dispersion", "expected 4"],
        ),
        (
            edit(&|v| v["found"]["search_n"][0] = serde_json::json!([[0]])),
            vec!["f.json", "found.search_n[0]", "heading arrays"],
        ),
        (
            edit(&|v| {
                v["schema"] = "person-search/model/1".into();
            }),
            vec!["f.json", "found", "not part of person-search/model/1"],
        ),
    ];
    for (k, (text, pieces)) in cases.iter().enumerate() {
        let msg = parse_model(Path::new("f.json"), text)
            .unwrap_err()
            .to_string();
        for p in pieces {
            assert!(msg.contains(p), "case {k}: {msg:?} lacks {p:?}");
        }
    }
}

#[test]
fn learned_local_shapes_round_trip_and_files_without_them_still_load() {
    let plain = found_model();
    let mut m = plain.clone();
    let mut layer = m.found().unwrap().clone();
    layer
        .set_local_shapes(vec![
            (2.5, 0.75),
            (1000.0, 0.05),
            (1.0 / 3.0, 7.0),
            (30.0, 3.0),
        ])
        .unwrap();
    m.set_found(layer).unwrap();
    assert_ne!(m, plain, "the shapes change the priors");
    let text = model_json(&m, &meta());
    assert!(
        text.contains("\"local_shapes\": [[2.5,0.75], [1000,0.05]"),
        "{text}"
    );
    let (back, _) = parse_model(Path::new("s.json"), &text).unwrap();
    assert_eq!(back, m);
    assert_eq!(model_json(&back, &meta()), text, "byte-identical rewrite");
    // Without the key (older files), the shapes are fitted at load: the layer as before.
    let old = model_json(&plain, &meta());
    assert!(!old.contains("local_shapes"));
    assert_eq!(parse_model(Path::new("o.json"), &old).unwrap().0, plain);
    let value: serde_json::Value = serde_json::from_str(&text).unwrap();
    for (shapes, pieces) in [
        (
            serde_json::json!([[1, 1]]),
            vec!["s.json", "found.local_shapes", "4"],
        ),
        (
            serde_json::json!([[1, 1], [1, 1], [0, 1], [1, 1]]),
            vec!["s.json", "found.local_shapes[2]", "[0.05, 1000]"],
        ),
        (
            serde_json::json!([[1, 1], [1, 1], [1, 1], [1, 2000]]),
            vec!["s.json", "found.local_shapes[3]", "[0.05, 1000]"],
        ),
    ] {
        let mut v = value.clone();
        v["found"]["local_shapes"] = shapes;
        let msg = parse_model(Path::new("s.json"), &serde_json::to_string(&v).unwrap())
            .unwrap_err()
            .to_string();
        for p in pieces {
            assert!(msg.contains(p), "{msg:?} lacks {p:?}");
        }
    }
}

#[test]
fn corrupt_files_are_refused_naming_the_field() {
    let good = model_json(&awkward_model(), &meta());
    let value: serde_json::Value = serde_json::from_str(&good).unwrap();
    let edit = |f: &dyn Fn(&mut serde_json::Value)| {
        let mut v = value.clone();
        f(&mut v);
        serde_json::to_string(&v).unwrap()
    };
    // (text, pieces of the message)
    let cases: Vec<(String, Vec<&str>)> = vec![
        (String::new(), vec!["m.json", "not a model file", "EOF"]),
        (
            good[..good.len() / 2].to_string(),
            vec!["m.json", "not a model file"],
        ),
        ("[1, 2]".into(), vec!["expected a JSON object"]),
        (
            edit(&|v| v["schema"] = "person-search/model/0".into()),
            vec![
                "field `schema`",
                "person-search/model/0",
                "person-search/model/1",
            ],
        ),
        (edit(&|v| v["schema"] = 7.into()), vec!["field `schema`"]),
        (
            // Another kind of file (the demo's truth) is named by its schema, not by the
            // first key a model lacks.
            r#"{"schema": "person-search/truth/1", "areas": []}"#.into(),
            vec![
                "field `schema`",
                "person-search/truth/1",
                "person-search/model/2",
            ],
        ),
        (
            edit(&|v| {
                v.as_object_mut().unwrap().remove("schema");
            }),
            vec!["field `schema`: missing"],
        ),
        (
            edit(&|v| {
                v.as_object_mut().unwrap().remove("grid");
            }),
            vec!["field `grid`: missing"],
        ),
        (
            edit(&|v| v["colour"] = "red".into()),
            vec!["field `colour`: unknown key"],
        ),
        (
            edit(&|v| v["grid"]["width"] = 0.into()),
            vec!["field `grid`", "invalid"],
        ),
        (
            edit(&|v| v["grid"]["width"] = (-3).into()),
            vec!["field `grid`", "expected"],
        ),
        (
            edit(&|v| v["grid"]["cell_size"] = (-0.5).into()),
            vec!["field `grid`", "resolution"],
        ),
        (
            edit(&|v| v["grid"]["origin"] = serde_json::json!([1, 2])),
            vec!["field `grid`"],
        ),
        (
            edit(&|v| v["grid"]["depth"] = 1.into()),
            vec!["field `grid`", "unknown field `depth`"],
        ),
        (
            edit(&|v| v["time"]["bins"] = 5.into()),
            vec!["field `time.bins`", "is 5", "gives 4 bins"],
        ),
        (
            edit(&|v| v["time"]["period"] = 0.into()),
            vec!["field `time.period`"],
        ),
        (
            edit(&|v| v["prior"]["beta"] = 0.into()),
            vec!["field `prior.beta`"],
        ),
        (
            edit(&|v| v["max_variance"] = (-1).into()),
            vec!["field `max_variance`"],
        ),
        (
            edit(&|v| v["learning"]["step"] = 0.into()),
            vec!["field `learning`", "step"],
        ),
        (
            edit(&|v| v["learning"]["speed"] = 1.into()),
            vec!["field `learning`", "unknown field `speed`"],
        ),
        (
            edit(&|v| {
                v["alpha"].as_array_mut().unwrap().pop();
            }),
            vec!["field `alpha`", "3 bin arrays, expected 4"],
        ),
        (
            edit(&|v| {
                v["beta"][2].as_array_mut().unwrap().pop();
            }),
            vec!["field `beta[2]`", "34 values, expected 35"],
        ),
        (
            edit(&|v| v["alpha"][1][17] = (-1.5).into()),
            vec!["field `alpha[1][17]`", "-1.5", ">= 0"],
        ),
        (
            edit(&|v| v["beta"][3][0] = 0.into()),
            vec!["field `beta[3][0]`", "is 0", "> 0"],
        ),
        (
            edit(&|v| v["alpha"][0][0] = "x".into()),
            vec!["field `alpha`", "invalid type"],
        ),
        (
            good.replacen("\"max_variance\": 0.001", "\"max_variance\": 1e999", 1),
            vec!["m.json", "field `max_variance`", "out of range"],
        ),
    ];
    for (k, (text, pieces)) in cases.iter().enumerate() {
        let err = parse_model(Path::new("m.json"), text).unwrap_err();
        let msg = err.to_string();
        for p in pieces {
            assert!(msg.contains(p), "case {k}: {msg:?} lacks {p:?}");
        }
    }
    let err = read_model(Path::new("/nonexistent/m.json")).unwrap_err();
    assert!(matches!(err, ModelFileError::Io { .. }));
    // A byte-order mark before the text is not part of it.
    let dir = tempfile::tempdir().unwrap();
    let bom = dir.path().join("bom.json");
    std::fs::write(&bom, format!("\u{feff}{good}")).unwrap();
    assert_eq!(
        read_model(&bom).unwrap().0,
        parse_model(&bom, &good).unwrap().0
    );
}

/// `parse_model_bin` keeps exactly the chosen bin (bit for bit), the prior elsewhere, and
/// refuses every file `parse_model` refuses with the same message, corruptions in the bins it
/// does not keep included.
#[test]
fn one_bin_reading_matches_the_full_parser() {
    use person_search_io::model_file::parse_model_bin;
    let f = Path::new("m.json");
    let m = awkward_model();
    let text = model_json(&m, &meta());
    let cells = m.geometry().len();
    for bin in 0..m.bins().count() {
        let (one, one_meta) = parse_model_bin(f, &text, &|_| Some(bin)).unwrap();
        assert_eq!(one_meta, meta());
        assert_eq!(one.geometry(), m.geometry());
        assert_eq!(one.bins(), m.bins());
        for b in 0..m.bins().count() {
            for c in 0..cells {
                let k = b * cells + c;
                let (a, be) = (one.alpha_values()[k], one.beta_values()[k]);
                if b == bin {
                    assert_eq!(a.to_bits(), m.alpha_values()[k].to_bits());
                    assert_eq!(be.to_bits(), m.beta_values()[k].to_bits());
                } else {
                    assert_eq!((a, be), (0.7, 1.3), "bin {b} holds the prior");
                }
            }
        }
    }
    // No bin named: the whole model.
    assert_eq!(parse_model_bin(f, &text, &|_| None).unwrap().0, m);
    // A model of ones and plain numbers (the fast runs of `1,`), with spaces.
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let mut plain = v.clone();
    for key in ["alpha", "beta"] {
        for (b, bin) in plain[key].as_array_mut().unwrap().iter_mut().enumerate() {
            for (c, x) in bin.as_array_mut().unwrap().iter_mut().enumerate() {
                *x = serde_json::json!(if (b + c) % 5 == 0 { 17.25 } else { 1.0 });
            }
        }
    }
    let spaced = serde_json::to_string_pretty(&plain).unwrap();
    assert_eq!(
        parse_model_bin(f, &spaced, &|_| Some(2))
            .unwrap()
            .0
            .rate_field(2),
        parse_model(f, &spaced).unwrap().0.rate_field(2)
    );
    // Corruptions in a bin that is not kept (bin 1 when bin 3 is), and elsewhere.
    let replace = |key: &str, b: usize, c: usize, with: &str| {
        let mut w = v.clone();
        w[key][b][c] = serde_json::json!("@");
        serde_json::to_string(&w).unwrap().replace("\"@\"", with)
    };
    let mut cases = vec![
        replace("alpha", 1, 4, "-1"),
        replace("alpha", 1, 4, "-0"),
        replace("alpha", 1, 4, "1e400"),
        replace("alpha", 1, 4, "01"),
        replace("alpha", 1, 4, "1."),
        replace("alpha", 1, 4, ".5"),
        replace("alpha", 1, 4, "1 2"),
        replace("alpha", 1, 4, "[1]"),
        replace("alpha", 1, 4, "{\"a\": 1, \"a\": 2}"),
        replace("alpha", 1, 4, "null"),
        replace("alpha", 1, 4, "1,"),
        replace("alpha", 3, 4, "-1"),
        replace("beta", 1, 4, "0"),
        replace("beta", 1, 4, "0.000"),
        replace("beta", 1, 4, "1e-400"),
        replace("beta", 1, 4, "-0"),
        replace("beta", 1, 4, "2.5e3"),
        replace("beta", 1, 0, "1,1,1,1,1,1,1,1,1"),
        text.replace("\"alpha\": [", "\"alpha\": [], \"x\": ["),
        text.replace("\"prior\"", "\"alpha\": [], \"prior\""),
        text.replace("\"source\"", "\"grid\": 1, \"source\""),
        text.replace("\"max_variance\"", "\"m\\u0061x_variance\""),
        format!("{text} x"),
        text.replacen('[', "[[", 1),
    ];
    cases.push(text[..text.len() - 20].to_string());
    for (k, case) in cases.iter().enumerate() {
        let full = parse_model(f, case).map_err(|e| e.to_string());
        let one = parse_model_bin(f, case, &|_| Some(3)).map_err(|e| e.to_string());
        match (&full, &one) {
            (Ok(a), Ok(b)) => assert_eq!(a.0.rate_field(3), b.0.rate_field(3), "case {k}"),
            _ => assert_eq!(full.map(|_| ()), one.map(|_| ()), "case {k}"),
        }
    }
}
