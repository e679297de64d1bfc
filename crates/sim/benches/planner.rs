//! One complete plan on the demo world's 50 m × 25 m floor at 0.05 m (1000 × 500 cells), with
//! the whole-day model learned from one patrol day (seeded): n = 6 (`psbt`, `psbt-exact`),
//! 8, 10, 12 and 14. The analysis of the candidates alone is measured too. Before measuring, the
//! tree chosen by branch-and-bound is checked against full enumeration of all 2·3ⁿ − 1
//! candidates for every instance (n = 14 takes a while: 9.6 M trees on one thread), and every
//! iteration checks the tree again.
//!
//! `cargo bench -p person-search-sim --bench planner`.

use std::sync::LazyLock;

use person_search_core::model::{LearnParams, ModelParams, RateField};
use person_search_core::planner::candidates::{self, Search};
use person_search_core::planner::{Engine, HelpContext, PlannerParams, SearchTree, Strategy};
use person_search_core::planning::PlanningSpace;
use person_search_sim::world::{DemoParams, generate_demo};

struct Bench {
    space: PlanningSpace,
    rates: RateField,
    help: person_search_core::grid::Point,
}

static WORLD: LazyLock<Bench> = LazyLock::new(|| {
    let demo = generate_demo(
        &DemoParams {
            days: 1,
            rates: None,
            ..DemoParams::default()
        },
        |_| {},
    )
    .unwrap();
    let grid = demo.world.grid().clone();
    let params = ModelParams {
        bin_length: 86_400.0,
        ..ModelParams::default()
    };
    let (model, _) = demo.learn_model(&params, &LearnParams::default()).unwrap();
    let stor = demo.world.place("stor").unwrap();
    Bench {
        space: PlanningSpace::new(&grid, 0.3).unwrap(),
        rates: model.rate_field(0),
        help: person_search_core::grid::Point::new(stor.x, stor.y),
    }
});

/// The instances: (strategy, n) with the tree full enumeration chooses.
static EXPECTED: LazyLock<Vec<((Strategy, usize), SearchTree)>> = LazyLock::new(|| {
    let w = &*WORLD;
    let mut out = Vec::new();
    for (strategy, n) in [
        (Strategy::Psbt, 6),
        (Strategy::PsbtExact, 6),
        (Strategy::Psbt, 8),
        (Strategy::Psbt, 10),
        (Strategy::Psbt, 12),
        (Strategy::Psbt, 14),
    ] {
        let params = PlannerParams {
            places: n,
            ..PlannerParams::default()
        };
        let ctx = HelpContext::new(&w.space, &w.rates, w.help, &params).unwrap();
        let plan = ctx.plan(strategy, 7).unwrap();
        let full = candidates::choose(
            &plan.actions,
            &plan.order,
            strategy.engine(),
            &params,
            Search::Full,
        );
        assert_eq!(plan.tree.steps, full.steps, "{strategy} n = {n}");
        eprintln!(
            "{strategy} n = {n}: branch-and-bound chose the full enumeration's tree ({} children, \
             p = {:.6}; {} of {} trees analysed)",
            full.steps.len(),
            full.score.p_success,
            candidates::choose(
                &plan.actions,
                &plan.order,
                strategy.engine(),
                &params,
                Search::Pruned
            )
            .analysed,
            full.candidates
        );
        out.push(((strategy, n), plan.tree));
    }
    out
});

fn main() {
    LazyLock::force(&WORLD);
    LazyLock::force(&EXPECTED);
    divan::main();
}

fn plan(bencher: divan::Bencher, strategy: Strategy, places: usize) {
    let w = &*WORLD;
    let params = PlannerParams {
        places,
        ..PlannerParams::default()
    };
    let expect = &EXPECTED
        .iter()
        .find(|(k, _)| *k == (strategy, places))
        .expect("instance checked in EXPECTED")
        .1;
    bencher.bench_local(|| {
        let ctx = HelpContext::new(&w.space, &w.rates, w.help, &params).unwrap();
        let p = ctx.plan(strategy, 7).unwrap();
        assert_eq!(p.candidates, 2 * 3usize.pow(places as u32) - 1);
        assert_eq!(&p.tree, expect);
        p.candidates
    });
}

/// The whole `plan`: help-location setup (Dijkstra field, admissible cells), sampling, all
/// pairwise A* paths, actions, tour, the 1,457 candidates (dtmc), the choice.
#[divan::bench(sample_count = 30)]
fn psbt_n6(bencher: divan::Bencher) {
    plan(bencher, Strategy::Psbt, 6);
}

/// The same with the exact (schedule) engine ranking the candidates.
#[divan::bench(sample_count = 30)]
fn psbt_exact_n6(bencher: divan::Bencher) {
    plan(bencher, Strategy::PsbtExact, 6);
}

/// n = 8: 13,121 candidates.
#[divan::bench(sample_count = 10)]
fn psbt_n8(bencher: divan::Bencher) {
    plan(bencher, Strategy::Psbt, 8);
}

/// n = 10: 118,097 candidates.
#[divan::bench(sample_count = 10)]
fn psbt_n10(bencher: divan::Bencher) {
    plan(bencher, Strategy::Psbt, 10);
}

/// n = 12: 1,062,881 candidates.
#[divan::bench(sample_count = 10)]
fn psbt_n12(bencher: divan::Bencher) {
    plan(bencher, Strategy::Psbt, 12);
}

/// n = 14: 9,565,937 candidates.
#[divan::bench(sample_count = 5)]
fn psbt_n14(bencher: divan::Bencher) {
    plan(bencher, Strategy::Psbt, 14);
}

fn candidates(bencher: divan::Bencher, engine: Engine) {
    let w = &*WORLD;
    let params = PlannerParams::default();
    let ctx = HelpContext::new(&w.space, &w.rates, w.help, &params).unwrap();
    let plan = ctx.plan(Strategy::Psbt, 7).unwrap();
    let expect = plan.actions.best_candidate(&plan.order, engine, &params);
    bencher.bench_local(|| {
        let best = plan.actions.best_candidate(&plan.order, engine, &params);
        assert_eq!(best.tree, expect.tree);
        best.candidates
    });
}

/// Only the analysis of the 1,457 candidates with the paper's dtmc method (prefix sharing).
#[divan::bench(sample_count = 50)]
fn candidates_dtmc_n6(bencher: divan::Bencher) {
    candidates(bencher, Engine::Dtmc);
}

/// Only the analysis of the 1,457 candidates with the exact schedule engine.
#[divan::bench(sample_count = 50)]
fn candidates_schedule_n6(bencher: divan::Bencher) {
    candidates(bencher, Engine::Schedule);
}

/// The demo floor with the whole-day found-person layer (learned once, when first needed).
static FOUND: LazyLock<person_search_core::model::FoundField> = LazyLock::new(|| {
    let demo = generate_demo(
        &DemoParams {
            days: 1,
            rates: None,
            ..DemoParams::default()
        },
        |_| {},
    )
    .unwrap();
    let params = ModelParams {
        bin_length: 86_400.0,
        ..ModelParams::default()
    };
    let (model, _, _) = demo
        .learn_model_with_found(
            &params,
            &LearnParams::default(),
            &person_search_core::model::FoundParams::default(),
        )
        .unwrap();
    model.found_field(0).expect("the found layer was learned")
});

fn opt_plan(bencher: divan::Bencher, found: bool) {
    let w = &*WORLD;
    let params = PlannerParams::default();
    let make = || {
        if found {
            HelpContext::with_found(&w.space, &FOUND, w.help, &params).unwrap()
        } else {
            HelpContext::new(&w.space, &w.rates, w.help, &params).unwrap()
        }
    };
    let expect = make().plan(Strategy::PsbtOpt, 7).unwrap().tree;
    bencher.bench_local(|| {
        let p = make().plan(Strategy::PsbtOpt, 7).unwrap();
        assert_eq!(p.tree, expect);
        p.candidates
    });
}

/// The whole `psbt-opt` plan, n = 6, default objective (`time`) and budget, on the found-person
/// layer: the seven baselines' plans, the pool of places and its paths, the search
/// (`RAYON_NUM_THREADS=1` for one thread).
#[divan::bench(sample_count = 10)]
fn psbt_opt_plan(bencher: divan::Bencher) {
    opt_plan(bencher, true);
}

/// The same on the occurrence layer.
#[divan::bench(sample_count = 10)]
fn psbt_opt_plan_occurrence(bencher: divan::Bencher) {
    opt_plan(bencher, false);
}
