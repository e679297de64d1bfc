//! The demo world: building it, resolving its truth on the map, one patrol day, one trial's
//! sample of people, and a day of the truth-rate estimate (fixed seed 1, results checked).
//!
//! `cargo bench -p person-search-sim --bench world`.

use std::sync::LazyLock;

use person_search_sim::world::{
    PathCache, Patrol, PatrolParams, PerceptionParams, RateParams, TruthSampler, World,
};

struct Case {
    world: World,
    sampler: TruthSampler,
    robot: Patrol,
    /// Track rows of day 0, checked on every run.
    rows: usize,
}

static CASE: LazyLock<Case> = LazyLock::new(|| {
    let world = World::generate(1);
    let sampler = TruthSampler::new(world.truth(), world.grid()).unwrap();
    let robot = Patrol::new(&world, PatrolParams::default(), PerceptionParams::default()).unwrap();
    let rows = robot
        .run_day(&sampler, 0, 1, 1, &mut PathCache::default())
        .tracks
        .len();
    Case {
        world,
        sampler,
        robot,
        rows,
    }
});

fn main() {
    LazyLock::force(&CASE);
    divan::main();
}

#[divan::bench(sample_count = 20)]
fn build_the_world() -> usize {
    let w = World::generate(1);
    assert_eq!(w.grid().counts(), CASE.world.grid().counts());
    w.truth().flows.len()
}

#[divan::bench(sample_count = 10)]
fn resolve_the_truth_on_the_map() -> f64 {
    let c = &*CASE;
    let s = TruthSampler::new(c.world.truth(), c.world.grid()).unwrap();
    assert_eq!(s.max_lifetime(), c.sampler.max_lifetime());
    s.max_lifetime()
}

#[divan::bench(sample_count = 10)]
fn patrol_one_day(bencher: divan::Bencher) {
    let c = &*CASE;
    bencher.bench_local(|| {
        let log = c
            .robot
            .run_day(&c.sampler, 0, 1, 1, &mut PathCache::default());
        assert_eq!(log.poses.len(), 360_001);
        assert_eq!(log.tracks.len(), c.rows);
        log.tracks.len()
    });
}

/// What the field-trial simulator does per run: the people of a 200 s window at a random time.
#[divan::bench(sample_count = 50)]
fn sample_a_trial_window(bencher: divan::Bencher) {
    let c = &*CASE;
    let mut cache = PathCache::default();
    let mut k = 0u64;
    bencher.bench_local(|| {
        k += 1;
        let t0 = 9.0 * 3600.0 + (k % 32) as f64 * 900.0;
        let people = c.sampler.sample_seeded(k, t0, t0 + 200.0, &mut cache);
        assert!(!people.is_empty());
        people.len()
    });
}

#[divan::bench(sample_count = 10)]
fn expected_rates_one_day(bencher: divan::Bencher) {
    let c = &*CASE;
    let params = RateParams {
        days: 1,
        ..RateParams::default()
    };
    bencher.bench_local(|| {
        let r = c.sampler.expected_rates(&params, 1);
        assert!(r.event_rate[12].iter().sum::<f64>() > 1.0);
        r.days
    });
}
