//! Tests of the truth sampler.

use super::super::truth::{
    Area, AreaKind, Endpoint, EndpointKind, Flow, ProfilePoint, Stay, TRUTH_SCHEMA, TimeConvention,
    Walking, Weighted,
};
use super::*;
use person_search_core::grid::GridGeometry;

/// A 12 m × 6 m room with a wall across the middle and a door in it.
fn room() -> OccupancyGrid {
    let g = GridGeometry::new(240, 120, 0.05, [0.0; 3]).unwrap();
    let mut cells = vec![Occupancy::Free; g.len()];
    for j in 0..120 {
        for i in 0..240 {
            let wall_outer = i < 4 || j < 4 || i >= 236 || j >= 116;
            let wall_mid = (118..122).contains(&i) && !(20..50).contains(&j);
            if wall_outer || wall_mid {
                cells[g.index(i, j)] = Occupancy::Occupied;
            }
        }
    }
    OccupancyGrid::from_cells(g, cells).unwrap()
}

fn truth(stay: bool) -> Truth {
    let ep = |name: &str, x, y| Endpoint {
        name: name.into(),
        kind: EndpointKind::Entrance,
        x,
        y,
    };
    let w = |e: &str| Weighted {
        endpoint: e.into(),
        weight: 1.0,
    };
    Truth {
        schema: TRUTH_SCHEMA.into(),
        description: String::new(),
        seed: 0,
        time: TimeConvention::default(),
        walking: Walking::default(),
        endpoints: vec![ep("west", 1.0, 4.5), ep("east", 11.0, 4.5)],
        areas: vec![Area {
            name: "bench".into(),
            kind: AreaKind::SittingArea,
            seats: vec![[3.0, 1.0], [4.0, 1.0]],
        }],
        flows: vec![Flow {
            name: "f".into(),
            profile: vec![
                ProfilePoint {
                    at: 0.0,
                    per_hour: 120.0,
                },
                ProfilePoint {
                    at: 7200.0,
                    per_hour: 120.0,
                },
            ],
            origins: vec![w("west"), w("east")],
            stay: stay.then(|| Stay {
                area: "bench".into(),
                dwell: Dwell::LogNormal {
                    median_s: 120.0,
                    sigma: 0.3,
                    min_s: 30.0,
                    max_s: 300.0,
                },
            }),
            destinations: vec![w("west"), w("east")],
            return_to_origin: 0.0,
        }],
        expected: None,
    }
}

#[test]
fn walkers_stay_in_free_space_and_cross_the_door() {
    let grid = room();
    let s = TruthSampler::new(&truth(false), &grid).unwrap();
    let mut rng = sub_rng(3, &[]);
    let people = s.sample(0.0, 7200.0, &mut rng);
    // About 240 persons in two hours.
    assert!((180..300).contains(&people.len()), "{}", people.len());
    for p in &people {
        assert_ne!(p.origin(), p.destination());
        let mut t = p.appear();
        while t <= p.vanish() {
            let q = p.position(t).unwrap();
            assert_eq!(
                grid.at(q),
                Occupancy::Free,
                "person {} at {q} (t {t})",
                p.id()
            );
            t += 0.05;
        }
        // They cross the wall at x = 6 through the door (y in 1..2.5).
        let a = p.position(p.appear()).unwrap();
        let b = p.position(p.vanish()).unwrap();
        assert!((a.x - 6.0).signum() != (b.x - 6.0).signum());
        assert!(p.position(p.appear() - 0.1).is_none());
        assert!(p.position(p.vanish() + 0.1).is_none());
    }
    // Walking speeds are plausible: the straight-line distance over the time.
    for p in &people {
        let a = p.position(p.appear()).unwrap();
        let b = p.position(p.vanish()).unwrap();
        let v = a.distance(b) / (p.vanish() - p.appear());
        assert!(v < 1.75, "speed {v}");
    }
}

#[test]
fn same_seed_same_people_and_windows_agree() {
    let grid = room();
    let s = TruthSampler::new(&truth(true), &grid).unwrap();
    let a = s.sample_seeded(11, 0.0, 7200.0, &mut PathCache::default());
    let b = s.sample_seeded(11, 0.0, 7200.0, &mut PathCache::default());
    assert_eq!(a.len(), b.len());
    for (p, q) in a.iter().zip(&b) {
        assert_eq!(p.appear(), q.appear());
        assert_eq!(p.position(p.appear() + 3.0), q.position(q.appear() + 3.0));
    }
    // A sub-window sees the same persons (those overlapping it).
    let sub = s.sample_seeded(11, 3000.0, 3100.0, &mut PathCache::default());
    let overlapping: Vec<_> = a
        .iter()
        .filter(|p| p.appear() <= 3100.0 && p.vanish() >= 3000.0)
        .collect();
    assert_eq!(sub.len(), overlapping.len());
    for (p, q) in sub.iter().zip(overlapping) {
        assert_eq!(p.appear(), q.appear());
        assert_eq!(p.position(3050.0), q.position(3050.0));
    }
    let c = s.sample_seeded(12, 0.0, 7200.0, &mut PathCache::default());
    assert!(c.len() != a.len() || c[0].appear() != a[0].appear());
}

#[test]
fn sitters_sit_on_free_seats() {
    let grid = room();
    let s = TruthSampler::new(&truth(true), &grid).unwrap();
    let people = s.sample_seeded(5, 0.0, 7200.0, &mut PathCache::default());
    assert!(!people.is_empty());
    for p in &people {
        let st = p.stay().unwrap();
        assert!(st.arrive >= p.appear() && st.leave >= st.arrive && p.vanish() >= st.leave);
        let d = st.leave - st.arrive;
        assert!((30.0..=300.0 + 1e-9).contains(&d), "dwell {d}");
        let mid = 0.5 * (st.arrive + st.leave);
        assert!(p.is_seated(mid));
        assert!(p.position(mid).unwrap().distance(st.at) < 1e-9);
        assert!(st.at.distance(Point::new(3.0 + st.seat as f64, 1.0)) <= 0.1 + 1e-9);
        let mut t = p.appear();
        while t <= p.vanish() {
            assert_eq!(grid.at(p.position(t).unwrap()), Occupancy::Free);
            t += 0.1;
        }
    }
    assert!(s.max_lifetime() >= 300.0);
}

#[test]
fn unreachable_seat_is_refused() {
    let grid = room();
    let mut t = truth(true);
    t.areas[0].seats.push([0.05, 0.05]);
    let e = TruthSampler::new(&t, &grid).unwrap_err().to_string();
    assert!(e.contains("seat 2"), "{e}");
}

#[test]
fn arrivals_follow_the_profile() {
    let p = Piece {
        s0: 0.0,
        len: 100.0,
        r0: 0.0,
        r1: 2.0,
        cum0: 0.0,
    };
    assert!((p.area() - 100.0).abs() < 1e-12);
    // Cumulative intensity x^2/100: half the mass is reached at x = sqrt(5000).
    assert!((p.invert(50.0) - 5000f64.sqrt()).abs() < 1e-9);
    assert!((p.invert(100.0) - 100.0).abs() < 1e-9);
    let flat = Piece {
        s0: 0.0,
        len: 10.0,
        r0: 1.0,
        r1: 1.0,
        cum0: 0.0,
    };
    assert!((flat.invert(4.0) - 4.0).abs() < 1e-12);
}
