//! The BRT step of Algorithm 1 behind one trait: [`Brt::prepare`] at a replan (line 10), and
//! [`Brt::query`] at each control step's state (line 12: V and grad V, from which the policy
//! forms eq. 21).
//!
//! Two backends implement it: the paper's HJ grid solver ([`HjSolver`], eqs. 7, 8, 20; states of
//! dimension 2 and 3) and the grid-free exact reach value of the discretised linear model
//! ([`ExactBrt`], any dimension up to 4). The policy is generic over it
//! (`ZonoReach<D, K, B: Brt>`), so neither carries the other's buffers.

use crate::discretize::{DiscreteModel, discretize};
use crate::exact::{ExactBrt, HorizonRule};
use crate::hj::{BrtProblem, EarlyStop, GridBuffer, HjSolver, QueryError, Real, TubeMembership};
use crate::policy::{BrtBackend, PolicyError, ZonoReachSettings};
use crate::{InputBox, LinearModel, Vector};

/// What a replan hands the backend: the model linearised at x_int (continuous time), the target
/// ball around x_int, the FRT's box and the state the replan started from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrtRequest<'a, V: Vector> {
    /// The policy's settings (k, horizon factor, early stop, solver).
    pub settings: &'a ZonoReachSettings,
    /// The sampling period (s).
    pub dt: f64,
    /// x' = A x + B u + E, linearised at x_int and the last command (eqs. 13-15), or the
    /// continuous form of an identified model.
    pub model: LinearModel<V>,
    /// An identified model's discrete form: the exact backend uses it as it is
    /// (`None`: it discretises `model`, eq. 18).
    pub discrete: Option<DiscreteModel<V>>,
    /// The input box.
    pub input: InputBox,
    /// The BRT's target centre: x_int (or the goal itself once the goal is in the FRT).
    pub center: V,
    /// The target ball's radius.
    pub radius: f64,
    /// The box holding the FRT, the state and the target ball, with the margin.
    pub lo: V,
    /// Upper corner of that box.
    pub hi: V,
    /// The state at the replan (the grid's early stop watches it).
    pub state: V,
    /// The robust variant's disturbance box (lo, hi) on the state derivative: the BRT is the
    /// game with the disturbance as the opponent. `None`: nominal.
    pub disturbance: Option<(V, V)>,
}

/// V and grad V at a state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrtValue<V> {
    /// V(x).
    pub value: f64,
    /// grad V(x).
    pub grad: V,
    /// Whether x lies in the tube (V <= 0).
    pub membership: TubeMembership,
}

/// A BRT backend of the ZonoReach policy.
pub trait Brt<V: Vector> {
    /// Which backend this is (the `zonoreach.brt.backend` setting it implements).
    const BACKEND: BrtBackend;

    /// Checks the settings this backend reads, at construction.
    ///
    /// # Errors
    /// [`PolicyError::InvalidSetting`] naming the setting.
    fn check(&self, settings: &ZonoReachSettings) -> Result<(), PolicyError>;

    /// The radius of the ball around an intermediate x_int.
    fn intermediate_radius(&self, settings: &ZonoReachSettings) -> f64 {
        match Self::BACKEND {
            BrtBackend::Grid => settings.brt.intermediate_radius,
            BrtBackend::Exact => settings.brt.exact_intermediate_radius,
        }
    }

    /// Line 10: the BRT of `request`.
    ///
    /// # Errors
    /// The backend's failure as a [`PolicyError`].
    fn prepare(&mut self, request: &BrtRequest<'_, V>) -> Result<(), PolicyError>;

    /// V and grad V at `x`; `Ok(None)` where the backend has no value (outside the grid's box,
    /// or before the first replan), where the policy falls back to the FRT's input sequence.
    ///
    /// # Errors
    /// A failure of the backend at `x` (the run ends).
    fn query(&self, x: V) -> Result<Option<BrtValue<V>>, PolicyError>;
}

impl<V: Vector, S: GridBuffer<T>, T: Real> Brt<V> for HjSolver<V, S, T> {
    const BACKEND: BrtBackend = BrtBackend::Grid;

    fn check(&self, s: &ZonoReachSettings) -> Result<(), PolicyError> {
        if s.brt.precision != T::PRECISION {
            return Err(PolicyError::InvalidSetting {
                name: "brt.precision",
                allowed: "the precision of the grid solver the policy is built with",
            });
        }
        for n in self.nodes().iter().take(V::DIM) {
            if *n < s.brt.scheme.min_nodes() {
                return Err(PolicyError::InvalidSetting {
                    name: "grid",
                    allowed: "at least the scheme's stencil width of nodes per axis",
                });
            }
        }
        Ok(())
    }

    fn prepare(&mut self, r: &BrtRequest<'_, V>) -> Result<(), PolicyError> {
        let s = r.settings;
        let problem = BrtProblem {
            model: r.model,
            input: r.input,
            target_center: r.center,
            target_radius: r.radius,
            horizon: s.brt.horizon_factor * s.k as f64 * r.dt,
            lo: r.lo,
            hi: r.hi,
            periodic: [false; 3],
            disturbance: r.disturbance,
            early_stop: if s.brt.early_stop {
                Some(EarlyStop {
                    state: r.state,
                    threshold: 0.0,
                })
            } else {
                None
            },
        };
        self.solve(&problem, &s.solver())
            .map_err(PolicyError::Brt)?;
        Ok(())
    }

    fn query(&self, x: V) -> Result<Option<BrtValue<V>>, PolicyError> {
        match HjSolver::query(self, x) {
            Ok(q) => Ok(Some(BrtValue {
                value: q.value,
                grad: q.grad,
                membership: q.membership,
            })),
            Err(QueryError::OutsideBox { .. } | QueryError::NotSolved | QueryError::NonFinite) => {
                Ok(None)
            }
        }
    }
}

impl<V: Vector, const K: usize> Brt<V> for ExactBrt<V, K> {
    const BACKEND: BrtBackend = BrtBackend::Exact;

    fn check(&self, s: &ZonoReachSettings) -> Result<(), PolicyError> {
        if s.exact_steps(K).is_none() {
            return Err(PolicyError::InvalidSetting {
                name: "brt.horizon_factor",
                allowed: "round(brt.horizon_factor * k) between 1 and the compiled FRT capacity \
                          (exact backend)",
            });
        }
        Ok(())
    }

    fn prepare(&mut self, r: &BrtRequest<'_, V>) -> Result<(), PolicyError> {
        // The same model (at x_int, exact ZOH with dt), the same target ball; V and grad V are
        // evaluated at each step's state.
        let s = r.settings;
        let model = match r.discrete {
            Some(m) => m,
            None => discretize(&r.model, r.dt).map_err(PolicyError::Discretize)?,
        };
        let rule = if s.brt.early_stop {
            HorizonRule::FirstReach
        } else {
            HorizonRule::Full
        };
        let steps = s.exact_steps(K).unwrap_or(0);
        let Some((lo, hi)) = r.disturbance else {
            return ExactBrt::prepare(self, &model, r.input, r.center, r.radius, steps, rule)
                .map_err(PolicyError::Exact);
        };
        // The robust value (ARCHITECTURE.md, "The robust variant"): a disturbance on the input's
        // own channel is answered by feedback, the game of the nominal problem with the input
        // box shrunk (exact); any other box through the Pontryagin difference of the target ball
        // by the disturbance's reachable set at each step (the open-loop guarantee, an
        // over-approximation of the game's value).
        if let Some((_, v_lo, v_hi)) = crate::disturbance::matched_part(r.model.b, lo, hi) {
            let shrunk = InputBox::new(r.input.lo() + v_hi, r.input.hi() + v_lo).map_err(|_| {
                PolicyError::DisturbanceExceedsInput {
                    axis: crate::disturbance::matched_part(r.model.b, lo, hi).map_or(0, |m| m.0),
                    disturbance: 0.5 * (v_hi - v_lo),
                    input: r.input.radius(),
                }
            })?;
            return ExactBrt::prepare(self, &model, shrunk, r.center, r.radius, steps, rule)
                .map_err(PolicyError::Exact);
        }
        ExactBrt::prepare(self, &model, r.input, r.center, r.radius, steps, rule)
            .map_err(PolicyError::Exact)?;
        self.disturb(&r.model, r.dt, lo, hi)
            .map_err(PolicyError::Exact)
    }

    fn query(&self, x: V) -> Result<Option<BrtValue<V>>, PolicyError> {
        let q = ExactBrt::query(self, x).map_err(PolicyError::Exact)?;
        Ok(Some(BrtValue {
            value: q.value,
            grad: q.grad,
            membership: if q.value <= 0.0 {
                TubeMembership::InTube
            } else {
                TubeMembership::NotInTube
            },
        }))
    }
}
