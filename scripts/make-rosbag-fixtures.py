#!/usr/bin/env python3
"""Writes the fixture bags of `person-search import rosbag` (crates/io/tests/data/rosbag/).

Needs the PyPI package `rosbags==0.11.9` (`pip install rosbags==0.11.9`). Usage:

    python3 scripts/make-rosbag-fixtures.py [OUT_DIR]

OUT_DIR defaults to crates/io/tests/data/rosbag/. The source files are read from
crates/io/tests/data/rosbag/ (the committed `source_*` files) whatever OUT_DIR is; the bags
written are deterministic for a given rosbags version except for the bag writer's own metadata.

Bags written (each a few KB):

- `patrol_mcap/` (ROS 2, MCAP), `patrol_db3/` (ROS 2, sqlite3), `patrol.bag` (ROS 1,
  uncompressed), `patrol_lz4.bag` and `patrol_bz2.bag` (ROS 1, compressed chunks): the demo
  world's patrol slice `source_poses.csv` / `source_tracks.csv` as
  `geometry_msgs/PoseWithCovarianceStamped` on /amcl_pose and people (one message per time
  stamp, frame `map`) as `spencer_tracking_msgs/TrackedPersons` on /tracked_persons (MCAP, lz4,
  bz2) or `people_msgs/People` on /people, the track id as the name (db3, uncompressed ROS 1), and `source_map.yaml` as a `nav_msgs/OccupancyGrid` on /map. Bag (receive) times are
  the header stamps plus 40 ms, so that a reader using bag times would be caught.
- `tf_mcap/` (ROS 2, MCAP) and `tf.bag` (ROS 1): tf and odometry (see `write_tf`), a
  `people_msgs/People` topic /people in the laser frame, a `geometry_msgs/PoseArray` topic
  /person_poses in the base_link frame, and a `std_msgs/String` topic /chatter.
"""

import csv
import math
import sys
from decimal import Decimal
from pathlib import Path

from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

HERE = Path(__file__).resolve().parent
SOURCE = HERE.parent / "crates" / "io" / "tests" / "data" / "rosbag"

# Custom message definitions (as in spencer_people_tracking and people_msgs), ROS 2 spelling.
ROS2_MSGS = {
    "spencer_tracking_msgs/msg/TrackedPerson": """
uint64 track_id
bool is_occluded
bool is_matched
uint64 detection_id
builtin_interfaces/Duration age
geometry_msgs/PoseWithCovariance pose
geometry_msgs/TwistWithCovariance twist
""",
    "spencer_tracking_msgs/msg/TrackedPersons": """
std_msgs/Header header
spencer_tracking_msgs/TrackedPerson[] tracks
""",
    "people_msgs/msg/Person": """
string name
geometry_msgs/Point position
geometry_msgs/Point velocity
float64 reliability
string[] tagnames
string[] tags
""",
    "people_msgs/msg/People": """
std_msgs/Header header
people_msgs/Person[] people
""",
}

# The same in ROS 1 spelling (Header has a seq, duration is a built-in type).
ROS1_MSGS = {
    "spencer_tracking_msgs/msg/TrackedPerson": """
uint64 track_id
bool is_occluded
bool is_matched
uint64 detection_id
duration age
geometry_msgs/PoseWithCovariance pose
geometry_msgs/TwistWithCovariance twist
""",
    "spencer_tracking_msgs/msg/TrackedPersons": """
Header header
spencer_tracking_msgs/TrackedPerson[] tracks
""",
    "people_msgs/msg/Person": """
string name
geometry_msgs/Point position
geometry_msgs/Point velocity
float64 reliability
string[] tagnames
string[] tags
""",
    "people_msgs/msg/People": """
Header header
people_msgs/Person[] people
""",
    # rosbags' ROS 1 type store has no tf2_msgs.
    "tf2_msgs/msg/TFMessage": """
geometry_msgs/TransformStamped[] transforms
""",
}

BAG_DELAY_NS = 40_000_000
T0 = 1_766_000_000  # the tf bags' time origin, Unix seconds


def typestore(ros1):
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    types = {}
    for name, text in (ROS1_MSGS if ros1 else ROS2_MSGS).items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


def stamp_ns(text):
    """A CSV time (decimal seconds) as integer nanoseconds, exactly."""
    return int(Decimal(text) * 1_000_000_000)


class Msgs:
    """Message constructors for one type store."""

    def __init__(self, store, ros1):
        self.s = store
        self.ros1 = ros1
        self.t = store.types

    def time(self, ns):
        sec, nsec = divmod(ns, 1_000_000_000)
        if self.ros1:
            return self.t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)
        return self.t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)

    def header(self, ns, frame):
        H = self.t["std_msgs/msg/Header"]
        if self.ros1:
            return H(seq=0, stamp=self.time(ns), frame_id=frame)
        return H(stamp=self.time(ns), frame_id=frame)

    def point(self, x, y, z=0.0):
        return self.t["geometry_msgs/msg/Point"](x=x, y=y, z=z)

    def quat(self, yaw):
        return self.t["geometry_msgs/msg/Quaternion"](
            x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)
        )

    def pose(self, x, y, yaw):
        return self.t["geometry_msgs/msg/Pose"](position=self.point(x, y), orientation=self.quat(yaw))

    def pose_cov(self, x, y, yaw):
        import numpy as np

        return self.t["geometry_msgs/msg/PoseWithCovariance"](
            pose=self.pose(x, y, yaw), covariance=np.zeros(36, dtype=np.float64)
        )

    def twist_cov(self):
        import numpy as np

        V = self.t["geometry_msgs/msg/Vector3"]
        return self.t["geometry_msgs/msg/TwistWithCovariance"](
            twist=self.t["geometry_msgs/msg/Twist"](linear=V(x=0.0, y=0.0, z=0.0), angular=V(x=0.0, y=0.0, z=0.0)),
            covariance=np.zeros(36, dtype=np.float64),
        )

    def transform(self, ns, parent, child, x, y, z, yaw):
        T = self.t["geometry_msgs/msg/TransformStamped"]
        V = self.t["geometry_msgs/msg/Vector3"]
        tr = self.t["geometry_msgs/msg/Transform"](translation=V(x=x, y=y, z=z), rotation=self.quat(yaw))
        return T(header=self.header(ns, parent), child_frame_id=child, transform=tr)


class Bag:
    """One bag being written: ROS 1, or ROS 2 with a storage plugin."""

    def __init__(self, path, kind, compression=None):
        self.ros1 = kind == "ros1"
        self.store = typestore(self.ros1)
        self.m = Msgs(self.store, self.ros1)
        if self.ros1:
            self.w = Writer1(path)
            if compression is not None:
                self.w.set_compression(compression)
        else:
            plugin = StoragePlugin.MCAP if kind == "mcap" else StoragePlugin.SQLITE3
            self.w = Writer2(path, version=8, storage_plugin=plugin)
        self.w.open()
        self.conns = {}

    def topic(self, topic, msgtype):
        self.conns[topic] = (self.w.add_connection(topic, msgtype, typestore=self.store), msgtype)

    def write(self, topic, bag_ns, msg):
        conn, msgtype = self.conns[topic]
        if self.ros1:
            data = self.store.serialize_ros1(msg, msgtype)
        else:
            data = self.store.serialize_cdr(msg, msgtype)
        self.w.write(conn, bag_ns, data)

    def close(self):
        self.w.close()


def read_source():
    with open(SOURCE / "source_poses.csv", newline="") as f:
        poses = [(stamp_ns(r["t"]), float(r["x"]), float(r["y"]), float(r["yaw"])) for r in csv.DictReader(f)]
    with open(SOURCE / "source_tracks.csv", newline="") as f:
        tracks = [(stamp_ns(r["t"]), int(r["track_id"]), float(r["x"]), float(r["y"])) for r in csv.DictReader(f)]
    return poses, tracks


def read_map():
    """source_map.yaml's grid as OccupancyGrid values (0 free, 100 occupied, -1 unknown), row 0
    at the bottom, and its resolution and origin."""
    meta = {}
    for line in (SOURCE / "source_map.yaml").read_text().splitlines():
        key, _, value = line.partition(":")
        meta[key.strip()] = value.strip()
    data = (SOURCE / meta["image"]).read_bytes()
    toks, i = [], 0
    while len(toks) < 4:
        while data[i : i + 1].isspace():
            i += 1
        if data[i : i + 1] == b"#":
            while data[i : i + 1] != b"\n":
                i += 1
            continue
        j = i
        while not data[j : j + 1].isspace():
            j += 1
        toks.append(data[i:j])
        i = j
    i += 1
    w, h = int(toks[1]), int(toks[2])
    px = data[i : i + w * h]
    values = []
    for row in range(h - 1, -1, -1):  # the image's first row is the top of the map
        for col in range(w):
            v = px[row * w + col]
            values.append(100 if v == 0 else (0 if v == 254 else -1))
    origin = [float(v) for v in meta["origin"].strip("[]").split(",")]
    return w, h, float(meta["resolution"]), origin, values


def write_patrol(path, kind, people, compression=None):
    """The patrol slice; people as `spencer_tracking_msgs/TrackedPersons` on /tracked_persons
    (`people="spencer"`) or `people_msgs/People` on /people with the track id as the name."""
    import numpy as np

    poses, tracks = read_source()
    bag = Bag(path, kind, compression)
    m, t = bag.m, bag.store.types
    bag.topic("/map", "nav_msgs/msg/OccupancyGrid")
    bag.topic("/amcl_pose", "geometry_msgs/msg/PoseWithCovarianceStamped")
    if people == "spencer":
        bag.topic("/tracked_persons", "spencer_tracking_msgs/msg/TrackedPersons")
    else:
        bag.topic("/people", "people_msgs/msg/People")
    w, h, res, origin, values = read_map()
    first = min(poses[0][0], tracks[0][0])
    info = t["nav_msgs/msg/MapMetaData"](
        map_load_time=m.time(first),
        resolution=res,
        width=w,
        height=h,
        origin=m.pose(origin[0], origin[1], origin[2]),
    )
    grid = t["nav_msgs/msg/OccupancyGrid"](
        header=m.header(first, "map"), info=info, data=np.array(values, dtype=np.int8)
    )
    bag.write("/map", first + BAG_DELAY_NS, grid)
    events = [(ns, 0, p) for ns, *p in [(p[0], p) for p in poses]]
    by_time = {}
    for ns, tid, x, y in tracks:
        by_time.setdefault(ns, []).append((tid, x, y))
    events += [(ns, 1, people) for ns, people in by_time.items()]
    events.sort(key=lambda e: (e[0], e[1]))
    PWCS = t["geometry_msgs/msg/PoseWithCovarianceStamped"]
    TP = t["spencer_tracking_msgs/msg/TrackedPerson"]
    TPS = t["spencer_tracking_msgs/msg/TrackedPersons"]
    D = t["builtin_interfaces/msg/Duration"]
    for ns, what, payload in events:
        if what == 0:
            _, x, y, yaw = payload[0]
            msg = PWCS(header=m.header(ns, "map"), pose=m.pose_cov(x, y, yaw))
            bag.write("/amcl_pose", ns + BAG_DELAY_NS, msg)
        elif people == "people":
            P = t["people_msgs/msg/Person"]
            persons = [
                P(
                    name=str(tid),
                    position=m.point(x, y),
                    velocity=m.point(0.0, 0.0),
                    reliability=1.0,
                    tagnames=[],
                    tags=[],
                )
                for tid, x, y in payload
            ]
            msg = t["people_msgs/msg/People"](header=m.header(ns, "map"), people=persons)
            bag.write("/people", ns + BAG_DELAY_NS, msg)
        else:
            persons = [
                TP(
                    track_id=tid,
                    is_occluded=False,
                    is_matched=True,
                    detection_id=tid,
                    age=D(sec=1, nanosec=0),
                    pose=m.pose_cov(x, y, 0.0),
                    twist=m.twist_cov(),
                )
                for tid, x, y in payload
            ]
            bag.write("/tracked_persons", ns + BAG_DELAY_NS, TPS(header=m.header(ns, "map"), tracks=persons))
    bag.close()


def write_tf(path, kind):
    """The tf bag's content, times in seconds after T0 (the numbers the tf tests check by hand):

    - /tf map -> odom at 0 s (1, 0, yaw 0) and 10 s (1, 2, yaw pi/2): a moving odom frame;
    - /tf odom -> base_footprint at 0, 1, ..., 10 s: (0.5 t, 0, yaw 0);
    - /tf_static base_footprint -> base_link (0.1, 0, 0.2) and base_link -> laser (0.2, 0, 0,
      yaw pi), published once at 0 s;
    - /people (frame laser) at 5 s: person "7" at (1, 0); at 6 s one in frame camera (which has
      no transform);
    - /person_poses (PoseArray, frame base_link) at 5 s: (1, 0) and (0, 1);
    - /chatter (std_msgs/String) at 1 s;
    - /odom (nav_msgs/Odometry, frame odom) at 0, 1, ..., 10 s: base_link at (0.5 t + 0.1, 0),
      the same pose the tf chain gives in odom.
    """
    bag = Bag(path, kind)
    m, t = bag.m, bag.store.types
    bag.topic("/tf", "tf2_msgs/msg/TFMessage")
    bag.topic("/tf_static", "tf2_msgs/msg/TFMessage")
    bag.topic("/people", "people_msgs/msg/People")
    bag.topic("/person_poses", "geometry_msgs/msg/PoseArray")
    bag.topic("/chatter", "std_msgs/msg/String")
    bag.topic("/odom", "nav_msgs/msg/Odometry")
    S = 1_000_000_000
    base = T0 * S
    TF = t["tf2_msgs/msg/TFMessage"]
    bag.write(
        "/tf_static",
        base,
        TF(
            transforms=[
                m.transform(base, "base_footprint", "base_link", 0.1, 0.0, 0.2, 0.0),
                m.transform(base, "base_link", "laser", 0.2, 0.0, 0.0, math.pi),
            ]
        ),
    )
    for k in range(11):
        ns = base + k * S
        transforms = [m.transform(ns, "odom", "base_footprint", 0.5 * k, 0.0, 0.0, 0.0)]
        if k in (0, 10):
            transforms.insert(0, m.transform(ns, "map", "odom", 1.0, 0.2 * k, 0.0, math.pi / 20 * k))
        bag.write("/tf", ns + BAG_DELAY_NS, TF(transforms=transforms))
        odom = t["nav_msgs/msg/Odometry"](
            header=m.header(ns, "odom"),
            child_frame_id="base_link",
            pose=m.pose_cov(0.5 * k + 0.1, 0.0, 0.0),
            twist=m.twist_cov(),
        )
        bag.write("/odom", ns + BAG_DELAY_NS, odom)
        if k == 1:
            bag.write("/chatter", ns, t["std_msgs/msg/String"](data="hello"))
        if k in (5, 6):
            P = t["people_msgs/msg/Person"]
            person = P(
                name="7",
                position=m.point(1.0, 0.0),
                velocity=m.point(0.0, 0.0),
                reliability=1.0,
                tagnames=[],
                tags=[],
            )
            frame = "laser" if k == 5 else "camera"
            bag.write("/people", ns + BAG_DELAY_NS, t["people_msgs/msg/People"](header=m.header(ns, frame), people=[person]))
        if k == 5:
            arr = t["geometry_msgs/msg/PoseArray"](
                header=m.header(ns, "base_link"), poses=[m.pose(1.0, 0.0, 0.0), m.pose(0.0, 1.0, 0.0)]
            )
            bag.write("/person_poses", ns + BAG_DELAY_NS, arr)
    bag.close()


def main():
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else SOURCE
    out.mkdir(parents=True, exist_ok=True)
    for name in ["patrol_mcap", "patrol_db3", "patrol.bag", "patrol_lz4.bag", "patrol_bz2.bag", "tf_mcap", "tf.bag"]:
        p = out / name
        if p.is_dir():
            for f in p.iterdir():
                f.unlink()
            p.rmdir()
        elif p.exists():
            p.unlink()
    write_patrol(out / "patrol_mcap", "mcap", "spencer")
    write_patrol(out / "patrol_db3", "sqlite3", "people")
    write_patrol(out / "patrol.bag", "ros1", "people")
    write_patrol(out / "patrol_lz4.bag", "ros1", "spencer", Writer1.CompressionFormat.LZ4)
    write_patrol(out / "patrol_bz2.bag", "ros1", "spencer", Writer1.CompressionFormat.BZ2)
    write_tf(out / "tf_mcap", "mcap")
    write_tf(out / "tf.bag", "ros1")


if __name__ == "__main__":
    main()
