//! A moving target: the centre of the target ball on a known path c(t). `Copy`, inline
//! and allocation-free: a constant velocity, or up to [`MAX_WAYPOINTS`] waypoints with times,
//! linear between them and held before the first and after the last.
//!
//! The policy (crate::policy) evaluates c at t + j dt for the FRT's steps j = 1..k (eq. 17 and
//! the per-step intermediate target of eq. 19, [`crate::frt::ForwardTube::moving_intermediate_target`])
//! and at the current time for the termination test.

use crate::Vector;

/// The most waypoints a [`TargetPath`] holds.
pub const MAX_WAYPOINTS: usize = 16;

/// Why a path is refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TargetPathError {
    /// A start, velocity, time or point is not finite.
    NonFinite,
    /// No waypoints, or more than [`MAX_WAYPOINTS`], or times and points of different lengths.
    BadLength,
    /// The waypoint times are not strictly increasing.
    NotOrdered,
}

impl core::fmt::Display for TargetPathError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::NonFinite => f.write_str("the target path has a non-finite entry"),
            Self::BadLength => write!(
                f,
                "the target path needs 1 to {MAX_WAYPOINTS} waypoints, as many times as points"
            ),
            Self::NotOrdered => f.write_str("the target path's times are not strictly increasing"),
        }
    }
}

/// The centre of the target ball as a function of time (s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TargetPath<V> {
    /// c(t) = start + velocity t (in the state space: for the double integrator the velocity
    /// component of `velocity` is 0 and the position's rate is the centre's velocity entry).
    ConstantVelocity {
        /// c(0).
        start: V,
        /// dc/dt.
        velocity: V,
    },
    /// Linear between (times[i], points[i]), held before the first and after the last.
    Waypoints {
        /// Strictly increasing times (s); entries past `len` unused.
        times: [f64; MAX_WAYPOINTS],
        /// The centres at those times; entries past `len` unused.
        points: [V; MAX_WAYPOINTS],
        /// Waypoints in use (1..=[`MAX_WAYPOINTS`]).
        len: usize,
    },
}

impl<V: Vector> TargetPath<V> {
    /// A constant-velocity path.
    ///
    /// # Errors
    /// [`TargetPathError::NonFinite`].
    pub fn constant_velocity(start: V, velocity: V) -> Result<Self, TargetPathError> {
        if !(start.is_finite() && velocity.is_finite()) {
            return Err(TargetPathError::NonFinite);
        }
        Ok(Self::ConstantVelocity { start, velocity })
    }

    /// A waypoint path from `times` and `points` (same length, 1..=[`MAX_WAYPOINTS`], times
    /// strictly increasing).
    ///
    /// # Errors
    /// A [`TargetPathError`].
    pub fn waypoints(times: &[f64], points: &[V]) -> Result<Self, TargetPathError> {
        if times.is_empty() || times.len() > MAX_WAYPOINTS || times.len() != points.len() {
            return Err(TargetPathError::BadLength);
        }
        if times.iter().any(|t| !t.is_finite()) || points.iter().any(|p| !p.is_finite()) {
            return Err(TargetPathError::NonFinite);
        }
        if times.windows(2).any(|w| w[1] <= w[0]) {
            return Err(TargetPathError::NotOrdered);
        }
        let mut t = [0.0; MAX_WAYPOINTS];
        let mut p = [V::ZERO; MAX_WAYPOINTS];
        t[..times.len()].copy_from_slice(times);
        p[..points.len()].copy_from_slice(points);
        Ok(Self::Waypoints {
            times: t,
            points: p,
            len: times.len(),
        })
    }

    /// c(t).
    #[must_use]
    pub fn center_at(&self, t: f64) -> V {
        match *self {
            Self::ConstantVelocity { start, velocity } => start + velocity * t,
            Self::Waypoints { times, points, len } => {
                let len = len.clamp(1, MAX_WAYPOINTS);
                if t <= times[0] {
                    return points[0];
                }
                for i in 1..len {
                    if t < times[i] {
                        let s = (t - times[i - 1]) / (times[i] - times[i - 1]);
                        return points[i - 1] + (points[i] - points[i - 1]) * s;
                    }
                }
                points[len - 1]
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use glam::DVec2 as V2;
    fn v(a: f64, b: f64) -> V2 {
        V2::new(a, b)
    }

    #[test]
    fn constant_velocity_and_waypoints_interpolate_and_hold() {
        let p = TargetPath::constant_velocity(v(1.0, 0.5), v(0.5, 0.0)).unwrap();
        assert_eq!(p.center_at(2.0), v(2.0, 0.5));
        let w = TargetPath::waypoints(&[0.0, 1.0, 3.0], &[v(0.0, 0.0), v(1.0, 0.0), v(1.0, 2.0)])
            .unwrap();
        assert_eq!(w.center_at(-1.0), v(0.0, 0.0));
        assert_eq!(w.center_at(0.5), v(0.5, 0.0));
        assert_eq!(w.center_at(2.0), v(1.0, 1.0));
        assert_eq!(w.center_at(9.0), v(1.0, 2.0));
    }

    #[test]
    fn bad_paths_are_refused() {
        let e = TargetPath::waypoints(&[0.0, 0.0], &[v(0.0, 0.0), v(1.0, 1.0)]);
        assert_eq!(e, Err(TargetPathError::NotOrdered));
        let e = TargetPath::waypoints(&[0.0], &[v(f64::NAN, 0.0)]);
        assert_eq!(e, Err(TargetPathError::NonFinite));
        assert_eq!(
            TargetPath::<V2>::waypoints(&[], &[]),
            Err(TargetPathError::BadLength)
        );
        assert_eq!(
            TargetPath::constant_velocity(v(0.0, 0.0), v(f64::INFINITY, 0.0)),
            Err(TargetPathError::NonFinite)
        );
    }
}
