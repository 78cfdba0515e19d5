//! System models: the true nonlinear dynamics x' = f(x, u) (eq. 1), their Jacobians, and the local
//! affine model of eqs. (13)–(15) that the controller plans with.
//!
//! All systems here have a single input (m = 1), so B is a vector and the input set U of eq. (2) is
//! an interval, [`InputBox`].

use crate::linalg::{Matrix, Vector};
#[cfg(not(feature = "std"))]
use crate::math::F64Ext as _;
use core::f64::consts::{PI, TAU};
use core::fmt;
use glam::{DMat2, DMat3, DMat4, DVec2, DVec3, DVec4};

/// A typed error for an invalid model parameter, state or input set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ModelError {
    /// A parameter, state or input that must be finite is NaN or infinite.
    NonFinite {
        /// Which value.
        what: &'static str,
    },
    /// A parameter that must be strictly positive is not.
    NotPositive {
        /// Which parameter.
        what: &'static str,
        /// The value given.
        value: f64,
    },
    /// A parameter that must be zero or positive is negative.
    Negative {
        /// Which parameter.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// The input interval [lo, hi] is empty or inverted (lo >= hi) or not finite.
    InvalidInputBox {
        /// Lower bound given.
        lo: f64,
        /// Upper bound given.
        hi: f64,
    },
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NonFinite { what } => {
                write!(
                    f,
                    "{what} is not finite (NaN or infinite); give a finite number"
                )
            }
            Self::Negative { what, value } => {
                write!(f, "{what} = {value:?} must be zero or positive")
            }
            Self::NotPositive { what, value } => {
                write!(f, "{what} = {value:?} must be strictly positive")
            }
            Self::InvalidInputBox { lo, hi } => write!(
                f,
                "input box [{lo:?}, {hi:?}] is empty, inverted or not finite; \
                 give finite bounds with lo < hi"
            ),
        }
    }
}

impl core::error::Error for ModelError {}

/// Checks that a value is finite and strictly positive.
pub fn check_positive(what: &'static str, value: f64) -> Result<f64, ModelError> {
    if !value.is_finite() {
        return Err(ModelError::NonFinite { what });
    }
    if value <= 0.0 {
        return Err(ModelError::NotPositive { what, value });
    }
    Ok(value)
}

/// The box-bounded input set U = {u | lo <= u <= hi} of eq. (2), for a single input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InputBox {
    lo: f64,
    hi: f64,
}

impl InputBox {
    /// The interval [lo, hi]; an error unless both are finite and lo < hi.
    pub fn new(lo: f64, hi: f64) -> Result<Self, ModelError> {
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(ModelError::InvalidInputBox { lo, hi });
        }
        Ok(Self { lo, hi })
    }

    /// The symmetric interval [-u_max, u_max].
    pub fn symmetric(u_max: f64) -> Result<Self, ModelError> {
        Self::new(-u_max, u_max)
    }

    /// Lower bound.
    #[inline]
    #[must_use]
    pub fn lo(&self) -> f64 {
        self.lo
    }

    /// Upper bound.
    #[inline]
    #[must_use]
    pub fn hi(&self) -> f64 {
        self.hi
    }

    /// Centre (lo + hi) / 2.
    #[inline]
    #[must_use]
    pub fn center(&self) -> f64 {
        0.5 * (self.lo + self.hi)
    }

    /// Half-width (hi - lo) / 2 (u_max for a symmetric box).
    #[inline]
    #[must_use]
    pub fn radius(&self) -> f64 {
        0.5 * (self.hi - self.lo)
    }

    /// The input `center + radius * alpha` for a generator coefficient alpha in [-1, 1].
    #[inline]
    #[must_use]
    pub fn from_coefficient(&self, alpha: f64) -> f64 {
        self.center() + self.radius() * alpha
    }

    /// Whether `u` lies in the box.
    #[inline]
    #[must_use]
    pub fn contains(&self, u: f64) -> bool {
        self.lo <= u && u <= self.hi
    }
}

/// The local affine model x' = A x + B u + E of eq. (14), continuous time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearModel<V: Vector> {
    /// State matrix A = df/dx at the linearisation point.
    pub a: V::Matrix,
    /// Input matrix B = df/du (a vector: one input).
    pub b: V,
    /// Affine offset E = f(x0, u0) - A x0 - B u0 (eq. 15).
    pub e: V,
}

impl<V: Vector> LinearModel<V> {
    /// Evaluates A x + B u + E.
    #[inline]
    #[must_use]
    pub fn f(&self, x: V, u: f64) -> V {
        self.a * x + self.b * u + self.e
    }

    /// Whether A, B and E are all finite.
    #[must_use]
    pub fn is_finite(&self) -> bool {
        self.a.is_finite() && self.b.is_finite() && self.e.is_finite()
    }
}

/// Wraps an angle to [-pi, pi).
#[inline]
#[must_use]
pub fn wrap_angle(theta: f64) -> f64 {
    let mut w = (theta + PI).rem_euclid(TAU) - PI;
    // rem_euclid can round up to TAU for tiny negative arguments.
    if w >= PI {
        w -= TAU;
    }
    w
}

/// A physical reason why a target may be out of reach, as a model knows it
/// ([`Dynamics::why_unreachable`]); its `Display` is the sentence of the `gave_up` message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WhyUnreachable {
    /// The pendulum's gravity torque at the state exceeds the torque limit.
    GravityAboveTorque {
        /// |m g l_g sin(theta)| (N m).
        torque: f64,
        /// The angle (rad).
        theta: f64,
        /// The torque limit (N m).
        limit: f64,
        /// The gravity model's name.
        model: &'static str,
    },
}

impl fmt::Display for WhyUnreachable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::GravityAboveTorque {
                torque,
                theta,
                limit,
                model,
            } => write!(
                f,
                "the gravity torque m g l_g sin(theta) = {torque:.2} N m at theta = {theta:.3} rad \
                 exceeds the torque limit of {limit:?} N m ({model} gravity model)"
            ),
        }
    }
}

/// A continuous-time plant x' = f(x, u) with one input (eq. 1), its Jacobians and input set.
pub trait Dynamics {
    /// The state vector type (its dimension is the state dimension n).
    type State: Vector;

    /// A short stable name, e.g. `"double-integrator"`.
    fn name(&self) -> &'static str;

    /// The vector field f(x, u).
    fn f(&self, x: Self::State, u: f64) -> Self::State;

    /// The Jacobians (A, B) = (df/dx, df/du) at (x, u), analytic.
    fn jacobians(&self, x: Self::State, u: f64) -> (<Self::State as Vector>::Matrix, Self::State);

    /// The admissible input set U.
    fn input_box(&self) -> InputBox;

    /// Indices of state components that are angles in [-pi, pi) (wrapped after every step).
    fn angle_axes(&self) -> &'static [usize] {
        &[]
    }

    /// The state with its angle components wrapped to [-pi, pi).
    #[must_use]
    fn wrap_state(&self, mut x: Self::State) -> Self::State {
        for &i in self.angle_axes() {
            x[i] = wrap_angle(x[i]);
        }
        x
    }

    /// A componentwise bound of what the local affine model at `c` misses of f over the box
    /// |y - c| <= `r` at input `u`: |f(y, u) - f(c, u) - A (y - c)| <= the result, A = df/dx
    /// at (c, u) (f is affine in u for every system here, so the input leaves no remainder).
    /// From the bound on f's second derivatives (Taylor's remainder: |h(c + d) - h(c) -
    /// h'(c) d| <= sup |h''| d² / 2); `None` where the model has none. The set-membership
    /// estimator's model error ([`crate::estimate::model_error`]) is built on it.
    fn linearisation_remainder(
        &self,
        _c: Self::State,
        _r: Self::State,
        _u: f64,
    ) -> Option<Self::State> {
        None
    }

    /// A physical reason why the target may be out of reach from `x`, if the model knows one
    /// (e.g. gravity torque above the torque limit); used in the `gave_up` message.
    fn why_unreachable(&self, _x: Self::State) -> Option<WhyUnreachable> {
        None
    }

    /// An estimate of the minimum time from `x` into the ball of radius `radius` around `goal`,
    /// in closed form, where the model has one (the Dubins car: the shortest path to the best of
    /// a fixed set of poses in the ball, [`crate::dubins_path`], or a turn into it). Where the estimate is known to
    /// be at least `cutoff` the method may return any value >= `cutoff` instead (a caller
    /// ranking points passes the best so far). The `time-to-go` target metric ranks the FRT's
    /// points by it.
    fn time_to_go(
        &self,
        _x: Self::State,
        _goal: Self::State,
        _radius: f64,
        _cutoff: f64,
    ) -> Option<f64> {
        None
    }

    /// The local affine model of eqs. (13)–(15) at (x0, u0):
    /// A = df/dx, B = df/du and E = f(x0, u0) - A x0 - B u0.
    ///
    /// ```
    /// use glam::DVec3;
    /// use zonoreach_core::{DubinsCar, Dynamics};
    ///
    /// // The Dubins car (x, y, heading) at heading pi/6 turning at 0.5 rad/s.
    /// let car = DubinsCar::default();
    /// let (x0, u0) = (DVec3::new(1.0, -2.0, core::f64::consts::FRAC_PI_6), 0.5);
    /// let m = car.linearize(x0, u0)?;
    /// // The local model is exact at the point (E absorbs the rest) and first order near it.
    /// assert!((m.f(x0, u0) - car.f(x0, u0)).length() < 1e-15);
    /// let dx = DVec3::new(0.0, 0.0, 1e-4);
    /// assert!((m.f(x0 + dx, u0) - car.f(x0 + dx, u0)).length() < 1e-8);
    /// // B = df/du = (0, 0, 1): the input turns the heading.
    /// assert_eq!(m.b, DVec3::Z);
    /// # Ok::<(), zonoreach_core::ModelError>(())
    /// ```
    fn linearize(&self, x0: Self::State, u0: f64) -> Result<LinearModel<Self::State>, ModelError> {
        if !x0.is_finite() {
            return Err(ModelError::NonFinite {
                what: "linearisation state x0",
            });
        }
        if !u0.is_finite() {
            return Err(ModelError::NonFinite {
                what: "linearisation input u0",
            });
        }
        let (a, b) = self.jacobians(x0, u0);
        let e = self.f(x0, u0) - a * x0 - b * u0; // eq. (15)
        let model = LinearModel { a, b, e };
        if !model.is_finite() {
            return Err(ModelError::NonFinite {
                what: "linear model (A, B, E)",
            });
        }
        Ok(model)
    }
}

/// A plant known only by the shape of its state, its input box and which components are
/// angles: what a controller with identified models (`zonoreach.model = "identified"`)
/// is given. Its vector field and Jacobians are unknown; calling them is a bug in the
/// caller and panics, so a run that completes with this model never used the plant's equations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Unknown<V> {
    name: &'static str,
    input: InputBox,
    angles: &'static [usize],
    state: core::marker::PhantomData<fn() -> V>,
}

impl<V: Vector> Unknown<V> {
    /// A plant named `name` with input box `input` and angle components `angles`.
    #[must_use]
    pub fn new(name: &'static str, input: InputBox, angles: &'static [usize]) -> Self {
        Self {
            name,
            input,
            angles,
            state: core::marker::PhantomData,
        }
    }

    /// What a controller may know of `model` without its equations: name, input box, angles.
    #[must_use]
    pub fn like<D: Dynamics<State = V>>(model: &D) -> Self {
        Self::new(model.name(), model.input_box(), model.angle_axes())
    }
}

impl<V: Vector> Dynamics for Unknown<V> {
    type State = V;

    fn name(&self) -> &'static str {
        self.name
    }

    fn f(&self, _x: V, _u: f64) -> V {
        panic!(
            "the plant's vector field was evaluated for a controller that is not given it \
             (zonoreach.model = \"identified\"): a bug"
        )
    }

    fn jacobians(&self, _x: V, _u: f64) -> (V::Matrix, V) {
        panic!(
            "the plant's Jacobians were evaluated for a controller that is not given them \
             (zonoreach.model = \"identified\"): a bug"
        )
    }

    fn input_box(&self) -> InputBox {
        self.input
    }

    fn angle_axes(&self) -> &'static [usize] {
        self.angles
    }
}

/// The double integrator of eq. (22): x1' = x2, x2' = u, |u| <= u_max.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DoubleIntegrator {
    u_max: f64,
}

impl DoubleIntegrator {
    /// With input bound `u_max` > 0.
    pub fn new(u_max: f64) -> Result<Self, ModelError> {
        Ok(Self {
            u_max: check_positive("double integrator u_max", u_max)?,
        })
    }
}

impl Default for DoubleIntegrator {
    /// Table 1: U = [-1, 1].
    fn default() -> Self {
        Self { u_max: 1.0 }
    }
}

impl Dynamics for DoubleIntegrator {
    type State = DVec2;

    fn name(&self) -> &'static str {
        "double-integrator"
    }

    #[inline]
    fn f(&self, x: DVec2, u: f64) -> DVec2 {
        DVec2::new(x.y, u)
    }

    /// Linear: nothing.
    fn linearisation_remainder(&self, _c: DVec2, _r: DVec2, _u: f64) -> Option<DVec2> {
        Some(DVec2::ZERO)
    }

    #[inline]
    fn jacobians(&self, _x: DVec2, _u: f64) -> (DMat2, DVec2) {
        (
            DMat2::from_cols(DVec2::ZERO, DVec2::new(1.0, 0.0)),
            DVec2::new(0.0, 1.0),
        )
    }

    fn input_box(&self) -> InputBox {
        InputBox {
            lo: -self.u_max,
            hi: self.u_max,
        }
    }
}

/// A chain of four integrators (not in the paper; the higher-dimensional linear system of the
/// exact BRT backend): x1' = x2, x2' = x3, x3' = x4, x4' = u, |u| <= u_max
/// (position, velocity, acceleration, jerk; u is the snap).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainOfIntegrators4 {
    u_max: f64,
}

impl ChainOfIntegrators4 {
    /// With input bound `u_max` > 0.
    pub fn new(u_max: f64) -> Result<Self, ModelError> {
        Ok(Self {
            u_max: check_positive("chain of integrators u_max", u_max)?,
        })
    }
}

impl Default for ChainOfIntegrators4 {
    /// U = [-1, 1].
    fn default() -> Self {
        Self { u_max: 1.0 }
    }
}

impl Dynamics for ChainOfIntegrators4 {
    type State = DVec4;

    fn name(&self) -> &'static str {
        "quad-integrator"
    }

    #[inline]
    fn f(&self, x: DVec4, u: f64) -> DVec4 {
        DVec4::new(x.y, x.z, x.w, u)
    }

    /// Linear: nothing.
    fn linearisation_remainder(&self, _c: DVec4, _r: DVec4, _u: f64) -> Option<DVec4> {
        Some(DVec4::ZERO)
    }

    #[inline]
    fn jacobians(&self, _x: DVec4, _u: f64) -> (DMat4, DVec4) {
        (
            DMat4::from_cols(DVec4::ZERO, DVec4::X, DVec4::Y, DVec4::Z),
            DVec4::W,
        )
    }

    fn input_box(&self) -> InputBox {
        InputBox {
            lo: -self.u_max,
            hi: self.u_max,
        }
    }
}

/// Where gravity acts on the pendulum rod; on the misprint in eq. (24) see
/// controller/core/DERIVATIONS.md, section 4.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PendulumGravity {
    /// Eq. (24) exactly as printed: gravity torque m g l sin(theta). With Table 1's values the
    /// gravity torque at x0 exceeds the torque limit and the target cannot be reached.
    AsPrinted,
    /// Gravity at the rod's centre of mass: m g (l/2) sin(theta). The default for the paper's
    /// experiment (its 0.54 s is consistent with this model, minimum time 0.481 s).
    CentreOfMass,
}

impl PendulumGravity {
    /// The lever arm of gravity as a fraction of the rod length.
    #[inline]
    #[must_use]
    pub fn lever_fraction(self) -> f64 {
        match self {
            Self::AsPrinted => 1.0,
            Self::CentreOfMass => 0.5,
        }
    }

    /// A stable name: `"as-printed"` or `"centre-of-mass"`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::AsPrinted => "as-printed",
            Self::CentreOfMass => "centre-of-mass",
        }
    }
}

/// The inverted pendulum of eq. (24), state (theta, omega) with theta = 0 upright:
/// theta'' = (T - b omega + m g l_g sin(theta)) / (m l^2 / 3), with l_g = l (as printed) or l/2
/// (centre of mass), |T| <= T_max. theta wraps to [-pi, pi).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pendulum {
    mass: f64,
    length: f64,
    damping: f64,
    gravity: f64,
    torque_max: f64,
    model: PendulumGravity,
}

impl Pendulum {
    /// A pendulum with mass `m` > 0 (kg), length `l` > 0 (m), viscous damping `b` >= 0
    /// (kg m^2/s), gravity `g` >= 0 (m/s^2) and torque bound `torque_max` > 0 (N m).
    pub fn new(
        mass: f64,
        length: f64,
        damping: f64,
        gravity: f64,
        torque_max: f64,
        model: PendulumGravity,
    ) -> Result<Self, ModelError> {
        check_positive("pendulum mass", mass)?;
        check_positive("pendulum length", length)?;
        check_nonnegative("pendulum damping", damping)?;
        check_nonnegative("pendulum gravity", gravity)?;
        check_positive("pendulum torque_max", torque_max)?;
        Ok(Self {
            mass,
            length,
            damping,
            gravity,
            torque_max,
            model,
        })
    }

    /// Table 1's pendulum (m = 1, l = 1, b = 0.05, g = 9.81, |T| <= 2) with the given gravity model.
    #[must_use]
    pub fn paper(model: PendulumGravity) -> Self {
        Self {
            mass: 1.0,
            length: 1.0,
            damping: 0.05,
            gravity: 9.81,
            torque_max: 2.0,
            model,
        }
    }

    /// Which gravity model this is.
    #[must_use]
    pub fn gravity_model(&self) -> PendulumGravity {
        self.model
    }

    /// Moment of inertia about the pivot, m l^2 / 3.
    #[inline]
    #[must_use]
    pub fn inertia(&self) -> f64 {
        self.mass * self.length * self.length / 3.0
    }

    /// Gravity torque coefficient m g l_g (N m), multiplied by sin(theta) in eq. (24).
    #[inline]
    #[must_use]
    pub fn gravity_torque(&self) -> f64 {
        self.mass * self.gravity * self.length * self.model.lever_fraction()
    }

    /// The largest |eigenvalue| of the Jacobian df/dx over all states (1/s):
    /// (c + sqrt(c^2 + 4 a)) / 2 with a = m g l_g / I and c = b / I, reached upright
    /// (cos theta = 1; at other angles the eigenvalues are smaller or a complex pair of modulus
    /// sqrt(a |cos theta|)). A sampling period dt is usable only if dt times this rate is small:
    /// the plant's one RK4 step per dt is unstable beyond about 2.8 on the real axis.
    #[must_use]
    pub fn fastest_rate(&self) -> f64 {
        let a = self.gravity_torque() / self.inertia();
        let c = self.damping / self.inertia();
        0.5 * (c + (c * c + 4.0 * a).sqrt())
    }
}

fn check_nonnegative(what: &'static str, value: f64) -> Result<f64, ModelError> {
    if !value.is_finite() {
        return Err(ModelError::NonFinite { what });
    }
    if value < 0.0 {
        return Err(ModelError::Negative { what, value });
    }
    Ok(value)
}

impl Dynamics for Pendulum {
    type State = DVec2;

    fn name(&self) -> &'static str {
        match self.model {
            PendulumGravity::AsPrinted => "pendulum-as-printed",
            PendulumGravity::CentreOfMass => "pendulum",
        }
    }

    #[inline]
    fn f(&self, x: DVec2, u: f64) -> DVec2 {
        let acc = (u - self.damping * x.y + self.gravity_torque() * x.x.sin()) / self.inertia();
        DVec2::new(x.y, acc)
    }

    /// Only sin(theta) is nonlinear, |sin''| <= 1: the angular acceleration's remainder is at
    /// most (G / I) r_theta² / 2.
    fn linearisation_remainder(&self, _c: DVec2, r: DVec2, _u: f64) -> Option<DVec2> {
        let k = self.gravity_torque() / self.inertia();
        Some(DVec2::new(0.0, 0.5 * k * r.x * r.x))
    }

    #[inline]
    fn jacobians(&self, x: DVec2, _u: f64) -> (DMat2, DVec2) {
        let inv_i = 1.0 / self.inertia();
        let a = DMat2::from_cols(
            DVec2::new(0.0, self.gravity_torque() * x.x.cos() * inv_i),
            DVec2::new(1.0, -self.damping * inv_i),
        );
        (a, DVec2::new(0.0, inv_i))
    }

    fn input_box(&self) -> InputBox {
        InputBox {
            lo: -self.torque_max,
            hi: self.torque_max,
        }
    }

    fn angle_axes(&self) -> &'static [usize] {
        &[0]
    }

    fn why_unreachable(&self, x: DVec2) -> Option<WhyUnreachable> {
        let tau = self.gravity_torque() * x.x.sin();
        (tau.abs() > self.torque_max).then_some(WhyUnreachable::GravityAboveTorque {
            torque: tau.abs(),
            theta: x.x,
            limit: self.torque_max,
            model: self.model.name(),
        })
    }
}

/// The Dubins car of eq. (25), state (x, y, theta): x' = V cos(theta), y' = V sin(theta),
/// theta' = u, |u| <= u_max. theta wraps to [-pi, pi).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DubinsCar {
    speed: f64,
    turn_rate_max: f64,
}

impl DubinsCar {
    /// With forward speed `speed` > 0 (m/s) and turn-rate bound `turn_rate_max` > 0 (rad/s).
    pub fn new(speed: f64, turn_rate_max: f64) -> Result<Self, ModelError> {
        check_positive("Dubins speed", speed)?;
        check_positive("Dubins turn_rate_max", turn_rate_max)?;
        Ok(Self {
            speed,
            turn_rate_max,
        })
    }

    /// Forward speed V.
    #[must_use]
    pub fn speed(&self) -> f64 {
        self.speed
    }
}

impl DubinsCar {
    /// The least time (s) before `limit` at which a full left turn, a straight line or a full
    /// right turn from the error `e` (state minus the ball's centre, heading wrapped) enters the
    /// ball of radius `radius`, sampled every 0.01 s; infinite if none does. A path that enters
    /// the ball: an upper bound of the minimum time, and the estimate near the ball, where the
    /// poses of [`Dynamics::time_to_go`] are too few to aim at.
    fn arc_entry(&self, e: DVec3, radius: f64, limit: f64) -> f64 {
        const STEP_S: f64 = 0.01;
        let limit = limit.min(core::f64::consts::PI / self.turn_rate_max);
        let steps = (limit / STEP_S) as u32;
        let mut best = f64::INFINITY;
        let (s0, c0) = e.z.sin_cos();
        let rho = self.speed / self.turn_rate_max;
        for turn in [1.0, 0.0, -1.0] {
            let w = turn * self.turn_rate_max;
            // The path's (x, y) stays on a line or a circle of radius rho: skip it where that
            // never comes within the radius of the centre (exact, changes no result).
            let clear = if turn == 0.0 {
                (e.x * s0 - e.y * c0).abs() > radius
            } else {
                let centre = (e.x - turn * rho * s0, e.y + turn * rho * c0);
                (centre.0.hypot(centre.1) - rho).abs() > radius
            };
            if clear {
                continue;
            }
            for n in 1..=steps {
                let t = f64::from(n) * STEP_S;
                let th = e.z + w * t;
                let (dx, dy) = if turn == 0.0 {
                    (self.speed * t * c0, self.speed * t * s0)
                } else {
                    let r = turn * rho;
                    (r * (th.sin() - s0), -r * (th.cos() - c0))
                };
                if DVec3::new(e.x + dx, e.y + dy, wrap_angle(th)).length() <= radius {
                    best = best.min(t);
                    break;
                }
            }
        }
        best
    }
}

impl Default for DubinsCar {
    /// Section 5.3 and Table 1: V = 1 m/s, U = [-1, 1] rad/s.
    fn default() -> Self {
        Self {
            speed: 1.0,
            turn_rate_max: 1.0,
        }
    }
}

impl Dynamics for DubinsCar {
    type State = DVec3;

    fn name(&self) -> &'static str {
        "dubins"
    }

    #[inline]
    fn f(&self, x: DVec3, u: f64) -> DVec3 {
        let (s, c) = x.z.sin_cos();
        DVec3::new(self.speed * c, self.speed * s, u)
    }

    /// V cos(heading) and V sin(heading), second derivatives at most V: remainders of at most
    /// V r_heading² / 2 in x' and y'.
    fn linearisation_remainder(&self, _c: DVec3, r: DVec3, _u: f64) -> Option<DVec3> {
        let e = 0.5 * self.speed * r.z * r.z;
        Some(DVec3::new(e, e, 0.0))
    }

    #[inline]
    fn jacobians(&self, x: DVec3, _u: f64) -> (DMat3, DVec3) {
        let (s, c) = x.z.sin_cos();
        let a = DMat3::from_cols(
            DVec3::ZERO,
            DVec3::ZERO,
            DVec3::new(-self.speed * s, self.speed * c, 0.0),
        );
        (a, DVec3::new(0.0, 0.0, 1.0))
    }

    fn input_box(&self) -> InputBox {
        InputBox {
            lo: -self.turn_rate_max,
            hi: self.turn_rate_max,
        }
    }

    fn angle_axes(&self) -> &'static [usize] {
        &[2]
    }

    /// The least shortest-path time to the ball's centre and to the 26 poses at 0.9 of its
    /// radius in the directions of a cube's faces, edges and corners, and of the entry along a
    /// full turn or a straight line (`arc_entry`): an upper bound of the minimum time into the
    /// ball (a path that ends inside it entered it), at most 0.7 s above it over the tested
    /// poses; 0 inside. A pose
    /// whose straight-line distance already takes longer than the best so far (or `cutoff`) is
    /// skipped, and a state whose distance to the ball alone does returns that bound.
    fn time_to_go(&self, x: DVec3, goal: DVec3, radius: f64, cutoff: f64) -> Option<f64> {
        let mut e = x - goal;
        e.z = wrap_angle(e.z);
        if e.length() <= radius {
            return Some(0.0);
        }
        let v = self.speed;
        let bound = (e.truncate().length() - radius) / v;
        if bound >= cutoff {
            return Some(bound);
        }
        let rho = v / self.turn_rate_max;
        let mut best = f64::INFINITY;
        for i in 0..28 {
            // The centre (i = 27), then the cube's 26 directions (i = 13 is its centre).
            let to = if i == 27 {
                goal
            } else if i == 13 {
                continue;
            } else {
                let d = DVec3::new(
                    f64::from(i % 3) - 1.0,
                    f64::from((i / 3) % 3) - 1.0,
                    f64::from(i / 9) - 1.0,
                );
                goal + d.normalize() * (0.9 * radius)
            };
            if (to.truncate() - x.truncate()).length() / v >= best.min(cutoff) {
                continue;
            }
            best = best.min(crate::dubins_path::shortest_path(x, to, rho).length() / v);
        }
        Some(best.min(self.arc_entry(e, radius, best.min(cutoff))))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::prelude::rust_2024::*;

    /// Central finite differences of f: columns of A and the vector B, step h.
    fn fd_jacobians<D: Dynamics>(
        d: &D,
        x: D::State,
        u: f64,
        h: f64,
    ) -> (<D::State as Vector>::Matrix, D::State) {
        let n = <D::State as Vector>::DIM;
        let a = <<D::State as Vector>::Matrix as Matrix<D::State>>::from_fn(|r, c| {
            let e = <D::State as Vector>::unit(c) * h;
            (d.f(x + e, u)[r] - d.f(x - e, u)[r]) / (2.0 * h)
        });
        let b = (d.f(x, u + h) - d.f(x, u - h)) / (2.0 * h);
        let _ = n;
        (a, b)
    }

    fn check_jacobians<D: Dynamics>(d: &D, points: &[(D::State, f64)]) {
        for &(x, u) in points {
            let (a, b) = d.jacobians(x, u);
            let (a_fd, b_fd) = fd_jacobians(d, x, u, 1e-5);
            let n = <D::State as Vector>::DIM;
            for r in 0..n {
                for c in 0..n {
                    let (x1, x2) = (a.get(r, c), a_fd.get(r, c));
                    assert!(
                        (x1 - x2).abs() <= 1e-8 * (1.0 + x1.abs()),
                        "{}: A[{r}][{c}] analytic {x1} vs finite difference {x2} at {x:?}",
                        d.name()
                    );
                }
                assert!(
                    (b[r] - b_fd[r]).abs() <= 1e-8 * (1.0 + b[r].abs()),
                    "{}: B[{r}] analytic {} vs finite difference {}",
                    d.name(),
                    b[r],
                    b_fd[r]
                );
            }
        }
    }

    #[test]
    fn jacobians_match_central_differences() {
        check_jacobians(
            &DoubleIntegrator::default(),
            &[(DVec2::new(0.5, 0.25), 0.3), (DVec2::new(-1.0, 2.0), -1.0)],
        );
        for model in [PendulumGravity::AsPrinted, PendulumGravity::CentreOfMass] {
            check_jacobians(
                &Pendulum::paper(model),
                &[
                    (DVec2::new(PI / 12.0, 0.0), 0.0),
                    (DVec2::new(-2.0, 1.5), 1.2),
                    (DVec2::new(3.0, -4.0), -2.0),
                ],
            );
        }
        check_jacobians(
            &ChainOfIntegrators4::default(),
            &[
                (DVec4::new(0.5, 0.25, -0.1, 0.2), 0.3),
                (DVec4::new(-1.0, 2.0, 3.0, -4.0), -1.0),
            ],
        );
        assert_eq!(
            ChainOfIntegrators4::default().f(DVec4::new(1.0, 2.0, 3.0, 4.0), -1.0),
            DVec4::new(2.0, 3.0, 4.0, -1.0)
        );
        assert!(ChainOfIntegrators4::new(0.0).is_err());
        check_jacobians(
            &DubinsCar::default(),
            &[
                (DVec3::new(-2.0, 0.5, PI / 6.0), 0.0),
                (DVec3::new(1.0, -1.0, -2.5), 0.7),
                (DVec3::new(0.0, 0.0, 3.0), -1.0),
            ],
        );
    }

    #[test]
    fn affine_offset_reproduces_f_at_the_linearisation_point() {
        let d = DubinsCar::default();
        let x0 = DVec3::new(-2.0, 0.5, PI / 6.0);
        let lin = d.linearize(x0, 0.3).unwrap();
        assert!((lin.f(x0, 0.3) - d.f(x0, 0.3)).length() < 1e-15);
        let p = Pendulum::paper(PendulumGravity::CentreOfMass);
        let x0 = DVec2::new(0.3, -0.2);
        let lin = p.linearize(x0, 1.0).unwrap();
        assert!((lin.f(x0, 1.0) - p.f(x0, 1.0)).length() < 1e-14);
        // E = f(x0, u0) - A x0 - B u0, eq. (15): the pendulum offset is the sine's curvature term.
        let (a, b) = p.jacobians(x0, 1.0);
        assert!((lin.e - (p.f(x0, 1.0) - a * x0 - b * 1.0)).length() == 0.0);
    }

    #[test]
    fn paper_parameters() {
        let printed = Pendulum::paper(PendulumGravity::AsPrinted);
        let com = Pendulum::paper(PendulumGravity::CentreOfMass);
        // At theta = pi/12 the printed model's gravity torque is 2.54 N m > 2 N m
        // (controller/core/DERIVATIONS.md, section 4).
        let tau = printed.gravity_torque() * (PI / 12.0).sin();
        assert!((tau - 2.539).abs() < 1e-3, "{tau}");
        assert!(com.gravity_torque() * (PI / 12.0).sin() < 2.0);
        assert!((com.inertia() - 1.0 / 3.0).abs() < 1e-15);
        assert_eq!(com.input_box(), InputBox::symmetric(2.0).unwrap());
        assert_eq!(
            DubinsCar::default().input_box(),
            InputBox::symmetric(1.0).unwrap()
        );
        assert_eq!(
            DoubleIntegrator::default().f(DVec2::new(3.0, 4.0), -1.0),
            DVec2::new(4.0, -1.0)
        );
    }

    #[test]
    fn angles_wrap_to_half_open_interval() {
        assert_eq!(wrap_angle(PI), -PI);
        assert_eq!(wrap_angle(-PI), -PI);
        assert!((wrap_angle(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-15);
        assert!((wrap_angle(-7.0) - (-7.0 + TAU)).abs() < 1e-15);
        assert_eq!(wrap_angle(0.25), 0.25);
        for i in -1000..1000 {
            let w = wrap_angle(i as f64 * 0.0137 - 1e-17);
            assert!((-PI..PI).contains(&w), "{w}");
        }
        let d = DubinsCar::default();
        let x = d.wrap_state(DVec3::new(5.0, -9.0, 4.0));
        assert_eq!((x.x, x.y), (5.0, -9.0));
        assert!((x.z - (4.0 - TAU)).abs() < 1e-15);
    }

    #[test]
    fn bad_parameters_are_typed_errors() {
        assert_eq!(
            DoubleIntegrator::new(-1.0),
            Err(ModelError::NotPositive {
                what: "double integrator u_max",
                value: -1.0
            })
        );
        assert!(matches!(
            DubinsCar::new(f64::NAN, 1.0),
            Err(ModelError::NonFinite {
                what: "Dubins speed"
            })
        ));
        assert!(matches!(
            InputBox::new(1.0, 1.0),
            Err(ModelError::InvalidInputBox { .. })
        ));
        assert!(matches!(
            InputBox::new(2.0, -2.0),
            Err(ModelError::InvalidInputBox { .. })
        ));
        assert!(matches!(
            InputBox::new(f64::NEG_INFINITY, 1.0),
            Err(ModelError::InvalidInputBox { .. })
        ));
        assert!(Pendulum::new(1.0, 1.0, -0.1, 9.81, 2.0, PendulumGravity::AsPrinted).is_err());
        let err = DoubleIntegrator::default().linearize(DVec2::new(f64::NAN, 0.0), 0.0);
        assert_eq!(
            err,
            Err(ModelError::NonFinite {
                what: "linearisation state x0"
            })
        );
        let msg = ModelError::NotPositive {
            what: "Dubins speed",
            value: 0.0,
        }
        .to_string();
        assert!(
            msg.contains("Dubins speed") && msg.contains("positive"),
            "{msg}"
        );
    }
}
