//! The truth's flows resolved for sampling: arrival-rate profiles as linear pieces, origins and
//! destinations by index, and the weighted choice of a destination.

use crate::world::truth::{Dwell, Flow, Truth};

/// A linear piece of a profile, in rates per second.
#[derive(Debug, Clone, Copy)]
pub(super) struct Piece {
    pub(super) s0: f64,
    pub(super) len: f64,
    pub(super) r0: f64,
    pub(super) r1: f64,
    pub(super) cum0: f64,
}

impl Piece {
    pub(super) fn area(&self) -> f64 {
        0.5 * (self.r0 + self.r1) * self.len
    }

    /// The time `x` into the piece at which the cumulative intensity reaches `a`.
    pub(super) fn invert(&self, a: f64) -> f64 {
        let k = (self.r1 - self.r0) / self.len;
        let disc = (self.r0 * self.r0 + 2.0 * k * a).max(0.0);
        let den = self.r0 + disc.sqrt();
        let x = if den > 0.0 { 2.0 * a / den } else { 0.0 };
        x.clamp(0.0, self.len)
    }
}

#[derive(Debug, Clone)]
pub(super) struct ResolvedFlow {
    pub(super) pieces: Vec<Piece>,
    pub(super) total: f64,
    pub(super) origins: Vec<usize>,
    pub(super) origin_cum: Vec<f64>,
    pub(super) destinations: Vec<(usize, f64)>,
    pub(super) stay: Option<(usize, Dwell)>,
    pub(super) return_to_origin: f64,
}

pub(super) fn resolve_flow(truth: &Truth, f: &Flow) -> ResolvedFlow {
    let endpoint = |name: &str| {
        truth
            .endpoints
            .iter()
            .position(|e| e.name == name)
            .expect("validated")
    };
    let mut pieces = Vec::new();
    let mut cum = 0.0;
    for w in f.profile.windows(2) {
        let len = w[1].at - w[0].at;
        if len <= 0.0 {
            continue;
        }
        let p = Piece {
            s0: w[0].at,
            len,
            r0: w[0].per_hour / 3600.0,
            r1: w[1].per_hour / 3600.0,
            cum0: cum,
        };
        cum += p.area();
        pieces.push(p);
    }
    let mut origin_cum = Vec::new();
    let mut acc = 0.0;
    for o in &f.origins {
        acc += o.weight;
        origin_cum.push(acc);
    }
    ResolvedFlow {
        pieces,
        total: cum,
        origins: f.origins.iter().map(|o| endpoint(&o.endpoint)).collect(),
        origin_cum,
        destinations: f
            .destinations
            .iter()
            .map(|d| (endpoint(&d.endpoint), d.weight))
            .collect(),
        stay: f.stay.as_ref().map(|s| {
            let area = truth
                .areas
                .iter()
                .position(|a| a.name == s.area)
                .expect("validated");
            (area, s.dwell.clone())
        }),
        return_to_origin: f.return_to_origin,
    }
}

/// A destination drawn by weight, optionally never `origin`; `None` when nothing is left.
pub(super) fn pick_destination(
    list: &[(usize, f64)],
    origin: usize,
    exclude: bool,
    u: f64,
) -> Option<usize> {
    let ok = |d: usize| !(exclude && d == origin);
    let total: f64 = list.iter().filter(|(d, _)| ok(*d)).map(|(_, w)| w).sum();
    if total <= 0.0 {
        return None;
    }
    let target = u * total;
    let mut acc = 0.0;
    let mut last = None;
    for &(d, w) in list.iter().filter(|(d, _)| ok(*d)) {
        acc += w;
        last = Some(d);
        if target < acc {
            return Some(d);
        }
    }
    last
}
