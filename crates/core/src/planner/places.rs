//! Admissible cells and place sampling (paper §IV-B, docs/design.md §7).

use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

use crate::grid::Point;
use crate::model::RateField;
use crate::planning::{DistanceField, PlanningSpace};

/// A model cell that may become a place: observed, with a positive rate, reachable from the help
/// location within the distance limit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AdmissibleCell {
    /// Flat index of the model cell.
    pub cell: usize,
    /// The cell's admissible rate λ (events per second).
    pub rate: f64,
    /// The place's position: the cell centre, or the nearest reachable free point inside the
    /// cell when the centre is not free.
    pub point: Point,
    /// Planning-space cell of `point`.
    pub plan_cell: usize,
    /// Path distance from the help location, in metres.
    pub distance: f64,
}

/// The admissible cells of a rate field for a help location whose distance field is `field`
/// (docs/design.md §7): admissible rate > 0 (so observed), a free point inside the cell reachable from the
/// help location, path distance at most `max_distance`. In flat cell order.
pub fn admissible_cells(
    rates: &RateField,
    space: &PlanningSpace,
    field: &DistanceField,
    max_distance: f64,
) -> Vec<AdmissibleCell> {
    let mg = rates.geometry();
    let sg = space.geometry();
    let region = space.component(field.source());
    let half = mg.resolution() / 2.0;
    let mut out = Vec::new();
    for cell in rates.positive_cells() {
        let centre = mg.index_centre(cell);
        let found = sg
            .index_of(centre)
            .filter(|&k| field.reaches(k))
            .map(|k| (k, sg.index_centre(k)))
            .or_else(|| {
                // The nearest reachable free point within the model cell's square.
                space
                    .snap(
                        "place",
                        centre,
                        half * std::f64::consts::SQRT_2,
                        Some(region),
                    )
                    .ok()
                    .filter(|s| mg.index_of(s.point) == Some(cell))
                    .map(|s| (s.cell, s.point))
            });
        let Some((k, point)) = found else { continue };
        let Some(distance) = field.distance_within_m(k) else {
            continue;
        };
        if distance <= max_distance {
            out.push(AdmissibleCell {
                cell,
                rate: rates.rate(cell),
                point,
                plan_cell: k,
                distance,
            });
        }
    }
    out
}

/// Roulette-wheel sampling without replacement, probability ∝ λ, until `n` places are chosen or
/// the cells run out. A pick closer than `min_separation` (the detection radius r) to an earlier
/// pick keeps only the one with the larger λ (the earlier one on a tie), as the paper says.
/// Returns indices into `cells`, in the order they were chosen.
pub fn sample_places<R: Rng + ?Sized>(
    cells: &[AdmissibleCell],
    n: usize,
    min_separation: f64,
    rng: &mut R,
) -> Vec<usize> {
    let mut pool: Vec<usize> = (0..cells.len()).collect();
    let mut total: f64 = cells.iter().map(|c| c.rate).sum();
    let mut picks: Vec<usize> = Vec::new();
    while picks.len() < n && !pool.is_empty() && total > 0.0 {
        let mut target = rng.random::<f64>() * total;
        let mut pos = pool.len() - 1;
        for (p, &c) in pool.iter().enumerate() {
            target -= cells[c].rate;
            if target < 0.0 {
                pos = p;
                break;
            }
        }
        let c = pool.remove(pos);
        total = pool.iter().map(|&k| cells[k].rate).sum();
        let near = picks
            .iter()
            .position(|&q| cells[q].point.distance(cells[c].point) < min_separation);
        match near {
            Some(q) if cells[c].rate > cells[picks[q]].rate => picks[q] = c,
            Some(_) => {}
            None => picks.push(c),
        }
    }
    picks
}

/// `n` cells sampled uniformly without replacement (the `rnd` baseline), keeping picks at
/// least `min_separation` apart. Indices into `cells`.
pub fn sample_uniform<R: Rng + ?Sized>(
    cells: &[AdmissibleCell],
    n: usize,
    min_separation: f64,
    rng: &mut R,
) -> Vec<usize> {
    let mut pool: Vec<usize> = (0..cells.len()).collect();
    let mut picks: Vec<usize> = Vec::new();
    while picks.len() < n && !pool.is_empty() {
        let c = pool.remove(rng.random_range(0..pool.len()));
        if picks
            .iter()
            .all(|&q| cells[q].point.distance(cells[c].point) >= min_separation)
        {
            picks.push(c);
        }
    }
    picks
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn cell(k: usize, x: f64, rate: f64) -> AdmissibleCell {
        AdmissibleCell {
            cell: k,
            rate,
            point: Point::new(x, 0.0),
            plan_cell: k,
            distance: x.abs(),
        }
    }

    #[test]
    fn roulette_frequencies_follow_the_rates() {
        let cells = vec![cell(0, 0.0, 1.0), cell(1, 10.0, 3.0)];
        let mut first = [0usize; 2];
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        for _ in 0..20_000 {
            let p = sample_places(&cells, 1, 2.0, &mut rng);
            first[p[0]] += 1;
        }
        let frac = first[1] as f64 / 20_000.0;
        // Expected 0.75, σ ≈ 0.003.
        assert!((frac - 0.75).abs() < 0.012, "{frac}");
    }

    #[test]
    fn close_picks_keep_the_larger_rate() {
        // Two cells 1 m apart (closer than r = 2 m) and one far away.
        let cells = vec![cell(0, 0.0, 1.0), cell(1, 1.0, 5.0), cell(2, 20.0, 1.0)];
        for seed in 0..50 {
            let p = sample_places(&cells, 3, 2.0, &mut ChaCha8Rng::seed_from_u64(seed));
            assert!(!(p.contains(&0) && p.contains(&1)), "{p:?}");
            assert!(!p.contains(&0) || !p.contains(&1));
            // Cell 1 beats cell 0 whenever both were drawn; all three were drawn (n = 3).
            assert!(p.contains(&1) && p.contains(&2), "{p:?}");
        }
    }

    #[test]
    fn sampling_is_deterministic_and_bounded() {
        let cells: Vec<_> = (0..30)
            .map(|k| cell(k, 3.0 * k as f64, 1.0 + k as f64))
            .collect();
        let a = sample_places(&cells, 6, 2.0, &mut ChaCha8Rng::seed_from_u64(1));
        let b = sample_places(&cells, 6, 2.0, &mut ChaCha8Rng::seed_from_u64(1));
        assert_eq!(a, b);
        assert_eq!(a.len(), 6);
        let u = sample_uniform(&cells, 6, 2.0, &mut ChaCha8Rng::seed_from_u64(1));
        assert_eq!(u.len(), 6);
        assert!(sample_places(&[], 6, 2.0, &mut ChaCha8Rng::seed_from_u64(1)).is_empty());
    }
}
