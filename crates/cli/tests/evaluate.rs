//! `person-search evaluate` end to end: files, their agreement, thread-count independence, bad
//! flags.

use crate::plan::small_world;
use crate::util::{assert_clean_failure, run};

fn strip_plan_ms(csv: &str) -> String {
    csv.lines()
        .map(|l| l.rsplit_once(',').map_or(l, |(a, _)| a).to_string())
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn evaluate_writes_agreeing_files_independent_of_threads() {
    let dir = tempfile::tempdir().unwrap();
    let (map, model) = small_world(dir.path());
    let mut outs = Vec::new();
    for threads in ["1", "2"] {
        let out = dir.path().join(format!("eval{threads}"));
        let r = run(&[
            "evaluate",
            "--map",
            map.to_str().unwrap(),
            "--model",
            model.to_str().unwrap(),
            "--starts",
            "12",
            "--seed",
            "4",
            "--threads",
            threads,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(r.code, Some(0), "{r:?}");
        outs.push(out);
    }
    for f in [
        "summary.json",
        "summary.md",
        "success.svg",
        "success_exact.svg",
        "mtts.svg",
    ] {
        assert_eq!(
            std::fs::read(outs[0].join(f)).unwrap(),
            std::fs::read(outs[1].join(f)).unwrap(),
            "{f} differs between thread counts"
        );
    }
    let csv0 = std::fs::read_to_string(outs[0].join("results.csv")).unwrap();
    let csv1 = std::fs::read_to_string(outs[1].join("results.csv")).unwrap();
    assert_eq!(strip_plan_ms(&csv0), strip_plan_ms(&csv1));
    // 12 poses × 8 strategies, with a header.
    let lines: Vec<&str> = csv0.lines().collect();
    assert_eq!(lines.len(), 1 + 12 * 8);
    let header: Vec<&str> = lines[0].split(',').collect();
    assert_eq!(header[..5], ["pose", "x", "y", "strategy", "engine"]);
    assert!(header.contains(&"p_s_140") && header.contains(&"exact_p_s_140"));
    // The summary's medians are the medians of the rows.
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(outs[0].join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["schema"], "person-search/evaluation/1");
    assert_eq!(summary["summary"]["poses"], 12);
    let col = header.iter().position(|h| *h == "p_s_140").unwrap();
    for (k, st) in summary["summary"]["strategies"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
    {
        let id = st["strategy"].as_str().unwrap();
        let mut v: Vec<f64> = lines[1..]
            .iter()
            .map(|l| l.split(',').collect::<Vec<_>>())
            .filter(|c| c[3] == id)
            .map(|c| c[col].parse().unwrap())
            .collect();
        assert_eq!(v.len(), 12, "{id}");
        v.sort_by(f64::total_cmp);
        let median = f64::midpoint(v[5], v[6]);
        let got = st["p_success"][6]["median"].as_f64().unwrap();
        assert!(
            (got - median).abs() < 1e-12,
            "{id} (#{k}): {got} vs {median}"
        );
    }
    let md = std::fs::read_to_string(outs[0].join("summary.md")).unwrap();
    assert!(md.contains("| psbt |") && md.contains("paper"));
}

#[test]
fn evaluate_bad_flags() {
    let dir = tempfile::tempdir().unwrap();
    let (map, model) = small_world(dir.path());
    let (m, mo) = (map.to_str().unwrap(), model.to_str().unwrap());
    let out = dir.path().join("e");
    let o = out.to_str().unwrap();
    let base = ["evaluate", "--map", m, "--model", mo, "--out", o];
    let with = |extra: &[&str]| {
        let mut v = base.to_vec();
        v.extend_from_slice(extra);
        run(&v)
    };
    assert_clean_failure(&with(&["--starts", "0"]), &["--starts"]);
    // Absurd sizes are refused before anything is allocated.
    assert_clean_failure(&with(&["--starts", "1000000000000"]), &["--starts", "1 to"]);
    assert_clean_failure(&with(&["--threads", "0"]), &["--threads"]);
    assert_clean_failure(
        &with(&["--strategies", "psbt,best"]),
        &["--strategies", "best"],
    );
    assert_clean_failure(&with(&["--bin", "99"]), &["--bin 99"]);
    // The report times reach 140 s: a shorter horizon is refused naming the flag.
    assert_clean_failure(
        &with(&["--t-max", "20"]),
        &["t_max = 20 s", "--t-max", "at least 140 s"],
    );
    assert!(!out.exists());
}
