//! Parser fuzzing (issue 12): mutated and arbitrary bytes given to every reader — map YAML, PGM
//! and PNG images, CSV logs, the model and tree JSON, the configuration TOML and the dataset
//! importers — never panic: each returns `Ok` or `Err`. (The simulation's readers, truth and
//! places JSON and the configuration with `[simulation]`, are fuzzed in person-search-sim.)
//!
//! Each target runs `FUZZ_CASES` cases (default 48, a short run in the normal test suite); a
//! longer run: `FUZZ_CASES=20000 cargo test --release -p person-search-io --test tests fuzz`.
//! The seeds (the valid inputs that are mutated) are built in this file from the fixtures in
//! `tests/data`.

use std::path::{Path, PathBuf};

use person_search_core::grid::GridGeometry;
use person_search_core::model::{ModelParams, PeopleModel};
use person_search_io::import::{EdinburghOptions, ObsmatOptions};
use person_search_io::model_file::{ModelMeta, parse_model, write_model};
use proptest::prelude::*;

use crate::fuzz_mutate::{config, inputs};

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn model_seed() -> Vec<u8> {
    let g = GridGeometry::new(3, 2, 1.0, [0.0; 3]).unwrap();
    let mut m = PeopleModel::new(g, &ModelParams::default()).unwrap();
    m.observe(1, 3, 600.0, 2.0);
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("m.json");
    let meta = ModelMeta {
        source: "fuzz".into(),
        learning: None,
    };
    write_model(&p, &m, &meta).unwrap();
    std::fs::read(&p).unwrap()
}

fn png_seed() -> Vec<u8> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, 4, 3);
        enc.set_color(png::ColorType::Grayscale);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().unwrap();
        w.write_image_data(&[0, 254, 205, 254, 254, 0, 254, 254, 254, 254, 0, 100])
            .unwrap();
    }
    out
}

/// The planning configuration's defaults and a `[simulation]` section (accepted unread).
fn config_seed() -> Vec<u8> {
    let mut text = <person_search_io::config::Config>::defaults_toml();
    text.push_str("\n[simulation]\ndt = 0.1\nsight = \"walls\"\n");
    text.into_bytes()
}

const TREE: &str = r#"{"type": "sequence", "children": [
  {"type": "action", "name": "A1", "p_success": 0.8, "mu": 0.1, "nu": 0.5},
  {"type": "fallback", "children": [
    {"type": "action", "name": "A2", "p_success": 0.6, "mu": 0.05, "nu": 0.2},
    {"type": "condition", "name": "C", "p_success": 0.5}]}]}"#;

/// Writes `bytes` to `dir/name` and returns the path.
fn put(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn fuzz_map_yaml_and_images(
        yaml in inputs(std::fs::read(data("room_p5.yaml")).unwrap()),
        pgm in inputs(std::fs::read(data("room_p5.pgm")).unwrap()),
        pgm2 in inputs(std::fs::read(data("room_p2.pgm")).unwrap()),
        png in inputs(png_seed()),
    ) {
        let dir = tempfile::tempdir().unwrap();
        // The YAML names room_p5.pgm: a mutated YAML over a valid image, and the valid YAML
        // over mutated images.
        std::fs::copy(data("room_p5.pgm"), dir.path().join("room_p5.pgm")).unwrap();
        let _ = person_search_io::map::load_map(&put(dir.path(), "m.yaml", &yaml));
        for image in [&pgm, &pgm2, &png] {
            let _ = person_search_io::image::decode(image);
            put(dir.path(), "room_p5.pgm", image);
            let _ = person_search_io::map::load_map(
                &put(dir.path(), "v.yaml", &std::fs::read(data("room_p5.yaml")).unwrap()),
            );
        }
    }

    #[test]
    fn fuzz_csv_logs_and_importers(
        tracks in inputs(b"t,track_id,x,y\n0,1,1.5,2\n0.5,1,1.6,2.1\n1,2,3,4\n".to_vec()),
        poses in inputs(b"t,x,y,yaw\n0,1,1,0\n0.5,1.2,1,0.1\n1,1.4,1,0.2\n".to_vec()),
        atc in inputs(b"x1,x2,t,y\n1.25,1.75,0,36\n1.25,1.75,1,1e-06\n0.25,0.25,1,7.2\n".to_vec()),
        obsmat in inputs(
            b"0 1 1.5 0 2.5 0 0 0\n10 1 1.6 0 2.6 0 0 0\n10 2 3.0 0 4.0 0 0 0\n".to_vec()
        ),
        edinburgh in inputs(
            b"TRACK.R1=[[10 20 0];[11 21 1];[12 22 2]];\nTRACK.R2=[[5 5 0];[6 6 1]];\n".to_vec()
        ),
    ) {
        let f = Path::new("fuzz.csv");
        let _ = person_search_io::logs::parse_tracks(f, &tracks);
        let _ = person_search_io::logs::parse_poses(f, &poses);
        let dir = tempfile::tempdir().unwrap();
        let _ = person_search_io::import::read_atc_grid(&put(dir.path(), "a.csv", &atc));
        let _ = person_search_io::import::read_obsmat(
            &put(dir.path(), "obsmat.txt", &obsmat),
            &ObsmatOptions::default(),
        );
        let _ = person_search_io::import::read_edinburgh(
            &put(dir.path(), "e.txt", &edinburgh),
            &EdinburghOptions::default(),
        );
    }

    #[test]
    fn fuzz_json_and_toml(
        model in inputs(model_seed()),
        tree in inputs(TREE.as_bytes().to_vec()),
        toml in inputs(config_seed()),
    ) {
        let text = |b: &[u8]| String::from_utf8_lossy(b).into_owned();
        let f = Path::new("fuzz.json");
        let _ = parse_model(f, &text(&model));
        let _ = person_search_sbt::json::parse_tree(&text(&tree));
        let _ = person_search_io::json::check_unique_keys(&text(&tree));
        let _ = person_search_io::config::parse_config("fuzz.toml", &text(&toml));
    }
}
