//! Parser fuzzing of the simulation's readers (issue 12; the others are fuzzed in
//! person-search-io): mutated and arbitrary bytes given to the truth and places JSON readers and
//! to the whole configuration, `[simulation]` included, never panic: each returns `Ok` or `Err`.
//!
//! Each target runs `FUZZ_CASES` cases (default 48); a longer run:
//! `FUZZ_CASES=20000 cargo test --release -p person-search-sim --test tests fuzz`. The mutations
//! are those of `crates/io/tests/fuzz_mutate.rs`, included by path.

use std::path::Path;

use proptest::prelude::*;

use crate::fuzz_mutate::{config, inputs};

const TRUTH: &str = r#"{"schema": "person-search/truth/1", "description": "fuzz", "seed": 1,
  "time": {"origin": "t is seconds since a start", "period": 86400.0},
  "walking": {"radius": 0.25, "clearance": 0.3, "speed_mean": 1.3, "speed_sd": 0.12,
    "speed_min": 0.9, "speed_max": 1.7, "lateral_sd": 0.35, "lateral_max": 0.8,
    "seat_jitter": 0.1},
  "endpoints": [{"name": "a", "kind": "entrance", "x": 2.0, "y": 5.0},
    {"name": "b", "kind": "entrance", "x": 8.0, "y": 5.0}],
  "areas": [],
  "flows": [{"name": "f", "profile": [{"at": 0.0, "per_hour": 10.0},
      {"at": 86400.0, "per_hour": 10.0}],
    "origins": [{"endpoint": "a", "weight": 1.0}],
    "destinations": [{"endpoint": "b", "weight": 1.0}], "return_to_origin": 0.0}]}"#;

proptest! {
    #![proptest_config(config())]

    #[test]
    fn fuzz_world_json_and_config(
        truth in inputs(TRUTH.as_bytes().to_vec()),
        places in inputs(br#"[{"name": "a", "x": 5.0, "y": 5.0}, {"name": "b", "x": 1, "y": 2}]"#.to_vec()),
        toml in inputs(person_search_sim::files::config::Config::defaults_toml().into_bytes()),
    ) {
        let text = |b: &[u8]| String::from_utf8_lossy(b).into_owned();
        let f = Path::new("fuzz.json");
        let _ = person_search_sim::files::world::parse_truth(f, &text(&truth));
        let _ = person_search_sim::files::world::parse_places(f, &text(&places));
        let _ = person_search_sim::files::config::parse_config("fuzz.toml", &text(&toml));
    }
}
