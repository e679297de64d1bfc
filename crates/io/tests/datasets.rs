//! Dataset importers (fixtures and malformed input) and learning from the real datasets in
//! `../shared/data` (skipped with a printed reason when it is absent).

use std::path::{Path, PathBuf};

use person_search_core::grid::{GridGeometry, Point};
use person_search_core::model::{
    LearnParams, ModelParams, PeopleModel, TrackPoint, free_cells, grid_over_tracks, learn_static,
};
use person_search_io::import::{
    AtcOptions, EdinburghOptions, ImportError, ObsmatOptions, atc_model, read_atc_grid,
    read_edinburgh, read_obsmat,
};
use person_search_io::map::load_map;

use crate::util::shared_data;

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn obsmat_columns_time_and_order() {
    let dir = tempfile::tempdir().unwrap();
    // Grouped by pedestrian (as zara01), frame step 10 → 25 fps; y is column 5.
    let f = write(
        dir.path(),
        "obsmat.txt",
        "  1 1 -2.0 0 18.5 0 0 0\n 11 1 -2.1 0 18.0 0 0 0\n 21 1 -2.2 0 17.5 0 0 0\n\n\
         11 2 3.0 0 5.0 0 0 0\n 21 2 3.1 0 5.5 0 0 0\n",
    );
    let (pts, info) = read_obsmat(&f, &ObsmatOptions::default()).unwrap();
    assert_eq!((info.rows, info.pedestrians, info.frame_step), (5, 2, 10));
    assert_eq!((info.fps, info.fps_inferred), (25.0, true));
    let got: Vec<(f64, u64, f64, f64)> = pts.iter().map(|p| (p.t, p.track, p.x, p.y)).collect();
    assert_eq!(
        got,
        vec![
            (0.04, 1, -2.0, 18.5),
            (0.44, 1, -2.1, 18.0),
            (0.44, 2, 3.0, 5.0),
            (0.84, 1, -2.2, 17.5),
            (0.84, 2, 3.1, 5.5),
        ]
    );
    let (pts, info) = read_obsmat(
        &f,
        &ObsmatOptions {
            fps: Some(10.0),
            ..ObsmatOptions::default()
        },
    )
    .unwrap();
    assert!(!info.fps_inferred);
    assert_eq!(pts[0].t, 0.1);
}

#[test]
fn edinburgh_pixels_to_metres_with_y_up() {
    let dir = tempfile::tempdir().unwrap();
    let f = write(
        dir.path(),
        "tracks.test.txt",
        "% Total number of trajectories in file are  2 \n\n\
         Properties.R1=[2 90 99 1.0 2.0 3.0 0.5 0.5];\n TRACK.R1=[[100 80 90];[110 480 99]];\n\
         Properties.R2=[1 95 95 1.0];\n TRACK.R2=[[0 0 95]];\n",
    );
    let (pts, info) = read_edinburgh(&f, &EdinburghOptions::default()).unwrap();
    assert_eq!(
        (info.tracks, info.points, info.declared_tracks),
        (2, 3, Some(2))
    );
    let s = 0.0247;
    assert_eq!(
        pts[0],
        TrackPoint {
            t: 10.0,
            track: 1,
            x: 100.0 * s,
            y: 400.0 * s
        }
    );
    assert_eq!(
        pts[1],
        TrackPoint {
            t: 95.0 / 9.0,
            track: 2,
            x: 0.0,
            y: 480.0 * s
        }
    );
    assert_eq!(
        pts[2],
        TrackPoint {
            t: 11.0,
            track: 1,
            x: 110.0 * s,
            y: 0.0
        }
    );
}

#[test]
fn malformed_dataset_files_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let obs = |text: &str| {
        let f = write(dir.path(), "obsmat.txt", text);
        read_obsmat(&f, &ObsmatOptions::default())
            .map(|_| ())
            .unwrap_err()
            .to_string()
    };
    let edi = |text: &str| {
        let f = write(dir.path(), "tracks.x.txt", text);
        read_edinburgh(&f, &EdinburghOptions::default())
            .map(|_| ())
            .unwrap_err()
            .to_string()
    };
    let atc = |text: &str| {
        let f = write(dir.path(), "grid.csv", text);
        let map = GridGeometry::new(100, 100, 0.1, [0.0, 0.0, 0.0]).unwrap();
        read_atc_grid(&f)
            .and_then(|rows| atc_model(&f, &rows, &map, &AtcOptions::default()))
            .map(|_| ())
            .unwrap_err()
            .to_string()
    };
    let cases: Vec<(String, Vec<&str>)> = vec![
        (obs(""), vec!["obsmat.txt", "no obsmat rows"]),
        (
            obs("1 1 0 0 0 0 0\n"),
            vec!["obsmat.txt: line 1", "expected 8 numbers", "found 7"],
        ),
        (
            obs("1 1 0 0 0 0 0 0\n1.5 1 0 0 0 0 0 0\n"),
            vec!["line 2", "frame 1.5"],
        ),
        (obs("1 1 0 0 nan 0 0 0\n"), vec!["line 1", "finite"]),
        (
            obs("1 1 0 0 x 0 0 0\n"),
            vec!["line 1", "column 5", "\"x\""],
        ),
        (
            obs("1 1 0 0 0 0 0 0\n2 2 0 0 0 0 0 0\n"),
            vec!["cannot infer the frame rate", "--fps"],
        ),
        (edi(""), vec!["tracks.x.txt", "no TRACK lines"]),
        (
            edi("TRACK.R1=[[1 2 3];[4 5]];\n"),
            vec!["line 1", "TRACK.R1", "[x y frame]"],
        ),
        (
            edi("TRACK.R1=[[1 2 a]];\n"),
            vec!["line 1", "not three numbers"],
        ),
        (
            edi("Properties.R1=[3 1 2];\nTRACK.R1=[[1 2 3];[4 5 6]];\n"),
            vec!["line 2", "has 2 points but Properties.R1 says 3"],
        ),
        (
            edi("TRACK.R1=[[1 2 3]];\nTRACK.R1=[[1 2 3]];\n"),
            vec!["line 2", "appears twice"],
        ),
        (edi("hello\n"), vec!["line 1", "expected a `TRACK.Rk"]),
        (
            edi("TRACK.Rx=[[1 2 3]];\n"),
            vec!["line 1", "\"x\" is not an integer"],
        ),
        (atc(""), vec!["grid.csv", "header"]),
        (
            atc("x1,x2,t\n1,1,0\n"),
            vec!["line 1", "missing column `y`"],
        ),
        (atc("x1,x2,t,y,z\n"), vec!["line 1", "unknown column `z`"]),
        (atc("x1,x2,t,y\n"), vec!["no data rows"]),
        (
            atc("x1,x2,t,y\n1.25,1.25,0.5,3\n"),
            vec!["line 2", "hour index"],
        ),
        (
            atc("x1,x2,t,y\n1.25,1.25,0,-3\n"),
            vec!["line 2", "negative"],
        ),
        (
            atc("x1,x2,t,y\n1.25,nan,0,3\n"),
            vec!["line 2", "column `x2`"],
        ),
        (
            atc("x1,x2,t,y\n1.25,1.25,0,3\n1.25\n"),
            vec!["line 3", "1 fields"],
        ),
        (
            atc("x1,x2,t,y\n1.25,1.25,0,3\n50.25,1.25,0,3\n"),
            vec!["line 3", "outside the map"],
        ),
        (
            atc("x1,x2,t,y\n1.25,1.25,0,3\n1.4,1.1,0,5\n"),
            vec!["line 3", "second row", "first on line 2"],
        ),
    ];
    for (k, (msg, pieces)) in cases.iter().enumerate() {
        for p in pieces {
            assert!(msg.contains(p), "case {k}: {msg:?} lacks {p:?}");
        }
    }
    assert!(matches!(
        read_obsmat(
            Path::new("/nonexistent/obsmat.txt"),
            &ObsmatOptions::default()
        ),
        Err(ImportError::Io { .. })
    ));
}

#[test]
fn atc_fixture_maps_hours_to_bins() {
    let dir = tempfile::tempdir().unwrap();
    let f = write(
        dir.path(),
        "grid.csv",
        "x1,x2,t,y\n1.25,1.75,0,36\n1.25,1.75,2,1e-06\n0.25,0.25,2,7.2\n",
    );
    let map = GridGeometry::new(40, 40, 0.1, [0.0, 0.0, 0.0]).unwrap(); // 4 m × 4 m
    let rows = read_atc_grid(&f).unwrap();
    let m = atc_model(&f, &rows, &map, &AtcOptions::default()).unwrap();
    assert_eq!(
        (
            m.geometry().width(),
            m.geometry().height(),
            m.bins().count()
        ),
        (8, 8, 3)
    );
    assert_eq!(m.bins().period(), 3.0 * 3600.0);
    let c = m.cell_at(Point::new(1.25, 1.75)).unwrap();
    assert!((m.rate(c, 0) - 0.01).abs() < 1e-15);
    assert_eq!(m.rate(c, 2), 0.0);
    assert!(m.is_observed(c, 2), "an observed zero is observed");
    assert_eq!((m.alpha(c, 1), m.beta(c, 1)), (1.0, 1.0));
    assert!(!m.is_observed(c, 1));
    assert_eq!(m.beta(c, 0), 3601.0);
}

#[test]
fn real_obsmat_and_edinburgh_imports() {
    let Some(data) = shared_data("real_obsmat_and_edinburgh_imports") else {
        return;
    };
    for (scene, rows, peds, fps) in [
        ("eth", 8908, 360, 15.0),
        ("hotel", 6544, 390, 25.0),
        ("zara01", 5024, 148, 25.0),
    ] {
        let (pts, info) = read_obsmat(
            &data.join("eth_ucy").join(scene).join("obsmat.txt"),
            &ObsmatOptions::default(),
        )
        .unwrap();
        assert_eq!(
            (info.rows, info.pedestrians, info.fps),
            (rows, peds, fps),
            "{scene}"
        );
        assert!(pts.windows(2).all(|w| w[0].t <= w[1].t), "{scene} sorted");
    }
    let (pts, info) = read_edinburgh(
        &data.join("edinburgh_forum/tracks.01Jul.txt"),
        &EdinburghOptions::default(),
    )
    .unwrap();
    assert_eq!(
        (info.tracks, info.points, info.declared_tracks),
        (1262, 111_230, Some(1262))
    );
    // 640 × 480 px at 24.7 mm: inside 15.8 m × 11.9 m; about 10 hours at 9 fps.
    assert!(
        pts.iter()
            .all(|p| (0.0..=15.81).contains(&p.x) && (0.0..=11.86).contains(&p.y))
    );
    let span = pts.last().unwrap().t - pts[0].t;
    assert!((9.5 * 3600.0..10.5 * 3600.0).contains(&span), "{span}");
}

/// The ATC import reproduces the CSV's rates, converted to events per second, cell by cell.
#[test]
fn real_atc_import_reproduces_the_csv() {
    let Some(data) = shared_data("real_atc_import_reproduces_the_csv") else {
        return;
    };
    let dir = data.join("atc_copa_map");
    let map = load_map(&dir.join("atc_map_pgm.yaml")).unwrap();
    let file = dir.join("grid_atc_50cm_60min_train_xy.csv");
    let rows = read_atc_grid(&file).unwrap();
    assert_eq!(rows.len(), 76_456);
    let m = atc_model(&file, &rows, map.grid.geometry(), &AtcOptions::default()).unwrap();
    assert_eq!((m.geometry().width(), m.geometry().height()), (280, 120));
    assert_eq!(m.geometry().origin(), [-60.0, -40.0, 0.0]);
    assert_eq!(m.bins().count(), 120);
    let mut listed = vec![false; m.alpha_values().len()];
    let mut zeros = 0;
    for r in &rows {
        let cell = m.cell_at(Point::new(r.x, r.y)).unwrap();
        // The CSV gives cell centres: they are the model's cell centres.
        assert!(
            m.geometry()
                .index_centre(cell)
                .distance(Point::new(r.x, r.y))
                < 1e-9
        );
        let want = if r.people_per_hour <= 1e-6 {
            0.0
        } else {
            r.people_per_hour / 3600.0
        };
        zeros += usize::from(want == 0.0);
        let got = m.rate(cell, r.hour);
        assert!(
            (got - want).abs() <= 1e-12 * want,
            "line {}: {got} vs {want}",
            r.line
        );
        assert!(m.is_observed(cell, r.hour) || m.variance(cell, r.hour) > 2.7e-4);
        listed[r.hour * m.cell_count() + cell] = true;
    }
    assert!(
        (31_000..33_000).contains(&zeros),
        "{zeros} zero rows (41.6 %)"
    );
    for (k, &l) in listed.iter().enumerate() {
        if !l {
            assert_eq!((m.alpha_values()[k], m.beta_values()[k]), (1.0, 1.0));
        }
    }
    let max = (0..listed.len())
        .filter(|&k| listed[k])
        .map(|k| m.alpha_values()[k] / m.beta_values()[k])
        .fold(0.0, f64::max);
    assert!(
        (0.6..0.8).contains(&max),
        "largest rate {max} /s (about 2516 people per hour)"
    );
}

/// Checks of a model learned from real tracks: finite, non-negative rates, events only where
/// the tracks are, and rates that follow the tracks (correlation with the points per cell).
fn check_learned(name: &str, m: &PeopleModel, pts: &[TrackPoint], min_corr: f64) -> (f64, f64) {
    let g = m.geometry();
    let mut points = vec![0.0f64; g.len()];
    for p in pts {
        if let Some(c) = g.index_of(Point::new(p.x, p.y)) {
            points[c] += 1.0;
        }
    }
    let bins: Vec<usize> = (0..m.bins().count())
        .filter(|&b| m.observed_count(b) > 0)
        .collect();
    assert!(!bins.is_empty(), "{name}: no observed bin");
    let mut rates = vec![0.0; g.len()];
    for &b in &bins {
        for c in 0..g.len() {
            let r = m.rate(c, b);
            assert!(r.is_finite() && r >= 0.0, "{name}: rate {r}");
            assert!(
                m.alpha(c, b) == 1.0 || points[c] > 0.0,
                "{name}: events in a cell without track points"
            );
            rates[c] += m.admissible_rate(c, b);
        }
    }
    // Pearson correlation between the summed rate and the number of track points per cell,
    // over the cells observed at least once.
    let obs: Vec<usize> = (0..g.len())
        .filter(|&c| bins.iter().any(|&b| m.is_observed(c, b)))
        .collect();
    let n = obs.len() as f64;
    let (mr, mp) = (
        obs.iter().map(|&c| rates[c]).sum::<f64>() / n,
        obs.iter().map(|&c| points[c]).sum::<f64>() / n,
    );
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for &c in &obs {
        let (x, y) = (rates[c] - mr, points[c] - mp);
        sxy += x * y;
        sxx += x * x;
        syy += y * y;
    }
    let corr = sxy / (sxx * syy).sqrt();
    assert!(corr > min_corr, "{name}: correlation {corr}");
    // The busiest tenth of the cells holds most of the rate.
    let mut sorted: Vec<f64> = obs.iter().map(|&c| rates[c]).collect();
    sorted.sort_by(|a, b| b.total_cmp(a));
    let top: f64 = sorted[..sorted.len().div_ceil(10)].iter().sum();
    let share = top / sorted.iter().sum::<f64>();
    let max = sorted[0];
    assert!(share > 0.2, "{name}: top tenth holds {share}");
    let positive: Vec<f64> = sorted.iter().copied().filter(|&r| r > 0.0).collect();
    // Shown with --nocapture.
    println!(
        "{name}: {} observed cells, rate (summed over bins) {:.2e} .. {:.2e} /s, top tenth holds \
         {:.0} %, correlation with points per cell {corr:.3}",
        obs.len(),
        positive.last().copied().unwrap_or(0.0),
        max,
        100.0 * share
    );
    (corr, max)
}

#[test]
fn real_static_learning_follows_the_tracks() {
    let Some(data) = shared_data("real_static_learning_follows_the_tracks") else {
        return;
    };
    let eth = data.join("eth_ucy");
    let params = ModelParams::default();
    let lp = LearnParams::default();
    for scene in ["eth", "hotel"] {
        let (pts, _) = read_obsmat(
            &eth.join(scene).join("obsmat.txt"),
            &ObsmatOptions::default(),
        )
        .unwrap();
        let map = load_map(&eth.join(scene).join("map_world.yaml")).unwrap();
        let mut m = PeopleModel::over_map(&map.grid, &params).unwrap();
        let mask = free_cells(&map.grid, m.geometry());
        let st = learn_static(&mut m, &mask, &pts, None, &lp).unwrap();
        assert!(st.counted_events > 1000, "{scene}: {st:?}");
        check_learned(scene, &m, &pts, 0.7);
    }
    // zara01 has no map: a grid over the tracks' bounding box, every cell observed.
    let (pts, _) = read_obsmat(&eth.join("zara01/obsmat.txt"), &ObsmatOptions::default()).unwrap();
    let g = grid_over_tracks(&pts, 1.0).unwrap();
    let mut m = PeopleModel::new(g, &params).unwrap();
    learn_static(&mut m, &vec![true; g.len()], &pts, None, &lp).unwrap();
    check_learned("zara01", &m, &pts, 0.7);
    // The Edinburgh day (no map either), read as starting at 08:00: ten hourly bins, 08:00 to 18:00.
    let (pts, _) = read_edinburgh(
        &data.join("edinburgh_forum/tracks.01Jul.txt"),
        &EdinburghOptions::default(),
    )
    .unwrap();
    let g = grid_over_tracks(&pts, 1.0).unwrap();
    let mut m = PeopleModel::new(g, &params).unwrap();
    let lp8 = LearnParams {
        time_offset: 8.0 * 3600.0,
        ..lp
    };
    let st = learn_static(&mut m, &vec![true; g.len()], &pts, None, &lp8).unwrap();
    assert!(st.tracks.kept > 1200, "{st:?}");
    assert_eq!(
        (0..24)
            .filter(|&b| m.observed_count(b) > 0)
            .collect::<Vec<_>>(),
        (8..18).collect::<Vec<_>>()
    );
    check_learned("edinburgh", &m, &pts, 0.7);
}
