//! One time bin's admissible rates, prepared for the planner's disc sums.

use crate::grid::{GridGeometry, Point};

/// Calls `f(j, i_lo, i_hi)` for every row `j` of `geometry` that holds cells whose centre lies
/// within `r` metres of `p`; those cells are exactly columns `i_lo..=i_hi` of that row.
///
/// "Within" means (i + ½ − gx)² + (j + ½ − gy)² ≤ (r / cell)², with `(gx, gy)` the grid
/// coordinates of `p` (the test is done in the grid frame, so it holds for rotated grids too).
/// Cells outside the grid are left out. A negative or non-finite `r`, or a non-finite point,
/// visits nothing. Cost: O(number of rows of the disc).
pub fn for_each_disc_row(
    geometry: &GridGeometry,
    p: Point,
    r: f64,
    mut f: impl FnMut(usize, usize, usize),
) {
    if !(r.is_finite() && r >= 0.0 && p.x.is_finite() && p.y.is_finite()) {
        return;
    }
    let (gx, gy) = geometry.world_to_grid(p);
    let rc = r / geometry.resolution();
    let r2 = rc * rc;
    let (w, h) = (geometry.width() as i64, geometry.height() as i64);
    // One row of slack on each side; rows without cells in range are skipped below.
    let j_lo = ((gy - rc - 0.5).ceil() as i64).saturating_sub(1).max(0);
    let j_hi = ((gy + rc - 0.5).floor() as i64)
        .saturating_add(1)
        .min(h - 1);
    let inside = |i: i64, dy2: f64| {
        let dx = i as f64 + 0.5 - gx;
        dx * dx + dy2 <= r2
    };
    for j in j_lo..=j_hi {
        let dy = j as f64 + 0.5 - gy;
        let dy2 = dy * dy;
        let rem = r2 - dy2;
        if rem < 0.0 {
            continue;
        }
        let half = rem.sqrt();
        let mut lo = ((gx - half - 0.5).ceil() as i64).clamp(0, w);
        let mut hi = ((gx + half - 0.5).floor() as i64).clamp(-1, w - 1);
        // The cells of a row inside the disc are contiguous; make the bounds exact for the
        // predicate despite rounding in `sqrt` (they move by at most a cell).
        while lo > 0 && inside(lo - 1, dy2) {
            lo -= 1;
        }
        while lo <= hi && !inside(lo, dy2) {
            lo += 1;
        }
        while hi < w - 1 && inside(hi + 1, dy2) {
            hi += 1;
        }
        while hi >= lo && !inside(hi, dy2) {
            hi -= 1;
        }
        if lo <= hi {
            f(j as usize, lo as usize, hi as usize);
        }
    }
}

/// The admissible rates of one time bin (α/β for observed cells, 0 for unobserved ones) with
/// per-row prefix sums, for the planner's inner loop.
///
/// [`RateField::disc_sum`] (the μ of docs/sbt-math.md §9: the sum of λ over the admissible cells whose centre
/// lies within r of a point) costs O(rows of the disc): with 1 m cells and r = 2 m, five
/// subtractions. Build it once per plan with [`super::PeopleModel::rate_field`].
#[derive(Debug, Clone, PartialEq)]
pub struct RateField {
    geometry: GridGeometry,
    bin: usize,
    rates: Vec<f64>,
    /// Row `j` occupies `prefix[j·(w+1) .. (j+1)·(w+1)]`, `prefix[j·(w+1) + i]` = Σ of the first
    /// `i` rates of the row. Rates are ≥ 0, so the sums are non-decreasing and every difference
    /// is ≥ 0.
    prefix: Vec<f64>,
}

impl RateField {
    /// A field from one rate per cell (flat, `j·width + i`).
    ///
    /// # Panics
    /// If the length is not the number of cells, or (in debug builds) a rate is negative or not
    /// finite.
    pub fn new(geometry: GridGeometry, bin: usize, rates: Vec<f64>) -> Self {
        assert_eq!(rates.len(), geometry.len(), "one rate per cell");
        debug_assert!(rates.iter().all(|r| r.is_finite() && *r >= 0.0));
        let w = geometry.width();
        let mut prefix = Vec::with_capacity(geometry.height() * (w + 1));
        for row in rates.chunks_exact(w) {
            let mut s = 0.0;
            prefix.push(0.0);
            for &r in row {
                s += r;
                prefix.push(s);
            }
        }
        Self {
            geometry,
            bin,
            rates,
            prefix,
        }
    }

    /// The grid.
    pub fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    /// The time bin these rates belong to.
    pub fn bin(&self) -> usize {
        self.bin
    }

    /// Admissible rate of every cell (flat), events per second.
    pub fn rates(&self) -> &[f64] {
        &self.rates
    }

    /// Admissible rate of one cell.
    ///
    /// # Panics
    /// If the cell is out of range.
    pub fn rate(&self, cell: usize) -> f64 {
        self.rates[cell]
    }

    /// Admissible rate of the cell containing `p`; 0 outside the grid.
    pub fn rate_at(&self, p: Point) -> f64 {
        self.geometry.index_of(p).map_or(0.0, |k| self.rates[k])
    }

    /// Σ of the admissible rates over the cells whose centre lies within `r` metres of `p`
    /// (see [`for_each_disc_row`] for the exact predicate). Never negative; 0 for a disc
    /// outside the grid.
    pub fn disc_sum(&self, p: Point, r: f64) -> f64 {
        let w1 = self.geometry.width() + 1;
        let mut sum = 0.0;
        for_each_disc_row(&self.geometry, p, r, |j, lo, hi| {
            let row = &self.prefix[j * w1..(j + 1) * w1];
            sum += row[hi + 1] - row[lo];
        });
        sum
    }

    /// Calls `f(cell, rate)` for every cell whose centre lies within `r` metres of `p`, row by
    /// row from the bottom, left to right.
    pub fn for_each_in_disc(&self, p: Point, r: f64, mut f: impl FnMut(usize, f64)) {
        let w = self.geometry.width();
        for_each_disc_row(&self.geometry, p, r, |j, lo, hi| {
            for k in j * w + lo..=j * w + hi {
                f(k, self.rates[k]);
            }
        });
    }

    /// Indices of the cells with a positive admissible rate, in flat order.
    pub fn positive_cells(&self) -> Vec<usize> {
        (0..self.rates.len())
            .filter(|&k| self.rates[k] > 0.0)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn brute(g: &GridGeometry, rates: &[f64], p: Point, r: f64) -> (f64, Vec<usize>) {
        let (gx, gy) = g.world_to_grid(p);
        let rc = r / g.resolution();
        let mut sum = 0.0;
        let mut cells = Vec::new();
        for (k, &rate) in rates.iter().enumerate() {
            let (i, j) = g.coords(k);
            let dx = i as f64 + 0.5 - gx;
            let dy = j as f64 + 0.5 - gy;
            if dx * dx + dy * dy <= rc * rc {
                sum += rate;
                cells.push(k);
            }
        }
        (sum, cells)
    }

    #[test]
    fn disc_sum_matches_brute_force() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for (origin, res) in [
            ([0.0, 0.0, 0.0], 1.0),
            ([-3.2, 4.1, 0.7], 0.5),
            ([25.9, 48.5, 3.1], 1.0),
        ] {
            let g = GridGeometry::new(23, 17, res, origin).unwrap();
            let rates: Vec<f64> = (0..g.len())
                .map(|_| {
                    if rng.random::<f64>() < 0.3 {
                        0.0
                    } else {
                        rng.random::<f64>()
                    }
                })
                .collect();
            let f = RateField::new(g, 0, rates.clone());
            let (lo, hi) = g.world_bounds();
            for _ in 0..500 {
                let p = Point::new(
                    rng.random_range(lo.x - 3.0..hi.x + 3.0),
                    rng.random_range(lo.y - 3.0..hi.y + 3.0),
                );
                let r = rng.random_range(0.0..6.0);
                let (want, cells) = brute(&g, &rates, p, r);
                let got = f.disc_sum(p, r);
                assert!((got - want).abs() < 1e-9, "{p} r={r}: {got} vs {want}");
                let mut seen = Vec::new();
                f.for_each_in_disc(p, r, |k, v| {
                    assert_eq!(v, rates[k]);
                    seen.push(k);
                });
                assert_eq!(seen, cells);
            }
        }
    }

    #[test]
    fn disc_boundaries_and_degenerate_inputs() {
        let g = GridGeometry::new(10, 10, 1.0, [0.0; 3]).unwrap();
        let f = RateField::new(g, 3, vec![1.0; 100]);
        // Centred on a cell centre, r = 2: centres at distance exactly 2 are inside (13 cells).
        assert_eq!(f.disc_sum(Point::new(4.5, 4.5), 2.0), 13.0);
        assert_eq!(f.disc_sum(Point::new(4.5, 4.5), 0.0), 1.0);
        // In a corner the disc is clipped.
        assert_eq!(f.disc_sum(Point::new(0.5, 0.5), 1.0), 3.0);
        assert_eq!(f.disc_sum(Point::new(-50.0, 0.5), 2.0), 0.0);
        assert_eq!(f.disc_sum(Point::new(4.5, 4.5), -1.0), 0.0);
        assert_eq!(f.disc_sum(Point::new(4.5, 4.5), f64::NAN), 0.0);
        assert_eq!(f.disc_sum(Point::new(f64::NAN, 4.5), 1.0), 0.0);
        assert_eq!(f.disc_sum(Point::new(4.5, 4.5), 100.0), 100.0);
        // Huge radii and far points neither overflow nor loop.
        assert_eq!(f.disc_sum(Point::new(4.5, 4.5), 1e200), 100.0);
        assert_eq!(f.disc_sum(Point::new(1e300, -1e300), 5.0), 0.0);
        assert_eq!(f.disc_sum(Point::new(-1e300, 4.5), 1e9), 0.0);
        assert_eq!(f.bin(), 3);
        assert_eq!(f.rate_at(Point::new(9.9, 9.9)), 1.0);
        assert_eq!(f.rate_at(Point::new(10.1, 9.9)), 0.0);
        assert_eq!(f.positive_cells().len(), 100);
    }
}
