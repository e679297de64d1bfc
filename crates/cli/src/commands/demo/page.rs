//! The demo's page: `index.html` from the numbers of `demo.json` and the sections' HTML.

#[allow(clippy::wildcard_imports)]
use super::*;

/// The evaluation summary as HTML tables.
pub(super) fn evaluation_tables(summary: &person_search_sim::evaluate::EvalSummary) -> String {
    let header: Vec<String> = std::iter::once("strategy".to_string())
        .chain(summary.times.iter().map(|t| format!("{t:.0} s")))
        .chain(std::iter::once("μ_T⁻¹ (s)".to_string()))
        .collect();
    let header: Vec<&str> = header.iter().map(String::as_str).collect();
    let cell = |b: &person_search_core::stats::Summary, d: usize| {
        format!("{:.d$} [{:.d$}, {:.d$}]", b.median, b.q1, b.q3)
    };
    let rows = |exact: bool| -> Vec<Vec<String>> {
        summary
            .strategies
            .iter()
            .map(|st| {
                let (ps, mt) = if exact {
                    (&st.exact_p_success, &st.exact_mtts)
                } else {
                    (&st.p_success, &st.mtts)
                };
                std::iter::once(method_name(st.strategy).to_string())
                    .chain(ps.iter().map(|b| cell(b, 3)))
                    .chain(std::iter::once(
                        mt.as_ref().map_or_else(|| "–".into(), |m| cell(m, 1)),
                    ))
                    .collect()
            })
            .collect()
    };
    let cmp: Vec<Vec<String>> = summary
        .psbt_vs_best_other
        .iter()
        .map(|c| {
            vec![
                format!("{:.0} s", c.t),
                method_name(c.best_other).to_string(),
                format!("{:+.4}", c.mean_difference),
                format!("{:+.1} %", c.relative_percent),
                method_name(c.exact_best_other).to_string(),
                format!("{:+.4}", c.exact_mean_difference),
                c.psbt_at_least_w
                    .map_or_else(|| "–".into(), |f| format!("{:.1} %", 100.0 * f)),
            ]
        })
        .collect();
    format!(
        "<h3>p_s,T(t) by each strategy's engine: median [quartiles]</h3>{}\
         <h3>The same trees, exact (schedule engine)</h3>{}\
         <h3>PSBT minus the best other strategy (mean over poses)</h3>{}\
         <p class=\"note\">The paper's Fig. 5 medians at 140 s: PSBT 0.655, GM 0.622, NW 0.582, \
         GC 0.538, W 0.321, RND 0.193 (its building and model).</p>",
        table(&header, &rows(false)),
        table(&header, &rows(true)),
        table(
            &[
                "t",
                "best other",
                "PSBT − other",
                "relative",
                "exact: best other",
                "exact: PSBT − other",
                "PSBT ≥ W (share of poses)",
            ],
            &cmp
        )
    )
}

pub(super) fn page(
    report: &DemoJson,
    eval_tables: &str,
    heat_day: &str,
    heat_hours: &[(&str, String)],
    plans: &[(&str, String, String, Vec<u8>)],
    eval_files: &[(&'static str, String)],
    trials_html: &str,
    calibration_html: &str,
    total: f64,
) -> String {
    let w = &report.world;
    let mut page = Page::new(
        "person-search demo: finding a helper on a university ground floor",
        &format!(
            "The whole pipeline of Stuede et al. (ICRA 2021) on the built-in demo world, seed {}, \
             made in {total:.1} s{}.",
            report.seed,
            if report.quick { " (--quick)" } else { "" }
        ),
    );
    let file = |f: &str| -> &str {
        eval_files
            .iter()
            .find(|(n, _)| *n == f)
            .map_or("", |(_, t)| t.as_str())
    };
    page.section(
        "world",
        "The world and the learned model",
        format!(
            "{}{}<div class=\"grid\">{}</div>{}",
            para(&format!(
                "A 50 m × 25 m ground floor (two lecture halls, a cafeteria, a sitting area, lifts, \
                 offices, a storage room; world/map.yaml). A robot patrolled it for {} working \
                 day(s) and logged {} poses and {} track rows ({} track ids for {} of the {} \
                 people present). The whole-day model observes {} cells of 1 m.",
                report.sizes.days,
                w.poses,
                w.track_rows,
                w.track_ids,
                w.people_seen,
                w.people,
                w.observed_cells_day_model
            )),
            figure(
                heat_day,
                "Occurrence rates (the paper's layer: track pieces per second) of the whole-day \
                 model. The plans below use its found-person layer: how often a robot waiting at \
                 a cell, or driving through it, finds someone within 2 m for 3 s \
                 (docs/found-model.md)."
            ),
            heat_hours
                .iter()
                .map(|(_, svg)| figure(svg, ""))
                .collect::<String>(),
            para(
                "The hourly model (model/model.json, the default 1 h bins, occurrence layer only) \
                 shows the time of day: lectures, lunch. With two days of patrols each cell is \
                 observed only minutes per hour, too little for hourly found rates, and the \
                 hourly occurrence rates are dominated by the Gamma(1, 1) prior (a cell observed \
                 for a minute without anyone has posterior mean 1/61 per second); the plans, the \
                 evaluation and the trials therefore use the whole-day model, as the paper's \
                 experiments used one constant model. Its found layer carries the day's variation \
                 as a learned time factor."
            )
        ),
    );
    let mut plans_html = String::new();
    for (name, svg_and_curve, text, xml) in plans {
        let _ = write!(plans_html, "<h3>From {name}</h3>");
        plans_html.push_str(svg_and_curve);
        plans_html.push_str(&pre(text));
        let _ = write!(
            plans_html,
            "<details><summary>tree.xml (BehaviorTree.CPP v4)</summary>{}</details>",
            pre(&String::from_utf8_lossy(xml))
        );
        let rows: Vec<Vec<String>> = report
            .plans
            .iter()
            .filter(|r| r.place == *name)
            .map(|r| {
                vec![
                    display_name(&r.strategy),
                    format!("{:.3}", r.p_success_t_max),
                    r.mean_time_to_success
                        .map_or_else(|| "–".into(), |t| format!("{t:.1}")),
                    format!("{:.3}", r.exact_p_success_t_max),
                    r.steps.len().to_string(),
                    r.candidates.to_string(),
                    format!("{:.1}", r.plan_ms),
                    r.dir.clone(),
                ]
            })
            .collect();
        plans_html.push_str(&table(
            &[
                "strategy",
                "p_s,T(200 s)",
                "μ_T⁻¹ (s)",
                "exact p_s,T(200 s)",
                "steps",
                "candidates",
                "plan ms",
                "files",
            ],
            &rows,
        ));
    }
    page.section(
        "plans",
        "Plans from the storage room and the cafeteria",
        plans_html,
    );
    page.section(
        "evaluation",
        "Model-based evaluation (paper Fig. 5 and 6)",
        format!(
            "{}{}{}{}",
            figure(file("success.svg"), ""),
            figure(file("success_exact.svg"), ""),
            figure(file("mtts.svg"), ""),
            eval_tables
        ),
    );
    page.section(
        "trials",
        "Simulated field trials (paper Table I, Fig. 8 and 9)",
        trials_html.to_string(),
    );
    page.section(
        "calibration",
        "Calibration: predicted against realised",
        calibration_html.to_string(),
    );
    let rows: Vec<Vec<String>> = report
        .seconds
        .iter()
        .map(|(s, t)| vec![s.clone(), format!("{t:.2}")])
        .collect();
    page.section(
        "files",
        "Files and timings",
        format!(
            "{}{}",
            para(
                "Everything shown here is in this folder: world/ (the inputs a user would bring: \
                 map, logs), model/, plans/<place>/<strategy>/ (tree.xml, plan.json, plan.svg), \
                 evaluation/, trials/, and demo.json with the numbers of this page."
            ),
            table(&["stage", "seconds"], &rows)
        ),
    );
    page.finish()
}
