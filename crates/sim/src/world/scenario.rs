//! The demo's truth people process: who comes, when, from where, and where they sit.
//!
//! Times of day follow a German university (lectures 90 min from a quarter past the hour, the
//! "akademisches Viertel"): lecture slots at 8:15, 10:15, 12:15, 14:15 and 16:15, each hall holding
//! a seeded selection of them with a seeded attendance. The flows:
//!
//! | flow | people | stay | profile |
//! |---|---|---|---|
//! | `pass_through` | entrances ↔ lifts | – | morning and evening peaks, 1/h at night |
//! | `office_traffic` | offices ↔ lifts, entrances, offices | – | 8:00–18:30 |
//! | `lecture_<hall>_<hhmm>` | entrances, lifts → hall seat → entrances, lifts | until the end + ≤ 5 min | arrivals 20 min before to 5 min after the start |
//! | `lunch` | everywhere → cafeteria table | median 22 min | 11:15–14:15, peak 12:15–12:45 |
//! | `coffee` | everywhere → counter queue | median 2.5 min | 7:30–19:00, peaks after lectures |
//! | `cafe_sit` | everywhere → cafeteria table | median 15 min | 8:30–18:30 |
//! | `study` | entrances, lifts → sitting area | median 35 min | 8:00–21:00 |
//! | `toilets` | offices, entrances, lifts → toilets | median 2.5 min | 7:30–19:30 |
//! | `storage` | offices, lifts → storage room | median 3 min | 9:00–16:00, 3.6 per day |

use super::building::Building;
use super::rng::{STREAM_LAYOUT, chance, sub_rng, uniform};
use super::truth::{
    Area, AreaKind, Dwell, Endpoint, EndpointKind, Flow, ProfilePoint, Stay, TRUTH_SCHEMA,
    TimeConvention, Truth, Walking, Weighted,
};
use person_search_core::grid::Point;

/// Seconds of day at `h:m`.
fn hm(h: u32, m: u32) -> f64 {
    f64::from(h * 3600 + m * 60)
}

fn profile(points: &[(u32, u32, f64)]) -> Vec<ProfilePoint> {
    points
        .iter()
        .map(|&(h, m, per_hour)| ProfilePoint {
            at: hm(h, m),
            per_hour,
        })
        .collect()
}

fn weights(list: &[(&str, f64)]) -> Vec<Weighted> {
    list.iter()
        .map(|&(e, w)| Weighted {
            endpoint: e.into(),
            weight: w,
        })
        .collect()
}

/// Millimetres are enough (and keep the file's numbers short).
fn mm(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

fn seats(points: &[Point]) -> Vec<[f64; 2]> {
    points.iter().map(|p| [mm(p.x), mm(p.y)]).collect()
}

fn log_normal(median_s: f64, sigma: f64, min_s: f64, max_s: f64) -> Dwell {
    Dwell::LogNormal {
        median_s,
        sigma,
        min_s,
        max_s,
    }
}

/// Lecture slots: start times of day (hour, minute).
const SLOTS: [(u32, u32); 5] = [(8, 15), (10, 15), (12, 15), (14, 15), (16, 15)];
/// Lecture length, seconds.
const LECTURE_S: f64 = 5400.0;

/// The truth process of the demo building for a seed.
pub fn demo_truth(b: &Building, seed: u64) -> Truth {
    let mut endpoints = vec![
        endpoint("entrance_w", EndpointKind::Entrance, b.entrances[0]),
        endpoint("entrance_e", EndpointKind::Entrance, b.entrances[1]),
    ];
    for (k, &p) in b.lifts.iter().enumerate() {
        endpoints.push(endpoint(&format!("lift_{}", k + 1), EndpointKind::Lift, p));
    }
    for (k, &p) in b.office_desks.iter().enumerate() {
        endpoints.push(endpoint(
            &format!("office_{}", k + 1),
            EndpointKind::Office,
            p,
        ));
    }
    let areas = vec![
        area("hall_a", AreaKind::LectureHall, &b.hall_seats[0]),
        area("hall_b", AreaKind::LectureHall, &b.hall_seats[1]),
        area("cafe_tables", AreaKind::Cafeteria, &b.cafe_seats),
        area("cafe_counter", AreaKind::Counter, &b.counter_queue),
        area("sitting", AreaKind::SittingArea, &b.sitting_seats),
        area("toilets", AreaKind::Toilets, &b.toilet_spots),
        area("storage", AreaKind::Storage, &b.storage_spots),
    ];
    let lifts = [("lift_1", 1.0), ("lift_2", 1.0), ("lift_3", 1.0)];
    let offices: Vec<(String, f64)> = (1..=5).map(|k| (format!("office_{k}"), 1.0)).collect();
    let with = |base: &[(&str, f64)], lift_w: f64, office_w: f64| {
        let mut v = weights(base);
        v.extend(lifts.iter().map(|&(l, _)| Weighted {
            endpoint: l.into(),
            weight: lift_w,
        }));
        if office_w > 0.0 {
            v.extend(offices.iter().map(|(o, _)| Weighted {
                endpoint: o.clone(),
                weight: office_w,
            }));
        }
        v
    };
    let everywhere = with(&[("entrance_w", 2.0), ("entrance_e", 2.0)], 1.5, 0.6);

    let mut flows = vec![
        Flow {
            name: "pass_through".into(),
            profile: profile(&[
                (0, 0, 1.0),
                (6, 30, 1.0),
                (7, 30, 25.0),
                (8, 0, 50.0),
                (9, 0, 30.0),
                (12, 0, 35.0),
                (13, 30, 35.0),
                (16, 30, 30.0),
                (17, 30, 45.0),
                (18, 30, 18.0),
                (20, 0, 6.0),
                (22, 0, 2.0),
                (23, 0, 1.0),
                (24, 0, 1.0),
            ]),
            origins: with(&[("entrance_w", 3.0), ("entrance_e", 2.5)], 1.0, 0.0),
            stay: None,
            destinations: with(&[("entrance_w", 3.0), ("entrance_e", 2.5)], 1.0, 0.0),
            return_to_origin: 0.0,
        },
        Flow {
            name: "office_traffic".into(),
            profile: profile(&[
                (7, 0, 0.0),
                (8, 0, 12.0),
                (12, 0, 10.0),
                (13, 30, 10.0),
                (17, 0, 12.0),
                (18, 30, 3.0),
                (19, 30, 0.0),
            ]),
            origins: with(&[("entrance_w", 1.0), ("entrance_e", 1.0)], 1.0, 1.0),
            stay: None,
            destinations: with(&[("entrance_w", 1.0), ("entrance_e", 1.0)], 1.0, 1.0),
            return_to_origin: 0.0,
        },
    ];

    // The lecture timetable (the same every day).
    let mut rng = sub_rng(seed, &[STREAM_LAYOUT, 1]);
    for hall in ["a", "b"] {
        let mut chosen: Vec<usize> = (0..SLOTS.len()).filter(|_| chance(&mut rng, 0.7)).collect();
        if chosen.len() < 2 {
            chosen = vec![1, 3];
        }
        for s in chosen {
            let (h, m) = SLOTS[s];
            let attendance = uniform(&mut rng, 35.0, 95.0).round();
            let start = hm(h, m);
            // A triangle from 20 min before to 5 min after the start, peaking 5 min before:
            // its integral (25 min × peak / 2) is the attendance.
            let peak = attendance * 2.0 / (25.0 / 60.0);
            flows.push(Flow {
                name: format!("lecture_{hall}_{h:02}{m:02}"),
                profile: vec![
                    ProfilePoint {
                        at: start - 1200.0,
                        per_hour: 0.0,
                    },
                    ProfilePoint {
                        at: start - 300.0,
                        per_hour: peak,
                    },
                    ProfilePoint {
                        at: start + 300.0,
                        per_hour: 0.0,
                    },
                ],
                origins: with(&[("entrance_w", 3.0), ("entrance_e", 2.5)], 1.2, 0.2),
                stay: Some(Stay {
                    area: format!("hall_{hall}"),
                    dwell: Dwell::Until {
                        time_of_day_s: start + LECTURE_S,
                        spread_s: 300.0,
                    },
                }),
                destinations: with(&[("entrance_w", 3.0), ("entrance_e", 2.5)], 1.2, 0.2),
                return_to_origin: 0.3,
            });
        }
    }

    flows.extend([
        Flow {
            name: "lunch".into(),
            profile: profile(&[
                (11, 15, 0.0),
                (11, 45, 50.0),
                (12, 15, 110.0),
                (12, 45, 110.0),
                (13, 15, 80.0),
                (13, 45, 40.0),
                (14, 15, 0.0),
            ]),
            origins: everywhere.clone(),
            stay: Some(Stay {
                area: "cafe_tables".into(),
                dwell: log_normal(1320.0, 0.45, 300.0, 4500.0),
            }),
            destinations: everywhere.clone(),
            return_to_origin: 0.5,
        },
        Flow {
            name: "coffee".into(),
            profile: profile(&[
                (7, 30, 0.0),
                (8, 0, 12.0),
                (9, 45, 25.0),
                (10, 15, 25.0),
                (11, 0, 12.0),
                (14, 0, 20.0),
                (15, 45, 30.0),
                (16, 30, 12.0),
                (18, 0, 4.0),
                (19, 0, 0.0),
            ]),
            origins: everywhere.clone(),
            stay: Some(Stay {
                area: "cafe_counter".into(),
                dwell: log_normal(150.0, 0.4, 40.0, 600.0),
            }),
            destinations: everywhere.clone(),
            return_to_origin: 0.6,
        },
        Flow {
            name: "cafe_sit".into(),
            profile: profile(&[
                (8, 30, 0.0),
                (9, 30, 6.0),
                (11, 0, 8.0),
                (14, 0, 12.0),
                (16, 0, 12.0),
                (17, 30, 4.0),
                (18, 30, 0.0),
            ]),
            origins: everywhere.clone(),
            stay: Some(Stay {
                area: "cafe_tables".into(),
                dwell: log_normal(900.0, 0.5, 180.0, 3600.0),
            }),
            destinations: everywhere,
            return_to_origin: 0.5,
        },
        Flow {
            name: "study".into(),
            profile: profile(&[
                (8, 0, 0.0),
                (9, 0, 8.0),
                (10, 0, 12.0),
                (12, 0, 7.0),
                (13, 30, 12.0),
                (16, 0, 12.0),
                (18, 0, 6.0),
                (20, 0, 2.0),
                (21, 0, 0.0),
            ]),
            origins: with(&[("entrance_w", 2.0), ("entrance_e", 3.0)], 1.7, 0.0),
            stay: Some(Stay {
                area: "sitting".into(),
                dwell: log_normal(2100.0, 0.6, 300.0, 9000.0),
            }),
            destinations: with(&[("entrance_w", 2.0), ("entrance_e", 3.0)], 1.7, 0.0),
            return_to_origin: 0.4,
        },
        Flow {
            name: "toilets".into(),
            profile: profile(&[
                (7, 30, 0.0),
                (8, 30, 8.0),
                (12, 0, 10.0),
                (14, 0, 10.0),
                (17, 0, 8.0),
                (18, 30, 2.0),
                (19, 30, 0.0),
            ]),
            origins: with(&[("entrance_w", 1.0), ("entrance_e", 0.5)], 0.5, 1.0),
            stay: Some(Stay {
                area: "toilets".into(),
                dwell: log_normal(150.0, 0.35, 40.0, 600.0),
            }),
            destinations: with(&[("entrance_w", 1.0), ("entrance_e", 0.5)], 0.5, 1.0),
            return_to_origin: 0.8,
        },
        Flow {
            name: "storage".into(),
            profile: profile(&[(9, 0, 0.0), (10, 0, 0.6), (15, 0, 0.6), (16, 0, 0.0)]),
            origins: with(&[], 0.5, 1.0),
            stay: Some(Stay {
                area: "storage".into(),
                dwell: log_normal(180.0, 0.5, 30.0, 900.0),
            }),
            destinations: with(&[], 0.5, 1.0),
            return_to_origin: 1.0,
        },
    ]);

    Truth {
        schema: TRUTH_SCHEMA.into(),
        description: "Truth people process of the person-search demo world: the ground floor \
                      of a university building (50 m x 25 m). Each flow is an inhomogeneous \
                      Poisson process of persons over the time of day (profile: persons per \
                      hour, linear between points); a person appears at an origin endpoint, \
                      walks the shortest path of the people's planning space, optionally stays \
                      at a free seat of an area for the dwell time, and walks to a destination \
                      endpoint."
            .into(),
        seed,
        time: TimeConvention::default(),
        walking: Walking::default(),
        endpoints,
        areas,
        flows,
        expected: None,
    }
}

fn endpoint(name: &str, kind: EndpointKind, p: Point) -> Endpoint {
    Endpoint {
        name: name.into(),
        kind,
        x: mm(p.x),
        y: mm(p.y),
    }
}

fn area(name: &str, kind: AreaKind, points: &[Point]) -> Area {
    Area {
        name: name.into(),
        kind,
        seats: seats(points),
    }
}
