//! `import eth-ucy|edinburgh --transform DX,DY[,YAW]`: the tracks put into a map's frame.

use crate::util::{assert_clean_failure, run, s};

/// Two pedestrians over frames 0, 10, 20 (25 fps inferred), positions in columns 3 and 5.
const OBSMAT: &str = "\
0 1 1.0 0 0.0 0 0 0
10 1 2.0 0 0.0 0 0 0
20 1 3.0 0 1.0 0 0 0
0 2 0.0 0 2.0 0 0 0
10 2 0.0 0 3.0 0 0 0
20 2 0.5 0 4.0 0 0 0
";

fn rows(csv: &str) -> Vec<(f64, u64, f64, f64)> {
    csv.lines()
        .skip(1)
        .map(|l| {
            let v: Vec<&str> = l.split(',').collect();
            (
                v[0].parse().unwrap(),
                v[1].parse().unwrap(),
                v[2].parse().unwrap(),
                v[3].parse().unwrap(),
            )
        })
        .collect()
}

#[test]
fn eth_ucy_transform_moves_and_rotates_the_tracks() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("obsmat.txt");
    std::fs::write(&input, OBSMAT).unwrap();
    let plain = dir.path().join("plain");
    let r = run(&["import", "eth-ucy", s(&input), "--out", s(&plain)]);
    assert_eq!(r.code, Some(0), "{r:?}");
    let moved = dir.path().join("moved");
    // A quarter turn, then (10, -5): (x, y) → (10 − y, −5 + x).
    let r = run(&[
        "import",
        "eth-ucy",
        s(&input),
        "--out",
        s(&moved),
        "--transform",
        "10,-5,1.5707963267948966",
    ]);
    assert_eq!(r.code, Some(0), "{r:?}");
    assert!(r.stdout.contains("transform: rotated by"), "{}", r.stdout);
    let a = rows(&std::fs::read_to_string(plain.join("tracks.csv")).unwrap());
    let b = rows(&std::fs::read_to_string(moved.join("tracks.csv")).unwrap());
    assert_eq!(a.len(), 6);
    for (p, q) in a.iter().zip(&b) {
        assert_eq!((p.0, p.1), (q.0, q.1));
        assert!((q.2 - (10.0 - p.3)).abs() < 1e-12, "{p:?} {q:?}");
        assert!((q.3 - (-5.0 + p.2)).abs() < 1e-12, "{p:?} {q:?}");
    }
    // Without a yaw: a translation only.
    let r = run(&[
        "import",
        "eth-ucy",
        s(&input),
        "--out",
        s(&moved),
        "--transform",
        "1.5,2",
    ]);
    assert_eq!(r.code, Some(0), "{r:?}");
    let c = rows(&std::fs::read_to_string(moved.join("tracks.csv")).unwrap());
    for (p, q) in a.iter().zip(&c) {
        assert!((q.2 - p.2 - 1.5).abs() < 1e-12 && (q.3 - p.3 - 2.0).abs() < 1e-12);
    }
    for bad in ["1", "1,2,3,4", "a,b", "1,inf"] {
        let r = run(&[
            "import",
            "eth-ucy",
            s(&input),
            "--out",
            s(&moved),
            "--transform",
            bad,
        ]);
        assert_clean_failure(&r, &["--transform", "DX,DY"]);
    }
}
