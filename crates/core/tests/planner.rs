//! The planner on a synthetic 50 m × 25 m office: the paper's invariants over many help
//! locations and random rate fields.

use person_search_core::grid::{GridGeometry, Occupancy, OccupancyGrid, Point};
use person_search_core::model::RateField;
use person_search_core::planner::candidates::{DtmcAnalyser, ScheduleAnalyser};
use person_search_core::planner::{HelpContext, Plan, PlannerError, PlannerParams, Step, Strategy};
use person_search_core::planning::PlanningSpace;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::office::{office, rates};

fn free_point(space: &PlanningSpace, rng: &mut ChaCha8Rng) -> Point {
    loop {
        let p = Point::new(rng.random_range(0.5..49.5), rng.random_range(0.5..24.5));
        if space.is_passable_at(p) {
            return p;
        }
    }
}

/// Exact (schedule) and DTMC p_s,T(t_max) of a plan's tree.
fn scores(plan: &Plan, params: &PlannerParams) -> (f64, f64) {
    let specs = plan.child_specs();
    let d = DtmcAnalyser::new(&specs, params.actions.t_max);
    let mut ds = d.root();
    let s = ScheduleAnalyser::new(params.actions.steps(), params.actions.dt);
    let mut ss = s.root();
    for c in &specs {
        ds = d.push(&ds, c);
        ss = s.push(&ss, &s.kernel(c));
    }
    (d.score(&ds).p_success, s.score(&ss).p_success)
}

#[test]
fn invariants_over_many_help_locations() {
    let grid = office(0.1);
    let space = PlanningSpace::new(&grid, 0.3).unwrap();
    let params = PlannerParams::default();
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    for case in 0..12u64 {
        let field = rates(case);
        let help = free_point(&space, &mut rng);
        let ctx = HelpContext::new(&space, &field, help, &params).unwrap();
        let psbt = ctx.plan(Strategy::Psbt, case).unwrap();
        let exact = ctx.plan(Strategy::PsbtExact, case).unwrap();
        let w = ctx.plan(Strategy::W, case).unwrap();
        let nw = ctx.plan(Strategy::Nw, case).unwrap();
        let (psbt_dtmc, psbt_exact) = scores(&psbt, &params);
        let (_, exact_exact) = scores(&exact, &params);
        let (w_dtmc, _) = scores(&w, &params);
        // The wait-only tree is a candidate: PSBT never predicts less than W.
        assert!(
            psbt_dtmc >= w_dtmc - 1e-12,
            "case {case}: {psbt_dtmc} < {w_dtmc}"
        );
        // psbt-exact maximises the exact value over the same candidates.
        assert!(exact_exact >= psbt_exact - 1e-12, "case {case}");
        // Same places and order for psbt, psbt-exact and nw.
        assert_eq!(psbt.actions.places, exact.actions.places);
        assert_eq!(psbt.order, nw.order);
        let m = psbt.actions.places.len() - 1;
        assert_eq!(psbt.candidates, 2 * 3usize.pow(m as u32) - 1, "case {case}");
        // Places are reachable, at most 40 m away, at least r apart.
        for (i, p) in psbt.actions.places.iter().enumerate().skip(1) {
            assert!(p.distance <= 40.0 + 1e-9 && p.distance >= 2.0, "{p:?}");
            assert!(space.is_passable_at(p.point));
            for q in &psbt.actions.places[i + 1..] {
                assert!(p.point.distance(q.point) >= 2.0);
            }
        }
        // Every path is collision-free and joins its places.
        for i in 0..=m {
            for j in 0..=m {
                if i != j {
                    let path = psbt.actions.planned_path(i, j);
                    assert!(path.grid.cells.iter().all(|&c| space.is_passable(c)));
                    assert!(path.length > 0.0);
                }
            }
        }
        // The NW tree only searches.
        assert!(
            nw.tree
                .steps
                .iter()
                .all(|s| matches!(s, Step::Search { .. }))
        );
    }
}

#[test]
fn greedy_baselines_go_to_their_maximum() {
    let grid = office(0.1);
    let space = PlanningSpace::new(&grid, 0.3).unwrap();
    let params = PlannerParams::default();
    let field = rates(3);
    let ctx = HelpContext::new(&space, &field, Point::new(25.0, 12.5), &params).unwrap();
    let gm = ctx.plan(Strategy::Gm, 1).unwrap();
    let best = ctx
        .cells()
        .iter()
        .max_by(|a, b| a.rate.total_cmp(&b.rate))
        .unwrap();
    assert_eq!(gm.actions.places[1].point, best.point);
    assert_eq!(
        gm.tree.steps,
        vec![Step::Search { from: 0, to: 1 }, Step::Wait { place: 1 }]
    );
    let gc = ctx.plan(Strategy::Gc, 1).unwrap();
    // GC's place is no farther than GM's.
    assert!(gc.actions.places[1].distance <= gm.actions.places[1].distance + 1e-9);
}

#[test]
fn bad_help_locations_and_empty_models() {
    let grid = office(0.1);
    let space = PlanningSpace::new(&grid, 0.3).unwrap();
    let params = PlannerParams::default();
    let field = rates(1);
    // In the middle of a thick obstacle and outside the map.
    let mut blocked = grid.cells().to_vec();
    let g = *grid.geometry();
    for j in 50..80 {
        for i in 100..130 {
            blocked[g.index(i, j)] = Occupancy::Occupied;
        }
    }
    let grid2 = OccupancyGrid::from_cells(g, blocked).unwrap();
    let space2 = PlanningSpace::new(&grid2, 0.3).unwrap();
    let err = HelpContext::new(&space2, &field, Point::new(11.5, 6.5), &params).unwrap_err();
    assert!(matches!(err, PlannerError::Help(_)), "{err}");
    assert!(err.to_string().contains("help location"), "{err}");
    let err = HelpContext::new(&space, &field, Point::new(80.0, 6.5), &params).unwrap_err();
    assert!(err.to_string().contains("outside the map"), "{err}");
    // A model grid that covers only half of the map.
    let half = RateField::new(
        GridGeometry::new(25, 25, 1.0, [0.0; 3]).unwrap(),
        0,
        vec![0.01; 625],
    );
    let err = HelpContext::new(&space, &half, Point::new(5.0, 5.0), &params).unwrap_err();
    assert!(matches!(err, PlannerError::Coverage { .. }), "{err}");
    // No admissible cell: every strategy plans W with a warning.
    let empty = RateField::new(
        GridGeometry::new(50, 25, 1.0, [0.0; 3]).unwrap(),
        0,
        vec![0.0; 1250],
    );
    let ctx = HelpContext::new(&space, &empty, Point::new(5.0, 5.0), &params).unwrap();
    for s in Strategy::ALL {
        let plan = ctx.plan(s, 1).unwrap();
        assert_eq!(plan.tree.steps, vec![Step::Wait { place: 0 }], "{s}");
        assert!(
            plan.warnings
                .iter()
                .any(|w| w.contains("no admissible cell")),
            "{s}"
        );
    }
}

#[test]
fn plans_are_deterministic_for_a_seed() {
    let grid = office(0.1);
    let space = PlanningSpace::new(&grid, 0.3).unwrap();
    let params = PlannerParams::default();
    let field = rates(5);
    let ctx = HelpContext::new(&space, &field, Point::new(3.0, 12.5), &params).unwrap();
    for s in Strategy::ALL {
        let a = ctx.plan(s, 11).unwrap();
        let b = ctx.plan(s, 11).unwrap();
        assert_eq!(a.tree, b.tree);
        assert_eq!(a.actions.places, b.actions.places);
    }
}

#[test]
fn incremental_analysers_agree_with_the_sbt_engines() {
    use person_search_sbt::Engine;
    let grid = office(0.1);
    let space = PlanningSpace::new(&grid, 0.3).unwrap();
    let params = PlannerParams::default();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for case in 0..6u64 {
        let field = rates(100 + case);
        let help = free_point(&space, &mut rng);
        let ctx = HelpContext::new(&space, &field, help, &params).unwrap();
        for s in Strategy::ALL {
            let plan = ctx.plan(s, case).unwrap();
            let (dtmc, exact) = scores(&plan, &params);
            let a = plan.analyse(Engine::Dtmc).unwrap();
            let b = plan.analyse(Engine::Schedule).unwrap();
            assert!(
                (a.curves.final_success() - dtmc).abs() < 1e-9,
                "{s} case {case}: sbt dtmc {} vs incremental {dtmc}",
                a.curves.final_success()
            );
            assert!(
                (b.curves.final_success() - exact).abs() < 1e-12,
                "{s} case {case}: sbt schedule {} vs incremental {exact}",
                b.curves.final_success()
            );
        }
    }
}

#[test]
fn plan_all_equals_separate_plans() {
    let grid = office(0.1);
    let space = PlanningSpace::new(&grid, 0.3).unwrap();
    let params = PlannerParams::default();
    let field = rates(8);
    let ctx = HelpContext::new(&space, &field, Point::new(30.0, 5.0), &params).unwrap();
    let all = ctx.plan_all(&Strategy::ALL, 4).unwrap();
    for (s, plan) in Strategy::ALL.iter().zip(&all) {
        let alone = ctx.plan(*s, 4).unwrap();
        assert_eq!(plan.strategy, *s);
        assert_eq!(plan.tree, alone.tree, "{s}");
        assert_eq!(plan.actions.places, alone.actions.places, "{s}");
        assert_eq!(plan.order, alone.order, "{s}");
    }
}

#[test]
fn rotated_maps_give_the_same_plan_transformed() {
    // The office and its rate field, and the same two rotated by 30° about a shifted origin
    // (as a map_server origin [x, y, yaw] does): the plan is the same, in the new frame.
    let base = office(0.1);
    let field = rates(13);
    let yaw = 30f64.to_radians();
    let origin = [4.0, -7.0, yaw];
    let g2 = GridGeometry::new(500, 250, 0.1, origin).unwrap();
    let map2 = OccupancyGrid::from_cells(g2, base.cells().to_vec()).unwrap();
    let mg2 = GridGeometry::new(50, 25, 1.0, origin).unwrap();
    let field2 = RateField::new(mg2, field.bin(), field.rates().to_vec());
    let to_world = |p: Point| g2.grid_to_world(p.x / 0.1, p.y / 0.1);
    let params = PlannerParams::default();
    let (s1, s2) = (
        PlanningSpace::new(&base, 0.3).unwrap(),
        PlanningSpace::new(&map2, 0.3).unwrap(),
    );
    let help = Point::new(12.03, 12.47);
    let c1 = HelpContext::new(&s1, &field, help, &params).unwrap();
    let c2 = HelpContext::new(&s2, &field2, to_world(help), &params).unwrap();
    for s in [Strategy::Psbt, Strategy::Gm, Strategy::Nw] {
        let a = c1.plan(s, 3).unwrap();
        let b = c2.plan(s, 3).unwrap();
        assert_eq!(a.tree, b.tree, "{s}");
        assert_eq!(a.actions.places.len(), b.actions.places.len());
        for (p, q) in a.actions.places.iter().zip(&b.actions.places) {
            assert!(
                to_world(p.point).distance(q.point) < 1e-6,
                "{s}: {p:?} vs {q:?}"
            );
            assert!((p.distance - q.distance).abs() < 1e-9);
        }
        let (x, y) = (scores(&a, &params), scores(&b, &params));
        assert!(
            (x.0 - y.0).abs() < 1e-12 && (x.1 - y.1).abs() < 1e-12,
            "{s}"
        );
    }
}

#[test]
fn invariants_on_random_maps_with_an_unreachable_busy_room() {
    // Random 30 m × 20 m maps at 0.1 m: scattered rectangular obstacles, and a closed room
    // (no door) in one corner where the rates are highest. No place may be sampled in it.
    let params = PlannerParams::default();
    for seed in 0..8u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(500 + seed);
        let boxes: Vec<(f64, f64, f64, f64)> = (0..12)
            .map(|_| {
                let (x, y) = (rng.random_range(8.0..29.0), rng.random_range(1.0..19.0));
                (
                    x,
                    y,
                    x + rng.random_range(0.3..3.0),
                    y + rng.random_range(0.3..3.0),
                )
            })
            .collect();
        let g = GridGeometry::new(300, 200, 0.1, [0.0; 3]).unwrap();
        let grid = OccupancyGrid::from_fn(g, |c| {
            let outer = c.x < 0.2 || c.x > 29.8 || c.y < 0.2 || c.y > 19.8;
            // The closed room: x 0–6, y 14–20, walls 0.2 m thick.
            let room_wall = (c.x <= 6.0 && (13.9..=14.1).contains(&c.y))
                || ((5.9..=6.1).contains(&c.x) && c.y >= 14.0);
            let boxed = boxes
                .iter()
                .any(|&(x0, y0, x1, y1)| c.x >= x0 && c.x <= x1 && c.y >= y0 && c.y <= y1);
            if outer || room_wall || boxed {
                Occupancy::Occupied
            } else {
                Occupancy::Free
            }
        });
        let space = PlanningSpace::new(&grid, 0.3).unwrap();
        let mg = GridGeometry::new(30, 20, 1.0, [0.0; 3]).unwrap();
        let in_room = |p: Point| p.x < 6.0 && p.y > 14.0;
        let field = RateField::new(
            mg,
            0,
            (0..mg.len())
                .map(|k| {
                    let c = mg.index_centre(k);
                    if in_room(c) {
                        0.05
                    } else {
                        0.001 + 0.004 * rng.random::<f64>()
                    }
                })
                .collect(),
        );
        let help = free_point_in(&space, &mut rng, |p| !in_room(p) && p.x < 28.0);
        let ctx = HelpContext::new(&space, &field, help, &params).unwrap();
        // The room's cells have the highest rates but are not admissible.
        assert!(!ctx.cells().is_empty());
        assert!(ctx.cells().iter().all(|c| !in_room(c.point)), "seed {seed}");
        let all = ctx.plan_all(&Strategy::ALL, seed).unwrap();
        let (dtmc_w, _) = scores(&all[5], &params);
        let (psbt_dtmc, psbt_exact) = scores(&all[0], &params);
        let (_, exact_exact) = scores(&all[1], &params);
        assert!(psbt_dtmc >= dtmc_w - 1e-12, "seed {seed}");
        assert!(exact_exact >= psbt_exact - 1e-12, "seed {seed}");
        for plan in &all {
            for p in &plan.actions.places[1..] {
                assert!(
                    !in_room(p.point),
                    "seed {seed} {}: place {p:?} in the closed room",
                    plan.strategy
                );
                assert!(space.is_passable_at(p.point));
            }
            let n = plan.actions.places.len();
            for i in 0..n {
                for j in i + 1..n {
                    let path = plan.actions.planned_path(i, j);
                    assert!(path.grid.cells.iter().all(|&c| space.is_passable(c)));
                }
            }
        }
    }
}

fn free_point_in(space: &PlanningSpace, rng: &mut ChaCha8Rng, ok: impl Fn(Point) -> bool) -> Point {
    let g = space.geometry();
    let (min, max) = g.world_bounds();
    loop {
        let p = Point::new(
            rng.random_range(min.x..max.x),
            rng.random_range(min.y..max.y),
        );
        if space.is_passable_at(p) && ok(p) {
            return p;
        }
    }
}
