//! Executing trees (issue 8): the leaves' BehaviorTree.CPP semantics on a scripted robot, the
//! simulator's motion, navigation failures and perception, the calibration of the simulator
//! against the `schedule` engine, and deterministic parallel trials.

use person_search_core::actions::{ActionParams, ReturnAction};
use person_search_core::grid::{GridGeometry, Occupancy, OccupancyGrid, Point};
use person_search_core::model::{ModelParams, PeopleModel, RateField, TrackPoint};
use person_search_core::planner::analysis::routed_flat;
use person_search_core::planner::candidates::ChildSpec;
use person_search_core::planner::{HelpContext, Plan, PlannerParams, Strategy};
use person_search_core::planning::PlanningSpace;
use person_search_core::runtime::{Executor, ScriptedLeaf, Status, Trace};
use person_search_sbt::{Engine, TimeGrid, Tree, analyze};
use person_search_sim::execution::leaves::{
    LeafKind, LeafOutcome, ReturnTo, SearchLeaf, SearchPath, WaitForPerson, executable_tree,
};
use person_search_sim::execution::mix_seed;
use person_search_sim::execution::people::{Crowd, ModelPeople, People, Replay};
use person_search_sim::execution::robot::{NavState, Robot, RobotPose};
use person_search_sim::execution::scripted::{Script, ScriptedRobot, traced};
use person_search_sim::execution::sim::{Sight, SimParams, SimWorld, Simulator};
use person_search_sim::execution::trials::{
    HelpPlace, RunEnd, StartTimes, TrialInputs, TrialParams, run_plan, run_trials,
    run_trials_bounded, summarize,
};
use person_search_sim::world::PathCache;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// A 20 m × 10 m floor at 0.1 m: outer walls and a wall at x = 10 with a door at y 4–5.5.
fn floor() -> OccupancyGrid {
    let g = GridGeometry::new(200, 100, 0.1, [0.0; 3]).unwrap();
    OccupancyGrid::from_fn(g, |c| {
        let outer = c.x < 0.2 || c.x > 19.8 || c.y < 0.2 || c.y > 9.8;
        let wall = (9.9..=10.1).contains(&c.x) && !(4.0..=5.5).contains(&c.y);
        if outer || wall {
            Occupancy::Occupied
        } else {
            Occupancy::Free
        }
    })
}

/// The floor's rates (1 m cells): quiet on the left, busy around x = 16.
fn rate(c: Point) -> f64 {
    0.0005 + 0.01 * (-(c.x - 16.0).powi(2) / 6.0).exp()
}

fn floor_rates() -> RateField {
    let g = GridGeometry::new(20, 10, 1.0, [0.0; 3]).unwrap();
    RateField::new(
        g,
        0,
        (0..g.len()).map(|k| rate(g.index_centre(k))).collect(),
    )
}

/// A model over the floor, observed for an hour in bins 9 and 10 at the floor's rates.
fn floor_model(grid: &OccupancyGrid) -> PeopleModel {
    let mut model = PeopleModel::over_map(grid, &ModelParams::default()).unwrap();
    for cell in 0..model.cell_count() {
        let c = model.geometry().index_centre(cell);
        for bin in [9, 10] {
            model.observe(cell, bin, 3600.0, (rate(c) * 3600.0).round());
        }
    }
    model
}

// ---------------------------------------------------------------------------------------------
// Leaves on a scripted robot: the same cases as the BehaviorTree.CPP conformance test.

fn leaf_names(tree: &Tree<SearchLeaf>) -> Vec<(String, LeafKind)> {
    tree.leaves()
        .into_iter()
        .map(|l| (l.name().to_string(), l.kind()))
        .collect()
}

fn to_scripted(tree: &Tree<SearchLeaf>, script_of: &dyn Fn(&str) -> Script) -> Tree<ScriptedLeaf> {
    tree.map(&mut |l: &SearchLeaf| ScriptedLeaf::new(l.name(), script_of(l.name()).statuses()))
}

#[test]
fn leaves_on_a_scripted_robot_tick_like_scripted_leaves() {
    let grid = floor();
    let space = PlanningSpace::new(&grid, 0.3).unwrap();
    let rates = floor_rates();
    let params = PlannerParams::default();
    let mut rng = ChaCha8Rng::seed_from_u64(2021);
    let mut cases = 0;
    for help in [
        Point::new(2.0, 2.0),
        Point::new(5.0, 8.0),
        Point::new(12.0, 3.0),
    ] {
        let ctx = HelpContext::new(&space, &rates, help, &params).unwrap();
        for strategy in [
            Strategy::Psbt,
            Strategy::Rnd,
            Strategy::Nw,
            Strategy::Gm,
            Strategy::W,
        ] {
            let plan = ctx.plan(strategy, 7).unwrap();
            let tree = executable_tree(&plan);
            let names = leaf_names(&tree);
            for _ in 0..8 {
                let scripts: Vec<(String, LeafKind, Script)> = names
                    .iter()
                    .map(|(n, k)| (n.clone(), *k, Script::random(&mut rng, 0.35)))
                    .collect();
                let script_of = |name: &str| {
                    scripts
                        .iter()
                        .find(|(n, _, _)| n == name)
                        .map(|s| s.2)
                        .unwrap()
                };
                // The reference: scripted leaves (checked against BehaviorTree.CPP by the
                // conformance test of the CLI crate).
                let mut reference = Executor::new(to_scripted(&tree, &script_of));
                let mut ref_trace = Trace::new();
                let ref_status = reference.run(&mut ref_trace, 1000, |_| {});
                // The real leaves acting through a scripted robot.
                let mut ex = Executor::new(traced(&tree, script_of));
                let mut robot = ScriptedRobot::new(scripts.clone());
                let status = ex.run(&mut robot, 1000, ScriptedRobot::advance);
                assert_eq!(status, ref_status, "{scripts:?}");
                assert_eq!(ex.ticks(), reference.ticks(), "{scripts:?}");
                assert_eq!(robot.trace, ref_trace, "{scripts:?}");
                // Each leaf's record agrees with its script.
                for l in ex.leaves() {
                    let s = script_of(l.0.name());
                    let rec = l.0.record();
                    if rec.starts == 0 {
                        continue;
                    }
                    let expected = match (l.0.kind(), s.outcome) {
                        (LeafKind::Return, Status::Success) => "returned",
                        (_, Status::Success) => "found",
                        (LeafKind::Wait, _) => "timeout",
                        (LeafKind::Search, _) if s.running % 2 == 0 => "arrived",
                        _ => "navigation",
                    };
                    assert_eq!(
                        rec.outcome.map(|o| o.id()),
                        Some(expected),
                        "{}",
                        l.0.name()
                    );
                    assert_eq!(
                        rec.ended.unwrap() - rec.started.unwrap(),
                        f64::from(s.running)
                    );
                }
                cases += 1;
            }
        }
    }
    assert_eq!(cases, 120);
}

#[test]
fn leaves_order_events_inside_a_tick_by_their_time() {
    /// A robot whose clock jumps 1 s per tick and that reports a person found at `found`.
    struct R {
        now: f64,
        found: f64,
        nav: NavState,
    }
    impl Robot for R {
        fn now(&self) -> f64 {
            self.now
        }
        fn pose(&self) -> RobotPose {
            RobotPose::default()
        }
        fn navigate(&mut self, _: &person_search_sim::execution::robot::NavGoal<'_>) {
            self.nav = NavState::Driving;
        }
        fn navigation(&self) -> NavState {
            self.nav
        }
        fn stop(&mut self) {
            self.nav = NavState::Idle;
        }
        fn wait_at(&mut self, _: RobotPose) {}
        fn person_found(&self) -> Option<person_search_sim::execution::robot::Found> {
            (self.now >= self.found).then_some(person_search_sim::execution::robot::Found {
                person: 3,
                time: self.found,
                position: Point::default(),
            })
        }
    }
    use person_search_core::runtime::TickLeaf;
    // Timeout 2.5 s: a person found at 2.4 s (reported at the tick at 3 s) counts…
    let mut w = WaitForPerson::new("W", RobotPose::default(), 2.5);
    let mut r = R {
        now: 0.0,
        found: 2.4,
        nav: NavState::Idle,
    };
    assert_eq!(w.tick(&mut r, true), Status::Running);
    r.now = 1.0;
    assert_eq!(w.tick(&mut r, false), Status::Running);
    r.now = 3.0;
    assert_eq!(w.tick(&mut r, false), Status::Success);
    assert!(matches!(w.record.outcome, Some(LeafOutcome::Found(f)) if f.person == 3));
    // …one found at 2.6 s does not.
    let mut r = R {
        now: 0.0,
        found: 2.6,
        nav: NavState::Idle,
    };
    assert_eq!(w.tick(&mut r, true), Status::Running);
    r.now = 3.0;
    assert_eq!(w.tick(&mut r, false), Status::Failure);
    assert_eq!(w.record.outcome, Some(LeafOutcome::TimedOut));
    // A search that arrived at 4.2 s does not count a person found at 4.5 s.
    let mut s = SearchPath::new("S", vec![Point::new(0.0, 0.0), Point::new(2.1, 0.0)]);
    let mut r = R {
        now: 0.0,
        found: 4.5,
        nav: NavState::Idle,
    };
    assert_eq!(s.tick(&mut r, true), Status::Running);
    r.now = 5.0;
    r.nav = NavState::Arrived { at: 4.2 };
    assert_eq!(s.tick(&mut r, false), Status::Failure);
    assert_eq!(s.record.outcome, Some(LeafOutcome::Arrived));
    // The return succeeds on arrival; a halted leaf stops the robot.
    let mut ret = ReturnTo::new("R_P0", Point::default());
    r.now = 0.0;
    assert_eq!(ret.tick(&mut r, true), Status::Running);
    ret.halt(&mut r);
    assert_eq!(r.nav, NavState::Idle);
    assert_eq!(ret.record.outcome, Some(LeafOutcome::Halted));
    assert_eq!(ret.tick(&mut r, true), Status::Running);
    r.nav = NavState::Arrived { at: 0.5 };
    assert_eq!(ret.tick(&mut r, false), Status::Success);
    assert_eq!(ret.record.outcome, Some(LeafOutcome::Returned));
}

// ---------------------------------------------------------------------------------------------
// The simulator.

/// A track: its id and its points `(t, x, y)`.
type TrackSpec<'a> = (u64, &'a [(f64, f64, f64)]);

fn tracks(list: &[TrackSpec<'_>]) -> Vec<TrackPoint> {
    let mut out = Vec::new();
    for (id, pts) in list {
        for &(t, x, y) in *pts {
            out.push(TrackPoint {
                t,
                track: *id,
                x,
                y,
            });
        }
    }
    out
}

/// Runs a single leaf in the simulator until it returns; gives the status, the leaf and the
/// simulator's time and odometer.
fn run_leaf<'w>(
    leaf: SearchLeaf,
    world: &'w SimWorld<'w>,
    crowd: Crowd<'w>,
    params: SimParams,
    start: RobotPose,
    seed: u64,
) -> (Status, SearchLeaf, f64, f64, Point) {
    let mut sim = Simulator::new(world, None, params, crowd, 0.0, start, seed);
    let mut ex = Executor::new(Tree::Leaf(leaf));
    let status = ex.run(&mut sim, 100_000, Simulator::step);
    let leaf = ex.leaves().next().unwrap().clone();
    (status, leaf, sim.now(), sim.odometer(), sim.pose().position)
}

#[test]
fn the_robot_drives_its_path_at_its_speed() {
    let grid = floor();
    let space = PlanningSpace::new(&grid, 0.3).unwrap();
    let world = SimWorld::new(&grid, &space, Sight::Walls);
    let people = People::Calibration;
    let zero = RateField::new(
        GridGeometry::new(20, 10, 1.0, [0.0; 3]).unwrap(),
        0,
        vec![0.0; 200],
    );
    let params = SimParams {
        l_fail: 1e12,
        ..SimParams::default()
    };
    let path = vec![
        Point::new(2.0, 2.0),
        Point::new(6.0, 2.0),
        Point::new(6.0, 5.05),
    ];
    let crowd = Crowd::new(&people, &zero, 0.0, 100.0, 1, &mut PathCache::default());
    let start = RobotPose {
        position: path[0],
        yaw: 0.0,
    };
    let (status, leaf, t, odo, at) = run_leaf(
        SearchLeaf::Search(SearchPath::new("S", path.clone())),
        &world,
        crowd,
        params,
        start,
        1,
    );
    // 7.05 m at 0.5 m/s = 14.1 s, reported at the tick after the arrival.
    assert_eq!(status, Status::Failure);
    assert_eq!(leaf.record().outcome, Some(LeafOutcome::Arrived));
    assert!((t - 14.1).abs() < 1e-9, "{t}");
    assert!((odo - 7.05).abs() < 1e-9, "{odo}");
    assert!(at.distance(path[2]) < 1e-12);
    // From elsewhere (beyond the rejoin distance) the robot plans its own A* route through the
    // door to the goal.
    let goal = Point::new(15.05, 8.05);
    let crowd = Crowd::new(&people, &zero, 0.0, 100.0, 1, &mut PathCache::default());
    let (status, leaf, t, odo, at) = run_leaf(
        SearchLeaf::Search(SearchPath::new("S", vec![Point::new(2.0, 2.0), goal])),
        &world,
        crowd,
        params,
        RobotPose {
            position: Point::new(3.05, 7.05),
            yaw: 0.0,
        },
        1,
    );
    assert_eq!(status, Status::Failure);
    assert_eq!(leaf.record().outcome, Some(LeafOutcome::Arrived));
    assert!(at.distance(goal) < 1e-9, "{at}");
    // Through the door at x = 10, y 4–5.5: longer than the straight line (12.04 m).
    assert!(odo > 13.0 && odo < 16.0, "{odo}");
    // Reported at the first tick at or after the arrival.
    assert!(
        t >= odo / 0.5 - 1e-9 && t <= odo / 0.5 + 0.1 + 1e-9,
        "{t} {odo}"
    );
}

#[test]
fn navigation_fails_at_the_hazard_one_over_l_fail_per_metre() {
    let grid = floor();
    let space = PlanningSpace::new(&grid, 0.3).unwrap();
    let world = SimWorld::new(&grid, &space, Sight::None);
    let people = People::Calibration;
    let zero = RateField::new(
        GridGeometry::new(20, 10, 1.0, [0.0; 3]).unwrap(),
        0,
        vec![0.0; 200],
    );
    // 8 m with l_fail = 8 m: P(failure) = 1 − e⁻¹, failures uniform in distance given the
    // exponential law: mean distance of a failure = 8 (1 − 2/e)/(1 − 1/e).
    let params = SimParams {
        l_fail: 8.0,
        ..SimParams::default()
    };
    let path = vec![Point::new(1.0, 2.0), Point::new(9.0, 2.0)];
    let n: u32 = 2000;
    let mut failed = 0u32;
    let mut dist = 0.0;
    for i in 0..n {
        let crowd = Crowd::new(&people, &zero, 0.0, 100.0, 1, &mut PathCache::default());
        let (status, leaf, _, odo, _) = run_leaf(
            SearchLeaf::Search(SearchPath::new("S", path.clone())),
            &world,
            crowd,
            params,
            RobotPose {
                position: path[0],
                yaw: 0.0,
            },
            mix_seed(5, &[u64::from(i)]),
        );
        assert_eq!(status, Status::Failure);
        if leaf.record().outcome
            == Some(LeafOutcome::NavigationFailed(
                person_search_sim::execution::robot::NavFailure::Aborted,
            ))
        {
            failed += 1;
            dist += odo;
        } else {
            assert!((odo - 8.0).abs() < 1e-9);
        }
    }
    let p = 1.0 - (-1.0f64).exp();
    let f = f64::from(failed) / f64::from(n);
    let sigma = (p * (1.0 - p) / f64::from(n)).sqrt();
    assert!(
        (f - p).abs() < 3.0 * sigma,
        "failure frequency {f}, expected {p}"
    );
    let mean = dist / f64::from(failed);
    let expect = 8.0 * (1.0 - 2.0 / std::f64::consts::E) / p;
    // The distance of a failure given failure has sd ≈ 2.2 m here.
    assert!(
        (mean - expect).abs() < 3.0 * 2.3 / f64::from(failed).sqrt(),
        "{mean} vs {expect}"
    );
}

#[test]
fn a_person_is_found_after_three_seconds_in_view() {
    let grid = floor();
    let space = PlanningSpace::new(&grid, 0.3).unwrap();
    let zero = RateField::new(
        GridGeometry::new(20, 10, 1.0, [0.0; 3]).unwrap(),
        0,
        vec![0.0; 200],
    );
    let robot = RobotPose {
        position: Point::new(9.0, 2.0),
        yaw: 0.0,
    };
    // Track 1: stands 1.5 m in front of the robot from t = 5 s to 20 s. Track 2: stands 1.5 m
    // behind the wall at x = 10 (visible only without walls), from 1 s on.
    // Track 3: walks past at 1.5 m/s, 0.5 m from the robot: within 2 m for 2.6 s only.
    let log = tracks(&[
        (1, &[(5.0, 9.0, 3.5), (20.0, 9.0, 3.5)]),
        (2, &[(1.0, 10.5, 2.0), (30.0, 10.5, 2.0)]),
        (3, &[(0.0, 3.0, 1.5), (2.0, 6.0, 1.5), (10.0, 18.0, 1.5)]),
    ]);
    let replay = People::Replay(Replay::new(&log, grid.geometry()).unwrap());
    let wait = |sight: Sight, fov: f64, walker_only: bool| {
        let world = SimWorld::new(&grid, &space, sight);
        let people = if walker_only {
            People::Replay(
                Replay::new(
                    &tracks(&[(3, &[(0.0, 3.0, 1.5), (2.0, 6.0, 1.5), (10.0, 18.0, 1.5)])]),
                    grid.geometry(),
                )
                .unwrap(),
            )
        } else {
            replay.clone()
        };
        let crowd = Crowd::new(&people, &zero, 0.0, 40.0, 1, &mut PathCache::default());
        let params = SimParams {
            fov_deg: fov,
            sight,
            ..SimParams::default()
        };
        let (status, leaf, t, _, _) = run_leaf(
            SearchLeaf::Wait(WaitForPerson::new("W", robot, 25.0)),
            &world,
            crowd,
            params,
            robot,
            1,
        );
        let found = match leaf.record().outcome {
            Some(LeafOutcome::Found(f)) => Some(f),
            _ => None,
        };
        (status, found, t)
    };
    // Walls block track 2: track 1 is found 3 s after it appears.
    let (s, f, t) = wait(Sight::Walls, 360.0, false);
    assert_eq!(s, Status::Success);
    let f = f.unwrap();
    assert!((f.time - 8.0).abs() < 0.11, "{f:?}");
    assert!((t - 8.0).abs() < 0.11, "{t}");
    assert!(f.position.distance(Point::new(9.0, 3.5)) < 1e-9);
    // Without walls, track 2 (visible from 1 s) is found first, at 4 s.
    let (s, f, _) = wait(Sight::None, 360.0, false);
    assert_eq!(s, Status::Success);
    assert!((f.unwrap().time - 4.0).abs() < 0.11, "{f:?}");
    // Facing −x with a 90° field of view, neither standing person is in view (track 1 is to
    // the right, track 2 behind), and the walker is in view for about a second only.
    let (s, _, t) = {
        let world = SimWorld::new(&grid, &space, Sight::None);
        let crowd = Crowd::new(&replay, &zero, 0.0, 40.0, 1, &mut PathCache::default());
        let back = RobotPose {
            position: robot.position,
            yaw: std::f64::consts::PI,
        };
        let (s, leaf, t, _, _) = run_leaf(
            SearchLeaf::Wait(WaitForPerson::new("W", back, 25.0)),
            &world,
            crowd,
            SimParams {
                fov_deg: 90.0,
                sight: Sight::None,
                ..SimParams::default()
            },
            back,
            1,
        );
        (s, leaf, t)
    };
    assert_eq!(s, Status::Failure);
    assert!((t - 25.0).abs() < 1e-9);
    // The walker alone is never in view for 3 s.
    let (s, f, _) = wait(Sight::None, 360.0, true);
    assert_eq!(s, Status::Failure, "{f:?}");
}

#[test]
fn model_people_appear_at_the_model_rates_and_stay_for_the_dwell_time() {
    // One observed cell, λ = 0.01 s⁻¹ in bin 9; a robot that sees everything at once
    // (r = 100 m, no confirmation time) finds the first person present: P(found by t) =
    // 1 − exp(−λ (dwell + t)) (people who appeared within the dwell time before the start are
    // still there).
    let grid = floor();
    let space = PlanningSpace::new(&grid, 0.3).unwrap();
    let world = SimWorld::new(&grid, &space, Sight::None);
    let mut model = PeopleModel::over_map(&grid, &ModelParams::default()).unwrap();
    let cell = model.cell_at(Point::new(15.5, 6.5)).unwrap();
    model.observe(cell, 9, 100_000.0, 999.0);
    let lambda = model.rate(cell, 9);
    assert!((lambda - 0.01).abs() < 1e-6);
    let people = People::Model(ModelPeople::new(&model, 20.0, Some(world.free_cells())));
    let zero = RateField::new(*model.geometry(), 9, vec![0.0; model.cell_count()]);
    let params = SimParams {
        detection_radius: 100.0,
        confirm_time: 0.0,
        sight: Sight::None,
        ..SimParams::default()
    };
    let robot = RobotPose {
        position: Point::new(3.05, 3.05),
        yaw: 0.0,
    };
    let t0 = 9.5 * 3600.0;
    let n = 1000u32;
    let mut by = [0u32; 3];
    let times = [0.1, 30.0, 80.0];
    for i in 0..n {
        let crowd = Crowd::new(
            &people,
            &zero,
            t0,
            t0 + 200.0,
            u64::from(i),
            &mut PathCache::default(),
        );
        let mut sim = Simulator::new(&world, None, params, crowd, t0, robot, 1);
        let mut ex = Executor::new(Tree::Leaf(SearchLeaf::Wait(WaitForPerson::new(
            "W", robot, 150.0,
        ))));
        ex.run(&mut sim, 10_000, Simulator::step);
        if let Some(LeafOutcome::Found(f)) = ex.leaves().next().unwrap().record().outcome {
            // Everyone stands at a point of the one cell.
            assert_eq!(model.cell_at(f.position), Some(cell), "{f:?}");
            for (k, &t) in times.iter().enumerate() {
                if f.time - t0 <= t + 1e-9 {
                    by[k] += 1;
                }
            }
        }
    }
    for (k, &t) in times.iter().enumerate() {
        let p = 1.0 - (-lambda * (20.0 + t)).exp();
        let f = f64::from(by[k]) / f64::from(n);
        let sigma = (p * (1.0 - p) / f64::from(n)).sqrt();
        assert!((f - p).abs() <= 3.0 * sigma, "by {t} s: {f} vs {p}");
    }
}

#[test]
fn replays_need_points_on_the_map() {
    let grid = floor();
    let off = tracks(&[(1, &[(0.0, 100.0, 100.0), (5.0, 101.0, 100.0)])]);
    let e = Replay::new(&off, grid.geometry()).unwrap_err();
    assert!(e.to_string().contains("none of the 2 track points"), "{e}");
    assert!(Replay::new(&[], grid.geometry()).is_err());
    let r = Replay::new(
        &tracks(&[
            (1, &[(10.0, 1.0, 1.0), (12.0, 2.0, 1.0)]),
            (2, &[(11.0, 50.0, 1.0)]),
        ]),
        grid.geometry(),
    )
    .unwrap();
    assert_eq!((r.start(), r.end(), r.tracks()), (10.0, 12.0, 2));
    assert_eq!(r.points(), (3, 2));
}

// ---------------------------------------------------------------------------------------------
// Calibration: with people following the model's assumptions, the simulated success frequency
// matches the schedule engine.

/// The schedule engine's p_s(t) of the plan's Fallback alone (returns instantaneous): the
/// probability that a person has been found by t.
fn found_curve(plan: &Plan) -> Vec<f64> {
    let p = plan.actions.params();
    let instant = ReturnAction { distance: 0.0 };
    let children: Vec<ChildSpec> = plan
        .child_specs()
        .into_iter()
        .map(|c| ChildSpec {
            ret_tuple: instant.tuple(p),
            ret_law: instant.law(p),
            ..c
        })
        .collect();
    let grid = TimeGrid::new(p.t_max, p.dt).unwrap();
    analyze(&routed_flat(&children, p).unwrap(), &grid, Engine::Schedule)
        .unwrap()
        .curves
        .p_success()
        .to_vec()
}

#[test]
fn calibration_mode_matches_the_schedule_engine() {
    // The analysis runs on the simulator's own grid (Δt = 0.1 s), so that the engine's
    // step-wise rates along the path and its snapping of action starts to the grid are exactly
    // what the calibration world does.
    //
    // Checked, at 3σ of the Monte Carlo error:
    // - for every plan, the frequency of "a person found by t" against the engine's p_s(t) of
    //   the Fallback (its children with instantaneous returns): waits, searches, navigation
    //   failures and where the next action starts;
    // - for the wait-only plans, the frequency of success (found and back at the help
    //   location) by t against the engine's p_s,T(t) of the whole tree;
    // - for every run whose person was found by a wait, its return: it succeeds with
    //   probability e^{−d/l_fail} and takes d/v̄ (d = the place's path distance to P0), as
    //   the analysis' return after that wait.
    // The engine's return after a *search* uses the expected return distance over where the
    // person is found (docs/sbt-math.md §9.3), not the distance from where they were found, so the success
    // curve of a tree with searches is an approximation by design and is not compared.
    let grid = floor();
    let space = PlanningSpace::new(&grid, 0.3).unwrap();
    let rates = floor_rates();
    let params = PlannerParams {
        actions: ActionParams {
            dt: 0.1,
            ..ActionParams::default()
        },
        places: 4,
        ..PlannerParams::default()
    };
    let world = SimWorld::new(&grid, &space, Sight::None);
    let sim = SimParams::default();
    let people = People::Calibration;
    let n = 3000u32;
    let times = [15.0, 30.0, 60.0, 100.0, 150.0, 200.0];
    let within_3_sigma = |what: String, count: u32, p: f64| {
        let f = f64::from(count) / f64::from(n);
        let sigma = (p * (1.0 - p) / f64::from(n)).sqrt();
        assert!(
            (f - p).abs() <= 3.0 * sigma + 1e-12,
            "{what}: simulated {f:.4}, schedule {p:.4} (3σ = {:.4})",
            3.0 * sigma
        );
    };
    let mut checked = 0;
    // Returns after a wait: (returned, found by a wait), and Σ p, Σ p(1 − p) of the returns.
    let (mut returned, mut wait_finds, mut p_sum, mut var_sum) = (0u32, 0u32, 0.0, 0.0);
    for (help, strategy) in [
        (Point::new(3.0, 3.0), Strategy::W),
        (Point::new(15.0, 6.0), Strategy::W),
        (Point::new(3.0, 3.0), Strategy::Gm),
        (Point::new(3.0, 7.0), Strategy::Nw),
        (Point::new(6.0, 2.0), Strategy::Rnd),
        (Point::new(12.0, 8.0), Strategy::PsbtExact),
    ] {
        let ctx = HelpContext::new(&space, &rates, help, &params).unwrap();
        let plan = ctx.plan(strategy, 3).unwrap();
        let full = plan
            .analyse(Engine::Schedule)
            .unwrap()
            .curves
            .p_success()
            .to_vec();
        let found = found_curve(&plan);
        let mut found_by = vec![0u32; times.len()];
        let mut success_by = vec![0u32; times.len()];
        for i in 0..n {
            let crowd = Crowd::new(
                &people,
                ctx.rates(),
                0.0,
                sim.max_time,
                0,
                &mut PathCache::default(),
            );
            let o = run_plan(
                &plan,
                &world,
                Some(ctx.field()),
                crowd,
                &sim,
                0.0,
                mix_seed(11, &[u64::from(i), strategy as u64, help.x.to_bits()]),
            );
            for (k, &t) in times.iter().enumerate() {
                if o.found_after.is_some_and(|f| f <= t + 1e-9) {
                    found_by[k] += 1;
                }
                if o.success && o.duration <= t + 1e-9 {
                    success_by[k] += 1;
                }
            }
            if let Some((name, LeafKind::Wait)) = &o.found_by {
                let place = plan
                    .actions
                    .places
                    .iter()
                    .find(|p| *name == format!("W_{}", p.id))
                    .unwrap();
                let p = (-place.distance / sim.l_fail).exp();
                wait_finds += 1;
                p_sum += p;
                var_sum += p * (1.0 - p);
                if o.success {
                    returned += 1;
                    // Found in the tick before the wait returned; back d/v̄ later, at a tick.
                    let found_tick = (o.found_after.unwrap() / 0.1 - 1e-9).ceil() * 0.1;
                    let back = o.duration - found_tick;
                    let expect = (place.distance / sim.speed / 0.1 - 1e-6).ceil() * 0.1;
                    assert!(
                        (back - expect).abs() < 0.1 + 1e-6,
                        "return from {}: {back} s, expected {expect} s",
                        place.id
                    );
                }
            }
        }
        for (k, &t) in times.iter().enumerate() {
            let step = (t / 0.1).round() as usize;
            let tree = format!("{strategy} from {help} {:?}", plan.tree.steps);
            within_3_sigma(format!("{tree}: found by {t} s"), found_by[k], found[step]);
            checked += 1;
            if plan
                .tree
                .steps
                .iter()
                .all(|s| matches!(s, person_search_core::planner::Step::Wait { .. }))
            {
                within_3_sigma(
                    format!("{tree}: success by {t} s"),
                    success_by[k],
                    full[step],
                );
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 6 * 6 + 2 * 6);
    // Enough returns after waits away from the help location to test them.
    assert!(wait_finds > 1000, "{wait_finds}");
    let f = f64::from(returned);
    assert!(
        (f - p_sum).abs() <= 3.0 * var_sum.sqrt(),
        "returns after waits: {returned} of {wait_finds} succeeded, expected {p_sum:.1} ± {:.1}",
        var_sum.sqrt()
    );
}

// ---------------------------------------------------------------------------------------------
// Trials.

#[test]
fn trials_are_deterministic_whatever_the_thread_count() {
    let grid = floor();
    let space = PlanningSpace::new(&grid, 0.3).unwrap();
    let model = floor_model(&grid);
    let world = SimWorld::new(&grid, &space, Sight::Walls);
    let people = People::Model(ModelPeople::new(&model, 20.0, Some(world.free_cells())));
    let planner = PlannerParams::default();
    let places = vec![
        HelpPlace {
            name: "left".into(),
            point: Point::new(3.0, 3.0),
        },
        HelpPlace {
            name: "right".into(),
            point: Point::new(15.0, 6.0),
        },
    ];
    let inputs = TrialInputs {
        world: &world,
        model: &model,
        planner: &planner,
        people: &people,
        places: &places,
    };
    let params = TrialParams {
        runs: 6,
        seed: 9,
        strategies: vec![Strategy::Psbt, Strategy::Gm, Strategy::W, Strategy::Nw],
        ..TrialParams::default()
    };
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| run_trials(&inputs, &params, &|_, _| {}).unwrap())
    };
    let one = run(1);
    let two = run(2);
    assert_eq!(one.records, two.records);
    assert_eq!(one.records.len(), 2 * 6 * 4);
    // Interleaved: place, run, strategy; run i of every strategy starts at the same time, in
    // one of the observed bins (9 or 10), within the 5 days.
    for (k, r) in one.records.iter().enumerate() {
        assert_eq!(r.place, k / 24);
        assert_eq!(r.run, (k % 24) / 4);
        assert_eq!(r.strategy, params.strategies[k % 4]);
        assert_eq!(r.start, one.records[k - k % 4].start);
        assert!(r.bin == 9 || r.bin == 10, "{}", r.bin);
        assert_eq!(model.bin_of(r.start), r.bin);
        assert!(r.start >= 0.0 && r.start < 5.0 * 86_400.0);
        let o = &r.outcome;
        assert_eq!(o.success, o.end == RunEnd::Returned);
        if o.success {
            assert!(o.found_after.unwrap() <= o.duration);
        }
        assert!(o.duration <= params.sim.max_time + 0.1 + 1e-9);
        assert!((0.0..=1.0).contains(&r.predicted.p_success));
        // The curves at the checkpoints (the quarters of t_max): increasing, ending at
        // p_s,T(t_max).
        assert_eq!(one.checkpoints, [50.0, 100.0, 150.0, 200.0]);
        for at in [&r.predicted_at, &r.exact_at] {
            assert_eq!(at.len(), 4);
            assert!(at.windows(2).all(|w| w[0] <= w[1]), "{at:?}");
        }
        assert_eq!(r.predicted_at[3], r.predicted.p_success);
        assert_eq!(r.exact_at[3], r.exact.p_success);
        assert_eq!(
            r.returned_by(200.0),
            o.success && o.duration <= 200.0 + 1e-6
        );
    }
    // The busy side is easier: over both sides someone is found.
    let rows = summarize(&one, &params.strategies);
    assert_eq!(rows.len(), 8);
    assert!(rows.iter().any(|r| r.successes > 0));
    for r in &rows {
        assert_eq!(r.trials, 6);
        assert_eq!(r.ends.iter().sum::<usize>(), 6);
        assert_eq!(r.successes, r.ends[0]);
    }
    // A strategy's runs do not depend on which other strategies are asked for, or in which
    // order.
    let some = run_trials(
        &inputs,
        &TrialParams {
            strategies: vec![Strategy::Nw, Strategy::Psbt],
            ..params.clone()
        },
        &|_, _| {},
    )
    .unwrap();
    assert_eq!(some.records.len(), 2 * 6 * 2);
    for r in &some.records {
        let same = one
            .records
            .iter()
            .find(|o| (o.place, o.run, o.strategy) == (r.place, r.run, r.strategy))
            .unwrap();
        assert_eq!(r, same);
    }
    // A different seed gives different runs.
    let other = run_trials(
        &inputs,
        &TrialParams {
            seed: 10,
            ..params.clone()
        },
        &|_, _| {},
    )
    .unwrap();
    assert_ne!(other.records, one.records);
}

/// Issue 12: the help contexts (a distance field over the map each) are built a batch at a time
/// and dropped after their runs; the live count never exceeds the bound, and the results are the
/// same, bit for bit, as with every (place, bin) context alive at once.
#[test]
fn trials_keep_a_bounded_number_of_help_contexts() {
    let grid = floor();
    let space = PlanningSpace::new(&grid, 0.3).unwrap();
    let model = floor_model(&grid);
    let world = SimWorld::new(&grid, &space, Sight::Walls);
    let people = People::Model(ModelPeople::new(&model, 20.0, Some(world.free_cells())));
    let planner = PlannerParams::default();
    let places: Vec<HelpPlace> = [(3.0, 3.0), (15.0, 6.0), (10.0, 5.0)]
        .iter()
        .enumerate()
        .map(|(k, &(x, y))| HelpPlace {
            name: format!("p{k}"),
            point: Point::new(x, y),
        })
        .collect();
    let inputs = TrialInputs {
        world: &world,
        model: &model,
        planner: &planner,
        people: &people,
        places: &places,
    };
    let params = TrialParams {
        runs: 6,
        seed: 3,
        strategies: vec![Strategy::Psbt, Strategy::Gm, Strategy::W],
        ..TrialParams::default()
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let run = |bound: usize| {
        pool.install(|| run_trials_bounded(&inputs, &params, &|_, _| {}, bound).unwrap())
    };
    // Every float printed exactly (shortest round trip), so equal text is equal bits.
    let text = |t: &person_search_sim::execution::trials::Trials| {
        format!(
            "{:?} {:?} {:?} {:?}",
            t.places, t.records, t.warnings, t.checkpoints
        )
    };
    let (all, peak_all) = run(usize::MAX);
    // Both observed bins (9 and 10) start runs: 3 places × 2 bins contexts in one batch (alive
    // at once as far as the threads get to them).
    assert!((1..=6).contains(&peak_all), "{peak_all}");
    assert_eq!(all.records.len(), 3 * 6 * 3);
    assert!(all.records.iter().any(|r| r.bin == 9) && all.records.iter().any(|r| r.bin == 10));
    for bound in [1, 2, 4] {
        let (bounded, peak) = run(bound);
        assert!(
            (1..=bound).contains(&peak),
            "bound {bound}: {peak} contexts alive"
        );
        assert_eq!(text(&bounded), text(&all), "bound {bound}");
    }
    // run_trials: 2 contexts per thread.
    let default = pool.install(|| run_trials(&inputs, &params, &|_, _| {}).unwrap());
    assert_eq!(text(&default), text(&all));
}

#[test]
fn trials_refuse_bad_parameters() {
    let grid = floor();
    let space = PlanningSpace::new(&grid, 0.3).unwrap();
    let model = floor_model(&grid);
    let world = SimWorld::new(&grid, &space, Sight::Walls);
    let people = People::Calibration;
    let planner = PlannerParams::default();
    let outside = vec![HelpPlace {
        name: "outside".into(),
        point: Point::new(30.0, 5.0),
    }];
    let wall = vec![HelpPlace {
        name: "wall".into(),
        point: Point::new(10.0, 8.0),
    }];
    let ok = vec![HelpPlace {
        name: "ok".into(),
        point: Point::new(3.0, 3.0),
    }];
    let inputs = |places| TrialInputs {
        world: &world,
        model: &model,
        planner: &planner,
        people: &people,
        places,
    };
    let e = run_trials(&inputs(&outside), &TrialParams::default(), &|_, _| {}).unwrap_err();
    assert!(
        e.to_string()
            .contains("outside: help location (30.000, 5.000) lies outside"),
        "{e}"
    );
    // In the wall: moved out by at most max_snap (1 m by default, with a warning); with
    // max_snap = 0 it is refused.
    let t = run_trials(
        &inputs(&wall),
        &TrialParams {
            runs: 1,
            strategies: vec![Strategy::W],
            ..TrialParams::default()
        },
        &|_, _| {},
    )
    .unwrap();
    assert!(
        t.warnings[0].contains("not in free space"),
        "{:?}",
        t.warnings
    );
    let strict = PlannerParams {
        max_snap: 0.0,
        ..PlannerParams::default()
    };
    let e = run_trials(
        &TrialInputs {
            planner: &strict,
            ..inputs(&wall)
        },
        &TrialParams::default(),
        &|_, _| {},
    )
    .unwrap_err();
    assert!(
        e.to_string()
            .contains("wall: help location (10.000, 8.000) is not in free space"),
        "{e}"
    );
    for (params, text) in [
        (
            TrialParams {
                runs: 0,
                ..TrialParams::default()
            },
            "runs = 0",
        ),
        (
            TrialParams {
                strategies: vec![],
                ..TrialParams::default()
            },
            "no strategy",
        ),
        (
            TrialParams {
                start: StartTimes::Bin(99),
                ..TrialParams::default()
            },
            "bin 99",
        ),
        (
            TrialParams {
                sim: SimParams {
                    dt: 0.5,
                    ..SimParams::default()
                },
                ..TrialParams::default()
            },
            "dt = 0.5",
        ),
        (
            TrialParams {
                checkpoints: vec![100.0, 250.0],
                ..TrialParams::default()
            },
            "checkpoint 250 s is invalid (expected 0 < t <= t_max = 200 s)",
        ),
    ] {
        let e = run_trials(&inputs(&ok), &params, &|_, _| {}).unwrap_err();
        assert!(e.to_string().contains(text), "{e}");
    }
    // A model without any observation.
    let empty = PeopleModel::over_map(&grid, &ModelParams::default()).unwrap();
    let e = run_trials(
        &TrialInputs {
            model: &empty,
            ..inputs(&ok)
        },
        &TrialParams::default(),
        &|_, _| {},
    )
    .unwrap_err();
    assert!(e.to_string().contains("no observed cell"), "{e}");
}
