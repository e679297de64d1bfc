//! `person-search trials`: simulated field trials (paper §V-B, Table I, Fig. 8 and 9): from each
//! help location every strategy plans online and runs K times in a simulated world whose people
//! come from the demo truth, a model's rates, a replayed track log, or the model's own
//! assumptions (calibration). Besides the runs and the paper's table it writes how well the
//! plans' predictions match what happened (calibration.json, calibration.md, calibration.svg).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{ArgGroup, Args};
use indicatif::{ProgressBar, ProgressStyle};
use person_search_core::planner::Strategy;
use person_search_io::atomic::{OutputDir, write_atomic};
use person_search_io::input::{InputKind, read_text_limited};
use person_search_io::model_file::{MODEL_SCHEMA, is_model_schema, parse_model};
use person_search_report::plan_svg::strategy_colour;
use person_search_report::plots::{BoxPlotOptions, BoxSeries, box_plot, reliability_plot};
use person_search_sim::execution::calibration::{Calibration, RELIABILITY_BINS, calibrate};
use person_search_sim::execution::people::{DEFAULT_DWELL, ModelPeople, People, Replay};
use person_search_sim::execution::sim::{SimParams, SimWorld};
use person_search_sim::execution::trials::{
    HelpPlace, StartTimes, TableRow, TrialInputs, TrialParams, Trials, run_trials, summarize,
};
use person_search_sim::files::trials_file::{
    TrialsMeta, calibration_json, calibration_md, method_name, runs_csv, start_times_text,
    table_json, table_md,
};

/// Most people per second a model given as `--truth` may bring in its busiest time bin.
const MAX_MODEL_PEOPLE_RATE: f64 = 1000.0;
/// Most people a model given as `--truth` may have in the world at once (rate × dwell).
const MAX_MODEL_PEOPLE_PRESENT: f64 = 100_000.0;
use person_search_sim::files::world::{parse_truth, read_places};
use person_search_sim::world::{TRUTH_SCHEMA, TruthSampler};

use crate::shared::config::load_config;
use crate::shared::config_flags::{ConfigFlags, TrialsSections};
use crate::shared::parse::{StrategyArg, parse_point, parse_strategies, parse_time_of_day};
use crate::shared::threads::check_threads;
use crate::shared::world::{BinChoice, World};

/// `person-search trials`
#[derive(Debug, Args)]
#[command(group(
    ArgGroup::new("people").required(true).args(["truth", "replay", "calibration"])
))]
pub struct TrialsArgs {
    /// The map_server YAML file.
    #[arg(long)]
    pub map: PathBuf,
    /// The people model the robot plans with (JSON from `learn` or `import`).
    #[arg(long)]
    pub model: PathBuf,
    /// The simulated people: the `truth.json` of `world demo`, or a model JSON (people then
    /// appear at that model's rates and stay for --dwell seconds).
    #[arg(long)]
    pub truth: Option<PathBuf>,
    /// The simulated people: a tracks CSV `t,track_id,x,y` in the map frame (e.g. from
    /// `import eth-ucy|edinburgh`), replayed from a random (or --replay-offset) time and looped.
    #[arg(long)]
    pub replay: Option<PathBuf>,
    /// Where --replay's fields are, when its columns are named differently:
    /// `FIELD=COLUMN,…` for the fields t, track_id, x, y (e.g. `t=stamp,track_id=person`).
    /// Columns that hold no field are skipped, with a warning.
    #[arg(long, value_name = "FIELD=COLUMN,…")]
    pub track_columns: Option<String>,
    /// The simulated people follow the planning model's own assumptions: Poisson appearances at
    /// its rates, found on appearance within r (for checking the simulator and the analysis).
    #[arg(long)]
    pub calibration: bool,
    /// A help location `X,Y` (metres, map frame), `NAME=X,Y`, or a name from --places; repeat
    /// for several.
    #[arg(long, required = true, allow_hyphen_values = true)]
    pub at: Vec<String>,
    /// The `places.json` of `world demo`, for --at NAME.
    #[arg(long)]
    pub places: Option<PathBuf>,
    /// Runs per strategy and help location.
    #[arg(long, default_value_t = 100, allow_negative_numbers = true)]
    pub runs: usize,
    /// Seed of the start times, plans, people and navigation failures.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
    pub seed: u64,
    /// Strategies, comma-separated (default: all eight).
    #[arg(long, value_enum, value_delimiter = ',')]
    pub strategies: Option<Vec<StrategyArg>>,
    /// Start the runs within this time bin (and plan for it); default: start times spread over
    /// every bin in which the model observed anything, each run planned for its own bin.
    #[command(flatten)]
    pub when: BinChoice,
    /// Days the start times are spread over (the paper ran trials on five working days).
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=366), allow_negative_numbers = true)]
    pub days: u32,
    /// Only start runs within these hours of the day, `HH:MM-HH:MM` (e.g. `08:00-18:00`);
    /// default: the whole start bin(s).
    #[arg(long)]
    pub hours: Option<String>,
    /// Replay: start every run this many seconds into the log (default: a random time).
    #[arg(long, allow_negative_numbers = true)]
    pub replay_offset: Option<f64>,
    /// Dwell time of the people of a model given to --truth, seconds (default: 20; only with
    /// a model as --truth).
    #[arg(long, allow_negative_numbers = true)]
    pub dwell: Option<f64>,
    /// Configuration file (TOML): map, planner and simulation parameters.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Every configuration key of `[map]`, `[planner]` and `[simulation]` as a flag.
    #[command(flatten)]
    pub settings: ConfigFlags<TrialsSections>,
    /// Times t in seconds, comma-separated, at which the predicted p_s,T(t) is compared with
    /// the share of runs found and back by t (calibration files); each in (0, t_max], t_max is
    /// always added (default: the quarters of t_max, 50,100,150,200).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub checkpoints: Option<Vec<String>>,
    /// Worker threads, 1 to 256 (default: all cores); results do not depend on it.
    #[arg(long, allow_negative_numbers = true)]
    pub threads: Option<usize>,
    /// Print the summary as JSON (schema `person-search/trials-summary/1`: the contents of
    /// table.json and calibration.json, the warnings and the run time) instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Output folder for runs.csv, table.json, table.md, time.svg, calibration.json,
    /// calibration.md and calibration.svg.
    #[arg(long)]
    pub out: PathBuf,
}

/// Parses the help locations.
fn parse_places(a: &TrialsArgs) -> Result<Vec<HelpPlace>> {
    let named = match &a.places {
        Some(p) => read_places(p)?,
        None => Vec::new(),
    };
    let mut out: Vec<HelpPlace> = Vec::new();
    for text in &a.at {
        let text = text.trim();
        let (name, point) = if let Some((name, xy)) = text.split_once('=') {
            (name.trim().to_string(), parse_point("--at", xy)?)
        } else if text.contains(',') {
            (
                text.replace(',', ";").replace(' ', ""),
                parse_point("--at", text)?,
            )
        } else {
            let Some(p) = named.iter().find(|p| p.name == text) else {
                if a.places.is_none() {
                    bail!(
                        "--at {text:?}: expected X,Y or NAME=X,Y in metres (a bare name needs \
                         --places)"
                    );
                }
                let names: Vec<&str> = named.iter().map(|p| p.name.as_str()).collect();
                bail!(
                    "--at {text:?}: no such place in {} (it has: {})",
                    a.places
                        .as_ref()
                        .map_or(String::new(), |p| p.display().to_string()),
                    names.join(", ")
                );
            };
            (p.name.clone(), p.point())
        };
        if name.is_empty()
            || name.len() > 40
            || name
                .chars()
                .any(|c| c == ',' || c == '"' || c == '|' || c.is_control())
        {
            bail!(
                "--at {text:?}: the name {name:?} must be 1 to 40 characters without commas, \
                 quotes or '|'"
            );
        }
        if out.iter().any(|p| p.name == name) {
            bail!("--at {text:?}: the help location {name:?} is given twice");
        }
        out.push(HelpPlace { name, point });
    }
    Ok(out)
}

/// One warning for each way the simulated robot differs from the robot the plans are made
/// for: the detection radius is shared, but `[simulation]` has its own speed, navigation
/// failures, confirmation time, field of view and sight rule, and the found-person layer was
/// learned with a confirmation time, a 360° view and walls blocking the view. The predictions
/// then describe another robot than the one simulated, and the calibration compares the two.
fn mismatch_warnings(
    sim: &SimParams,
    actions: &person_search_core::actions::ActionParams,
    world: &World,
) -> Vec<String> {
    let mut out = Vec::new();
    let also = "the predictions describe another robot than the one simulated";
    if sim.speed != actions.speed {
        out.push(format!(
            "[simulation] speed = {} m/s, but the plans assume [planner.actions] speed = {} \
             m/s: {also}",
            sim.speed, actions.speed
        ));
    }
    if sim.l_fail != actions.l_fail {
        out.push(format!(
            "[simulation] l_fail = {} m, but the plans assume [planner.actions] l_fail = {} m: \
             {also}",
            sim.l_fail, actions.l_fail
        ));
    }
    if let person_search_core::planner::PlanRates::Found(_) = world.rates
        && let Some(layer) = world.model.found()
    {
        let p = layer.params();
        if sim.confirm_time != p.confirm_time {
            out.push(format!(
                "[simulation] confirm_time = {} s, but the model's found-person layer was \
                 learned with confirm_time = {} s (found.params): {also}",
                sim.confirm_time, p.confirm_time
            ));
        }
        if sim.fov_deg < 360.0 {
            out.push(format!(
                "[simulation] fov_deg = {}, but the found-person layer is learned for a 360° \
                 view: {also}",
                sim.fov_deg
            ));
        }
        if sim.sight != person_search_core::sight::Sight::Walls {
            out.push(format!(
                "[simulation] sight = \"{}\", but the found-person layer is learned with \
                 walls blocking the view (\"{}\"): {also}",
                sim.sight.id(),
                person_search_core::sight::Sight::Walls.id()
            ));
        }
    }
    out
}

/// The simulated people from --truth / --replay / --calibration.
fn load_people(a: &TrialsArgs, world: &World, sim: &SimWorld<'_>) -> Result<(People, Vec<String>)> {
    let mut warnings = Vec::new();
    if let Some(path) = &a.truth {
        let text = read_text_limited(path, InputKind::World)
            .with_context(|| format!("{}: cannot read the file", path.display()))?;
        let schema = serde_json::from_str::<serde_json::Value>(&text)
            .ok()
            .and_then(|v| v.get("schema").and_then(|s| s.as_str()).map(str::to_owned));
        return match schema.as_deref() {
            Some(TRUTH_SCHEMA) => {
                if let Some(d) = a.dwell {
                    bail!(
                        "--dwell {d}: applies to a model given as --truth; {} is a truth.json, \
                         whose people stay as its areas say",
                        path.display()
                    );
                }
                let truth = parse_truth(path, &text)?;
                let (p, q) = (truth.time.period, world.model.bins().period());
                if (p - q).abs() > 1e-9 * q {
                    bail!(
                        "{}: the truth's time.period is {p} s, but the model {} has a period of \
                         {q} s (expected the same period: the trials' times would be mapped into \
                         the model's bins modulo its period)",
                        path.display(),
                        a.model.display()
                    );
                }
                let sampler = TruthSampler::new(&truth, &world.map.grid).with_context(|| {
                    format!("{}: the truth does not fit the map", path.display())
                })?;
                Ok((People::Truth(Box::new(sampler)), warnings))
            }
            Some(s) if is_model_schema(s) => {
                let (model, _) = parse_model(path, &text)?;
                let dwell = a.dwell.unwrap_or(DEFAULT_DWELL);
                let people = ModelPeople::new(&model, dwell, Some(sim.free_cells()));
                let rate = people.busiest_rate();
                if !(rate <= MAX_MODEL_PEOPLE_RATE && rate * dwell <= MAX_MODEL_PEOPLE_PRESENT) {
                    bail!(
                        "{}: as --truth its busiest time bin brings {rate:.4e} people per second, \
                         {:.4e} at once with --dwell {} (expected at most \
                         {MAX_MODEL_PEOPLE_RATE} per second and {MAX_MODEL_PEOPLE_PRESENT} at once)",
                        path.display(),
                        rate * dwell,
                        dwell
                    );
                }
                Ok((People::Model(people), warnings))
            }
            _ => bail!(
                "{}: --truth expects the truth.json of `world demo` (schema {TRUTH_SCHEMA:?}) or \
                 a model JSON (schema {MODEL_SCHEMA:?})",
                path.display()
            ),
        };
    }
    if let Some(d) = a.dwell {
        bail!("--dwell {d}: applies to a model given as --truth, which is not given");
    }
    if let Some(path) = &a.replay {
        let points = crate::shared::logs::read_tracks(path, a.track_columns.as_deref())?;
        let replay = Replay::new(&points, world.map.grid.geometry())
            .with_context(|| format!("--replay {}", path.display()))?;
        let (n, on) = replay.points();
        if on < n {
            warnings.push(format!(
                "{}: {} of {n} track points lie outside the map",
                path.display(),
                n - on
            ));
        }
        if let Some(o) = a.replay_offset
            && o > replay.span()
        {
            bail!(
                "--replay-offset {o}: the log {} spans only {:.1} s",
                path.display(),
                replay.span()
            );
        }
        return Ok((People::Replay(replay), warnings));
    }
    Ok((People::Calibration, warnings))
}

/// Runs `trials`.
pub fn run(a: &TrialsArgs) -> Result<()> {
    // The output folder is checked (and its staging folder made) before the work.
    let stage = OutputDir::begin(&a.out, &NAMES)?;
    let done = execute(a)?;
    for (name, text) in &done.files {
        write_atomic(&stage.path().join(name), text.as_bytes())?;
    }
    stage.commit()?;
    if a.json {
        let file = |name: &str| -> Result<serde_json::Value> {
            let text = done
                .files
                .iter()
                .find(|(n, _)| *n == name)
                .map_or("null", |(_, t)| t.as_str());
            serde_json::from_str(text).with_context(|| format!("cannot re-read {name}"))
        };
        let printed = serde_json::json!({
            "schema": "person-search/trials-summary/1",
            "seconds": done.elapsed,
            "out": a.out.display().to_string(),
            "files": NAMES,
            "runs": done.trials.records.len(),
            "warnings": done.trials.warnings,
            "table": file("table.json")?,
            "calibration": file("calibration.json")?,
        });
        crate::out!("{}", crate::output::json_text(&printed)?);
    } else {
        print_summary(
            &done.trials,
            &done.rows,
            &done.calibration,
            done.elapsed,
            &a.out,
        )?;
    }
    Ok(())
}

/// The names of the files `trials` writes.
pub const NAMES: [&str; 7] = [
    "runs.csv",
    "table.json",
    "table.md",
    "time.svg",
    "calibration.json",
    "calibration.md",
    "calibration.svg",
];

/// Parses `--checkpoints T,T,...` against the planner's `t_max`.
fn parse_checkpoints(list: Option<&[String]>, t_max: f64) -> Result<Vec<f64>> {
    let Some(list) = list else {
        return Ok(Vec::new());
    };
    let text = list.join(",");
    let mut out = Vec::with_capacity(list.len());
    for item in list {
        let t: f64 = item.trim().parse().map_err(|_| {
            anyhow::anyhow!(
                "--checkpoints {text}: {item:?} is not a number of seconds (expected e.g. \
                 50,100,150,200)"
            )
        })?;
        if !(t.is_finite() && t > 0.0 && t <= t_max) {
            bail!(
                "--checkpoints {text}: {item} s is out of range (expected 0 < t <= t_max = \
                 {t_max} s)"
            );
        }
        out.push(t);
    }
    Ok(out)
}

/// Parses `--hours HH:MM-HH:MM` into seconds of the day.
fn parse_hours(text: &str) -> Result<(f64, f64)> {
    let parse = |t: &str| parse_time_of_day(t.trim());
    let Some((a, b)) = text.split_once('-') else {
        bail!("--hours {text:?}: expected HH:MM-HH:MM (e.g. 08:00-18:00)");
    };
    // Both ends as clock times: a bare number would be read as seconds after midnight.
    if !(a.contains(':') && b.contains(':')) {
        bail!("--hours {text:?}: expected HH:MM-HH:MM (e.g. 08:00-18:00)");
    }
    let (a, b) = (
        parse(a).with_context(|| format!("--hours {text:?}"))?,
        parse(b).with_context(|| format!("--hours {text:?}"))?,
    );
    if a >= b {
        bail!("--hours {text:?}: the window must end after it starts");
    }
    Ok((a, b))
}

/// What a trials run produced, before anything is written.
pub struct TrialsDone {
    /// The output files as (name, contents).
    pub files: Vec<(&'static str, String)>,
    /// The runs.
    pub trials: Trials,
    /// The table rows (one per place and strategy).
    pub rows: Vec<person_search_sim::execution::trials::TableRow>,
    /// The predictions against the outcomes.
    pub calibration: Calibration,
    /// Wall-clock seconds.
    pub elapsed: f64,
}

/// Runs the trials of `a` and renders their files (writes nothing).
pub fn execute(a: &TrialsArgs) -> Result<TrialsDone> {
    if a.track_columns.is_some() && a.replay.is_none() {
        bail!("--track-columns names the columns of --replay, which is not given");
    }
    let mut config = load_config(a.config.as_deref())?;
    a.settings.apply(&mut config, a.config.as_deref())?;
    if a.calibration && config.planner.rates == person_search_core::planner::RatesChoice::Found {
        bail!(
            "--calibration checks the occurrence layer's analysis (people appear at its rates and \
             are found at once); it cannot be combined with --rates found"
        );
    }
    if a.calibration {
        // The calibration people follow the occurrence layer's assumptions.
        config.planner.rates = person_search_core::planner::RatesChoice::Occurrence;
    }
    let strategies = parse_strategies(a.strategies.as_deref())?;
    if a.runs == 0 || a.runs > 1_000_000 {
        bail!("--runs {}: expected 1 to 1000000 runs", a.runs);
    }
    check_threads(a.threads)?;
    if let Some(d) = a.dwell
        && !(d.is_finite() && d > 0.0 && d <= 86_400.0)
    {
        bail!("--dwell {d}: expected seconds in (0, 86400]");
    }
    let sim = SimParams {
        detection_radius: config.planner.actions.detection_radius,
        ..config.simulation
    };
    let actions = &config.planner.actions;
    if let Some(o) = a.replay_offset {
        if a.replay.is_none() {
            bail!("--replay-offset needs --replay");
        }
        if !(o.is_finite() && o >= 0.0) {
            bail!("--replay-offset {o}: expected seconds >= 0");
        }
    }
    let checkpoints = parse_checkpoints(a.checkpoints.as_deref(), actions.t_max)?;
    let places = parse_places(a)?;
    let world = World::load(
        &a.map,
        &a.model,
        &BinChoice {
            time: None,
            bin: None,
        },
        &config,
    )?;
    let start = if a.when.time.is_some() || a.when.bin.is_some() {
        StartTimes::Bin(a.when.resolve_or_busiest(&world.model)?)
    } else {
        StartTimes::Observed
    };
    let sim_world = SimWorld::new(&world.map.grid, &world.space, sim.sight);
    let (people, mut warnings) = load_people(a, &world, &sim_world)?;
    warnings.extend(mismatch_warnings(&sim, actions, &world));
    let window = a.hours.as_deref().map(parse_hours).transpose()?;
    let params = TrialParams {
        runs: a.runs,
        seed: a.seed,
        strategies: strategies.clone(),
        start,
        days: a.days,
        replay_offset: a.replay_offset,
        window,
        sim,
        checkpoints,
    };
    let inputs = TrialInputs {
        world: &sim_world,
        model: &world.model,
        planner: &config.planner,
        people: &people,
        places: &places,
    };
    let total = (places.len() * a.runs) as u64;
    let bar = if crate::output::show_progress() {
        ProgressBar::new(total).with_style(
            ProgressStyle::with_template("trials {bar:40} {pos}/{len} runs {elapsed} (eta {eta})")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        )
    } else {
        ProgressBar::hidden()
    };
    let clock = std::time::Instant::now();
    let go = || {
        run_trials(&inputs, &params, &|done, _| {
            bar.set_position(done as u64);
        })
    };
    let mut trials = match a.threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .context("cannot start the worker threads")?
            .install(go),
        None => go(),
    }?;
    bar.finish_and_clear();
    let elapsed = clock.elapsed().as_secs_f64();
    warnings.append(&mut trials.warnings);
    trials.warnings = warnings;
    let rows = summarize(&trials, &strategies);
    let calibration = calibrate(&trials, &strategies);
    let observed: Vec<usize> = (0..world.model.bins().count())
        .filter(|&b| world.model.observed_count(b) > 0)
        .collect();
    let mut inputs_meta = vec![
        ("map".to_string(), a.map.display().to_string()),
        ("model".to_string(), a.model.display().to_string()),
    ];
    if let Some(p) = &a.truth {
        inputs_meta.push(("truth".into(), p.display().to_string()));
    }
    if let Some(p) = &a.replay {
        inputs_meta.push(("replay".into(), p.display().to_string()));
    }
    if let Some(p) = &a.config {
        inputs_meta.push(("config".into(), p.display().to_string()));
    }
    let meta = TrialsMeta {
        people: people.kind().to_string(),
        inputs: inputs_meta,
        runs: a.runs,
        seed: a.seed,
        strategies: strategies.clone(),
        start_times: if let (People::Replay(_), StartTimes::Observed) = (&people, start) {
            "log times (planned for their own bins)".to_string()
        } else {
            let mut t = start_times_text(start, world.model.bins().bin_length(), &observed);
            if let Some((a, b)) = window {
                let hm = |s: f64| {
                    format!(
                        "{:02}:{:02}",
                        (s / 3600.0) as u32,
                        ((s % 3600.0) / 60.0) as u32
                    )
                };
                let _ = write!(t, ", only between {} and {}", hm(a), hm(b));
            }
            t
        },
        days: a.days,
        t_max: actions.t_max,
        period: world.model.bins().period(),
        simulation: sim,
    };
    let files = render(&trials, &rows, &calibration, &meta)?;
    Ok(TrialsDone {
        files,
        trials,
        rows,
        calibration,
        elapsed,
    })
}

/// The files of the trials as (name, contents), rendered before anything is written.
pub fn render(
    trials: &Trials,
    rows: &[TableRow],
    calibration: &Calibration,
    meta: &TrialsMeta,
) -> Result<Vec<(&'static str, String)>> {
    Ok(vec![
        ("runs.csv", runs_csv(trials, meta)),
        (
            "table.json",
            table_json(trials, rows, meta).context("cannot encode table.json")?,
        ),
        ("table.md", table_md(trials, rows, meta)),
        ("time.svg", time_figure(trials, &meta.strategies)),
        (
            "calibration.json",
            calibration_json(trials, calibration, meta)
                .context("cannot encode calibration.json")?,
        ),
        ("calibration.md", calibration_md(trials, calibration, meta)),
        (
            "calibration.svg",
            calibration_figure(calibration, meta.t_max),
        ),
    ])
}

/// The reliability diagram of all runs: binned by the exact p_s,T(t_max), mean prediction
/// against the share found and back by t_max.
pub fn calibration_figure(calibration: &Calibration, t_max: f64) -> String {
    reliability_plot(
        &calibration.reliability,
        RELIABILITY_BINS,
        &BoxPlotOptions {
            title: format!(
                "Reliability: {} runs binned by the exact p_s,T({t_max} s)",
                calibration.overall.runs
            ),
            x_label: format!("mean exact predicted p_s,T({t_max} s) of the bin"),
            y_label: format!("share found and back by {t_max} s"),
            width: 640.0,
            height: 560.0,
            ..BoxPlotOptions::default()
        },
    )
}

/// Box plots of t_r of the successful runs per method and help location (paper Fig. 8, 9).
pub fn time_figure(trials: &Trials, strategies: &[Strategy]) -> String {
    let series = strategies
        .iter()
        .map(|&s| BoxSeries {
            label: method_name(s).to_string(),
            colour: strategy_colour(s.id()).to_string(),
            samples: (0..trials.places.len())
                .map(|p| {
                    trials
                        .records
                        .iter()
                        .filter(|r| r.place == p && r.strategy == s && r.outcome.success)
                        .map(|r| r.outcome.duration)
                        .collect()
                })
                .collect(),
        })
        .collect::<Vec<_>>();
    let runs = trials
        .records
        .iter()
        .filter(|r| r.place == 0 && r.strategy == strategies[0])
        .count();
    box_plot(
        &series,
        &BoxPlotOptions {
            title: format!(
                "t_r of the successful runs ({runs} runs per method and place; paper Fig. 8 and 9)"
            ),
            categories: trials.places.iter().map(|p| p.name.clone()).collect(),
            x_label: "help location".into(),
            y_label: "t_r (s), log scale".into(),
            log_y: true,
            empty_note: "no successes".into(),
            ..BoxPlotOptions::default()
        },
    )
}

fn print_summary(
    trials: &Trials,
    rows: &[TableRow],
    calibration: &Calibration,
    elapsed: f64,
    out: &Path,
) -> Result<()> {
    crate::outln!("{} runs in {elapsed:.1} s", trials.records.len());
    let t_max = calibration.checkpoints.last().copied().unwrap_or(0.0);
    crate::outln!(
        "place        method      P        t_r [s]          model p_s,T   mu_r^-1 [s]   back by {t_max} s"
    );
    for r in rows {
        let tr = r.t_r.map_or_else(
            || "-".to_string(),
            |s| format!("{:.1} ± {:.1}", s.mean, s.std),
        );
        let ps = r
            .p_s_tmax
            .map_or_else(|| "-".to_string(), |s| format!("{:.2}", s.mean));
        let mu = r
            .mu_r_inv
            .map_or_else(|| "-".to_string(), |s| format!("{:.1}", s.mean));
        crate::outln!(
            "{:<12} {:<11} {:>5.1} %  {:<16} {:<13} {:<13} {:>5.1} %",
            trials.places[r.place].name,
            method_name(r.strategy),
            100.0 * r.p_success,
            tr,
            ps,
            mu,
            100.0 * r.p_by_t_max
        );
    }
    let fmt = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |x| format!("{x:.3}"));
    crate::outln!(
        "calibration: mean |exact p_s,T({t_max} s) - share back by {t_max} s| = {} over {} \
         place x method cells; Brier score {} (exact), {} (own engine)",
        fmt(calibration.mean_abs_gap_t_max()),
        calibration.overall.cells,
        fmt(calibration.overall.brier_exact),
        fmt(calibration.overall.brier_predicted),
    );
    for w in &trials.warnings {
        crate::outln!("warning: {w}");
    }
    crate::outln!(
        "wrote {}/runs.csv, table.json, table.md, time.svg, calibration.json, calibration.md, \
         calibration.svg",
        out.display()
    );
    Ok(())
}
