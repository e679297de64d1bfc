//! `person-search map info` and `map from-tracks`.

use anyhow::{Context, Result, bail};
use person_search_core::grid::{
    GridGeometry, MAX_GRID_SIDE, Occupancy, OccupancyCounts, OccupancyGrid,
};
use person_search_core::planning::PlanningSpace;
use person_search_io::map::{MapMode, load_map, write_map_yaml};
use serde::Serialize;

use crate::args::{MapFromTracksArgs, MapInfoArgs};
use crate::output::json_text;

#[derive(Serialize)]
struct Planning {
    robot_radius: f64,
    passable_cells: usize,
    passable_area_m2: f64,
    regions: usize,
    largest_region_area_m2: f64,
}

#[derive(Serialize)]
struct MapInfo {
    schema: &'static str,
    map: String,
    image: String,
    width: usize,
    height: usize,
    resolution: f64,
    origin: [f64; 3],
    width_m: f64,
    height_m: f64,
    mode: MapMode,
    negate: bool,
    occupied_thresh: f64,
    free_thresh: f64,
    cells: OccupancyCounts,
    free_area_m2: f64,
    planning: Planning,
}

/// Prints the map's facts.
pub fn info(a: &MapInfoArgs) -> Result<()> {
    if !(a.robot_radius.is_finite() && a.robot_radius >= 0.0) {
        bail!(
            "--robot-radius {} is invalid (expected a number of metres >= 0)",
            a.robot_radius
        );
    }
    let loaded = load_map(&a.map)?;
    let g = *loaded.grid.geometry();
    let space = PlanningSpace::new(&loaded.grid, a.robot_radius)?;
    let sizes = space.region_sizes();
    let cell_area = g.cell_area();
    let info = MapInfo {
        schema: "person-search/map-info/1",
        map: loaded.meta.yaml.display().to_string(),
        image: loaded.meta.image.display().to_string(),
        width: g.width(),
        height: g.height(),
        resolution: g.resolution(),
        origin: g.origin(),
        width_m: g.width_m(),
        height_m: g.height_m(),
        mode: loaded.meta.mode,
        negate: loaded.meta.negate,
        occupied_thresh: loaded.meta.occupied_thresh,
        free_thresh: loaded.meta.free_thresh,
        cells: loaded.grid.counts(),
        free_area_m2: loaded.grid.free_area_m2(),
        planning: Planning {
            robot_radius: a.robot_radius,
            passable_cells: space.passable_count(),
            passable_area_m2: space.passable_count() as f64 * cell_area,
            regions: sizes.len(),
            largest_region_area_m2: sizes.iter().copied().max().unwrap_or(0) as f64 * cell_area,
        },
    };
    if a.json {
        crate::out!("{}", json_text(&info)?);
        return Ok(());
    }
    let n = (g.width() * g.height()) as f64;
    let pct = |c: usize| 100.0 * c as f64 / n;
    let c = info.cells;
    crate::outln!("map:        {}", info.map);
    crate::outln!(
        "image:      {} (mode {:?}, negate {}, free < {}, occupied > {})",
        info.image,
        info.mode,
        u8::from(info.negate),
        info.free_thresh,
        info.occupied_thresh
    );
    crate::outln!(
        "size:       {} x {} cells at {} m = {:.2} m x {:.2} m",
        info.width,
        info.height,
        info.resolution,
        info.width_m,
        info.height_m
    );
    crate::outln!(
        "origin:     [{}, {}, {}]{}",
        info.origin[0],
        info.origin[1],
        info.origin[2],
        if info.origin[2] == 0.0 {
            ""
        } else {
            " (rotated)"
        }
    );
    crate::outln!(
        "cells:      free {} ({:.1} %), occupied {} ({:.1} %), unknown {} ({:.1} %)",
        c.free,
        pct(c.free),
        c.occupied,
        pct(c.occupied),
        c.unknown,
        pct(c.unknown)
    );
    crate::outln!("free area:  {:.1} m²", info.free_area_m2);
    let p = &info.planning;
    crate::outln!(
        "planning:   robot radius {} m: {} passable cells = {:.1} m² in {} regions (largest {:.1} m²)",
        p.robot_radius,
        p.passable_cells,
        p.passable_area_m2,
        p.regions,
        p.largest_region_area_m2
    );
    Ok(())
}

/// Slack, in cells, by which a bound is pushed outwards so that rounding never puts a point of
/// the box on the border ring.
const CELL_SLACK: f64 = 1e-6;

/// The cell range `[first, end)` (indices of `cell`-sized cells from 0) of a map over
/// `[lo − margin, hi + margin]` with one more cell on each side for the border ring, or `None`
/// when it has more than [`MAX_GRID_SIDE`] cells (or does not fit in numbers at all).
fn cell_range(lo: f64, hi: f64, cell: f64, margin: f64) -> Option<(i64, usize)> {
    let first = ((lo - margin) / cell - CELL_SLACK).floor() - 1.0;
    let end = ((hi + margin) / cell + CELL_SLACK).floor() + 2.0;
    let n = end - first;
    // NaN comes from infinite bounds.
    if n.is_nan() || n > MAX_GRID_SIDE as f64 || !first.is_finite() || first.abs() > 1e15 {
        return None;
    }
    Some((first as i64, n as usize))
}

/// `index · cell` without the binary noise of the product (`-74 · 0.1` is written `-7.4`, not
/// `-7.4000000000000004`), and never `-0`.
fn cell_multiple(index: i64, cell: f64) -> f64 {
    let v = index as f64 * cell;
    let rounded = (v * 1e9).round() / 1e9;
    (if (rounded - v).abs() <= 1e-9 {
        rounded
    } else {
        v
    }) + 0.0
}

/// Writes a map for a track dataset without one: every cell over the tracks' bounding box plus
/// the margin is free, and a ring of one occupied cell surrounds it.
pub fn from_tracks(a: &MapFromTracksArgs) -> Result<()> {
    if !(a.cell.is_finite() && a.cell > 0.0) {
        bail!(
            "--cell {} is invalid (expected a positive number of metres)",
            a.cell
        );
    }
    if !(a.margin.is_finite() && a.margin >= 0.0) {
        bail!(
            "--margin {} is invalid (expected a number of metres >= 0)",
            a.margin
        );
    }
    if a.out.is_dir() {
        bail!(
            "--out {}: is a folder (expected the map YAML file to write)",
            a.out.display()
        );
    }
    if a.out.file_stem().is_none_or(std::ffi::OsStr::is_empty) {
        bail!(
            "--out {}: not a file name (expected the map YAML file to write)",
            a.out.display()
        );
    }
    let image = a.out.with_extension("pgm");
    if image == a.out {
        bail!(
            "--out {}: the map's image is written beside the YAML as STEM.pgm, so the YAML's \
             name cannot end in .pgm (expected e.g. map.yaml)",
            a.out.display()
        );
    }
    for (flag, out) in [
        ("--out", a.out.as_path()),
        ("--out's image", image.as_path()),
    ] {
        crate::shared::paths::check_out_is_not_input(flag, out, &[("TRACKS", &a.tracks)])?;
    }
    let points = crate::shared::logs::read_tracks(&a.tracks, a.track_columns.as_deref())?;
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    let mut tracks: Vec<u64> = Vec::new();
    for p in &points {
        x0 = x0.min(p.x);
        x1 = x1.max(p.x);
        y0 = y0.min(p.y);
        y1 = y1.max(p.y);
        tracks.push(p.track);
    }
    tracks.sort_unstable();
    tracks.dedup();
    let too_large = || {
        anyhow::anyhow!(
            "{}: the tracks' box x {x0} … {x1}, y {y0} … {y1} m plus --margin {} m at --cell {} m \
             needs more than {MAX_GRID_SIDE} cells a side (use a larger --cell or a smaller --margin)",
            a.tracks.display(),
            a.margin,
            a.cell
        )
    };
    let (i0, w) = cell_range(x0, x1, a.cell, a.margin).ok_or_else(too_large)?;
    let (j0, h) = cell_range(y0, y1, a.cell, a.margin).ok_or_else(too_large)?;
    let origin = [cell_multiple(i0, a.cell), cell_multiple(j0, a.cell), 0.0];
    let g = GridGeometry::new(w, h, a.cell, origin)
        .with_context(|| format!("--cell {}: cannot make the grid", a.cell))?;
    let cells = (0..g.len())
        .map(|k| {
            let (i, j) = g.coords(k);
            if i == 0 || j == 0 || i + 1 == w || j + 1 == h {
                Occupancy::Occupied
            } else {
                Occupancy::Free
            }
        })
        .collect();
    let grid = OccupancyGrid::from_cells(g, cells)?;
    if let Some(dir) = a.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        person_search_io::atomic::create_dir(dir)?;
    }
    write_map_yaml(&a.out, &grid)?;
    crate::outln!(
        "wrote {} (+ {}): {w} x {h} cells at {} m = {:.2} m x {:.2} m, origin [{}, {}, 0]",
        a.out.display(),
        a.out.with_extension("pgm").display(),
        a.cell,
        g.width_m(),
        g.height_m(),
        origin[0],
        origin[1]
    );
    crate::outln!(
        "tracks:     {} points of {} tracks in x {x0:.2} … {x1:.2} m, y {y0:.2} … {y1:.2} m; \
         free over that box plus {} m, occupied border ring of one cell",
        points.len(),
        tracks.len(),
        a.margin
    );
    Ok(())
}
