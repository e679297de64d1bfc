//! One complete plan on a 50 m × 25 m floor at 0.05 m (1000 × 500 cells), n = 6 and n = 10.
//!
//! `cargo bench -p person-search-core --bench planner`.

use std::sync::LazyLock;

use person_search_core::grid::{GridGeometry, Occupancy, OccupancyGrid, Point};
use person_search_core::model::RateField;
use person_search_core::planner::{HelpContext, PlannerParams, Strategy};
use person_search_core::planning::PlanningSpace;

fn office(res: f64) -> OccupancyGrid {
    let w = (50.0 / res).round() as usize;
    let h = (25.0 / res).round() as usize;
    let g = GridGeometry::new(w, h, res, [0.0, 0.0, 0.0]).unwrap();
    let mut cells = vec![Occupancy::Free; w * h];
    let mut wall = |x0: f64, y0: f64, x1: f64, y1: f64| {
        for j in 0..h {
            for i in 0..w {
                let c = g.cell_centre(i, j);
                if c.x >= x0 && c.x <= x1 && c.y >= y0 && c.y <= y1 {
                    cells[g.index(i, j)] = Occupancy::Occupied;
                }
            }
        }
    };
    wall(0.0, 0.0, 50.0, 0.2);
    wall(0.0, 24.8, 50.0, 25.0);
    wall(0.0, 0.0, 0.2, 25.0);
    wall(49.8, 0.0, 50.0, 25.0);
    for x0 in [0.0, 10.0, 20.0, 30.0, 40.0] {
        wall(x0, 9.9, x0 + 4.0, 10.1);
        wall(x0 + 5.2, 9.9, x0 + 10.0, 10.1);
        wall(x0, 14.9, x0 + 6.0, 15.1);
        wall(x0 + 7.2, 14.9, x0 + 10.0, 15.1);
        if x0 > 0.0 {
            wall(x0 - 0.1, 0.0, x0 + 0.1, 10.0);
            wall(x0 - 0.1, 15.0, x0 + 0.1, 25.0);
        }
    }
    OccupancyGrid::from_cells(g, cells).unwrap()
}

fn rates() -> RateField {
    let g = GridGeometry::new(50, 25, 1.0, [0.0, 0.0, 0.0]).unwrap();
    let spots = [
        (Point::new(8.0, 20.0), 0.02),
        (Point::new(33.0, 4.0), 0.01),
        (Point::new(45.0, 12.0), 0.015),
        (Point::new(20.0, 12.5), 0.005),
    ];
    let r = (0..g.len())
        .map(|k| {
            let c = g.index_centre(k);
            2e-4 + spots
                .iter()
                .map(|(p, a)| a * (-c.distance_sq(*p) / 8.0).exp())
                .sum::<f64>()
        })
        .collect();
    RateField::new(g, 9, r)
}

static WORLD: LazyLock<(PlanningSpace, RateField)> =
    LazyLock::new(|| (PlanningSpace::new(&office(0.05), 0.3).unwrap(), rates()));

fn main() {
    divan::main();
}

fn plan(bencher: divan::Bencher, strategy: Strategy, places: usize) {
    let (space, field) = &*WORLD;
    let params = PlannerParams {
        places,
        ..PlannerParams::default()
    };
    bencher.bench_local(|| {
        let ctx = HelpContext::new(space, field, Point::new(25.0, 12.5), &params).unwrap();
        let p = ctx.plan(strategy, 7).unwrap();
        assert_eq!(p.candidates, 2 * 3usize.pow(places as u32) - 1);
        p.candidates
    });
}

#[divan::bench(sample_count = 20)]
fn psbt_n6(bencher: divan::Bencher) {
    plan(bencher, Strategy::Psbt, 6);
}

#[divan::bench(sample_count = 20)]
fn psbt_exact_n6(bencher: divan::Bencher) {
    plan(bencher, Strategy::PsbtExact, 6);
}

#[divan::bench(sample_count = 5)]
fn psbt_n10(bencher: divan::Bencher) {
    plan(bencher, Strategy::Psbt, 10);
}
