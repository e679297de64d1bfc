//! Robot log CSVs: parsing, round trips and every malformed input (table-driven).

use std::path::Path;

use person_search_core::model::{Pose, TrackPoint};
use person_search_io::logs::{
    ColumnNames, LogError, POSE_FIELDS, TRACK_FIELDS, parse_poses, parse_poses_with, parse_tracks,
    parse_tracks_with, read_poses, read_tracks, write_poses, write_tracks,
};

#[test]
fn columns_by_name_in_any_order() {
    let p = parse_poses(
        Path::new("p.csv"),
        b" y , t ,x,yaw\n2.5, 0, 1, 0.5\n3,0.1,1.5,-0.5\n\n",
    )
    .unwrap();
    assert_eq!(
        p,
        vec![
            Pose {
                t: 0.0,
                x: 1.0,
                y: 2.5,
                yaw: Some(0.5)
            },
            Pose {
                t: 0.1,
                x: 1.5,
                y: 3.0,
                yaw: Some(-0.5)
            },
        ]
    );
    let p = parse_poses(Path::new("p.csv"), b"t,x,y\n1e9,1,2\n").unwrap();
    assert_eq!(p[0].yaw, None);
    assert_eq!(p[0].t, 1e9);
    let t = parse_tracks(
        Path::new("t.csv"),
        b"x,y,track_id,t\n1,2,7,0\n3,4,8,0\n5,6,7,0.4\n",
    )
    .unwrap();
    assert_eq!(t.len(), 3);
    assert_eq!(
        t[2],
        TrackPoint {
            t: 0.4,
            track: 7,
            x: 5.0,
            y: 6.0
        }
    );
}

#[test]
fn write_then_read_gives_the_same_values() {
    let dir = tempfile::tempdir().unwrap();
    let poses: Vec<Pose> = (0..50)
        .map(|k| {
            let t = 1_622_380_800.0 + f64::from(k) * 0.1;
            Pose {
                t,
                x: (t * 0.37).sin() * 10.0,
                y: 1.0 / 3.0 + f64::from(k),
                yaw: Some(0.1 * f64::from(k)),
            }
        })
        .collect();
    let tracks: Vec<TrackPoint> = (0..50)
        .map(|k| TrackPoint {
            t: f64::from(k / 3) * 0.4,
            track: u64::from(k as u32 % 3) + 1_000_000_007,
            x: -1e-7 * f64::from(k),
            y: 12_345.678_9,
        })
        .collect();
    let pf = dir.path().join("poses.csv");
    let tf = dir.path().join("tracks.csv");
    write_poses(&pf, &poses).unwrap();
    write_tracks(&tf, &tracks).unwrap();
    assert_eq!(read_poses(&pf).unwrap(), poses);
    assert_eq!(read_tracks(&tf).unwrap(), tracks);
    let text = std::fs::read_to_string(&tf).unwrap();
    assert!(
        text.starts_with("t,track_id,x,y\n0,1000000007,0,12345.6789\n"),
        "{text}"
    );
    // Without yaw on every pose the column is left out.
    let mut no_yaw = poses.clone();
    no_yaw[3].yaw = None;
    write_poses(&pf, &no_yaw).unwrap();
    assert!(std::fs::read_to_string(&pf).unwrap().starts_with("t,x,y\n"));
}

/// One bad-input case: which reader, the text, pieces of the message, the expected variant.
type Case = (
    Which,
    &'static str,
    Vec<&'static str>,
    fn(&LogError) -> bool,
);

enum Which {
    Poses,
    Tracks,
}

#[test]
fn bad_input_is_refused_with_file_line_and_column() {
    use Which::{Poses, Tracks};
    // (kind, text, pieces the message must contain, the variant)
    let cases: Vec<Case> = vec![
        (Poses, "", vec!["log.csv", "empty", "t,x,y[,yaw]"], |e| {
            matches!(e, LogError::Empty { .. })
        }),
        (
            Tracks,
            "  \n\n",
            vec!["log.csv", "empty", "t,track_id,x,y"],
            |e| matches!(e, LogError::Empty { .. }),
        ),
        (Poses, "t,x,y\n", vec!["log.csv", "no data rows"], |e| {
            matches!(e, LogError::NoRows { .. })
        }),
        (
            Poses,
            "t,x\n0,1\n",
            vec!["line 1", "missing column `y`", "t,x"],
            |e| matches!(e, LogError::MissingColumn { column: "y", .. }),
        ),
        (
            Tracks,
            "t,x,y\n0,1,2\n",
            vec!["missing column `track_id`"],
            |e| {
                matches!(
                    e,
                    LogError::MissingColumn {
                        column: "track_id",
                        ..
                    }
                )
            },
        ),
        (
            Poses,
            "t,x,x,y\n0,1,2,3\n",
            vec!["column `x` appears twice"],
            |e| matches!(e, LogError::DuplicateColumn { .. }),
        ),
        (
            Poses,
            "t,x,y\n0,1,2\n1,nan,2\n",
            vec![
                "log.csv",
                "line 3",
                "column `x`",
                "\"nan\"",
                "finite number",
            ],
            |e| {
                matches!(
                    e,
                    LogError::BadValue {
                        line: 3,
                        column: "x",
                        ..
                    }
                )
            },
        ),
        (
            Poses,
            "t,x,y\n0,1,2\ninf,1,2\n",
            vec!["line 3", "column `t`", "\"inf\""],
            |e| {
                matches!(
                    e,
                    LogError::BadValue {
                        line: 3,
                        column: "t",
                        ..
                    }
                )
            },
        ),
        (
            Poses,
            "t,x,y\n0,1,\n",
            vec!["line 2", "column `y`", "\"\""],
            |e| matches!(e, LogError::BadValue { line: 2, .. }),
        ),
        (
            Poses,
            "t,x,y,yaw\n0,1,2,NaN\n",
            vec!["line 2", "column `yaw`"],
            |e| matches!(e, LogError::BadValue { column: "yaw", .. }),
        ),
        (
            Tracks,
            "t,track_id,x,y\n0,1.5,2,3\n",
            vec!["line 2", "column `track_id`", "non-negative integer"],
            |e| {
                matches!(
                    e,
                    LogError::BadValue {
                        column: "track_id",
                        ..
                    }
                )
            },
        ),
        (
            Tracks,
            "t,track_id,x,y\n0,-1,2,3\n",
            vec!["column `track_id`"],
            |e| matches!(e, LogError::BadValue { .. }),
        ),
        (
            Tracks,
            "t,track_id,x,y\n0,1,2,abc\n",
            vec!["line 2", "column `y`", "\"abc\""],
            |e| matches!(e, LogError::BadValue { column: "y", .. }),
        ),
        (
            Poses,
            "t,x,y\n0,1,2\n1,1\n",
            vec!["line 3", "the row has 2 fields, the header has 3"],
            |e| matches!(e, LogError::Csv { line: 3, .. }),
        ),
        (
            Poses,
            "t,x,y\n5,1,2\n4,1,2\n",
            vec!["line 3", "t = 4 is before", "t = 5", "strictly increasing"],
            |e| matches!(e, LogError::Unsorted { line: 3, .. }),
        ),
        (
            Poses,
            "t,x,y\n5,1,2\n5,1,2\n",
            vec!["line 3", "equal to"],
            |e| matches!(e, LogError::Unsorted { .. }),
        ),
        (
            Tracks,
            "t,track_id,x,y\n0,1,0,0\n2,1,0,0\n1,2,0,0\n",
            vec!["line 4", "t = 1 is before", "sorted by time"],
            |e| matches!(e, LogError::Unsorted { line: 4, .. }),
        ),
    ];
    let file = Path::new("log.csv");
    for (k, (which, text, pieces, variant)) in cases.iter().enumerate() {
        let err = match which {
            Which::Poses => parse_poses(file, text.as_bytes()).map(|_| ()).unwrap_err(),
            Which::Tracks => parse_tracks(file, text.as_bytes()).map(|_| ()).unwrap_err(),
        };
        let msg = err.to_string();
        assert!(variant(&err), "case {k}: unexpected variant: {msg}");
        for p in pieces {
            assert!(msg.contains(p), "case {k}: {msg:?} lacks {p:?}");
        }
    }
    // Equal track times are fine (several people per frame).
    assert!(parse_tracks(file, b"t,track_id,x,y\n0,1,0,0\n0,2,0,0\n").is_ok());
    // A missing file names it.
    let err = read_poses(Path::new("/nonexistent/poses.csv")).unwrap_err();
    assert!(
        err.to_string()
            .contains("/nonexistent/poses.csv: cannot read")
    );
}

#[test]
fn extra_columns_are_skipped_and_listed() {
    let f = Path::new("log.csv");
    let poses = parse_poses_with(
        f,
        b"t,x,theta,y\n0,1,0.5,2\n1,3,0.5,4\n",
        &ColumnNames::default(),
    )
    .unwrap();
    assert_eq!(poses.ignored, ["theta"]);
    assert_eq!(
        poses.rows,
        parse_poses(f, b"t,x,y\n0,1,2\n1,3,4\n").unwrap()
    );
    assert!(poses.rows.iter().all(|p| p.yaw.is_none()));
    let tracks = parse_tracks_with(
        f,
        b"cov_xx,t,track_id,x,y,label\n9,0,1,2,3,a\n9,1,1,2.5,3,b\n",
        &ColumnNames::default(),
    )
    .unwrap();
    assert_eq!(tracks.ignored, ["cov_xx", "label"]);
    assert_eq!(
        tracks.rows,
        parse_tracks(f, b"t,track_id,x,y\n0,1,2,3\n1,1,2.5,3\n").unwrap()
    );
}

#[test]
fn renamed_columns_are_read_as_their_fields() {
    let f = Path::new("log.csv");
    let names = ColumnNames::parse("t=stamp, track_id=person,x=px,y=py", &TRACK_FIELDS).unwrap();
    let renamed = parse_tracks_with(
        f,
        b"stamp,person,py,px,t\n0,7,3,2,99\n0.5,7,3.5,2,99\n",
        &names,
    )
    .unwrap();
    // The file's own `t` column holds no field once `t` is read from `stamp`.
    assert_eq!(renamed.ignored, ["t"]);
    assert_eq!(
        renamed.rows,
        parse_tracks(f, b"t,track_id,x,y\n0,7,2,3\n0.5,7,2,3.5\n").unwrap()
    );
    let yaw = ColumnNames::parse("yaw=theta", &POSE_FIELDS).unwrap();
    let poses = parse_poses_with(f, b"t,x,y,theta\n0,1,2,0.25\n", &yaw).unwrap();
    assert_eq!(poses.rows[0].yaw, Some(0.25));
    assert!(poses.ignored.is_empty());
    // A renamed column that is not there names both names.
    let e = parse_tracks_with(f, b"t,track_id,x,y\n0,1,2,3\n", &names)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("missing column `stamp` (field `t`, as the column names say)"),
        "{e}"
    );
    assert!(matches!(
        parse_tracks_with(f, b"t,track_id,x,y\n0,1,2,3\n", &names),
        Err(LogError::MissingColumn { column: "t", .. })
    ));
}

#[test]
fn column_names_are_checked() {
    for (spec, piece) in [
        ("t", "is not FIELD=COLUMN"),
        (
            "time=t",
            "\"time\" is not a field (expected one of t, track_id, x, y)",
        ),
        ("x=", "x: the column name is empty"),
        ("x=a,x=b", "x is given twice"),
        ("x=a,y=a", "x and y both name the column \"a\""),
        (" , ", "expected FIELD=COLUMN pairs"),
    ] {
        let e = ColumnNames::parse(spec, &TRACK_FIELDS).unwrap_err();
        assert!(e.contains(piece), "{spec:?}: {e}");
    }
}
