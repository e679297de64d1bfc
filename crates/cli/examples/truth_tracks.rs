//! Diagnostic: the demo truth's people as a tracks CSV (every 0.2 s, exact positions), for
//! checking the found-person estimator against perfectly observed people.
//!
//! `cargo run --release --example truth_tracks -- WORLD_DIR DAYS OUT.csv`

use std::fmt::Write as _;
use std::path::Path;

use person_search_io::map::load_map;
use person_search_sim::files::world::parse_truth;
use person_search_sim::world::{PathCache, TruthSampler};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let dir = Path::new(&args[1]);
    let days: u32 = args[2].parse()?;
    let map = load_map(&dir.join("map.yaml"))?;
    let text = std::fs::read_to_string(dir.join("truth.json"))?;
    let truth = parse_truth(&dir.join("truth.json"), &text)?;
    let sampler = TruthSampler::new(&truth, &map.grid)?;
    let mut cache = PathCache::default();
    let mut out = String::from("t,track_id,x,y\n");
    let mut id = 0u64;
    for day in 0..days {
        let (a, b) = (
            f64::from(day) * 86_400.0 + 8.0 * 3600.0,
            f64::from(day) * 86_400.0 + 18.0 * 3600.0,
        );
        let people = sampler.sample_seeded(1000 + u64::from(day), a, b, &mut cache);
        for p in people {
            id += 1;
            let (s, e) = (p.appear().max(a), p.vanish().min(b));
            let mut t = (s / 0.2).ceil() * 0.2;
            while t <= e {
                if let Some(q) = p.position(t) {
                    let _ = writeln!(out, "{t:.1},{id},{:.3},{:.3}", q.x, q.y);
                }
                t += 0.2;
            }
        }
    }
    std::fs::write(&args[3], out)?;
    Ok(())
}
