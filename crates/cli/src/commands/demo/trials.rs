//! The demo's field trials: `trials/` written by the trials command's own entry point, and the
//! page's trials and calibration sections.

#[allow(clippy::wildcard_imports)]
use super::*;

/// Runs the trials from `stor` and `cafe` (people from the world's truth, plans from the
/// whole-day model) exactly as `person-search trials` would, writes `trials/`, and returns the
/// page section's HTML and rows, and the calibration section's HTML and headline numbers.
pub(super) fn trials_section(
    out: &Path,
    sizes: Sizes,
    demo: &DemoArgs,
) -> Result<(String, Vec<TrialRow>, (String, CalibrationFacts))> {
    #[derive(clap::Parser)]
    struct Cli {
        #[command(flatten)]
        a: crate::commands::trials::TrialsArgs,
    }
    let path = |p: &str| out.join(p).display().to_string();
    let runs = sizes.runs.to_string();
    let seed = demo.seed.to_string();
    let mut argv = vec![
        "trials".to_string(),
        "--map".into(),
        path("world/map.yaml"),
        "--model".into(),
        path("model/model_day.json"),
        "--truth".into(),
        path("world/truth.json"),
        "--places".into(),
        path("world/places.json"),
        "--at".into(),
        HELP[0].into(),
        "--at".into(),
        HELP[1].into(),
        "--hours".into(),
        "08:00-18:00".into(),
        "--runs".into(),
        runs,
        "--seed".into(),
        seed,
        "--out".into(),
        path("trials"),
    ];
    // The demo's own flags, passed on as they were given.
    let passed = [
        ("--rates", demo.rates.clone()),
        ("--objective", demo.objective.objective.clone()),
        ("--deadline", demo.objective.deadline.map(|d| d.to_string())),
    ];
    for (flag, value) in passed {
        if let Some(v) = value {
            argv.push(flag.into());
            argv.push(v);
        }
    }
    let args = <Cli as clap::Parser>::try_parse_from(argv)
        .context("the demo's trials arguments")?
        .a;
    let mut done = crate::commands::trials::execute(&args)?;
    // The trials read the staging folder; their files name the final one.
    for (_, text) in &mut done.files {
        for p in [
            "world/map.yaml",
            "model/model_day.json",
            "world/truth.json",
            "world/places.json",
        ] {
            let staged = out.join(p).display().to_string();
            *text = text.replace(&staged, &demo.out.join(p).display().to_string());
        }
    }
    let dir = out.join("trials");
    create_dir(&dir)?;
    for (name, text) in &done.files {
        write_atomic(&dir.join(name), text.as_bytes())?;
    }
    let file = |f: &str| {
        done.files
            .iter()
            .find(|(n, _)| *n == f)
            .map_or("", |(_, t)| t.as_str())
    };
    let rows: Vec<TrialRow> = done
        .rows
        .iter()
        .map(|r| TrialRow {
            place: HELP.get(r.place).copied().unwrap_or("?").to_string(),
            strategy: r.strategy.id().to_string(),
            trials: r.trials,
            p_success: r.p_success,
            p_success_by_t_max: r.p_by_t_max,
            t_r_mean: r.t_r.map(|t| t.mean),
            t_r_std: r.t_r.map(|t| t.std),
            predicted_mtts: r.mu_r_inv.map(|t| t.mean),
            predicted_p_success: r.p_s_tmax.map(|t| t.mean),
            exact_p_success: r.exact_p_s_tmax.map(|t| t.mean),
        })
        .collect();
    let fmt = |v: Option<f64>, d: usize| v.map_or_else(|| "–".to_string(), |x| format!("{x:.d$}"));
    let table_rows: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            vec![
                r.place.clone(),
                display_name(&r.strategy),
                r.trials.to_string(),
                format!("{:.1} %", 100.0 * r.p_success),
                match (r.t_r_mean, r.t_r_std) {
                    (Some(m), Some(s)) => format!("{m:.1} ± {s:.1}"),
                    _ => "–".into(),
                },
                fmt(r.predicted_mtts, 1),
                fmt(r.predicted_p_success, 2),
                format!("{:.1} %", 100.0 * r.p_success_by_t_max),
                fmt(r.exact_p_success, 2),
            ]
        })
        .collect();
    let ends_table = {
        let ends: Vec<Vec<String>> = done
            .rows
            .iter()
            .map(|r| {
                vec![
                    HELP.get(r.place).copied().unwrap_or("?").to_string(),
                    method_name(r.strategy).to_string(),
                    r.ends[0].to_string(),
                    r.ends[1].to_string(),
                    r.ends[2].to_string(),
                    r.ends[3].to_string(),
                    r.found_waiting.to_string(),
                    r.found_searching.to_string(),
                    r.distance
                        .map_or_else(|| "–".into(), |d| format!("{:.1} ± {:.1}", d.mean, d.std)),
                ]
            })
            .collect();
        format!(
            "<h3>How the runs ended</h3>{}",
            table(
                &[
                    "place",
                    "method",
                    "returned",
                    "search failed",
                    "return failed",
                    "time limit",
                    "found waiting",
                    "found searching",
                    "metres driven",
                ],
                &ends
            )
        )
    };
    let html = format!(
        "{}{}{}{}",
        para(&format!(
            "People move through the building as the world's truth process says (sitters, \
             walkers between entrances, lifts and rooms); a person is found when seen within 2 m \
             for 3 s; after finding, the robot returns to the help location. Every strategy \
             plans online at the run's start, {} runs each from stor and cafe, started at random \
             times between 08:00 and 18:00 on five working days, with the same start times and \
             people for every strategy (trials/). P counts every run back with a person \
             before the run limit; \"back by t_max\" only those back by t_max, which is what \
             p̄_s,T(t_max) predicts.",
            sizes.runs
        )),
        table(
            &[
                "place",
                "method",
                "trials",
                "P",
                "t̄_r ± std (s)",
                "model μ̄_r⁻¹ (s)",
                "model p̄_s,T(t_max)",
                "back by t_max",
                "exact p̄_s,T(t_max)",
            ],
            &table_rows
        ),
        figure(
            file("time.svg"),
            "t_r of the successful runs per method (paper Fig. 8 and 9)."
        ),
        ends_table
    );
    let calibration = calibration_section(&done, file("calibration.svg"));
    Ok((html, rows, calibration))
}

/// The page's calibration section (predicted against realised at t_max, the reliability
/// diagram) and its numbers.
fn calibration_section(
    done: &crate::commands::trials::TrialsDone,
    svg: &str,
) -> (String, CalibrationFacts) {
    let cal = &done.calibration;
    let t_max = cal.checkpoints.last().copied().unwrap_or(0.0);
    let rows: Vec<CalibrationRow> = cal
        .cells
        .iter()
        .filter_map(|c| {
            let r = c.checkpoints.last()?;
            Some(CalibrationRow {
                place: done.trials.places[c.place].name.clone(),
                strategy: c.strategy.id().to_string(),
                runs: c.runs,
                predicted_p_success: r.predicted_mean,
                exact_p_success: r.exact_mean,
                realised: r.share,
                ci99: (r.ci99.lo, r.ci99.hi),
                gap: r.gap,
                brier_exact: c.brier_exact,
            })
        })
        .collect();
    let cells: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            vec![
                r.place.clone(),
                display_name(&r.strategy),
                r.runs.to_string(),
                format!("{:.2}", r.predicted_p_success),
                format!("{:.2}", r.exact_p_success),
                format!("{:.2} [{:.2}, {:.2}]", r.realised, r.ci99.0, r.ci99.1),
                format!("{:+.2}", r.gap),
                format!("{:.3}", r.brier_exact),
            ]
        })
        .collect();
    let fmt = |v: Option<f64>| v.map_or_else(|| "–".to_string(), |x| format!("{x:.3}"));
    let facts = CalibrationFacts {
        t_max,
        checkpoints: cal.checkpoints.clone(),
        mean_abs_gap_t_max: cal.mean_abs_gap_t_max(),
        brier_exact: cal.overall.brier_exact,
        brier_predicted: cal.overall.brier_predicted,
        rows,
    };
    let html = format!(
        "{}{}{}",
        para(&format!(
            "Each plan predicts the probability p_s,T(t) that it has found a person and is back \
             at the help location by t. Here the mean prediction at t_max = {t_max} s over each \
             method's trial runs (its own engine, and the exact schedule engine) stands next to \
             the share of those runs that really were back by {t_max} s, with a 99 % Wilson \
             interval; the gap is exact − realised, so a positive gap means the model promised \
             more than the simulated people gave (for instance walkers that pass the help \
             location too fast to be found). The diagram bins all runs by their exact \
             prediction: a calibrated model keeps its points on the diagonal. Mean |gap| over \
             the place × method cells: {}; Brier score at t_max: {} (exact), {} (own engine); \
             checkpoints at other times are in trials/calibration.md and calibration.json.",
            fmt(facts.mean_abs_gap_t_max),
            fmt(facts.brier_exact),
            fmt(facts.brier_predicted),
        )),
        table(
            &[
                "place",
                "method",
                "runs",
                "predicted p̄_s,T(t_max)",
                "exact p̄_s,T(t_max)",
                "realised [99 % CI]",
                "gap",
                "Brier (exact)",
            ],
            &cells
        ),
        figure(
            svg,
            "Reliability of the exact predictions over all trial runs (whiskers: 95 % intervals; \
             n: runs per bin)."
        )
    );
    (html, facts)
}
