//! Robot bags → the robot logs `learn` reads (docs/formats.md §"ROS bags").
//!
//! [`import_bag`] reads a ROS 2 bag (MCAP, a `.mcap` file or a bag folder; sqlite3, a folder with
//! `metadata.yaml` and `.db3` files, or a `.db3` file) or a ROS 1 bag (`.bag`, format 2.0) in
//! one streaming pass, and gives the robot's poses, the people's track points (both in the map
//! frame) and the map, if the bag holds a `nav_msgs/msg/OccupancyGrid`.
//!
//! - Containers: [`mcap`] (the `mcap` crate), [`sqlite`] (`rusqlite`), [`ros1`] (a small decoder
//!   here). Messages: [`msgs`] decodes the types read, over [`cdr`] (ROS 2's CDR or ROS 1's
//!   serialization). Frames: [`tf`].
//! - Every message of a type the import reads is decoded as it streams past (nothing else of the
//!   bag is kept); afterwards the topics are chosen, the tf tree is built and the poses and
//!   people are put into the map frame at their header stamps (never the bag's receive times).
//! - Topics, when not given: the robot pose from a `geometry_msgs/msg/PoseWithCovarianceStamped`
//!   topic (amcl), else a `nav_msgs/msg/Odometry` topic, else tf (the robot frame in the map
//!   frame at each stamp of the moving tf links between them); people from a
//!   `spencer_tracking_msgs/msg/TrackedPersons` topic, else `people_msgs/msg/People`, else
//!   `geometry_msgs/msg/PoseArray` (a topic whose name contains `particlecloud`, amcl's
//!   particles, is never chosen by itself); the map from a `nav_msgs/msg/OccupancyGrid` topic.
//!   Of several topics of the same type, the one with the most messages is taken, and of equal
//!   counts the first by name; the choice and the others found are reported.
//! - Ids: `TrackedPersons` track ids as they are; `People` names when every name is a
//!   non-negative integer, otherwise ids 0, 1, … by first appearance of each name; a `PoseArray`
//!   has no ids, so each of its poses gets its own id (0, 1, … in stamp order).

pub mod cdr;
pub mod mcap;
pub mod msgs;
pub mod ros1;
pub mod sqlite;
pub mod tf;

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use person_search_core::grid::{GridGeometry, Occupancy, OccupancyGrid};
use person_search_core::model::{Pose, TrackPoint};
use thiserror::Error;

use self::cdr::{DecodeError, Encoding, Reader};
use self::msgs::{GridMsg, Kind, PeopleMsg, PersonId, StampedPose};
use self::tf::{TfBuffer, Transform};

/// Why a bag could not be imported. Every message names the file, topic or frame concerned.
#[derive(Debug, Error)]
pub enum BagError {
    /// A file could not be opened or read.
    #[error("{file}: cannot read the file: {cause}")]
    Io {
        /// The file.
        file: PathBuf,
        /// The cause.
        cause: std::io::Error,
    },
    /// The path is not a bag this reader knows.
    #[error("{path}: {reason}")]
    NotABag {
        /// The path given.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// The file is truncated or corrupt.
    #[error("{file}: {reason}")]
    Corrupt {
        /// The file.
        file: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A message could not be decoded.
    #[error("{bag}: topic {topic} ({msg_type}): message {index} cannot be decoded: {reason}")]
    Decode {
        /// The bag.
        bag: PathBuf,
        /// The topic.
        topic: String,
        /// Its type.
        msg_type: String,
        /// The message's index on the topic (0 first).
        index: u64,
        /// What is wrong.
        reason: String,
    },
    /// A topic or frame problem: a requested topic missing or of the wrong type, no usable
    /// topic, no transform.
    #[error("{bag}: {reason}")]
    Content {
        /// The bag.
        bag: PathBuf,
        /// What is wrong.
        reason: String,
    },
}

/// What to read from a bag.
#[derive(Debug, Clone)]
pub struct ImportOptions {
    /// The `OccupancyGrid` topic (default: found by type).
    pub map_topic: Option<String>,
    /// The robot pose topic: `PoseWithCovarianceStamped`, `Odometry`, or a `TFMessage` topic
    /// for poses from tf (default: found by type).
    pub pose_topic: Option<String>,
    /// The people topic: `TrackedPersons`, `People` or `PoseArray` (default: found by type).
    pub people_topic: Option<String>,
    /// The map frame everything is put in.
    pub frame: String,
    /// The robot's frame when poses come from tf (default: `base_link`, or `base_footprint`
    /// when tf has no `base_link`).
    pub robot_frame: Option<String>,
}

impl Default for ImportOptions {
    fn default() -> Self {
        Self {
            map_topic: None,
            pose_topic: None,
            people_topic: None,
            frame: "map".to_string(),
            robot_frame: None,
        }
    }
}

/// What a bag gave.
#[derive(Debug, Clone)]
pub struct BagImport {
    /// The storage read (`mcap`, `sqlite3`, `ros1`).
    pub storage: &'static str,
    /// Robot poses in the map frame, by stamp, strictly increasing.
    pub poses: Vec<Pose>,
    /// People in the map frame, by stamp then track id.
    pub tracks: Vec<TrackPoint>,
    /// The map, when the bag has one.
    pub map: Option<OccupancyGrid>,
    /// One line per choice made (topics, frames), for the user.
    pub notes: Vec<String>,
    /// Counted warnings (messages skipped and why).
    pub warnings: Vec<String>,
}

/// One connection (a topic with its type) of a bag file, as the container readers report it.
#[derive(Debug, Clone)]
pub struct Connection {
    /// The container's id of the connection (per file).
    pub id: u32,
    /// The topic.
    pub topic: String,
    /// The message type as the bag names it.
    pub msg_type: String,
    /// The serialization, when it is one this reader decodes.
    pub encoding: Option<Encoding>,
    /// The serialization's name as the bag gives it.
    pub encoding_name: String,
}

/// Where the container readers put what they read.
pub trait Sink {
    /// A connection (may repeat for the same id).
    ///
    /// # Errors
    /// A requested topic of the wrong type.
    fn connection(&mut self, c: Connection) -> Result<(), BagError>;
    /// A message of connection `conn`.
    ///
    /// # Errors
    /// A message of a requested topic (or tf) that cannot be decoded.
    fn message(&mut self, conn: u32, data: &[u8]) -> Result<(), BagError>;
    /// How far the current file has been read (its unit as [`Sink::set_total`]'s).
    fn progress(&mut self, done: u64);
    /// The current file's size in the unit of [`Sink::progress`] (bytes unless said).
    fn set_total(&mut self, total: u64);
}

/// Opens a bag file, refusing anything but a regular file (the io crate's rule for inputs;
/// bags have no size limit since they are streamed).
///
/// # Errors
/// [`BagError::Io`] or [`BagError::NotABag`].
pub fn open_bag_file(path: &Path) -> Result<std::fs::File, BagError> {
    let io = |cause| BagError::Io {
        file: path.to_path_buf(),
        cause,
    };
    let meta = std::fs::metadata(path).map_err(io)?;
    if !meta.is_file() {
        return Err(BagError::NotABag {
            path: path.to_path_buf(),
            reason: "not a regular file (a device, FIFO or socket); a bag file must be one"
                .to_string(),
        });
    }
    std::fs::File::open(path).map_err(io)
}

/// A bag file's storage.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Storage {
    /// MCAP.
    Mcap,
    /// rosbag2 sqlite3.
    Sqlite,
    /// ROS 1 bag 2.0.
    Ros1,
}

impl Storage {
    const fn name(self) -> &'static str {
        match self {
            Self::Mcap => "mcap",
            Self::Sqlite => "sqlite3",
            Self::Ros1 => "ros1",
        }
    }

    fn of_extension(p: &Path) -> Option<Self> {
        match p.extension()?.to_str()? {
            "mcap" => Some(Self::Mcap),
            "db3" => Some(Self::Sqlite),
            "bag" => Some(Self::Ros1),
            _ => None,
        }
    }
}

/// The files of a bag and their storage: a file by its extension (or its first bytes), a
/// folder by its `metadata.yaml` (`storage_identifier`, `relative_file_paths`) or, without one,
/// its `.mcap` or `.db3` files in name order.
///
/// # Errors
/// [`BagError`] when the path is neither.
pub fn bag_files(path: &Path) -> Result<Vec<(PathBuf, Storage)>, BagError> {
    let not_bag = |reason: String| BagError::NotABag {
        path: path.to_path_buf(),
        reason,
    };
    let meta = std::fs::metadata(path).map_err(|cause| BagError::Io {
        file: path.to_path_buf(),
        cause,
    })?;
    if meta.is_dir() {
        let yaml = path.join("metadata.yaml");
        if yaml.is_file() {
            return from_metadata(path, &yaml);
        }
        let mut found: Vec<(PathBuf, Storage)> = std::fs::read_dir(path)
            .map_err(|cause| BagError::Io {
                file: path.to_path_buf(),
                cause,
            })?
            .filter_map(Result::ok)
            .map(|e| e.path())
            .filter_map(|p| match Storage::of_extension(&p) {
                Some(s @ (Storage::Mcap | Storage::Sqlite)) => Some((p, s)),
                _ => None,
            })
            .collect();
        found.sort_by(|a, b| a.0.cmp(&b.0));
        if found.is_empty() {
            return Err(not_bag(
                "a folder with no metadata.yaml and no .mcap or .db3 file: not a ROS 2 bag"
                    .to_string(),
            ));
        }
        if found.iter().any(|f| f.1 != found[0].1) {
            return Err(not_bag(
                "a folder with both .mcap and .db3 files and no metadata.yaml".to_string(),
            ));
        }
        return Ok(found);
    }
    if let Some(s) = Storage::of_extension(path) {
        return Ok(vec![(path.to_path_buf(), s)]);
    }
    let mut head = [0u8; 16];
    let mut f = open_bag_file(path)?;
    let n = std::io::Read::read(&mut f, &mut head).unwrap_or(0);
    let head = &head[..n];
    let s = if head.starts_with(b"\x89MCAP") {
        Storage::Mcap
    } else if head.starts_with(b"#ROSBAG V2.0") {
        Storage::Ros1
    } else if head.starts_with(b"SQLite format 3\0") {
        Storage::Sqlite
    } else if head.starts_with(b"#ROSBAG") {
        return Err(not_bag(format!(
            "a ROS 1 bag of another format version ({:?}); only 2.0 is read",
            String::from_utf8_lossy(head).trim()
        )));
    } else {
        return Err(not_bag(
            "not a ROS bag: neither MCAP, a rosbag2 sqlite3 database nor a ROS 1 bag (by its \
             extension or its first bytes)"
                .to_string(),
        ));
    };
    Ok(vec![(path.to_path_buf(), s)])
}

fn from_metadata(dir: &Path, yaml: &Path) -> Result<Vec<(PathBuf, Storage)>, BagError> {
    let bad = |reason: String| BagError::NotABag {
        path: yaml.to_path_buf(),
        reason,
    };
    let text = crate::input::read_text_limited(yaml, crate::input::InputKind::Config).map_err(
        |cause| BagError::Io {
            file: yaml.to_path_buf(),
            cause,
        },
    )?;
    let docs = yaml_rust2::YamlLoader::load_from_str(&text)
        .map_err(|e| bad(format!("not valid YAML: {e}")))?;
    let info = docs
        .first()
        .map(|d| &d["rosbag2_bagfile_information"])
        .filter(|i| !i.is_badvalue())
        .ok_or_else(|| bad("no `rosbag2_bagfile_information` key".to_string()))?;
    let id = info["storage_identifier"].as_str().unwrap_or_default();
    let storage = match id {
        "mcap" => Storage::Mcap,
        "sqlite3" => Storage::Sqlite,
        other => {
            return Err(bad(format!(
                "storage_identifier {other:?} is not read (supported: mcap, sqlite3)"
            )));
        }
    };
    let mut files = Vec::new();
    if let Some(list) = info["relative_file_paths"].as_vec() {
        for f in list {
            let Some(name) = f.as_str() else {
                return Err(bad("relative_file_paths holds a non-text entry".to_string()));
            };
            let p = dir.join(name);
            // rosbag2 compressed per file appends `.zstd`; that is not read.
            if p.extension().is_some_and(|e| e == "zstd") {
                return Err(bad(format!(
                    "{name}: a zstd-compressed bag file (rosbag2 file compression) is not read; \
                     decompress it first (ros2 bag decompress)"
                )));
            }
            files.push((p, storage));
        }
    }
    if files.is_empty() {
        return Err(bad("relative_file_paths lists no file".to_string()));
    }
    Ok(files)
}

/// What is kept of a topic while the bag streams.
#[derive(Debug)]
struct Topic {
    name: String,
    msg_type: String,
    kind: Option<Kind>,
    encoding: Option<Encoding>,
    encoding_name: String,
    messages: u64,
    /// Why decoding stopped, for a topic that was not requested.
    error: Option<String>,
    decode: bool,
    poses: Vec<StampedPose>,
    people: Vec<PeopleMsg>,
    grid: Option<GridMsg>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    Pose,
    People,
    Map,
}

impl Role {
    const fn kinds(self) -> &'static [Kind] {
        match self {
            Self::Pose => &[Kind::PoseWithCovarianceStamped, Kind::Odometry, Kind::Tf],
            Self::People => &[Kind::TrackedPersons, Kind::People, Kind::PoseArray],
            Self::Map => &[Kind::OccupancyGrid],
        }
    }

    const fn flag(self) -> &'static str {
        match self {
            Self::Pose => "--pose-topic",
            Self::People => "--people-topic",
            Self::Map => "--map-topic",
        }
    }

    const fn what(self) -> &'static str {
        match self {
            Self::Pose => "pose",
            Self::People => "people",
            Self::Map => "map",
        }
    }

    fn of(kind: Kind) -> Option<Self> {
        [Self::Pose, Self::People, Self::Map]
            .into_iter()
            .find(|r| r.kinds().contains(&kind))
    }
}

struct Collector<'a> {
    bag: PathBuf,
    opts: &'a ImportOptions,
    topics: Vec<Topic>,
    by_name: BTreeMap<String, usize>,
    conns: HashMap<u32, usize>,
    tf: TfBuffer,
    tf_topics: Vec<usize>,
    progress: &'a mut dyn FnMut(u64, u64),
    total: u64,
}

impl Collector<'_> {
    fn requested(&self, role: Role) -> Option<&str> {
        match role {
            Role::Pose => self.opts.pose_topic.as_deref(),
            Role::People => self.opts.people_topic.as_deref(),
            Role::Map => self.opts.map_topic.as_deref(),
        }
    }

    fn content(&self, reason: String) -> BagError {
        BagError::Content {
            bag: self.bag.clone(),
            reason,
        }
    }

    /// Checks a connection against the requested topics.
    fn check_requested(&self, t: &Topic) -> Result<(), BagError> {
        for role in [Role::Pose, Role::People, Role::Map] {
            if self.requested(role) != Some(t.name.as_str()) {
                continue;
            }
            if !t.kind.is_some_and(|k| role.kinds().contains(&k)) {
                let expected: Vec<&str> = role.kinds().iter().map(|k| k.name()).collect();
                return Err(self.content(format!(
                    "{} {}: the topic has the message type {}, which is not read as a {} topic \
                     (expected {})",
                    role.flag(),
                    t.name,
                    if t.msg_type.is_empty() {
                        "(none given)"
                    } else {
                        &t.msg_type
                    },
                    role.what(),
                    expected.join(", ")
                )));
            }
            if t.encoding.is_none() {
                return Err(self.content(format!(
                    "{} {}: the message encoding {:?} is not read (cdr or ros1)",
                    role.flag(),
                    t.name,
                    t.encoding_name
                )));
            }
        }
        Ok(())
    }

    /// Whether messages of this topic are decoded: tf always; other kinds unless another topic
    /// was requested for their role.
    fn wanted(&self, kind: Option<Kind>, name: &str) -> bool {
        match kind {
            None => false,
            Some(Kind::Tf) => true,
            Some(k) => Role::of(k).is_some_and(|role| match self.requested(role) {
                Some(r) => r == name,
                None => true,
            }),
        }
    }
}

impl Sink for Collector<'_> {
    fn connection(&mut self, c: Connection) -> Result<(), BagError> {
        if let Some(&k) = self.by_name.get(&c.topic) {
            let t = &self.topics[k];
            if Kind::of(&t.msg_type) == Kind::of(&c.msg_type) {
                self.conns.insert(c.id, k);
            }
            // A second type on the same topic is not read.
            return Ok(());
        }
        let kind = Kind::of(&c.msg_type);
        let decode = self.wanted(kind, &c.topic) && c.encoding.is_some();
        let t = Topic {
            name: c.topic.clone(),
            msg_type: c.msg_type,
            kind,
            encoding: c.encoding,
            encoding_name: c.encoding_name,
            messages: 0,
            error: None,
            decode,
            poses: Vec::new(),
            people: Vec::new(),
            grid: None,
        };
        self.check_requested(&t)?;
        let k = self.topics.len();
        if kind == Some(Kind::Tf) && decode {
            self.tf_topics.push(k);
        }
        self.topics.push(t);
        self.by_name.insert(c.topic, k);
        self.conns.insert(c.id, k);
        Ok(())
    }

    fn message(&mut self, conn: u32, data: &[u8]) -> Result<(), BagError> {
        let Some(&k) = self.conns.get(&conn) else {
            return Ok(());
        };
        let requested = {
            let name = self.topics[k].name.as_str();
            [Role::Pose, Role::People, Role::Map]
                .into_iter()
                .any(|r| self.requested(r) == Some(name))
        };
        let t = &mut self.topics[k];
        let index = t.messages;
        t.messages += 1;
        if !t.decode || t.error.is_some() {
            return Ok(());
        }
        let (Some(kind), Some(encoding)) = (t.kind, t.encoding) else {
            return Ok(());
        };
        let is_static = t.name.ends_with("tf_static");
        let result = decode(kind, encoding, data, t, &mut self.tf, is_static);
        if let Err(e) = result {
            if requested || kind == Kind::Tf {
                return Err(BagError::Decode {
                    bag: self.bag.clone(),
                    topic: t.name.clone(),
                    msg_type: t.msg_type.clone(),
                    index,
                    reason: e.0,
                });
            }
            t.error = Some(format!("message {index} cannot be decoded: {}", e.0));
            t.poses.clear();
            t.people.clear();
            t.grid = None;
        }
        Ok(())
    }

    fn progress(&mut self, done: u64) {
        (self.progress)(done, self.total);
    }

    fn set_total(&mut self, total: u64) {
        self.total = total;
        (self.progress)(0, total);
    }
}

fn decode(
    kind: Kind,
    encoding: Encoding,
    data: &[u8],
    t: &mut Topic,
    tf: &mut TfBuffer,
    is_static: bool,
) -> Result<(), DecodeError> {
    let mut r = Reader::new(data, encoding)?;
    match kind {
        Kind::PoseWithCovarianceStamped => {
            t.poses.push(msgs::pose_with_covariance_stamped(&mut r)?);
        }
        Kind::Odometry => t.poses.push(msgs::odometry(&mut r)?),
        Kind::Tf => {
            for e in msgs::tf_message(&mut r)? {
                tf.insert(
                    &e.header.frame,
                    &e.child,
                    e.header.stamp_ns,
                    e.transform,
                    is_static,
                );
            }
        }
        Kind::OccupancyGrid => t.grid = Some(msgs::occupancy_grid(&mut r)?),
        Kind::TrackedPersons => t.people.push(msgs::tracked_persons(&mut r)?),
        Kind::People => t.people.push(msgs::people(&mut r)?),
        Kind::PoseArray => t.people.push(msgs::pose_array(&mut r)?),
    }
    Ok(())
}

/// Seconds (as the CSV logs hold them) of a nanosecond stamp: whole seconds plus the fraction,
/// so that the result is the nearest double to the stamp up to one rounding (well under 1 µs
/// for any Unix time this century).
pub fn seconds(ns: i64) -> f64 {
    ns.div_euclid(1_000_000_000) as f64 + ns.rem_euclid(1_000_000_000) as f64 * 1e-9
}

/// Reads a bag (see the module documentation). `progress(done, total)` is called as each file
/// is read (bytes, or messages for sqlite3).
///
/// # Errors
/// [`BagError`] for an unreadable, truncated or corrupt bag, a requested topic that is missing
/// or of the wrong type, and when no robot poses or no people can be put in the map frame.
pub fn import_bag(
    path: &Path,
    opts: &ImportOptions,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<BagImport, BagError> {
    let files = bag_files(path)?;
    let storage = files.first().map_or("none", |f| f.1.name());
    let mut c = Collector {
        bag: path.to_path_buf(),
        opts,
        topics: Vec::new(),
        by_name: BTreeMap::new(),
        conns: HashMap::new(),
        tf: TfBuffer::new(),
        tf_topics: Vec::new(),
        progress,
        total: 0,
    };
    for (file, s) in &files {
        c.conns.clear();
        match s {
            Storage::Mcap | Storage::Ros1 => {
                let len = std::fs::metadata(file).map_or(0, |m| m.len());
                c.set_total(len);
                if *s == Storage::Mcap {
                    mcap::read(file, &mut c)?;
                } else {
                    ros1::read(file, &mut c)?;
                }
            }
            Storage::Sqlite => sqlite::read(file, &mut c)?,
        }
    }
    c.tf.finish();
    finish(&c, storage)
}

fn topic_list(topics: &[Topic]) -> String {
    if topics.is_empty() {
        return "the bag has no topics".to_string();
    }
    let v: Vec<String> = topics
        .iter()
        .map(|t| format!("{} ({})", t.name, t.msg_type))
        .collect();
    format!("topics in the bag: {}", v.join(", "))
}

/// Picks the topic for a role: the requested one, or by type priority, then message count,
/// then name. Returns its index and the note to print.
fn choose(
    c: &Collector<'_>,
    role: Role,
    warnings: &mut Vec<String>,
) -> Result<Option<usize>, BagError> {
    if let Some(name) = c.requested(role) {
        let Some(&k) = c.by_name.get(name) else {
            return Err(c.content(format!(
                "{} {name}: no such topic; {}",
                role.flag(),
                topic_list(&c.topics)
            )));
        };
        return Ok(Some(k));
    }
    let mut cands: Vec<(usize, usize)> = c
        .topics
        .iter()
        .enumerate()
        .filter_map(|(k, t)| {
            let kind = t.kind?;
            let rank = role.kinds().iter().position(|r| *r == kind)?;
            (kind != Kind::Tf && t.decode).then_some((rank, k))
        })
        .collect();
    for &(_, k) in &cands {
        if let Some(e) = &c.topics[k].error {
            warnings.push(format!("topic {} not used: {e}", c.topics[k].name));
        }
    }
    cands.retain(|&(_, k)| {
        let t = &c.topics[k];
        t.error.is_none()
            && t.messages > 0
            && !(t.kind == Some(Kind::PoseArray) && t.name.contains("particlecloud"))
    });
    cands.sort_by(|a, b| {
        let (ta, tb) = (&c.topics[a.1], &c.topics[b.1]);
        a.0.cmp(&b.0)
            .then(tb.messages.cmp(&ta.messages))
            .then(ta.name.cmp(&tb.name))
    });
    Ok(cands.first().map(|f| f.1))
}

fn describe(t: &Topic) -> String {
    let s = if t.messages == 1 { "" } else { "s" };
    format!("{} ({}, {} message{s})", t.name, t.msg_type, t.messages)
}

fn others_note(c: &Collector<'_>, role: Role, chosen: usize) -> String {
    let others: Vec<String> = c
        .topics
        .iter()
        .enumerate()
        .filter(|(k, t)| {
            *k != chosen
                && t.kind
                    .is_some_and(|kind| kind != Kind::Tf && role.kinds().contains(&kind))
        })
        .map(|(_, t)| t.name.clone())
        .collect();
    if others.is_empty() || c.requested(role).is_some() {
        String::new()
    } else {
        format!(
            "; also found {} (choose with {})",
            others.join(", "),
            role.flag()
        )
    }
}

/// Counts skipped messages by reason.
#[derive(Default)]
struct Skips(BTreeMap<String, u64>);

impl Skips {
    fn add(&mut self, reason: String) {
        *self.0.entry(reason).or_insert(0) += 1;
    }

    fn total(&self) -> u64 {
        self.0.values().sum()
    }

    fn report(&self, what: &str, topic: &str, out: &mut Vec<String>) {
        for (reason, n) in &self.0 {
            out.push(format!("skipped {n} {what} on {topic}: {reason}"));
        }
    }
}

fn finish(c: &Collector<'_>, storage: &'static str) -> Result<BagImport, BagError> {
    let frame = c.opts.frame.as_str();
    let mut notes = Vec::new();
    let mut warnings = Vec::new();
    if c.tf.conflicts() > 0 {
        warnings.push(format!(
            "tf: {} transforms not used (a second parent for a frame, a frame its own parent, or \
             an empty frame name)",
            c.tf.conflicts()
        ));
    }
    // Robot poses.
    let pose_topic = choose(c, Role::Pose, &mut warnings)?;
    let mut stamped: Vec<(i64, Transform)> = Vec::new();
    match pose_topic.map(|k| (k, &c.topics[k])) {
        Some((k, t)) if t.kind != Some(Kind::Tf) => {
            notes.push(format!(
                "pose topic: {}{}",
                describe(t),
                others_note(c, Role::Pose, k)
            ));
            let mut poses: Vec<&StampedPose> = t.poses.iter().collect();
            poses.sort_by_key(|p| p.header.stamp_ns);
            let mut skips = Skips::default();
            for p in poses {
                let f = if p.header.frame.is_empty() {
                    frame
                } else {
                    p.header.frame.as_str()
                };
                match c.tf.lookup(frame, f, p.header.stamp_ns) {
                    Ok(tr) => stamped.push((p.header.stamp_ns, tr.then(&p.pose))),
                    Err(e) => skips.add(e.to_string()),
                }
            }
            skips.report("pose messages", &t.name, &mut warnings);
            if stamped.is_empty() {
                return Err(c.content(format!(
                    "no robot pose on {} can be put in the frame '{frame}' ({} messages{})",
                    t.name,
                    t.messages,
                    skips
                        .0
                        .keys()
                        .next()
                        .map(|r| format!("; {r}"))
                        .unwrap_or_default()
                )));
            }
        }
        _ => {
            // From tf.
            let robot = match &c.opts.robot_frame {
                Some(r) => r.clone(),
                None if c.tf.has_frame("base_link") => "base_link".to_string(),
                None if c.tf.has_frame("base_footprint") => "base_footprint".to_string(),
                None => {
                    return Err(c.content(format!(
                        "no robot pose topic (geometry_msgs/msg/PoseWithCovarianceStamped or \
                         nav_msgs/msg/Odometry) and no base_link or base_footprint frame in tf; \
                         {}",
                        topic_list(&c.topics)
                    )));
                }
            };
            let tf_names: Vec<&str> = c
                .tf_topics
                .iter()
                .map(|&k| c.topics[k].name.as_str())
                .collect();
            notes.push(format!(
                "pose topic: tf ('{robot}' in '{frame}' from {})",
                if tf_names.is_empty() {
                    "no tf topic".to_string()
                } else {
                    tf_names.join(", ")
                }
            ));
            if let Err(e @ tf::TfError::NoPath { .. }) = c.tf.lookup(frame, &robot, 0) {
                return Err(c.content(format!(
                    "robot poses from tf: {e}; frames in tf: {}",
                    c.tf.frames().join(", ")
                )));
            }
            let stamps = c.tf.stamps_between(&robot, frame);
            if stamps.is_empty() {
                return Err(c.content(format!(
                    "robot poses from tf: no moving tf link between '{robot}' and '{frame}'"
                )));
            }
            let mut skips = Skips::default();
            for s in stamps {
                match c.tf.lookup(frame, &robot, s) {
                    Ok(tr) => stamped.push((s, tr)),
                    Err(e) => skips.add(e.to_string()),
                }
            }
            skips.report("tf stamps", "tf", &mut warnings);
            if stamped.is_empty() {
                return Err(c.content(format!(
                    "robot poses from tf: no stamp where every link from '{robot}' to \
                     '{frame}' is known"
                )));
            }
        }
    }
    let mut poses: Vec<Pose> = Vec::with_capacity(stamped.len());
    let mut last = None;
    let mut duplicates = 0u64;
    for (s, tr) in stamped {
        if last == Some(s) {
            duplicates += 1;
            continue;
        }
        last = Some(s);
        let [x, y, _] = tr.translation();
        poses.push(Pose {
            t: seconds(s),
            x,
            y,
            yaw: Some(tr.yaw()),
        });
    }
    if duplicates > 0 {
        warnings.push(format!(
            "skipped {duplicates} robot poses with the stamp of the previous one (the first is kept)"
        ));
    }

    // People.
    let Some(pk) = choose(c, Role::People, &mut warnings)? else {
        return Err(c.content(format!(
            "no people topic (spencer_tracking_msgs/msg/TrackedPersons, people_msgs/msg/People \
             or geometry_msgs/msg/PoseArray) with messages; {}",
            topic_list(&c.topics)
        )));
    };
    let pt = &c.topics[pk];
    notes.push(format!(
        "people topic: {}{}",
        describe(pt),
        others_note(c, Role::People, pk)
    ));
    let mut msgs: Vec<&PeopleMsg> = pt.people.iter().collect();
    msgs.sort_by_key(|m| m.header.stamp_ns);
    let all_numeric = msgs.iter().flat_map(|m| &m.people).all(|(id, _)| match id {
        PersonId::Name(n) => n.trim().parse::<u64>().is_ok(),
        _ => true,
    });
    let mut names: HashMap<String, u64> = HashMap::new();
    let mut next_id = 0u64;
    let mut tracks: Vec<(i64, TrackPoint)> = Vec::new();
    let mut skips = Skips::default();
    for m in msgs {
        let f = if m.header.frame.is_empty() {
            frame
        } else {
            m.header.frame.as_str()
        };
        let tr = match c.tf.lookup(frame, f, m.header.stamp_ns) {
            Ok(tr) => tr,
            Err(e) => {
                skips.add(e.to_string());
                continue;
            }
        };
        for (id, p) in &m.people {
            let track = match id {
                PersonId::Track(n) => *n,
                PersonId::Name(n) if all_numeric => n.trim().parse::<u64>().unwrap_or(0),
                PersonId::Name(n) => *names.entry(n.clone()).or_insert_with(|| {
                    next_id += 1;
                    next_id - 1
                }),
                PersonId::None => {
                    next_id += 1;
                    next_id - 1
                }
            };
            let [x, y, _] = tr.apply(*p);
            tracks.push((
                m.header.stamp_ns,
                TrackPoint {
                    t: seconds(m.header.stamp_ns),
                    track,
                    x,
                    y,
                },
            ));
        }
    }
    skips.report("people messages", &pt.name, &mut warnings);
    if pt.kind == Some(Kind::PoseArray) {
        notes.push(format!(
            "track ids: {} has no ids; each of its poses is its own track (ids 0 to {})",
            pt.name,
            next_id.saturating_sub(1)
        ));
    } else if !all_numeric {
        notes.push(format!(
            "track ids: the person names on {} are not all numbers; ids 0 to {} are given by \
             first appearance",
            pt.name,
            next_id.saturating_sub(1)
        ));
    }
    tracks.sort_by_key(|(s, p)| (*s, p.track));
    let tracks: Vec<TrackPoint> = tracks.into_iter().map(|(_, p)| p).collect();
    if tracks.is_empty() {
        return Err(c.content(format!(
            "no people on {} can be put in the frame '{frame}' ({} messages, {} skipped{})",
            pt.name,
            pt.messages,
            skips.total(),
            skips
                .0
                .keys()
                .next()
                .map(|r| format!(": {r}"))
                .unwrap_or_default()
        )));
    }

    // The map.
    let mut map = None;
    match choose(c, Role::Map, &mut warnings)? {
        Some(k) => {
            let t = &c.topics[k];
            let Some(g) = &t.grid else {
                return Err(c.content(format!("{} {}: no message", Role::Map.flag(), t.name)));
            };
            notes.push(format!(
                "map topic: {} (the last message: {} x {} cells of {} m){}",
                describe(t),
                g.width,
                g.height,
                g.resolution,
                others_note(c, Role::Map, k)
            ));
            if !g.header.frame.is_empty() && g.header.frame != frame {
                warnings.push(format!(
                    "the map on {} is in the frame '{}', not '{frame}'; written as it is",
                    t.name, g.header.frame
                ));
            }
            map = Some(grid(g).map_err(|r| c.content(format!("map topic {}: {r}", t.name)))?);
        }
        None => notes.push("map topic: none (no map.yaml written)".to_string()),
    }
    Ok(BagImport {
        storage,
        poses,
        tracks,
        map,
        notes,
        warnings,
    })
}

/// An `OccupancyGrid` message as a grid, with map_saver's thresholds: a value of 0–25 is free
/// (`free_thresh` 0.25), 65–100 occupied (`occupied_thresh` 0.65), anything else (−1, 26–64,
/// out of range) unknown. The values are kept.
///
/// # Errors
/// A bad size, resolution or origin, or a data length other than width × height.
pub fn grid(g: &GridMsg) -> Result<OccupancyGrid, String> {
    let origin = [
        g.origin.translation()[0],
        g.origin.translation()[1],
        g.origin.yaw(),
    ];
    let geometry = GridGeometry::new(g.width as usize, g.height as usize, g.resolution, origin)
        .map_err(|e| e.to_string())?;
    if g.data.len() != geometry.len() {
        return Err(format!(
            "{} values for {} x {} cells",
            g.data.len(),
            g.width,
            g.height
        ));
    }
    let cells = g
        .data
        .iter()
        .map(|&v| match v {
            0..=25 => Occupancy::Free,
            65..=100 => Occupancy::Occupied,
            _ => Occupancy::Unknown,
        })
        .collect();
    OccupancyGrid::from_parts(geometry, cells, g.data.clone()).map_err(|e| e.to_string())
}
