//! The open travelling-salesman problem of the planner (paper §IV-B, docs/design.md §7): visit every place
//! once, starting at node 0 (the help location), not returning.
//!
//! Two solvers: an exact dynamic program ([`held_karp`], O(2ⁿ·n²), for n ≤ [`MAX_EXACT`]) and
//! the paper's genetic algorithm ([`genetic`]: tournament selection, order crossover, swap and
//! inversion mutation, elitism; seeded). Costs may be asymmetric.

use rand::{Rng, RngExt};
use thiserror::Error;

/// Largest number of places (excluding the start) the exact solver accepts.
pub const MAX_EXACT: usize = 12;

/// Errors of the TSP solvers.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum TspError {
    /// The cost matrix is not square, has a non-finite or negative entry.
    #[error("TSP cost matrix is invalid: {0}")]
    BadCosts(String),
    /// Too many places for the exact solver.
    #[error("the exact TSP solver takes at most {MAX_EXACT} places, got {0}")]
    TooLarge(usize),
    /// The permutation is not a tour.
    #[error("not a tour: {0}")]
    NotATour(String),
}

/// An open TSP instance: `cost[i][j]` is the cost of going from node `i` to node `j`; node 0 is
/// the fixed start.
#[derive(Debug, Clone, PartialEq)]
pub struct OpenTsp {
    n: usize,
    cost: Vec<f64>,
}

impl OpenTsp {
    /// An instance from a square matrix (row = from, column = to). The diagonal is ignored.
    ///
    /// # Errors
    /// If the matrix is not square or has a negative or non-finite off-diagonal entry.
    pub fn new(cost: &[Vec<f64>]) -> Result<Self, TspError> {
        let n = cost.len();
        if n == 0 {
            return Err(TspError::BadCosts("no nodes (the start is node 0)".into()));
        }
        let mut flat = Vec::with_capacity(n * n);
        for (i, row) in cost.iter().enumerate() {
            if row.len() != n {
                return Err(TspError::BadCosts(format!(
                    "row {i} has {} entries, expected {n}",
                    row.len()
                )));
            }
            for (j, &c) in row.iter().enumerate() {
                if i != j && !(c.is_finite() && c >= 0.0) {
                    return Err(TspError::BadCosts(format!(
                        "cost[{i}][{j}] = {c} (expected a finite number >= 0)"
                    )));
                }
                flat.push(if i == j { 0.0 } else { c });
            }
        }
        Ok(Self { n, cost: flat })
    }

    /// Number of places to visit (nodes other than the start).
    pub fn places(&self) -> usize {
        self.n - 1
    }

    /// Cost from node `i` to node `j`.
    pub fn cost(&self, i: usize, j: usize) -> f64 {
        self.cost[i * self.n + j]
    }

    /// Cost of visiting `order` (place nodes, 1-based, each once) starting from node 0.
    ///
    /// # Errors
    /// If `order` is not a permutation of `1..=places`.
    pub fn tour_cost(&self, order: &[usize]) -> Result<f64, TspError> {
        self.check(order)?;
        Ok(self.cost_unchecked(order))
    }

    fn cost_unchecked(&self, order: &[usize]) -> f64 {
        let mut prev = 0;
        let mut total = 0.0;
        for &k in order {
            total += self.cost(prev, k);
            prev = k;
        }
        total
    }

    fn check(&self, order: &[usize]) -> Result<(), TspError> {
        let m = self.places();
        if order.len() != m {
            return Err(TspError::NotATour(format!(
                "{} nodes given, expected {m}",
                order.len()
            )));
        }
        let mut seen = vec![false; m + 1];
        for &k in order {
            if k == 0 || k > m || seen[k] {
                return Err(TspError::NotATour(format!(
                    "{order:?} is not a permutation of 1..={m}"
                )));
            }
            seen[k] = true;
        }
        Ok(())
    }
}

/// A solution: the visiting order of the places (node numbers 1..=n) and its cost.
#[derive(Debug, Clone, PartialEq)]
pub struct Tour {
    /// Place nodes in visiting order (node 0, the start, is implicit and first).
    pub order: Vec<usize>,
    /// Total cost.
    pub cost: f64,
}

/// The optimal open tour by the Held–Karp dynamic program.
///
/// Ties between equal-cost tours go to the lexicographically smallest order, so the result is
/// deterministic.
///
/// # Errors
/// [`TspError::TooLarge`] for more than [`MAX_EXACT`] places.
///
/// # Complexity
/// O(2ⁿ·n²) time, O(2ⁿ·n) memory: about 0.6 million steps for n = 12.
pub fn held_karp(tsp: &OpenTsp) -> Result<Tour, TspError> {
    let m = tsp.places();
    if m > MAX_EXACT {
        return Err(TspError::TooLarge(m));
    }
    if m == 0 {
        return Ok(Tour {
            order: Vec::new(),
            cost: 0.0,
        });
    }
    let full = (1usize << m) - 1;
    // best[set][last]: cheapest path from 0 through `set` (bit k = place k+1) ending at `last`.
    let mut best = vec![f64::INFINITY; (full + 1) * m];
    let mut from = vec![u8::MAX; (full + 1) * m];
    for k in 0..m {
        best[(1 << k) * m + k] = tsp.cost(0, k + 1);
    }
    for set in 1..=full {
        for last in 0..m {
            if set & (1 << last) == 0 {
                continue;
            }
            let here = best[set * m + last];
            if !here.is_finite() {
                continue;
            }
            for next in 0..m {
                if set & (1 << next) != 0 {
                    continue;
                }
                let s2 = set | (1 << next);
                let c = here + tsp.cost(last + 1, next + 1);
                let slot = s2 * m + next;
                // Strictly better, or equal and from a smaller predecessor (deterministic).
                if c < best[slot] || (c == best[slot] && (last as u8) < from[slot]) {
                    best[slot] = c;
                    from[slot] = last as u8;
                }
            }
        }
    }
    let mut end = 0;
    for last in 1..m {
        if best[full * m + last] < best[full * m + end] {
            end = last;
        }
    }
    let cost = best[full * m + end];
    let mut order = Vec::with_capacity(m);
    let mut set = full;
    let mut last = end;
    loop {
        order.push(last + 1);
        let prev = from[set * m + last];
        set &= !(1 << last);
        if prev == u8::MAX {
            break;
        }
        last = prev as usize;
    }
    order.reverse();
    Ok(Tour { order, cost })
}

/// Parameters of the genetic algorithm (plain data with documented defaults).
#[derive(Debug, Clone, PartialEq)]
pub struct GaParams {
    /// Individuals per generation (default: 60).
    pub population: usize,
    /// Generations (default: 150).
    pub generations: usize,
    /// Individuals chosen per tournament (default: 3).
    pub tournament: usize,
    /// Probability that a child comes from order crossover rather than a copy (default: 0.9).
    pub crossover: f64,
    /// Probability that a child is mutated (default: 0.3).
    pub mutation: f64,
    /// Best individuals copied unchanged into the next generation (default: 2).
    pub elites: usize,
}

impl Default for GaParams {
    fn default() -> Self {
        Self {
            population: 60,
            generations: 150,
            tournament: 3,
            crossover: 0.9,
            mutation: 0.3,
            elites: 2,
        }
    }
}

/// An open tour by the genetic algorithm the paper uses (after Davendra 2010): permutation
/// individuals, tournament selection, order crossover (OX1), swap or inversion mutation,
/// elitism. Deterministic for a given generator state. Its cost is never below the optimum,
/// and for a handful of places it almost always finds it.
///
/// # Errors
/// If a parameter is out of range (population < 2, tournament 0, probabilities outside [0, 1],
/// elites ≥ population).
pub fn genetic<R: Rng + ?Sized>(
    tsp: &OpenTsp,
    params: &GaParams,
    rng: &mut R,
) -> Result<Tour, TspError> {
    let p = params;
    if p.population < 2
        || p.tournament == 0
        || p.elites >= p.population
        || !(0.0..=1.0).contains(&p.crossover)
        || !(0.0..=1.0).contains(&p.mutation)
    {
        return Err(TspError::BadCosts(format!("invalid GA parameters {p:?}")));
    }
    let m = tsp.places();
    if m <= 1 {
        let order: Vec<usize> = (1..=m).collect();
        let cost = tsp.cost_unchecked(&order);
        return Ok(Tour { order, cost });
    }
    let mut pop: Vec<(f64, Vec<usize>)> = (0..p.population)
        .map(|_| {
            let mut perm: Vec<usize> = (1..=m).collect();
            shuffle(&mut perm, rng);
            (tsp.cost_unchecked(&perm), perm)
        })
        .collect();
    sort_population(&mut pop);
    for _ in 0..p.generations {
        let mut next: Vec<(f64, Vec<usize>)> = pop[..p.elites].to_vec();
        while next.len() < p.population {
            let a = tournament(&pop, p.tournament, rng);
            let mut child = if rng.random::<f64>() < p.crossover {
                let b = tournament(&pop, p.tournament, rng);
                order_crossover(&pop[a].1, &pop[b].1, rng)
            } else {
                pop[a].1.clone()
            };
            if rng.random::<f64>() < p.mutation {
                mutate(&mut child, rng);
            }
            next.push((tsp.cost_unchecked(&child), child));
        }
        pop = next;
        sort_population(&mut pop);
    }
    let (cost, order) = pop.swap_remove(0);
    Ok(Tour { order, cost })
}

fn sort_population(pop: &mut [(f64, Vec<usize>)]) {
    pop.sort_by(|a, b| a.0.total_cmp(&b.0).then_with(|| a.1.cmp(&b.1)));
}

fn shuffle<R: Rng + ?Sized>(v: &mut [usize], rng: &mut R) {
    for i in (1..v.len()).rev() {
        let j = rng.random_range(0..=i);
        v.swap(i, j);
    }
}

fn tournament<R: Rng + ?Sized>(pop: &[(f64, Vec<usize>)], k: usize, rng: &mut R) -> usize {
    // The population is sorted, so the smallest index drawn is the fittest.
    (0..k)
        .map(|_| rng.random_range(0..pop.len()))
        .min()
        .unwrap_or(0)
}

/// Order crossover (OX1): a slice of `a` kept in place, the rest filled in `b`'s order.
fn order_crossover<R: Rng + ?Sized>(a: &[usize], b: &[usize], rng: &mut R) -> Vec<usize> {
    let m = a.len();
    let mut i = rng.random_range(0..m);
    let mut j = rng.random_range(0..m);
    if i > j {
        std::mem::swap(&mut i, &mut j);
    }
    let mut child = vec![0usize; m];
    let mut used = vec![false; m + 1];
    for k in i..=j {
        child[k] = a[k];
        used[a[k]] = true;
    }
    let mut pos = (j + 1) % m;
    for off in 0..m {
        let gene = b[(j + 1 + off) % m];
        if !used[gene] {
            child[pos] = gene;
            used[gene] = true;
            pos = (pos + 1) % m;
        }
    }
    child
}

fn mutate<R: Rng + ?Sized>(v: &mut [usize], rng: &mut R) {
    let m = v.len();
    let i = rng.random_range(0..m);
    let j = rng.random_range(0..m);
    if rng.random::<bool>() {
        v.swap(i, j);
    } else {
        let (lo, hi) = if i < j { (i, j) } else { (j, i) };
        v[lo..=hi].reverse();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn brute_force(tsp: &OpenTsp) -> f64 {
        fn rec(tsp: &OpenTsp, order: &mut Vec<usize>, left: &mut Vec<usize>, best: &mut f64) {
            if left.is_empty() {
                *best = best.min(tsp.cost_unchecked(order));
                return;
            }
            for k in 0..left.len() {
                let x = left.remove(k);
                order.push(x);
                rec(tsp, order, left, best);
                order.pop();
                left.insert(k, x);
            }
        }
        let mut best = f64::INFINITY;
        rec(
            tsp,
            &mut Vec::new(),
            &mut (1..=tsp.places()).collect(),
            &mut best,
        );
        best
    }

    fn random_instance(n: usize, seed: u64, symmetric: bool) -> OpenTsp {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let pts: Vec<(f64, f64)> = (0..=n)
            .map(|_| (rng.random::<f64>() * 50.0, rng.random::<f64>() * 25.0))
            .collect();
        let cost: Vec<Vec<f64>> = (0..=n)
            .map(|i| {
                (0..=n)
                    .map(|j| {
                        let d = (pts[i].0 - pts[j].0).hypot(pts[i].1 - pts[j].1);
                        if symmetric {
                            d
                        } else {
                            d * (1.0 + 0.3 * rng.random::<f64>())
                        }
                    })
                    .collect()
            })
            .collect();
        OpenTsp::new(&cost).unwrap()
    }

    #[test]
    fn held_karp_is_optimal() {
        for seed in 0..40 {
            let n = 1 + (seed as usize % 8);
            let tsp = random_instance(n, seed, seed % 2 == 0);
            let t = held_karp(&tsp).unwrap();
            assert!((t.cost - brute_force(&tsp)).abs() < 1e-9, "seed {seed}");
            assert!((tsp.tour_cost(&t.order).unwrap() - t.cost).abs() < 1e-9);
        }
    }

    #[test]
    fn line_instance_has_the_obvious_order() {
        // Places on a line at x = 3, 1, 2 from a start at x = 0: visit 2, 3, 1 (x = 1, 2, 3).
        let xs = [0.0, 3.0, 1.0, 2.0];
        let cost: Vec<Vec<f64>> = xs
            .iter()
            .map(|a| xs.iter().map(|b: &f64| (a - b).abs()).collect())
            .collect();
        let tsp = OpenTsp::new(&cost).unwrap();
        let t = held_karp(&tsp).unwrap();
        assert_eq!(t.order, vec![2, 3, 1]);
        assert_eq!(t.cost, 3.0);
    }

    #[test]
    fn genetic_is_never_better_than_exact_and_usually_equal() {
        let mut equal = 0;
        let runs = 100;
        for seed in 0..runs {
            let tsp = random_instance(6, 1000 + seed, true);
            let exact = held_karp(&tsp).unwrap();
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let ga = genetic(&tsp, &GaParams::default(), &mut rng).unwrap();
            assert!(ga.cost >= exact.cost - 1e-9);
            if ga.cost <= exact.cost * 1.01 {
                equal += 1;
            }
        }
        assert!(
            equal >= 95,
            "GA within 1 % of optimal in {equal} of {runs} cases"
        );
    }

    #[test]
    fn genetic_is_deterministic_for_a_seed() {
        let tsp = random_instance(9, 5, false);
        let a = genetic(
            &tsp,
            &GaParams::default(),
            &mut ChaCha8Rng::seed_from_u64(3),
        )
        .unwrap();
        let b = genetic(
            &tsp,
            &GaParams::default(),
            &mut ChaCha8Rng::seed_from_u64(3),
        )
        .unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn errors() {
        assert!(matches!(
            OpenTsp::new(&[vec![0.0, 1.0], vec![1.0]]),
            Err(TspError::BadCosts(_))
        ));
        assert!(matches!(
            OpenTsp::new(&[vec![0.0, -1.0], vec![1.0, 0.0]]),
            Err(TspError::BadCosts(_))
        ));
        let big = random_instance(13, 1, true);
        assert_eq!(held_karp(&big), Err(TspError::TooLarge(13)));
        let tsp = random_instance(3, 1, true);
        assert!(tsp.tour_cost(&[1, 1, 2]).is_err());
        assert!(tsp.tour_cost(&[1, 2]).is_err());
        // Degenerate sizes.
        let one = OpenTsp::new(&[vec![0.0]]).unwrap();
        assert_eq!(held_karp(&one).unwrap().order, Vec::<usize>::new());
    }
}
