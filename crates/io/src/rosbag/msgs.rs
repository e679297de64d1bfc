//! Hand decoders of the few message types the import reads, in both serializations
//! ([`super::cdr`]). Only the leading fields that are used are decoded; the rest of a message
//! is ignored. The layouts (ROS 2 names; ROS 1's are the same without `/msg/`):
//!
//! - `std_msgs/msg/Header`: (ROS 1 only: `uint32 seq`), `time stamp`, `string frame_id`;
//! - `geometry_msgs/msg/Pose`: `Point position` (3 × `float64`), `Quaternion orientation`
//!   (x, y, z, w `float64`);
//! - `geometry_msgs/msg/PoseWithCovarianceStamped`: `Header`, `Pose`, `float64[36]`;
//! - `nav_msgs/msg/Odometry`: `Header`, `string child_frame_id`, `PoseWithCovariance`, …;
//! - `tf2_msgs/msg/TFMessage`: `TransformStamped[]`, each `Header`, `string child_frame_id`,
//!   `Vector3 translation`, `Quaternion rotation`;
//! - `geometry_msgs/msg/PoseArray`: `Header`, `Pose[]`;
//! - `nav_msgs/msg/OccupancyGrid`: `Header`, `MapMetaData` (`time map_load_time`,
//!   `float32 resolution`, `uint32 width`, `uint32 height`, `Pose origin`), `int8[] data`;
//! - `people_msgs/msg/People`: `Header`, `Person[]`, each `string name`, `Point position`,
//!   `Point velocity`, `float64 reliability`, `string[] tagnames`, `string[] tags`;
//! - `spencer_tracking_msgs/msg/TrackedPersons`: `Header`, `TrackedPerson[]`, each
//!   `uint64 track_id`, `bool is_occluded`, `bool is_matched`, `uint64 detection_id`,
//!   `duration age`, `PoseWithCovariance pose`, `TwistWithCovariance twist`.

use super::cdr::{DecodeError, Reader};
use super::tf::Transform;

/// The message types the import reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Kind {
    /// `geometry_msgs/msg/PoseWithCovarianceStamped` (amcl's pose).
    PoseWithCovarianceStamped,
    /// `nav_msgs/msg/Odometry`.
    Odometry,
    /// `tf2_msgs/msg/TFMessage` (also ROS 1's `tf/tfMessage`).
    Tf,
    /// `nav_msgs/msg/OccupancyGrid`.
    OccupancyGrid,
    /// `spencer_tracking_msgs/msg/TrackedPersons`.
    TrackedPersons,
    /// `people_msgs/msg/People`.
    People,
    /// `geometry_msgs/msg/PoseArray`.
    PoseArray,
}

impl Kind {
    /// The kind of a message type name (ROS 1 `pkg/Type` or ROS 2 `pkg/msg/Type`), if read.
    pub fn of(type_name: &str) -> Option<Self> {
        let name = type_name.trim().replacen("/msg/", "/", 1);
        Some(match name.as_str() {
            "geometry_msgs/PoseWithCovarianceStamped" => Self::PoseWithCovarianceStamped,
            "nav_msgs/Odometry" => Self::Odometry,
            "tf2_msgs/TFMessage" | "tf/tfMessage" => Self::Tf,
            "nav_msgs/OccupancyGrid" => Self::OccupancyGrid,
            "spencer_tracking_msgs/TrackedPersons" => Self::TrackedPersons,
            "people_msgs/People" => Self::People,
            "geometry_msgs/PoseArray" => Self::PoseArray,
            _ => return None,
        })
    }

    /// The ROS 2 type name.
    pub const fn name(self) -> &'static str {
        match self {
            Self::PoseWithCovarianceStamped => "geometry_msgs/msg/PoseWithCovarianceStamped",
            Self::Odometry => "nav_msgs/msg/Odometry",
            Self::Tf => "tf2_msgs/msg/TFMessage",
            Self::OccupancyGrid => "nav_msgs/msg/OccupancyGrid",
            Self::TrackedPersons => "spencer_tracking_msgs/msg/TrackedPersons",
            Self::People => "people_msgs/msg/People",
            Self::PoseArray => "geometry_msgs/msg/PoseArray",
        }
    }
}

/// A message header.
#[derive(Debug, Clone, PartialEq)]
pub struct Header {
    /// The stamp, nanoseconds since the Unix epoch.
    pub stamp_ns: i64,
    /// The frame id (a leading `/`, as ROS 1 allowed, is removed).
    pub frame: String,
}

/// A frame name as tf2 compares it: without a leading `/`.
pub fn frame_name(s: &str) -> String {
    s.trim_start_matches('/').to_string()
}

/// A decoded `std_msgs/Header`.
///
/// # Errors
/// When the message is too short.
pub fn header(r: &mut Reader<'_>) -> Result<Header, DecodeError> {
    if r.is_ros1() {
        r.u32()?; // seq
    }
    let stamp_ns = r.time_ns()?;
    let frame = frame_name(&r.string()?);
    Ok(Header { stamp_ns, frame })
}

fn point(r: &mut Reader<'_>) -> Result<[f64; 3], DecodeError> {
    Ok([r.f64()?, r.f64()?, r.f64()?])
}

fn quaternion(r: &mut Reader<'_>) -> Result<[f64; 4], DecodeError> {
    Ok([r.f64()?, r.f64()?, r.f64()?, r.f64()?])
}

/// A `geometry_msgs/Pose` (or `Transform`: the same layout) as a transform.
fn pose(r: &mut Reader<'_>) -> Result<Transform, DecodeError> {
    let t = point(r)?;
    let q = quaternion(r)?;
    Ok(Transform::new(t, q))
}

/// A pose with its header (`PoseWithCovarianceStamped`, `Odometry`).
#[derive(Debug, Clone)]
pub struct StampedPose {
    /// The header.
    pub header: Header,
    /// The pose in the header's frame.
    pub pose: Transform,
}

/// Decodes a `PoseWithCovarianceStamped`.
///
/// # Errors
/// When the message is too short.
pub fn pose_with_covariance_stamped(r: &mut Reader<'_>) -> Result<StampedPose, DecodeError> {
    let header = header(r)?;
    let pose = pose(r)?;
    Ok(StampedPose { header, pose })
}

/// Decodes an `Odometry` (its pose; the twist is ignored).
///
/// # Errors
/// When the message is too short.
pub fn odometry(r: &mut Reader<'_>) -> Result<StampedPose, DecodeError> {
    let header = header(r)?;
    r.string()?; // child_frame_id
    let pose = pose(r)?;
    Ok(StampedPose { header, pose })
}

/// One transform of a `TFMessage`.
#[derive(Debug, Clone)]
pub struct TfEdge {
    /// The header: the parent frame and the stamp.
    pub header: Header,
    /// The child frame.
    pub child: String,
    /// The child's pose in the parent frame.
    pub transform: Transform,
}

/// Decodes a `TFMessage`.
///
/// # Errors
/// When the message is too short.
pub fn tf_message(r: &mut Reader<'_>) -> Result<Vec<TfEdge>, DecodeError> {
    let n = r.seq_len(60)?;
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        let header = header(r)?;
        let child = frame_name(&r.string()?);
        let transform = pose(r)?;
        out.push(TfEdge {
            header,
            child,
            transform,
        });
    }
    Ok(out)
}

/// A people message: its header and each person's id (if it has one) and position.
#[derive(Debug, Clone)]
pub struct PeopleMsg {
    /// The header.
    pub header: Header,
    /// Each person: a track id or a name, and the position in the header's frame.
    pub people: Vec<(PersonId, [f64; 3])>,
}

/// How a person is identified.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub enum PersonId {
    /// A tracker's numeric id.
    Track(u64),
    /// A `people_msgs/Person` name.
    Name(String),
    /// No id (`PoseArray`).
    None,
}

/// Decodes a `TrackedPersons`.
///
/// # Errors
/// When the message is too short.
pub fn tracked_persons(r: &mut Reader<'_>) -> Result<PeopleMsg, DecodeError> {
    let header = header(r)?;
    let n = r.seq_len(100)?;
    let mut people = Vec::with_capacity(n);
    for _ in 0..n {
        let id = r.u64()?;
        r.bool()?; // is_occluded
        r.bool()?; // is_matched
        r.u64()?; // detection_id
        r.skip_duration()?; // age
        let p = pose(r)?;
        r.skip_f64s(36)?; // pose covariance
        r.skip_f64s(6 + 36)?; // twist and its covariance
        people.push((PersonId::Track(id), p.translation()));
    }
    Ok(PeopleMsg { header, people })
}

/// Decodes a `People`.
///
/// # Errors
/// When the message is too short.
pub fn people(r: &mut Reader<'_>) -> Result<PeopleMsg, DecodeError> {
    let header = header(r)?;
    let n = r.seq_len(60)?;
    let mut people = Vec::with_capacity(n);
    for _ in 0..n {
        let name = r.string()?;
        let position = point(r)?;
        point(r)?; // velocity
        r.f64()?; // reliability
        for _ in 0..2 {
            // tagnames, tags
            let k = r.seq_len(4)?;
            for _ in 0..k {
                r.string()?;
            }
        }
        people.push((PersonId::Name(name), position));
    }
    Ok(PeopleMsg { header, people })
}

/// Decodes a `PoseArray` (every pose is a person without an id).
///
/// # Errors
/// When the message is too short.
pub fn pose_array(r: &mut Reader<'_>) -> Result<PeopleMsg, DecodeError> {
    let header = header(r)?;
    let n = r.seq_len(56)?;
    let mut people = Vec::with_capacity(n);
    for _ in 0..n {
        people.push((PersonId::None, pose(r)?.translation()));
    }
    Ok(PeopleMsg { header, people })
}

/// A decoded `OccupancyGrid`.
#[derive(Debug, Clone)]
pub struct GridMsg {
    /// The header.
    pub header: Header,
    /// Metres per cell.
    pub resolution: f64,
    /// Cells per row.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// The pose of cell (0, 0)'s outer corner in the header's frame.
    pub origin: Transform,
    /// Row-major values from row 0 (at the origin): −1 unknown, 0–100 occupancy.
    pub data: Vec<i8>,
}

/// Decodes an `OccupancyGrid`.
///
/// # Errors
/// When the message is too short.
pub fn occupancy_grid(r: &mut Reader<'_>) -> Result<GridMsg, DecodeError> {
    let header = header(r)?;
    r.time_ns()?; // map_load_time
    let resolution = f64::from(r.f32()?);
    let width = r.u32()?;
    let height = r.u32()?;
    let origin = pose(r)?;
    let n = r.seq_len(1)?;
    let mut data = Vec::with_capacity(n);
    for _ in 0..n {
        data.push(r.u8()? as i8);
    }
    Ok(GridMsg {
        header,
        resolution,
        width,
        height,
        origin,
        data,
    })
}
