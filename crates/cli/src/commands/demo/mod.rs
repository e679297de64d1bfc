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
use person_search_report::heatmap::{HeatmapOptions, Mark, largest_rate, rate_heatmap};
use person_search_report::html::{Page, figure, para, pre, table};
use person_search_report::plan_svg::strategy_colour;
use person_search_report::plots::{BoxPlotOptions, LineSeries, line_plot};
use person_search_sim::evaluate::{EvalParams, PoseResult, evaluate, summarize};
use person_search_sim::files::config::Config;
use person_search_sim::files::trials_file::method_name;
use person_search_sim::files::world::write_demo;
use person_search_sim::world::{DemoParams, RateParams, generate_demo};
use serde::Serialize;

use crate::output::json_text;
use crate::shared::config::{ObjectiveArgs, apply_objective_flags, apply_rates_flag};
use crate::shared::evaluation_files::render as render_evaluation;
use crate::shared::plan_files::PlanFiles;
use crate::shared::world::World;

mod page;
mod trials;

use page::{evaluation_tables, page};
use trials::trials_section;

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
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
    pub seed: u64,
    /// Which layer of the model to plan on: auto (the found-person layer), found, occurrence
    /// (the paper's rates), for the plans, the evaluation and the trials.
    #[arg(long, value_parser = ["auto", "found", "occurrence"])]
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
        let bar = if crate::output::show_progress() {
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
    "world/",
    "model/",
    "plans/",
    "evaluation/",
    "trials/",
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
    // The world's named places on every map; the two help locations are among them.
    let marks: Vec<Mark> = demo
        .world
        .places()
        .iter()
        .map(|p| Mark {
            name: p.name.clone(),
            at: person_search_core::grid::Point::new(p.x, p.y),
        })
        .collect();
    let rooms: Vec<Mark> = demo
        .world
        .building()
        .rooms
        .iter()
        .filter(|r| !r.name.starts_with("office_"))
        .map(|r| Mark {
            name: r.name.clone(),
            at: r.rect.centre(),
        })
        .collect();
    let heat_day = rate_heatmap(
        Some(&world.map.grid),
        &world.model,
        0,
        &HeatmapOptions {
            title: "learned people rate, whole-day model (model_day.json)".into(),
            marks: marks.clone(),
            rooms: rooms.clone(),
            ..HeatmapOptions::default()
        },
    );
    write_atomic(&model_dir.join("heat_day.svg"), heat_day.as_bytes())?;
    let mut heat_hours = Vec::new();
    let hours = [(9usize, "09:00"), (12, "12:00"), (16, "16:00")];
    // One colour scale for the hourly maps, so that they can be compared.
    let shared_max = hours
        .iter()
        .map(|&(hour, _)| largest_rate(&hourly, hour))
        .fold(0.0, f64::max);
    for (hour, label) in hours {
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
                scale_max: Some(shared_max),
                scale_note: "one colour scale for the three hours".into(),
                marks: marks.clone(),
                rooms: rooms.clone(),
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
                                label: "PSBT, dtmc prediction".into(),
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
                            x_label: "time t (s)".into(),
                            y_label: "p_s,T(t)".into(),
                            y_range: Some((-0.02, 1.04)),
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
    for (&step, spec) in plan.tree.steps.iter().zip(plan.child_specs()) {
        let name = person_search_io::bt_xml::step_name(plan, step);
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

/// One row of the trials table as shown on the page.
#[derive(Debug, Clone, Serialize)]
struct TrialRow {
    place: String,
    strategy: String,
    trials: usize,
    p_success: f64,
    /// The share back by t_max, which `exact_p_success` predicts (P also counts later runs).
    p_success_by_t_max: f64,
    t_r_mean: Option<f64>,
    t_r_std: Option<f64>,
    predicted_mtts: Option<f64>,
    predicted_p_success: Option<f64>,
    exact_p_success: Option<f64>,
}

/// The name the figures and tables use for a strategy id (`psbt` → `PSBT`).
fn display_name(id: &str) -> String {
    Strategy::from_id(id).map_or_else(|| id.to_string(), |s| method_name(s).to_string())
}
