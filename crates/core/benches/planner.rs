//! One complete plan on the demo world's 50 m × 25 m floor at 0.05 m (1000 × 500 cells), with
//! the whole-day model learned from one patrol day: n = 6 (`psbt`, `psbt-exact`) and n = 10.
//! The analysis of the candidates alone is measured too.
//!
//! `cargo bench -p person-search-core --bench planner`.

use std::sync::LazyLock;

use person_search_core::model::{LearnParams, ModelParams, RateField};
use person_search_core::planner::{Engine, HelpContext, PlannerParams, Strategy};
use person_search_core::planning::PlanningSpace;
use person_search_core::world::{DemoParams, generate_demo};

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

fn main() {
    LazyLock::force(&WORLD);
    divan::main();
}

fn plan(bencher: divan::Bencher, strategy: Strategy, places: usize) {
    let w = &*WORLD;
    let params = PlannerParams {
        places,
        ..PlannerParams::default()
    };
    bencher.bench_local(|| {
        let ctx = HelpContext::new(&w.space, &w.rates, w.help, &params).unwrap();
        let p = ctx.plan(strategy, 7).unwrap();
        assert_eq!(p.candidates, 2 * 3usize.pow(places as u32) - 1);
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

/// n = 10: 118,097 candidates.
#[divan::bench(sample_count = 5)]
fn psbt_n10(bencher: divan::Bencher) {
    plan(bencher, Strategy::Psbt, 10);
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
