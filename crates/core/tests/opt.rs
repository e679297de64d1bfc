//! `psbt-opt` (issue 17): exact enumeration and local search agree with brute force on small
//! instances, the result is never worse than any baseline under its objective, the objective
//! agrees with the exact engine's curve, and plans are the same whatever the thread count.

use person_search_core::planner::analysis::routed_flat;
use person_search_core::planner::opt::{self, Cand, Eval, Goal, Objective, Space};
use person_search_core::planner::{HelpContext, Plan, PlannerParams, Strategy};
use person_search_core::planning::PlanningSpace;
use person_search_sbt::{Engine, TimeGrid, analyze};
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::office::{office, rates};

fn free_point(space: &PlanningSpace, rng: &mut ChaCha8Rng) -> person_search_core::grid::Point {
    loop {
        let p = person_search_core::grid::Point::new(
            rng.random_range(0.5..49.5),
            rng.random_range(0.5..24.5),
        );
        if space.is_passable_at(p) {
            return p;
        }
    }
}

fn params(objective: Objective, places: usize, extra: usize, budget: usize) -> PlannerParams {
    PlannerParams {
        places,
        opt_places: extra,
        opt_budget: budget,
        objective,
        deadline: (objective == Objective::Deadline).then_some(60.0),
        ..PlannerParams::default()
    }
}

/// Every tree over the pool, scored from scratch (no shared prefixes, no bounds).
fn brute_force(space: &Space<'_>) -> (Cand, Eval) {
    fn rec(space: &Space<'_>, c: &mut Cand, best: &mut Option<(Cand, Eval, usize)>) {
        if !c.is_empty() {
            let specs = space.specs(c);
            let e = space.goal().eval_specs(&specs);
            if best
                .as_ref()
                .is_none_or(|(_, be, bl)| space.goal().better(&e, specs.len(), be, *bl))
            {
                *best = Some((c.clone(), e, specs.len()));
            }
        }
        for p in 1..space.places() {
            if c.visits.iter().any(|v| v.0 == p) {
                continue;
            }
            let mut opts = vec![None];
            opts.extend(space.levels(p).into_iter().map(Some));
            for w in opts {
                c.visits.push((p, w));
                rec(space, c, best);
                c.visits.pop();
            }
        }
    }
    let mut best = None;
    let mut w0s = vec![None];
    w0s.extend(space.levels(0).into_iter().map(Some));
    for w0 in w0s {
        let mut c = Cand {
            w0,
            visits: Vec::new(),
        };
        rec(space, &mut c, &mut best);
    }
    let (c, e, _) = best.expect("a tree");
    (c, e)
}

#[test]
fn enumeration_and_local_search_agree_with_brute_force() {
    let grid = office(0.2);
    let space = PlanningSpace::new(&grid, 0.3).unwrap();
    let mut checked = 0;
    for case in 0..4_u64 {
        let field = rates(300 + case);
        let mut rng = ChaCha8Rng::seed_from_u64(case);
        let help = free_point(&space, &mut rng);
        for objective in [Objective::PSuccess, Objective::Deadline, Objective::Time] {
            let p = params(objective, 2, 1, 1_000_000);
            let ctx = HelpContext::new(&space, &field, help, &p).unwrap();
            let baselines = ctx.plan_all(&Strategy::BASELINES, case).unwrap();
            let pool = opt::pool(&ctx, case, &baselines).unwrap();
            let mut goal = Goal::new(objective, p.deadline, &p.actions);
            if objective == Objective::Time {
                // A constraint that binds: PSBT's p_s,T(t_max).
                let psbt = &baselines[0];
                goal.p_min = goal.eval_specs(&psbt.child_specs()).p_success;
            }
            let mut sp = Space::new(&pool, goal);
            let total = sp.count(usize::MAX - 1);
            let (bc, be) = brute_force(&sp);
            let (ec, ee) = sp.enumerate().unwrap();
            let tol = 1e-9 * goal.value(&be).abs().max(1.0);
            assert!(
                (goal.value(&ee) - goal.value(&be)).abs() <= tol && goal.feasible(&ee),
                "{objective:?} case {case}: enumeration {ec:?} {ee:?} vs brute force {bc:?} {be:?}"
            );
            assert!(sp.scored <= total, "{} scored of {total}", sp.scored);
            // Local search from W alone, with a budget of about the number of trees.
            let start = Cand {
                w0: Some(1),
                visits: Vec::new(),
            };
            let mut sp = Space::new(&pool, goal);
            let (lc, le) = sp.local_search(&[start], total, case);
            assert!(
                (goal.value(&le) - goal.value(&be)).abs() <= tol && goal.feasible(&le),
                "{objective:?} case {case}: local search {lc:?} {le:?} vs brute force {bc:?} {be:?}"
            );
            checked += 1;
        }
    }
    assert_eq!(checked, 12);
}

#[test]
fn the_objective_is_the_exact_engines_curve() {
    let grid = office(0.2);
    let space = PlanningSpace::new(&grid, 0.3).unwrap();
    let field = rates(41);
    let mut rng = ChaCha8Rng::seed_from_u64(41);
    let help = free_point(&space, &mut rng);
    let p = params(Objective::Time, 4, 2, 300);
    let ctx = HelpContext::new(&space, &field, help, &p).unwrap();
    let plans = ctx.plan_all(&Strategy::ALL, 3).unwrap();
    let grid_t = TimeGrid::new(p.actions.t_max, p.actions.dt).unwrap();
    for plan in &plans {
        let specs = plan.child_specs();
        let curve = analyze(
            &routed_flat(&specs, &p.actions).unwrap(),
            &grid_t,
            Engine::Schedule,
        )
        .unwrap();
        let ps = curve.curves.p_success();
        let k = ps.len() - 1;
        let t_max = p.actions.t_max;
        let want_time: f64 = ps[..k]
            .iter()
            .map(|x| (1.0 - x) * p.actions.dt)
            .sum::<f64>()
            + (1.0 - ps[k]) * t_max;
        for (objective, d) in [
            (Objective::Time, None),
            (Objective::PSuccess, None),
            (Objective::Deadline, Some(60.0)),
        ] {
            let goal = Goal::new(objective, d, &p.actions);
            let e = goal.eval_specs(&specs);
            assert!((e.p_success - ps[k]).abs() < 1e-9, "{}", plan.strategy);
            assert!((e.p_deadline - ps[goal.deadline_step]).abs() < 1e-9);
            assert!(
                (e.expected_time - want_time).abs() < 1e-6,
                "{}: {} vs {want_time}",
                plan.strategy,
                e.expected_time
            );
            // Back with a helper at all: the same engine's curve on a horizon past the end of
            // every child's law (each wait at most 2·t_max; the searches and returns here are
            // far shorter than 4·t_max).
            let long = TimeGrid::new(6.0 * t_max * specs.len() as f64, p.actions.dt).unwrap();
            let all = analyze(
                &routed_flat(&specs, &p.actions).unwrap(),
                &long,
                Engine::Schedule,
            )
            .unwrap();
            let eventual = *all.curves.p_success().last().unwrap();
            assert!(
                (e.p_eventual - eventual).abs() < 1e-9,
                "{}: {} vs {eventual}",
                plan.strategy,
                e.p_eventual
            );
            assert!(e.p_eventual >= e.p_success - 1e-12);
        }
    }
}

/// The objective value of a plan under `p`'s objective, and whether it meets the constraint.
fn value_of(goal: &Goal, plan: &Plan) -> Eval {
    goal.eval_specs(&plan.child_specs())
}

fn never_worse(case: u64, objective: Objective, budget: usize) {
    let grid = office(0.25);
    let space = PlanningSpace::new(&grid, 0.3).unwrap();
    let field = rates(1000 + case);
    let mut rng = ChaCha8Rng::seed_from_u64(case);
    let help = free_point(&space, &mut rng);
    let p = params(objective, 4, 3, budget);
    let ctx = HelpContext::new(&space, &field, help, &p).unwrap();
    let plans = ctx.plan_all(&Strategy::ALL, case).unwrap();
    let opt_plan = plans.last().unwrap();
    assert_eq!(opt_plan.strategy, Strategy::PsbtOpt);
    let stats = opt_plan.optimiser.as_ref().unwrap();
    // The start trees are scored even when the budget is smaller.
    assert!(stats.trees_scored <= budget + 7);
    let mut goal = Goal::new(objective, p.deadline, &p.actions);
    if objective == Objective::Time {
        let psbt = value_of(&goal, &plans[0]);
        goal.p_min = psbt.p_success;
        goal.eventual_min = psbt.p_eventual;
    }
    let mine = value_of(&goal, opt_plan);
    assert!(goal.feasible(&mine), "case {case}: {mine:?}");
    if objective == Objective::Time {
        // Never less often than PSBT, by t_max and at all.
        let psbt = value_of(&goal, &plans[0]);
        assert!(mine.p_success >= psbt.p_success - 1e-12, "case {case}");
        assert!(mine.p_eventual >= psbt.p_eventual - 1e-12, "case {case}");
    }
    assert!((goal.reported(&mine) - stats.value).abs() < 1e-9);
    for b in &plans[..7] {
        let e = value_of(&goal, b);
        assert!(
            !goal.better(&e, usize::MAX, &mine, 0),
            "case {case} {objective:?}: {} scores {e:?} above psbt-opt's {mine:?}",
            b.strategy
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, .. ProptestConfig::default() })]
    #[test]
    fn never_worse_than_a_baseline(case in 0u64..10_000, which in 0usize..3, budget in 1usize..400) {
        let objective = [Objective::PSuccess, Objective::Deadline, Objective::Time][which];
        never_worse(case, objective, budget);
    }
}

#[test]
fn same_seed_same_plan_on_any_thread_count() {
    let grid = office(0.2);
    let space = PlanningSpace::new(&grid, 0.3).unwrap();
    let field = rates(77);
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    let help = free_point(&space, &mut rng);
    // n = 8 and 6 extra places: 105 pairs of paths, planned in parallel.
    let p = params(Objective::Time, 8, 6, 400);
    let ctx = HelpContext::new(&space, &field, help, &p).unwrap();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let plan = pool.install(|| ctx.plan(Strategy::PsbtOpt, 5).unwrap());
        let mut stats = plan.optimiser.clone().unwrap();
        stats.search_ms = 0.0;
        stats.pool_ms = 0.0;
        format!(
            "{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}",
            plan.tree,
            plan.order,
            plan.actions.places,
            plan.actions.waits,
            plan.child_specs(),
            plan.warnings,
            stats
        )
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(1));
}
