//! The integrator the plant simulator and the model-based baselines share: one classic
//! fourth-order Runge-Kutta step under zero-order hold of the input (the input is constant over
//! the step). The plant process, the in-process simulation, NMPC's prediction and the
//! minimum-time search all step the true dynamics with exactly this code, so a model that equals
//! the plant predicts it up to the plant's own rounding.

use crate::{Dynamics, Vector};

/// One classic RK4 step of x' = f(x, u) with u held constant over [0, dt].
///
/// ```
/// use glam::DVec2;
/// use zonoreach_core::{DoubleIntegrator, rk4_step};
///
/// // The double integrator under a held input is a quadratic in t, which RK4 integrates
/// // exactly: x1 + x2 dt + u dt^2 / 2, x2 + u dt.
/// let (x, u, dt) = (DVec2::new(0.5, 0.25), -1.0, 0.1);
/// let y = rk4_step(&DoubleIntegrator::default(), x, u, dt);
/// assert!((y - DVec2::new(0.52, 0.15)).abs().max_element() < 1e-15);
/// ```
#[inline]
#[must_use]
pub fn rk4_step<D: Dynamics>(d: &D, x: D::State, u: f64, dt: f64) -> D::State {
    rk4_with(|x| d.f(x, u), x, dt)
}

/// One classic RK4 step of the autonomous x' = f(x) over [0, dt] (a disturbed plant adds its
/// held disturbance inside `f`).
#[inline]
#[must_use]
pub fn rk4_with<V: Vector>(f: impl Fn(V) -> V, x: V, dt: f64) -> V {
    let k1 = f(x);
    let k2 = f(x + k1 * (0.5 * dt));
    let k3 = f(x + k2 * (0.5 * dt));
    let k4 = f(x + k3 * dt);
    x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::DoubleIntegrator;
    use glam::DVec2;

    /// The double integrator under a held input is a quadratic in t, which RK4 integrates
    /// exactly: x1(dt) = x1 + x2 dt + u dt^2 / 2, x2(dt) = x2 + u dt (1e-15 relative).
    #[test]
    fn double_integrator_step_is_exact() {
        let d = DoubleIntegrator::new(1.0).unwrap();
        let (x, u, dt) = (DVec2::new(0.3, -0.7), 0.9, 0.01);
        let y = rk4_step(&d, x, u, dt);
        let want = DVec2::new(x.x + x.y * dt + 0.5 * u * dt * dt, x.y + u * dt);
        assert!((y - want).abs().max_element() < 1e-15, "{y} vs {want}");
    }

    /// x' = -x: one step is the degree-4 Taylor polynomial of e^-dt.
    #[test]
    fn linear_decay_is_the_taylor_polynomial() {
        let dt = 0.1_f64;
        let y = rk4_with(|x: DVec2| -x, DVec2::new(1.0, 2.0), dt);
        let p = 1.0 - dt + dt * dt / 2.0 - dt.powi(3) / 6.0 + dt.powi(4) / 24.0;
        assert!((y.x - p).abs() < 1e-15 && (y.y - 2.0 * p).abs() < 1e-15);
    }
}
