//! `person-search learn`: the people occurrence model from a robot's logs or a fixed sensor's
//! tracks (docs/design.md §5).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use person_search_core::grid::{GridGeometry, Point};
use person_search_core::model::{
    FoundParams, FoundStats, LearnParams, LearnStats, LocalClock, ModelError, ModelParams,
    PeopleModel, TrackPoint, free_cells, grid_over_tracks, learn_found_from_robot,
    learn_found_static, learn_from_robot, learn_static,
};
use person_search_core::sight::{Sight, Sightlines};
use person_search_io::logs::{read_poses, read_tracks};
use person_search_io::map::load_map;
use person_search_io::model_file::{ModelMeta, write_model};
use serde::Serialize;

use crate::output::json_text;
use crate::shared::config::load_config;
use crate::shared::parse::parse_time_of_day;

/// `person-search learn`
#[derive(Debug, Args)]
#[command(group = clap::ArgGroup::new("observer").required(true).args(["poses", "static_observer"]))]
pub struct LearnArgs {
    /// The map_server YAML file (the model's grid covers it, aligned with its origin). Required
    /// with --poses; with --static and no map the grid covers the tracks' bounding box.
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// People tracks CSV `t,track_id,x,y` (map frame, seconds, sorted by time).
    #[arg(long)]
    pub tracks: PathBuf,
    /// Robot poses CSV `t,x,y[,yaw]` (sorted by time).
    #[arg(long)]
    pub poses: Option<PathBuf>,
    /// A fixed observer (camera): every free cell is observed from the first to the last track
    /// point.
    #[arg(long = "static", id = "static_observer")]
    pub static_observer: bool,
    /// The model file to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Cell side in metres (default: 1, or the configuration's `[model]` `cell_size`).
    #[arg(long)]
    pub cell_size: Option<f64>,
    /// Time bin length in seconds (default: 3600).
    #[arg(long)]
    pub bin_length: Option<f64>,
    /// Period of the time bins in seconds (default: 86400, so bins are times of day).
    #[arg(long)]
    pub period: Option<f64>,
    /// Training range in metres: cells and tracks this close to the robot are observed (default: 5).
    #[arg(long)]
    pub range: Option<f64>,
    /// Variance above which a cell counts as unobserved (default: 1/60², about a minute of observation).
    #[arg(long)]
    pub max_variance: Option<f64>,
    /// Observation step Δσ in seconds (default: 1).
    #[arg(long)]
    pub step: Option<f64>,
    /// Longest pose gap in seconds over which the pose is interpolated (default: 2).
    #[arg(long)]
    pub max_pose_gap: Option<f64>,
    /// Minimum observed duration of a track in seconds (default: 3).
    #[arg(long)]
    pub min_track_duration: Option<f64>,
    /// Track segments end after the person moved this many metres (default: 1).
    #[arg(long)]
    pub segment_distance: Option<f64>,
    /// Track segments end after this many seconds (default: 20).
    #[arg(long)]
    pub segment_duration: Option<f64>,
    /// Time of day of the logs' t = 0 when they hold time since a start: seconds, HH:MM or
    /// HH:MM:SS (default 0: t is seconds since midnight or Unix time, UTC).
    #[arg(long)]
    pub start_time: Option<String>,
    /// Time zone of the time-of-day bins: an IANA name such as Europe/Berlin; the logs' t must
    /// then be Unix time, and each is binned by its local time of day, daylight saving included
    /// (default: UTC).
    #[arg(long)]
    pub tz: Option<String>,
    /// Prior shape α0 (default: 1).
    #[arg(long)]
    pub prior_alpha: Option<f64>,
    /// Prior rate β0 in seconds (default: 1).
    #[arg(long)]
    pub prior_beta: Option<f64>,
    /// Confirmation time τ of the found-person layer, seconds: how long a person must stay
    /// within r and in view to count as found (default: 3, or `[found]` `confirm_time`).
    #[arg(long, allow_negative_numbers = true)]
    pub confirm_time: Option<f64>,
    /// Detection radius r of the found-person layer, metres (default: 2, or `[found]`
    /// `detection_radius`; plan with the same r).
    #[arg(long, allow_negative_numbers = true)]
    pub detection_radius: Option<f64>,
    /// Seconds of watching after which a cell counts as observed in the found-person layer
    /// (default: 60, or `[found]` `min_exposure`).
    #[arg(long, allow_negative_numbers = true)]
    pub min_exposure: Option<f64>,
    /// Learn only the paper's occurrence layer (no found-person layer).
    #[arg(long)]
    pub no_found: bool,
    /// Configuration file (TOML): its `[model]`, `[learn]` and `[found]` sections give the
    /// defaults of the options above (`person-search config` prints them).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct Summary<'a> {
    schema: &'static str,
    out: String,
    observer: &'static str,
    grid: [usize; 2],
    cell_size: f64,
    bins: usize,
    observed_cells_per_bin: Vec<usize>,
    max_rate: f64,
    stats: &'a LearnStats,
    found: Option<FoundStats>,
}

/// Runs `learn`.
pub fn run(a: &LearnArgs) -> Result<()> {
    let config = load_config(a.config.as_deref())?;
    let (m, l) = (config.model, config.learn);
    let params = ModelParams {
        cell_size: a.cell_size.unwrap_or(m.cell_size),
        bin_length: a.bin_length.unwrap_or(m.bin_length),
        period: a.period.unwrap_or(m.period),
        alpha0: a.prior_alpha.unwrap_or(m.alpha0),
        beta0: a.prior_beta.unwrap_or(m.beta0),
        max_variance: a.max_variance.unwrap_or(m.max_variance),
    };
    params
        .validate()
        .map_err(|e| anyhow::anyhow!("{}: {e}", param_source(&e, a)))?;
    let learn = LearnParams {
        step: a.step.unwrap_or(l.step),
        training_range: a.range.unwrap_or(l.training_range),
        max_pose_gap: a.max_pose_gap.unwrap_or(l.max_pose_gap),
        min_track_duration: a.min_track_duration.unwrap_or(l.min_track_duration),
        segment_distance: a.segment_distance.unwrap_or(l.segment_distance),
        segment_duration: a.segment_duration.unwrap_or(l.segment_duration),
        time_offset: match &a.start_time {
            Some(t) => {
                let v = parse_time_of_day(t).context("--start-time")?;
                if !(0.0..params.period).contains(&v) {
                    bail!(
                        "--start-time {t}: expected a time of day in [0, {}) s or HH:MM[:SS]",
                        params.period
                    );
                }
                v
            }
            None => l.time_offset,
        },
    };
    learn.validate().map_err(|e| match &e {
        person_search_core::model::LearnError::Param(p) => {
            anyhow::anyhow!("{}: {e}", param_source(p, a))
        }
        _ => anyhow::anyhow!("{e}"),
    })?;
    let f = config.found;
    let found = FoundParams {
        confirm_time: a.confirm_time.unwrap_or(f.confirm_time),
        detection_radius: a.detection_radius.unwrap_or(f.detection_radius),
        min_exposure: a.min_exposure.unwrap_or(f.min_exposure),
        ..f
    };
    found.validate().map_err(|e| {
        let flag = match &e {
            ModelError::BadParam { name, .. } => match *name {
                "confirm_time" => "--confirm-time".to_string(),
                "detection_radius" => "--detection-radius".to_string(),
                "min_exposure" => "--min-exposure".to_string(),
                other => format!("[found] {other}"),
            },
            _ => "[found]".to_string(),
        };
        anyhow::anyhow!("{flag}: {e}")
    })?;
    let clock =
        a.tz.as_deref()
            .map(LocalClock::new)
            .transpose()
            .context("--tz")?;
    if clock.is_some() && a.start_time.is_some() {
        bail!("--tz and --start-time cannot be combined: with --tz the logs' t is Unix time");
    }
    check_writable_file(&a.out)?;
    let mut tracks = read_tracks(&a.tracks)?;
    if let Some(c) = &clock {
        let local = c
            .localise(&[], &tracks)
            .with_context(|| format!("{}: --tz", a.tracks.display()))?;
        if local.dropped_points > 0 {
            eprintln!(
                "warning: --tz {}: {} track points in a repeated hour (end of daylight saving) \
                 were dropped",
                c.name(),
                local.dropped_points
            );
        }
        tracks = local.tracks;
    }
    let map = a.map.as_deref().map(load_map).transpose()?;
    let grid_context = |over: String| {
        format!(
            "the model grid over {over} with cells of {} m (--cell-size, [model] cell_size) and \
             bins of {} s (--bin-length, --period)",
            params.cell_size, params.bin_length
        )
    };
    let (mut model, free) = match (&map, &a.map) {
        (Some(m), Some(path)) => {
            let model = PeopleModel::over_map(&m.grid, &params)
                .with_context(|| grid_context(format!("the map {}", path.display())))?;
            let free = free_cells(&m.grid, model.geometry());
            (model, free)
        }
        _ if a.poses.is_some() => bail!("--map is required with --poses"),
        _ => {
            let over = || grid_context(format!("the tracks of {}", a.tracks.display()));
            let g = grid_over_tracks(&tracks, params.cell_size).with_context(over)?;
            (
                PeopleModel::new(g, &params).with_context(over)?,
                vec![true; g.len()],
            )
        }
    };
    if !a.no_found {
        let g = model.geometry();
        person_search_core::model::check_found_size(g.width(), g.height(), model.bins().count())
            .with_context(|| {
                format!("{} (or --no-found)", grid_context(String::from("the data")))
            })?;
    }
    check_overlap(&a.tracks, &tracks, model.geometry())?;
    let mut found_stats = None;
    let (stats, observer) = if let Some(poses_path) = &a.poses {
        let mut poses = read_poses(poses_path)?;
        if let Some(c) = &clock {
            let local = c
                .localise(&poses, &[])
                .with_context(|| format!("{}: --tz", poses_path.display()))?;
            if local.dropped_poses > 0 {
                eprintln!(
                    "warning: --tz {}: {} poses in a repeated hour (end of daylight saving) were \
                     dropped",
                    c.name(),
                    local.dropped_poses
                );
            }
            poses = local.poses;
        }
        let bar = progress_bar("learning");
        let stats = learn_from_robot(&mut model, &free, &poses, &tracks, &learn, &mut |d, t| {
            bar.set_length(t);
            bar.set_position(d);
        })
        .with_context(|| format!("{}", poses_path.display()))?;
        bar.finish_and_clear();
        if !a.no_found {
            let m = map.as_ref().context("--map is required with --poses")?;
            let sight = Sightlines::new(&m.grid, Sight::Walls);
            found_stats = Some(
                learn_found_from_robot(&mut model, &sight, &free, &poses, &tracks, &learn, &found)
                    .with_context(|| format!("{}", poses_path.display()))?,
            );
        }
        (stats, "robot")
    } else {
        let stats = learn_static(&mut model, &free, &tracks, None, &learn)
            .with_context(|| format!("{}", a.tracks.display()))?;
        if !a.no_found {
            let sight = match &map {
                Some(m) => Sightlines::new(&m.grid, Sight::Walls),
                None => Sightlines::open(*model.geometry()),
            };
            found_stats = Some(
                learn_found_static(&mut model, &sight, &free, &tracks, None, &learn, &found)
                    .with_context(|| format!("{}", a.tracks.display()))?,
            );
        }
        (stats, "static")
    };
    let source = match (&a.poses, &a.map) {
        (Some(p), _) => format!(
            "learn: robot logs {} and {}",
            file_name(p),
            file_name(&a.tracks)
        ),
        (None, Some(_)) => format!("learn: static observer, {}", file_name(&a.tracks)),
        (None, None) => format!(
            "learn: static observer, {} (grid over the tracks' bounding box)",
            file_name(&a.tracks)
        ),
    };
    let meta = ModelMeta {
        source,
        learning: Some(learn),
    };
    write_model(&a.out, &model, &meta)?;
    let bins = model.bins().count();
    let summary = Summary {
        schema: "person-search/learn-summary/1",
        out: a.out.display().to_string(),
        observer,
        grid: [model.geometry().width(), model.geometry().height()],
        cell_size: params.cell_size,
        bins,
        observed_cells_per_bin: (0..bins).map(|b| model.observed_count(b)).collect(),
        max_rate: (0..bins)
            .flat_map(|b| model.rate_field(b).rates().to_vec())
            .fold(0.0, f64::max),
        stats: &stats,
        found: found_stats,
    };
    if a.json {
        crate::out!("{}", json_text(&summary)?);
    } else {
        let s = &stats;
        crate::outln!("wrote {}", summary.out);
        match &clock {
            Some(c) => crate::outln!(
                "time:    bins by local time of day in {} (daylight saving included)",
                c.name()
            ),
            None => crate::outln!("time:    bins by time of day in UTC (--tz ZONE for local time)"),
        }
        crate::outln!(
            "grid:    {} x {} cells of {} m, {} bins of {} s",
            summary.grid[0],
            summary.grid[1],
            params.cell_size,
            bins,
            params.bin_length
        );
        crate::outln!(
            "steps:   {} ({} observing, {} in pose gaps), {:.0} cell-seconds observed",
            s.steps,
            s.observed_steps,
            s.gap_steps,
            s.cell_seconds
        );
        crate::outln!(
            "tracks:  {} points, {} tracks: {} kept, {} shorter than {} s",
            s.tracks.points,
            s.tracks.tracks,
            s.tracks.kept,
            s.tracks.short,
            learn.min_track_duration
        );
        crate::outln!(
            "events:  {} segments: {} counted, {} in unobserved cells, {} outside the grid",
            s.tracks.events,
            s.counted_events,
            s.unobserved_events,
            s.outside_events
        );
        let busiest = summary
            .observed_cells_per_bin
            .iter()
            .copied()
            .max()
            .unwrap_or(0);
        crate::outln!(
            "model:   up to {busiest} observed cells per bin, largest rate {:.3e} /s",
            summary.max_rate
        );
        if let Some(f) = &found_stats {
            crate::outln!(
                "found:   {} tracks replayed, {:.0} cell-seconds watched, {:.0} arrivals, {:.0} \
                 search finds, {} cells observed for waiting",
                f.tracks,
                f.wait_exposure,
                f.arrivals,
                f.search_finds,
                f.observed_cells
            );
        }
    }
    if stats.outside_points > 0 {
        eprintln!(
            "warning: {} of {} track points lie outside the model grid and were ignored",
            stats.outside_points, stats.tracks.points
        );
    }
    Ok(())
}

/// A progress bar on stderr; indicatif draws nothing when stderr is not a terminal.
fn progress_bar(what: &'static str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(0);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {percent}% ({eta} left)")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message(what);
    bar
}

fn file_name(p: &Path) -> String {
    p.file_name().map_or_else(
        || p.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

/// Which flag (or configuration key) set the parameter an error names.
fn param_source(e: &ModelError, a: &LearnArgs) -> String {
    let ModelError::BadParam { name, .. } = e else {
        return "invalid option".to_string();
    };
    let (flag, set, section) = match *name {
        "cell_size" => ("--cell-size", a.cell_size.is_some(), "model"),
        "bin_length" => ("--bin-length", a.bin_length.is_some(), "model"),
        "period" => ("--period", a.period.is_some(), "model"),
        "alpha0" => ("--prior-alpha", a.prior_alpha.is_some(), "model"),
        "beta0" => ("--prior-beta", a.prior_beta.is_some(), "model"),
        "max_variance" => ("--max-variance", a.max_variance.is_some(), "model"),
        "step" => ("--step", a.step.is_some(), "learn"),
        "training_range" => ("--range", a.range.is_some(), "learn"),
        "max_pose_gap" => ("--max-pose-gap", a.max_pose_gap.is_some(), "learn"),
        "min_track_duration" => (
            "--min-track-duration",
            a.min_track_duration.is_some(),
            "learn",
        ),
        "segment_distance" => ("--segment-distance", a.segment_distance.is_some(), "learn"),
        "segment_duration" => ("--segment-duration", a.segment_duration.is_some(), "learn"),
        "time_offset" => ("--start-time", a.start_time.is_some(), "learn"),
        other => return format!("option {other}"),
    };
    if set {
        flag.to_string()
    } else {
        let file = a
            .config
            .as_ref()
            .map_or_else(String::new, |c| format!("{}: ", c.display()));
        format!("{file}[{section}] {name}")
    }
}

/// Checks before any work that `out` can be written: its folder exists and is a folder.
fn check_writable_file(out: &Path) -> Result<()> {
    let dir = match out.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        bail!(
            "--out {}: the folder {} does not exist",
            out.display(),
            dir.display()
        );
    }
    if out.is_dir() {
        bail!(
            "--out {}: is a folder (expected a file name)",
            out.display()
        );
    }
    Ok(())
}

/// Refuses tracks that miss the grid entirely (wrong frame or units).
fn check_overlap(file: &Path, tracks: &[TrackPoint], g: &GridGeometry) -> Result<()> {
    if tracks
        .iter()
        .all(|p| g.index_of(Point::new(p.x, p.y)).is_none())
    {
        let (lo, hi) = g.world_bounds();
        bail!(
            "{}: no track point lies on the map (map x {:.2} … {:.2}, y {:.2} … {:.2} m): \
             are the tracks in the map frame, in metres?",
            file.display(),
            lo.x,
            hi.x,
            lo.y,
            hi.y
        );
    }
    Ok(())
}
