//! A* and Dijkstra on the planning space (8-connected, octile costs, no corner cutting).
//!
//! Costs are integers: a straight step costs [`STRAIGHT`] and a diagonal step [`DIAGONAL`]
//! (√2 to 5 significant digits), in units of 1/[`STRAIGHT`] cells. Integer costs make both
//! searches exact and deterministic, and make A*'s path cost equal, to the unit, the value of a
//! Dijkstra field at the goal. A diagonal step is allowed only when both orthogonal neighbours
//! it passes are passable, so a path never touches a blocked cell, not even at a corner.

use std::sync::{Arc, OnceLock};

use crate::grid::{GridGeometry, Point};

use super::radix::MonotoneQueue;

use super::space::{PlanError, PlanningSpace};

/// Cost of a straight step.
pub const STRAIGHT: u32 = 10_000;
/// Cost of a diagonal step (≈ √2 · [`STRAIGHT`]).
pub const DIAGONAL: u32 = 14_142;
/// Marks an unreached cell in a cost field.
pub const UNREACHED: u32 = u32::MAX;

/// Converts an integer path cost to metres on a grid of the given resolution.
pub fn cost_to_m(cost: u32, resolution: f64) -> f64 {
    f64::from(cost) / f64::from(STRAIGHT) * resolution
}

/// A path as a list of grid cells, start first.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GridPath {
    /// Flat cell indices from start to goal (both included).
    pub cells: Vec<usize>,
    /// Integer cost (see [`STRAIGHT`]).
    pub cost: u32,
}

impl GridPath {
    /// Length in metres on a grid of the given resolution.
    pub fn length_m(&self, resolution: f64) -> f64 {
        cost_to_m(self.cost, resolution)
    }

    /// The path as a world polyline through cell centres, with straight runs merged (only the
    /// cells where the direction changes are kept).
    pub fn polyline(&self, geometry: &GridGeometry) -> Vec<Point> {
        let mut out = Vec::new();
        let n = self.cells.len();
        for (k, &c) in self.cells.iter().enumerate() {
            let keep = k == 0 || k + 1 == n || {
                let a = self.cells[k - 1] as isize;
                let b = c as isize;
                let d = self.cells[k + 1] as isize;
                b - a != d - b
            };
            if keep {
                out.push(geometry.index_centre(c));
            }
        }
        out
    }
}

/// The eight moves on a grid of width `w`, in the order of the bits of
/// [`PlanningSpace::move_masks`] and of [`MOVE_STEPS`]: (index offset, cost).
fn moves(w: usize) -> [(isize, u32); 8] {
    let w = w as isize;
    [
        (1, STRAIGHT),
        (-1, STRAIGHT),
        (w, STRAIGHT),
        (-w, STRAIGHT),
        (w + 1, DIAGONAL),
        (w - 1, DIAGONAL),
        (-w + 1, DIAGONAL),
        (-w - 1, DIAGONAL),
    ]
}

/// Calls `f(neighbour, step_cost)` for every neighbour cell `k` may move to (passable, no
/// corner cut), in the order of the move table; none for a cell that is not passable.
#[inline]
fn for_neighbours(
    masks: &[u8],
    table: &[(isize, u32); 8],
    k: usize,
    mut f: impl FnMut(usize, u32),
) {
    let m = masks[k];
    // A fixed loop over the eight bits (unrolled, its costs constant) rather than over the
    // set bits only: in open space every bit is set, and this is the faster loop.
    for (b, &(off, cost)) in table.iter().enumerate() {
        if m & (1 << b) != 0 {
            f(k.wrapping_add_signed(off), cost);
        }
    }
}

/// Octile distance heuristic in integer cost units (consistent for the costs above).
#[inline]
fn octile(w: usize, a: usize, b: usize) -> u32 {
    octile_xy((a % w, a / w), (b % w, b / w))
}

/// [`octile`] between cells given by their (column, row).
#[inline]
fn octile_xy((ai, aj): (usize, usize), (bi, bj): (usize, usize)) -> u32 {
    let dx = ai.abs_diff(bi) as u32;
    let dy = aj.abs_diff(bj) as u32;
    let (lo, hi) = if dx < dy { (dx, dy) } else { (dy, dx) };
    (hi - lo) * STRAIGHT + lo * DIAGONAL
}

/// The column and row steps of [`moves`], in the same order (also the bit order of
/// [`PlanningSpace::move_masks`]).
pub(crate) const MOVE_STEPS: [(isize, isize); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (-1, 1),
    (1, -1),
    (-1, -1),
];

/// Reusable buffers for repeated A* queries on one planning space; a query only resets the
/// cells it touched.
#[derive(Debug, Clone)]
pub struct AStar {
    /// The cost so far of every cell, stored complemented (`!g`), so that 0 means unreached:
    /// a zeroed allocation needs no filling and the operating system maps its pages only when
    /// a search touches them (a 2800 × 1200 map: 13 MB that most queries barely touch).
    g: Vec<u32>,
    parent: Vec<u32>,
    closed: Vec<bool>,
    touched: Vec<usize>,
    heap: MonotoneQueue,
}

impl AStar {
    /// Buffers for a space with `cells` cells.
    pub fn new(cells: usize) -> Self {
        Self {
            g: vec![0; cells],
            parent: vec![0; cells],
            closed: vec![false; cells],
            touched: Vec::new(),
            heap: MonotoneQueue::default(),
        }
    }

    fn reset(&mut self) {
        for &k in &self.touched {
            self.g[k] = 0;
            self.parent[k] = 0;
            self.closed[k] = false;
        }
        self.touched.clear();
        self.heap.clear();
    }

    /// The cheapest path between two passable cells.
    ///
    /// Returns `None` when they are not connected (checked first, in constant time, from the
    /// space's region labels). Ties between equal-cost paths are broken deterministically (the
    /// open list keeps one FIFO per key increment, which is exact and O(1) per operation for
    /// the few increments an octile grid has).
    ///
    /// # Complexity
    /// O(E log E) in the number of expanded cells, at most the size of the region.
    pub fn search(&mut self, space: &PlanningSpace, start: usize, goal: usize) -> Option<GridPath> {
        if !space.is_passable(start) || !space.connected(start, goal) {
            return None;
        }
        if self.g.len() != space.geometry().len() {
            *self = Self::new(space.geometry().len());
        }
        self.reset();
        let w = space.geometry().width();
        let table = moves(w);
        let masks = space.move_masks();
        let goal_xy = (goal % w, goal / w);
        self.g[start] = !0;
        self.touched.push(start);
        self.heap.push(octile(w, start, goal), start as u32);
        while let Some((_, k)) = self.heap.pop() {
            let k = k as usize;
            if self.closed[k] {
                continue;
            }
            self.closed[k] = true;
            if k == goal {
                break;
            }
            let gk = !self.g[k];
            // One division per expanded cell: the neighbours' heuristics from its column and
            // row (the same values as `octile`, without a division per neighbour).
            let (ki, kj) = (k % w, k / w);
            // No check of `closed[n]`: the octile heuristic is consistent for these integer
            // costs, so a closed neighbour already has its optimal g ≤ gk + c and is never
            // updated (the same search, one load fewer per neighbour). The moves in the order
            // of `for_neighbours`, from the cell's move mask (one load for all eight).
            let m = masks[k];
            for (b, (&(off, c), &(di, dj))) in table.iter().zip(&MOVE_STEPS).enumerate() {
                if m & (1 << b) == 0 {
                    continue;
                }
                let n = k.wrapping_add_signed(off);
                let ng = gk + c;
                // ng < g[n], complemented (an unreached cell holds !UNREACHED = 0).
                if !ng > self.g[n] {
                    if self.g[n] == 0 {
                        self.touched.push(n);
                    }
                    self.g[n] = !ng;
                    self.parent[n] = k as u32;
                    let nxy = (ki.wrapping_add_signed(di), kj.wrapping_add_signed(dj));
                    self.heap.push(ng + octile_xy(nxy, goal_xy), n as u32);
                }
            }
        }
        let cost = !self.g[goal];
        if cost == UNREACHED {
            return None;
        }
        let mut cells = vec![goal];
        let mut k = goal;
        while k != start {
            k = self.parent[k] as usize;
            cells.push(k);
        }
        cells.reverse();
        Some(GridPath { cells, cost })
    }

    /// A* between two world points, each first fitted to the planning space with
    /// [`PlanningSpace::snap`] (moved at most `max_snap` metres; the goal only into the start's
    /// connected region).
    ///
    /// # Errors
    /// The snapping errors, or [`PlanError::Unreachable`].
    pub fn between(
        &mut self,
        space: &PlanningSpace,
        start: Point,
        goal: Point,
        max_snap: f64,
    ) -> Result<PlannedPath, PlanError> {
        let s = space.snap("start", start, max_snap, None)?;
        let comp = space.component(s.cell);
        let g = match space.snap("goal", goal, max_snap, Some(comp)) {
            Ok(g) => g,
            // A goal that fits the space but only in another region is unreachable; any other
            // failure (outside the map, no free cell near) is reported as it is.
            Err(e) => {
                return Err(match space.snap("goal", goal, max_snap, None) {
                    Ok(_) => PlanError::Unreachable { start, goal },
                    Err(_) => e,
                });
            }
        };
        let path = self
            .search(space, s.cell, g.cell)
            .ok_or(PlanError::Unreachable { start, goal })?;
        Ok(PlannedPath::new(space.geometry(), path, s.moved, g.moved))
    }
}

/// A planned path in world terms.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedPath {
    /// The grid path.
    pub grid: GridPath,
    /// World polyline through cell centres (straight runs merged), start first.
    pub points: Vec<Point>,
    /// Length in metres.
    pub length: f64,
    /// How far the start was moved to reach free space, in metres.
    pub start_moved: f64,
    /// How far the goal was moved to reach free space, in metres.
    pub goal_moved: f64,
}

impl PlannedPath {
    /// The path of `grid` on `geometry`: its polyline and length, with the distances its ends
    /// were moved to reach free space.
    pub fn new(geometry: &GridGeometry, grid: GridPath, start_moved: f64, goal_moved: f64) -> Self {
        let points = grid.polyline(geometry);
        let length = grid.length_m(geometry.resolution());
        Self {
            grid,
            points,
            length,
            start_moved,
            goal_moved,
        }
    }
}

/// Path costs from one source cell to every cell of its region (Dijkstra).
///
/// A field may be computed only up to a cost ([`Self::compute_within`]): the search stops once
/// every cell up to that cost is settled and keeps its queue. Queries of a cell that lies
/// farther (reachable, by the region labels, but not yet settled) complete the search once,
/// lazily, from where it stopped, so every query answers exactly as the full field would.
#[derive(Debug, Clone)]
pub struct DistanceField {
    geometry: GridGeometry,
    source: usize,
    /// Final for costs ≤ `settled`; tentative or [`UNREACHED`] beyond.
    cost: Vec<u32>,
    /// Largest settled cost ([`UNREACHED`] once the field is complete).
    settled: u32,
    /// What completing the search needs (`None` when complete).
    resume: Option<Box<Resume>>,
    /// The completed field, computed on the first query beyond `settled`.
    full: OnceLock<Vec<u32>>,
}

#[derive(Debug, Clone)]
struct Resume {
    queue: MonotoneQueue,
    masks: Arc<Vec<u8>>,
    component: Arc<Vec<u32>>,
}

/// Runs Dijkstra from the queue's state until the smallest key exceeds `until`.
fn dijkstra_run(masks: &[u8], w: usize, cost: &mut [u32], heap: &mut MonotoneQueue, until: u32) {
    let table = moves(w);
    while let Some((c, k)) = heap.pop_at_most(until) {
        let k = k as usize;
        if c > cost[k] {
            continue;
        }
        for_neighbours(masks, &table, k, |nb, step| {
            let nc = c + step;
            if nc < cost[nb] {
                cost[nb] = nc;
                heap.push(nc, nb as u32);
            }
        });
    }
}

impl DistanceField {
    /// The field from passable cell `source` over the whole region.
    ///
    /// # Complexity
    /// O(N) in the size of the region.
    pub fn compute(space: &PlanningSpace, source: usize) -> Self {
        Self::compute_within(space, source, f64::INFINITY)
    }

    /// The field from `source`, searched up to `max_m` metres of path (further cells are
    /// settled lazily when first asked for; [`Self::distance_within_m`] never does that).
    pub fn compute_within(space: &PlanningSpace, source: usize, max_m: f64) -> Self {
        let n = space.geometry().len();
        let mut cost = vec![UNREACHED; n];
        // Cells of cost ≤ `until` are settled; one unit of margin over max_m.
        let until = if max_m.is_finite() && max_m >= 0.0 {
            let c = (max_m / space.geometry().resolution() * f64::from(STRAIGHT)).ceil() + 1.0;
            if c < f64::from(UNREACHED - 1) {
                c as u32
            } else {
                UNREACHED
            }
        } else {
            UNREACHED
        };
        let mut heap = MonotoneQueue::default();
        if space.is_passable(source) {
            cost[source] = 0;
            heap.push(0, source as u32);
            dijkstra_run(
                space.move_masks(),
                space.geometry().width(),
                &mut cost,
                &mut heap,
                until,
            );
        }
        let complete = heap.peek_key().is_none();
        let resume = (!complete).then(|| {
            let (masks, component) = space.shared();
            Box::new(Resume {
                queue: heap,
                masks,
                component,
            })
        });
        Self {
            geometry: *space.geometry(),
            source,
            cost,
            settled: if complete { UNREACHED } else { until },
            resume,
            full: OnceLock::new(),
        }
    }

    /// The field from `source`, stopping at cost `max_cost`: cells farther away stay
    /// unreached (for good: queries do not complete this field).
    pub fn compute_bounded(space: &PlanningSpace, source: usize, max_cost: u32) -> Self {
        let n = space.geometry().len();
        let mut cost = vec![UNREACHED; n];
        if space.is_passable(source) {
            let w = space.geometry().width();
            let table = moves(w);
            let masks = space.move_masks();
            let mut heap = MonotoneQueue::default();
            cost[source] = 0;
            heap.push(0, source as u32);
            while let Some((c, k)) = heap.pop() {
                let k = k as usize;
                if c > cost[k] {
                    continue;
                }
                for_neighbours(masks, &table, k, |nb, step| {
                    let nc = c + step;
                    if nc < cost[nb] && nc <= max_cost {
                        cost[nb] = nc;
                        heap.push(nc, nb as u32);
                    }
                });
            }
        }
        Self {
            geometry: *space.geometry(),
            source,
            cost,
            settled: UNREACHED,
            resume: None,
            full: OnceLock::new(),
        }
    }

    /// Whether the field is complete (no lazy part left).
    pub fn is_complete(&self) -> bool {
        self.resume.is_none() || self.full.get().is_some()
    }

    /// The complete cost array (completing the search if needed).
    fn full_costs(&self) -> &[u32] {
        match &self.resume {
            None => &self.cost,
            Some(r) => self.full.get_or_init(|| {
                let mut cost = self.cost.clone();
                let mut heap = r.queue.clone();
                dijkstra_run(
                    &r.masks,
                    self.geometry.width(),
                    &mut cost,
                    &mut heap,
                    UNREACHED,
                );
                cost
            }),
        }
    }

    /// Whether `cell` is reachable from the source (no search needed).
    pub fn reaches(&self, cell: usize) -> bool {
        match &self.resume {
            None => self.cost[cell] != UNREACHED,
            Some(r) => {
                r.component[cell] != crate::planning::NO_COMPONENT
                    && r.component[cell] == r.component[self.source]
            }
        }
    }

    /// Path distance in metres to a cell settled by the bounded search, `None` when it is
    /// unreachable or farther than the bound of [`Self::compute_within`] (which is at least
    /// its `max_m`). Never completes the field.
    pub fn distance_within_m(&self, cell: usize) -> Option<f64> {
        let c = self.cost[cell];
        (c != UNREACHED && (self.resume.is_none() || c <= self.settled))
            .then(|| cost_to_m(c, self.geometry.resolution()))
    }

    /// The source cell.
    pub fn source(&self) -> usize {
        self.source
    }

    /// Integer cost of a cell, `None` when unreached.
    pub fn cost(&self, cell: usize) -> Option<u32> {
        let c = self.cost[cell];
        if c != UNREACHED && (self.resume.is_none() || c <= self.settled) {
            return Some(c);
        }
        if !self.reaches(cell) {
            return None;
        }
        let c = self.full_costs()[cell];
        (c != UNREACHED).then_some(c)
    }

    /// The raw cost array ([`UNREACHED`] for unreached cells), complete.
    pub fn costs(&self) -> &[u32] {
        self.full_costs()
    }

    /// Path distance from the source to a cell, in metres.
    pub fn distance_m(&self, cell: usize) -> Option<f64> {
        self.cost(cell)
            .map(|c| cost_to_m(c, self.geometry.resolution()))
    }

    /// Path distance from the source to the cell containing a world point, in metres.
    pub fn distance_at(&self, p: Point) -> Option<f64> {
        self.geometry.index_of(p).and_then(|k| self.distance_m(k))
    }

    /// A cheapest path from `cell` back to the source, found by descending the field
    /// (deterministic: the first consistent neighbour in a fixed order).
    pub fn path_to_source(&self, space: &PlanningSpace, cell: usize) -> Option<GridPath> {
        let total = self.cost(cell)?;
        // Settled costs suffice below the bound: a descent only visits smaller costs, and a
        // tentative cost above the bound never matches `ck − step` ≤ the bound.
        let costs: &[u32] = if total <= self.settled || self.resume.is_none() {
            &self.cost
        } else {
            self.full_costs()
        };
        let table = moves(self.geometry.width());
        let masks = space.move_masks();
        let mut cells = vec![cell];
        let mut k = cell;
        while k != self.source {
            let ck = costs[k];
            let mut next = None;
            for_neighbours(masks, &table, k, |n, step| {
                if next.is_none() && costs[n] != UNREACHED && costs[n] + step == ck {
                    next = Some(n);
                }
            });
            k = next?;
            cells.push(k);
        }
        Some(GridPath { cells, cost: total })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::GridGeometry;

    fn space_from(rows: &[&str]) -> PlanningSpace {
        // rows[0] is the top row, as in an image.
        let h = rows.len();
        let w = rows[0].len();
        let g = GridGeometry::new(w, h, 1.0, [0.0; 3]).unwrap();
        let mut mask = vec![false; w * h];
        for (r, row) in rows.iter().enumerate() {
            let j = h - 1 - r;
            for (i, ch) in row.chars().enumerate() {
                mask[j * w + i] = ch == '.';
            }
        }
        PlanningSpace::from_passable(g, mask)
    }

    #[test]
    fn straight_and_diagonal_costs() {
        let s = space_from(&["#######", "#.....#", "#.....#", "#.....#", "#######"]);
        let g = *s.geometry();
        let mut a = AStar::new(g.len());
        let p = a.search(&s, g.index(1, 1), g.index(5, 1)).unwrap();
        assert_eq!(p.cost, 4 * STRAIGHT);
        let p = a.search(&s, g.index(1, 1), g.index(3, 3)).unwrap();
        assert_eq!(p.cost, 2 * DIAGONAL);
        let p = a.search(&s, g.index(1, 1), g.index(5, 3)).unwrap();
        assert_eq!(p.cost, 2 * DIAGONAL + 2 * STRAIGHT);
        assert_eq!(p.polyline(&g).len(), 3);
    }

    #[test]
    fn a_bounded_field_answers_like_the_full_one() {
        let s = space_from(&[
            "############",
            "#....#.....#",
            "#.##.#.###.#",
            "#.#..#...#.#",
            "#.#.####.#.#",
            "#...#......#",
            "#####..#####",
            "#.#........#",
            "############",
        ]);
        let g = *s.geometry();
        let src = g.index(1, 1);
        let full = DistanceField::compute(&s, src);
        assert!(full.is_complete());
        for max_m in [0.0, 1.0, 3.5, 7.0, 100.0] {
            let f = DistanceField::compute_within(&s, src, max_m);
            // What the bounded search settled, without completing anything.
            for k in 0..g.len() {
                match f.distance_within_m(k) {
                    Some(d) => assert_eq!(Some(d), full.distance_m(k)),
                    None => assert!(full.distance_m(k).is_none_or(|d| d > max_m)),
                }
                assert_eq!(f.reaches(k), full.cost(k).is_some());
            }
            // Every query, completing lazily when needed.
            let lazy = f.clone();
            for k in 0..g.len() {
                assert_eq!(lazy.cost(k), full.cost(k), "max {max_m}, cell {k}");
                assert_eq!(
                    lazy.path_to_source(&s, k),
                    full.path_to_source(&s, k),
                    "max {max_m}, cell {k}"
                );
            }
            assert_eq!(lazy.costs(), full.costs());
            assert!(lazy.is_complete());
        }
    }

    #[test]
    fn no_corner_cutting() {
        // Two free cells touching only at a corner are not connected.
        let s = space_from(&["####", "#.##", "##.#", "####"]);
        let g = *s.geometry();
        let mut a = AStar::new(g.len());
        assert!(a.search(&s, g.index(1, 2), g.index(2, 1)).is_none());
    }

    #[test]
    fn around_a_wall() {
        let s = space_from(&[
            "#########",
            "#...#...#",
            "#...#...#",
            "#.......#",
            "#########",
        ]);
        let g = *s.geometry();
        let mut a = AStar::new(g.len());
        let p = a.search(&s, g.index(1, 3), g.index(7, 3)).unwrap();
        for &c in &p.cells {
            assert!(s.is_passable(c));
        }
        let f = DistanceField::compute(&s, g.index(1, 3));
        assert_eq!(f.cost(g.index(7, 3)), Some(p.cost));
        let back = f.path_to_source(&s, g.index(7, 3)).unwrap();
        assert_eq!(back.cost, p.cost);
        assert_eq!(*back.cells.last().unwrap(), g.index(1, 3));
    }
}
