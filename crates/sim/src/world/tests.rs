//! Tests of the demo world: the map, the places, the truth and the patrol logs.

use std::collections::{BTreeMap, BTreeSet};
use std::sync::LazyLock;

use super::*;
use person_search_core::grid::{Occupancy, Point};
use person_search_core::model::{LearnParams, ModelParams};
use person_search_core::planning::PlanningSpace;

/// The default demo (2 days, seed 1), generated once for the tests that need the logs.
static DEMO: LazyLock<Demo> = LazyLock::new(|| {
    generate_demo(
        &DemoParams {
            rates: Some(RateParams {
                days: 10,
                ..RateParams::default()
            }),
            ..DemoParams::default()
        },
        |_| {},
    )
    .unwrap()
});

const REQUIRED_PLACES: [&str; 8] = [
    "stor",
    "cafe",
    "lift",
    "hall_a",
    "hall_b",
    "entrance_w",
    "entrance_e",
    "sitting",
];

#[test]
fn map_is_the_papers_size_and_connected() {
    for seed in [1, 2, 3, 17] {
        let world = World::generate(seed);
        let g = world.grid().geometry();
        assert_eq!((g.width(), g.height(), g.resolution()), (1000, 500, 0.05));
        assert_eq!(g.origin(), [0.0, 0.0, 0.0]);
        let space = PlanningSpace::new(world.grid(), 0.3).unwrap();
        let sizes = space.region_sizes();
        let main = world
            .place("entrance_w")
            .and_then(|p| g.index_of(p.point()))
            .map(|c| space.component(c))
            .unwrap();
        assert_eq!(
            world
                .place("entrance_e")
                .and_then(|p| g.index_of(p.point()))
                .map(|c| space.component(c)),
            Some(main)
        );
        // Every passable cell is reachable from the entrances (no region but the main one,
        // beyond specks of at most 0.05 m² in total).
        let others: usize = sizes
            .iter()
            .enumerate()
            .filter(|&(k, _)| k as u32 != main)
            .map(|(_, &n)| n)
            .sum();
        assert!(
            others as f64 * g.cell_area() <= 0.05,
            "seed {seed}: {} regions, {others} cells outside the main one",
            sizes.len()
        );
        // The main region covers most of the floor.
        assert!(sizes[main as usize] as f64 * g.cell_area() > 700.0);
    }
}

#[test]
fn every_room_is_reachable_by_the_robot() {
    for seed in [1, 5] {
        let world = World::generate(seed);
        let space = PlanningSpace::new(world.grid(), 0.3).unwrap();
        let g = *world.grid().geometry();
        let main = space.component(g.index_of(world.place("lift").unwrap().point()).unwrap());
        let kinds: BTreeSet<String> = world
            .building()
            .rooms
            .iter()
            .map(|r| format!("{:?}", r.kind))
            .collect();
        for kind in [
            "LectureHall",
            "Cafeteria",
            "SittingArea",
            "LiftLobby",
            "Storage",
            "Toilets",
            "Office",
            "Corridor",
        ] {
            assert!(kinds.contains(kind), "no {kind}");
        }
        let halls = world
            .building()
            .rooms
            .iter()
            .filter(|r| r.kind == RoomKind::LectureHall)
            .count();
        assert_eq!(halls, 2);
        for room in &world.building().rooms {
            let inside = (0..g.len()).any(|c| {
                space.is_passable(c)
                    && space.component(c) == main
                    && room.rect.contains(g.index_centre(c))
            });
            assert!(inside, "seed {seed}: the robot cannot enter {}", room.name);
        }
    }
}

#[test]
fn named_places_are_free_and_reachable() {
    for seed in [1, 2, 3, 17] {
        let world = World::generate(seed);
        let g = *world.grid().geometry();
        let space = PlanningSpace::new(world.grid(), 0.3).unwrap();
        let main = space.component(
            g.index_of(world.place("entrance_w").unwrap().point())
                .unwrap(),
        );
        for name in REQUIRED_PLACES {
            let p = world
                .place(name)
                .unwrap_or_else(|| panic!("no place {name}"));
            let cell = g.index_of(p.point()).unwrap();
            assert!(
                space.is_passable(cell),
                "seed {seed}: {name} at {} is not free",
                p.point()
            );
            assert_eq!(
                space.component(cell),
                main,
                "seed {seed}: {name} is unreachable"
            );
        }
        let room = |n: &str| {
            world
                .building()
                .rooms
                .iter()
                .find(|r| r.name == n)
                .unwrap()
                .rect
        };
        // `stor` is just outside the storage room's door (on the stub), `cafe` just outside the
        // cafeteria's west door.
        let stor = world.place("stor").unwrap().point();
        assert!(room("stub").contains(stor) && stor.x - room("storage").x1 < 1.5);
        let cafe = world.place("cafe").unwrap().point();
        assert!(room("corridor").contains(cafe) && room("cafeteria").y0 - cafe.y < 1.5);
        // The patrol's waypoints and dock are free too.
        for w in &world.building().patrol {
            let c = g.index_of(w.at).unwrap();
            assert!(
                space.is_passable(c) && space.component(c) == main,
                "{}",
                w.name
            );
        }
    }
}

#[test]
fn seeds_vary_the_details_only() {
    let a = World::generate(1);
    let b = World::generate(2);
    assert_ne!(a.grid(), b.grid());
    assert_eq!(a.grid(), World::generate(1).grid());
    // The rooms stay where they are.
    assert_eq!(a.building().rooms, b.building().rooms);
    for name in REQUIRED_PLACES {
        let d = a
            .place(name)
            .unwrap()
            .point()
            .distance(b.place(name).unwrap().point());
        assert!(d < 1.0, "{name} moved {d} m");
    }
}

#[test]
fn truth_resolves_on_the_map() {
    let world = World::generate(3);
    let truth = world.truth();
    truth.validate().unwrap();
    let sampler = TruthSampler::new(truth, world.grid()).unwrap();
    assert!(truth.flows.iter().any(|f| f.name.starts_with("lecture_a_")));
    assert!(truth.flows.iter().any(|f| f.name.starts_with("lecture_b_")));
    let per_day: f64 = truth.flows.iter().map(Flow::persons_per_day).sum();
    assert!(
        (1000.0..4000.0).contains(&per_day),
        "{per_day} persons per day"
    );
    // Lectures last 90 min, the longest sitting 2.5 h: nobody stays longer than that and the
    // walks.
    assert!((9000.0..11_000.0).contains(&sampler.max_lifetime()));
}

#[test]
fn people_walk_through_doors_never_through_walls() {
    let world = World::generate(1);
    let sampler = TruthSampler::new(world.truth(), world.grid()).unwrap();
    let people = sampler.sample_seeded(3, 11.5 * 3600.0, 12.5 * 3600.0, &mut PathCache::default());
    assert!(people.len() > 150, "{}", people.len());
    let mut checked = 0;
    for p in &people {
        let (t0, t1) = (p.appear().max(11.5 * 3600.0), p.vanish().min(12.5 * 3600.0));
        let mut t = t0;
        let mut last: Option<(f64, Point)> = None;
        while t <= t1 {
            let q = p.position(t).unwrap();
            assert_eq!(
                world.grid().at(q),
                Occupancy::Free,
                "person {} at {q}, t = {t}",
                p.id()
            );
            if let Some((tl, l)) = last {
                // No jumps: at most 1.7 m/s (and the settling on a seat).
                assert!(l.distance(q) <= (t - tl) * 1.75 + 0.15, "jump {l} -> {q}");
            }
            last = Some((t, q));
            checked += 1;
            // Sitting still needs fewer checks (but the last seconds of a stay are walked).
            t = match p.stay() {
                Some(s) if t >= s.arrive + 2.0 && t < s.leave - 2.0 => (t + 5.0).min(s.leave - 2.0),
                _ => t + 0.1,
            };
        }
    }
    assert!(checked > 100_000, "{checked}");
}

#[test]
fn seated_people_do_not_share_seats_when_there_is_room() {
    let world = World::generate(1);
    let sampler = TruthSampler::new(world.truth(), world.grid()).unwrap();
    let people = sampler.sample_seeded(
        8,
        12.0 * 3600.0,
        12.0 * 3600.0 + 1.0,
        &mut PathCache::default(),
    );
    let t = 12.0 * 3600.0;
    let mut taken: BTreeMap<(usize, usize), usize> = BTreeMap::new();
    for p in people.iter().filter(|p| p.is_seated(t)) {
        let s = p.stay().unwrap();
        *taken.entry((s.area, s.seat)).or_default() += 1;
    }
    let sitting = taken.values().sum::<usize>();
    assert!(sitting > 30, "{sitting} seated at noon");
    let shared = taken.values().filter(|&&n| n > 1).count();
    assert!(
        shared * 20 <= taken.len(),
        "{shared} of {} seats shared",
        taken.len()
    );
}

#[test]
fn truth_rates_are_high_at_the_cafe_and_low_at_the_storage_room() {
    let rates = DEMO.truth.expected.as_ref().unwrap();
    assert_eq!((rates.width, rates.height, rates.bins()), (50, 25, 24));
    let at = |name: &str, bin: usize| {
        rates.event_rate_in_disc(DEMO.world.place(name).unwrap().point(), 2.0, bin)
    };
    // Lunch at the cafeteria entrance.
    assert!(at("cafe", 12) > 0.1, "{}", at("cafe", 12));
    assert!(at("cafe", 12) > 2.0 * at("cafe", 9));
    for bin in 8..18 {
        assert!(at("cafe", bin) > 10.0 * at("stor", bin), "bin {bin}");
    }
    // Quiet nights: the whole floor at 3:00 sees fewer events than the cafe disc at noon.
    let night: f64 = rates.event_rate[3].iter().sum();
    assert!(night < 0.2 * at("cafe", 12), "night {night}");
    // Occupancy is highest in the lecture halls during lectures.
    assert!(
        rates
            .occupancy
            .iter()
            .flatten()
            .all(|&o| o >= 0.0 && o.is_finite())
    );
}

#[test]
fn patrol_logs_are_well_formed() {
    let demo = &*DEMO;
    assert_eq!(demo.days.len(), 2);
    let world = &demo.world;
    for day in &demo.days {
        let d0 = day.day as f64 * 86_400.0;
        assert_eq!(day.poses.len(), 360_001);
        assert_eq!(day.poses[0].t, d0 + 28_800.0);
        assert_eq!(day.poses.last().unwrap().t, d0 + 64_800.0);
        for w in day.poses.windows(2) {
            assert!(w[1].t > w[0].t);
            let step = (w[1].x - w[0].x).hypot(w[1].y - w[0].y);
            assert!(step <= 0.05 + 2e-3, "robot jumped {step} m at {}", w[0].t);
        }
        for p in &day.poses {
            let yaw = p.yaw.unwrap();
            assert!(yaw > -std::f64::consts::PI - 1e-9 && yaw <= std::f64::consts::PI + 1e-9);
            assert_eq!(world.grid().at(Point::new(p.x, p.y)), Occupancy::Free);
        }
        // Tracks: sorted by (t, id), within range of the robot, in the patrol hours.
        let pose_at = |t: f64| {
            let k = ((t - day.poses[0].t) * 10.0).round() as usize;
            let p = day.poses[k];
            assert!((p.t - t).abs() < 1e-6);
            Point::new(p.x, p.y)
        };
        for w in day.tracks.windows(2) {
            assert!((w[0].t, w[0].track) < (w[1].t, w[1].track));
        }
        for r in &day.tracks {
            let d = pose_at(r.t).distance(Point::new(r.x, r.y));
            assert!(d <= 5.2, "track {} at {d} m from the robot", r.track);
        }
        assert!(day.tracks.len() > 100_000, "{}", day.tracks.len());
        // Breaks: many more track ids than people seen.
        assert!(day.tracks_started > 3 * day.people_seen as u64);
        assert!(day.people_seen > 500 && day.people_seen < day.people);
    }
    // Ids continue across days.
    let last0 = demo.days[0].tracks.iter().map(|r| r.track).max().unwrap();
    let first1 = demo.days[1].tracks.iter().map(|r| r.track).min().unwrap();
    assert!(first1 > last0);
}

#[test]
fn busy_places_are_busy_in_the_logs() {
    let demo = &*DEMO;
    let near = |name: &str, hours: std::ops::Range<u32>| {
        let p = demo.world.place(name).unwrap().point();
        demo.tracks()
            .filter(|r| {
                let h = ((r.t % 86_400.0) / 3600.0) as u32;
                hours.contains(&h) && p.distance(Point::new(r.x, r.y)) < 2.0
            })
            .map(|r| r.track)
            .collect::<BTreeSet<_>>()
            .len()
    };
    let cafe = near("cafe", 11..14);
    let stor = near("stor", 11..14);
    assert!(cafe > 100, "{cafe} tracks near cafe at lunch");
    assert!(cafe >= 20 * stor.max(1), "cafe {cafe} vs stor {stor}");
    assert!(near("stor", 8..18) < 30);
    // Lunch is busier at the cafeteria than the early morning.
    assert!(cafe > 2 * near("cafe", 8..11));
}

/// Spearman's rank correlation (the library's, see `person_search_core::stats`).
fn spearman(a: &[f64], b: &[f64]) -> f64 {
    person_search_core::stats::spearman(a, b).expect("two non-constant samples")
}

#[test]
fn spearman_of_known_orders() {
    assert!((spearman(&[1.0, 2.0, 3.0], &[10.0, 20.0, 30.0]) - 1.0).abs() < 1e-12);
    assert!((spearman(&[1.0, 2.0, 3.0], &[3.0, 2.0, 1.0]) + 1.0).abs() < 1e-12);
    assert!((spearman(&[0.0, 0.0, 1.0, 2.0], &[0.0, 0.0, 5.0, 9.0]) - 1.0).abs() < 1e-12);
}

#[test]
fn learning_from_the_logs_recovers_the_truths_spatial_pattern() {
    let demo = &*DEMO;
    let truth = demo.truth.expected.as_ref().unwrap();
    let params = ModelParams::default();
    let (model, _) = demo.learn_model(&params, &LearnParams::default()).unwrap();
    let g = *model.geometry();
    let truth_at =
        |cell: usize, bin: usize| truth.event_rate_at(g.index_centre(cell), bin).unwrap();
    // (1) Every observed (cell, hour): the model's posterior mean against the truth's rate.
    // (2) The same with at least 10 minutes of observation.
    let (mut all, mut watched) = ((Vec::new(), Vec::new()), (Vec::new(), Vec::new()));
    for bin in 0..model.bins().count() {
        for cell in 0..model.cell_count() {
            if model.is_observed(cell, bin) {
                all.0.push(model.rate(cell, bin));
                all.1.push(truth_at(cell, bin));
                if model.observed_seconds(cell, bin) >= 600.0 {
                    watched.0.push(model.rate(cell, bin));
                    watched.1.push(truth_at(cell, bin));
                }
            }
        }
    }
    // (3) The spatial pattern: per cell, the rate over the patrol hours (events over observed
    // seconds, 8:00-18:00) against the truth's mean rate over those hours, for cells observed
    // at least 10 minutes.
    let mut pooled = (Vec::new(), Vec::new());
    for cell in 0..model.cell_count() {
        let (mut events, mut seconds, mut rate) = (0.0, 0.0, 0.0);
        for bin in 8..18 {
            events += model.alpha(cell, bin) - params.alpha0;
            seconds += model.beta(cell, bin) - params.beta0;
            rate += truth_at(cell, bin) / 10.0;
        }
        if seconds >= 600.0 {
            pooled.0.push(events / seconds);
            pooled.1.push(rate);
        }
    }
    let rho_all = spearman(&all.0, &all.1);
    let rho_watched = spearman(&watched.0, &watched.1);
    let rho_cells = spearman(&pooled.0, &pooled.1);
    eprintln!(
        "learned vs truth rates (Spearman): spatial pattern {rho_cells:.3} over {} cells; \
         {rho_watched:.3} over {} (cell, hour) pairs observed >= 10 min; {rho_all:.3} over all {} \
         observed (cell, hour) pairs",
        pooled.0.len(),
        watched.0.len(),
        all.0.len()
    );
    assert!(pooled.0.len() > 800 && all.0.len() > 5000);
    assert!(rho_cells > 0.85, "spatial pattern: Spearman {rho_cells}");
    assert!(
        rho_watched > 0.6,
        "watched (cell, hour): Spearman {rho_watched}"
    );
    assert!(
        rho_all > 0.4,
        "all observed (cell, hour): Spearman {rho_all}"
    );
    // Nothing is observed outside the patrol hours (8:00-18:00).
    for bin in (0..8).chain(18..24) {
        assert!((0..model.cell_count()).all(|c| !model.is_observed(c, bin)));
    }
}

#[test]
fn demo_is_deterministic_and_checks_its_parameters() {
    let params = DemoParams {
        days: 1,
        patrol: PatrolParams {
            start_s: 12.0 * 3600.0,
            end_s: 12.0 * 3600.0 + 600.0,
            ..PatrolParams::default()
        },
        rates: Some(RateParams {
            days: 1,
            ..RateParams::default()
        }),
        ..DemoParams::default()
    };
    let mut stages = Vec::new();
    let a = generate_demo(&params, |s| stages.push(s)).unwrap();
    let b = generate_demo(&params, |_| {}).unwrap();
    assert_eq!(
        stages,
        [
            DemoStage::World,
            DemoStage::Day { day: 0, days: 1 },
            DemoStage::Rates { days: 1 }
        ]
    );
    assert_eq!(a.days, b.days);
    assert_eq!(a.truth, b.truth);
    assert!(!a.days[0].tracks.is_empty());
    let c = generate_demo(
        &DemoParams {
            seed: 2,
            ..params.clone()
        },
        |_| {},
    )
    .unwrap();
    assert_ne!(a.days[0].tracks, c.days[0].tracks);
    let e = generate_demo(&DemoParams { days: 0, ..params }, |_| {}).unwrap_err();
    assert!(e.to_string().contains("0 patrol days"), "{e}");
}

#[test]
fn line_of_sight_matches_dense_sampling() {
    let world = World::generate(1);
    let b = world.building();
    let g = *world.grid().geometry();
    let mut rng = super::rng::sub_rng(9, &[]);
    let mut blocked = 0;
    for _ in 0..5000 {
        let a = Point::new(
            super::rng::uniform(&mut rng, 0.5, 49.5),
            super::rng::uniform(&mut rng, 0.5, 24.5),
        );
        let ang = std::f64::consts::TAU * super::rng::unit(&mut rng);
        let r = super::rng::uniform(&mut rng, 0.0, 5.0);
        let c = Point::new(a.x + r * ang.cos(), a.y + r * ang.sin());
        let fast = world.line_of_sight(a, c);
        let n = 4000;
        let dense = (0..=n).all(|k| {
            g.index_of(a.lerp(c, f64::from(k) / f64::from(n)))
                .is_some_and(|cell| !b.opaque[cell])
        });
        blocked += usize::from(!dense);
        assert_eq!(fast, dense, "{a} -> {c}");
    }
    assert!(blocked > 250, "{blocked}");
}

#[test]
fn samplers_and_people_can_be_shared_between_threads() {
    fn shared<T: Send + Sync>() {}
    shared::<World>();
    shared::<TruthSampler>();
    shared::<Person>();
    shared::<Patrol>();
    shared::<PathCache>();
}
