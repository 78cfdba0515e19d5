//! The plant simulator's library: the true nonlinear dynamics integrated with classic RK4 at dt
//! under zero-order hold of the command (the input is constant over each step), angles wrapped
//! to [-pi, pi) after every step. The in-process simulation (`zonoreach simulate`) and the plant
//! process run exactly this code.
//!
//! A plant may differ from the controller's model ([`Plant::with_uncertainty`], the scenario's
//! `[plant]` table): an additive disturbance held over each step, sensor noise on the state it
//! publishes ([`Plant::measured`]; [`Plant::state`] stays the true state), a scaled model and
//! actuator gain. Every random draw comes from one ChaCha8 generator seeded by `plant.seed`, in
//! a fixed order per step (the disturbance's components, then the noise's), so a seed fixes the
//! run bit for bit wherever the plant runs.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use zonoreach_contract::scenario::{FromModel, ScenarioConfig};
use zonoreach_contract::uncertainty::{DisturbanceOn, DisturbancePattern, NoiseKind, PlantConfig};
use zonoreach_core::integrate::{rk4_step, rk4_with};
use zonoreach_core::{Dynamics, Vector};

/// A plant: the system, its state and the simulated time.
#[derive(Debug, Clone)]
pub struct Plant<D: Dynamics> {
    dynamics: D,
    state: D::State,
    dt: f64,
    steps: u64,
    uncertainty: Option<Uncertainty<D::State>>,
}

/// The plant's departures from the model, with the generator of its draws.
#[derive(Debug, Clone)]
struct Uncertainty<V> {
    rng: ChaCha8Rng,
    on: DisturbanceOn,
    pattern: DisturbancePattern,
    /// The box on the state derivative (`on = state`); on the input, entry 0.
    lo: V,
    hi: V,
    noise: NoiseKind,
    level: V,
    gain: f64,
    target: V,
    /// The state as published: the true state plus this step's noise.
    measured: V,
    /// The disturbance applied over the last step, on the state derivative (on the input:
    /// entry 0 is the input's w).
    last_w: V,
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
                write!(f, "plant time step dt = {dt:?} must be finite and > 0")
            }
        }
    }
}

impl core::error::Error for PlantError {}

/// Why the plant of a scenario ([`Plant::for_scenario`]) could not be made.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum PlantSetupError {
    /// The plant's model refuses the scenario's parameters (scaled by `[plant.mismatch]`).
    #[error(transparent)]
    Model(#[from] zonoreach_core::ModelError),
    /// The scenario's model is of another system than the plant's type (a bug of the caller).
    #[error("internal: the plant's model is of another system")]
    OtherSystem,
    /// The plant refuses x0, dt or the `[plant]` table.
    #[error(transparent)]
    Plant(#[from] PlantError),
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
            uncertainty: None,
        })
    }

    /// A plant at `x0` whose departures from the model are `config` (the scenario's
    /// `[plant]` table, validated for this state's dimension): `dynamics` is the plant's own
    /// (mismatched) model, the disturbance is drawn and the noise added per `config`, aimed
    /// against `target` by the deterministic patterns. With a nominal `config` this is [`Plant::new`]
    /// exactly.
    ///
    /// # Errors
    /// As [`Plant::new`].
    pub fn with_uncertainty(
        dynamics: D,
        x0: D::State,
        dt: f64,
        config: &PlantConfig,
        target: D::State,
    ) -> Result<Self, PlantError> {
        let mut p = Self::new(dynamics, x0, dt)?;
        if config.is_nominal() {
            return Ok(p);
        }
        let entries = |v: &[f64]| D::State::from_fn(|i| v.get(i).copied().unwrap_or(0.0));
        let d = &config.disturbance;
        let mut u = Uncertainty {
            rng: ChaCha8Rng::seed_from_u64(config.seed),
            on: d.on,
            pattern: d.pattern,
            lo: entries(&d.lo),
            hi: entries(&d.hi),
            noise: config.noise.kind,
            level: entries(&config.noise.level),
            gain: config.mismatch.gain,
            target,
            measured: p.state,
            last_w: D::State::ZERO,
        };
        u.measured = u.measure(&p.dynamics, p.state);
        p.uncertainty = Some(u);
        Ok(p)
    }

    /// The plant of a scenario: its own model ([`ScenarioConfig::plant_model`], the
    /// `[model]` table scaled by `[plant.mismatch]`), x0, dt, and the `[plant]` table's
    /// disturbance and noise, the worst case aimed against the scenario's target.
    ///
    /// # Errors
    /// A [`PlantSetupError`] for a bad model or x0.
    pub fn for_scenario(config: &ScenarioConfig) -> Result<Self, PlantSetupError>
    where
        D: FromModel,
    {
        let model = config.plant_model()?;
        let d = D::from_model(model).ok_or(PlantSetupError::OtherSystem)?;
        let v = |x: &[f64]| D::State::from_fn(|i| x.get(i).copied().unwrap_or(0.0));
        Self::with_uncertainty(
            d,
            v(&config.x0),
            config.dt,
            &config.plant,
            v(&config.target),
        )
        .map_err(PlantSetupError::from)
    }

    /// The true state.
    #[must_use]
    pub fn state(&self) -> D::State {
        self.state
    }

    /// The state as published to the controller: the true state plus this step's sensor noise
    /// (angles wrapped); the true state when there is no noise.
    #[must_use]
    pub fn measured(&self) -> D::State {
        self.uncertainty.as_ref().map_or(self.state, |u| u.measured)
    }

    /// The disturbance applied over the last step, on the state derivative (a disturbance on
    /// the input: its value in entry 0); zero for a nominal plant.
    #[must_use]
    pub fn last_disturbance(&self) -> D::State {
        self.uncertainty
            .as_ref()
            .map_or(D::State::ZERO, |u| u.last_w)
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
        let x = match self.uncertainty.as_mut() {
            None => rk4_step(&self.dynamics, self.state, u, self.dt),
            Some(unc) => unc.step(&self.dynamics, self.state, u, self.dt),
        };
        let x = self.dynamics.wrap_state(x);
        if !x.is_finite() {
            return Err(PlantError::NonFiniteState);
        }
        self.state = x;
        self.steps += 1;
        if let Some(unc) = self.uncertainty.as_mut() {
            unc.measured = unc.measure(&self.dynamics, x);
        }
        Ok(x)
    }
}

impl<V: Vector> Uncertainty<V> {
    /// One RK4 step of the disturbed, mismatched plant (the disturbance drawn first and held
    /// over the step).
    fn step<D: Dynamics<State = V>>(&mut self, d: &D, x: V, u: f64, dt: f64) -> V {
        let u = self.gain * u;
        let mut e = x - self.target;
        for &i in d.angle_axes() {
            e[i] = zonoreach_core::model::wrap_angle(e[i]);
        }
        match self.on {
            DisturbanceOn::None => rk4_step(d, x, u, dt),
            DisturbanceOn::State => {
                let b = d.jacobians(x, u).1;
                let w = V::from_fn(|i| match self.pattern {
                    DisturbancePattern::Uniform => {
                        let t: f64 = self.rng.random();
                        self.lo[i] + (self.hi[i] - self.lo[i]) * t
                    }
                    DisturbancePattern::AgainstCommand if b[i] * u != 0.0 => {
                        if b[i] * u > 0.0 {
                            self.lo[i]
                        } else {
                            self.hi[i]
                        }
                    }
                    DisturbancePattern::AwayFromTarget | DisturbancePattern::AgainstCommand => {
                        if e[i] >= 0.0 { self.hi[i] } else { self.lo[i] }
                    }
                });
                self.last_w = w;
                rk4_with(|x| d.f(x, u) + w, x, dt)
            }
            DisturbanceOn::Input => {
                let away = |x: V| {
                    if e.dot(d.jacobians(x, u).1) >= 0.0 {
                        self.hi[0]
                    } else {
                        self.lo[0]
                    }
                };
                let w = match self.pattern {
                    DisturbancePattern::Uniform => {
                        let t: f64 = self.rng.random();
                        self.lo[0] + (self.hi[0] - self.lo[0]) * t
                    }
                    DisturbancePattern::AgainstCommand if u > 0.0 => self.lo[0],
                    DisturbancePattern::AgainstCommand if u < 0.0 => self.hi[0],
                    DisturbancePattern::AwayFromTarget | DisturbancePattern::AgainstCommand => {
                        away(x)
                    }
                };
                self.last_w = V::from_fn(|i| if i == 0 { w } else { 0.0 });
                rk4_step(d, x, u + w, dt)
            }
        }
    }

    /// The published state for true state `x`: noise drawn per component, angles wrapped.
    fn measure<D: Dynamics<State = V>>(&mut self, d: &D, x: V) -> V {
        let noise = match self.noise {
            NoiseKind::None => return x,
            NoiseKind::Uniform => V::from_fn(|i| {
                let t: f64 = self.rng.random();
                self.level[i] * (2.0 * t - 1.0)
            }),
            NoiseKind::Gaussian => V::from_fn(|i| {
                let z: f64 = self.rng.sample(StandardNormal);
                self.level[i] * z
            }),
        };
        d.wrap_state(x + noise)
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

    fn config(set: &[&str]) -> PlantConfig {
        let set: Vec<String> = set.iter().map(|s| (*s).to_string()).collect();
        zonoreach_contract::scenario::ScenarioConfig::load("double-integrator", None, &set)
            .unwrap()
            .plant
    }

    #[test]
    fn a_nominal_plant_table_is_the_plant_itself() {
        let c = config(&[]);
        let d = DoubleIntegrator::default();
        let mut a = Plant::new(d, DVec2::new(0.5, 0.25), 0.01).unwrap();
        let mut b =
            Plant::with_uncertainty(d, DVec2::new(0.5, 0.25), 0.01, &c, DVec2::ZERO).unwrap();
        for i in 0..100 {
            let u = if i % 7 < 3 { 1.0 } else { -1.0 };
            assert_eq!(a.step(u).unwrap(), b.step(u).unwrap());
            assert_eq!(b.measured(), b.state());
        }
    }

    #[test]
    fn draws_stay_in_their_sets_and_a_seed_fixes_the_run() {
        let set = [
            "plant.disturbance.on=state",
            "plant.disturbance.lo=[-0.01,-0.1]",
            "plant.disturbance.hi=[0.02,0.1]",
            "plant.noise.kind=uniform",
            "plant.noise.level=[0.003,0.004]",
            "plant.seed=9",
        ];
        let run = |set: &[&str]| {
            let c = config(set);
            let mut p = Plant::with_uncertainty(
                DoubleIntegrator::default(),
                DVec2::new(0.5, 0.25),
                0.01,
                &c,
                DVec2::ZERO,
            )
            .unwrap();
            let mut out = Vec::new();
            for _ in 0..200 {
                p.step(-0.5).unwrap();
                let w = p.last_disturbance();
                assert!(
                    (-0.01..=0.02).contains(&w.x) && (-0.1..=0.1).contains(&w.y),
                    "{w:?}"
                );
                let e = p.measured() - p.state();
                assert!(e.x.abs() <= 0.003 && e.y.abs() <= 0.004, "{e:?}");
                out.push((p.state(), p.measured()));
            }
            out
        };
        let a = run(&set);
        assert_eq!(a, run(&set), "one seed, one run");
        let mut other = set;
        other[5] = "plant.seed=10";
        assert_ne!(a, run(&other), "another seed, other draws");
        // The draws are not all at a corner or the centre.
        assert!(a.windows(2).any(|w| w[0].1 - w[0].0 != w[1].1 - w[1].0));
    }

    #[test]
    fn the_deterministic_patterns_pick_their_corners() {
        let c = config(&[
            "plant.disturbance.on=input",
            "plant.disturbance.lo=[-0.2]",
            "plant.disturbance.hi=[0.2]",
            "plant.disturbance.pattern=away-from-target",
        ]);
        // Moving away (v > 0 at x > 0): the disturbance pushes along the velocity, +0.2.
        let mut p = Plant::with_uncertainty(
            DoubleIntegrator::default(),
            DVec2::new(0.5, 0.25),
            0.01,
            &c,
            DVec2::ZERO,
        )
        .unwrap();
        p.step(0.0).unwrap();
        assert_eq!(p.last_disturbance().x, 0.2);
        // The exact double integrator under u + w = 0.2 over one step.
        let want = DVec2::new(0.5 + 0.25 * 0.01 + 0.1 * 1e-4, 0.25 + 0.002);
        assert!((p.state() - want).length() < 1e-15, "{:?}", p.state());
        // Against the command: opposes the input's sign, on the input and on the state's
        // driven component; away from the target elsewhere and at u = 0.
        for on in ["input", "state"] {
            let (lo, hi) = if on == "input" {
                ("[-0.2]", "[0.3]")
            } else {
                ("[-0.01,-0.2]", "[0.02,0.3]")
            };
            let c = config(&[
                &format!("plant.disturbance.on={on}"),
                &format!("plant.disturbance.lo={lo}"),
                &format!("plant.disturbance.hi={hi}"),
                "plant.disturbance.pattern=against-command",
            ]);
            let mut p = Plant::with_uncertainty(
                DoubleIntegrator::default(),
                DVec2::new(0.5, -0.25),
                0.01,
                &c,
                DVec2::ZERO,
            )
            .unwrap();
            let w = |p: &Plant<DoubleIntegrator>| {
                let w = p.last_disturbance();
                if on == "input" { w.x } else { w.y }
            };
            p.step(1.0).unwrap();
            assert_eq!(w(&p), -0.2, "{on}: against u > 0");
            p.step(-1.0).unwrap();
            assert_eq!(w(&p), 0.3, "{on}: against u < 0");
            if on == "state" {
                // The position component, undriven: away from the target (x > 0: hi).
                assert_eq!(p.last_disturbance().x, 0.02);
            }
        }
        // The actuator gain scales the command before the disturbance is added.
        let g = config(&["plant.mismatch.gain=0.5"]);
        let mut q = Plant::with_uncertainty(
            DoubleIntegrator::default(),
            DVec2::ZERO,
            0.1,
            &g,
            DVec2::ZERO,
        )
        .unwrap();
        q.step(1.0).unwrap();
        assert!((q.state().y - 0.05).abs() < 1e-15);
    }
}
