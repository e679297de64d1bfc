//! What blocks a view: the lines of sight of the simulated robot's perception and of the
//! found-person learner's virtual observers (`docs/found-model.md`), computed the same way for
//! both so that what the model learns is what the simulator checks.

use serde::{Deserialize, Serialize};

use crate::grid::{GridGeometry, Occupancy, OccupancyGrid, Point, visit_segment_cells};

/// What blocks the view.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Sight {
    /// Walls: the occupied cells of the map's largest connected occupied structure and of
    /// every structure that reaches the map's edge (walls are joined to each other and to the
    /// outer wall); free-standing furniture (tables, desks) does not block, as for a 3-D lidar
    /// that sees over it (default).
    #[default]
    Walls,
    /// Every occupied cell blocks.
    All,
    /// Nothing blocks.
    None,
}

impl Sight {
    /// The command-line id.
    pub fn id(self) -> &'static str {
        match self {
            Sight::Walls => "walls",
            Sight::All => "all",
            Sight::None => "none",
        }
    }

    /// The variant of an id.
    pub fn from_id(id: &str) -> Option<Self> {
        [Sight::Walls, Sight::All, Sight::None]
            .into_iter()
            .find(|s| s.id() == id)
    }
}

/// The opaque cells of a map under a [`Sight`] rule, and line-of-sight queries over them.
#[derive(Debug, Clone, PartialEq)]
pub struct Sightlines {
    geometry: GridGeometry,
    /// Cells that block the view; empty when nothing blocks.
    opaque: Vec<bool>,
}

impl Sightlines {
    /// The sight lines of `grid` under `sight`.
    pub fn new(grid: &OccupancyGrid, sight: Sight) -> Self {
        let geometry = *grid.geometry();
        let occupied: Vec<bool> = grid
            .cells()
            .iter()
            .map(|c| *c == Occupancy::Occupied)
            .collect();
        let opaque = match sight {
            Sight::None => Vec::new(),
            Sight::All => occupied,
            Sight::Walls => walls(&geometry, &occupied),
        };
        Self { geometry, opaque }
    }

    /// Sight lines that nothing blocks.
    pub fn open(geometry: GridGeometry) -> Self {
        Self {
            geometry,
            opaque: Vec::new(),
        }
    }

    /// Whether nothing blocks any view.
    pub fn is_open(&self) -> bool {
        self.opaque.is_empty()
    }

    /// Whether the straight line from `a` to `b` crosses no opaque cell (the cells of the two
    /// end points, and cells outside the map, do not count).
    pub fn line_of_sight(&self, a: Point, b: Point) -> bool {
        if self.opaque.is_empty() {
            return true;
        }
        let g = &self.geometry;
        let (w, h) = (g.width() as i64, g.height() as i64);
        let ends = [g.world_to_grid(a), g.world_to_grid(b)]
            .map(|(x, y)| (x.floor() as i64, y.floor() as i64));
        visit_segment_cells(g, a, b, |i, j| {
            ends.contains(&(i, j))
                || i < 0
                || j < 0
                || i >= w
                || j >= h
                || !self.opaque[(j * w + i) as usize]
        })
    }
}

/// The wall cells of an occupancy mask: the 8-connected occupied components that touch the
/// grid's edge, and the largest one.
fn walls(g: &GridGeometry, occupied: &[bool]) -> Vec<bool> {
    let (w, h) = (g.width(), g.height());
    let mut label = vec![u32::MAX; w * h];
    let mut sizes: Vec<usize> = Vec::new();
    let mut edge: Vec<bool> = Vec::new();
    let mut stack = Vec::new();
    for start in 0..w * h {
        if !occupied[start] || label[start] != u32::MAX {
            continue;
        }
        let id = sizes.len() as u32;
        let (mut size, mut touches) = (0usize, false);
        label[start] = id;
        stack.push(start);
        while let Some(k) = stack.pop() {
            size += 1;
            let (i, j) = (k % w, k / w);
            touches |= i == 0 || j == 0 || i + 1 == w || j + 1 == h;
            for dj in -1i64..=1 {
                for di in -1i64..=1 {
                    let (ni, nj) = (i as i64 + di, j as i64 + dj);
                    if (di, dj) == (0, 0) || ni < 0 || nj < 0 || ni >= w as i64 || nj >= h as i64 {
                        continue;
                    }
                    let n = nj as usize * w + ni as usize;
                    if occupied[n] && label[n] == u32::MAX {
                        label[n] = id;
                        stack.push(n);
                    }
                }
            }
        }
        sizes.push(size);
        edge.push(touches);
    }
    let largest = (0..sizes.len()).max_by_key(|&k| (sizes[k], std::cmp::Reverse(k)));
    let keep: Vec<bool> = (0..sizes.len())
        .map(|k| edge[k] || Some(k) == largest)
        .collect();
    label
        .iter()
        .map(|&l| l != u32::MAX && keep[l as usize])
        .collect()
}
