//! The plant simulator's library: the true nonlinear dynamics integrated with classic RK4 at dt
//! under zero-order hold of the command (the input is constant over each step), angles wrapped
//! to [-pi, pi) after every step. The in-process simulation (`zonoreach simulate`) and the plant
//! process run exactly this code.

use zonoreach_core::{Dynamics, Vector};

/// A plant: the system, its state and the simulated time.
#[derive(Debug, Clone)]
pub struct Plant<D: Dynamics> {
    dynamics: D,
    state: D::State,
    dt: f64,
    steps: u64,
}

/// Why a plant step was refused.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlantError {
    /// The command is NaN or infinite.
    NonFiniteCommand,
    /// The integration produced a non-finite state (the dynamics blew up).
    NonFiniteState,
    /// dt is not a finite number > 0.
    InvalidTimeStep {
        /// The value given.
        dt: f64,
    },
}

impl core::fmt::Display for PlantError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::NonFiniteCommand => {
                write!(f, "the command is not finite; the plant holds its state")
            }
            Self::NonFiniteState => write!(f, "integration produced a non-finite state"),
            Self::InvalidTimeStep { dt } => {
                write!(f, "plant time step dt = {dt} must be finite and > 0")
            }
        }
    }
}

impl core::error::Error for PlantError {}

/// One classic RK4 step of x' = f(x, u) with u held constant over [0, dt].
#[inline]
#[must_use]
pub fn rk4_step<D: Dynamics>(d: &D, x: D::State, u: f64, dt: f64) -> D::State {
    let k1 = d.f(x, u);
    let k2 = d.f(x + k1 * (0.5 * dt), u);
    let k3 = d.f(x + k2 * (0.5 * dt), u);
    let k4 = d.f(x + k3 * dt, u);
    x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0)
}

impl<D: Dynamics> Plant<D> {
    /// A plant at `x0` (wrapped) with step `dt`.
    ///
    /// # Errors
    /// [`PlantError::InvalidTimeStep`] or [`PlantError::NonFiniteState`] for a bad x0.
    pub fn new(dynamics: D, x0: D::State, dt: f64) -> Result<Self, PlantError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(PlantError::InvalidTimeStep { dt });
        }
        if !x0.is_finite() {
            return Err(PlantError::NonFiniteState);
        }
        let state = dynamics.wrap_state(x0);
        Ok(Self {
            dynamics,
            state,
            dt,
            steps: 0,
        })
    }

    /// The current state.
    #[must_use]
    pub fn state(&self) -> D::State {
        self.state
    }

    /// Simulated time: steps * dt (s).
    #[must_use]
    pub fn time(&self) -> f64 {
        self.steps as f64 * self.dt
    }

    /// The integration step (s).
    #[must_use]
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Steps taken.
    #[must_use]
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The system.
    #[must_use]
    pub fn dynamics(&self) -> &D {
        &self.dynamics
    }

    /// Advances one step under the (clamped-to-U) command `u`; returns the new state.
    ///
    /// # Errors
    /// [`PlantError::NonFiniteCommand`] (the state is unchanged) or
    /// [`PlantError::NonFiniteState`].
    pub fn step(&mut self, u: f64) -> Result<D::State, PlantError> {
        if !u.is_finite() {
            return Err(PlantError::NonFiniteCommand);
        }
        let b = self.dynamics.input_box();
        let u = u.clamp(b.lo(), b.hi());
        let x = self
            .dynamics
            .wrap_state(rk4_step(&self.dynamics, self.state, u, self.dt));
        if !x.is_finite() {
            return Err(PlantError::NonFiniteState);
        }
        self.state = x;
        self.steps += 1;
        Ok(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{DVec2, DVec3};
    use zonoreach_core::{DoubleIntegrator, DubinsCar, Pendulum, PendulumGravity};

    #[test]
    fn double_integrator_is_exact_under_zoh() {
        // RK4 is exact for polynomials of degree <= 4: x(t) = x0 + v t + u t^2 / 2.
        let mut p = Plant::new(DoubleIntegrator::default(), DVec2::new(0.5, 0.25), 0.01).unwrap();
        for _ in 0..100 {
            p.step(-1.0).unwrap();
        }
        let t = 1.0;
        let want = DVec2::new(0.5 + 0.25 * t - t * t / 2.0, 0.25 - t);
        assert!((p.state() - want).length() < 1e-12, "{:?}", p.state());
        assert!((p.time() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn dubins_circle_closes_and_heading_wraps() {
        // u = 1, V = 1: a unit circle of period 2 pi.
        let dt = 2.0 * core::f64::consts::PI / 1000.0;
        let mut p = Plant::new(DubinsCar::default(), DVec3::ZERO, dt).unwrap();
        for _ in 0..1000 {
            let x = p.step(1.0).unwrap();
            assert!((-core::f64::consts::PI..core::f64::consts::PI).contains(&x.z));
        }
        assert!(p.state().truncate().length() < 1e-9, "{:?}", p.state());
    }

    #[test]
    fn pendulum_energy_is_conserved_without_damping_or_input() {
        let d = Pendulum::new(1.0, 1.0, 0.0, 9.81, 2.0, PendulumGravity::CentreOfMass).unwrap();
        let energy =
            |x: DVec2| 0.5 * d.inertia() * x.y * x.y - d.gravity_torque() * (1.0 - x.x.cos());
        let mut p = Plant::new(d, DVec2::new(0.3, 0.0), 0.001).unwrap();
        let e0 = energy(p.state());
        for _ in 0..2000 {
            p.step(0.0).unwrap();
        }
        assert!((energy(p.state()) - e0).abs() < 1e-9);
    }

    #[test]
    fn commands_are_clamped_and_bad_ones_refused() {
        let mut p = Plant::new(DoubleIntegrator::default(), DVec2::ZERO, 0.1).unwrap();
        p.step(5.0).unwrap();
        assert!((p.state().y - 0.1).abs() < 1e-15, "clamped to u_max = 1");
        assert_eq!(p.step(f64::NAN), Err(PlantError::NonFiniteCommand));
        assert_eq!(p.steps(), 1);
        assert!(Plant::new(DoubleIntegrator::default(), DVec2::ZERO, 0.0).is_err());
    }
}
