//! [`TruthRates`]: the truth's expected rates per cell and time bin (`truth.json`'s
//! `expected`), as data. Estimated in [`super::rates`], stored in [`super::truth::Truth`]; both
//! import it from here, so `truth` does not import `rates`.

use serde::{Deserialize, Serialize};

use person_search_core::grid::Point;

/// Expected event rates and occupancy per cell and time bin (`truth.json`'s `expected`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TruthRates {
    /// What the numbers are, in words.
    pub definition: String,
    /// Cell side, metres.
    pub cell_size: f64,
    /// World position `[x, y]` of the lower-left corner of cell (0, 0).
    pub origin: [f64; 2],
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Time bin, seconds.
    pub bin_length: f64,
    /// Period, seconds; there are `period / bin_length` bins.
    pub period: f64,
    /// Simulated days behind the estimate.
    pub days: usize,
    /// Per bin, per cell (flat, `j * width + i`, row 0 at the bottom): events per second.
    pub event_rate: Vec<Vec<f64>>,
    /// Per bin, per cell: mean number of persons present in the cell.
    pub occupancy: Vec<Vec<f64>>,
}

impl TruthRates {
    /// Number of time bins.
    pub fn bins(&self) -> usize {
        self.event_rate.len()
    }

    /// Cell `(i, j)` containing a world point, or `None` outside the grid.
    pub fn cell_of(&self, p: Point) -> Option<(usize, usize)> {
        let gx = ((p.x - self.origin[0]) / self.cell_size).floor();
        let gy = ((p.y - self.origin[1]) / self.cell_size).floor();
        (gx >= 0.0 && gy >= 0.0 && gx < self.width as f64 && gy < self.height as f64)
            .then_some((gx as usize, gy as usize))
    }

    /// Centre of cell `(i, j)`.
    pub fn cell_centre(&self, i: usize, j: usize) -> Point {
        Point::new(
            self.origin[0] + (i as f64 + 0.5) * self.cell_size,
            self.origin[1] + (j as f64 + 0.5) * self.cell_size,
        )
    }

    /// The bin of a time: ⌊(t mod period) / bin_length⌋.
    pub fn bin_of(&self, t: f64) -> usize {
        ((t.rem_euclid(self.period) / self.bin_length).floor() as usize).min(self.bins() - 1)
    }

    /// Expected events per second in the cell containing `p`, in bin `bin`.
    pub fn event_rate_at(&self, p: Point, bin: usize) -> Option<f64> {
        let (i, j) = self.cell_of(p)?;
        self.event_rate.get(bin).map(|r| r[j * self.width + i])
    }

    /// Mean number of persons in the cell containing `p`, in bin `bin`.
    pub fn occupancy_at(&self, p: Point, bin: usize) -> Option<f64> {
        let (i, j) = self.cell_of(p)?;
        self.occupancy.get(bin).map(|r| r[j * self.width + i])
    }

    /// Expected events per second in a disc (the sum over the cells whose centre lies within
    /// `radius` of `p`), in bin `bin`.
    pub fn event_rate_in_disc(&self, p: Point, radius: f64, bin: usize) -> f64 {
        let Some(rates) = self.event_rate.get(bin) else {
            return 0.0;
        };
        let mut sum = 0.0;
        for j in 0..self.height {
            for i in 0..self.width {
                if self.cell_centre(i, j).distance(p) <= radius {
                    sum += rates[j * self.width + i];
                }
            }
        }
        sum
    }
}
