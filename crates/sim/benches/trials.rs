//! The simulated field trials of the paper's Table I on the demo world: 100 runs × all eight
//! strategies × the two help locations `stor` and `cafe` (1,600 runs: online planning, both
//! analyses of every plan, and the simulated execution among the truth's people), on rayon's
//! global pool (all cores), with the model learned from two patrol days as `learn` would.
//!
//! `cargo bench -p person-search-sim --bench trials`.

use std::sync::LazyLock;

use person_search_core::grid::OccupancyGrid;
use person_search_core::model::{LearnParams, ModelParams, PeopleModel};
use person_search_core::planner::{PlannerParams, Strategy};
use person_search_core::planning::PlanningSpace;
use person_search_sim::execution::people::People;
use person_search_sim::execution::sim::{Sight, SimWorld};
use person_search_sim::execution::trials::{
    HelpPlace, TrialInputs, TrialParams, run_trials, summarize,
};
use person_search_sim::world::{DemoParams, TruthSampler, generate_demo};

struct Bench {
    grid: OccupancyGrid,
    space: PlanningSpace,
    model: PeopleModel,
    people: People,
    places: Vec<HelpPlace>,
}

static WORLD: LazyLock<Bench> = LazyLock::new(|| {
    let demo = generate_demo(
        &DemoParams {
            days: 2,
            rates: None,
            ..DemoParams::default()
        },
        |_| {},
    )
    .unwrap();
    let grid = demo.world.grid().clone();
    let (model, _) = demo
        .learn_model(&ModelParams::default(), &LearnParams::default())
        .unwrap();
    let sampler = TruthSampler::new(demo.world.truth(), &grid).unwrap();
    let places = ["stor", "cafe"]
        .iter()
        .map(|n| HelpPlace {
            name: (*n).to_string(),
            point: demo.world.place(n).unwrap().point(),
        })
        .collect();
    Bench {
        space: PlanningSpace::new(&grid, 0.3).unwrap(),
        grid,
        model,
        people: People::Truth(Box::new(sampler)),
        places,
    }
});

fn main() {
    LazyLock::force(&WORLD);
    divan::main();
}

/// 1,600 runs: 100 per strategy and help location.
#[divan::bench(sample_count = 3)]
fn table_i_100_runs(bencher: divan::Bencher) {
    let w = &*WORLD;
    let world = SimWorld::new(&w.grid, &w.space, Sight::Walls);
    let planner = PlannerParams::default();
    let inputs = TrialInputs {
        world: &world,
        model: &w.model,
        planner: &planner,
        people: &w.people,
        places: &w.places,
    };
    let params = TrialParams {
        runs: 100,
        seed: 1,
        ..TrialParams::default()
    };
    bencher.bench_local(|| {
        let trials = run_trials(&inputs, &params, &|_, _| {}).unwrap();
        assert_eq!(trials.records.len(), 100 * Strategy::ALL.len() * 2);
        let rows = summarize(&trials, &Strategy::ALL);
        // Someone is found from both places, and never while waiting by `nw`.
        for p in 0..2 {
            assert!(rows.iter().any(|r| r.place == p && r.successes > 0));
        }
        assert!(
            rows.iter()
                .filter(|r| r.strategy == Strategy::Nw)
                .all(|r| r.found_waiting == 0)
        );
        trials.records.len()
    });
}
