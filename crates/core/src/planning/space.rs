//! The planning space: where the robot's centre may be.

use std::sync::Arc;

use thiserror::Error;

use crate::grid::{GridGeometry, Occupancy, OccupancyGrid, Point};

/// Errors of path planning.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum PlanError {
    /// The robot radius is negative or not finite.
    #[error("robot radius {0} m is invalid (expected a finite number >= 0)")]
    BadRadius(f64),
    /// A point lies outside the map.
    #[error("{what} {point} lies outside the map")]
    OutsideMap {
        /// Which point ("start", "goal", "help location", ...).
        what: String,
        /// The point, in world coordinates.
        point: Point,
    },
    /// A point lies in an obstacle (or too close to one for the robot) and no free cell is near.
    #[error(
        "{what} {point} is not in free space (an obstacle, unknown space or closer than the robot \
         radius to a wall) and no free cell lies within {max_snap:.2} m"
    )]
    NotFree {
        /// Which point.
        what: String,
        /// The point, in world coordinates.
        point: Point,
        /// The largest distance a point may be moved.
        max_snap: f64,
    },
    /// No path connects start and goal.
    #[error("no path from {start} to {goal}: they lie in separate free regions of the map")]
    Unreachable {
        /// Start, in world coordinates.
        start: Point,
        /// Goal, in world coordinates.
        goal: Point,
    },
}

/// The inflated free space of a map: the cells the robot's centre may occupy.
///
/// A cell is passable when it is free and no occupied or unknown cell centre lies within the
/// robot radius of its centre. Cells on the outermost ring of the grid are never passable (the
/// robot would leave the map), which also lets the searches skip bounds checks. Connected
/// regions are labelled once, so that unreachable goals are refused in constant time.
#[derive(Debug, Clone)]
pub struct PlanningSpace {
    geometry: GridGeometry,
    passable: Vec<bool>,
    // Shared (cheap to clone) so that a lazily completed distance field can keep them. An
    // `Arc<Vec<_>>` rather than `Arc<[_]>`: converting a vector into a shared slice copies it
    // (2.5 MB on the demo floor; without the copies a `plan` process there has about 500 of
    // its 3,600 page faults fewer).
    component: Arc<Vec<u32>>,
    /// Per cell, the moves the searches may take from it (see [`move_masks`]).
    moves: Arc<Vec<u8>>,
    robot_radius: f64,
}

/// Label of cells that are not passable.
pub const NO_COMPONENT: u32 = u32::MAX;

/// A point after it was fitted to the planning space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Snapped {
    /// Flat index of the cell.
    pub cell: usize,
    /// Centre of that cell, in world coordinates.
    pub point: Point,
    /// How far the original point was moved, in metres (0 when its own cell was passable).
    pub moved: f64,
}

impl PlanningSpace {
    /// The inflated free space of `grid` for a robot of radius `robot_radius` metres.
    ///
    /// # Errors
    /// If the radius is negative or not finite.
    pub fn new(grid: &OccupancyGrid, robot_radius: f64) -> Result<Self, PlanError> {
        if !(robot_radius.is_finite() && robot_radius >= 0.0) {
            return Err(PlanError::BadRadius(robot_radius));
        }
        let g = *grid.geometry();
        let blocked: Vec<bool> = grid.cells().iter().map(|c| *c != Occupancy::Free).collect();
        // A disc wider than the grid's diagonal covers the grid from any cell, so a larger radius
        // inflates exactly as the diagonal does (and a huge one neither overflows nor hangs).
        let diagonal = (g.width() as f64).hypot(g.height() as f64);
        let r_cells = (robot_radius / g.resolution()).min(diagonal + 1.0);
        let limit = r_cells * r_cells + 1e-9;
        let passable = if r_cells > 0.0 {
            inflate(g.width(), g.height(), &blocked, limit)
        } else {
            blocked.iter().map(|b| !b).collect()
        };
        Ok(Self::from_passable_inner(g, passable, robot_radius))
    }

    /// A planning space from a passability mask (flat, row 0 at the bottom). The outer ring is
    /// made impassable.
    ///
    /// # Panics
    /// If the mask length is not the number of cells.
    pub fn from_passable(geometry: GridGeometry, passable: Vec<bool>) -> Self {
        assert_eq!(
            passable.len(),
            geometry.len(),
            "mask length must be width × height"
        );
        Self::from_passable_inner(geometry, passable, 0.0)
    }

    fn from_passable_inner(geometry: GridGeometry, mut passable: Vec<bool>, radius: f64) -> Self {
        let (w, h) = (geometry.width(), geometry.height());
        for i in 0..w {
            passable[i] = false;
            passable[(h - 1) * w + i] = false;
        }
        for j in 0..h {
            passable[j * w] = false;
            passable[j * w + w - 1] = false;
        }
        let component = label_components(w, h, &passable);
        let moves = move_masks(w, h, &passable);
        Self {
            geometry,
            passable,
            component: Arc::new(component),
            moves: Arc::new(moves),
            robot_radius: radius,
        }
    }

    /// The grid geometry.
    pub fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    /// The robot radius the space was inflated by, in metres.
    pub fn robot_radius(&self) -> f64 {
        self.robot_radius
    }

    /// Whether the cell with flat index `cell` is passable.
    pub fn is_passable(&self, cell: usize) -> bool {
        self.passable[cell]
    }

    /// Whether the cell containing a world point is passable (false outside the map).
    pub fn is_passable_at(&self, p: Point) -> bool {
        self.geometry.index_of(p).is_some_and(|k| self.passable[k])
    }

    /// The passability mask, flat.
    pub fn passable(&self) -> &[bool] {
        &self.passable
    }

    /// Number of passable cells.
    pub fn passable_count(&self) -> usize {
        self.passable.iter().filter(|&&p| p).count()
    }

    /// Per cell, bit m set when the searches' move m (in the order of
    /// `search::MOVE_STEPS`) leads from the cell to a passable cell without cutting a corner;
    /// 0 for cells that are not passable.
    pub(crate) fn move_masks(&self) -> &[u8] {
        &self.moves
    }

    /// The move masks and the region labels, shared.
    pub(crate) fn shared(&self) -> (Arc<Vec<u8>>, Arc<Vec<u32>>) {
        (Arc::clone(&self.moves), Arc::clone(&self.component))
    }

    /// Connected-region label of a cell ([`NO_COMPONENT`] when not passable).
    pub fn component(&self, cell: usize) -> u32 {
        self.component[cell]
    }

    /// Sizes (in cells) of the connected regions, indexed by region label.
    pub fn region_sizes(&self) -> Vec<usize> {
        let mut sizes = Vec::new();
        for &c in self.component.iter() {
            if c != NO_COMPONENT {
                let c = c as usize;
                if c >= sizes.len() {
                    sizes.resize(c + 1, 0);
                }
                sizes[c] += 1;
            }
        }
        sizes
    }

    /// Whether two passable cells are connected by some path.
    pub fn connected(&self, a: usize, b: usize) -> bool {
        self.component[a] != NO_COMPONENT && self.component[a] == self.component[b]
    }

    /// Fits a world point to the planning space: its own cell when passable, otherwise the
    /// passable cell whose centre is nearest (within `max_snap` metres), optionally restricted to
    /// the connected region `within` (a cell label from [`Self::component`]).
    ///
    /// Ties go to the smaller flat index, so the result is deterministic.
    ///
    /// # Errors
    /// [`PlanError::OutsideMap`] outside the grid, [`PlanError::NotFree`] when no suitable cell
    /// lies within `max_snap`.
    pub fn snap(
        &self,
        what: &str,
        p: Point,
        max_snap: f64,
        within: Option<u32>,
    ) -> Result<Snapped, PlanError> {
        let g = &self.geometry;
        let Some((ci, cj)) = g.cell_of(p) else {
            return Err(PlanError::OutsideMap {
                what: what.to_string(),
                point: p,
            });
        };
        let own = g.index(ci, cj);
        let ok = |k: usize| self.passable[k] && within.is_none_or(|c| self.component[k] == c);
        if ok(own) {
            return Ok(Snapped {
                cell: own,
                point: g.cell_centre(ci, cj),
                moved: 0.0,
            });
        }
        let reach = (max_snap.max(0.0) / g.resolution()).ceil() as usize + 1;
        let i0 = ci.saturating_sub(reach);
        let j0 = cj.saturating_sub(reach);
        let i1 = (ci + reach).min(g.width() - 1);
        let j1 = (cj + reach).min(g.height() - 1);
        let mut best: Option<(f64, usize)> = None;
        for j in j0..=j1 {
            for i in i0..=i1 {
                let k = g.index(i, j);
                if !ok(k) {
                    continue;
                }
                let c = g.cell_centre(i, j);
                // A cell clearly farther than the bound or the best so far cannot win: skip
                // its `hypot` (the margin covers the rounding of the squared distance, so
                // every cell that could win or tie is still compared exactly).
                let bound = best.map_or(max_snap, |(bd, _)| bd.min(max_snap)) * (1.0 + 1e-9);
                if c.distance_sq(p) > bound * bound {
                    continue;
                }
                let d = c.distance(p);
                if d <= max_snap && best.is_none_or(|(bd, bk)| d < bd || (d == bd && k < bk)) {
                    best = Some((d, k));
                }
            }
        }
        match best {
            Some((d, k)) => Ok(Snapped {
                cell: k,
                point: g.index_centre(k),
                moved: d,
            }),
            None => Err(PlanError::NotFree {
                what: what.to_string(),
                point: p,
                max_snap,
            }),
        }
    }
}

/// `passable[k]`: no blocked cell centre lies within squared distance `limit` (in cells²) of
/// cell k's centre — the same as `squared_distance_transform(…)[k] > limit`, computed by
/// stamping the disc of offsets with di² + dj² ≤ limit, row span by row span, around every
/// blocked cell.
fn inflate(w: usize, h: usize, blocked: &[bool], limit: f64) -> Vec<bool> {
    let mut passable: Vec<bool> = blocked.iter().map(|b| !b).collect();
    let r = limit.sqrt().floor() as usize;
    // Half-width of the disc's row at vertical offset dj.
    let half: Vec<usize> = (0..=r)
        .map(|dj| {
            let rest = limit - (dj * dj) as f64;
            let mut hw = rest.max(0.0).sqrt().floor() as usize;
            while ((hw + 1) * (hw + 1)) as f64 <= rest {
                hw += 1;
            }
            while hw > 0 && (hw * hw) as f64 > rest {
                hw -= 1;
            }
            hw
        })
        .collect();
    // The union of the discs around the cells a..=b of one row is, in each row of the disc,
    // the span [a − hw, b + hw]: one stamp per run of blocked cells.
    for j in 0..h {
        let row = &blocked[j * w..(j + 1) * w];
        let mut i = 0;
        while i < w {
            if !row[i] {
                i += 1;
                continue;
            }
            let a = i;
            while i < w && row[i] {
                i += 1;
            }
            let b = i - 1;
            for (dj, &hw) in half.iter().enumerate() {
                let (lo, hi) = (a.saturating_sub(hw), (b + hw).min(w - 1));
                if j + dj < h {
                    let r0 = (j + dj) * w;
                    passable[r0 + lo..=r0 + hi].fill(false);
                }
                if dj > 0 && j >= dj {
                    let r0 = (j - dj) * w;
                    passable[r0 + lo..=r0 + hi].fill(false);
                }
            }
        }
    }
    passable
}

/// The move masks of [`PlanningSpace::move_masks`]: bit m of cell k is set when k is
/// passable and so is its neighbour by move m (E, W, N, S, NE, NW, SE, SW: the order of the
/// searches' move table), and, for a diagonal, both orthogonal cells it passes. The outer ring
/// is never passable, so the neighbours of every other cell are on the grid.
fn move_masks(w: usize, h: usize, passable: &[bool]) -> Vec<u8> {
    let n = w * h;
    let mut masks = vec![0u8; n];
    if w < 3 || h < 3 {
        return masks;
    }
    // Cells w + 1 .. n − w − 1; each neighbour array is the mask shifted by its offset.
    let (lo, len) = (w + 1, n - 2 * w - 2);
    let at = |off: usize| &passable[off..off + len];
    let (c, e, west, no, so) = (at(lo), at(lo + 1), at(lo - 1), at(lo + w), at(lo - w));
    let (ne, nw, se, sw) = (
        at(lo + w + 1),
        at(lo + w - 1),
        at(lo - w + 1),
        at(lo - w - 1),
    );
    let b = |v: &[bool], j: usize| u8::from(v[j]);
    for (j, out) in masks[lo..lo + len].iter_mut().enumerate() {
        let (ej, wj, nj, sj) = (b(e, j), b(west, j), b(no, j), b(so, j));
        let m = ej
            | (wj << 1)
            | (nj << 2)
            | (sj << 3)
            | ((b(ne, j) & ej & nj) << 4)
            | ((b(nw, j) & wj & nj) << 5)
            | ((b(se, j) & ej & sj) << 6)
            | ((b(sw, j) & wj & sj) << 7);
        *out = m * b(c, j);
    }
    masks
}

/// Labels the 4-connected regions of passable cells. With the no-corner-cutting rule of the
/// searches, 8-connected moves connect exactly the 4-connected regions.
fn label_components(w: usize, h: usize, passable: &[bool]) -> Vec<u32> {
    // Two passes (union–find over provisional labels), the same labels as a flood fill that
    // starts a new region at every unlabelled passable cell in row-major order: regions are
    // numbered in the order of their first cell. The first cell of a region gets a new
    // provisional label (its left and upper neighbours are not in the region), the smallest
    // of its region's, and a union keeps the smaller root; so the roots, in increasing order,
    // are the regions in the order of their first cells. Provisional labels count from 1 (0:
    // none), so the array starts zeroed. The outer ring is never passable, so the left and
    // upper neighbours of a passable cell are in range.
    let mut label = vec![0u32; w * h];
    let mut parent: Vec<u32> = vec![0];
    let root = |parent: &mut [u32], mut a: u32| -> u32 {
        while parent[a as usize] != a {
            let up = parent[parent[a as usize] as usize];
            parent[a as usize] = up;
            a = up;
        }
        a
    };
    for k in w..w * h.saturating_sub(1) {
        if !passable[k] {
            continue;
        }
        let (left, up) = (label[k - 1], label[k - w]);
        label[k] = match (left, up) {
            (0, 0) => {
                let l = parent.len() as u32;
                parent.push(l);
                l
            }
            (l, 0) | (0, l) => l,
            (l, u) => {
                if l != u {
                    let (a, b) = (root(&mut parent, l), root(&mut parent, u));
                    if a != b {
                        let (lo, hi) = if a < b { (a, b) } else { (b, a) };
                        parent[hi as usize] = lo;
                    }
                }
                l
            }
        };
    }
    // Every label straight to its root (a parent is smaller than its child, so in increasing
    // order the parent is final first), then the roots numbered in order.
    let mut final_of = vec![NO_COMPONENT; parent.len()];
    let mut next = 0u32;
    for l in 1..parent.len() {
        let p = parent[parent[l] as usize];
        parent[l] = p;
        if p as usize == l {
            final_of[l] = next;
            next += 1;
        }
    }
    for l in &mut label {
        *l = final_of[parent[*l as usize] as usize];
    }
    label
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::squared_distance_transform;

    /// The flood fill [`label_components`] replaced: a new region at every unlabelled
    /// passable cell in row-major order, 4-connected.
    fn flood_labels(w: usize, h: usize, passable: &[bool]) -> Vec<u32> {
        let mut label = vec![NO_COMPONENT; w * h];
        let mut next = 0u32;
        let mut stack = Vec::new();
        for start in 0..w * h {
            if !passable[start] || label[start] != NO_COMPONENT {
                continue;
            }
            label[start] = next;
            stack.push(start);
            while let Some(k) = stack.pop() {
                for n in [k - 1, k + 1, k - w, k + w] {
                    if passable[n] && label[n] == NO_COMPONENT {
                        label[n] = next;
                        stack.push(n);
                    }
                }
            }
            next += 1;
        }
        label
    }

    #[test]
    fn region_labels_are_those_of_a_flood_fill_in_scan_order() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for _ in 0..300 {
            let (w, h) = (rng.random_range(3..40_usize), rng.random_range(3..40_usize));
            let density = rng.random_range(0.0..0.8);
            let mut passable: Vec<bool> = (0..w * h)
                .map(|_| rng.random_range(0.0..1.0) >= density)
                .collect();
            for i in 0..w {
                passable[i] = false;
                passable[(h - 1) * w + i] = false;
            }
            for j in 0..h {
                passable[j * w] = false;
                passable[j * w + w - 1] = false;
            }
            assert_eq!(
                label_components(w, h, &passable),
                flood_labels(w, h, &passable),
                "{w}x{h} density {density}"
            );
        }
        // A comb: every tooth starts a provisional label, merged only in the last row scanned.
        let (w, h) = (9, 7);
        let comb: Vec<bool> = (0..w * h)
            .map(|k| {
                let (i, j) = (k % w, k / w);
                i > 0 && i < w - 1 && j > 0 && j < h - 1 && (i % 2 == 1 || j == h - 2)
            })
            .collect();
        assert_eq!(label_components(w, h, &comb), flood_labels(w, h, &comb));
    }

    #[test]
    fn move_masks_are_the_passable_moves_without_corner_cutting() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        // (column, row) steps in the order of the bits: the searches' move order.
        let steps = crate::planning::search::MOVE_STEPS;
        for _ in 0..30 {
            let (w, h) = (rng.random_range(1..30_usize), rng.random_range(1..30_usize));
            let g = GridGeometry::new(w, h, 1.0, [0.0; 3]).unwrap();
            let mask: Vec<bool> = (0..w * h)
                .map(|_| rng.random_range(0.0..1.0) < 0.7)
                .collect();
            let s = PlanningSpace::from_passable(g, mask);
            let free = |i: isize, j: isize| {
                i >= 0
                    && j >= 0
                    && (i as usize) < w
                    && (j as usize) < h
                    && s.is_passable(j as usize * w + i as usize)
            };
            for j in 0..h as isize {
                for i in 0..w as isize {
                    let mut want = 0u8;
                    for (b, &(di, dj)) in steps.iter().enumerate() {
                        let ok = free(i, j)
                            && free(i + di, j + dj)
                            && (di == 0 || dj == 0 || (free(i + di, j) && free(i, j + dj)));
                        want |= u8::from(ok) << b;
                    }
                    let k = j as usize * w + i as usize;
                    assert_eq!(s.move_masks()[k], want, "{w}x{h} cell ({i}, {j})");
                }
            }
        }
    }

    #[test]
    fn a_radius_beyond_the_grid_inflates_as_the_diagonal_does_and_huge_ones_do_not_fail() {
        // 30 × 20 free cells of 0.1 m with one occupied cell off centre.
        let geometry = GridGeometry::new(30, 20, 0.1, [0.0; 3]).unwrap();
        let mut cells = vec![Occupancy::Free; geometry.len()];
        cells[5 * 30 + 7] = Occupancy::Occupied;
        let grid = OccupancyGrid::from_cells(geometry, cells).unwrap();
        let passable = |r: f64| {
            let s = PlanningSpace::new(&grid, r).unwrap();
            (0..geometry.len()).filter(|&k| s.is_passable(k)).count()
        };
        assert!(passable(2.0) > 0);
        assert_eq!(
            passable(3.7),
            0,
            "3.7 m reaches every cell of the 3 m × 2 m grid"
        );
        for r in [1e3, 1e9, 1e20, f64::MAX] {
            assert_eq!(passable(r), 0, "r = {r}");
        }
    }

    #[test]
    fn inflation_matches_the_distance_transform() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for _ in 0..40 {
            let (w, h) = (rng.random_range(1..40_usize), rng.random_range(1..40_usize));
            let density = rng.random_range(0.0..0.3);
            let blocked: Vec<bool> = (0..w * h)
                .map(|_| rng.random_range(0.0..1.0) < density)
                .collect();
            for r in [0.5_f64, 1.0, 1.5, 2.0, 2.9, 6.0, 7.3] {
                let limit = r * r + 1e-9;
                let d2 = squared_distance_transform(w, h, &blocked);
                let want: Vec<bool> = d2.iter().map(|&d| d > limit).collect();
                assert_eq!(inflate(w, h, &blocked, limit), want, "{w}x{h} r {r}");
            }
        }
    }
}
