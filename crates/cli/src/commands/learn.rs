//! `person-search learn`: the people occurrence model from a robot's logs or a fixed sensor's
//! tracks (docs/design.md §5).

use std::path::{Path, PathBuf};

use crate::shared::logs::{read_poses, read_tracks};
use anyhow::{Context, Result, bail};
use clap::Args;
use person_search_core::grid::{GridGeometry, Point};
use person_search_core::model::{
    FoundStats, LearnStats, LocalClock, PeopleModel, REVISIT_LAGS, RevisitRatio, TrackPoint,
    free_cells, grid_over_tracks, learn_found_from_robot, learn_found_static, learn_from_robot,
    learn_static,
};
use person_search_core::sight::{Sight, Sightlines};
use person_search_io::map::load_map;
use person_search_io::model_file::{ModelMeta, write_model};
use serde::Serialize;

use crate::output::json_text;
use crate::shared::config::load_config;
use crate::shared::config_flags::{ConfigFlags, LearnSections, spelled};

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
    /// Where the tracks CSV's fields are, when its columns are named differently:
    /// `FIELD=COLUMN,…` for the fields t, track_id, x, y (e.g. `t=stamp,track_id=person`).
    /// Columns that hold no field are skipped, with a warning.
    #[arg(long, value_name = "FIELD=COLUMN,…")]
    pub track_columns: Option<String>,
    /// Where the poses CSV's fields are, when its columns are named differently:
    /// `FIELD=COLUMN,…` for the fields t, x, y, yaw (e.g. `yaw=theta`). Columns that hold no
    /// field are skipped, with a warning.
    #[arg(long, value_name = "FIELD=COLUMN,…")]
    pub pose_columns: Option<String>,
    /// A fixed observer (camera): every free cell is observed from the first to the last track
    /// point.
    #[arg(long = "static", id = "static_observer")]
    pub static_observer: bool,
    /// The model file to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Time zone of the time-of-day bins: an IANA name such as Europe/Berlin; the logs' t must
    /// then be Unix time, and each is binned by its local time of day, daylight saving included
    /// (default: UTC).
    #[arg(long)]
    pub tz: Option<String>,
    /// Learn only the paper's occurrence layer (no found-person layer).
    #[arg(long)]
    pub no_found: bool,
    /// Configuration file (TOML): its `[model]`, `[learn]` and `[found]` sections give the
    /// defaults of the flags below (`person-search config` prints them).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Every configuration key of `[model]`, `[learn]` and `[found]` as a flag.
    #[command(flatten)]
    pub settings: ConfigFlags<LearnSections>,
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
    if a.pose_columns.is_some() && a.poses.is_none() {
        bail!("--pose-columns names the columns of --poses, which is not given");
    }
    let mut config = load_config(a.config.as_deref())?;
    a.settings.set_all(&mut config)?;
    let start_time = a.settings.get("learn", "time_offset");
    let start_flag = person_search_io::config::find_key("learn", "time_offset")
        .map_or_else(|| "time-offset".to_string(), spelled::<LearnSections>);
    if let Some(t) = start_time
        && !(0.0..config.model.period).contains(&config.learn.time_offset)
    {
        bail!(
            "--{start_flag} {t}: expected a time of day in [0, {}) s or HH:MM[:SS]",
            config.model.period
        );
    }
    a.settings.validate(&config, a.config.as_deref())?;
    let (params, learn, found) = (config.model, config.learn, config.found);
    let clock =
        a.tz.as_deref()
            .map(LocalClock::new)
            .transpose()
            .context("--tz")?;
    if clock.is_some() && start_time.is_some() {
        bail!("--tz and --{start_flag} cannot be combined: with --tz the logs' t is Unix time");
    }
    check_writable_file(&a.out)?;
    let mut inputs: Vec<(&str, &Path)> = vec![("--tracks", &a.tracks)];
    inputs.extend(a.poses.as_deref().map(|p| ("--poses", p)));
    inputs.extend(a.map.as_deref().map(|p| ("--map", p)));
    inputs.extend(a.config.as_deref().map(|p| ("--config", p)));
    crate::shared::paths::check_out_is_not_input("--out", &a.out, &inputs)?;
    let mut tracks = read_tracks(&a.tracks, a.track_columns.as_deref())?;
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
        let mut poses = read_poses(poses_path, a.pose_columns.as_deref())?;
        if let Some(m) = &map {
            let g = m.grid.geometry();
            let outside = poses
                .iter()
                .filter(|p| g.index_of(Point::new(p.x, p.y)).is_none())
                .count();
            if outside > 0 {
                eprintln!(
                    "warning: {}: {outside} of {} robot poses lie outside the map (another frame, \
                     or a localisation jump?); cells are watched from them as from any pose",
                    poses_path.display(),
                    poses.len()
                );
            }
        }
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
            let show = |r: &[RevisitRatio; 4]| -> String {
                r.iter()
                    .map(|x| x.ratio.map_or("–".to_string(), |v| format!("×{v:.2}")))
                    .collect::<Vec<_>>()
                    .join(" ")
            };
            crate::outln!(
                "revisit: a search pass {} s after one that found nobody finds someone {} as \
                 often in the same heading, {} in another (1: each pass a fresh chance; below: a \
                 stretch searched in vain stays empty for a while, because people stay or come in \
                 bursts)",
                REVISIT_LAGS.map(|l| format!("{l:.0}")).join("/"),
                show(&f.revisit.same_heading),
                show(&f.revisit.other_heading)
            );
        }
    }
    if stats.outside_points > 0 {
        eprintln!(
            "warning: {} of {} track points lie outside the model grid and were ignored",
            stats.outside_points, stats.tracks.points
        );
    }
    if stats.cell_seconds <= 0.0 {
        eprintln!(
            "warning: no cell was observed (0 cell-seconds): the model is the prior everywhere \
             (are the poses on the map, and do they span more than one --step?)"
        );
    }
    Ok(())
}

/// A progress bar on stderr; indicatif draws nothing when stderr is not a terminal.
fn progress_bar(what: &'static str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(0);
    if !crate::output::show_progress() {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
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
