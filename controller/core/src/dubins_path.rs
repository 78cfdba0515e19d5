//! Shortest paths of the Dubins car (eq. 25) between two poses, in closed form.
//!
//! With forward speed V and turn rate |u| <= u_max the car turns on circles of radius
//! rho = V / u_max, and the shortest path between two poses is one of six words of at most three
//! segments, each a left turn L (u = +u_max), a right turn R (u = -u_max) or a straight S (u = 0):
//! LSL, RSR, LSR, RSL, RLR, LRL (Dubins 1957; the closed forms per word as in Shkel and
//! Lumelsky, "Classification of the Dubins set", Robotics and Autonomous Systems 34, 2001).
//! [`shortest_path`] evaluates every word that exists and keeps the shortest; the minimum time
//! between the poses is its length over V. No allocation, no std: the car's time to go
//! ([`crate::Dynamics::time_to_go`]) and the controller's minimum-time reference both use it.

#[allow(unused_imports)]
use crate::math::F64Ext;
use core::f64::consts::TAU;
use glam::DVec3;

/// A Dubins word: the turn (or straight) of each of its three segments.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Word {
    /// Left, straight, left.
    Lsl,
    /// Right, straight, right.
    Rsr,
    /// Left, straight, right.
    Lsr,
    /// Right, straight, left.
    Rsl,
    /// Right, left, right.
    Rlr,
    /// Left, right, left.
    Lrl,
}

impl Word {
    /// Every word, in the order they are tried (ties go to the earlier).
    pub const ALL: [Word; 6] = [
        Word::Lsl,
        Word::Rsr,
        Word::Lsr,
        Word::Rsl,
        Word::Rlr,
        Word::Lrl,
    ];

    /// The sign of the turn of each segment: +1 left, -1 right, 0 straight.
    #[must_use]
    pub fn turns(self) -> [f64; 3] {
        match self {
            Word::Lsl => [1.0, 0.0, 1.0],
            Word::Rsr => [-1.0, 0.0, -1.0],
            Word::Lsr => [1.0, 0.0, -1.0],
            Word::Rsl => [-1.0, 0.0, 1.0],
            Word::Rlr => [-1.0, 1.0, -1.0],
            Word::Lrl => [1.0, -1.0, 1.0],
        }
    }
}

/// A Dubins path: a word and its three segment lengths in units of the turning radius (the
/// turned angle in radians for a turn).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DubinsPath {
    /// The word.
    pub word: Word,
    /// Segment lengths / rho, each >= 0.
    pub segments: [f64; 3],
    /// The turning radius rho = V / u_max (m).
    pub radius: f64,
}

impl DubinsPath {
    /// The path's length (m).
    #[must_use]
    pub fn length(&self) -> f64 {
        self.radius * self.segments.iter().sum::<f64>()
    }

    /// The pose reached from `from` along the path (exact arcs and lines).
    #[must_use]
    pub fn end_pose(&self, from: DVec3) -> DVec3 {
        let mut p = from;
        for (turn, len) in self.word.turns().into_iter().zip(self.segments) {
            p = advance(p, turn, len * self.radius, self.radius);
        }
        p
    }
}

/// `p` after `len` metres of a segment turning by `turn` (+1 left, -1 right, 0 straight) on a
/// circle of radius `rho`.
#[must_use]
pub fn advance(p: DVec3, turn: f64, len: f64, rho: f64) -> DVec3 {
    if turn == 0.0 {
        return DVec3::new(p.x + len * p.z.cos(), p.y + len * p.z.sin(), p.z);
    }
    let phi = turn * len / rho;
    let th = p.z + phi;
    DVec3::new(
        p.x + turn * rho * (th.sin() - p.z.sin()),
        p.y - turn * rho * (th.cos() - p.z.cos()),
        th,
    )
}

/// `a` mod 2 pi in [0, 2 pi), with a turn within 1e-10 rad of a full circle taken as none (a
/// full circle returns to its start, so the two differ by that much on the path's end).
fn mod2pi(a: f64) -> f64 {
    let m = a.rem_euclid(TAU);
    if m >= TAU - 1e-10 { 0.0 } else { m }
}

/// The direction (atan2(y, x)) of a CSC word's tangent, and its length; where the two circles
/// coincide (length below 1e-12) the direction is `fallback`, which makes the path one turn.
fn tangent(y: f64, x: f64, fallback: f64) -> (f64, f64) {
    let p = y.hypot(x);
    if p < 1e-12 {
        (fallback, 0.0)
    } else {
        (y.atan2(x), p)
    }
}

/// The segments (t, p, q) of `word` in the normalised frame: the start at the origin with heading
/// `alpha`, the goal at (d, 0) with heading `beta` (lengths in units of rho); `None` where the
/// word has no path.
fn word_segments(word: Word, alpha: f64, beta: f64, d: f64) -> Option<[f64; 3]> {
    let (sa, ca, sb, cb) = (alpha.sin(), alpha.cos(), beta.sin(), beta.cos());
    let cab = (alpha - beta).cos();
    match word {
        // p^2 = 2 + d^2 - 2 cos(a - b) +- 2 d (sin a - sin b) is the squared length of the
        // atan2's arguments, which gives both.
        Word::Lsl => {
            let (tmp, p) = tangent(cb - ca, d + sa - sb, alpha);
            Some([mod2pi(tmp - alpha), p, mod2pi(beta - tmp)])
        }
        Word::Rsr => {
            let (tmp, p) = tangent(ca - cb, d - sa + sb, alpha);
            Some([mod2pi(alpha - tmp), p, mod2pi(tmp - beta)])
        }
        Word::Lsr => {
            let p2 = -2.0 + d * d + 2.0 * cab + 2.0 * d * (sa + sb);
            // Tangent circles (p^2 = 0 up to rounding) are a path with no straight.
            (p2 >= -1e-12).then(|| {
                let p = p2.max(0.0).sqrt();
                let tmp = (-ca - cb).atan2(d + sa + sb) - (-2.0_f64).atan2(p);
                [mod2pi(tmp - alpha), p, mod2pi(tmp - beta)]
            })
        }
        Word::Rsl => {
            let p2 = d * d - 2.0 + 2.0 * cab - 2.0 * d * (sa + sb);
            (p2 >= -1e-12).then(|| {
                let p = p2.max(0.0).sqrt();
                let tmp = (ca + cb).atan2(d - sa - sb) - 2.0_f64.atan2(p);
                [mod2pi(alpha - tmp), p, mod2pi(beta - tmp)]
            })
        }
        Word::Rlr => {
            let c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sa - sb)) / 8.0;
            (c.abs() <= 1.0 + 1e-12).then(|| {
                let p = mod2pi(TAU - c.clamp(-1.0, 1.0).acos());
                let t = mod2pi(alpha - (ca - cb).atan2(d - sa + sb) + 0.5 * p);
                [t, p, mod2pi(alpha - beta - t + p)]
            })
        }
        Word::Lrl => {
            let c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sb - sa)) / 8.0;
            (c.abs() <= 1.0 + 1e-12).then(|| {
                let p = mod2pi(TAU - c.clamp(-1.0, 1.0).acos());
                let t = mod2pi(-alpha - (ca - cb).atan2(d + sa - sb) + 0.5 * p);
                [t, p, mod2pi(beta - alpha - t + p)]
            })
        }
    }
}

/// The path of `word` from pose `from` to pose `to` (x, y, heading) with turning radius `rho`,
/// if the word has one.
#[must_use]
pub fn word_path(word: Word, from: DVec3, to: DVec3, rho: f64) -> Option<DubinsPath> {
    let (dx, dy) = (to.x - from.x, to.y - from.y);
    let d = dx.hypot(dy) / rho;
    let theta = if d > 0.0 { dy.atan2(dx) } else { 0.0 };
    let alpha = mod2pi(from.z - theta);
    let beta = mod2pi(to.z - theta);
    word_segments(word, alpha, beta, d).map(|segments| DubinsPath {
        word,
        segments,
        radius: rho,
    })
}

/// The shortest path from pose `from` to pose `to` with turning radius `rho` > 0 (module docs).
#[must_use]
pub fn shortest_path(from: DVec3, to: DVec3, rho: f64) -> DubinsPath {
    Word::ALL
        .iter()
        .filter_map(|&w| word_path(w, from, to, rho))
        .fold(None::<DubinsPath>, |best, p| match best {
            Some(b) if b.length() <= p.length() => Some(b),
            _ => Some(p),
        })
        // LSL and RSR always exist.
        .unwrap_or(DubinsPath {
            word: Word::Lsl,
            segments: [0.0; 3],
            radius: rho,
        })
}
