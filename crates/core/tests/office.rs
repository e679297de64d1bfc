//! Fixtures shared by the planner tests of `person-search-core` and `person-search-sim`: the
//! synthetic 50 m × 25 m office and random rate fields. `crates/sim/tests/tests.rs` includes
//! this file by path, since integration tests of different crates cannot share modules.

use person_search_core::grid::{GridGeometry, Occupancy, OccupancyGrid, Point};
use person_search_core::model::RateField;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A 50 m × 25 m floor at `res` m per cell: outer walls, a corridor along y = 12.5 with rooms
/// above and below, doors 1.2 m wide.
pub fn office(res: f64) -> OccupancyGrid {
    let w = (50.0 / res).round() as usize;
    let h = (25.0 / res).round() as usize;
    let g = GridGeometry::new(w, h, res, [0.0, 0.0, 0.0]).unwrap();
    let mut cells = vec![Occupancy::Free; w * h];
    let wall = |x0: f64, y0: f64, x1: f64, y1: f64, cells: &mut Vec<Occupancy>| {
        for j in 0..h {
            for i in 0..w {
                let c = g.cell_centre(i, j);
                if c.x >= x0 && c.x <= x1 && c.y >= y0 && c.y <= y1 {
                    cells[g.index(i, j)] = Occupancy::Occupied;
                }
            }
        }
    };
    // Outer walls.
    wall(0.0, 0.0, 50.0, 0.2, &mut cells);
    wall(0.0, 24.8, 50.0, 25.0, &mut cells);
    wall(0.0, 0.0, 0.2, 25.0, &mut cells);
    wall(49.8, 0.0, 50.0, 25.0, &mut cells);
    // Corridor walls at y = 10 and y = 15 with doors, and room dividers every 10 m.
    for x0 in [0.0, 10.0, 20.0, 30.0, 40.0] {
        wall(x0, 9.9, x0 + 4.0, 10.1, &mut cells);
        wall(x0 + 5.2, 9.9, x0 + 10.0, 10.1, &mut cells);
        wall(x0, 14.9, x0 + 6.0, 15.1, &mut cells);
        wall(x0 + 7.2, 14.9, x0 + 10.0, 15.1, &mut cells);
        if x0 > 0.0 {
            wall(x0 - 0.1, 0.0, x0 + 0.1, 10.0, &mut cells);
            wall(x0 - 0.1, 15.0, x0 + 0.1, 25.0, &mut cells);
        }
    }
    OccupancyGrid::from_cells(g, cells).unwrap()
}

/// A rate field over the office (1 m cells): a background and a few hot spots, random.
pub fn rates(seed: u64) -> RateField {
    let g = GridGeometry::new(50, 25, 1.0, [0.0, 0.0, 0.0]).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let spots: Vec<(Point, f64)> = (0..4)
        .map(|_| {
            (
                Point::new(rng.random_range(2.0..48.0), rng.random_range(2.0..23.0)),
                rng.random_range(0.002..0.02),
            )
        })
        .collect();
    let mut r = vec![0.0; g.len()];
    for (k, v) in r.iter_mut().enumerate() {
        let c = g.index_centre(k);
        // 10 % of cells unobserved (rate 0 = not admissible).
        if rng.random::<f64>() < 0.1 {
            continue;
        }
        *v = 2e-4
            + spots
                .iter()
                .map(|(p, a)| a * (-c.distance_sq(*p) / 8.0).exp())
                .sum::<f64>();
    }
    RateField::new(g, 9, r)
}
