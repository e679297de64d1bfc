//! BehaviorTree.CPP v4 XML (docs/formats.md §8): the exported person-search tree, with a
//! complete `<TreeNodesModel>` so that Groot2 opens it and BehaviorTree.CPP loads it, and with
//! every pose and path also in the string forms Nav2's BT ports parse (ROS 2 users: README,
//! "ROS 2 / Nav2").
//!
//! The document has the form
//!
//! ```xml
//! <?xml version="1.0" encoding="UTF-8"?>
//! <root BTCPP_format="4" main_tree_to_execute="PersonSearch">
//!   <BehaviorTree ID="PersonSearch">
//!     <Sequence name="PersonSearch">
//!       <Fallback name="FindPerson">
//!         <WaitForPerson name="W_P0" place="P0" pose="1.000;2.000;0.7854" timeout="115.129"
//!           wait_pose="0;map;1.000;2.000;0;0;0;0.382683;0.923880"
//!           person_id="{person_id}" person_pose="{person_pose}"/>
//!         <SearchPath name="S_P0_P1" from="P0" to="P1" goal="4.000;2.000;0.0000"
//!           goal_pose="0;map;4.000;2.000;0;0;0;0;1"
//!           path="0;map;0;map;1.000;2.000;0;0;0;0;1;0;map;4.000;2.000;0;0;0;0;1"
//!           person_id="{person_id}" person_pose="{person_pose}"/>
//!       </Fallback>
//!       <ReturnTo name="R_P0" goal="1.000;2.000;0.0000" goal_pose="0;map;1.000;2.000;0;0;0;0;1"
//!         person_id="{person_id}" person_pose="{person_pose}"/>
//!     </Sequence>
//!   </BehaviorTree>
//!   <TreeNodesModel> ... <SubTree ID="PersonSearch"> ... </SubTree> </TreeNodesModel>
//! </root>
//! ```
//!
//! Poses come twice: the original `x;y;yaw` ports (`pose`, `goal`) and Nav2's
//! `geometry_msgs/PoseStamped` string `stamp;frame_id;x;y;z;qx;qy;qz;qw` (`wait_pose`,
//! `goal_pose`), stamp 0 (ROS time zero: "the latest transform"), the frame id of the export
//! (default `map`). A search's planned polyline is the port `path` in Nav2's `nav_msgs/Path`
//! string form: the path header `stamp;frame_id`, then every waypoint as a PoseStamped (nine
//! fields), each facing the next waypoint. Waits face the rate-weighted centroid of the cells
//! within the detection radius ([`facing_yaws`]). The leaf that finds someone writes the
//! person's id and pose to the blackboard entries `person_id` and `person_pose`, which
//! `ReturnTo` reads; used as a `<SubTree ID="PersonSearch" _autoremap="true"/>` the caller sees
//! them too (the `SubTree` model in the `TreeNodesModel` declares them).
//!
//! Only the long-standing built-ins `Sequence` and `Fallback` are used. Output bytes are
//! deterministic: fixed attribute order, fixed number formats, two-space indentation.

use std::io::Cursor;

use person_search_core::grid::Point;
use person_search_core::model::RateField;
use person_search_core::planner::{Plan, Step};

use quick_xml::Reader;
use quick_xml::Writer;
use quick_xml::events::{BytesDecl, BytesEnd, BytesStart, BytesText, Event};
use thiserror::Error;

/// ID of the main tree (and of the SubTree a Nav2 navigator tree includes).
pub const MAIN_TREE: &str = "PersonSearch";

/// The default `frame_id` of exported poses and paths.
pub const DEFAULT_FRAME_ID: &str = "map";

/// Blackboard entry with the found person's id (written by the leaf that found them).
pub const PERSON_ID_KEY: &str = "person_id";

/// Blackboard entry with the found person's pose (a PoseStamped).
pub const PERSON_POSE_KEY: &str = "person_pose";

/// C++ type of the Nav2 pose ports.
pub const POSE_STAMPED_TYPE: &str = "geometry_msgs::msg::PoseStamped";

/// C++ type of the Nav2 path port.
pub const PATH_TYPE: &str = "nav_msgs::msg::Path";

/// A node of an exported tree.
#[derive(Debug, Clone, PartialEq)]
pub enum XmlNode {
    /// `<Sequence>`.
    Sequence {
        /// Optional `name` attribute.
        name: Option<String>,
        /// Children, ticked left to right.
        children: Vec<XmlNode>,
    },
    /// `<Fallback>`.
    Fallback {
        /// Optional `name` attribute.
        name: Option<String>,
        /// Children, ticked left to right.
        children: Vec<XmlNode>,
    },
    /// A custom leaf (`WaitForPerson`, `SearchPath`, `ReturnTo`) with its ports.
    Action {
        /// Registration ID (the tag name).
        id: String,
        /// Optional `name` attribute.
        name: Option<String>,
        /// Port values in declaration order.
        ports: Vec<(String, String)>,
    },
}

/// Direction of a port.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PortDirection {
    /// `<input_port>`.
    Input,
    /// `<output_port>`.
    Output,
}

impl PortDirection {
    /// The `TreeNodesModel` element name.
    pub fn tag(self) -> &'static str {
        match self {
            PortDirection::Input => "input_port",
            PortDirection::Output => "output_port",
        }
    }
}

/// A port of a custom node model.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PortModel {
    /// Port name.
    pub name: &'static str,
    /// Input or output.
    pub direction: PortDirection,
    /// C++ type as BehaviorTree.CPP writes it.
    pub kind: &'static str,
    /// Default value (`{key}` for the blackboard entries of the found person), if any.
    pub default: Option<&'static str>,
    /// What the port means (units, format).
    pub doc: &'static str,
}

/// A custom node model in `<TreeNodesModel>`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeModel {
    /// Model element: `Action` or `SubTree`.
    pub kind: &'static str,
    /// Registration ID.
    pub id: &'static str,
    /// What the node does and returns.
    pub doc: &'static str,
    /// Ports.
    pub ports: &'static [PortModel],
}

const fn input(name: &'static str, kind: &'static str, doc: &'static str) -> PortModel {
    PortModel {
        name,
        direction: PortDirection::Input,
        kind,
        default: None,
        doc,
    }
}

const PERSON_ID_OUT: PortModel = PortModel {
    name: PERSON_ID_KEY,
    direction: PortDirection::Output,
    kind: "std::string",
    default: Some("{person_id}"),
    doc: "Id of the person found (the tracker's track id), written on SUCCESS",
};

const PERSON_POSE_OUT: PortModel = PortModel {
    name: PERSON_POSE_KEY,
    direction: PortDirection::Output,
    kind: POSE_STAMPED_TYPE,
    default: Some("{person_pose}"),
    doc: "Pose of the person found (geometry_msgs/PoseStamped), written on SUCCESS",
};

/// The three custom nodes of a person-search tree (docs/formats.md §8) and the model of the tree as a
/// SubTree (its output ports).
pub const NODE_MODELS: &[NodeModel] = &[
    NodeModel {
        kind: "Action",
        id: "WaitForPerson",
        doc: "Wait at a place for a person to appear within the detection radius. SUCCESS when a \
              person is found (seen within the radius for 3 s), FAILURE when the timeout expires.",
        ports: &[
            input(
                "place",
                "std::string",
                "Name of the place (P0 is the help location)",
            ),
            input(
                "pose",
                "std::string",
                "Waiting pose \"x;y;yaw\" in the map frame (m, m, rad), facing where people are \
                 expected",
            ),
            input(
                "timeout",
                "double",
                "Give up after this many seconds (T' = -ln(1 - p')/mu_w)",
            ),
            input(
                "wait_pose",
                POSE_STAMPED_TYPE,
                "The waiting pose as Nav2's PoseStamped string \
                 \"stamp;frame_id;x;y;z;qx;qy;qz;qw\" (stamp 0 = latest)",
            ),
            PERSON_ID_OUT,
            PERSON_POSE_OUT,
        ],
    },
    NodeModel {
        kind: "Action",
        id: "SearchPath",
        doc: "Drive from one place to the next along the planned path while looking for people. \
              SUCCESS when a person is found on the way, FAILURE on arrival without one or when \
              navigation fails.",
        ports: &[
            input(
                "from",
                "std::string",
                "Name of the place the search starts from",
            ),
            input(
                "to",
                "std::string",
                "Name of the place the search drives to",
            ),
            input(
                "goal",
                "std::string",
                "Goal pose \"x;y;yaw\" in the map frame (m, m, rad)",
            ),
            input(
                "goal_pose",
                POSE_STAMPED_TYPE,
                "The goal pose as Nav2's PoseStamped string \"stamp;frame_id;x;y;z;qx;qy;qz;qw\" \
                 (stamp 0 = latest)",
            ),
            input(
                "path",
                PATH_TYPE,
                "The planned path (the one the prediction was made for) as Nav2's Path string: \
                 \"stamp;frame_id\" then each waypoint as a 9-field PoseStamped, all ';'-separated",
            ),
            PERSON_ID_OUT,
            PERSON_POSE_OUT,
        ],
    },
    NodeModel {
        kind: "Action",
        id: "ReturnTo",
        doc: "Drive back to the help location with the person found. SUCCESS on arrival, FAILURE \
              when navigation fails.",
        ports: &[
            input(
                "goal",
                "std::string",
                "Help location pose \"x;y;yaw\" in the map frame (m, m, rad)",
            ),
            input(
                "goal_pose",
                POSE_STAMPED_TYPE,
                "The help location as Nav2's PoseStamped string \
                 \"stamp;frame_id;x;y;z;qx;qy;qz;qw\" (stamp 0 = latest)",
            ),
            PortModel {
                name: PERSON_ID_KEY,
                direction: PortDirection::Input,
                kind: "std::string",
                default: Some("{person_id}"),
                doc: "Id of the person to bring back (from the leaf that found them)",
            },
            PortModel {
                name: PERSON_POSE_KEY,
                direction: PortDirection::Input,
                kind: POSE_STAMPED_TYPE,
                default: Some("{person_pose}"),
                doc: "Where that person was found (PoseStamped)",
            },
        ],
    },
    NodeModel {
        kind: "SubTree",
        id: MAIN_TREE,
        doc: "The person-search tree as a SubTree: SUCCESS when a person was found and brought \
              to the help location. Include it with <SubTree ID=\"PersonSearch\" \
              _autoremap=\"true\"/> (or remap the ports).",
        ports: &[PERSON_ID_OUT, PERSON_POSE_OUT],
    },
];

/// Formats a pose port value `x;y;yaw` with fixed precision (mm and 0.1 mrad).
pub fn pose_value(x: f64, y: f64, yaw: f64) -> String {
    format!("{x:.3};{y:.3};{yaw:.4}")
}

/// `v` with `decimals` digits; a value that rounds to zero is written `0` (no sign), and with
/// `unit`, one that rounds to ±1 is written `1` / `-1`.
fn fixed(v: f64, decimals: usize, unit: bool) -> String {
    let s = format!("{v:.decimals$}");
    let t = s.trim_start_matches('-');
    if t.chars().all(|c| c == '0' || c == '.') {
        return "0".into();
    }
    if unit && t == format!("{:.decimals$}", 1.0) {
        return if s.starts_with('-') { "-1" } else { "1" }.into();
    }
    s
}

/// The nine fields of a planar pose as Nav2's `geometry_msgs/PoseStamped` string
/// `stamp;frame_id;x;y;z;qx;qy;qz;qw`: stamp 0, z 0, the yaw as a quaternion about z
/// (position in mm, quaternion to 1e-6).
pub fn pose_stamped_value(frame_id: &str, x: f64, y: f64, yaw: f64) -> String {
    let (qz, qw) = ((yaw / 2.0).sin(), (yaw / 2.0).cos());
    format!(
        "0;{frame_id};{};{};0;0;0;{};{}",
        fixed(x, 3, false),
        fixed(y, 3, false),
        fixed(qz, 6, true),
        fixed(qw, 6, true)
    )
}

/// A polyline as Nav2's `nav_msgs/Path` string: the header `0;frame_id`, then every point as a
/// PoseStamped ([`pose_stamped_value`]) facing the next point (the last one facing along the
/// last segment; a single point faces yaw 0).
pub fn path_value(frame_id: &str, points: &[Point]) -> String {
    let mut s = format!("0;{frame_id}");
    let mut yaw = 0.0;
    for (k, p) in points.iter().enumerate() {
        if let Some(q) = points.get(k + 1)
            && q.distance(*p) > 0.0
        {
            yaw = (q.y - p.y).atan2(q.x - p.x);
        }
        s.push(';');
        s.push_str(&pose_stamped_value(frame_id, p.x, p.y, yaw));
    }
    s
}

/// A pose read back from a PoseStamped string.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseStamped {
    /// Header stamp (nanoseconds; 0 = latest).
    pub stamp: i64,
    /// Header frame id.
    pub frame_id: String,
    /// Position.
    pub position: [f64; 3],
    /// Orientation quaternion (x, y, z, w).
    pub orientation: [f64; 4],
}

impl PoseStamped {
    /// The heading about z in radians.
    pub fn yaw(&self) -> f64 {
        let [qx, qy, qz, qw] = self.orientation;
        (2.0 * (qw * qz + qx * qy)).atan2(1.0 - 2.0 * (qy * qy + qz * qz))
    }
}

fn pose_from_fields(f: &[&str]) -> Result<PoseStamped, String> {
    let stamp = f[0]
        .parse::<i64>()
        .map_err(|_| format!("stamp {:?} is not an integer", f[0]))?;
    let mut v = [0.0; 7];
    for (k, t) in f[2..9].iter().enumerate() {
        v[k] = t
            .parse::<f64>()
            .map_err(|_| format!("field {t:?} is not a number"))?;
    }
    Ok(PoseStamped {
        stamp,
        frame_id: f[1].to_string(),
        position: [v[0], v[1], v[2]],
        orientation: [v[3], v[4], v[5], v[6]],
    })
}

/// Parses Nav2's PoseStamped string (nine `;`-separated fields), as Nav2's `bt_conversions`
/// does.
///
/// # Errors
/// A message naming the bad field.
pub fn parse_pose_stamped(text: &str) -> Result<PoseStamped, String> {
    let f: Vec<&str> = text.split(';').collect();
    if f.len() != 9 {
        return Err(format!("{} fields, expected 9", f.len()));
    }
    pose_from_fields(&f)
}

/// Parses Nav2's Path string (`stamp;frame_id` then nine fields per pose): the header's frame
/// id and the poses.
///
/// # Errors
/// A message naming the bad field.
pub fn parse_path(text: &str) -> Result<(String, Vec<PoseStamped>), String> {
    let f: Vec<&str> = text.split(';').collect();
    if f.len() < 2 || !(f.len() - 2).is_multiple_of(9) {
        return Err(format!("{} fields, expected 2 + 9·n", f.len()));
    }
    f[0].parse::<i64>()
        .map_err(|_| format!("stamp {:?} is not an integer", f[0]))?;
    let poses = f[2..]
        .chunks(9)
        .map(pose_from_fields)
        .collect::<Result<Vec<_>, _>>()?;
    Ok((f[1].to_string(), poses))
}

/// Checks a ROS frame id for the string forms: non-empty, at most 256 characters, and none of
/// `;` (the field separator), `{` `}` (a blackboard pointer), whitespace or control characters.
///
/// # Errors
/// What is wrong.
pub fn check_frame_id(id: &str) -> Result<(), String> {
    if id.is_empty() {
        return Err("frame id is empty".into());
    }
    if id.chars().count() > 256 {
        return Err("frame id is longer than 256 characters".into());
    }
    if let Some(c) = id
        .chars()
        .find(|c| matches!(c, ';' | '{' | '}') || c.is_whitespace() || c.is_control())
    {
        return Err(format!(
            "frame id {id:?} contains {c:?} (not allowed: ';', '{{', '}}', whitespace, control \
             characters)"
        ));
    }
    Ok(())
}

/// The leaf name used in exported trees for a step (`W_P2`, `S_P0_P2`).
pub fn step_name(plan: &Plan, step: Step) -> String {
    let id = |k: usize| plan.actions.places[k].id.as_str();
    match step {
        Step::Wait { place } => format!("W_{}", id(place)),
        Step::Search { from, to } => format!("S_{}_{}", id(from), id(to)),
    }
}

/// Name of the return leaf.
pub const RETURN_NAME: &str = "R_P0";

/// How a plan is exported.
#[derive(Debug, Clone, PartialEq)]
pub struct ExportOptions {
    /// `frame_id` of every PoseStamped and Path (default [`DEFAULT_FRAME_ID`]); must pass
    /// [`check_frame_id`].
    pub frame_id: String,
    /// Heading of the wait at each place (radians, map frame), indexed like
    /// `plan.actions.places` (from [`facing_yaws`]); places without one face yaw 0.
    pub wait_yaws: Vec<f64>,
}

impl Default for ExportOptions {
    fn default() -> Self {
        Self {
            frame_id: DEFAULT_FRAME_ID.into(),
            wait_yaws: Vec::new(),
        }
    }
}

/// The heading of a wait at each place of `plan`: towards the rate-weighted centroid of the
/// cells of `field` (the rates the plan was made on) whose centres lie within `radius` metres
/// of the place, so that the robot faces where people are expected; 0 where there are no
/// rates around or the centroid is within 1 cm of the place.
pub fn facing_yaws(plan: &Plan, field: &RateField, radius: f64) -> Vec<f64> {
    let geometry = field.geometry();
    plan.actions
        .places
        .iter()
        .map(|place| {
            let p = place.point;
            let (mut sx, mut sy, mut sw) = (0.0, 0.0, 0.0);
            field.for_each_in_disc(p, radius, |cell, rate| {
                if rate > 0.0 {
                    let c = geometry.index_centre(cell);
                    sx += rate * (c.x - p.x);
                    sy += rate * (c.y - p.y);
                    sw += rate;
                }
            });
            if sw > 0.0 && (sx / sw).hypot(sy / sw) >= 0.01 {
                sy.atan2(sx)
            } else {
                0.0
            }
        })
        .collect()
}

fn person_ports(ports: &mut Vec<(String, String)>) {
    ports.push((PERSON_ID_KEY.into(), format!("{{{PERSON_ID_KEY}}}")));
    ports.push((PERSON_POSE_KEY.into(), format!("{{{PERSON_POSE_KEY}}}")));
}

/// The exported form of a plan's tree with the default [`ExportOptions`] (frame `map`, waits
/// facing yaw 0): see [`export`].
pub fn from_plan(plan: &Plan) -> XmlNode {
    export(plan, &ExportOptions::default())
}

/// The exported form of a plan's tree: `Sequence(Fallback(steps…), ReturnTo)`
/// (docs/design.md §6, docs/formats.md §8; the return is the plain single leaf: the robot
/// drives back from wherever it found the person). Waits face `options.wait_yaws`; a search's goal faces along the path's last
/// segment, and its `path` port holds the planned polyline.
pub fn export(plan: &Plan, options: &ExportOptions) -> XmlNode {
    let frame = options.frame_id.as_str();
    let places = &plan.actions.places;
    let mut children = Vec::new();
    for &step in &plan.tree.steps {
        let name = Some(step_name(plan, step));
        match step {
            Step::Wait { place } => {
                let p = places[place].point;
                let w = &plan.actions.waits[place];
                let yaw = options.wait_yaws.get(place).copied().unwrap_or(0.0);
                let mut ports = vec![
                    ("place".into(), places[place].id.clone()),
                    ("pose".into(), pose_value(p.x, p.y, yaw)),
                    ("timeout".into(), format!("{:.3}", w.timeout)),
                    ("wait_pose".into(), pose_stamped_value(frame, p.x, p.y, yaw)),
                ];
                person_ports(&mut ports);
                children.push(XmlNode::Action {
                    id: "WaitForPerson".into(),
                    name,
                    ports,
                });
            }
            Step::Search { from, to } => {
                let pts = plan.actions.path(from, to);
                let goal = places[to].point;
                let yaw = match pts.as_slice() {
                    [.., a, b] => (b.y - a.y).atan2(b.x - a.x),
                    _ => 0.0,
                };
                let mut ports = vec![
                    ("from".into(), places[from].id.clone()),
                    ("to".into(), places[to].id.clone()),
                    ("goal".into(), pose_value(goal.x, goal.y, yaw)),
                    (
                        "goal_pose".into(),
                        pose_stamped_value(frame, goal.x, goal.y, yaw),
                    ),
                    ("path".into(), path_value(frame, &pts)),
                ];
                person_ports(&mut ports);
                children.push(XmlNode::Action {
                    id: "SearchPath".into(),
                    name,
                    ports,
                });
            }
        }
    }
    let help = places[0].point;
    let mut ports = vec![
        ("goal".into(), pose_value(help.x, help.y, 0.0)),
        (
            "goal_pose".into(),
            pose_stamped_value(frame, help.x, help.y, 0.0),
        ),
    ];
    person_ports(&mut ports);
    XmlNode::Sequence {
        name: Some("PersonSearch".into()),
        children: vec![
            XmlNode::Fallback {
                name: Some("FindPerson".into()),
                children,
            },
            XmlNode::Action {
                id: "ReturnTo".into(),
                name: Some(RETURN_NAME.into()),
                ports,
            },
        ],
    }
}

/// Errors reading an exported tree back.
#[derive(Debug, Error)]
pub enum XmlError {
    /// Not well-formed XML.
    #[error("malformed XML: {0}")]
    Syntax(String),
    /// Well-formed, but not a person-search BehaviorTree.CPP v4 tree.
    #[error("not a person-search BehaviorTree.CPP v4 tree: {0}")]
    Structure(String),
}

/// Writes the tree as a BehaviorTree.CPP v4 document (UTF-8, deterministic bytes). `comment`,
/// when given, is written as an XML comment after the declaration (e.g. provenance).
pub fn write_tree(root: &XmlNode, comment: Option<&str>) -> Vec<u8> {
    let mut w = Writer::new_with_indent(Cursor::new(Vec::new()), b' ', 2);
    let r: Result<(), String> = (|| {
        w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))
            .map_err(|e| e.to_string())?;
        if let Some(c) = comment {
            // "--" is not allowed inside a comment.
            let safe = c.replace("--", "- -");
            w.write_event(Event::Comment(BytesText::from_escaped(format!(" {safe} "))))
                .map_err(|e| e.to_string())?;
        }
        let mut start = BytesStart::new("root");
        start.push_attribute(("BTCPP_format", "4"));
        start.push_attribute(("main_tree_to_execute", MAIN_TREE));
        w.write_event(Event::Start(start))
            .map_err(|e| e.to_string())?;
        let mut bt = BytesStart::new("BehaviorTree");
        bt.push_attribute(("ID", MAIN_TREE));
        w.write_event(Event::Start(bt)).map_err(|e| e.to_string())?;
        write_node(&mut w, root)?;
        w.write_event(Event::End(BytesEnd::new("BehaviorTree")))
            .map_err(|e| e.to_string())?;
        write_models(&mut w)?;
        w.write_event(Event::End(BytesEnd::new("root")))
            .map_err(|e| e.to_string())?;
        Ok(())
    })();
    // Writing to memory cannot fail.
    debug_assert!(r.is_ok(), "{r:?}");
    let mut bytes = w.into_inner().into_inner();
    bytes.push(b'\n');
    bytes
}

fn write_node(w: &mut Writer<Cursor<Vec<u8>>>, node: &XmlNode) -> Result<(), String> {
    match node {
        XmlNode::Sequence { name, children } | XmlNode::Fallback { name, children } => {
            let tag = if matches!(node, XmlNode::Sequence { .. }) {
                "Sequence"
            } else {
                "Fallback"
            };
            let mut s = BytesStart::new(tag);
            if let Some(n) = name {
                s.push_attribute(("name", n.as_str()));
            }
            w.write_event(Event::Start(s)).map_err(|e| e.to_string())?;
            for c in children {
                write_node(w, c)?;
            }
            w.write_event(Event::End(BytesEnd::new(tag)))
                .map_err(|e| e.to_string())?;
        }
        XmlNode::Action { id, name, ports } => {
            let mut s = BytesStart::new(id.as_str());
            if let Some(n) = name {
                s.push_attribute(("name", n.as_str()));
            }
            for (k, v) in ports {
                s.push_attribute((k.as_str(), v.as_str()));
            }
            w.write_event(Event::Empty(s)).map_err(|e| e.to_string())?;
        }
    }
    Ok(())
}

fn write_models(w: &mut Writer<Cursor<Vec<u8>>>) -> Result<(), String> {
    w.write_event(Event::Start(BytesStart::new("TreeNodesModel")))
        .map_err(|e| e.to_string())?;
    for m in NODE_MODELS {
        let mut s = BytesStart::new(m.kind);
        s.push_attribute(("ID", m.id));
        w.write_event(Event::Start(s)).map_err(|e| e.to_string())?;
        for p in m.ports {
            let tag = p.direction.tag();
            let mut ps = BytesStart::new(tag);
            ps.push_attribute(("name", p.name));
            ps.push_attribute(("type", p.kind));
            if let Some(d) = p.default {
                ps.push_attribute(("default", d));
            }
            w.write_event(Event::Start(ps)).map_err(|e| e.to_string())?;
            w.write_event(Event::Text(BytesText::new(p.doc)))
                .map_err(|e| e.to_string())?;
            w.write_event(Event::End(BytesEnd::new(tag)))
                .map_err(|e| e.to_string())?;
        }
        w.write_event(Event::Start(BytesStart::new("description")))
            .map_err(|e| e.to_string())?;
        w.write_event(Event::Text(BytesText::new(m.doc)))
            .map_err(|e| e.to_string())?;
        w.write_event(Event::End(BytesEnd::new("description")))
            .map_err(|e| e.to_string())?;
        w.write_event(Event::End(BytesEnd::new(m.kind)))
            .map_err(|e| e.to_string())?;
    }
    w.write_event(Event::End(BytesEnd::new("TreeNodesModel")))
        .map_err(|e| e.to_string())?;
    Ok(())
}

/// A document read back: the main tree and the declared node models (ID → port names and
/// types).
#[derive(Debug, Clone, PartialEq)]
pub struct ReadTree {
    /// The `main_tree_to_execute` attribute.
    pub main_tree: String,
    /// The `BTCPP_format` attribute.
    pub format: String,
    /// The single child of the main `<BehaviorTree>`.
    pub root: XmlNode,
    /// `(ID, [(port name, type)])` from `<TreeNodesModel>`.
    pub models: Vec<(String, Vec<(String, String)>)>,
}

/// Reads a document written by [`write_tree`] (or any BehaviorTree.CPP v4 file made only of
/// Sequence, Fallback and custom leaves), checking the schematron rules our files rely on:
/// the format is 4, the main tree exists and has exactly one child, every custom node is
/// declared in the `TreeNodesModel` and uses only declared ports.
///
/// # Errors
/// [`XmlError`] saying what is wrong.
pub fn read_tree(text: &str) -> Result<ReadTree, XmlError> {
    let mut reader = Reader::from_str(text);
    reader.config_mut().trim_text(true);
    let mut format = None;
    let mut main = None;
    let mut trees: Vec<(String, Vec<XmlNode>)> = Vec::new();
    let mut models: Vec<(String, Vec<(String, String)>)> = Vec::new();
    // Stack of open control nodes (tag, name, children); None marks a BehaviorTree.
    let mut stack: Vec<(String, Option<String>, Vec<XmlNode>)> = Vec::new();
    let mut in_models = false;
    let mut model: Option<(String, Vec<(String, String)>)> = None;
    let syn = |e: quick_xml::Error| XmlError::Syntax(e.to_string());
    let attrs = |e: &BytesStart| -> Result<Vec<(String, String)>, XmlError> {
        let mut out = Vec::new();
        for a in e.attributes() {
            let a = a.map_err(|e| XmlError::Syntax(e.to_string()))?;
            let k = a.key.0.to_string();
            let v = a
                .normalized_value(quick_xml::XmlVersion::Explicit1_0)
                .map_err(|e| XmlError::Syntax(e.to_string()))?
                .into_owned();
            out.push((k, v));
        }
        Ok(out)
    };
    let get =
        |a: &[(String, String)], k: &str| a.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone());
    loop {
        let ev = reader.read_event().map_err(syn)?;
        let (empty, e) = match &ev {
            Event::Start(e) => (false, e.clone()),
            Event::Empty(e) => (true, e.clone()),
            Event::End(e) => {
                let tag = e.name().0.to_string();
                match tag.as_str() {
                    "TreeNodesModel" => in_models = false,
                    "Action" | "Condition" | "Control" | "Decorator" | "SubTree" if in_models => {
                        if let Some(m) = model.take() {
                            models.push(m);
                        }
                    }
                    "Sequence" | "Fallback" if !in_models => {
                        let (t, name, children) = stack
                            .pop()
                            .ok_or_else(|| XmlError::Structure(format!("stray </{tag}>")))?;
                        let node = if t == "Sequence" {
                            XmlNode::Sequence { name, children }
                        } else {
                            XmlNode::Fallback { name, children }
                        };
                        push_child(&mut stack, node)?;
                    }
                    "BehaviorTree" => {
                        let (_, id, children) = stack
                            .pop()
                            .ok_or_else(|| XmlError::Structure("stray </BehaviorTree>".into()))?;
                        trees.push((id.unwrap_or_default(), children));
                    }
                    _ => {}
                }
                continue;
            }
            Event::Eof => break,
            _ => continue,
        };
        let tag = e.name().0.to_string();
        let a = attrs(&e)?;
        if in_models {
            match tag.as_str() {
                "Action" | "Condition" | "Control" | "Decorator" | "SubTree" => {
                    let id = get(&a, "ID").ok_or_else(|| {
                        XmlError::Structure(format!("a <{tag}> model without ID"))
                    })?;
                    if empty {
                        models.push((id, Vec::new()));
                    } else {
                        model = Some((id, Vec::new()));
                    }
                }
                "input_port" | "output_port" | "inout_port" => {
                    let name = get(&a, "name")
                        .ok_or_else(|| XmlError::Structure("a port model without name".into()))?;
                    if let Some(m) = model.as_mut() {
                        m.1.push((name, get(&a, "type").unwrap_or_default()));
                    }
                }
                _ => {}
            }
            continue;
        }
        match tag.as_str() {
            "root" => {
                format = get(&a, "BTCPP_format");
                main = get(&a, "main_tree_to_execute");
            }
            "TreeNodesModel" => {
                if !models.is_empty() {
                    return Err(XmlError::Structure(
                        "only a single <TreeNodesModel> is supported".into(),
                    ));
                }
                in_models = !empty;
            }
            "BehaviorTree" => {
                stack.push(("BehaviorTree".into(), get(&a, "ID"), Vec::new()));
            }
            "Sequence" | "Fallback" => {
                let name = get(&a, "name");
                if empty {
                    return Err(XmlError::Structure(format!("<{tag}> without children")));
                }
                stack.push((tag, name, Vec::new()));
            }
            _ => {
                if stack.is_empty() {
                    return Err(XmlError::Structure(format!(
                        "<{tag}> outside a BehaviorTree"
                    )));
                }
                let name = get(&a, "name");
                let ports = a.into_iter().filter(|(k, _)| k != "name").collect();
                let node = XmlNode::Action {
                    id: tag.clone(),
                    name,
                    ports,
                };
                if !empty {
                    return Err(XmlError::Structure(format!(
                        "<{tag}> must have no children"
                    )));
                }
                push_child(&mut stack, node)?;
            }
        }
    }
    let format = format.ok_or_else(|| XmlError::Structure("no <root BTCPP_format>".into()))?;
    if format != "4" {
        return Err(XmlError::Structure(format!(
            "BTCPP_format is {format:?}, expected \"4\""
        )));
    }
    let main =
        main.ok_or_else(|| XmlError::Structure("no main_tree_to_execute attribute".into()))?;
    let (_, mut children) = trees
        .into_iter()
        .find(|(id, _)| *id == main)
        .ok_or_else(|| XmlError::Structure(format!("no <BehaviorTree ID={main:?}>")))?;
    if children.len() != 1 {
        return Err(XmlError::Structure(format!(
            "<BehaviorTree ID={main:?}> has {} children, expected exactly one",
            children.len()
        )));
    }
    let root = children.remove(0);
    check_declared(&root, &models)?;
    Ok(ReadTree {
        main_tree: main,
        format,
        root,
        models,
    })
}

fn push_child(
    stack: &mut [(String, Option<String>, Vec<XmlNode>)],
    node: XmlNode,
) -> Result<(), XmlError> {
    let top = stack
        .last_mut()
        .ok_or_else(|| XmlError::Structure("a node outside a BehaviorTree".into()))?;
    top.2.push(node);
    Ok(())
}

fn check_declared(
    node: &XmlNode,
    models: &[(String, Vec<(String, String)>)],
) -> Result<(), XmlError> {
    match node {
        XmlNode::Sequence { children, .. } | XmlNode::Fallback { children, .. } => {
            children.iter().try_for_each(|c| check_declared(c, models))
        }
        XmlNode::Action { id, ports, .. } => {
            let (_, declared) = models.iter().find(|(m, _)| m == id).ok_or_else(|| {
                XmlError::Structure(format!("<{id}> is not declared in <TreeNodesModel>"))
            })?;
            for (k, _) in ports {
                if !declared.iter().any(|(d, _)| d == k) {
                    return Err(XmlError::Structure(format!(
                        "<{id}> uses port {k:?}, which its model does not declare"
                    )));
                }
            }
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn leaf(id: &str, name: &str, ports: &[(&str, &str)]) -> XmlNode {
        XmlNode::Action {
            id: id.into(),
            name: Some(name.into()),
            ports: ports
                .iter()
                .map(|(k, v)| ((*k).to_string(), (*v).to_string()))
                .collect(),
        }
    }

    fn example() -> XmlNode {
        XmlNode::Sequence {
            name: Some("PersonSearch".into()),
            children: vec![
                XmlNode::Fallback {
                    name: Some("FindPerson".into()),
                    children: vec![
                        leaf(
                            "WaitForPerson",
                            "W_0",
                            &[
                                ("place", "P0"),
                                ("pose", &pose_value(1.0, 2.0, 0.0)),
                                ("timeout", "115.129"),
                            ],
                        ),
                        leaf(
                            "SearchPath",
                            "S_0_1",
                            &[
                                ("from", "P0"),
                                ("to", "P1 <&>"),
                                ("goal", "4.000;2.000;0.0000"),
                                ("goal_pose", &pose_stamped_value("map", 4.0, 2.0, 0.0)),
                                (
                                    "path",
                                    &path_value(
                                        "map",
                                        &[Point::new(1.0, 2.0), Point::new(4.0, 2.0)],
                                    ),
                                ),
                                ("person_id", "{person_id}"),
                                ("person_pose", "{person_pose}"),
                            ],
                        ),
                    ],
                },
                leaf(
                    "ReturnTo",
                    "R",
                    &[
                        ("goal", &pose_value(1.0, 2.0, 0.0)),
                        ("person_id", "{person_id}"),
                    ],
                ),
            ],
        }
    }

    #[test]
    fn round_trip_and_rules() {
        let bytes = write_tree(&example(), Some("made by a test -- with dashes"));
        let text = String::from_utf8(bytes.clone()).unwrap();
        assert!(text.starts_with("<?xml version=\"1.0\" encoding=\"UTF-8\"?>"));
        assert!(text.contains("<root BTCPP_format=\"4\" main_tree_to_execute=\"PersonSearch\">"));
        assert!(text.contains("<TreeNodesModel>"));
        assert!(text.contains("P1 &lt;&amp;&gt;"));
        let back = read_tree(&text).unwrap();
        assert_eq!(back.root, example());
        assert_eq!(back.format, "4");
        assert_eq!(back.models.len(), 4);
        let ports = |k: usize| -> Vec<(&str, &str)> {
            back.models[k]
                .1
                .iter()
                .map(|(n, t)| (n.as_str(), t.as_str()))
                .collect()
        };
        assert_eq!(
            ports(0),
            vec![
                ("place", "std::string"),
                ("pose", "std::string"),
                ("timeout", "double"),
                ("wait_pose", POSE_STAMPED_TYPE),
                ("person_id", "std::string"),
                ("person_pose", POSE_STAMPED_TYPE),
            ]
        );
        assert_eq!(ports(1)[4], ("path", PATH_TYPE));
        assert_eq!(back.models[3].0, MAIN_TREE);
        assert_eq!(
            ports(3),
            vec![
                ("person_id", "std::string"),
                ("person_pose", POSE_STAMPED_TYPE)
            ]
        );
        // Directions and the SubTree model's default remapping, as BehaviorTree.CPP reads them.
        assert!(text.contains(
            "<output_port name=\"person_id\" type=\"std::string\" default=\"{person_id}\">"
        ));
        assert!(text.contains(
            "<input_port name=\"person_pose\" type=\"geometry_msgs::msg::PoseStamped\" \
             default=\"{person_pose}\">"
        ));
        assert!(text.contains("<SubTree ID=\"PersonSearch\">"));
        // Deterministic bytes.
        assert_eq!(
            write_tree(&example(), Some("made by a test -- with dashes")),
            bytes
        );
    }

    #[test]
    fn nav2_string_forms() {
        let half = std::f64::consts::FRAC_PI_2;
        assert_eq!(
            pose_stamped_value("map", 1.0, -2.5, 0.0),
            "0;map;1.000;-2.500;0;0;0;0;1"
        );
        assert_eq!(
            pose_stamped_value("odom", 0.0004, 3.0, half),
            "0;odom;0;3.000;0;0;0;0.707107;0.707107"
        );
        let p = parse_pose_stamped(&pose_stamped_value("map", 1.0, 2.0, -2.0)).unwrap();
        assert_eq!((p.stamp, p.frame_id.as_str()), (0, "map"));
        assert_eq!(p.position, [1.0, 2.0, 0.0]);
        assert!((p.yaw() + 2.0).abs() < 1e-5, "{}", p.yaw());
        // A path: header, then one PoseStamped per point, each facing the next.
        let pts = [
            Point::new(0.0, 0.0),
            Point::new(1.0, 0.0),
            Point::new(1.0, 1.0),
        ];
        let text = path_value("map", &pts);
        assert!(text.starts_with("0;map;0;map;0;0;0;0;0;0;1;0;map;1.000;0;"));
        assert_eq!(text.split(';').count(), 2 + 9 * 3);
        let (frame, poses) = parse_path(&text).unwrap();
        assert_eq!(frame, "map");
        let yaws: Vec<f64> = poses.iter().map(PoseStamped::yaw).collect();
        assert!((yaws[0]).abs() < 1e-6 && (yaws[1] - half).abs() < 1e-5);
        assert!(
            (yaws[2] - half).abs() < 1e-5,
            "the last faces along the last segment"
        );
        assert_eq!(path_value("map", &[]), "0;map");
        assert!(parse_path("0;map;1;2").is_err());
        assert!(parse_pose_stamped("1;2;0").is_err());
        for bad in ["", "a;b", "a b", "{map}", "m\u{7}"] {
            assert!(check_frame_id(bad).is_err(), "{bad:?}");
        }
        for good in ["map", "odom", "robot_1/map", "world-frame.2"] {
            check_frame_id(good).unwrap();
        }
    }

    #[test]
    fn reader_refuses_what_btcpp_would() {
        let good = String::from_utf8(write_tree(&example(), None)).unwrap();
        let cases = [
            (
                good.replace("BTCPP_format=\"4\"", "BTCPP_format=\"3\""),
                "BTCPP_format",
            ),
            (
                good.replace(
                    "main_tree_to_execute=\"PersonSearch\"",
                    "main_tree_to_execute=\"X\"",
                ),
                "no <BehaviorTree",
            ),
            (
                good.replace("<ReturnTo name=\"R\"", "<ReturnTo name=\"R\" speed=\"1\""),
                "does not declare",
            ),
            (
                good.replace("<ReturnTo name=\"R\"", "<GoHome name=\"R\""),
                "not declared",
            ),
            (good.replace("</BehaviorTree>", ""), "malformed"),
        ];
        for (text, want) in cases {
            let err = read_tree(&text).unwrap_err().to_string();
            assert!(err.contains(want), "{err} lacks {want}");
        }
    }
}
