//! The configuration file: `config` prints defaults that parse back; `learn` and `trials` read
//! their sections; command-line flags override the file.

use std::fmt::Write as _;

use person_search_io::model_file::read_model;

use crate::plan::small_world;
use crate::util::run;

#[test]
fn printed_defaults_are_a_valid_config() {
    let r = run(&["config"]);
    assert_eq!(r.code, Some(0), "{r:?}");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("c.toml");
    std::fs::write(&path, &r.stdout).unwrap();
    let c = person_search_sim::files::config::read_config(&path).unwrap();
    assert_eq!(c, person_search_sim::files::config::Config::default());
    for section in [
        "[map]",
        "[model]",
        "[learn]",
        "[planner]",
        "[planner.actions]",
        "[simulation]",
    ] {
        assert!(r.stdout.contains(section), "{section}");
    }
}

#[test]
fn learn_and_trials_read_the_file_and_flags_win() {
    let dir = tempfile::tempdir().unwrap();
    let (map, model) = small_world(dir.path());
    // Tracks of one person sitting at (15, 5) for a minute, seen by a fixed camera.
    let tracks = dir.path().join("tracks.csv");
    let mut csv = String::from("t,track_id,x,y\n");
    for k in 0..60 {
        let _ = writeln!(csv, "{}.0,1,15.0,5.0", 36_000 + k);
    }
    std::fs::write(&tracks, csv).unwrap();
    let cfg = dir.path().join("c.toml");
    std::fs::write(
        &cfg,
        "[model]\ncell_size = 2.0\nbin_length = 86400.0\n[simulation]\nsight = \"none\"\nmax_time = 600.0\n",
    )
    .unwrap();
    let learned = dir.path().join("m.json");
    let base = |extra: &[&'static str]| -> Vec<String> {
        let mut v: Vec<&str> = vec![
            "learn",
            "--map",
            map.to_str().unwrap(),
            "--tracks",
            tracks.to_str().unwrap(),
            "--static",
            "--out",
            learned.to_str().unwrap(),
            "--config",
            cfg.to_str().unwrap(),
        ];
        v.extend_from_slice(extra);
        v.into_iter().map(String::from).collect()
    };
    let argv = |v: &[String]| run(&v.iter().map(String::as_str).collect::<Vec<_>>());
    let r = argv(&base(&[]));
    assert_eq!(r.code, Some(0), "{r:?}");
    let (m, _) = read_model(&learned).unwrap();
    assert_eq!(m.geometry().resolution(), 2.0);
    assert_eq!(m.bins().count(), 1);
    let r = argv(&base(&["--cell-size", "0.5"]));
    assert_eq!(r.code, Some(0), "{r:?}");
    let (m, _) = read_model(&learned).unwrap();
    assert_eq!(m.geometry().resolution(), 0.5);
    // trials: [simulation] from the file, --max-time from the flag.
    let out = dir.path().join("t");
    let r = run(&[
        "trials",
        "--map",
        map.to_str().unwrap(),
        "--model",
        model.to_str().unwrap(),
        "--calibration",
        "--at",
        "5,5",
        "--runs",
        "2",
        "--strategies",
        "w",
        "--max-time",
        "900",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(r.code, Some(0), "{r:?}");
    let table: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("table.json")).unwrap()).unwrap();
    assert_eq!(table["simulation"]["sight"], "none");
    assert_eq!(table["simulation"]["max_time"], 900.0);
}

/// The `(section, key, value)` lines of `config`'s output, commented-out keys included.
fn printed_keys(text: &str) -> Vec<(String, String, String)> {
    let mut section = String::new();
    let mut out = Vec::new();
    for line in text.lines() {
        let line = line.trim();
        if let Some(name) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            section = name.to_string();
            continue;
        }
        if section.is_empty() {
            continue;
        }
        // `key = value  # doc`, or `# key = value  # doc` for a key unset by default.
        let body = line.strip_prefix("# ").unwrap_or(line);
        let Some((key, rest)) = body.split_once(" = ") else {
            continue;
        };
        let value = rest.split("  #").next().unwrap_or("").trim().to_string();
        assert!(
            line.contains("  # ") && !line.ends_with("# "),
            "{section} {key}: no comment in {line:?}"
        );
        out.push((section.clone(), key.to_string(), value));
    }
    out
}

/// A valid value other than the default, as the flag takes it, and as `config` prints it.
fn other_value(section: &str, key: &str, default: &str) -> (String, String) {
    let quoted = |s: &str| (s.to_string(), format!("\"{s}\""));
    match (section, key) {
        ("map", "frame_id") => quoted("odom"),
        ("planner", "rates") => quoted("occurrence"),
        ("planner", "tsp") => quoted("ga"),
        ("planner", "objective") => quoted("deadline"),
        ("simulation", "sight") => quoted("all"),
        ("planner.actions", "confidence") => ("0.95".into(), "0.95".into()),
        ("planner.actions", "t_max") => ("150".into(), "150.0".into()),
        ("planner", "deadline") => ("120".into(), "120.0".into()),
        ("simulation", "dt") => ("0.05".into(), "0.05".into()),
        // t_max must stay a multiple of Δt.
        ("planner.actions", "dt") => ("0.5".into(), "0.5".into()),
        ("simulation", "fov_deg") => ("180".into(), "180.0".into()),
        ("model", "bin_length") => ("1800".into(), "1800.0".into()),
        ("model", "period") => ("172800".into(), "172800.0".into()),
        ("learn", "time_offset") => ("08:00".into(), "28800.0".into()),
        _ if default.contains('.') => {
            let v: f64 = default.parse().unwrap();
            let w = if v == 0.0 { 0.5 } else { v * 1.5 };
            (w.to_string(), format!("{w:?}"))
        }
        _ => {
            let v: u64 = default
                .parse()
                .unwrap_or_else(|_| panic!("{key} = {default}"));
            ((v + 1).to_string(), (v + 1).to_string())
        }
    }
}

/// The flag of `[section] key` in a command that reads `sections` (the rule of
/// `person-search config`'s header, written out independently here).
fn flag(keys: &[(String, String, String)], sections: &[&str], section: &str, key: &str) -> String {
    let name = key.replace('_', "-");
    let twins = keys
        .iter()
        .filter(|(s, k, _)| k == key && sections.contains(&s.as_str()))
        .count();
    if twins > 1 {
        format!("--{}-{name}", section.split('.').next().unwrap())
    } else {
        format!("--{name}")
    }
}

#[test]
fn every_config_key_can_be_set_by_a_flag_of_its_name() {
    let defaults = run(&["config"]);
    assert_eq!(defaults.code, Some(0), "{defaults:?}");
    let keys = printed_keys(&defaults.stdout);
    assert!(keys.len() >= 50, "{keys:?}");
    let all = [
        "map",
        "model",
        "learn",
        "found",
        "planner",
        "planner.actions",
        "simulation",
    ];
    for (section, key, default) in &keys {
        let (given, printed) = other_value(section, key, default);
        assert_ne!(&printed, default, "{section} {key}");
        let f = flag(&keys, &all, section, key);
        let r = run(&["config", &f, &given]);
        assert_eq!(r.code, Some(0), "config {f} {given}: {r:?}");
        let after = printed_keys(&r.stdout);
        let changed: Vec<_> = after
            .iter()
            .filter(|k| !(keys.contains(k) || k.0 == "planner" && k.1 == "deadline"))
            .collect();
        let want = (section.clone(), key.clone(), printed.clone());
        assert!(
            after.contains(&want),
            "config {f} {given}: {want:?} not in\n{}",
            r.stdout
        );
        // Only that key changed (a t_max also moves the commented default deadline).
        assert!(
            changed.iter().all(|k| **k == want),
            "config {f} {given} changed {changed:?}"
        );
        // The printed configuration is a valid file that holds the value.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.toml");
        std::fs::write(&path, &r.stdout).unwrap();
        person_search_io::config::read_config(&path)
            .unwrap_or_else(|e| panic!("config {f} {given}: {e}"));
    }
    // Each command takes the flags of the sections it reads, under the same rule (trials'
    // `--places` is its places.json, so its planner key is --planner-places).
    let commands: [(&str, &[&str]); 4] = [
        ("learn", &["model", "learn", "found"]),
        ("plan", &["map", "planner", "planner.actions"]),
        ("evaluate", &["map", "planner", "planner.actions"]),
        (
            "trials",
            &["map", "planner", "planner.actions", "simulation"],
        ),
    ];
    for (command, sections) in commands {
        let help = run(&[command, "--help"]);
        assert_eq!(help.code, Some(0), "{help:?}");
        for (section, key, _) in keys.iter().filter(|k| sections.contains(&k.0.as_str())) {
            let f = if command == "trials" && key == "places" {
                "--planner-places".to_string()
            } else {
                flag(&keys, sections, section, key)
            };
            assert!(
                help.stdout.contains(&format!("{f} <")),
                "{command} --help lacks {f} ([{section}] {key})"
            );
        }
    }
}

#[test]
fn config_flags_reach_the_commands_and_bad_values_name_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let (map, model) = small_world(dir.path());
    let out = dir.path().join("p");
    let base = [
        "plan",
        "--map",
        map.to_str().unwrap(),
        "--model",
        model.to_str().unwrap(),
        "--at",
        "2,2",
        "--out",
        out.to_str().unwrap(),
    ];
    let with = |extra: &[&str]| {
        let mut v = base.to_vec();
        v.extend_from_slice(extra);
        run(&v)
    };
    let r = with(&[
        "--t-max",
        "150",
        "--speed",
        "0.8",
        "--n-lambda",
        "20",
        "--json",
    ]);
    assert_eq!(r.code, Some(0), "{r:?}");
    let printed: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    assert_eq!(printed["schema"], "person-search/plan-summary/1");
    let plan: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("plan.json")).unwrap()).unwrap();
    assert_eq!(plan["parameters"]["actions"]["t_max"], 150.0);
    assert_eq!(plan["parameters"]["actions"]["speed"], 0.8);
    assert_eq!(plan["parameters"]["n_lambda"], 20);
    assert_eq!(
        printed["p_success_t_max"],
        plan["prediction"]["p_success_at_t_max"]
    );
    // --quiet: nothing on standard output.
    let r = with(&["--quiet"]);
    assert_eq!((r.code, r.stdout.as_str()), (Some(0), ""), "{r:?}");
    for (args, parts) in [
        (&["--t-max", "-5"][..], &["--t-max -5", "t_max"][..]),
        (&["--speed", "x"], &["--speed x", "not a number"]),
        (&["--speed", "1e9"], &["--speed 1e9", "0.001 to 20 m/s"]),
        (&["--l-fail", "0.01"], &["--l-fail 0.01", "at least 0.1 m"]),
        (
            &["--wait-margin", "1e9"],
            &["--wait-margin 1e9", "[0, t_max"],
        ),
        (
            &["--objective", "deadline", "--deadline", "0.3"],
            &["--deadline 0.3", "[dt = 1, t_max"],
        ),
        (&["--places", "2.5"], &["--places 2.5", "whole number"]),
        (&["--frame-id", "a;b"], &["--frame-id a;b", "frame_id"]),
        (&["--tsp", "best"], &["--tsp", "exact"]),
    ] {
        crate::util::assert_clean_failure(&with(args), parts);
    }
}
