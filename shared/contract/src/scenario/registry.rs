//! The concrete [`Model`]s of the systems ([`super::SYSTEMS`] declares the systems), and the
//! one place a scenario's system becomes one ([`ScenarioConfig::model`]).

use zonoreach_core::model::{
    ChainOfIntegrators4, DoubleIntegrator, DubinsCar, ModelError, Pendulum, PendulumGravity,
};

use super::{ScenarioConfig, SystemKind};

/// A system's model, concrete: what [`ScenarioConfig::model`] makes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Model {
    /// Eq. (22).
    DoubleIntegrator(DoubleIntegrator),
    /// Eq. (24), either gravity model.
    Pendulum(Pendulum),
    /// Eq. (25).
    Dubins(DubinsCar),
    /// The chain of four integrators.
    QuadIntegrator(ChainOfIntegrators4),
}

impl Model {
    /// Whether the model has a closed-form time to go (`Dynamics::time_to_go`), which the
    /// `time-to-go` target metric needs.
    #[must_use]
    pub fn has_time_to_go(&self) -> bool {
        fn has<D: zonoreach_core::Dynamics>(d: &D) -> bool {
            let x = <D::State as zonoreach_core::Vector>::ZERO;
            d.time_to_go(x, x, 1.0, f64::INFINITY).is_some()
        }
        match self {
            Self::DoubleIntegrator(d) => has(d),
            Self::Pendulum(d) => has(d),
            Self::Dubins(d) => has(d),
            Self::QuadIntegrator(d) => has(d),
        }
    }

    /// The largest |eigenvalue| of the model's Jacobian df/dx over all states (1/s): what
    /// [`MAX_RATE_DT`] and [`MAX_RATE_HORIZON`] bound. The pendulum's
    /// ([`Pendulum::fastest_rate`]); 0 for the double integrator, the Dubins car and the chain of
    /// integrators, whose Jacobians are nilpotent at every state.
    ///
    /// [`MAX_RATE_DT`]: super::MAX_RATE_DT
    /// [`MAX_RATE_HORIZON`]: super::MAX_RATE_HORIZON
    #[must_use]
    pub fn fastest_rate(&self) -> f64 {
        match self {
            Self::Pendulum(p) => p.fastest_rate(),
            Self::DoubleIntegrator(_) | Self::Dubins(_) | Self::QuadIntegrator(_) => 0.0,
        }
    }
}

/// A concrete model type recovered from a [`Model`] of its system (what builds the plant's own,
/// mismatched, model with the controller's model's type).
pub trait FromModel: Sized {
    /// `Some` if `m` is this type's system.
    fn from_model(m: Model) -> Option<Self>;
}

macro_rules! from_model {
    ($($variant:ident => $ty:ty),*) => {$(
        impl FromModel for $ty {
            fn from_model(m: Model) -> Option<Self> {
                match m {
                    Model::$variant(d) => Some(d),
                    _ => None,
                }
            }
        }
    )*};
}

from_model!(DoubleIntegrator => DoubleIntegrator, Pendulum => Pendulum, Dubins => DubinsCar,
    QuadIntegrator => ChainOfIntegrators4);

/// Runs `$body` with `$d` bound to the concrete model inside a [`Model`] (one monomorphised
/// copy per system): `with_model!(config.model()?, d => run(d, &config))`.
#[macro_export]
macro_rules! with_model {
    ($model:expr, $d:ident => $body:expr) => {
        match $model {
            $crate::scenario::Model::DoubleIntegrator($d) => $body,
            $crate::scenario::Model::Pendulum($d) => $body,
            $crate::scenario::Model::Dubins($d) => $body,
            $crate::scenario::Model::QuadIntegrator($d) => $body,
        }
    };
}

impl ScenarioConfig {
    /// The system's model with this scenario's parameters: the one place a [`SystemKind`]
    /// becomes a concrete [`zonoreach_core::Dynamics`] (run generic code on it with
    /// [`with_model!`](crate::with_model)).
    ///
    /// # Errors
    /// A [`ModelError`] for bad parameters.
    pub fn model(&self) -> Result<Model, ModelError> {
        let m = &self.model;
        Ok(match self.system {
            SystemKind::DoubleIntegrator => {
                Model::DoubleIntegrator(DoubleIntegrator::new(m.u_max)?)
            }
            SystemKind::Pendulum | SystemKind::PendulumAsPrinted => {
                Model::Pendulum(self.pendulum()?)
            }
            SystemKind::Dubins => Model::Dubins(DubinsCar::new(m.speed, m.u_max)?),
            SystemKind::QuadIntegrator => Model::QuadIntegrator(ChainOfIntegrators4::new(m.u_max)?),
        })
    }

    /// The plant's model: [`ScenarioConfig::model`] with the parameters scaled by
    /// `[plant.mismatch]` (the actuator gain is the plant's, not the model's). The same as
    /// `model()` when there is no mismatch.
    ///
    /// # Errors
    /// A [`ModelError`] for bad parameters.
    pub fn plant_model(&self) -> Result<Model, ModelError> {
        let f = &self.plant.mismatch;
        let mut scaled = self.clone();
        scaled.model.mass *= f.mass;
        scaled.model.length *= f.length;
        scaled.model.damping *= f.damping;
        scaled.model.speed *= f.speed;
        scaled.model()
    }

    /// The pendulum of this scenario (for the pendulum systems).
    ///
    /// # Errors
    /// A [`ModelError`] for bad parameters.
    pub fn pendulum(&self) -> Result<Pendulum, ModelError> {
        let g = if self.system == SystemKind::PendulumAsPrinted {
            PendulumGravity::AsPrinted
        } else {
            PendulumGravity::CentreOfMass
        };
        Pendulum::new(
            self.model.mass,
            self.model.length,
            self.model.damping,
            self.model.gravity,
            self.model.u_max,
            g,
        )
    }
}
