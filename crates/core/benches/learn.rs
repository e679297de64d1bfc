//! Learning the people model from a day of robot logs: 864 000 poses (10 Hz for 24 h) and one
//! million track points, on a 50 m × 25 m floor with 1 m cells (docs/design.md §12: `learn`
//! should handle a million track points in seconds).
//!
//! `cargo bench -p person-search-core --bench learn`. Fixed seed; every run checks the number of
//! counted events and the observed cell-seconds (for the found-person layer: its statistics)
//! against the values of the first run.

use std::sync::LazyLock;

use person_search_core::grid::{GridGeometry, Occupancy, OccupancyGrid, Point};
use person_search_core::model::{
    FoundParams, FoundStats, LearnParams, LearnStats, ModelParams, PeopleModel, Pose, TrackPoint,
    free_cells, learn_found_from_robot, learn_from_robot,
};
use person_search_core::sight::{Sight, Sightlines};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

struct Case {
    model: PeopleModel,
    free: Vec<bool>,
    poses: Vec<Pose>,
    tracks: Vec<TrackPoint>,
    expected: LearnStats,
    sight: Sightlines,
    expected_found: FoundStats,
}

fn build() -> Case {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let g = GridGeometry::new(500, 250, 0.1, [0.0, 0.0, 0.0]).unwrap();
    let mut cells = vec![Occupancy::Free; g.len()];
    // Outer walls and one inner wall with a door.
    for j in 0..250 {
        for i in 0..500 {
            if i < 2 || j < 2 || i >= 498 || j >= 248 || (i == 250 && !(100..130).contains(&j)) {
                cells[g.index(i, j)] = Occupancy::Occupied;
            }
        }
    }
    let map = OccupancyGrid::from_cells(g, cells).unwrap();
    let model = PeopleModel::over_map(&map, &ModelParams::default()).unwrap();
    let free = free_cells(&map, model.geometry());
    // The robot drives between random goals at 0.5 m/s and waits 0–60 s at each, at 10 Hz.
    let mut poses = Vec::with_capacity(864_000);
    let mut at = Point::new(10.0, 10.0);
    let mut t = 0.0;
    let mut k = 0u32;
    while k < 864_000 {
        let goal = Point::new(rng.random_range(1.0..49.0), rng.random_range(1.0..24.0));
        let steps = (at.distance(goal) / 0.05).ceil().max(1.0) as u32;
        let wait = rng.random_range(0..600u32);
        for s in 0..steps + wait {
            let p = at.lerp(goal, f64::from(s.min(steps)) / f64::from(steps));
            t = f64::from(k) * 0.1;
            poses.push(Pose {
                t,
                x: p.x,
                y: p.y,
                yaw: None,
            });
            k += 1;
            if k == 864_000 {
                break;
            }
        }
        at = goal;
    }
    // 40 000 people tracks of 25 points (0.5 s apart): walkers and sitters all over the day.
    let mut tracks = Vec::with_capacity(1_000_000);
    for id in 0..40_000u64 {
        let t0 = rng.random_range(0.0..t - 13.0);
        let (x0, y0) = (rng.random_range(0.5..49.5), rng.random_range(0.5..24.5));
        let walking = rng.random::<f64>() < 0.6;
        let (vx, vy) = if walking {
            (rng.random_range(-1.2..1.2), rng.random_range(-0.6..0.6))
        } else {
            (0.0, 0.0)
        };
        for s in 0..25 {
            let dt = f64::from(s) * 0.5;
            tracks.push(TrackPoint {
                t: t0 + dt,
                track: id,
                x: (x0 + vx * dt).clamp(0.1, 49.9),
                y: (y0 + vy * dt).clamp(0.1, 24.9),
            });
        }
    }
    tracks.sort_by(|a, b| a.t.total_cmp(&b.t));
    let mut m = model.clone();
    let expected = learn_from_robot(
        &mut m,
        &free,
        &poses,
        &tracks,
        &LearnParams::default(),
        &mut |_, _| {},
    )
    .unwrap();
    let sight = Sightlines::new(&map, Sight::Walls);
    let mut f = model.clone();
    let expected_found = learn_found_from_robot(
        &mut f,
        &sight,
        &free,
        &poses,
        &tracks,
        &LearnParams::default(),
        &FoundParams::default(),
    )
    .unwrap();
    Case {
        model,
        free,
        poses,
        tracks,
        expected,
        sight,
        expected_found,
    }
}

static CASE: LazyLock<Case> = LazyLock::new(build);

#[divan::bench(sample_count = 10, sample_size = 1)]
fn learn_day_of_logs(bencher: divan::Bencher) {
    let c = &*CASE;
    assert_eq!((c.poses.len(), c.tracks.len()), (864_000, 1_000_000));
    bencher
        .with_inputs(|| c.model.clone())
        .bench_local_values(|mut model| {
            let st = learn_from_robot(
                &mut model,
                &c.free,
                &c.poses,
                &c.tracks,
                &LearnParams::default(),
                &mut |_, _| {},
            )
            .unwrap();
            assert_eq!(st.counted_events, c.expected.counted_events);
            assert_eq!(st.cell_seconds, c.expected.cell_seconds);
            assert!(st.counted_events > 10_000 && st.steps == 86_400);
            model
        });
}

/// The found-person layer from the same day of logs (virtual observers for waiting and for
/// searching in eight headings, `docs/found-model.md`).
#[divan::bench(sample_count = 3, sample_size = 1)]
fn learn_found_layer_day_of_logs(bencher: divan::Bencher) {
    let c = &*CASE;
    bencher
        .with_inputs(|| c.model.clone())
        .bench_local_values(|mut model| {
            let st = learn_found_from_robot(
                &mut model,
                &c.sight,
                &c.free,
                &c.poses,
                &c.tracks,
                &LearnParams::default(),
                &FoundParams::default(),
            )
            .unwrap();
            assert_eq!(st, c.expected_found);
            assert!(st.arrivals > 100.0 && st.search_finds > 1000.0);
            model
        });
}

fn main() {
    divan::main();
}
