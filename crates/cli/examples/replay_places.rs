//! Checks that a tracks file lies in a map's frame and chooses help locations for replay trials,
//! reproducibly (used by `scripts/replay-calibration.sh`).
//!
//! ```sh
//! cargo run --release --example replay_places -- MAP.yaml TRACKS.csv [--busy 4] [--random 2] \
//!     [--min-sep 3] [--seed 1] [--robot-radius 0.3] [--model MODEL.json [--found-csv FILE]]
//! ```
//!
//! The report goes to standard error; standard output gets one help location a line,
//! `NAME=X,Y` (what `trials --at` takes).
//!
//! The tracks check counts the track points on free cells of the map, in the planning space
//! (free space shrunk by the robot radius) and off the map; it fails when fewer than 90 % of the
//! points are on free cells (tracks in another frame than the map).
//!
//! The rule for the help locations, all in the largest region of the planning space and at least
//! `--min-sep` metres apart:
//!
//! 1. `busy1` … `busyN`: the 1 m cells (aligned with the map frame's integer metres) with the
//!    most track points, in decreasing order (ties: lower row, then lower column); each place is
//!    the mean of its cell's track points, and a cell is skipped when that point is not in the
//!    planning space or too close to a place already chosen;
//! 2. `rand1` … `randM`: uniform points of the map's bounding box from a `ChaCha8Rng` seeded with
//!    `--seed`, kept when in the planning space and far enough from the others (at most 100 000
//!    draws).
//!
//! With `--model` (a model with the found-person layer, one time bin or several: every bin is
//! shown), each place's cell of the layer is reported: its waiting exposure, arrivals, chance
//! that someone is already there, and whether it is observed for waiting; a place in an
//! unobserved cell gets a warning (the planner then knows nothing of waiting there).
//! `--found-csv FILE` writes `place,observed` (1 when the place's cell is observed for waiting in
//! every bin), which `pool_calibration` reads to split its pooled numbers.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use person_search_core::grid::{Occupancy, Point};
use person_search_core::planning::PlanningSpace;
use person_search_io::logs::read_tracks;
use person_search_io::map::load_map;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Track points in a 1 m cell: count, sum of x, sum of y.
type CellSum = (usize, f64, f64);

struct Options {
    map: PathBuf,
    tracks: PathBuf,
    busy: usize,
    random: usize,
    min_sep: f64,
    seed: u64,
    robot_radius: f64,
    model: Option<PathBuf>,
    found_csv: Option<PathBuf>,
}

fn parse_args() -> Result<Options> {
    let mut positional = Vec::new();
    let mut o = Options {
        map: PathBuf::new(),
        tracks: PathBuf::new(),
        busy: 4,
        random: 2,
        min_sep: 3.0,
        seed: 1,
        robot_radius: 0.3,
        model: None,
        found_csv: None,
    };
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = |flag: &str| args.next().with_context(|| format!("{flag} needs a value"));
        match a.as_str() {
            "--busy" => o.busy = value("--busy")?.parse().context("--busy")?,
            "--random" => o.random = value("--random")?.parse().context("--random")?,
            "--min-sep" => o.min_sep = value("--min-sep")?.parse().context("--min-sep")?,
            "--seed" => o.seed = value("--seed")?.parse().context("--seed")?,
            "--robot-radius" => {
                o.robot_radius = value("--robot-radius")?.parse().context("--robot-radius")?;
            }
            "--model" => o.model = Some(value("--model")?.into()),
            "--found-csv" => o.found_csv = Some(value("--found-csv")?.into()),
            s if s.starts_with("--") => bail!("unknown option {s}"),
            _ => positional.push(PathBuf::from(a)),
        }
    }
    let [map, tracks] = <[PathBuf; 2]>::try_from(positional)
        .map_err(|_| anyhow::anyhow!("usage: replay_places MAP.yaml TRACKS.csv [options]"))?;
    if !(o.min_sep.is_finite() && o.min_sep >= 0.0) {
        bail!("--min-sep {} is invalid", o.min_sep);
    }
    o.map = map;
    o.tracks = tracks;
    Ok(o)
}

fn run() -> Result<()> {
    let o = parse_args()?;
    let map = load_map(&o.map)?;
    let grid = &map.grid;
    let points = read_tracks(&o.tracks)?;
    let space = PlanningSpace::new(grid, o.robot_radius)?;
    let g = *space.geometry();

    // The tracks check.
    let (mut free, mut passable, mut off) = (0usize, 0usize, 0usize);
    for p in &points {
        let q = Point::new(p.x, p.y);
        if g.index_of(q).is_none() {
            off += 1;
        } else {
            free += usize::from(grid.at(q) == Occupancy::Free);
            passable += usize::from(space.is_passable_at(q));
        }
    }
    let n = points.len() as f64;
    eprintln!(
        "tracks {} on map {}: {} points; {:.1} % on free cells, {:.1} % in the planning space \
         (robot radius {} m), {:.1} % off the map",
        o.tracks.display(),
        o.map.display(),
        points.len(),
        100.0 * free as f64 / n,
        100.0 * passable as f64 / n,
        o.robot_radius,
        100.0 * off as f64 / n
    );
    if (free as f64) < 0.9 * n {
        bail!(
            "{}: only {:.1} % of the track points are on free cells of {} (another frame?)",
            o.tracks.display(),
            100.0 * free as f64 / n,
            o.map.display()
        );
    }

    // The largest region of the planning space.
    let sizes = space.region_sizes();
    let Some(largest) = (0..sizes.len()).max_by_key(|&k| (sizes[k], std::cmp::Reverse(k))) else {
        bail!("{}: the planning space is empty", o.map.display());
    };
    let label = largest as u32;
    let in_main = |q: Point| {
        g.index_of(q)
            .is_some_and(|c| space.is_passable(c) && space.component(c) == label)
    };

    let mut chosen: Vec<(String, Point)> = Vec::new();
    let far = |q: Point, chosen: &[(String, Point)]| {
        chosen.iter().all(|(_, c)| c.distance(q) >= o.min_sep)
    };

    // 1. The busiest 1 m cells.
    let mut cells: HashMap<(i64, i64), CellSum> = HashMap::new();
    for p in &points {
        let e = cells
            .entry((p.y.floor() as i64, p.x.floor() as i64))
            .or_default();
        e.0 += 1;
        e.1 += p.x;
        e.2 += p.y;
    }
    let mut ranked: Vec<((i64, i64), CellSum)> = cells.into_iter().collect();
    ranked.sort_by(|a, b| b.1.0.cmp(&a.1.0).then(a.0.cmp(&b.0)));
    for ((row, col), (count, sx, sy)) in &ranked {
        if chosen.len() == o.busy {
            break;
        }
        let c = *count as f64;
        let q = Point::new(round2(sx / c), round2(sy / c));
        if in_main(q) && far(q, &chosen) {
            eprintln!(
                "busy{}: cell x {col}…{} m, y {row}…{} m with {count} track points, at their mean ({}, {})",
                chosen.len() + 1,
                col + 1,
                row + 1,
                q.x,
                q.y
            );
            chosen.push((format!("busy{}", chosen.len() + 1), q));
        }
    }
    if chosen.len() < o.busy {
        eprintln!(
            "warning: only {} busy cells in the planning space at least {} m apart",
            chosen.len(),
            o.min_sep
        );
    }

    // 2. Random points of the planning space.
    let mut rng = ChaCha8Rng::seed_from_u64(o.seed);
    let (lo, hi) = g.world_bounds();
    let mut picked = 0;
    for _ in 0..100_000 {
        if picked == o.random {
            break;
        }
        let q = Point::new(
            round2(rng.random_range(lo.x..hi.x)),
            round2(rng.random_range(lo.y..hi.y)),
        );
        if in_main(q) && far(q, &chosen) {
            picked += 1;
            eprintln!("rand{picked}: ({}, {}) (seed {})", q.x, q.y, o.seed);
            chosen.push((format!("rand{picked}"), q));
        }
    }
    if picked < o.random {
        eprintln!("warning: only {picked} random places found");
    }
    if let Some(file) = &o.model {
        let observed = report_found(file, &chosen)?;
        if let Some(csv) = &o.found_csv {
            let mut text = String::from("place,observed\n");
            for ((name, _), seen) in chosen.iter().zip(&observed) {
                let _ = writeln!(text, "{name},{}", u8::from(*seen));
            }
            std::fs::write(csv, text)
                .with_context(|| format!("{}: cannot write", csv.display()))?;
        }
    } else if o.found_csv.is_some() {
        bail!("--found-csv needs --model");
    }
    for (name, q) in &chosen {
        println!("{name}={},{}", q.x, q.y);
    }
    Ok(())
}

/// Reports the found-person layer's waiting posterior at each place; whether each place's cell
/// is observed for waiting in every bin.
fn report_found(file: &std::path::Path, chosen: &[(String, Point)]) -> Result<Vec<bool>> {
    let (model, _) = person_search_io::model_file::read_model(file)?;
    let Some(layer) = model.found() else {
        eprintln!("warning: {} has no found-person layer", file.display());
        return Ok(vec![false; chosen.len()]);
    };
    let mut seen = Vec::with_capacity(chosen.len());
    let tau = layer.params().confirm_time;
    let mg = *model.geometry();
    let mut unobserved = 0;
    for (name, q) in chosen {
        let Some(cell) = mg.index_of(*q) else {
            eprintln!(
                "warning: {name} ({}, {}) is outside the model grid",
                q.x, q.y
            );
            unobserved += 1;
            continue;
        };
        let (i, j) = mg.coords(cell);
        seen.push((0..layer.bins()).all(|b| layer.wait(cell, b).observed));
        for bin in 0..layer.bins() {
            let w = layer.wait(cell, bin);
            let c = layer.at(cell, bin);
            eprintln!(
                "{name}: found layer cell ({i}, {j}) bin {bin}: waiting exposure {:.0} s, {} arrivals, \
                 p0 {:.3}, rate {:.4}/s, P(found by τ + 60 s) {:.3}, {}",
                w.exposure,
                c.wait_n,
                w.present,
                w.rate(),
                1.0 - w.survival(tau + 60.0, tau),
                if w.observed {
                    "observed"
                } else {
                    unobserved += 1;
                    "NOT observed for waiting"
                }
            );
        }
    }
    if unobserved > 0 {
        eprintln!(
            "warning: {unobserved} place-bins in cells the found layer did not observe for waiting \
             (of {} cells observed in bin 0)",
            layer.observed_count(0)
        );
    }
    Ok(seen)
}

fn round2(v: f64) -> f64 {
    (v * 100.0).round() / 100.0 + 0.0
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}
