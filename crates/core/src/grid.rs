//! Occupancy grids and the geometry that ties grid cells to the world (map) frame.
//!
//! Conventions (ROS `nav_msgs/OccupancyGrid`, docs/design.md §2):
//! - cell `(i, j)` is column `i` (along +x of the grid frame) and row `j` (along +y); row 0 is the
//!   bottom row of the map, i.e. the *last* row of the image file;
//! - the flat index of `(i, j)` is `j * width + i`;
//! - the grid frame is the pose `origin = [x, y, yaw]` of the lower-left corner of cell `(0, 0)`
//!   in the world frame; a yaw other than zero rotates the whole grid about that corner.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// A point in the plane, in metres.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point {
    /// x coordinate in metres.
    pub x: f64,
    /// y coordinate in metres.
    pub y: f64,
}

impl Point {
    /// A point from its coordinates in metres.
    pub const fn new(x: f64, y: f64) -> Self {
        Self { x, y }
    }

    /// Euclidean distance to `other`, in metres.
    pub fn distance(self, other: Self) -> f64 {
        (self.x - other.x).hypot(self.y - other.y)
    }

    /// Squared Euclidean distance to `other`, in square metres.
    pub fn distance_sq(self, other: Self) -> f64 {
        let dx = self.x - other.x;
        let dy = self.y - other.y;
        dx * dx + dy * dy
    }

    /// The point `t` of the way from `self` to `other` (`t = 0` is `self`, `t = 1` is `other`).
    #[must_use]
    pub fn lerp(self, other: Self, t: f64) -> Self {
        Self::new(
            self.x + (other.x - self.x) * t,
            self.y + (other.y - self.y) * t,
        )
    }
}

impl std::fmt::Display for Point {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // Millimetres for map-sized values; scientific notation for absurd ones.
        let c = |v: f64| {
            if v.abs() < 1e9 {
                format!("{v:.3}")
            } else {
                format!("{v:e}")
            }
        };
        write!(f, "({}, {})", c(self.x), c(self.y))
    }
}

/// A rigid 2-D transform: the pose `(x, y, yaw)` of a local frame in the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame2 {
    x: f64,
    y: f64,
    yaw: f64,
    cos: f64,
    sin: f64,
}

impl Frame2 {
    /// The frame whose origin is at `(x, y)` in the world, rotated by `yaw` radians
    /// (counter-clockwise).
    pub fn new(x: f64, y: f64, yaw: f64) -> Self {
        Self {
            x,
            y,
            yaw,
            cos: yaw.cos(),
            sin: yaw.sin(),
        }
    }

    /// The origin and yaw as `[x, y, yaw]` (the map YAML's `origin`).
    pub fn as_array(&self) -> [f64; 3] {
        [self.x, self.y, self.yaw]
    }

    /// Whether the frame is rotated with respect to the world.
    pub fn is_rotated(&self) -> bool {
        self.yaw != 0.0
    }

    /// Local coordinates of a world point.
    pub fn to_local(&self, p: Point) -> Point {
        let dx = p.x - self.x;
        let dy = p.y - self.y;
        Point::new(
            self.cos * dx + self.sin * dy,
            -self.sin * dx + self.cos * dy,
        )
    }

    /// World coordinates of a local point.
    pub fn to_world(&self, p: Point) -> Point {
        Point::new(
            self.x + self.cos * p.x - self.sin * p.y,
            self.y + self.sin * p.x + self.cos * p.y,
        )
    }

    /// A world yaw expressed in the local frame.
    pub fn yaw_to_local(&self, yaw: f64) -> f64 {
        yaw - self.yaw
    }

    /// A local yaw expressed in the world frame.
    pub fn yaw_to_world(&self, yaw: f64) -> f64 {
        yaw + self.yaw
    }
}

/// Errors building a grid.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum GridError {
    /// Width or height is zero or too large.
    #[error("grid size {width} x {height} is invalid (expected 1 to {max} cells on each side)")]
    BadSize {
        /// Width in cells.
        width: usize,
        /// Height in cells.
        height: usize,
        /// Largest accepted side.
        max: usize,
    },
    /// The resolution is not a number of metres in [[`MIN_RESOLUTION`], [`MAX_RESOLUTION`]].
    #[error(
        "resolution {0:?} is invalid (expected metres per cell in [{MIN_RESOLUTION:?}, \
         {MAX_RESOLUTION:?}])"
    )]
    BadResolution(f64),
    /// The origin has a non-finite component or lies too far out.
    #[error(
        "origin {0:?} is invalid (expected [x, y, yaw] with |x|, |y| <= {MAX_ORIGIN:?} m and \
         |yaw| <= {MAX_YAW:?} rad)"
    )]
    BadOrigin([f64; 3]),
    /// The cell vector has the wrong length.
    #[error("expected {expected} cells for the grid, got {got}")]
    WrongCellCount {
        /// width × height.
        expected: usize,
        /// Length given.
        got: usize,
    },
}

/// The largest side of a grid in cells (keeps every flat index inside `u32`).
pub const MAX_GRID_SIDE: usize = 1 << 15;

/// The finest grid resolution accepted, metres per cell (1 mm).
pub const MIN_RESOLUTION: f64 = 1e-3;

/// The coarsest grid resolution accepted, metres per cell.
pub const MAX_RESOLUTION: f64 = 1e3;

/// The farthest a grid's origin may lie from the frame's zero, metres (10,000 km: beyond it a
/// cell centre loses sub-millimetre precision).
pub const MAX_ORIGIN: f64 = 1e7;

/// The largest origin yaw accepted, radians (any real angle, written unwrapped).
pub const MAX_YAW: f64 = 1e3;

/// Size, resolution and placement of a regular grid in the world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridGeometry {
    width: usize,
    height: usize,
    resolution: f64,
    frame: Frame2,
}

impl GridGeometry {
    /// A grid of `width × height` square cells of side `resolution` metres, whose lower-left
    /// corner sits at `origin = [x, y, yaw]`.
    ///
    /// # Errors
    /// If a side is 0 or over [`MAX_GRID_SIDE`], the resolution is not positive and finite, or
    /// the origin is not finite.
    pub fn new(
        width: usize,
        height: usize,
        resolution: f64,
        origin: [f64; 3],
    ) -> Result<Self, GridError> {
        if width == 0 || height == 0 || width > MAX_GRID_SIDE || height > MAX_GRID_SIDE {
            return Err(GridError::BadSize {
                width,
                height,
                max: MAX_GRID_SIDE,
            });
        }
        if !(MIN_RESOLUTION..=MAX_RESOLUTION).contains(&resolution) {
            return Err(GridError::BadResolution(resolution));
        }
        let [x, y, yaw] = origin;
        if !(x.abs() <= MAX_ORIGIN && y.abs() <= MAX_ORIGIN && yaw.abs() <= MAX_YAW) {
            return Err(GridError::BadOrigin(origin));
        }
        Ok(Self {
            width,
            height,
            resolution,
            frame: Frame2::new(origin[0], origin[1], origin[2]),
        })
    }

    /// Number of columns.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Number of rows.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.width * self.height
    }

    /// Always false: a grid has at least one cell.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Cell side in metres.
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// The grid frame (pose of the lower-left corner).
    pub fn frame(&self) -> &Frame2 {
        &self.frame
    }

    /// `[x, y, yaw]` of the lower-left corner.
    pub fn origin(&self) -> [f64; 3] {
        self.frame.as_array()
    }

    /// Width in metres.
    pub fn width_m(&self) -> f64 {
        self.width as f64 * self.resolution
    }

    /// Height in metres.
    pub fn height_m(&self) -> f64 {
        self.height as f64 * self.resolution
    }

    /// Area of one cell in square metres.
    pub fn cell_area(&self) -> f64 {
        self.resolution * self.resolution
    }

    /// Flat index of column `i`, row `j`.
    pub fn index(&self, i: usize, j: usize) -> usize {
        debug_assert!(i < self.width && j < self.height);
        j * self.width + i
    }

    /// Column and row of a flat index.
    pub fn coords(&self, index: usize) -> (usize, usize) {
        (index % self.width, index / self.width)
    }

    /// Continuous grid coordinates (in cells, not metres) of a world point: cell `(i, j)` covers
    /// `[i, i+1) × [j, j+1)`.
    pub fn world_to_grid(&self, p: Point) -> (f64, f64) {
        let l = self.frame.to_local(p);
        (l.x / self.resolution, l.y / self.resolution)
    }

    /// The world point at continuous grid coordinates `(gx, gy)` (in cells).
    pub fn grid_to_world(&self, gx: f64, gy: f64) -> Point {
        self.frame
            .to_world(Point::new(gx * self.resolution, gy * self.resolution))
    }

    /// The cell containing a world point, or `None` outside the grid.
    ///
    /// A point on a cell boundary belongs to the cell above/right of it. Boundaries are nudged
    /// by 10⁻⁹ cells so that this holds whatever the rounding of a rotated frame: the centres of
    /// 1 m model cells lie exactly on corners of a 0.1 m map grid with the same origin, and must
    /// fall into the same map cell in every frame.
    pub fn cell_of(&self, p: Point) -> Option<(usize, usize)> {
        const NUDGE: f64 = 1e-9;
        let (gx, gy) = self.world_to_grid(p);
        let i = (gx + NUDGE).floor();
        let j = (gy + NUDGE).floor();
        if i >= 0.0 && j >= 0.0 && i < self.width as f64 && j < self.height as f64 {
            Some((i as usize, j as usize))
        } else {
            None
        }
    }

    /// Flat index of the cell containing a world point, or `None` outside the grid.
    pub fn index_of(&self, p: Point) -> Option<usize> {
        self.cell_of(p).map(|(i, j)| self.index(i, j))
    }

    /// World coordinates of the centre of cell `(i, j)`.
    pub fn cell_centre(&self, i: usize, j: usize) -> Point {
        self.grid_to_world(i as f64 + 0.5, j as f64 + 0.5)
    }

    /// World coordinates of the centre of the cell with flat index `index`.
    pub fn index_centre(&self, index: usize) -> Point {
        let (i, j) = self.coords(index);
        self.cell_centre(i, j)
    }

    /// The four world corners of the grid: lower-left, lower-right, upper-right, upper-left.
    pub fn corners(&self) -> [Point; 4] {
        let (w, h) = (self.width as f64, self.height as f64);
        [
            self.grid_to_world(0.0, 0.0),
            self.grid_to_world(w, 0.0),
            self.grid_to_world(w, h),
            self.grid_to_world(0.0, h),
        ]
    }

    /// The axis-aligned world bounding box `(min, max)` of the grid.
    pub fn world_bounds(&self) -> (Point, Point) {
        let c = self.corners();
        let mut min = c[0];
        let mut max = c[0];
        for p in &c[1..] {
            min.x = min.x.min(p.x);
            min.y = min.y.min(p.y);
            max.x = max.x.max(p.x);
            max.y = max.y.max(p.y);
        }
        (min, max)
    }
}

/// What a map cell is, after thresholding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Occupancy {
    /// Known to be free.
    Free,
    /// Known to be occupied.
    Occupied,
    /// Not known (never seen, or between the thresholds).
    Unknown,
}

/// Counts of free, occupied and unknown cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct OccupancyCounts {
    /// Free cells.
    pub free: usize,
    /// Occupied cells.
    pub occupied: usize,
    /// Unknown cells.
    pub unknown: usize,
}

/// An occupancy grid: geometry, the thresholded state of each cell, and the
/// `nav_msgs/OccupancyGrid` value of each cell (0–100, or −1 for unknown).
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGrid {
    geometry: GridGeometry,
    cells: Vec<Occupancy>,
    values: Vec<i8>,
}

impl OccupancyGrid {
    /// A grid from the state of each cell (flat, row 0 at the bottom). Values are derived:
    /// 0 free, 100 occupied, −1 unknown.
    ///
    /// # Errors
    /// If `cells` does not have `width × height` entries.
    pub fn from_cells(geometry: GridGeometry, cells: Vec<Occupancy>) -> Result<Self, GridError> {
        let values = cells
            .iter()
            .map(|c| match c {
                Occupancy::Free => 0,
                Occupancy::Occupied => 100,
                Occupancy::Unknown => -1,
            })
            .collect();
        Self::from_parts(geometry, cells, values)
    }

    /// A grid whose cell states are `state(centre)` of each cell's world centre (for synthetic
    /// maps in tests, benchmarks and generators).
    pub fn from_fn(geometry: GridGeometry, state: impl Fn(Point) -> Occupancy) -> Self {
        let cells = (0..geometry.len())
            .map(|k| state(geometry.index_centre(k)))
            .collect();
        Self::from_cells(geometry, cells).expect("one state per cell")
    }

    /// A grid from states and `nav_msgs/OccupancyGrid` values (both flat, row 0 at the bottom).
    ///
    /// # Errors
    /// If either vector does not have `width × height` entries.
    pub fn from_parts(
        geometry: GridGeometry,
        cells: Vec<Occupancy>,
        values: Vec<i8>,
    ) -> Result<Self, GridError> {
        for got in [cells.len(), values.len()] {
            if got != geometry.len() {
                return Err(GridError::WrongCellCount {
                    expected: geometry.len(),
                    got,
                });
            }
        }
        Ok(Self {
            geometry,
            cells,
            values,
        })
    }

    /// The grid's geometry.
    pub fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    /// State of every cell, flat, row 0 at the bottom.
    pub fn cells(&self) -> &[Occupancy] {
        &self.cells
    }

    /// `nav_msgs/OccupancyGrid` value of every cell, flat, row 0 at the bottom.
    pub fn values(&self) -> &[i8] {
        &self.values
    }

    /// State of cell `(i, j)`.
    pub fn get(&self, i: usize, j: usize) -> Occupancy {
        self.cells[self.geometry.index(i, j)]
    }

    /// State of the cell containing a world point; `Unknown` outside the map.
    pub fn at(&self, p: Point) -> Occupancy {
        self.geometry
            .index_of(p)
            .map_or(Occupancy::Unknown, |k| self.cells[k])
    }

    /// One 8-bit pixel per cell, `shade` of its state, in image order (first row at the top,
    /// as PGM and PNG store it).
    pub fn image_pixels(&self, shade: impl Fn(Occupancy) -> u8) -> Vec<u8> {
        let w = self.geometry.width();
        self.cells
            .chunks_exact(w)
            .rev()
            .flatten()
            .map(|&c| shade(c))
            .collect()
    }

    /// Counts of free, occupied and unknown cells.
    pub fn counts(&self) -> OccupancyCounts {
        let mut c = OccupancyCounts::default();
        for cell in &self.cells {
            match cell {
                Occupancy::Free => c.free += 1,
                Occupancy::Occupied => c.occupied += 1,
                Occupancy::Unknown => c.unknown += 1,
            }
        }
        c
    }

    /// Area of the free cells in square metres.
    pub fn free_area_m2(&self) -> f64 {
        self.counts().free as f64 * self.geometry.cell_area()
    }
}

/// Visits, in order from `a` to `b`, every grid cell `(i, j)` the segment touches (exact
/// traversal, Amanatides & Woo 1987; cells may lie outside the grid, so indices are signed).
/// Stops early, returning `false`, as soon as `visit` returns `false`; returns `true` when every
/// cell was visited.
pub fn visit_segment_cells(
    geometry: &GridGeometry,
    a: Point,
    b: Point,
    mut visit: impl FnMut(i64, i64) -> bool,
) -> bool {
    let (ax, ay) = geometry.world_to_grid(a);
    let (bx, by) = geometry.world_to_grid(b);
    let (mut i, mut j) = (ax.floor() as i64, ay.floor() as i64);
    let (ie, je) = (bx.floor() as i64, by.floor() as i64);
    let (dx, dy) = (bx - ax, by - ay);
    let axis = |d: f64, start: f64, cell: i64| -> (i64, f64, f64) {
        if d > 0.0 {
            (1, (cell as f64 + 1.0 - start) / d, 1.0 / d)
        } else if d < 0.0 {
            (-1, (start - cell as f64) / -d, -1.0 / d)
        } else {
            (0, f64::INFINITY, f64::INFINITY)
        }
    };
    let (si, mut tx, dtx) = axis(dx, ax, i);
    let (sj, mut ty, dty) = axis(dy, ay, j);
    if !visit(i, j) {
        return false;
    }
    // Exactly |Δi| + |Δj| cell crossings lead to the end cell.
    for _ in 0..(ie - i).abs() + (je - j).abs() {
        if tx < ty {
            i += si;
            tx += dtx;
        } else {
            j += sj;
            ty += dty;
        }
        if !visit(i, j) {
            return false;
        }
    }
    true
}

/// Exact squared Euclidean distance transform (Felzenszwalb & Huttenlocher 2012).
///
/// Returns, for every cell, the squared distance in cells from its centre to the centre of the
/// nearest cell where `seed` is true (`f64::INFINITY` when there is none). Runs in
/// O(width × height).
pub fn squared_distance_transform(width: usize, height: usize, seed: &[bool]) -> Vec<f64> {
    assert_eq!(
        seed.len(),
        width * height,
        "seed length must be width × height"
    );
    let inf = f64::INFINITY;
    let mut d: Vec<f64> = seed.iter().map(|&s| if s { 0.0 } else { inf }).collect();
    let n = width.max(height);
    let mut f = vec![0.0; n];
    let mut out = vec![0.0; n];
    let mut v = vec![0usize; n];
    let mut z = vec![0.0; n + 1];
    // Columns.
    for i in 0..width {
        for j in 0..height {
            f[j] = d[j * width + i];
        }
        dt_1d(&f[..height], &mut out[..height], &mut v, &mut z);
        for j in 0..height {
            d[j * width + i] = out[j];
        }
    }
    // Rows.
    for j in 0..height {
        let row = &mut d[j * width..(j + 1) * width];
        f[..width].copy_from_slice(row);
        dt_1d(&f[..width], &mut out[..width], &mut v, &mut z);
        row.copy_from_slice(&out[..width]);
    }
    d
}

/// One-dimensional squared distance transform of a sampled function (lower envelope of parabolas).
fn dt_1d(f: &[f64], out: &mut [f64], v: &mut [usize], z: &mut [f64]) {
    let n = f.len();
    // Find the first finite sample; if none, the output stays infinite.
    let Some(first) = f.iter().position(|x| x.is_finite()) else {
        out.fill(f64::INFINITY);
        return;
    };
    let mut k = 0usize;
    v[0] = first;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    for q in (first + 1)..n {
        if !f[q].is_finite() {
            continue;
        }
        let qf = q as f64;
        loop {
            let p = v[k];
            let pf = p as f64;
            let s = ((f[q] + qf * qf) - (f[p] + pf * pf)) / (2.0 * (qf - pf));
            if s <= z[k] {
                if k == 0 {
                    // Cannot happen for finite envelopes (z[0] = -inf), kept for safety.
                    break;
                }
                k -= 1;
            } else {
                k += 1;
                v[k] = q;
                z[k] = s;
                z[k + 1] = f64::INFINITY;
                break;
            }
        }
    }
    k = 0;
    for (q, o) in out.iter_mut().enumerate() {
        let qf = q as f64;
        while z[k + 1] < qf {
            k += 1;
        }
        let p = v[k] as f64;
        *o = (qf - p) * (qf - p) + f[v[k]];
    }
}

#[cfg(test)]
#[expect(
    clippy::approx_constant,
    reason = "the Stata map's origin yaw is literally 3.14"
)]
mod tests {
    use super::*;

    #[test]
    fn image_pixels_put_the_top_row_first() {
        let g = GridGeometry::new(3, 2, 1.0, [0.0; 3]).unwrap();
        // Row 0 (bottom): free, occupied, unknown; row 1 (top): all free but the last.
        let cells = [
            Occupancy::Free,
            Occupancy::Occupied,
            Occupancy::Unknown,
            Occupancy::Free,
            Occupancy::Free,
            Occupancy::Occupied,
        ];
        let grid = OccupancyGrid::from_cells(g, cells.to_vec()).unwrap();
        let px = grid.image_pixels(|c| match c {
            Occupancy::Free => 1,
            Occupancy::Occupied => 2,
            Occupancy::Unknown => 3,
        });
        assert_eq!(px, [1, 1, 2, 1, 2, 3]);
    }

    fn close(a: Point, b: Point) -> bool {
        a.distance(b) < 1e-9
    }

    #[test]
    fn frame_round_trip_rotated() {
        let f = Frame2::new(25.9, 48.5, 3.14);
        for &(x, y) in &[(0.0, 0.0), (1.0, 2.0), (-30.5, 7.25), (100.0, -3.0)] {
            let p = Point::new(x, y);
            assert!(close(f.to_world(f.to_local(p)), p));
            assert!(close(f.to_local(f.to_world(p)), p));
        }
        // A quarter turn maps local +x to world +y.
        let q = Frame2::new(1.0, 1.0, std::f64::consts::FRAC_PI_2);
        assert!(close(
            q.to_world(Point::new(1.0, 0.0)),
            Point::new(1.0, 2.0)
        ));
    }

    #[test]
    fn cell_round_trip_rotated_origin() {
        let g = GridGeometry::new(1730, 1300, 0.0504, [25.9, 48.5, 3.14]).unwrap();
        for &(i, j) in &[(0, 0), (1729, 0), (0, 1299), (1000, 333), (1729, 1299)] {
            let c = g.cell_centre(i, j);
            assert_eq!(g.cell_of(c), Some((i, j)));
        }
        // Far away points are outside.
        assert_eq!(g.cell_of(Point::new(1e4, 1e4)), None);
        // With yaw ≈ π the grid extends towards −x, −y from its origin.
        let c = g.cell_centre(10, 10);
        assert!(c.x < 25.9 && c.y < 48.5);
    }

    #[test]
    fn cell_of_unrotated() {
        let g = GridGeometry::new(10, 5, 0.5, [-1.0, 2.0, 0.0]).unwrap();
        assert_eq!(g.cell_of(Point::new(-1.0, 2.0)), Some((0, 0)));
        assert_eq!(g.cell_of(Point::new(-0.01, 2.49)), Some((1, 0)));
        assert_eq!(g.cell_of(Point::new(3.99, 4.49)), Some((9, 4)));
        assert_eq!(g.cell_of(Point::new(4.0, 3.0)), None);
        assert_eq!(g.cell_of(Point::new(-1.01, 3.0)), None);
        assert!(close(g.cell_centre(0, 0), Point::new(-0.75, 2.25)));
        assert_eq!(g.index(3, 2), 23);
        assert_eq!(g.coords(23), (3, 2));
    }

    #[test]
    fn bad_geometry() {
        assert!(matches!(
            GridGeometry::new(0, 5, 1.0, [0.0; 3]),
            Err(GridError::BadSize { .. })
        ));
        assert_eq!(
            GridGeometry::new(5, 5, -0.05, [0.0; 3]),
            Err(GridError::BadResolution(-0.05))
        );
        assert!(matches!(
            GridGeometry::new(5, 5, 0.05, [f64::NAN, 0.0, 0.0]),
            Err(GridError::BadOrigin(_))
        ));
    }

    #[test]
    fn edt_matches_brute_force() {
        let (w, h) = (23, 17);
        let mut seed = vec![false; w * h];
        for &k in &[0usize, 40, 77, 200, 390] {
            seed[k] = true;
        }
        let d = squared_distance_transform(w, h, &seed);
        for j in 0..h {
            for i in 0..w {
                let mut best = f64::INFINITY;
                for (k, &s) in seed.iter().enumerate() {
                    if s {
                        let (si, sj) = (k % w, k / w);
                        let dx = i as f64 - si as f64;
                        let dy = j as f64 - sj as f64;
                        best = best.min(dx * dx + dy * dy);
                    }
                }
                assert_eq!(d[j * w + i], best, "cell {i},{j}");
            }
        }
        let none = squared_distance_transform(4, 3, &[false; 12]);
        assert!(none.iter().all(|x| x.is_infinite()));
    }
}
