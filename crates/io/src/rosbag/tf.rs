//! Rigid transforms and a tf buffer: the transforms of `/tf` and `/tf_static` over time, and
//! lookups between frames at a time stamp, composed along the tf tree.
//!
//! - A link `parent → child` holds the child frame's pose in the parent frame. Each child has
//!   one parent (tf's tree); a transform naming a second parent for a child is not used and is
//!   counted ([`TfBuffer::conflicts`]).
//! - A static link (from `/tf_static`, or any topic whose name ends in `tf_static`) holds at
//!   every time. A dynamic link is interpolated between the two stamps around the requested
//!   time: linearly in translation, and by spherical linear interpolation in rotation (for a
//!   rotation about z only, which is a robot's, that is linear interpolation of the yaw along the
//!   shorter way round). At a time before its first stamp or after its last, a dynamic link
//!   takes the nearest stamp's value when that stamp is at most [`TOLERANCE_NS`] away, and
//!   otherwise the lookup fails (tf2 refuses to extrapolate at all; the tolerance covers a
//!   message stamped just after the last transform).
//! - `lookup(target, source, t)` composes the links from `source` up to the nearest common
//!   ancestor and down to `target`, and gives the pose of `source` in `target`.

use std::collections::BTreeMap;

/// How far (nanoseconds) before the first or after the last stamp of a dynamic link a lookup
/// still takes the nearest value: 100 ms.
pub const TOLERANCE_NS: i64 = 100_000_000;

/// A rigid transform: a rotation (unit quaternion `[x, y, z, w]`) then a translation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transform {
    t: [f64; 3],
    q: [f64; 4],
}

impl Transform {
    /// The identity.
    pub const IDENTITY: Self = Self {
        t: [0.0; 3],
        q: [0.0, 0.0, 0.0, 1.0],
    };

    /// A transform from a translation and a quaternion `[x, y, z, w]` (normalised; a zero or
    /// non-finite quaternion is taken as no rotation).
    pub fn new(t: [f64; 3], q: [f64; 4]) -> Self {
        let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
        let q = if n.is_finite() && n > 1e-12 {
            [q[0] / n, q[1] / n, q[2] / n, q[3] / n]
        } else {
            [0.0, 0.0, 0.0, 1.0]
        };
        Self { t, q }
    }

    /// A planar transform: `(x, y)` and a yaw about z.
    pub fn planar(x: f64, y: f64, yaw: f64) -> Self {
        let (s, c) = (yaw / 2.0).sin_cos();
        Self::new([x, y, 0.0], [0.0, 0.0, s, c])
    }

    /// The translation.
    pub fn translation(&self) -> [f64; 3] {
        self.t
    }

    /// The yaw (rotation about z, radians in (−π, π]) of the rotation.
    pub fn yaw(&self) -> f64 {
        let [x, y, z, w] = self.q;
        (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
    }

    /// Rotates a vector.
    fn rotate(&self, v: [f64; 3]) -> [f64; 3] {
        let [qx, qy, qz, qw] = self.q;
        // v + 2 q × (q × v + w v)
        let u = [qx, qy, qz];
        let cross = |a: [f64; 3], b: [f64; 3]| {
            [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        };
        let c1 = cross(u, v);
        let c1 = [c1[0] + qw * v[0], c1[1] + qw * v[1], c1[2] + qw * v[2]];
        let c2 = cross(u, c1);
        [v[0] + 2.0 * c2[0], v[1] + 2.0 * c2[1], v[2] + 2.0 * c2[2]]
    }

    /// A point of this transform's child frame in its parent frame.
    pub fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        let r = self.rotate(p);
        [r[0] + self.t[0], r[1] + self.t[1], r[2] + self.t[2]]
    }

    /// `self ∘ other`: with `self` = parent←a and `other` = a←child, parent←child.
    #[must_use]
    pub fn then(&self, other: &Self) -> Self {
        let [ax, ay, az, aw] = self.q;
        let [bx, by, bz, bw] = other.q;
        let q = [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ];
        Self::new(self.apply(other.t), q)
    }

    /// The inverse transform.
    #[must_use]
    pub fn inverse(&self) -> Self {
        let [x, y, z, w] = self.q;
        let inv = Self {
            t: [0.0; 3],
            q: [-x, -y, -z, w],
        };
        let t = inv.rotate(self.t);
        Self {
            t: [-t[0], -t[1], -t[2]],
            q: inv.q,
        }
    }

    /// The transform a fraction `s` (0–1) of the way from `self` to `other`: translation
    /// linearly, rotation by slerp along the shorter arc.
    #[must_use]
    pub fn lerp(&self, other: &Self, s: f64) -> Self {
        let t = [0, 1, 2].map(|k| self.t[k] + (other.t[k] - self.t[k]) * s);
        let mut b = other.q;
        let mut dot: f64 = (0..4).map(|k| self.q[k] * b[k]).sum();
        if dot < 0.0 {
            b = b.map(|v| -v);
            dot = -dot;
        }
        let q = if dot > 0.9995 {
            [0, 1, 2, 3].map(|k| self.q[k] + (b[k] - self.q[k]) * s)
        } else {
            let theta = dot.clamp(-1.0, 1.0).acos();
            let (wa, wb) = (
                ((1.0 - s) * theta).sin() / theta.sin(),
                (s * theta).sin() / theta.sin(),
            );
            [0, 1, 2, 3].map(|k| wa * self.q[k] + wb * b[k])
        };
        Self::new(t, q)
    }
}

#[derive(Debug, Default)]
struct Link {
    parent: String,
    fixed: Option<Transform>,
    samples: Vec<(i64, Transform)>,
}

/// Why a lookup failed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TfError {
    /// The frames are not connected in the tf tree.
    NoPath {
        /// The frame looked up.
        source: String,
        /// The frame it was wanted in.
        target: String,
    },
    /// A dynamic link has no transform near the time.
    OutOfRange {
        /// The link's parent frame.
        parent: String,
        /// The link's child frame.
        child: String,
    },
}

impl std::fmt::Display for TfError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::NoPath { source, target } => {
                write!(f, "no transform from '{source}' to '{target}'")
            }
            Self::OutOfRange { parent, child } => write!(
                f,
                "the tf link '{parent}' → '{child}' has no transform within {} ms of the stamp",
                TOLERANCE_NS / 1_000_000
            ),
        }
    }
}

/// The transforms of a bag.
#[derive(Debug, Default)]
pub struct TfBuffer {
    links: BTreeMap<String, Link>,
    conflicts: u64,
}

impl TfBuffer {
    /// An empty buffer.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds `child`'s pose in `parent` at `stamp_ns` (static: at all times).
    pub fn insert(
        &mut self,
        parent: &str,
        child: &str,
        stamp_ns: i64,
        transform: Transform,
        is_static: bool,
    ) {
        if parent == child || parent.is_empty() || child.is_empty() {
            self.conflicts += 1;
            return;
        }
        let link = self.links.entry(child.to_string()).or_insert_with(|| Link {
            parent: parent.to_string(),
            ..Link::default()
        });
        if link.parent != parent {
            self.conflicts += 1;
            return;
        }
        if is_static {
            link.fixed = Some(transform);
        } else {
            link.samples.push((stamp_ns, transform));
        }
    }

    /// Sorts the samples by stamp (call once after the last [`TfBuffer::insert`]).
    pub fn finish(&mut self) {
        for link in self.links.values_mut() {
            // Stable: of equal stamps, the first received comes first.
            link.samples.sort_by_key(|s| s.0);
        }
    }

    /// Transforms not used: a second parent for a child, a frame its own parent, or an empty
    /// frame name.
    pub fn conflicts(&self) -> u64 {
        self.conflicts
    }

    /// Whether the frame appears in the tree.
    pub fn has_frame(&self, frame: &str) -> bool {
        self.links.contains_key(frame) || self.links.values().any(|l| l.parent == frame)
    }

    /// Every frame, sorted.
    pub fn frames(&self) -> Vec<String> {
        let mut v: Vec<String> = self
            .links
            .iter()
            .flat_map(|(c, l)| [c.clone(), l.parent.clone()])
            .collect();
        v.sort();
        v.dedup();
        v
    }

    /// The frames from `frame` up to its root, `frame` first.
    fn chain(&self, frame: &str) -> Vec<String> {
        let mut out = vec![frame.to_string()];
        let mut cur = frame;
        while let Some(link) = self.links.get(cur) {
            if out.contains(&link.parent) || out.len() > self.links.len() {
                break; // a loop: tf forbids it, a corrupt bag may have one
            }
            out.push(link.parent.clone());
            cur = &link.parent;
        }
        out
    }

    /// The stamps of the dynamic links between `frame` and `target` (sorted, deduplicated).
    pub fn stamps_between(&self, frame: &str, target: &str) -> Vec<i64> {
        let (a, b) = (self.chain(frame), self.chain(target));
        let mut v = Vec::new();
        for f in a.iter().chain(b.iter()) {
            if let Some(l) = self.links.get(f)
                && l.fixed.is_none()
            {
                v.extend(l.samples.iter().map(|s| s.0));
            }
        }
        v.sort_unstable();
        v.dedup();
        v
    }

    fn link_at(&self, child: &str, t: i64) -> Result<Transform, TfError> {
        let Some(link) = self.links.get(child) else {
            return Ok(Transform::IDENTITY);
        };
        if let Some(f) = link.fixed {
            return Ok(f);
        }
        let s = &link.samples;
        let out = || TfError::OutOfRange {
            parent: link.parent.clone(),
            child: child.to_string(),
        };
        let k = s.partition_point(|x| x.0 <= t);
        // s[k-1].0 <= t < s[k].0
        match (k.checked_sub(1).and_then(|i| s.get(i)), s.get(k)) {
            (Some(a), _) if a.0 == t => Ok(a.1),
            (Some(a), Some(b)) => {
                let f = (t - a.0) as f64 / (b.0 - a.0) as f64;
                Ok(a.1.lerp(&b.1, f))
            }
            (Some(a), None) if t - a.0 <= TOLERANCE_NS => Ok(a.1),
            (None, Some(b)) if b.0 - t <= TOLERANCE_NS => Ok(b.1),
            _ => Err(out()),
        }
    }

    /// The pose of `source` in `target` at `t_ns` (a point of `source` mapped by the result is
    /// in `target`).
    ///
    /// # Errors
    /// [`TfError`] when the frames are not connected or a link has no transform near `t_ns`.
    pub fn lookup(&self, target: &str, source: &str, t_ns: i64) -> Result<Transform, TfError> {
        if target == source {
            return Ok(Transform::IDENTITY);
        }
        let (a, b) = (self.chain(source), self.chain(target));
        let Some(common) = a.iter().position(|f| b.contains(f)) else {
            return Err(TfError::NoPath {
                source: source.to_string(),
                target: target.to_string(),
            });
        };
        let root = &a[common];
        let up = |chain: &[String]| -> Result<Transform, TfError> {
            // root ← chain[0]
            let mut acc = Transform::IDENTITY;
            for f in chain.iter().take_while(|f| *f != root) {
                acc = self.link_at(f, t_ns)?.then(&acc);
            }
            Ok(acc)
        };
        let root_source = up(&a)?;
        let root_target = up(&b)?;
        Ok(root_target.inverse().then(&root_source))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        (0..3).all(|k| (a[k] - b[k]).abs() < 1e-9)
    }

    #[test]
    fn compose_invert_and_interpolate() {
        let a = Transform::planar(1.0, 2.0, std::f64::consts::FRAC_PI_2);
        let b = Transform::planar(3.0, 0.0, 0.0);
        // b's origin in a's parent: rotate (3, 0) by 90° → (0, 3), plus (1, 2).
        assert!(close(a.then(&b).translation(), [1.0, 5.0, 0.0]));
        assert!(close(a.inverse().then(&a).translation(), [0.0; 3]));
        let m = Transform::planar(0.0, 0.0, 0.0).lerp(&a, 0.5);
        assert!(close(m.translation(), [0.5, 1.0, 0.0]));
        assert!((m.yaw() - std::f64::consts::FRAC_PI_4).abs() < 1e-12);
        // the shorter way round: 170° → −170° passes 180°
        let p = Transform::planar(0.0, 0.0, 170f64.to_radians());
        let q = Transform::planar(0.0, 0.0, -170f64.to_radians());
        assert!((p.lerp(&q, 0.5).yaw().abs() - std::f64::consts::PI).abs() < 1e-9);
    }

    #[test]
    fn lookups_along_the_tree() {
        let mut tf = TfBuffer::new();
        tf.insert("map", "odom", 0, Transform::planar(1.0, 0.0, 0.0), false);
        tf.insert("map", "odom", 10, Transform::planar(3.0, 0.0, 0.0), false);
        tf.insert("odom", "base", 0, Transform::planar(0.0, 1.0, 0.0), true);
        tf.insert("other", "base", 0, Transform::IDENTITY, true);
        tf.finish();
        assert_eq!(tf.conflicts(), 1);
        let p = tf.lookup("map", "base", 5).unwrap();
        assert!(close(p.translation(), [2.0, 1.0, 0.0]));
        let q = tf.lookup("base", "map", 5).unwrap();
        assert!(close(q.translation(), [-2.0, -1.0, 0.0]));
        assert!(matches!(
            tf.lookup("map", "laser", 5),
            Err(TfError::NoPath { .. })
        ));
        assert!(matches!(
            tf.lookup("map", "base", 10 + TOLERANCE_NS + 1),
            Err(TfError::OutOfRange { .. })
        ));
        assert!(tf.lookup("map", "base", 10 + TOLERANCE_NS).is_ok());
        assert_eq!(tf.stamps_between("base", "map"), vec![0, 10]);
    }
}
