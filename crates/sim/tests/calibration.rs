//! Calibration of the trials: binomial intervals, the summary on hand-made records with numbers
//! worked out by hand, and the reliability bins.

use person_search_core::grid::Point;
use person_search_core::planner::Strategy;
use person_search_core::stats::{Z_95, Z_99, wilson_interval};
use person_search_sim::execution::calibration::{RELIABILITY_BINS, calibrate, reliability_bins};
use person_search_sim::execution::trials::{
    HelpPlace, Prediction, RunEnd, RunOutcome, RunRecord, TrialParams, Trials,
};

fn close(a: f64, b: f64, what: &str) {
    assert!((a - b).abs() < 1e-12, "{what}: {a} != {b}");
}

/// A run: `returned` after that many seconds (or failed), exact p_s,T(t) = `exact · (t/200)`
/// at the checkpoints 50, 100, 150, 200, and the own prediction likewise from `own`.
fn record(
    place: usize,
    strategy: Strategy,
    run: usize,
    returned: Option<f64>,
    exact: f64,
    own: f64,
) -> RunRecord {
    let at = |p: f64| vec![0.25 * p, 0.5 * p, 0.75 * p, p];
    RunRecord {
        place,
        strategy,
        run,
        start: 0.0,
        bin: 0,
        tree: "W_P0".into(),
        predicted: Prediction {
            p_success: own,
            mtts: None,
        },
        exact: Prediction {
            p_success: exact,
            mtts: None,
        },
        outcome: RunOutcome {
            success: returned.is_some(),
            end: if returned.is_some() {
                RunEnd::Returned
            } else {
                RunEnd::SearchFailed
            },
            cause: if returned.is_some() {
                "returned"
            } else {
                "timeout"
            },
            duration: returned.unwrap_or(1800.0),
            found_after: returned,
            found_by: None,
            person: None,
            distance: 0.0,
            leaves_started: 1,
        },
        predicted_at: at(own),
        exact_at: at(exact),
    }
}

/// Place A, PSBT: 10 runs with exact p_s,T(200) = 0.05, 0.15, …, 0.95 and own 0.95; runs 0 and 1
/// fail, run 2 succeeds only after 250 s, runs 3..9 are back after 30, 45, 60, 90, 120, 180 and
/// 200 s (7 back by t_max). Place B, PSBT: 10 runs back after 10 s, predicted 1. Place A, W: 10
/// failures predicted 0.1. Place B, W: no runs.
fn hand_made() -> Trials {
    let place = |name: &str| HelpPlace {
        name: name.into(),
        point: Point::new(0.0, 0.0),
    };
    let mut records = Vec::new();
    let back = [
        None,
        None,
        Some(250.0),
        Some(30.0),
        Some(45.0),
        Some(60.0),
        Some(90.0),
        Some(120.0),
        Some(180.0),
        Some(200.0),
    ];
    for (i, &b) in back.iter().enumerate() {
        let p = 0.05 + 0.1 * i as f64;
        records.push(record(0, Strategy::Psbt, i, b, p, 0.95));
        records.push(record(0, Strategy::W, i, None, 0.1, 0.1));
    }
    for i in 0..10 {
        records.push(record(1, Strategy::Psbt, i, Some(10.0), 1.0, 1.0));
    }
    Trials {
        places: vec![place("A"), place("B")],
        records,
        warnings: Vec::new(),
        checkpoints: vec![50.0, 100.0, 150.0, 200.0],
    }
}

#[test]
fn calibration_wilson_interval_matches_known_values() {
    // R: prop.test(7, 10, correct = FALSE)$conf.int, and with conf.level = 0.99.
    let i = wilson_interval(7, 10, Z_95).unwrap();
    assert!((i.lo - 0.396_778_1).abs() < 1e-7 && (i.hi - 0.892_208_7).abs() < 1e-7);
    let i = wilson_interval(7, 10, Z_99).unwrap();
    assert!((i.lo - 0.320_024_7).abs() < 1e-7 && (i.hi - 0.920_433_7).abs() < 1e-7);
    // 0 of 10: [0, 0.2775328] (95 %), [0, 0.3988541] (99 %).
    let i = wilson_interval(0, 10, Z_95).unwrap();
    assert!(i.lo == 0.0 && (i.hi - 0.277_532_8).abs() < 1e-7);
    let i = wilson_interval(0, 10, Z_99).unwrap();
    assert!(i.lo == 0.0 && (i.hi - 0.398_854_1).abs() < 1e-7);
    // Newcombe (1998) Table I: 81/263 → 0.2553–0.3662.
    let i = wilson_interval(81, 263, Z_95).unwrap();
    assert!((i.lo - 0.2553).abs() < 5e-5 && (i.hi - 0.3662).abs() < 5e-5);
}

#[test]
fn calibration_summary_of_hand_made_records() {
    let trials = hand_made();
    let cal = calibrate(&trials, &[Strategy::Psbt, Strategy::W]);
    assert_eq!(cal.checkpoints, vec![50.0, 100.0, 150.0, 200.0]);
    // Place B has no W runs: three cells.
    let cells: Vec<(usize, Strategy)> = cal.cells.iter().map(|c| (c.place, c.strategy)).collect();
    assert_eq!(
        cells,
        [(0, Strategy::Psbt), (0, Strategy::W), (1, Strategy::Psbt)]
    );
    let a = &cal.cells[0];
    assert_eq!(a.runs, 10);
    // Back by 50, 100, 150, 200 s: 2, 4, 5, 7 (200 s exactly counts; 250 s does not).
    let realised: Vec<usize> = a.checkpoints.iter().map(|r| r.realised).collect();
    assert_eq!(realised, [2, 4, 5, 7]);
    let top = a.checkpoints[3];
    assert_eq!(top.t, 200.0);
    close(top.share, 0.7, "share");
    close(top.exact_mean, 0.5, "exact mean");
    close(top.predicted_mean, 0.95, "own mean");
    close(top.gap, -0.2, "gap");
    // 99 % Wilson interval of 7/10: [0.3200, 0.9204]: 0.5 inside, 0.95 outside.
    assert!((top.ci99.lo - 0.320_024_7).abs() < 1e-7);
    assert!((top.ci95.lo - 0.396_778_1).abs() < 1e-7);
    assert!(top.exact_in_ci99 && !top.predicted_in_ci99);
    // Exact means at 50, 100, 150 s: 0.125, 0.25, 0.375; gaps against 0.2, 0.4, 0.5.
    for (k, (m, g)) in [(0.125, -0.075), (0.25, -0.15), (0.375, -0.125)]
        .iter()
        .enumerate()
    {
        close(a.checkpoints[k].exact_mean, *m, "exact mean");
        close(a.checkpoints[k].gap, *g, "gap");
    }
    // Brier by hand: exact (0.05² + 0.15² + 0.25² + 0.65² + … + 0.05²) / 10 = 1.225 / 10;
    // own (7 · 0.05² + 3 · 0.95²) / 10 = 2.725 / 10.
    close(a.brier_exact, 0.1225, "brier exact");
    close(a.brier_predicted, 0.2725, "brier own");
    let w = &cal.cells[1];
    close(w.checkpoints[3].share, 0.0, "w share");
    close(w.checkpoints[3].gap, 0.1, "w gap");
    assert!(w.checkpoints[3].exact_in_ci99);
    close(w.brier_exact, 0.01, "w brier");
    let b = &cal.cells[2];
    close(b.checkpoints[0].share, 1.0, "b share");
    close(b.checkpoints[3].gap, 0.0, "b gap");
    assert_eq!(b.checkpoints[3].ci99.hi, 1.0);
    close(b.brier_exact, 0.0, "b brier");

    // Pooled per strategy: PSBT over A and B, 20 runs, 17 back by 200 s.
    let psbt = &cal.strategies[0];
    assert_eq!((psbt.strategy, psbt.runs), (Strategy::Psbt, 20));
    assert_eq!(psbt.checkpoints[3].realised, 17);
    close(psbt.checkpoints[3].exact_mean, 0.75, "pooled exact mean");
    close(psbt.checkpoints[3].gap, -0.1, "pooled gap");
    close(psbt.brier_exact, 1.225 / 20.0, "pooled brier");
    // Mean |gap| over PSBT's two cells at 200 s: (0.2 + 0) / 2.
    close(psbt.mean_abs_gap[3], 0.1, "pooled mean |gap|");
    let wp = &cal.strategies[1];
    assert_eq!((wp.strategy, wp.runs), (Strategy::W, 10));
    close(wp.mean_abs_gap[3], 0.1, "w mean |gap|");

    // Overall: 30 runs, 3 cells, mean |gap| at t_max (0.2 + 0.1 + 0) / 3.
    assert_eq!((cal.overall.runs, cal.overall.cells), (30, 3));
    close(cal.mean_abs_gap_t_max().unwrap(), 0.1, "overall mean |gap|");
    // At 50 s the predictions are a quarter of those at 200 s: gaps −0.075 (PSBT at A),
    // 0.025 (W), 0.25 − 1 (PSBT at B).
    close(
        cal.overall.mean_abs_gap[0].unwrap(),
        (0.075 + 0.025 + 0.75) / 3.0,
        "overall mean |gap| at 50 s",
    );
    close(
        cal.overall.brier_exact.unwrap(),
        1.325 / 30.0,
        "brier exact",
    );
    close(
        cal.overall.brier_predicted.unwrap(),
        2.825 / 30.0,
        "brier own",
    );

    // Reliability over all 30 runs by exact p_s,T(200): PSBT at A one run per bin, PSBT at B
    // ten runs at 1 (bin 9), W ten at 0.1 (bin 1).
    let r = &cal.reliability;
    assert_eq!(r.len(), RELIABILITY_BINS);
    assert_eq!((r[1].runs, r[1].realised), (11, 0));
    close(r[1].mean_forecast, (0.15 + 1.0) / 11.0, "bin 1 mean");
    assert_eq!((r[2].runs, r[2].realised), (1, 0)); // back only after 250 s
    assert_eq!((r[9].runs, r[9].realised), (11, 11));
    close(r[9].mean_forecast, (0.95 + 10.0) / 11.0, "bin 9 mean");
    close(r[9].share, 1.0, "bin 9 share");
    assert_eq!(r.iter().map(|b| b.runs).sum::<usize>(), 30);
    // Deterministic.
    assert_eq!(cal, calibrate(&trials, &[Strategy::Psbt, Strategy::W]));
}

#[test]
fn calibration_reliability_bins_by_hand() {
    let f = [0.0, 0.05, 0.1, 0.15, 0.95, 0.99, 1.0, 0.42, f64::NAN];
    let o = [false, true, false, false, true, true, true, true, true];
    let bins = reliability_bins(&f, &o, 10);
    let idx: Vec<usize> = bins.iter().map(|b| b.index).collect();
    // Empty bins are left out; 1.0 falls in the last bin; NaN is skipped.
    assert_eq!(idx, [0, 1, 4, 9]);
    assert_eq!((bins[0].runs, bins[0].realised), (2, 1));
    close(bins[0].mean_forecast, 0.025, "bin 0 mean");
    close(bins[0].share, 0.5, "bin 0 share");
    assert_eq!((bins[0].lo, bins[0].hi), (0.0, 0.1));
    assert_eq!((bins[1].runs, bins[1].realised), (2, 0));
    assert_eq!((bins[3].runs, bins[3].realised), (3, 3));
    assert_eq!((bins[3].lo, bins[3].hi), (0.9, 1.0));
    // 3 of 3: the 95 % Wilson interval is [0.4385030, 1] (R: prop.test(3, 3, correct = FALSE)).
    let ci = bins[3].ci95;
    assert!((ci.lo - 0.438_503_0).abs() < 1e-7 && ci.hi == 1.0, "{ci:?}");
    assert!(reliability_bins(&[], &[], 10).is_empty());
}

#[test]
fn calibration_checkpoints_are_validated_and_completed() {
    let p = |v: Vec<f64>| TrialParams {
        checkpoints: v,
        ..TrialParams::default()
    };
    assert_eq!(
        p(vec![]).checkpoint_times(200.0).unwrap(),
        [50.0, 100.0, 150.0, 200.0]
    );
    // Sorted, duplicates dropped, t_max added.
    assert_eq!(
        p(vec![120.0, 30.0, 30.0]).checkpoint_times(200.0).unwrap(),
        [30.0, 120.0, 200.0]
    );
    assert_eq!(p(vec![200.0]).checkpoint_times(200.0).unwrap(), [200.0]);
    for bad in [0.0, -1.0, 200.5, f64::NAN, f64::INFINITY] {
        let e = p(vec![50.0, bad]).checkpoint_times(200.0).unwrap_err();
        assert!(e.to_string().contains("checkpoint"), "{e}");
    }
    // A run back a rounding error after a checkpoint counts as back by it.
    let mut r = hand_made().records[18].clone(); // PSBT at A, back after 200 s
    assert!(r.returned_by(200.0));
    r.outcome.duration = 200.000_000_000_1;
    assert!(r.returned_by(200.0) && !r.returned_by(199.9));
}
