//! The demo building: the ground floor of a university building, 50 m × 25 m, as an occupancy
//! grid at 0.05 m (1000 × 500 cells), map origin `[0, 0, 0]` (x east, y north, metres).
//!
//! ```text
//!  y=25 +----------------------+----------------------+------------------------------+
//!       | lecture hall A       | lecture hall B       | cafeteria   [counter ######] |
//!       |  rows of desks       |  rows of desks       |  tables                      |
//!  y=15 +--d-------------d-----+---d-------------d----+------D-----------D-----------+
//!   W   |                      main corridor (4 m)                                   |  E
//!  entr |                                                                            | entr
//!  y=11 +-d-+ +---d--+---d--+---d--+  lift   +--d--+--d--+  .  sitting area  .  .    |
//!       |toi| |      |      |      |  lobby  |     |     |    (open to the corridor)|
//!       +---+s|  O1  |  O2  |  O3  |#########| O4  | O5  |   tables, benches        |
//!       |stor d      |      |      |# lifts #|     |     |                          |
//!  y=0  +-----+------+------+------+---------+-----+-----+--------------------------+
//!       x=0  5.2 7.6    12     16    20     28    32    36                         50
//! ```
//!
//! Outer walls are 0.3 m thick, interior walls 0.2 m; every door is at least 1.2 m wide. The
//! storage room opens onto a short dead-end corridor (`s`) off the main corridor, which is why
//! few people pass its door. The seed moves doors, tables and the sitting-area furniture by
//! up to a few decimetres and sets the lecture timetable; the rooms stay where they are.

use serde::{Deserialize, Serialize};

use super::rng::{STREAM_LAYOUT, sub_rng, uniform};
use person_search_core::grid::{GridGeometry, Occupancy, OccupancyGrid, Point};

/// Width of the building, metres.
pub const WIDTH_M: f64 = 50.0;
/// Depth of the building, metres.
pub const HEIGHT_M: f64 = 25.0;
/// Map resolution, metres per cell.
pub const RESOLUTION: f64 = 0.05;

const T_OUT: f64 = 0.3;
/// South side of the main corridor (north face of the south rooms' wall).
const CORR_S: f64 = 11.0;
/// North side of the main corridor.
const CORR_N: f64 = 15.0;
/// Centre line of the corridor.
const CORR_Y: f64 = 13.0;

/// An axis-aligned rectangle `[x0, x1] × [y0, y1]` in metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Rect {
    /// Left.
    pub x0: f64,
    /// Bottom.
    pub y0: f64,
    /// Right.
    pub x1: f64,
    /// Top.
    pub y1: f64,
}

impl Rect {
    /// The rectangle with corners `(x0, y0)` and `(x1, y1)`.
    pub const fn new(x0: f64, y0: f64, x1: f64, y1: f64) -> Self {
        Self { x0, y0, x1, y1 }
    }

    /// Whether a point lies inside (borders included).
    pub fn contains(&self, p: Point) -> bool {
        p.x >= self.x0 && p.x <= self.x1 && p.y >= self.y0 && p.y <= self.y1
    }

    /// The centre.
    pub fn centre(&self) -> Point {
        Point::new(0.5 * (self.x0 + self.x1), 0.5 * (self.y0 + self.y1))
    }
}

/// What a room is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RoomKind {
    /// A corridor.
    Corridor,
    /// A lecture hall.
    LectureHall,
    /// The cafeteria.
    Cafeteria,
    /// The sitting area.
    SittingArea,
    /// The lift lobby.
    LiftLobby,
    /// An office.
    Office,
    /// Toilets.
    Toilets,
    /// A storage room.
    Storage,
}

/// A room of the building.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Room {
    /// Name (`hall_a`, `cafeteria`, `office_1`, ...).
    pub name: String,
    /// What it is.
    pub kind: RoomKind,
    /// Its floor, inside the walls.
    pub rect: Rect,
}

/// A named help location (`places.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NamedPlace {
    /// Name (`stor`, `cafe`, ...).
    pub name: String,
    /// x in the map frame, metres.
    pub x: f64,
    /// y in the map frame, metres.
    pub y: f64,
}

impl NamedPlace {
    fn new(name: &str, x: f64, y: f64) -> Self {
        Self {
            name: name.into(),
            x,
            y,
        }
    }

    /// The position.
    pub fn point(&self) -> Point {
        Point::new(self.x, self.y)
    }
}

/// A waypoint of the robot's patrol.
#[derive(Debug, Clone, PartialEq)]
pub struct Waypoint {
    /// Name, for people reading the code and tests.
    pub name: &'static str,
    /// Position.
    pub at: Point,
    /// Probability that the robot waits here.
    pub wait_probability: f64,
    /// Range of the waiting time, seconds.
    pub wait_s: [f64; 2],
}

/// Cell contents while drawing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Paint {
    Free,
    /// Walls and the lift core: occupied and opaque.
    Wall,
    /// Desks, tables, shelves, benches: occupied, but a 3-D lidar sees over them.
    Furniture,
}

struct Canvas {
    geometry: GridGeometry,
    cells: Vec<Paint>,
}

impl Canvas {
    fn span(v0: f64, v1: f64, n: usize) -> std::ops::Range<usize> {
        let a = ((v0 / RESOLUTION).round().max(0.0) as usize).min(n);
        let b = ((v1 / RESOLUTION).round().max(0.0) as usize).min(n);
        a..b
    }

    fn fill(&mut self, r: Rect, v: Paint) {
        let g = self.geometry;
        for j in Self::span(r.y0, r.y1, g.height()) {
            for i in Self::span(r.x0, r.x1, g.width()) {
                self.cells[g.index(i, j)] = v;
            }
        }
    }

    fn wall(&mut self, x0: f64, y0: f64, x1: f64, y1: f64) {
        self.fill(Rect::new(x0, y0, x1, y1), Paint::Wall);
    }

    fn open(&mut self, x0: f64, y0: f64, x1: f64, y1: f64) {
        self.fill(Rect::new(x0, y0, x1, y1), Paint::Free);
    }

    fn furniture(&mut self, x0: f64, y0: f64, x1: f64, y1: f64) {
        self.fill(Rect::new(x0, y0, x1, y1), Paint::Furniture);
    }
}

/// The geometry of the generated building: map, opaque cells, rooms, seats and named points.
#[derive(Debug, Clone)]
pub struct Building {
    /// The occupancy grid.
    pub grid: OccupancyGrid,
    /// Cells that block the line of sight (walls, the lift core), flat like the grid.
    pub opaque: Vec<bool>,
    /// The rooms.
    pub rooms: Vec<Room>,
    /// Named help locations.
    pub places: Vec<NamedPlace>,
    /// The robot's patrol route, in order (a cycle).
    pub patrol: Vec<Waypoint>,
    /// Where the robot starts every day.
    pub dock: Point,
    /// Seats of each lecture hall (A, B).
    pub hall_seats: [Vec<Point>; 2],
    /// Seats at the cafeteria tables.
    pub cafe_seats: Vec<Point>,
    /// Places in the queue in front of the cafeteria counter.
    pub counter_queue: Vec<Point>,
    /// Seats of the sitting area.
    pub sitting_seats: Vec<Point>,
    /// Where people stand in the toilets.
    pub toilet_spots: Vec<Point>,
    /// Where people stand in the storage room.
    pub storage_spots: Vec<Point>,
    /// The desk chair of each office (where office workers appear and disappear).
    pub office_desks: Vec<Point>,
    /// West and east entrance (just inside the door).
    pub entrances: [Point; 2],
    /// In front of each lift door.
    pub lifts: [Point; 3],
}

/// Rounds to the grid (0.05 m) so that walls and doors fall on cell borders (and print short).
fn q(v: f64) -> f64 {
    (v * 20.0).round() / 20.0
}

impl Building {
    /// Draws the building for a seed.
    pub fn generate(seed: u64) -> Self {
        let mut rng = sub_rng(seed, &[STREAM_LAYOUT]);
        let mut jit = |amp: f64| q(uniform(&mut rng, -amp, amp));
        // Door centres (seeded).
        let hall_a_doors = [q(2.8 + jit(0.4)), q(12.2 + jit(0.4))];
        let hall_b_doors = [q(17.8 + jit(0.4)), q(27.2 + jit(0.3))];
        let cafe_doors = [q(34.0 + jit(0.4)), q(45.0 + jit(0.4))];
        let office_rooms = [
            (7.8, 11.8),
            (12.0, 16.0),
            (16.2, 20.0),
            (28.2, 32.0),
            (32.2, 35.8),
        ];
        let office_doors: Vec<f64> = office_rooms
            .iter()
            .map(|&(a, b)| q(0.5 * (a + b) + jit(0.3)))
            .collect();
        let toilet_door = q(2.6 + jit(0.3));
        let storage_door = q(3.6 + jit(0.4));
        let table_cols: Vec<f64> = [32.2, 35.0, 37.8, 40.6, 43.4, 46.2]
            .iter()
            .map(|&x| q(x + jit(0.1)))
            .collect();
        let groups: Vec<Point> = [
            (39.0, 7.6),
            (44.5, 7.6),
            (39.0, 3.8),
            (44.5, 3.8),
            (47.8, 5.7),
        ]
        .iter()
        .map(|&(x, y)| Point::new(q(x + jit(0.3)), q(y + jit(0.3))))
        .collect();

        let geometry = GridGeometry::new(
            (WIDTH_M / RESOLUTION).round() as usize,
            (HEIGHT_M / RESOLUTION).round() as usize,
            RESOLUTION,
            [0.0, 0.0, 0.0],
        )
        .expect("the building's geometry is valid");
        let mut c = Canvas {
            geometry,
            cells: vec![Paint::Free; geometry.len()],
        };

        // Outer walls and the two entrances (2.8 m wide, at the ends of the corridor).
        c.wall(0.0, 0.0, WIDTH_M, T_OUT);
        c.wall(0.0, HEIGHT_M - T_OUT, WIDTH_M, HEIGHT_M);
        c.wall(0.0, 0.0, T_OUT, HEIGHT_M);
        c.wall(WIDTH_M - T_OUT, 0.0, WIDTH_M, HEIGHT_M);
        c.open(0.0, 11.6, T_OUT, 14.4);
        c.open(WIDTH_M - T_OUT, 11.6, WIDTH_M, 14.4);

        // North band: hall A | hall B | cafeteria, doors onto the corridor.
        c.wall(T_OUT, CORR_N, WIDTH_M - T_OUT, CORR_N + 0.2);
        c.wall(15.0, CORR_N, 15.2, HEIGHT_M - T_OUT);
        c.wall(30.0, CORR_N, 30.2, HEIGHT_M - T_OUT);
        for &d in hall_a_doors.iter().chain(&hall_b_doors) {
            c.open(d - 0.8, CORR_N, d + 0.8, CORR_N + 0.2);
        }
        for &d in &cafe_doors {
            c.open(d - 1.0, CORR_N, d + 1.0, CORR_N + 0.2);
        }

        // South band: the corridor's south wall, open at the stub, the lift lobby and (between
        // pillars) the sitting area.
        c.wall(T_OUT, CORR_S - 0.2, 5.2, CORR_S);
        c.wall(7.6, CORR_S - 0.2, 20.2, CORR_S);
        c.wall(28.0, CORR_S - 0.2, 36.0, CORR_S);
        for x in [39.8, 43.8, 47.8] {
            c.wall(x, CORR_S - 0.4, x + 0.4, CORR_S);
        }
        // Room walls running south from the corridor.
        for (x0, x1) in [
            (5.0, 5.2),
            (7.6, 7.8),
            (11.8, 12.0),
            (16.0, 16.2),
            (20.0, 20.2),
            (28.0, 28.2),
            (32.0, 32.2),
            (35.8, 36.0),
        ] {
            c.wall(x0, T_OUT, x1, CORR_S - 0.2);
        }
        // Storage room below the toilets; its door opens onto the stub.
        c.wall(T_OUT, 8.0, 5.0, 8.2);
        c.open(5.0, storage_door - 0.6, 5.2, storage_door + 0.6);
        c.open(toilet_door - 0.6, CORR_S - 0.2, toilet_door + 0.6, CORR_S);
        for &d in &office_doors {
            c.open(d - 0.6, CORR_S - 0.2, d + 0.6, CORR_S);
        }
        // The lift core (shafts and stairs) south of the lobby.
        c.wall(20.2, T_OUT, 28.0, 5.0);

        // Lecture halls: six rows of desks with side and centre aisles, a lectern at the front
        // (north); people sit in the 0.6 m gap south of each desk row.
        let mut hall_seats = [Vec::new(), Vec::new()];
        for (h, blocks, lectern) in [
            (0, [(1.5, 6.9), (8.4, 13.8)], (7.0, 8.3)),
            (1, [(16.4, 21.8), (23.3, 28.7)], (21.9, 23.2)),
        ] {
            for k in 0..6 {
                let y = 17.0 + f64::from(k);
                for &(x0, x1) in &blocks {
                    c.furniture(x0, y, x1, y + 0.4);
                    for s in 0..9 {
                        hall_seats[h].push(Point::new(x0 + 0.3 + 0.6 * f64::from(s), y - 0.3));
                    }
                }
            }
            c.furniture(lectern.0, 23.6, lectern.1, 24.1);
        }

        // Cafeteria: a counter along the north wall (east part), tables in rows.
        c.furniture(40.0, 23.0, WIDTH_M - T_OUT, 23.7);
        let counter_queue: Vec<Point> = (0..12)
            .map(|k| Point::new(41.0 + 0.7 * f64::from(k), 22.5))
            .collect();
        let mut cafe_seats = Vec::new();
        for (row, y) in [17.6, 19.9, 22.0].into_iter().enumerate() {
            for &x in &table_cols {
                if row == 2 && x > 38.5 {
                    continue;
                }
                c.furniture(x - 0.6, y - 0.4, x + 0.6, y + 0.4);
                for (dx, dy) in [(-0.3, -0.7), (0.3, -0.7), (-0.3, 0.7), (0.3, 0.7)] {
                    cafe_seats.push(Point::new(x + dx, y + dy));
                }
            }
        }

        // Sitting area: low tables with four seats each, a bench along the south wall.
        let mut sitting_seats = Vec::new();
        for g in &groups {
            c.furniture(g.x - 0.4, g.y - 0.4, g.x + 0.4, g.y + 0.4);
            for (dx, dy) in [(-0.75, 0.0), (0.75, 0.0), (0.0, -0.75), (0.0, 0.75)] {
                sitting_seats.push(Point::new(g.x + dx, g.y + dy));
            }
        }
        c.furniture(37.0, T_OUT, 49.0, 0.75);
        sitting_seats.extend((0..12).map(|k| Point::new(37.5 + f64::from(k), 1.1)));

        // Storage shelves; office desks (one against the west wall, one against the east).
        c.furniture(T_OUT, 0.8, 0.9, 7.5);
        c.furniture(2.4, 1.5, 3.0, 6.5);
        let storage_spots = vec![
            Point::new(1.6, 3.0),
            Point::new(1.6, 6.0),
            Point::new(4.0, 2.0),
            Point::new(4.0, 6.5),
        ];
        let toilet_spots = vec![
            Point::new(1.2, 9.3),
            Point::new(2.4, 9.3),
            Point::new(3.6, 9.3),
            Point::new(4.3, 10.1),
        ];
        let mut office_desks = Vec::new();
        for &(a, b) in &office_rooms {
            c.furniture(a, 6.6, a + 2.0, 7.4);
            c.furniture(b - 2.0, 3.0, b, 3.8);
            office_desks.push(Point::new(a + 1.0, 6.2));
        }

        let mut rooms = vec![
            room(
                "corridor",
                RoomKind::Corridor,
                T_OUT,
                CORR_S,
                WIDTH_M - T_OUT,
                CORR_N,
            ),
            room("stub", RoomKind::Corridor, 5.2, T_OUT, 7.6, CORR_S),
            room(
                "hall_a",
                RoomKind::LectureHall,
                T_OUT,
                CORR_N + 0.2,
                15.0,
                HEIGHT_M - T_OUT,
            ),
            room(
                "hall_b",
                RoomKind::LectureHall,
                15.2,
                CORR_N + 0.2,
                30.0,
                HEIGHT_M - T_OUT,
            ),
            room(
                "cafeteria",
                RoomKind::Cafeteria,
                30.2,
                CORR_N + 0.2,
                WIDTH_M - T_OUT,
                HEIGHT_M - T_OUT,
            ),
            room(
                "sitting_area",
                RoomKind::SittingArea,
                36.0,
                T_OUT,
                WIDTH_M - T_OUT,
                CORR_S,
            ),
            room("lift_lobby", RoomKind::LiftLobby, 20.2, 5.0, 28.0, CORR_S),
            room("toilets", RoomKind::Toilets, T_OUT, 8.2, 5.0, CORR_S - 0.2),
            room("storage", RoomKind::Storage, T_OUT, T_OUT, 5.0, 8.0),
        ];
        for (k, &(a, b)) in office_rooms.iter().enumerate() {
            rooms.push(Room {
                name: format!("office_{}", k + 1),
                kind: RoomKind::Office,
                rect: Rect::new(a, T_OUT, b, CORR_S - 0.2),
            });
        }

        let places = vec![
            NamedPlace::new("stor", 6.4, storage_door),
            NamedPlace::new("cafe", cafe_doors[0], 14.2),
            NamedPlace::new("lift", 24.1, 7.5),
            NamedPlace::new("hall_a", hall_a_doors[1], 14.2),
            NamedPlace::new("hall_b", hall_b_doors[1], 14.2),
            NamedPlace::new("entrance_w", 1.2, CORR_Y),
            NamedPlace::new("entrance_e", 48.8, CORR_Y),
            // South-east of the first table group, within 2 m of two of its seats.
            NamedPlace::new("sitting", groups[0].x + 1.3, groups[0].y - 1.1),
        ];

        let patrol = patrol_route(&hall_a_doors, &cafe_doors);

        let opaque = c.cells.iter().map(|p| *p == Paint::Wall).collect();
        let occ = c
            .cells
            .iter()
            .map(|p| match p {
                Paint::Free => Occupancy::Free,
                Paint::Wall | Paint::Furniture => Occupancy::Occupied,
            })
            .collect();
        let grid = OccupancyGrid::from_cells(geometry, occ).expect("cell count matches");
        Self {
            grid,
            opaque,
            rooms,
            places,
            patrol,
            dock: Point::new(25.5, 9.5),
            hall_seats,
            cafe_seats,
            counter_queue,
            sitting_seats,
            toilet_spots,
            storage_spots,
            office_desks,
            entrances: [Point::new(0.8, CORR_Y), Point::new(WIDTH_M - 0.8, CORR_Y)],
            lifts: [
                Point::new(21.5, 5.6),
                Point::new(24.1, 5.6),
                Point::new(26.7, 5.6),
            ],
        }
    }
}

fn room(name: &str, kind: RoomKind, x0: f64, y0: f64, x1: f64, y1: f64) -> Room {
    Room {
        name: name.into(),
        kind,
        rect: Rect::new(x0, y0, x1, y1),
    }
}

/// The patrol: a cycle through the corridor, the stub, both halls, the lobby, the cafeteria and
/// the sitting area.
fn patrol_route(hall_a_doors: &[f64; 2], cafe_doors: &[f64; 2]) -> Vec<Waypoint> {
    let wp = |name, x, y, p, lo, hi| Waypoint {
        name,
        at: Point::new(x, y),
        wait_probability: p,
        wait_s: [lo, hi],
    };
    let back = CORR_N + 1.1;
    vec![
        wp("corridor_west", 3.0, CORR_Y, 0.3, 20.0, 60.0),
        wp("stub_north", 6.4, 8.5, 0.2, 10.0, 40.0),
        wp("stub_south", 6.4, 1.5, 0.4, 20.0, 90.0),
        wp("corridor_toilets", 10.0, CORR_Y, 0.2, 10.0, 40.0),
        wp(
            "hall_a_back_west",
            hall_a_doors[0].max(1.2),
            back,
            0.3,
            20.0,
            60.0,
        ),
        wp("hall_a_aisle", 7.65, 20.0, 0.4, 20.0, 90.0),
        wp("hall_a_front", 7.65, 23.0, 0.2, 10.0, 40.0),
        wp("hall_a_back_east", hall_a_doors[1], back, 0.3, 20.0, 60.0),
        wp("corridor_offices", 16.0, CORR_Y, 0.2, 10.0, 40.0),
        wp("hall_b_back_west", 17.8, back, 0.3, 20.0, 60.0),
        wp("hall_b_aisle", 22.55, 20.0, 0.4, 20.0, 90.0),
        wp("hall_b_back_east", 27.2, back, 0.3, 20.0, 60.0),
        wp("corridor_lifts", 24.0, CORR_Y, 0.3, 10.0, 60.0),
        wp("lift_lobby", 24.1, 8.0, 0.5, 30.0, 120.0),
        wp("corridor_o4", 30.0, CORR_Y, 0.2, 10.0, 40.0),
        wp("cafe_west_door", cafe_doors[0], back, 0.5, 30.0, 120.0),
        wp("cafe_middle", 39.2, 18.75, 0.5, 30.0, 120.0),
        wp("cafe_counter", 44.0, 21.5, 0.4, 20.0, 90.0),
        wp("cafe_east_door", cafe_doors[1], back, 0.3, 20.0, 60.0),
        wp("corridor_east", 42.0, CORR_Y, 0.2, 10.0, 40.0),
        wp("entrance_east", 48.0, CORR_Y, 0.3, 20.0, 60.0),
        wp("sitting_north_east", 47.0, 9.0, 0.4, 20.0, 90.0),
        wp("sitting_south", 41.75, 2.2, 0.3, 20.0, 60.0),
        wp("sitting_west", 37.2, 6.0, 0.5, 30.0, 150.0),
        wp("corridor_cafe", 36.0, CORR_Y, 0.2, 10.0, 40.0),
        wp("corridor_middle", 20.0, CORR_Y, 0.2, 10.0, 40.0),
    ]
}
