//! `person-search demo`: the whole pipeline on the built-in demo world, in one folder with an
//! `index.html` (docs/design.md §1, §11).
//!
//! 1. `world/`: the demo world (map, truth, two days of patrol logs, named places);
//! 2. `model/`: two models learned from the logs: `model.json` with the default hourly bins
//!    (shown as heat maps), and `model_day.json` with one bin for the whole day, which the plans,
//!    the evaluation and the trials use (two days of patrols observe each cell only minutes per
//!    hour, so hourly rates are dominated by the Gamma(1, 1) prior; the paper's experiments
//!    used one constant model too);
//! 3. `plans/<place>/<strategy>/`: tree.xml, plan.json, plan.svg from `stor` and `cafe`;
//! 4. `evaluation/`: the model-based comparison (Fig. 5 and 6);
//! 5. `trials/`: simulated field trials from `stor` and `cafe` (Table I, Fig. 8 and 9) and the
//!    calibration of the plans' predictions against them;
//! 6. `index.html` and `demo.json` (the numbers shown on the page).

use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use person_search_core::model::{ModelParams, PeopleModel};
use person_search_core::planner::{Plan, PlanRates, Strategy};
use person_search_core::planning::PlanningSpace;
use person_search_io::atomic::{OutputDir, create_dir, write_atomic};
use person_search_io::map::load_map;
use person_search_io::model_file::{ModelMeta, write_model};
use person_search_io::plan_file::InputsJson;
use person_search_report::heatmap::{HeatmapOptions, rate_heatmap};
use person_search_report::html::{Page, figure, para, pre, table};
use person_search_report::plan_svg::strategy_colour;
use person_search_report::plots::{BoxPlotOptions, LineSeries, line_plot};
use person_search_sim::evaluate::{EvalParams, PoseResult, evaluate, summarize};
use person_search_sim::files::config::Config;
use person_search_sim::files::world::write_demo;
use person_search_sim::world::{DemoParams, RateParams, generate_demo};
use serde::Serialize;

use crate::output::json_text;
use crate::shared::config::{ObjectiveArgs, apply_objective_flags, apply_rates_flag};
use crate::shared::evaluation_files::render as render_evaluation;
use crate::shared::plan_files::PlanFiles;
use crate::shared::world::World;

/// `person-search demo`
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Output folder.
    #[arg(long, default_value = "person-search-demo")]
    pub out: PathBuf,
    /// A smaller run (one patrol day, 60 start poses, 20 trial runs per strategy), for a
    /// first look in well under 30 s.
    #[arg(long)]
    pub quick: bool,
    /// Seed of the world, the plans, the evaluation and the trials.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Which layer of the model to plan on: auto (the found-person layer), found, occurrence
    /// (the paper's rates), for the plans, the evaluation and the trials.
    #[arg(long)]
    pub rates: Option<String>,
    /// psbt-opt's objective and deadline.
    #[command(flatten)]
    pub objective: ObjectiveArgs,
}

/// The help locations the demo plans, evaluates and tries from.
const HELP: [&str; 2] = ["stor", "cafe"];

/// The sizes of a run.
#[derive(Debug, Clone, Copy, Serialize)]
struct Sizes {
    days: usize,
    rate_days: usize,
    starts: usize,
    runs: usize,
}

/// One plan as shown on the page.
#[derive(Debug, Clone, Serialize)]
struct PlanRow {
    place: String,
    strategy: String,
    steps: Vec<String>,
    p_success_t_max: f64,
    mean_time_to_success: Option<f64>,
    exact_p_success_t_max: f64,
    candidates: usize,
    plan_ms: f64,
    dir: String,
}

/// `demo.json`: what the page shows, for checks and scripts.
#[derive(Debug, Clone, Serialize)]
struct DemoJson {
    schema: &'static str,
    seed: u64,
    quick: bool,
    sizes: Sizes,
    seconds: Vec<(String, f64)>,
    world: WorldFacts,
    plans: Vec<PlanRow>,
    evaluation_medians_140s: Vec<(String, f64)>,
    trials: Vec<TrialRow>,
    calibration: CalibrationFacts,
}

#[derive(Debug, Clone, Serialize)]
struct WorldFacts {
    poses: usize,
    track_rows: usize,
    track_ids: u64,
    people: usize,
    people_seen: usize,
    observed_cells_day_model: usize,
}

struct Stage {
    bar: ProgressBar,
    t0: Instant,
    times: Vec<(String, f64)>,
    current: Option<(String, Instant)>,
}

impl Stage {
    fn new(total: u64) -> Self {
        let bar = if std::io::stderr().is_terminal() {
            let b = ProgressBar::new(total);
            b.set_style(
                ProgressStyle::with_template("demo {msg:40} [{bar:30}] {pos}/{len} ({elapsed})")
                    .unwrap_or_else(|_| ProgressStyle::default_bar())
                    .progress_chars("=> "),
            );
            b
        } else {
            ProgressBar::hidden()
        };
        Self {
            bar,
            t0: Instant::now(),
            times: Vec::new(),
            current: None,
        }
    }

    fn start(&mut self, what: &str) {
        self.finish_current();
        self.bar.set_message(what.to_string());
        self.current = Some((what.to_string(), Instant::now()));
    }

    fn finish_current(&mut self) {
        if let Some((what, t)) = self.current.take() {
            self.times.push((what, t.elapsed().as_secs_f64()));
            self.bar.inc(1);
        }
    }

    fn done(mut self) -> (Vec<(String, f64)>, f64) {
        self.finish_current();
        self.bar.finish_and_clear();
        (self.times, self.t0.elapsed().as_secs_f64())
    }
}

/// The top-level entries `demo` writes into `--out`.
const NAMES: [&str; 7] = [
    "world",
    "model",
    "plans",
    "evaluation",
    "trials",
    "demo.json",
    "index.html",
];

/// Runs `demo`.
pub fn run(a: &DemoArgs) -> Result<()> {
    // The flags are checked before anything is generated or written.
    let mut config = Config::default();
    apply_rates_flag(&mut config, a.rates.as_deref())?;
    apply_objective_flags(&mut config, &a.objective)?;
    let sizes = if a.quick {
        Sizes {
            days: 1,
            rate_days: 2,
            starts: 60,
            runs: 20,
        }
    } else {
        Sizes {
            days: 2,
            rate_days: 10,
            starts: 500,
            runs: 100,
        }
    };
    let mut stage = Stage::new(6);
    // Everything is written into a staging folder beside --out that replaces it at the end.
    let output = OutputDir::begin(&a.out, &NAMES)?;
    let out = output.path();

    // 1. The world and its logs.
    stage.start("generating the world and patrolling");
    let demo = generate_demo(
        &DemoParams {
            seed: a.seed,
            days: sizes.days,
            rates: Some(RateParams {
                days: sizes.rate_days,
                ..RateParams::default()
            }),
            ..DemoParams::default()
        },
        |_| {},
    )?;
    let world_dir = out.join("world");
    let files = write_demo(&world_dir, &demo)?;

    // 2. Models.
    stage.start("learning the people models");
    let map = load_map(&files.map)?;
    let poses: Vec<_> = demo.poses().copied().collect();
    let tracks: Vec<_> = demo.tracks().copied().collect();
    let model_dir = out.join("model");
    create_dir(&model_dir)?;
    let learn = |params: &ModelParams, file: &Path| -> Result<PeopleModel> {
        let (model, _, _) = demo.learn_model_with_found(params, &config.learn, &config.found)?;
        write_model(
            file,
            &model,
            &ModelMeta {
                source: "demo: the patrol logs of world/".into(),
                learning: Some(config.learn),
            },
        )?;
        Ok(model)
    };
    let hourly = learn(&ModelParams::default(), &model_dir.join("model.json"))?;
    let day_params = ModelParams {
        bin_length: 86_400.0,
        ..ModelParams::default()
    };
    let day = learn(&day_params, &model_dir.join("model_day.json"))?;
    let space = PlanningSpace::new(&map.grid, config.map.robot_radius)?;
    let rates = PlanRates::of(&day, 0, config.planner.rates)?;
    let world = World {
        map,
        space,
        model: day,
        bin: 0,
        rates,
    };
    let heat_day = rate_heatmap(
        Some(&world.map.grid),
        &world.model,
        0,
        &HeatmapOptions {
            title: "learned people rate, whole-day model (model_day.json)".into(),
            ..HeatmapOptions::default()
        },
    );
    write_atomic(&model_dir.join("heat_day.svg"), heat_day.as_bytes())?;
    let mut heat_hours = Vec::new();
    for (hour, label) in [(9usize, "09:00"), (12, "12:00"), (16, "16:00")] {
        let svg = rate_heatmap(
            Some(&world.map.grid),
            &hourly,
            hour,
            &HeatmapOptions {
                title: format!(
                    "learned people rate, {label}–{:02}:00 (model.json)",
                    hour + 1
                ),
                max_px: 560.0,
                ..HeatmapOptions::default()
            },
        );
        write_atomic(
            &model_dir.join(format!("heat_{hour:02}.svg")),
            svg.as_bytes(),
        )?;
        heat_hours.push((label, svg));
    }

    // 3. Plans from the two help locations.
    stage.start("planning from stor and cafe");
    let mut plan_rows = Vec::new();
    let mut plan_sections = Vec::new();
    for name in HELP {
        let place = demo
            .world
            .place(name)
            .with_context(|| format!("the demo world has no place {name:?}"))?;
        let help = person_search_core::grid::Point::new(place.x, place.y);
        let ctx = world.rates.context(&world.space, help, &config.planner)?;
        let plans = ctx.plan_all(&Strategy::ALL, a.seed)?;
        let mut curves = Vec::new();
        for plan in &plans {
            let dir = out.join("plans").join(name).join(plan.strategy.id());
            let inputs = InputsJson {
                map: "world/map.yaml".into(),
                model: "model/model_day.json".into(),
                config: None,
                seed: a.seed,
                robot_radius: config.map.robot_radius,
            };
            let files = PlanFiles::render(plan, &world, &config, inputs)?;
            create_dir(&dir)?;
            files.write(&dir)?;
            plan_rows.push(plan_row(name, plan, &files, &dir, out));
            if matches!(plan.strategy, Strategy::Psbt) {
                let pred = plan.analyse(person_search_sbt::Engine::Dtmc)?;
                let exact = plan.analyse(person_search_sbt::Engine::Schedule)?;
                curves.push((pred, exact));
                plan_sections.push((name, files.svg.clone(), tree_text(plan), files.xml.clone()));
            }
        }
        if let Some((pred, exact)) = curves.pop() {
            let last = plan_sections.last_mut().expect("pushed with the curve");
            last.1 = format!(
                "{}{}",
                figure(&last.1, ""),
                figure(
                    &line_plot(
                        &[
                            LineSeries {
                                label: "psbt, dtmc prediction".into(),
                                colour: strategy_colour("psbt").into(),
                                dashed: false,
                                x: pred.curves.times(),
                                y: pred.curves.p_success().to_vec(),
                            },
                            LineSeries {
                                label: "same tree, exact (schedule)".into(),
                                colour: strategy_colour("psbt").into(),
                                dashed: true,
                                x: exact.curves.times(),
                                y: exact.curves.p_success().to_vec(),
                            },
                        ],
                        &BoxPlotOptions {
                            title: format!("p_s,T(t) of the PSBT from {name}"),
                            x_label: "t (s)".into(),
                            y_label: "p_s,T(t)".into(),
                            y_range: Some((0.0, 1.0)),
                            width: 640.0,
                            height: 320.0,
                            ..BoxPlotOptions::default()
                        },
                    ),
                    "",
                )
            );
        }
    }

    // 4. Evaluation.
    stage.start("evaluating the strategies");
    let eval = EvalParams {
        starts: sizes.starts,
        seed: a.seed,
        ..EvalParams::default()
    };
    let results: Vec<PoseResult> =
        evaluate(&world.space, &world.rates, &config.planner, &eval, &|_| {})?;
    let summary = summarize(&results, &eval);
    let eval_dir = out.join("evaluation");
    create_dir(&eval_dir)?;
    let eval_files = render_evaluation(&results, &summary, &eval, &config, 0)?;
    for (n, text) in &eval_files {
        write_atomic(&eval_dir.join(n), text.as_bytes())?;
    }

    // 5. Trials.
    stage.start("running the simulated field trials");
    let (trials_html, trial_rows, (calibration_html, calibration)) = trials_section(out, sizes, a)?;

    // 6. The page.
    stage.start("writing the report");
    let (times, total) = stage.done();
    let k140 = summary.times.iter().position(|&t| t == 140.0).unwrap_or(0);
    let medians: Vec<(String, f64)> = summary
        .strategies
        .iter()
        .map(|s| {
            (
                s.strategy.id().to_string(),
                s.p_success.get(k140).map_or(f64::NAN, |b| b.median),
            )
        })
        .collect();
    let facts = WorldFacts {
        poses: poses.len(),
        track_rows: tracks.len(),
        track_ids: demo.days.iter().map(|d| d.tracks_started).sum(),
        people: demo.days.iter().map(|d| d.people).sum(),
        people_seen: demo.days.iter().map(|d| d.people_seen).sum(),
        observed_cells_day_model: world.model.observed_count(0),
    };
    let report = DemoJson {
        schema: "person-search/demo/1",
        seed: a.seed,
        quick: a.quick,
        sizes,
        seconds: times.clone(),
        world: facts.clone(),
        plans: plan_rows.clone(),
        evaluation_medians_140s: medians,
        trials: trial_rows,
        calibration,
    };
    write_atomic(&out.join("demo.json"), json_text(&report)?.as_bytes())?;
    let eval_tables = evaluation_tables(&summary);
    let page = page(
        &report,
        &eval_tables,
        &heat_day,
        &heat_hours,
        &plan_sections,
        &eval_files,
        &trials_html,
        &calibration_html,
        total,
    );
    write_atomic(&out.join("index.html"), page.as_bytes())?;
    output.commit()?;
    let index = a.out.join("index.html");
    crate::outln!(
        "person-search demo{}: {} patrol day(s), {} start poses, {} trial runs per strategy and place, {total:.1} s",
        if a.quick { " --quick" } else { "" },
        sizes.days,
        sizes.starts,
        sizes.runs
    );
    for r in plan_rows.iter().filter(|r| r.strategy == "psbt") {
        crate::outln!(
            "  plan from {:<5} p_s,T(200 s) = {:.3} (dtmc), exact {:.3}: {}",
            r.place,
            r.p_success_t_max,
            r.exact_p_success_t_max,
            r.steps.join(", ")
        );
    }
    if let Some(c) = summary.psbt_vs_best_other.last() {
        crate::outln!(
            "  evaluation: PSBT − {} at 140 s = {:+.3} on average over {} poses",
            c.best_other.id(),
            c.mean_difference,
            summary.poses
        );
    }
    crate::outln!("open {}", index.display());
    Ok(())
}

fn plan_row(name: &str, plan: &Plan, files: &PlanFiles, dir: &Path, out: &Path) -> PlanRow {
    PlanRow {
        place: name.to_string(),
        strategy: plan.strategy.id().to_string(),
        steps: plan
            .tree
            .steps
            .iter()
            .map(|&s| person_search_io::bt_xml::step_name(plan, s))
            .collect(),
        p_success_t_max: files.headline.0,
        mean_time_to_success: files.headline.1,
        exact_p_success_t_max: files.headline.2,
        candidates: plan.candidates,
        plan_ms: plan.timings.total,
        dir: dir.strip_prefix(out).unwrap_or(dir).display().to_string(),
    }
}

/// The tree as indented text with each leaf's parameters.
fn tree_text(plan: &Plan) -> String {
    use person_search_core::planner::Step;
    let p = plan.actions.params();
    let mut s = String::from("Sequence\n  Fallback\n");
    for &step in &plan.tree.steps {
        let name = person_search_io::bt_xml::step_name(plan, step);
        let spec = plan.actions.child_spec(step);
        let line = match step {
            Step::Wait { place } => {
                let w = &plan.actions.waits[place];
                format!(
                    "    {name}: wait at {} for up to {:.1} s (μ_w = {:.4}/s, p_s = {:.3})",
                    plan.actions.places[place].id, w.timeout, w.mu_w, spec.tuple.p_success
                )
            }
            Step::Search { from, to } => {
                let a = plan.actions.search(from, to);
                format!(
                    "    {name}: search {} → {} along {:.1} m (p_s = {:.3}, return {:.1} m)",
                    plan.actions.places[from].id,
                    plan.actions.places[to].id,
                    a.length,
                    spec.tuple.p_success,
                    a.return_distance
                )
            }
        };
        s.push_str(&line);
        s.push('\n');
    }
    let _ = writeln!(
        s,
        "  ReturnTo P0 (each child's own return distance, l_fail = {} m)",
        p.l_fail
    );
    s
}

/// Runs the trials from `stor` and `cafe` (people from the world's truth, plans from the
/// whole-day model) exactly as `person-search trials` would, writes `trials/`, and returns the
/// page section's HTML and rows, and the calibration section's HTML and headline numbers.
fn trials_section(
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
                r.strategy.clone(),
                r.trials.to_string(),
                format!("{:.1} %", 100.0 * r.p_success),
                match (r.t_r_mean, r.t_r_std) {
                    (Some(m), Some(s)) => format!("{m:.1} ± {s:.1}"),
                    _ => "–".into(),
                },
                fmt(r.predicted_mtts, 1),
                fmt(r.predicted_p_success, 2),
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
                    r.strategy.id().to_string(),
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
             people for every strategy (trials/).",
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

/// The headline numbers of `trials/calibration.json` for `demo.json`.
#[derive(Debug, Clone, Serialize)]
struct CalibrationFacts {
    t_max: f64,
    checkpoints: Vec<f64>,
    mean_abs_gap_t_max: Option<f64>,
    brier_exact: Option<f64>,
    brier_predicted: Option<f64>,
    rows: Vec<CalibrationRow>,
}

/// Predicted against realised at t_max for one place and strategy.
#[derive(Debug, Clone, Serialize)]
struct CalibrationRow {
    place: String,
    strategy: String,
    runs: usize,
    predicted_p_success: f64,
    exact_p_success: f64,
    realised: f64,
    ci99: (f64, f64),
    gap: f64,
    brier_exact: f64,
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
                r.strategy.clone(),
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

/// One row of the trials table as shown on the page.
#[derive(Debug, Clone, Serialize)]
struct TrialRow {
    place: String,
    strategy: String,
    trials: usize,
    p_success: f64,
    t_r_mean: Option<f64>,
    t_r_std: Option<f64>,
    predicted_mtts: Option<f64>,
    predicted_p_success: Option<f64>,
    exact_p_success: Option<f64>,
}

/// The evaluation summary as HTML tables.
fn evaluation_tables(summary: &person_search_sim::evaluate::EvalSummary) -> String {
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
                std::iter::once(st.strategy.id().to_string())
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
                c.best_other.id().to_string(),
                format!("{:+.4}", c.mean_difference),
                format!("{:+.1} %", c.relative_percent),
                c.exact_best_other.id().to_string(),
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

fn page(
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
                    r.strategy.clone(),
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
