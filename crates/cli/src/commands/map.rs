//! `person-search map info`.

use anyhow::{Result, bail};
use person_search_core::grid::OccupancyCounts;
use person_search_core::planning::PlanningSpace;
use person_search_io::map::{MapMode, load_map};
use serde::Serialize;

use crate::args::MapInfoArgs;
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
        print!("{}", json_text(&info)?);
        return Ok(());
    }
    let n = (g.width() * g.height()) as f64;
    let pct = |c: usize| 100.0 * c as f64 / n;
    let c = info.cells;
    println!("map:        {}", info.map);
    println!(
        "image:      {} (mode {:?}, negate {}, free < {}, occupied > {})",
        info.image,
        info.mode,
        u8::from(info.negate),
        info.free_thresh,
        info.occupied_thresh
    );
    println!(
        "size:       {} x {} cells at {} m = {:.2} m x {:.2} m",
        info.width, info.height, info.resolution, info.width_m, info.height_m
    );
    println!(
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
    println!(
        "cells:      free {} ({:.1} %), occupied {} ({:.1} %), unknown {} ({:.1} %)",
        c.free,
        pct(c.free),
        c.occupied,
        pct(c.occupied),
        c.unknown,
        pct(c.unknown)
    );
    println!("free area:  {:.1} m²", info.free_area_m2);
    let p = &info.planning;
    println!(
        "planning:   robot radius {} m: {} passable cells = {:.1} m² in {} regions (largest {:.1} m²)",
        p.robot_radius, p.passable_cells, p.passable_area_m2, p.regions, p.largest_region_area_m2
    );
    Ok(())
}
