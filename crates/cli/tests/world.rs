//! `person-search world demo` end to end.

use crate::util::{assert_clean_failure, run};

#[test]
fn world_demo_writes_the_six_files() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("demo");
    let out_s = out.to_str().unwrap();
    let r = run(&[
        "world",
        "demo",
        "--days",
        "1",
        "--seed",
        "4",
        "--rate-days",
        "1",
        "--out",
        out_s,
    ]);
    assert_eq!(r.code, Some(0), "{r:?}");
    for f in [
        "map.yaml",
        "map.pgm",
        "truth.json",
        "places.json",
        "poses.csv",
        "tracks.csv",
    ] {
        let len = std::fs::metadata(out.join(f)).map_or(0, |m| m.len());
        assert!(len > 0, "{f} missing or empty");
    }
    assert!(
        r.stdout.contains("stor (") && r.stdout.contains("cafe ("),
        "{}",
        r.stdout
    );
    // Piped: no progress bar on stderr.
    assert!(r.stderr.is_empty(), "{}", r.stderr);
}

#[test]
fn world_demo_refuses_bad_flags() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().to_str().unwrap();
    for (flags, expected) in [
        (["--days", "0"], "0 is not in 1..=366"),
        (["--days", "two"], "invalid value 'two' for '--days"),
        (["--seed", "-1"], "invalid value '-1' for '--seed"),
        (["--rate-days", "5000"], "5000 is not in 0..=1000"),
    ] {
        let mut args = vec!["world", "demo", "--out", dir];
        args.extend(flags);
        assert_clean_failure(&run(&args), &[expected]);
    }
    // Without --out the world goes to person-search-world/, as demo's to person-search-demo/.
    let help = run(&["world", "demo", "--help"]);
    assert!(
        help.stdout.contains("[default: person-search-world]"),
        "{}",
        help.stdout
    );
    // An output folder that cannot be created: one clear message naming it, exit code 1.
    let file = tmp.path().join("a-file");
    std::fs::write(&file, b"x").unwrap();
    let sub = file.join("sub");
    let r = run(&[
        "world",
        "demo",
        "--days",
        "1",
        "--rate-days",
        "0",
        "--out",
        sub.to_str().unwrap(),
    ]);
    assert_eq!(r.code, Some(1), "{r:?}");
    assert!(
        r.stderr.starts_with("error: ") && r.stderr.contains("a-file/sub"),
        "{}",
        r.stderr
    );
}
