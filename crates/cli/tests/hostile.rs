//! Hostile input (issue 12): every command ends within `util::HOSTILE_TIMEOUT` under
//! `util::HOSTILE_MEMORY_KIB` with either a clean result or exactly one `error:` line naming the
//! file, flag or key.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::plan::small_world;
use crate::util::{assert_clean_failure, io_fixtures, run_limited, s};

const TREE: &str = r#"{"type": "sequence", "children": [
  {"type": "action", "name": "A1", "p_success": 0.8, "mu": 0.1, "nu": 0.5},
  {"type": "action", "name": "A2", "p_success": 0.6, "mu": 0.05, "nu": 0.2}]}"#;

/// A small world (map, model) and an SBT tree in `dir`.
fn inputs(dir: &Path) -> (PathBuf, PathBuf, PathBuf) {
    let (map, model) = small_world(dir);
    let tree = dir.join("tree.json");
    std::fs::write(&tree, TREE).unwrap();
    (map, model, tree)
}

#[test]
fn hostile_closed_stdout_ends_quietly() {
    let dir = tempfile::tempdir().unwrap();
    let (map, model, tree) = inputs(dir.path());
    let p5 = io_fixtures().join("room_p5.yaml");
    let cases: &[&[&str]] = &[
        &["config"],
        &["map", "info", s(&map)],
        &["map", "info", s(&p5), "--json"],
        &["model", "info", s(&model)],
        &["model", "info", s(&model), "--json"],
        &["analyze", s(&tree)],
        &["analyze", s(&tree), "--json"],
    ];
    for args in cases {
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let r = run_limited(args, Some(writer.into()));
        assert_eq!(r.code, Some(0), "{args:?}: {r:?}");
        assert!(r.stderr.is_empty(), "{args:?}: {r:?}");
    }
}

/// Runs the cases under the limits and checks each fails cleanly naming every part.
fn assert_all_fail(cases: &[(Vec<&str>, Vec<&str>)]) {
    for (args, parts) in cases {
        let r = run_limited(args, None);
        assert_clean_failure(&r, parts);
    }
}

#[test]
fn hostile_input_files_must_be_regular_and_small() {
    let dir = tempfile::tempdir().unwrap();
    let (map, model, _) = inputs(dir.path());
    let d = dir.path();
    let fifo = d.join("fifo");
    let ok = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap();
    assert!(ok.success());
    let fifo = s(&fifo);
    let zero = "/dev/zero";
    // A map whose image is /dev/zero.
    let zero_image = d.join("zero_image.yaml");
    std::fs::write(
        &zero_image,
        "image: /dev/zero\nresolution: 0.1\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
    )
    .unwrap();
    // A map YAML of 1 MiB + 1 byte (a comment).
    let big_yaml = d.join("big.yaml");
    let mut text = std::fs::read_to_string(&map).unwrap();
    text.push_str(&"#".repeat(1024 * 1024 + 1));
    std::fs::write(&big_yaml, text).unwrap();
    let tracks = d.join("tracks.csv");
    std::fs::write(&tracks, "t,track_id,x,y\n0.0,1,5.0,5.0\n").unwrap();
    let out = d.join("out");
    let (m, mo, t, o) = (s(&map), s(&model), s(&tracks), s(&out));
    let not_regular = "not a regular file";
    let plan = |cfg: &'static str| {
        vec![
            "plan", "--map", m, "--model", mo, "--at", "5,5", "--config", cfg, "--out", o,
        ]
    };
    let mut cases: Vec<(Vec<&str>, Vec<&str>)> = Vec::new();
    for bad in [zero, fifo] {
        cases.extend([
            (vec!["map", "info", bad], vec![bad, not_regular]),
            (vec!["model", "info", bad], vec![bad, not_regular]),
            (vec!["analyze", bad], vec![bad, not_regular]),
            (
                vec!["learn", "--map", m, "--tracks", bad, "--static", "--out", o],
                vec![bad, not_regular],
            ),
            (
                vec![
                    "learn", "--map", m, "--tracks", t, "--poses", bad, "--out", o,
                ],
                vec![bad, not_regular],
            ),
            (
                vec![
                    "plan", "--map", bad, "--model", mo, "--at", "5,5", "--out", o,
                ],
                vec![bad, not_regular],
            ),
            (
                vec![
                    "plan", "--map", m, "--model", bad, "--at", "5,5", "--out", o,
                ],
                vec![bad, not_regular],
            ),
            (
                vec![
                    "trials", "--map", m, "--model", mo, "--truth", bad, "--at", "5,5", "--out", o,
                ],
                vec![bad, not_regular],
            ),
            (
                vec!["import", "eth-ucy", bad, "--out", o],
                vec![bad, not_regular],
            ),
            (
                vec!["map", "from-tracks", bad, "--out", o],
                vec![bad, not_regular],
            ),
        ]);
    }
    let zi = s(&zero_image);
    let by = s(&big_yaml);
    cases.extend([
        (plan(zero), vec![zero, not_regular]),
        (vec!["map", "info", zi], vec![zi, zero, not_regular]),
        (vec!["map", "info", by], vec![by, "1 MiB limit", "map YAML"]),
    ]);
    assert_all_fail(&cases);
}

/// CRC-32 (IEEE) of PNG chunks.
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in bytes {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 == 1 {
                (c >> 1) ^ 0xEDB8_8320
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// A PNG signature and header (8-bit RGBA) of the given size, without any pixel data.
fn png_header(width: u32, height: u32) -> Vec<u8> {
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut chunk = b"IHDR".to_vec();
    chunk.extend_from_slice(&width.to_be_bytes());
    chunk.extend_from_slice(&height.to_be_bytes());
    chunk.extend_from_slice(&[8, 6, 0, 0, 0]);
    out.extend_from_slice(&13u32.to_be_bytes());
    out.extend_from_slice(&chunk);
    out.extend_from_slice(&crc32(&chunk).to_be_bytes());
    out
}

#[test]
fn hostile_image_headers_over_the_pixel_budget_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let yaml = |name: &str, image: &str| {
        let p = d.join(name);
        std::fs::write(
            &p,
            format!(
                "image: {image}\nresolution: 0.1\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n\
                 occupied_thresh: 0.65\nfree_thresh: 0.196\n"
            ),
        )
        .unwrap();
        p
    };
    // 30000 × 30000 = 9·10^8 pixels: within the side limit, over the 2^28 budget.
    std::fs::write(d.join("huge.png"), png_header(30_000, 30_000)).unwrap();
    std::fs::write(d.join("huge.pgm"), b"P5\n30000 30000\n255\n").unwrap();
    std::fs::write(d.join("wide.png"), png_header(1 << 20, 1)).unwrap();
    let png = yaml("png.yaml", "huge.png");
    let pgm = yaml("pgm.yaml", "huge.pgm");
    let wide = yaml("wide.yaml", "wide.png");
    let cases = [
        (
            vec!["map", "info", s(&png)],
            vec![s(&png), "huge.png", "2^28 pixels"],
        ),
        (
            vec!["map", "info", s(&pgm)],
            vec![s(&pgm), "huge.pgm", "2^28 pixels"],
        ),
        (
            vec!["map", "info", s(&wide)],
            vec![s(&wide), "wide.png", "pixels a side"],
        ),
    ];
    assert_all_fail(&cases);
}

#[test]
fn hostile_yaml_anchors_and_aliases_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (map, _, _) = inputs(dir.path());
    let text = std::fs::read_to_string(&map).unwrap();
    let image = text
        .lines()
        .find(|l| l.starts_with("image:"))
        .unwrap()
        .to_string();
    // "Billion laughs": nine levels of ten aliases each expand to 10^9 strings.
    let mut laughs = String::from("a0: &a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol, lol]\n");
    for k in 1..10 {
        let refs = vec![format!("*a{}", k - 1); 10].join(", ");
        let _ = writeln!(laughs, "a{k}: &a{k} [{refs}]");
    }
    let cases = [
        (
            "anchor.yaml",
            format!(
                "{image}\nresolution: &r 0.1\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
            ),
            "an anchor",
        ),
        (
            "alias.yaml",
            format!(
                "{image}\nresolution: 0.1\norigin: &o [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\nx: *o\n"
            ),
            "line 3: an anchor",
        ),
        (
            "laughs.yaml",
            format!(
                "{image}\n{laughs}resolution: 0.1\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
            ),
            "an anchor",
        ),
    ];
    let paths: Vec<PathBuf> = cases
        .iter()
        .map(|(name, text, _)| {
            let p = map.with_file_name(name);
            std::fs::write(&p, text).unwrap();
            p
        })
        .collect();
    let runs: Vec<(Vec<&str>, Vec<&str>)> = paths
        .iter()
        .zip(&cases)
        .map(|(p, (_, _, what))| (vec!["map", "info", s(p)], vec![s(p), *what, "anchors"]))
        .collect();
    assert_all_fail(&runs);
}

#[test]
fn hostile_thread_counts_are_capped() {
    let dir = tempfile::tempdir().unwrap();
    let (map, model, _) = inputs(dir.path());
    let out = dir.path().join("out");
    let (m, mo, o) = (s(&map), s(&model), s(&out));
    let mut cases: Vec<(Vec<&str>, Vec<&str>)> = Vec::new();
    for n in ["257", "1000000", "18446744073709551615"] {
        cases.push((
            vec![
                "evaluate",
                "--map",
                m,
                "--model",
                mo,
                "--threads",
                n,
                "--out",
                o,
            ],
            vec!["--threads", n, "at most 256"],
        ));
        cases.push((
            vec![
                "trials",
                "--map",
                m,
                "--model",
                mo,
                "--calibration",
                "--at",
                "5,5",
                "--threads",
                n,
                "--out",
                o,
            ],
            vec!["--threads", n, "at most 256"],
        ));
    }
    assert_all_fail(&cases);
}

#[test]
fn hostile_planner_step_budgets() {
    let dir = tempfile::tempdir().unwrap();
    let (map, model, _) = inputs(dir.path());
    let out = dir.path().join("out");
    let (m, mo, o) = (s(&map), s(&model), s(&out));
    let configs = [
        (
            "dt.toml",
            "[planner.actions]\ndt = 1e-9\n",
            vec!["dt = 1e-9", "steps"],
        ),
        (
            "tmax.toml",
            "[planner.actions]\nt_max = 1e9\n",
            vec!["t_max = 1000000000.0", "steps"],
        ),
        (
            "slow.toml",
            "[planner.actions]\nspeed = 1e-300\n",
            vec!["speed = ", "m/s"],
        ),
        (
            "short.toml",
            "[planner.actions]\nspeed = 0.002\ndt = 0.25\n",
            vec!["speed = 0.002", "dt = 0.25", "a step"],
        ),
    ];
    let paths: Vec<PathBuf> = configs
        .iter()
        .map(|(name, text, _)| {
            let p = dir.path().join(name);
            std::fs::write(&p, text).unwrap();
            p
        })
        .collect();
    let mut cases: Vec<(Vec<&str>, Vec<&str>)> = Vec::new();
    for (p, (_, _, parts)) in paths.iter().zip(&configs) {
        let c = s(p);
        let mut with_file = parts.clone();
        with_file.push(c);
        cases.extend([
            (
                vec![
                    "plan", "--map", m, "--model", mo, "--at", "5,5", "--config", c, "--out", o,
                ],
                with_file.clone(),
            ),
            (
                vec![
                    "evaluate", "--map", m, "--model", mo, "--config", c, "--out", o,
                ],
                with_file.clone(),
            ),
            (
                vec![
                    "trials",
                    "--map",
                    m,
                    "--model",
                    mo,
                    "--calibration",
                    "--at",
                    "5,5",
                    "--config",
                    c,
                    "--out",
                    o,
                ],
                with_file,
            ),
        ]);
    }
    cases.push((
        vec![
            "plan", "--map", m, "--model", mo, "--at", "5,5", "--t-max", "1e9", "--out", o,
        ],
        vec!["--t-max", "t_max = 1000000000.0", "steps"],
    ));
    // The SBT time grid of `analyze` has its own budget (10^7 steps).
    let tree = dir.path().join("tree.json");
    let t = s(&tree);
    cases.extend([
        (vec!["analyze", t, "--dt", "1e-9"], vec!["--dt", "steps"]),
        (
            vec!["analyze", t, "--t-max", "1e9"],
            vec!["--t-max", "steps"],
        ),
    ]);
    assert_all_fail(&cases);
}

/// A minimal truth JSON over [`crate::util::small_floor`] with the given period.
fn truth_json(period: f64) -> String {
    format!(
        r#"{{"schema": "person-search/truth/1", "description": "test", "seed": 1,
  "time": {{"origin": "t is seconds since a start", "period": {period:?}}},
  "walking": {{"radius": 0.25, "clearance": 0.3, "speed_mean": 1.3, "speed_sd": 0.12,
    "speed_min": 0.9, "speed_max": 1.7, "lateral_sd": 0.35, "lateral_max": 0.8,
    "seat_jitter": 0.1}},
  "endpoints": [{{"name": "a", "kind": "entrance", "x": 2.0, "y": 5.0}},
    {{"name": "b", "kind": "entrance", "x": 8.0, "y": 5.0}}],
  "areas": [],
  "flows": [{{"name": "f", "profile": [{{"at": 0.0, "per_hour": 10.0}},
      {{"at": {period:?}, "per_hour": 10.0}}],
    "origins": [{{"endpoint": "a", "weight": 1.0}}],
    "destinations": [{{"endpoint": "b", "weight": 1.0}}], "return_to_origin": 0.0}}]}}"#
    )
}

/// A map YAML over `image` with the given resolution and origin text.
fn map_yaml(dir: &Path, name: &str, image: &str, resolution: &str, origin: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(
        &p,
        format!(
            "image: {image}\nresolution: {resolution}\norigin: {origin}\nnegate: 0\n\
             occupied_thresh: 0.65\nfree_thresh: 0.196\n"
        ),
    )
    .unwrap();
    p
}

/// Every remaining case of issue 12's "Found" list: allocation from input numbers, silent
/// nonsense and unclear messages. Each fails with one `error:` line naming the file, flag or
/// key and what was expected.
#[test]
fn hostile_found_cases_fail_cleanly() {
    use person_search_core::grid::{GridGeometry, Occupancy, OccupancyGrid};
    use person_search_core::model::{ModelParams, PeopleModel};
    use person_search_io::map::write_map;
    use person_search_io::model_file::{ModelMeta, write_model};

    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // Arguments as `&'static str`, so that the case table can mix them freely.
    let leak = |p: &Path| -> &'static str { Box::leak(s(p).to_string().into_boxed_str()) };
    let (map, model, _) = inputs(d);
    let (m, mo) = (leak(&map), leak(&model));
    let out = d.join("out");
    let o = leak(&out);
    let file = |name: &str, text: &[u8]| {
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let ok_tracks = file(
        "tracks.csv",
        b"t,track_id,x,y\n0,1,5,5\n1,1,5.5,5\n2,1,6,5\n",
    );
    let tr = leak(&ok_tracks);
    // A model JSON declaring 32768 x 32768 cells and 24 bins (446 bytes).
    let bomb = file(
        "bomb.json",
        br#"{"schema": "person-search/model/1", "source": "x",
  "grid": {"width": 32768, "height": 32768, "cell_size": 1, "origin": [0, 0, 0]},
  "time": {"bins": 24, "bin_length": 3600, "period": 86400}, "prior": {"alpha": 1, "beta": 1},
  "max_variance": 0.0002777777777777778, "learning": null,
  "alpha": [[],[],[],[],[],[],[],[],[],[],[],[],[],[],[],[],[],[],[],[],[],[],[],[]],
  "beta": [[],[],[],[],[],[],[],[],[],[],[],[],[],[],[],[],[],[],[],[],[],[],[],[]]}"#,
    );
    // Two tracks 30 km apart (learn --static without a map builds the grid over them).
    let mut far = String::from("t,track_id,x,y\n");
    for k in 0..10 {
        let _ = writeln!(
            far,
            "{},1,{},1",
            f64::from(k) * 0.5,
            1.0 + f64::from(k) * 0.2
        );
    }
    for k in 0..10 {
        let _ = writeln!(far, "{},2,{},30000", 100.0 + f64::from(k) * 0.5, 30000.0);
    }
    let far = file("far.csv", far.as_bytes());
    // Map YAML numbers out of range, a bad PGM magic number.
    file(
        "tiny.pgm",
        &[b"P5\n10 10\n255\n".as_slice(), &[254u8; 100]].concat(),
    );
    file(
        "p55.pgm",
        &[b"P55\n10 10\n255\n".as_slice(), &[254u8; 100]].concat(),
    );
    let huge_res = map_yaml(d, "huge_res.yaml", "tiny.pgm", "1e308", "[0.0, 0.0, 0.0]");
    let tiny_res = map_yaml(d, "tiny_res.yaml", "tiny.pgm", "1e-320", "[0.0, 0.0, 0.0]");
    let far_origin = map_yaml(d, "far_origin.yaml", "tiny.pgm", "0.1", "[1e308, 0.0, 0.0]");
    let p55 = map_yaml(d, "p55.yaml", "p55.pgm", "0.1", "[0.0, 0.0, 0.0]");
    // Duplicate JSON keys.
    let dup_tree = file(
        "dup_tree.json",
        br#"{"type": "action", "name": "A1", "name": "A2", "p_success": 0.8, "mu": 0.1, "nu": 0.5}"#,
    );
    let model_text = std::fs::read_to_string(&model).unwrap();
    let dup_model = file(
        "dup_model.json",
        model_text
            .replacen("\"source\":", "\"source\": \"a\",\n  \"source\":", 1)
            .as_bytes(),
    );
    let truth = file("truth.json", truth_json(86_400.0).as_bytes());
    let dup_truth = file(
        "dup_truth.json",
        truth_json(86_400.0)
            .replacen("\"seed\": 1,", "\"seed\": 1, \"seed\": 2,", 1)
            .as_bytes(),
    );
    let dup_places = file(
        "dup_places.json",
        br#"[{"name": "a", "x": 5.0, "x": 6.0, "y": 5.0}]"#,
    );
    // A model of another period than the truth's (12 h).
    let half_day = d.join("half_day.json");
    {
        let params = ModelParams {
            period: 43_200.0,
            ..ModelParams::default()
        };
        let grid = crate::util::small_floor();
        let mut mdl = PeopleModel::over_map(&grid, &params).unwrap();
        for cell in 0..mdl.cell_count() {
            mdl.observe(cell, 9, 3600.0, 2.0);
        }
        let meta = ModelMeta {
            source: "test".into(),
            learning: None,
        };
        write_model(&half_day, &mdl, &meta).unwrap();
    }
    // A map twice as large as the model's grid.
    let big_map = {
        let g = GridGeometry::new(400, 200, 0.1, [0.0; 3]).unwrap();
        let grid = OccupancyGrid::from_fn(g, |c| {
            if c.x < 0.2 || c.x > 39.8 || c.y < 0.2 || c.y > 19.8 {
                Occupancy::Occupied
            } else {
                Occupancy::Free
            }
        });
        write_map(d, "big", &grid).unwrap()
    };
    let atc = file("atc.csv", b"x1,x2,t,y\n1.25,1.75,0,36\n1.25,1.75,99,2\n");
    let radius = file("radius.toml", b"[map]\nrobot_radius = 4.9\n");
    let mut field = b"t,track_id,x,y\n0,1,".to_vec();
    field.extend(std::iter::repeat_n(b'A', 2_000_000));
    field.extend_from_slice(b",1\n");
    let big_field = file("big_field.csv", &field);
    // A 10^5-leaf fallback.
    let mut leaves = String::from(r#"{"type": "fallback", "children": ["#);
    for k in 0..100_000 {
        let sep = if k == 0 { "" } else { "," };
        let _ = write!(
            leaves,
            r#"{sep}{{"type": "action", "name": "A{k}", "p_success": 0.5, "mu": 0.1, "nu": 0.5}}"#
        );
    }
    leaves.push_str("]}");
    let big_tree = file("big_tree.json", leaves.as_bytes());
    // An output folder below a regular file.
    let blocked = d.join("tracks.csv").join("out");

    let (bo, fa, bf) = (s(&bomb), s(&far), s(&big_field));
    let learn = |extra: &[&'static str]| {
        let mut v = vec!["learn", "--map", m, "--tracks", tr, "--static", "--out"];
        v.push(Box::leak(
            d.join("m.json").display().to_string().into_boxed_str(),
        ));
        v.extend_from_slice(extra);
        v
    };
    let plan = |extra: &[&'static str]| {
        let mut v = vec!["plan", "--map", m, "--model", mo, "--out", o];
        v.extend_from_slice(extra);
        v
    };
    let trials = |model: &'static str, truth: &'static str, extra: &[&'static str]| {
        let mut v = vec![
            "trials", "--map", m, "--model", model, "--truth", truth, "--at", "5,5", "--runs", "2",
            "--out", o,
        ];
        v.extend_from_slice(extra);
        v
    };
    let (tru, hd) = (leak(&truth), leak(&half_day));
    let mut cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        // Allocation from input numbers.
        (vec!["model", "info", bo], vec![bo, "`grid`", "2^24"]),
        (
            vec!["plan", "--map", m, "--model", bo, "--at", "5,5", "--out", o],
            vec![bo, "2^24"],
        ),
        (
            learn(&["--cell-size", "0.002"]),
            vec!["--cell-size", "0.002", m, "2^24"],
        ),
        (
            vec!["learn", "--tracks", fa, "--static", "--out", o],
            vec![fa, "30002 x 30002", "2^24"],
        ),
        // Map numbers and magic.
        (
            vec!["map", "info", s(&huge_res)],
            vec![s(&huge_res), "`resolution`", "1e308"],
        ),
        (
            vec!["map", "info", s(&tiny_res)],
            vec![s(&tiny_res), "`resolution`", "[0.001"],
        ),
        (
            vec!["map", "info", s(&far_origin)],
            vec![s(&far_origin), "`origin`", "1e308"],
        ),
        (
            vec!["map", "info", s(&p55)],
            vec!["p55.pgm", "\"P55\"", "P5 or P2"],
        ),
        // Learning parameters.
        (
            learn(&["--range", "0"]),
            vec!["--range", "training_range = 0.0", "positive"],
        ),
        (
            learn(&["--max-variance", "0"]),
            vec!["--max-variance", "> 0"],
        ),
        (
            learn(&["--segment-distance", "0"]),
            vec!["--segment-distance", "positive"],
        ),
        (
            learn(&["--start-time=-1"]),
            vec!["--start-time -1", "[0, 86400)"],
        ),
        (
            learn(&["--start-time", "1e20"]),
            vec!["--start-time 1e20", "[0, 86400)"],
        ),
        // Duplicate keys.
        (
            vec!["analyze", s(&dup_tree)],
            vec![s(&dup_tree), "duplicate key \"name\""],
        ),
        (
            vec!["model", "info", s(&dup_model)],
            vec![s(&dup_model), "duplicate key \"source\""],
        ),
        (
            trials(mo, leak(&dup_truth), &[]),
            vec![s(&dup_truth), "duplicate key \"seed\""],
        ),
        (
            trials(mo, tru, &["--places", leak(&dup_places)]),
            vec![s(&dup_places), "duplicate key \"x\""],
        ),
        // Times, durations and periods.
        (
            plan(&["--at", "5,5", "--time=-1"]),
            vec!["--time -1", "[0, 86400)"],
        ),
        (
            plan(&["--at", "5,5", "--time", "1e20"]),
            vec!["--time 1e20", "[0, 86400)"],
        ),
        (
            trials(mo, tru, &["--dwell=-1"]),
            vec!["--dwell -1", "expected seconds in (0, 86400]"],
        ),
        (
            trials(hd, tru, &[]),
            vec![s(&truth), s(&half_day), "86400", "43200"],
        ),
        (
            vec!["import", "atc-grid", s(&atc), "--map", m, "--out", o],
            vec![s(&atc), "line 3", "hour index 99", "100 hours"],
        ),
        // Messages that name the files and flags.
        (
            vec![
                "plan",
                "--map",
                s(&big_map),
                "--model",
                mo,
                "--at",
                "5,5",
                "--out",
                o,
            ],
            vec![mo, s(&big_map), "does not cover"],
        ),
        (
            plan(&["--at", "1000,1000"]),
            vec!["--at 1000,1000", "outside the map"],
        ),
        (
            plan(&["--at", "5,5", "--config", leak(&radius)]),
            vec!["--at 5,5", s(&radius), "robot_radius"],
        ),
        (
            vec!["learn", "--map", m, "--tracks", bf, "--static", "--out", o],
            vec![bf, "line 2", "(2000000 bytes)"],
        ),
        (
            vec!["analyze", s(&big_tree), "--engine", "dtmc"],
            vec![s(&big_tree), "--engine schedule"],
        ),
        (
            vec!["evaluate", "--map", m, "--model", mo, "--out", s(&blocked)],
            vec![s(&blocked)],
        ),
    ];
    for (args, parts) in &mut cases {
        let _ = std::io::Write::write_fmt(&mut std::io::stderr(), format_args!("case {args:?}\n"));
        let r = run_limited(args, None);
        assert_clean_failure(&r, parts);
        assert!(
            !r.stderr.contains("help location: help location"),
            "{}",
            r.stderr
        );
        assert!(
            r.stderr.len() < 1000,
            "{args:?}: a long message: {}",
            r.stderr
        );
    }
    assert!(!out.exists(), "a failed command left {}", out.display());
    // A byte-order mark in a map YAML is not part of the text.
    let text = std::fs::read(&map).unwrap();
    let bom = file("bom.yaml", &[b"\xef\xbb\xbf".as_slice(), &text].concat());
    let r = run_limited(&["map", "info", s(&bom)], None);
    assert_eq!(r.code, Some(0), "{r:?}");
}

/// The files under `out` (relative paths, hidden ones included) with their bytes, wall-clock
/// values removed.
fn snapshot(out: &Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    if !out.exists() {
        return std::collections::BTreeMap::new();
    }
    crate::demo::files_under(out)
        .into_iter()
        .map(|rel| {
            let bytes = std::fs::read(out.join(&rel)).unwrap();
            let bytes = crate::demo::without_timings(&rel, bytes);
            (rel, bytes)
        })
        .collect()
}

/// The entries of `parent` other than `out`, which must all be staging folders of `out`.
fn leftovers(parent: &Path) -> Vec<String> {
    let names: Vec<String> = std::fs::read_dir(parent)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n != "out")
        .collect();
    for n in &names {
        assert!(
            n.starts_with(".out.staging-") || n.starts_with(".out.old-"),
            "unexpected {n} beside the output folder"
        );
    }
    names
}

/// Kill test: with `--out` holding the set written by `a`, runs `b` and `a` alternately into it,
/// `kills` times, each run killed (SIGKILL) after a seeded random delay within `max_fraction` of
/// a run's duration; then runs the last command to the end. After every kill `--out` holds
/// exactly the set it held before or exactly the killed command's set (file lists and bytes,
/// wall-clock values removed); staging folders may stay after a kill (named `.out.staging-PID`),
/// and the next complete run removes them. `b`'s set is known from one complete run made first
/// (when `alternate`) or from the final run.
fn kill_test(parent: &Path, a: &[String], b: &[String], kills: usize, alternate: bool, seed: u64) {
    use std::process::{Command, Stdio};
    let out = parent.join("out");
    let spawn = |args: &[String]| {
        Command::new(env!("CARGO_BIN_EXE_person-search"))
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap()
    };
    let complete = |args: &[String]| {
        let t0 = std::time::Instant::now();
        let status = spawn(args).wait().unwrap();
        assert!(status.success(), "{args:?}");
        assert!(
            leftovers(parent).is_empty(),
            "a complete run left staging folders"
        );
        (snapshot(&out), t0.elapsed())
    };
    let mut sets = [None, None];
    if alternate {
        sets[1] = Some(complete(b).0);
    }
    let (set_a, duration) = complete(a);
    sets[0] = Some(set_a);
    // splitmix64: seeded delays, the same in every run of the test.
    let mut state = seed;
    let mut next = || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        (z ^ (z >> 31)) as f64 / u64::MAX as f64
    };
    // (which set was in --out before, which command was killed, what --out held after)
    let mut seen = Vec::new();
    let mut current = 0;
    let mut kept = 0;
    for k in 0..kills {
        let target = if alternate { 1 - current } else { 1 };
        let mut child = spawn(if target == 0 { a } else { b });
        std::thread::sleep(duration.mul_f64(0.05 + 0.65 * next()));
        let _ = child.kill();
        let _ = child.wait();
        let after = snapshot(&out);
        leftovers(parent);
        if alternate {
            if Some(&after) == sets[target].as_ref() {
                current = target;
            } else {
                kept += 1;
                assert!(
                    Some(&after) == sets[current].as_ref(),
                    "after kill {k}, --out holds a mix: {:?}",
                    after.keys().collect::<Vec<_>>()
                );
            }
        } else {
            seen.push(after);
        }
    }
    if !alternate {
        sets[1] = Some(complete(b).0);
        for (k, after) in seen.iter().enumerate() {
            if Some(after) == sets[0].as_ref() {
                kept += 1;
            } else {
                assert!(
                    Some(after) == sets[1].as_ref(),
                    "after kill {k}, --out holds a mix: {:?}",
                    after.keys().collect::<Vec<_>>()
                );
            }
        }
    }
    assert_ne!(
        sets[0], sets[1],
        "the two commands must write different sets"
    );
    let _ = std::io::Write::write_fmt(
        &mut std::io::stderr(),
        format_args!(
            "{:?}: run {duration:?}, {kept} of {kills} kills kept the set before\n",
            a[0]
        ),
    );
}

fn strings(args: &[&str]) -> Vec<String> {
    args.iter().map(|a| (*a).to_string()).collect()
}

#[test]
fn hostile_kills_leave_the_old_or_the_new_plan_and_evaluation() {
    let dir = tempfile::tempdir().unwrap();
    let (map, model, _) = inputs(dir.path());
    let (m, mo) = (s(&map), s(&model));
    let plans = dir.path().join("plans");
    std::fs::create_dir(&plans).unwrap();
    let o = plans.join("out");
    let plan = |strategy: &str| {
        strings(&[
            "plan",
            "--map",
            m,
            "--model",
            mo,
            "--at",
            "5,5",
            "--strategy",
            strategy,
            "--out",
            s(&o),
        ])
    };
    kill_test(&plans, &plan("psbt"), &plan("gm"), 8, true, 1);
    let evals = dir.path().join("evals");
    std::fs::create_dir(&evals).unwrap();
    let o = evals.join("out");
    let evaluate = |seed: &str| {
        strings(&[
            "evaluate",
            "--map",
            m,
            "--model",
            mo,
            "--starts",
            "12",
            "--strategies",
            "psbt,gm",
            "--seed",
            seed,
            "--out",
            s(&o),
        ])
    };
    kill_test(&evals, &evaluate("1"), &evaluate("2"), 6, true, 2);
}

#[test]
fn hostile_kills_leave_the_old_or_the_new_demo() {
    let dir = tempfile::tempdir().unwrap();
    let o = dir.path().join("out");
    let demo = |seed: &str| strings(&["demo", "--quick", "--seed", seed, "--out", s(&o)]);
    kill_test(dir.path(), &demo("1"), &demo("2"), 2, false, 3);
}

#[test]
fn hostile_outputs_that_are_inputs_and_out_of_range_values_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (map, model, _) = inputs(dir.path());
    let tracks = dir.path().join("tracks.csv");
    std::fs::write(&tracks, "t,id,x,y\n0,1,1.0,1.0\n1,1,1.5,1.2\n2,1,2.0,1.4\n").unwrap();
    let before = (
        std::fs::read(&model).unwrap(),
        std::fs::read(&tracks).unwrap(),
    );
    let pgm = dir.path().join("f.pgm");
    let out = dir.path().join("out");
    // The model moved 1 km away: it does not overlap the map.
    let far = dir.path().join("far.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&String::from_utf8(before.0.clone()).unwrap()).unwrap();
    v["grid"]["origin"] = serde_json::json!([1000.0, 1000.0, 0.0]);
    std::fs::write(&far, v.to_string()).unwrap();
    let svg = dir.path().join("far.svg");
    let plan = |extra: &[&'static str]| {
        let mut v = vec![
            "plan",
            "--map",
            s(&map),
            "--model",
            s(&model),
            "--at",
            "1.5,1.5",
            "--out",
            s(&out),
        ];
        v.extend_from_slice(extra);
        v
    };
    assert_all_fail(&[
        (
            vec!["model", "render", s(&model), "--out", s(&model)],
            vec!["--out", "same file as MODEL"],
        ),
        (
            vec![
                "learn",
                "--static",
                "--tracks",
                s(&tracks),
                "--out",
                s(&tracks),
            ],
            vec!["--out", "same file as --tracks"],
        ),
        (
            vec!["map", "from-tracks", s(&tracks), "--out", s(&tracks)],
            vec!["--out", "same file as TRACKS"],
        ),
        (
            vec!["map", "from-tracks", s(&tracks), "--out", s(&pgm)],
            vec!["--out", "cannot end in .pgm"],
        ),
        (
            vec![
                "model",
                "render",
                s(&far),
                "--map",
                s(&map),
                "--out",
                s(&svg),
            ],
            vec!["--map", "do not overlap"],
        ),
        (
            plan(&["--robot-radius", "1e20"]),
            vec!["robot_radius", "[0, 10]"],
        ),
        (
            plan(&["--detection-radius", "1e308"]),
            vec!["[planner.actions] detection_radius", "at most 100"],
        ),
        (plan(&["--speed", "-1"]), vec!["[planner.actions] speed"]),
        (plan(&["--bin", "-1"]), vec!["'--bin"]),
        (plan(&["--seed", "-1"]), vec!["'--seed"]),
        (
            plan(&["--places", "99999999999999999999"]),
            vec!["--places", "is too large"],
        ),
    ]);
    assert_eq!(
        std::fs::read(&model).unwrap(),
        before.0,
        "the model is untouched"
    );
    assert_eq!(
        std::fs::read(&tracks).unwrap(),
        before.1,
        "the tracks are untouched"
    );
    assert!(!out.exists() && !pgm.exists() && !svg.exists());
}
