//! The grid-free BRT backend: the exact reach value of the discretised linear model
//! and its gradient at one state, from the zonotopes themselves. The derivation is in
//! controller/core/DERIVATIONS.md, section 3.
//!
//! # The value
//! For the affine model x+ = A_d x + B_d u + E_d (eq. 18, exact ZOH) with box inputs
//! U = [u_c - u_r, u_c + u_r] and a ball target of radius r at x_int, the value of eq. (6)
//! restricted to inputs that are constant over each sampling period is
//!
//! ```text
//! V(x) = min over 0 <= j <= J of ( dist(x_int, FRS_j(x)) - r ),
//! FRS_j(x) = c_j(x) + G_j [-1, 1]^j,   c_j(x) = A_d^j x + c_j(0),   G_j = [g_0 .. g_{j-1}],
//! g_i = A_d^i B_d u_r,   c_j(0) = sum_{i<j} A_d^i (B_d u_c + E_d)                  (eq. 17)
//! ```
//!
//! with FRS_0(x) = {x}. Only the centre depends on x, linearly. Because the generator box is
//! symmetric, dist(x_int, FRS_j(x)) = dist(c_j(x), Z_j) with the x-independent zonotope
//! Z_j = x_int + G_j [-1, 1]^j: at each query one point c_j(x) is projected onto a fixed
//! zonotope by GJK ([`ZonoRef::distance_query`]). With p the closest point of Z_j,
//!
//! ```text
//! grad_x dist(c_j(x), Z_j) = (A_d^j)^T (c_j(x) - p) / |c_j(x) - p|.
//! ```
//!
//! # Inside a reachable set
//! Where x_int lies in FRS_j(x) the distance is 0 and flat, so its gradient says nothing; there
//! we use the signed distance, minus the depth of c_j(x) in Z_j (the distance to the nearest
//! facet hyperplane, [`ZonoRef::depth_normal`]), whose gradient is (A_d^j)^T n with n the unit
//! outward normal of that facet. [`ExactQuery::value`] stays the exact reach value (>= -r);
//! [`ExactQuery::signed_value`] is the signed extension whose gradient [`ExactQuery::grad`] is.
//!
//! # Which step j
//! - [`HorizonRule::FirstReach`] (the analogue of the grid backend's early stop): the horizon is
//!   truncated at the first j with dist_j <= r, i.e. the first step at which the target ball can
//!   be reached; the gradient is that of dist_j there, as the grid's early-stopped tube has the
//!   state on its boundary. If no j <= J reaches, the j of least distance.
//! - [`HorizonRule::Full`]: the j of least distance over 0..=J (the value of eq. (6) over the whole
//!   horizon; the reference the grid solver is tested against).
//!
//! Ties between steps (equal distances, in particular several sets holding x_int) go to the
//! earliest j. V is continuous, but its gradient there is a one-sided choice: the gradient of
//! the earliest step's distance, not a (sub)gradient of the minimum. Inside, the signed extension
//! of the earliest j holding x_int jumps where an earlier FRS starts to hold x_int; only the
//! gradient uses it.
//!
//! # Cost and memory
//! [`ExactBrt::prepare`] (once per replan) is O(K) matrix products; [`ExactBrt::query`] (every
//! step) is at most one GJK projection per step j up to the selected one, O(j n) per GJK
//! iteration; a step whose separating-hyperplane lower bound (from the last GJK direction)
//! already exceeds the cut-off (r in the first-reach pass, the best distance so far otherwise)
//! is skipped in O(j n) without GJK. A facet enumeration (C(j, n-1) facets) is needed only when
//! the distance is exactly 0. Nothing is
//! allocated; `size_of::<ExactBrt<V, K>>()` is about K (n^2 + 5 n + 3) * 8 bytes with the
//! robust variant's per-step shifts and its disturbance tube (24 KiB for n = 2 and K = 128,
//! 46 KiB for n = 4).

use crate::discretize::DiscreteModel;
use crate::frt::{ForwardTube, FrtError};
use crate::zonotope::{ZonoRef, ZonotopeError};
use crate::{InputBox, Matrix, Vector};
use core::fmt;

/// Which step j of the exact value gives the gradient (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HorizonRule {
    /// Truncate the horizon at the first step whose FRS comes within r of x_int (the grid
    /// backend's early stop).
    FirstReach,
    /// The whole horizon: the step of least distance.
    Full,
}

/// Why the exact backend could not evaluate the value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ExactError {
    /// The horizon is 0 steps.
    ZeroHorizon,
    /// The horizon exceeds the compiled capacity `K`.
    HorizonAboveCapacity {
        /// Steps asked for.
        steps: usize,
        /// The compiled capacity.
        capacity: usize,
    },
    /// A state, target, model entry or result is NaN or infinite.
    NonFinite {
        /// Which value.
        what: &'static str,
    },
    /// The target radius is not a finite number > 0.
    InvalidRadius {
        /// The value given.
        radius: f64,
    },
    /// A query before the first [`ExactBrt::prepare`].
    NotPrepared,
}

impl fmt::Display for ExactError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::ZeroHorizon => write!(f, "exact BRT horizon is 0 steps; it must be at least 1"),
            Self::HorizonAboveCapacity { steps, capacity } => write!(
                f,
                "exact BRT horizon of {steps} steps exceeds the compiled capacity of {capacity}; \
                 use a shorter horizon (zonoreach.k or zonoreach.brt.horizon_factor)"
            ),
            Self::NonFinite { what } => write!(f, "{what} is not finite (NaN or infinite)"),
            Self::InvalidRadius { radius } => write!(
                f,
                "target radius {radius:?} must be a finite number greater than 0"
            ),
            Self::NotPrepared => write!(
                f,
                "the exact BRT was queried before prepare(); call prepare() first"
            ),
        }
    }
}

impl core::error::Error for ExactError {}

impl From<FrtError> for ExactError {
    fn from(e: FrtError) -> Self {
        match e {
            FrtError::ZeroHorizon => Self::ZeroHorizon,
            FrtError::HorizonAboveCapacity { k, capacity } => {
                Self::HorizonAboveCapacity { steps: k, capacity }
            }
            FrtError::NonFinite { what } => Self::NonFinite { what },
            FrtError::NotComputed => Self::NotPrepared,
            FrtError::Zonotope(z) => Self::from(z),
        }
    }
}

impl From<ZonotopeError> for ExactError {
    fn from(e: ZonotopeError) -> Self {
        match e {
            ZonotopeError::NonFinite { what } => Self::NonFinite { what },
            // The backend's own buffers never overflow; report rather than hide.
            _ => Self::NonFinite {
                what: "zonotope operation",
            },
        }
    }
}

/// V and grad V at one state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExactQuery<V> {
    /// The exact reach value min over j of dist(x_int, FRS_j(x)) - r (>= -r), over the horizon
    /// of the rule.
    pub value: f64,
    /// The signed extension whose gradient is `grad`: `value` outside, -depth - r inside.
    pub signed_value: f64,
    /// grad of `signed_value` (zero only if x = x_int exactly or the FRS has no interior).
    pub grad: V,
    /// The selected step j (0: x itself).
    pub step: usize,
    /// Whether x_int lies in FRS_j(x) (the signed distance was used).
    pub inside: bool,
}

/// The exact value of a linear reach problem, evaluated one state at a time. Create once with
/// [`ExactBrt::new`], [`ExactBrt::prepare`] at every replan, [`ExactBrt::query`] at every step;
/// neither allocates.
#[derive(Debug, Clone)]
pub struct ExactBrt<V: Vector, const K: usize> {
    /// The tube from x = 0: centres c_j(0) and the generators g_i.
    tube: ForwardTube<V, K>,
    /// powers[j - 1] = A_d^j.
    powers: [V::Matrix; K],
    center: V,
    radius: f64,
    steps: usize,
    rule: HorizonRule,
    prepared: bool,
    /// The robust variant's Pontryagin difference ([`ExactBrt::disturb`]): at step j the target
    /// centre moves by -shift[j - 1] and the distance grows by inflate[j - 1].
    robust: bool,
    shift: [V; K],
    inflate: [f64; K],
    /// The robust variant's disturbance tube, computed at each robust prepare.
    disturbance:
        crate::disturbance::DisturbanceTube<V, K, { crate::disturbance::DISTURBANCE_GENERATORS }>,
}

/// The best step found so far by [`ExactBrt::query`]'s search.
#[derive(Debug, Clone, Copy)]
struct Best<V> {
    /// The step j (0: x itself).
    j: usize,
    /// dist(y, Z_j) plus the step's inflation (the value + r).
    d: f64,
    /// The unit direction from Z_j to y (zero if x = x_int at j = 0).
    dir: V,
    /// y = A_d^j x + c_j(0), the centre of FRS_j(x) (x itself at j = 0).
    y: V,
    /// dist(y, Z_j) without the inflation (0: x_int in FRS_j(x)).
    raw: f64,
    /// The centre of Z_j: the target centre (shifted, in the robust variant).
    zc: V,
    /// The step's inflation.
    inflate: f64,
}

impl<V: Vector, const K: usize> Default for ExactBrt<V, K> {
    fn default() -> Self {
        Self::new()
    }
}

impl<V: Vector, const K: usize> ExactBrt<V, K> {
    /// Buffers for horizons up to `K` steps.
    #[must_use]
    pub fn new() -> Self {
        Self {
            tube: ForwardTube::new(),
            powers: [<V::Matrix as Matrix<V>>::IDENTITY; K],
            center: V::ZERO,
            radius: 1.0,
            steps: 0,
            rule: HorizonRule::Full,
            prepared: false,
            robust: false,
            shift: [V::ZERO; K],
            inflate: [0.0; K],
            disturbance: crate::disturbance::DisturbanceTube::new(),
        }
    }

    /// The horizon J (steps) of the last prepare.
    #[must_use]
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Sets up the problem: the discrete model, the input box, the target ball (`center`,
    /// `radius`), the horizon J = `steps` and the rule that picks j.
    ///
    /// # Errors
    /// [`ExactError::ZeroHorizon`], [`ExactError::HorizonAboveCapacity`],
    /// [`ExactError::InvalidRadius`], [`ExactError::NonFinite`] (the backend is then not
    /// prepared).
    pub fn prepare(
        &mut self,
        model: &DiscreteModel<V>,
        input: InputBox,
        center: V,
        radius: f64,
        steps: usize,
        rule: HorizonRule,
    ) -> Result<(), ExactError> {
        self.prepared = false;
        self.robust = false;
        if !center.is_finite() {
            return Err(ExactError::NonFinite {
                what: "target centre",
            });
        }
        if !(radius.is_finite() && radius > 0.0) {
            return Err(ExactError::InvalidRadius { radius });
        }
        self.tube.compute(model, V::ZERO, input, steps)?;
        let mut p = model.ad;
        for slot in &mut self.powers[..steps] {
            *slot = p;
            p = model.ad * p;
        }
        if !self.powers[steps - 1].is_finite() {
            return Err(ExactError::NonFinite { what: "A_d^j" });
        }
        self.center = center;
        self.radius = radius;
        self.steps = steps;
        self.rule = rule;
        self.prepared = true;
        Ok(())
    }

    /// Makes the prepared problem robust against the disturbance box [`lo`, `hi`] on the state
    /// derivative of `model` (the continuous model the discrete one came from, held over `dt`):
    /// V(x) = min over j of dist(x_int - c_{D_j}, FRS_j(x)) + R_j - r, with D_j the disturbance's
    /// reachable set after j steps ([`crate::disturbance::DisturbanceTube`]). V(x) <= 0 means an
    /// input sequence puts the state in the target ball at some step whatever the disturbance
    /// does (the Pontryagin difference of the ball by D_j holds the ball of radius r - R_j
    /// around x_int - c_{D_j}): a sound under-approximation of the robust BRT of the linear
    /// model, and an over-approximation of the game's value, which lets the input answer the
    /// disturbance (ARCHITECTURE.md, "The robust variant").
    ///
    /// # Errors
    /// [`ExactError::NotPrepared`] before [`ExactBrt::prepare`], [`ExactError::NonFinite`] for a
    /// bad box or model (the backend is then not prepared).
    pub fn disturb(
        &mut self,
        model: &crate::LinearModel<V>,
        dt: f64,
        lo: V,
        hi: V,
    ) -> Result<(), ExactError> {
        if !self.prepared {
            return Err(ExactError::NotPrepared);
        }
        self.prepared = false;
        let d = &mut self.disturbance;
        d.compute(model, dt, lo, hi, self.steps)?;
        for j in 1..=self.steps {
            self.shift[j - 1] = d.center(j);
            self.inflate[j - 1] = d.radius(j);
        }
        self.robust = true;
        self.prepared = true;
        Ok(())
    }

    /// V and grad V at `x` (module docs).
    ///
    /// # Errors
    /// [`ExactError::NotPrepared`], or [`ExactError::NonFinite`] for a non-finite state (or a
    /// non-finite result).
    pub fn query(&self, x: V) -> Result<ExactQuery<V>, ExactError> {
        if !self.prepared {
            return Err(ExactError::NotPrepared);
        }
        if !x.is_finite() {
            return Err(ExactError::NonFinite { what: "state" });
        }
        let r = self.radius;
        let first_reach = self.rule == HorizonRule::FirstReach;
        // j = 0: FRS_0(x) = {x}.
        let e = x - self.center;
        let d0 = e.length();
        let mut best = Best {
            j: 0,
            d: d0,
            dir: if d0 > 0.0 { e / d0 } else { V::ZERO },
            y: x,
            raw: d0,
            zc: self.center,
            inflate: 0.0,
        };
        if d0 > 0.0 && !(first_reach && d0 <= r) {
            // Pass 1 (first-reach rule): the first j within r. Pass 2 (full rule, or no step
            // reaches): the j of least distance.
            let passes: &[bool] = if first_reach {
                &[true, false]
            } else {
                &[false]
            };
            for &reach_pass in passes {
                self.search_pass(x, reach_pass, &mut best)?;
                if reach_pass && best.j > 0 {
                    break;
                }
            }
        }
        self.answer(&best)
    }

    /// The robust variant's Pontryagin difference at step j: the target centre and the
    /// distance's inflation (the nominal problem: the centre and 0).
    fn target_at(&self, j: usize) -> (V, f64) {
        if self.robust {
            (self.center - self.shift[j - 1], self.inflate[j - 1])
        } else {
            (self.center, 0.0)
        }
    }

    /// One pass of [`ExactBrt::query`]'s search over j = 1..=steps, improving `best`: the
    /// first j within r (`reach_pass`) or the j of least distance. A step is skipped without
    /// GJK when the separating-hyperplane bound d.(y - x_int) - sum |d.g_i| <= dist(y, Z_j) (d
    /// the last unit direction from Z to the query point) already rules it out.
    fn search_pass(&self, x: V, reach_pass: bool, best: &mut Best<V>) -> Result<(), ExactError> {
        let r = self.radius;
        let mut warm: Option<V> = None;
        let mut bound_dir = best.dir;
        let mut gen_scale = 0.0;
        for j in 1..=self.steps {
            let Some(frs0) = self.tube.frs(j) else {
                return Err(ExactError::NotPrepared);
            };
            let (zc, inflate) = self.target_at(j);
            gen_scale += frs0.generators[j - 1].norm_l1();
            let y = self.powers[j - 1] * x + frs0.center;
            let z = ZonoRef::new(zc, frs0.generators);
            let lower = bound_dir.dot(y - zc)
                - frs0
                    .generators
                    .iter()
                    .map(|g| bound_dir.dot(*g).abs())
                    .sum::<f64>();
            let cut = if reach_pass { r } else { best.d };
            if lower + inflate > cut * (1.0 + 1e-12) {
                continue;
            }
            let scale = (y - zc).length() + gen_scale;
            let q = z.distance_query(y, warm, Some(scale))?;
            warm = if q.inside { None } else { Some(-q.direction) };
            if !q.inside {
                bound_dir = q.direction;
            }
            let dq = q.distance + inflate;
            if dq < best.d && (!reach_pass || dq <= r) {
                *best = Best {
                    j,
                    d: dq,
                    raw: q.distance,
                    dir: q.direction,
                    y,
                    zc,
                    inflate,
                };
            }
            // Nothing later can beat 0 (ties go to the earliest j; the inflation never
            // shrinks with j); the first-reach pass stops at the first step within r.
            if q.inside || (reach_pass && dq <= r) {
                break;
            }
        }
        Ok(())
    }

    /// [`ExactBrt::query`]'s answer from the selected step: the signed value (the depth inside
    /// the FRS) and its gradient through A_d^j.
    fn answer(&self, best: &Best<V>) -> Result<ExactQuery<V>, ExactError> {
        let r = self.radius;
        let inside = best.raw == 0.0;
        let (signed, dir) = if inside && best.j > 0 {
            let frs0 = self.tube.frs(best.j).ok_or(ExactError::NotPrepared)?;
            let (depth, normal) = ZonoRef::new(best.zc, frs0.generators).depth_normal(best.y);
            (best.inflate - depth, normal)
        } else {
            (best.d, best.dir)
        };
        let grad = if best.j == 0 {
            dir
        } else {
            self.powers[best.j - 1].transpose() * dir
        };
        if !(grad.is_finite() && signed.is_finite()) {
            return Err(ExactError::NonFinite {
                what: "exact value or gradient",
            });
        }
        Ok(ExactQuery {
            value: best.d - r,
            signed_value: signed - r,
            grad,
            step: best.j,
            inside,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::discretize::discretize;
    use crate::testutil::Rng;
    use crate::{ChainOfIntegrators4, DoubleIntegrator, DubinsCar, Dynamics};
    use glam::{DVec2, DVec3, DVec4};
    use std::prelude::rust_2024::*;

    fn di(dt: f64) -> DiscreteModel<DVec2> {
        let lin = DoubleIntegrator::default()
            .linearize(DVec2::ZERO, 0.0)
            .unwrap();
        discretize(&lin, dt).unwrap()
    }

    /// Brute force: min over j of dist(c, FRS_j(x)) - r from the edges of FRS_j(x) (2-D, every
    /// sign pattern), or -r as soon as c is inside one.
    fn brute_force_2d(
        model: &DiscreteModel<DVec2>,
        input: InputBox,
        k: usize,
        x: DVec2,
        c: DVec2,
        r: f64,
    ) -> f64 {
        let mut best = (x - c).length();
        let mut centre = x;
        let mut gens = std::vec::Vec::new();
        let mut g = model.bd * input.radius();
        for _ in 0..k {
            centre = model.ad * centre + model.bd * input.center() + model.ed;
            gens.push(g);
            g = model.ad * g;
            // Inside test: a 2-D zonotope is the intersection of the slabs normal to its
            // generators' perpendiculars (its edge normals).
            let inside = gens.iter().all(|g| {
                let n = DVec2::new(-g.y, g.x);
                (n.dot(c - centre)).abs() <= gens.iter().map(|h| n.dot(*h).abs()).sum::<f64>()
            });
            if inside {
                return -r;
            }
            let j = gens.len();
            for mask in 0..1usize << j {
                let mut v = centre;
                for (i, &g) in gens.iter().enumerate() {
                    v += if mask & (1 << i) != 0 { g } else { -g };
                }
                for (i, &g) in gens.iter().enumerate() {
                    if mask & (1 << i) != 0 {
                        let e = -g * 2.0;
                        let t = ((c - v).dot(e) / e.dot(e)).clamp(0.0, 1.0);
                        best = best.min((v + e * t - c).length());
                    }
                }
            }
        }
        best - r
    }

    #[test]
    fn value_matches_brute_force_on_small_tubes() {
        let model = di(0.05);
        let input = InputBox::symmetric(1.0).unwrap();
        let mut rng = Rng::new(81);
        let mut ex = ExactBrt::<DVec2, 8>::new();
        let c = DVec2::new(0.01, -0.02);
        let r = 0.01;
        ex.prepare(&model, input, c, r, 7, HorizonRule::Full)
            .unwrap();
        let mut inside = 0;
        for _ in 0..300 {
            let x = c + rng.vector::<DVec2>(0.3);
            let q = ex.query(x).unwrap();
            let b = brute_force_2d(&model, input, 7, x, c, r);
            inside += usize::from(q.inside);
            assert!(
                (q.value - b).abs() < 1e-9,
                "x {x:?}: exact {} vs brute {b}",
                q.value
            );
            assert!(q.value >= -r && q.signed_value <= q.value + 1e-15);
        }
        assert!(
            inside > 10,
            "too few samples inside a reachable set: {inside}"
        );
    }

    /// Central differences of the signed extension at x, where the selected step is the same
    /// at x and at every probe (away from ties between steps).
    fn check_gradient<V: Vector, const K: usize>(ex: &ExactBrt<V, K>, x: V, h: f64) -> bool {
        let q = ex.query(x).unwrap();
        let mut fd = V::ZERO;
        for i in 0..V::DIM {
            let e = V::unit(i) * h;
            let (a, b) = (ex.query(x + e).unwrap(), ex.query(x - e).unwrap());
            if a.step != q.step || b.step != q.step || a.inside != q.inside || b.inside != q.inside
            {
                return false;
            }
            fd[i] = (a.signed_value - b.signed_value) / (2.0 * h);
        }
        let err = (fd - q.grad).length();
        assert!(
            err <= 1e-5 * (1.0 + q.grad.length()),
            "x {x:?}: grad {:?} vs finite differences {fd:?} (step {}, inside {})",
            q.grad,
            q.step,
            q.inside
        );
        true
    }

    #[test]
    fn gradient_matches_finite_differences_in_2d_3d_4d() {
        let mut rng = Rng::new(82);
        let input = InputBox::symmetric(1.0).unwrap();
        // 2-D, both rules, outside and inside.
        let model = di(0.01);
        let mut ex2 = ExactBrt::<DVec2, 64>::new();
        let (mut checked, mut inside) = (0, 0);
        for rule in [HorizonRule::Full, HorizonRule::FirstReach] {
            ex2.prepare(&model, input, DVec2::ZERO, 0.02, 50, rule)
                .unwrap();
            for _ in 0..300 {
                let x = rng.vector::<DVec2>(0.4);
                if check_gradient(&ex2, x, 1e-7) {
                    checked += 1;
                    inside += usize::from(ex2.query(x).unwrap().inside);
                }
            }
        }
        assert!(
            checked > 400 && inside > 20,
            "{checked} checked, {inside} inside"
        );
        // 3-D: the Dubins car linearised at a heading.
        let car = DubinsCar::default();
        let x0 = DVec3::new(-2.0, 0.5, 0.5);
        let m3 = discretize(&car.linearize(x0, 0.0).unwrap(), 0.01).unwrap();
        let mut ex3 = ExactBrt::<DVec3, 64>::new();
        ex3.prepare(&m3, car.input_box(), x0, 0.05, 40, HorizonRule::Full)
            .unwrap();
        let mut checked3 = 0;
        for _ in 0..200 {
            let x = x0 + rng.vector::<DVec3>(0.3);
            checked3 += usize::from(check_gradient(&ex3, x, 1e-7));
        }
        assert!(checked3 > 100, "{checked3}");
        // 4-D: the chain of four integrators.
        let chain = ChainOfIntegrators4::default();
        let m4 = discretize(&chain.linearize(DVec4::ZERO, 0.0).unwrap(), 0.02).unwrap();
        let mut ex4 = ExactBrt::<DVec4, 64>::new();
        ex4.prepare(
            &m4,
            chain.input_box(),
            DVec4::ZERO,
            0.05,
            30,
            HorizonRule::Full,
        )
        .unwrap();
        let mut checked4 = 0;
        for _ in 0..100 {
            let x = rng.vector::<DVec4>(0.2);
            checked4 += usize::from(check_gradient(&ex4, x, 1e-7));
        }
        assert!(checked4 > 50, "{checked4}");
    }

    #[test]
    fn first_reach_stops_at_the_first_step_within_r() {
        let model = di(0.01);
        let input = InputBox::symmetric(1.0).unwrap();
        let mut full = ExactBrt::<DVec2, 64>::new();
        let mut first = ExactBrt::<DVec2, 64>::new();
        full.prepare(&model, input, DVec2::ZERO, 0.1, 60, HorizonRule::Full)
            .unwrap();
        first
            .prepare(&model, input, DVec2::ZERO, 0.1, 60, HorizonRule::FirstReach)
            .unwrap();
        let x = DVec2::new(0.2, -0.6);
        let (a, b) = (full.query(x).unwrap(), first.query(x).unwrap());
        assert!(
            b.value <= 0.0 && b.step < a.step && a.value < b.value,
            "first reach {b:?}, full {a:?}"
        );
        // No earlier step is within r.
        let mut one = ExactBrt::<DVec2, 64>::new();
        for j in 1..b.step {
            one.prepare(&model, input, DVec2::ZERO, 0.1, j, HorizonRule::Full)
                .unwrap();
            assert!(
                one.query(x).unwrap().value > 0.0,
                "step {j} already reaches"
            );
        }
    }

    #[test]
    fn bad_input_is_a_typed_error() {
        let model = di(0.01);
        let input = InputBox::symmetric(1.0).unwrap();
        let mut ex = ExactBrt::<DVec2, 8>::new();
        assert_eq!(ex.query(DVec2::ZERO), Err(ExactError::NotPrepared));
        assert_eq!(
            ex.prepare(&model, input, DVec2::ZERO, 0.1, 9, HorizonRule::Full),
            Err(ExactError::HorizonAboveCapacity {
                steps: 9,
                capacity: 8
            })
        );
        assert_eq!(
            ex.prepare(&model, input, DVec2::ZERO, 0.1, 0, HorizonRule::Full),
            Err(ExactError::ZeroHorizon)
        );
        assert_eq!(
            ex.prepare(&model, input, DVec2::ZERO, 0.0, 4, HorizonRule::Full),
            Err(ExactError::InvalidRadius { radius: 0.0 })
        );
        assert!(matches!(
            ex.prepare(
                &model,
                input,
                DVec2::new(f64::NAN, 0.0),
                0.1,
                4,
                HorizonRule::Full
            ),
            Err(ExactError::NonFinite { .. })
        ));
        let mut bad = model;
        bad.ad.x_axis.x = f64::INFINITY;
        assert!(matches!(
            ex.prepare(&bad, input, DVec2::ZERO, 0.1, 4, HorizonRule::Full),
            Err(ExactError::NonFinite { .. })
        ));
        ex.prepare(&model, input, DVec2::ZERO, 0.1, 4, HorizonRule::Full)
            .unwrap();
        assert_eq!(
            ex.query(DVec2::new(0.0, f64::INFINITY)),
            Err(ExactError::NonFinite { what: "state" })
        );
        let msg = ExactError::HorizonAboveCapacity {
            steps: 9,
            capacity: 8,
        }
        .to_string();
        assert!(msg.contains("9") && msg.contains("8"), "{msg}");
        // x = x_int exactly: V = -r, zero gradient, no error.
        let q = ex.query(DVec2::ZERO).unwrap();
        assert_eq!((q.value, q.grad, q.step), (-0.1, DVec2::ZERO, 0));
    }
}
