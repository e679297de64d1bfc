//! Path planning: A* against Dijkstra on random grids, path validity, snapping and errors.

use person_search_core::grid::{GridGeometry, Occupancy, OccupancyGrid, Point};
use person_search_core::planning::{
    AStar, DIAGONAL, DistanceField, GridPath, PlanError, PlanningSpace, STRAIGHT,
};
use proptest::prelude::*;

/// Checks that a grid path is a chain of legal moves over passable cells and that its cost is
/// the sum of its steps.
fn check_path(space: &PlanningSpace, path: &GridPath) {
    let g = space.geometry();
    let mut cost = 0u32;
    for w in path.cells.windows(2) {
        let (a, b) = (w[0], w[1]);
        assert!(space.is_passable(a) && space.is_passable(b));
        let (ai, aj) = g.coords(a);
        let (bi, bj) = g.coords(b);
        let (di, dj) = (ai.abs_diff(bi), aj.abs_diff(bj));
        assert!(
            di <= 1 && dj <= 1 && di + dj > 0,
            "cells {a} and {b} are not neighbours"
        );
        if di == 1 && dj == 1 {
            // No corner cutting: both orthogonal cells are passable.
            assert!(space.is_passable(g.index(ai, bj)) && space.is_passable(g.index(bi, aj)));
            cost += DIAGONAL;
        } else {
            cost += STRAIGHT;
        }
    }
    assert_eq!(cost, path.cost);
}

fn random_space(w: usize, h: usize, density: f64, seed: u64) -> PlanningSpace {
    // A small deterministic generator, so the property test's cases are reproducible.
    let mut x = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut next = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64
    };
    let g = GridGeometry::new(w, h, 0.1, [0.0; 3]).unwrap();
    let mask = (0..w * h).map(|_| next() >= density).collect();
    PlanningSpace::from_passable(g, mask)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn astar_equals_dijkstra_on_random_grids(
        w in 5usize..40, h in 5usize..40, density in 0.0f64..0.45, seed in any::<u64>(),
        s in any::<prop::sample::Index>(), t in any::<prop::sample::Index>(),
    ) {
        let space = random_space(w, h, density, seed);
        let free: Vec<usize> = (0..w * h).filter(|&k| space.is_passable(k)).collect();
        prop_assume!(!free.is_empty());
        let start = free[s.index(free.len())];
        let goal = free[t.index(free.len())];
        let field = DistanceField::compute(&space, start);
        let mut astar = AStar::new(w * h);
        if let Some(path) = astar.search(&space, start, goal) {
            prop_assert_eq!(Some(path.cost), field.cost(goal));
            prop_assert_eq!(path.cells[0], start);
            prop_assert_eq!(*path.cells.last().unwrap(), goal);
            check_path(&space, &path);
            let back = field.path_to_source(&space, goal).unwrap();
            prop_assert_eq!(back.cost, path.cost);
            check_path(&space, &back);
        } else {
            prop_assert_eq!(field.cost(goal), None);
            prop_assert!(!space.connected(start, goal));
        }
        // Every reached cell of the field is in the start's region, and vice versa.
        for k in 0..w * h {
            prop_assert_eq!(field.cost(k).is_some(), space.connected(start, k));
        }
    }
}

#[test]
fn reused_astar_buffers_give_the_same_answers() {
    let space = random_space(60, 50, 0.3, 7);
    let free: Vec<usize> = (0..3000).filter(|&k| space.is_passable(k)).collect();
    let mut shared = AStar::new(3000);
    for pair in free.chunks(2).take(200) {
        if let [a, b] = *pair {
            let fresh = AStar::new(3000).search(&space, a, b);
            assert_eq!(shared.search(&space, a, b), fresh);
        }
    }
}

fn room_with_wall() -> OccupancyGrid {
    // 10 m × 5 m at 0.1 m; a wall at x ∈ [4.9, 5.1) from y = 0 to 4 m (a 1 m gap at the top),
    // and an unknown block.
    let g = GridGeometry::new(100, 50, 0.1, [0.0; 3]).unwrap();
    let mut cells = vec![Occupancy::Free; 5000];
    for j in 0..40 {
        for i in 49..51 {
            cells[g.index(i, j)] = Occupancy::Occupied;
        }
    }
    for j in 10..15 {
        for i in 10..15 {
            cells[g.index(i, j)] = Occupancy::Unknown;
        }
    }
    OccupancyGrid::from_cells(g, cells).unwrap()
}

#[test]
fn inflation_blocks_cells_near_obstacles_and_unknown() {
    let grid = room_with_wall();
    let space = PlanningSpace::new(&grid, 0.3).unwrap();
    let g = grid.geometry();
    // Wall cells and cells within 0.3 m of them are blocked; 0.4 m away is passable.
    assert!(!space.is_passable_at(Point::new(5.0, 1.0)));
    assert!(!space.is_passable_at(Point::new(4.65, 1.05)));
    assert!(space.is_passable_at(Point::new(4.45, 1.05)));
    // Unknown space is inflated as well.
    assert!(!space.is_passable_at(Point::new(0.95, 1.25)));
    assert!(!space.is_passable_at(Point::new(1.75, 1.25)));
    assert!(space.is_passable_at(Point::new(1.95, 1.25)));
    // The outer ring is never passable.
    assert!(!space.is_passable(g.index(0, 25)));
    // Zero radius: every free cell but the outer ring (98 × 48 interior cells, minus the 39 × 2
    // interior wall cells and the 5 × 5 unknown block).
    let bare = PlanningSpace::new(&grid, 0.0).unwrap();
    assert_eq!(bare.passable_count(), 98 * 48 - 78 - 25);
    assert!(matches!(
        PlanningSpace::new(&grid, -1.0),
        Err(PlanError::BadRadius(_))
    ));
}

#[test]
fn path_goes_through_the_gap_and_never_crosses_blocked_cells() {
    let grid = room_with_wall();
    let space = PlanningSpace::new(&grid, 0.3).unwrap();
    let mut astar = AStar::new(grid.geometry().len());
    let p = astar
        .between(&space, Point::new(2.0, 1.0), Point::new(8.0, 1.0), 0.5)
        .unwrap();
    check_path(&space, &p.grid);
    // Up to the gap (y ≥ 4.3 m with inflation) and back down: about 2 × √(2.6² + 3.35²) m,
    // far longer than the 6 m straight line.
    assert!(p.length > 9.0 && p.length < 10.0, "length {}", p.length);
    assert!(p.points.iter().any(|q| q.y > 4.2));
    let field = DistanceField::compute(&space, p.grid.cells[0]);
    assert!((field.distance_at(Point::new(8.0, 1.0)).unwrap() - p.length).abs() < 1e-9);
}

#[test]
fn start_in_obstacle_is_snapped_or_refused() {
    let grid = room_with_wall();
    let space = PlanningSpace::new(&grid, 0.3).unwrap();
    let mut astar = AStar::new(grid.geometry().len());
    // Inside the wall's inflation (cell centre 4.65 m is 0.3 m from the wall cell centre 4.95 m):
    // moved to the nearest passable cell and said so.
    let p = astar
        .between(&space, Point::new(4.68, 1.03), Point::new(2.03, 1.03), 0.5)
        .unwrap();
    assert!(p.start_moved > 0.0 && p.start_moved <= 0.5);
    assert_eq!(p.goal_moved, 0.0);
    // In the middle of the wall with a tiny snap limit: refused, naming the point.
    let err = astar
        .between(&space, Point::new(5.0, 1.0), Point::new(2.0, 1.0), 0.05)
        .unwrap_err();
    assert!(matches!(err, PlanError::NotFree { .. }));
    assert!(err.to_string().contains("start (5.000, 1.000)"), "{err}");
    // Outside the map.
    let err = astar
        .between(&space, Point::new(2.0, 1.0), Point::new(20.0, 1.0), 0.5)
        .unwrap_err();
    assert!(matches!(err, PlanError::OutsideMap { .. }), "{err}");
}

#[test]
fn unreachable_goal_is_an_error() {
    // Close the gap: two separate rooms.
    let mut grid = room_with_wall();
    let g = *grid.geometry();
    let mut cells = grid.cells().to_vec();
    for j in 40..50 {
        for i in 49..51 {
            cells[g.index(i, j)] = Occupancy::Occupied;
        }
    }
    grid = OccupancyGrid::from_cells(g, cells).unwrap();
    let space = PlanningSpace::new(&grid, 0.3).unwrap();
    let mut astar = AStar::new(g.len());
    let err = astar
        .between(&space, Point::new(2.0, 1.0), Point::new(8.0, 1.0), 0.5)
        .unwrap_err();
    assert!(matches!(err, PlanError::Unreachable { .. }), "{err}");
    assert!(err.to_string().contains("separate free regions"));
    assert_eq!(space.region_sizes().len(), 2);
}

#[test]
fn rotated_map_paths_have_the_same_length() {
    // The same room, rotated by 30° about a shifted origin: lengths are frame-independent.
    let base = room_with_wall();
    let yaw = 30f64.to_radians();
    let g2 = GridGeometry::new(100, 50, 0.1, [3.0, -2.0, yaw]).unwrap();
    let rotated = OccupancyGrid::from_cells(g2, base.cells().to_vec()).unwrap();
    let s1 = PlanningSpace::new(&base, 0.3).unwrap();
    let s2 = PlanningSpace::new(&rotated, 0.3).unwrap();
    let map = |p: Point| g2.grid_to_world(p.x / 0.1, p.y / 0.1);
    // Points inside cells, not on cell boundaries (where rounding could pick either side).
    let (a, b) = (Point::new(2.03, 1.03), Point::new(8.03, 1.03));
    let p1 = AStar::new(5000).between(&s1, a, b, 0.5).unwrap();
    let p2 = AStar::new(5000).between(&s2, map(a), map(b), 0.5).unwrap();
    assert_eq!(p1.grid, p2.grid);
    assert!((p1.length - p2.length).abs() < 1e-12);
    // World points of the rotated path are the rotated points of the first.
    for (q1, q2) in p1.points.iter().zip(&p2.points) {
        assert!(map(*q1).distance(*q2) < 1e-9);
    }
}
