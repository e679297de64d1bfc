//! A* and Dijkstra on the largest real map (ATC, 2800 × 1200 cells at 0.05 m).
//!
//! `cargo bench -p person-search-core --bench planning`. The data directory is
//! `$PERSON_SEARCH_DATA` or `../shared/data`; without the ATC map there the benchmark runs on a
//! synthetic map of the same size (a warehouse of shelves) and says so
//! (`PERSON_SEARCH_DATA=/nonexistent cargo bench … --bench planning` to try it).

use std::path::PathBuf;
use std::sync::LazyLock;

use person_search_core::grid::{GridGeometry, Occupancy, OccupancyGrid, Point};
use person_search_core::planning::{AStar, DistanceField, PlanningSpace};

struct Case {
    space: PlanningSpace,
    start: Point,
    goal: Point,
    /// Path length in metres, checked on every run.
    length: f64,
}

fn synthetic() -> OccupancyGrid {
    let g = GridGeometry::new(2800, 1200, 0.05, [-60.0, -40.0, 0.0]).unwrap();
    let mut cells = vec![Occupancy::Free; g.len()];
    // Rows of shelves 1 m thick every 4 m, with gaps, so paths must weave.
    for j in 0..1200 {
        for i in 0..2800 {
            let (x, y) = (i / 20, j / 20);
            if (x % 4 == 2 && y % 10 != 0) || (y % 8 == 4 && x % 12 == 6) {
                cells[g.index(i, j)] = Occupancy::Occupied;
            }
        }
    }
    OccupancyGrid::from_cells(g, cells).unwrap()
}

static CASE: LazyLock<Case> = LazyLock::new(|| {
    let data = std::env::var_os("PERSON_SEARCH_DATA").map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"),
        PathBuf::from,
    );
    let atc = data.join("atc_copa_map/atc_map_pgm.yaml");
    let (grid, start, goal) = if atc.exists() {
        let m = person_search_io::map::load_map(&atc).unwrap();
        (m.grid, Point::new(-40.0, -30.0), Point::new(50.0, 10.0))
    } else {
        eprintln!(
            "ATC map not found at {}: using a synthetic map of the same size",
            atc.display()
        );
        (
            synthetic(),
            Point::new(-55.0, -35.0),
            Point::new(75.0, 15.0),
        )
    };
    let space = PlanningSpace::new(&grid, 0.3).unwrap();
    let length = AStar::new(grid.geometry().len())
        .between(&space, start, goal, 1.0)
        .unwrap()
        .length;
    Case {
        space,
        start,
        goal,
        length,
    }
});

fn main() {
    LazyLock::force(&CASE);
    divan::main();
}

#[divan::bench(sample_count = 20)]
fn astar_across_the_map(bencher: divan::Bencher) {
    let c = &*CASE;
    let mut astar = AStar::new(c.space.geometry().len());
    bencher.bench_local(|| {
        let p = astar.between(&c.space, c.start, c.goal, 1.0).unwrap();
        assert!((p.length - c.length).abs() < 1e-9);
        p.grid.cells.len()
    });
}

#[divan::bench(sample_count = 10)]
fn full_distance_field(bencher: divan::Bencher) {
    let c = &*CASE;
    let src = c.space.snap("start", c.start, 1.0, None).unwrap().cell;
    // The goal fitted to the space as A* fits it (on the synthetic map it lies in a shelf).
    let region = c.space.component(src);
    let goal = c
        .space
        .snap("goal", c.goal, 1.0, Some(region))
        .unwrap()
        .cell;
    bencher.bench_local(|| {
        let f = DistanceField::compute(&c.space, src);
        let d = f.distance_m(goal).unwrap();
        assert!((d - c.length).abs() < 0.2, "field {d} vs A* {}", c.length);
        d
    });
}

/// The field a plan uses: up to `max_distance` = 40 m from the source (the rest is settled
/// lazily, only if asked for). Checked against the full field on every cell it settled.
#[divan::bench(sample_count = 20)]
fn distance_field_within_40m(bencher: divan::Bencher) {
    let c = &*CASE;
    let src = c.space.snap("start", c.start, 1.0, None).unwrap().cell;
    let full = DistanceField::compute(&c.space, src);
    let bounded = DistanceField::compute_within(&c.space, src, 40.0);
    let mut settled = 0;
    for k in 0..c.space.geometry().len() {
        if let Some(d) = bounded.distance_within_m(k) {
            assert_eq!(Some(d), full.distance_m(k));
            settled += 1;
        } else if let Some(d) = full.distance_m(k) {
            assert!(d > 40.0, "cell {k} at {d} m not settled");
        }
    }
    bencher.bench_local(|| {
        let f = DistanceField::compute_within(&c.space, src, 40.0);
        assert!(!f.is_complete() || settled == c.space.passable_count());
        f.source()
    });
}

#[divan::bench(sample_count = 10)]
fn planning_space_from_map(bencher: divan::Bencher) {
    let c = &*CASE;
    // Rebuild from the passable mask's map: inflation (EDT) and region labelling.
    let g = *c.space.geometry();
    let cells: Vec<Occupancy> = c
        .space
        .passable()
        .iter()
        .map(|&p| {
            if p {
                Occupancy::Free
            } else {
                Occupancy::Occupied
            }
        })
        .collect();
    let grid = OccupancyGrid::from_cells(g, cells).unwrap();
    bencher.bench_local(|| PlanningSpace::new(&grid, 0.3).unwrap().passable_count());
}
