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
            vec!["dt = 0.000000001", "steps"],
        ),
        (
            "tmax.toml",
            "[planner.actions]\nt_max = 1e9\n",
            vec!["t_max = 1000000000", "steps"],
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
        vec!["--t-max", "t_max = 1000000000", "steps"],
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
