//! The forward reachable tube (section 4.1, eq. 17) and the intermediate target (section 4.2,
//! eq. 19; Algorithm 1, lines 4–9).
//!
//! From a point x0 the recurrence X_{j+1} = A_d X_j + B_d U + E_d (eq. 17) gives zonotopes
//!
//! ```text
//! FRS_j = { c_j + sum_{i<j} alpha_i g_i },   c_j = A_d c_{j-1} + B_d u_c + E_d,  c_0 = x0,
//!                                           g_i = A_d^i B_d u_r,
//! ```
//!
//! where U = [u_c - u_r, u_c + u_r]. FRS_j uses the first j generators, so all k sets share one
//! array of k generators and the tube stores k centres and k generators: O(k) memory, no
//! allocation. Generator g_i multiplies the input applied i steps before the end, so a point with
//! coefficients alpha is reached by the admissible inputs u_t = u_c + u_r alpha_{j-1-t},
//! t = 0..j-1 (the "inverse problem" of the paper's section 3.1;
//! controller/core/DERIVATIONS.md, section 2).
//!
//! No order reduction is applied, as in the paper ("such order reduction is not conducted");
//! [`crate::zonotope::Zonotope::reduce`] is available for sets that do not need the input
//! sequence.

use crate::discretize::DiscreteModel;
use crate::zonotope::{DistanceQuery, ZonoRef, ZonotopeError};
use crate::{InputBox, Matrix, Vector};
use core::fmt;
use heapless::Vec as HVec;

/// Why the forward tube or the intermediate target could not be computed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FrtError {
    /// The horizon k is 0.
    ZeroHorizon,
    /// The horizon k exceeds the compiled capacity `K`.
    HorizonAboveCapacity {
        /// The horizon asked for.
        k: usize,
        /// The compiled capacity.
        capacity: usize,
    },
    /// A state, target or model entry is NaN or infinite.
    NonFinite {
        /// Which value.
        what: &'static str,
    },
    /// The intermediate target was asked for before any tube was computed.
    NotComputed,
    /// A zonotope operation failed (cannot happen with a tube's own buffers; reported, not
    /// hidden).
    Zonotope(ZonotopeError),
}

impl fmt::Display for FrtError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::ZeroHorizon => write!(f, "FRT horizon k is 0; it must be at least 1 step"),
            Self::HorizonAboveCapacity { k, capacity } => write!(
                f,
                "FRT horizon k = {k} exceeds the compiled capacity of {capacity} steps; \
                 use k <= {capacity} or build with a larger capacity"
            ),
            Self::NonFinite { what } => write!(f, "{what} is not finite (NaN or infinite)"),
            Self::NotComputed => {
                write!(
                    f,
                    "no forward tube has been computed yet; call compute() first"
                )
            }
            Self::Zonotope(e) => write!(f, "zonotope operation failed: {e}"),
        }
    }
}

impl core::error::Error for FrtError {}

impl From<ZonotopeError> for FrtError {
    fn from(e: ZonotopeError) -> Self {
        Self::Zonotope(e)
    }
}

/// The forward reachable tube FRS_1..FRS_k of a discrete affine model from a point, for horizons
/// up to the compiled capacity `K`. Create once, then [`ForwardTube::compute`] at every replan.
///
/// ```
/// use glam::DVec2;
/// use zonoreach_core::discretize::discretize;
/// use zonoreach_core::frt::{ForwardTube, IntermediateTarget, simulate_inputs};
/// use zonoreach_core::{DoubleIntegrator, Dynamics};
///
/// // Algorithm 1, lines 2-9, for the double integrator at x0 = (0.5, 0.25): k = 50 steps of
/// // 10 ms, then x_int for the target at the origin.
/// let (plant, x0) = (DoubleIntegrator::default(), DVec2::new(0.5, 0.25));
/// let model = discretize(&plant.linearize(x0, 0.0)?, 0.01)?;
/// let mut tube = ForwardTube::<DVec2, 64>::new();
/// tube.compute(&model, x0, plant.input_box(), 50)?;
/// assert_eq!(tube.horizon(), 50);
/// // Braking at full input for 0.5 s ends at (0.5 + 0.125 - 0.125, 0.25 - 0.5): in FRS_50.
/// assert!(tube.contains(DVec2::new(0.5, -0.25))?);
/// // The origin is out of reach in 0.5 s (the position cannot go below 0.5): x_int is the
/// // tube's closest point to it, with the admissible inputs that reach it.
/// let mut x_int = IntermediateTarget::new();
/// tube.intermediate_target(DVec2::ZERO, &mut x_int)?;
/// assert!(!x_int.target_in_frt && x_int.distance >= 0.5);
/// assert_eq!(x_int.inputs.len(), x_int.step);
/// assert!(x_int.inputs.iter().all(|u| u.abs() <= 1.0 + 1e-12));
/// let end = simulate_inputs(&model, x0, &x_int.inputs);
/// assert!((end - x_int.point).length() < 1e-9);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Memory
/// `size_of::<ForwardTube<V, K>>()` is about `K * (2 * size_of::<V>() + 8)` bytes: 5 KiB for 2-D
/// with K = 128, 7 KiB for 3-D. Everything is inline; nothing is allocated.
#[derive(Debug, Clone)]
pub struct ForwardTube<V: Vector, const K: usize> {
    k: usize,
    /// centers[j - 1] is the centre of FRS_j.
    centers: [V; K],
    /// generators[i] = A_d^i B_d u_r.
    generators: [V; K],
    input: Option<InputBox>,
    /// Scratch coefficients of the latest projection.
    alpha: [f64; K],
}

impl<V: Vector, const K: usize> Default for ForwardTube<V, K> {
    fn default() -> Self {
        Self::new()
    }
}

/// The intermediate target x_int of eq. (19) with the FRS it lies on and the inputs that reach it.
#[derive(Debug, Clone, PartialEq)]
pub struct IntermediateTarget<V, const K: usize> {
    /// x_int: the target itself if it lies in the tube (Algorithm 1, line 6), else the point of
    /// the tube closest to it (line 8, eq. 19).
    pub point: V,
    /// j: the FRS (1..=k) that holds x_int; the first one when several do.
    pub step: usize,
    /// ||x_int - x_target|| (0 when the target is in the tube).
    pub distance: f64,
    /// The robust variant's bound on the distance under any disturbance, min over j of
    /// d_j + R_j
    /// ([`ForwardTube::robust_intermediate_target`]); `distance` in the nominal tube.
    pub robust_distance: f64,
    /// Whether the target lies in the tube (Algorithm 1, line 5).
    pub target_in_frt: bool,
    /// The goal centre FRS_`step` was compared with: the target (a static target), or the
    /// moving target's centre at that step ([`ForwardTube::moving_intermediate_target`]).
    pub goal: V,
    /// The admissible input sequence u_0..u_{j-1} (each in U) that takes the discrete model from
    /// x0 to x_int in j steps.
    pub inputs: HVec<f64, K>,
    /// How many FRSs were projected with GJK (1..=k); the others were ruled out by a
    /// separating hyperplane.
    pub projections: usize,
}

impl<V: Vector, const K: usize> IntermediateTarget<V, K> {
    /// An empty result, to be filled by [`ForwardTube::intermediate_target`].
    #[must_use]
    pub fn new() -> Self {
        Self {
            point: V::ZERO,
            step: 0,
            distance: f64::INFINITY,
            robust_distance: f64::INFINITY,
            target_in_frt: false,
            goal: V::ZERO,
            inputs: HVec::new(),
            projections: 0,
        }
    }
}

impl<V: Vector, const K: usize> Default for IntermediateTarget<V, K> {
    fn default() -> Self {
        Self::new()
    }
}

impl<V: Vector, const K: usize> ForwardTube<V, K> {
    /// An empty tube with capacity `K` steps.
    #[must_use]
    pub fn new() -> Self {
        Self {
            k: 0,
            centers: [V::ZERO; K],
            generators: [V::ZERO; K],
            input: None,
            alpha: [0.0; K],
        }
    }

    /// The compiled capacity `K`.
    #[must_use]
    pub const fn capacity(&self) -> usize {
        K
    }

    /// The horizon k of the last computed tube (0 before the first).
    #[must_use]
    pub fn horizon(&self) -> usize {
        self.k
    }

    /// Computes FRS_1..FRS_k of `model` from `x0` with inputs in `input` (eq. 17).
    ///
    /// # Errors
    /// [`FrtError::ZeroHorizon`], [`FrtError::HorizonAboveCapacity`], or
    /// [`FrtError::NonFinite`] for a non-finite x0 or model (the tube is then left empty).
    pub fn compute(
        &mut self,
        model: &DiscreteModel<V>,
        x0: V,
        input: InputBox,
        k: usize,
    ) -> Result<(), FrtError> {
        if k == 0 {
            return Err(FrtError::ZeroHorizon);
        }
        if k > K {
            return Err(FrtError::HorizonAboveCapacity { k, capacity: K });
        }
        if !x0.is_finite() {
            return Err(FrtError::NonFinite {
                what: "initial state x0",
            });
        }
        if !(model.ad.is_finite() && model.bd.is_finite() && model.ed.is_finite()) {
            return Err(FrtError::NonFinite {
                what: "discrete model (A_d, B_d, E_d)",
            });
        }
        self.k = 0;
        let drift = model.bd * input.center() + model.ed;
        let mut c = x0;
        let mut g = model.bd * input.radius();
        for j in 0..k {
            c = model.ad * c + drift;
            self.centers[j] = c;
            self.generators[j] = g;
            g = model.ad * g;
        }
        if !(c.is_finite() && self.generators[k - 1].is_finite()) {
            return Err(FrtError::NonFinite {
                what: "propagated reachable set",
            });
        }
        self.k = k;
        self.input = Some(input);
        Ok(())
    }

    /// FRS_j for 1 <= j <= k, as a borrowed zonotope (`None` outside that range).
    #[must_use]
    pub fn frs(&self, j: usize) -> Option<ZonoRef<'_, V>> {
        if j == 0 || j > self.k {
            return None;
        }
        Some(ZonoRef::new(self.centers[j - 1], &self.generators[..j]))
    }

    /// Whether `x` lies in some FRS of the tube (Algorithm 1, line 5).
    ///
    /// # Errors
    /// [`FrtError::NotComputed`] before the first tube, [`FrtError::NonFinite`] for a bad point.
    pub fn contains(&self, x: V) -> Result<bool, FrtError> {
        if self.k == 0 {
            return Err(FrtError::NotComputed);
        }
        for j in 1..=self.k {
            let z = ZonoRef::new(self.centers[j - 1], &self.generators[..j]);
            if z.contains(x).map_err(|_| FrtError::NonFinite {
                what: "query point",
            })? {
                return Ok(true);
            }
        }
        Ok(false)
    }

    /// The intermediate target of eq. (19) for `target`, written into `out` (Algorithm 1,
    /// lines 5–9): the first FRS that contains the target gives x_int = x_target; otherwise x_int
    /// is the closest point over all FRSs, the earliest j on exact ties. FRS_k is projected
    /// first; an earlier FRS is projected with GJK (warm-started from the previous direction)
    /// only if its separating-hyperplane lower bound does not already rule it out.
    ///
    /// # Errors
    /// [`FrtError::NotComputed`] before the first tube, [`FrtError::NonFinite`] for a non-finite
    /// target.
    pub fn intermediate_target(
        &mut self,
        target: V,
        out: &mut IntermediateTarget<V, K>,
    ) -> Result<(), FrtError> {
        let Some(input) = self.input.filter(|_| self.k > 0) else {
            return Err(FrtError::NotComputed);
        };
        if !target.is_finite() {
            return Err(FrtError::NonFinite { what: "target" });
        }
        out.distance = f64::INFINITY;
        out.target_in_frt = false;
        out.step = 0;
        out.inputs.clear();
        out.projections = 1;
        // Distance queries; the coefficients only for the winner. FRS_k first: far from the
        // target the last set is usually the closest, and its separating hyperplane then rules
        // out most earlier sets without GJK (the bound below), which leaves one projection
        // instead of k. The result is that of projecting every set in order, up to GJK's
        // stopping and containment tolerances (which decide near-ties and boundary cases).
        let k = self.k;
        let total_scale: f64 = self.generators[..k].iter().map(|g| g.norm_l1()).sum();
        let last = ZonoRef::new(self.centers[k - 1], &self.generators[..k]);
        let qk = last.distance_query(
            target,
            None,
            Some((self.centers[k - 1] - target).length() + total_scale),
        )?;
        let mut best: (usize, DistanceQuery<V>) = (k, qk);
        let mut best_d = qk.distance;
        // Lower bound for FRS_j from a unit direction d pointing from a set towards the target:
        // dist(target, FRS_j) >= d.(target - c_j) - sum_{i<j} |d.g_i|. `bound_sum` is that sum
        // for the current j and d (recomputed when d changes).
        let mut bound_dir = if qk.inside { None } else { Some(qk.direction) };
        let mut bound_sum = 0.0;
        let mut warm = bound_dir.map(|d| -d);
        let mut gen_scale = 0.0; // sum over i < j of ||g_i||_1
        for j in 1..k {
            let g = self.generators[j - 1];
            gen_scale += g.norm_l1();
            let scale = (self.centers[j - 1] - target).length() + gen_scale;
            if let Some(d) = bound_dir {
                bound_sum += d.dot(g).abs();
                let lower = d.dot(target - self.centers[j - 1]) - bound_sum;
                // The cut-off carries GJK's containment tolerance, so that a set GJK would call
                // a tie (or "inside" when FRS_k holds the target) is never skipped.
                if lower > best_d + CUT_REL_TOL * scale {
                    continue;
                }
            }
            let z = ZonoRef::new(self.centers[j - 1], &self.generators[..j]);
            let q = z.distance_query(target, warm, Some(scale))?;
            out.projections += 1;
            warm = if q.inside { None } else { Some(-q.direction) };
            // Strictly better, or equal to FRS_k's distance: the earliest j wins ties.
            if q.distance < best_d || (q.distance == best_d && best.0 == k) {
                best = (j, q);
                best_d = q.distance;
            }
            if q.inside {
                break;
            }
            bound_dir = Some(q.direction);
            bound_sum = self.generators[..j]
                .iter()
                .map(|h| q.direction.dot(*h).abs())
                .sum();
        }
        let (j, q) = best;
        self.write_target(j, &q, target, input, out);
        Ok(())
    }

    /// Writes the closest point of FRS_`j` to `target` from its distance query `q` into `out`:
    /// the point (the target itself when inside), the distance, the step, and the input
    /// sequence from the point's coefficients (eq. 19's inverse problem).
    fn write_target(
        &mut self,
        j: usize,
        q: &DistanceQuery<V>,
        target: V,
        input: InputBox,
        out: &mut IntermediateTarget<V, K>,
    ) {
        let z = ZonoRef::new(self.centers[j - 1], &self.generators[..j]);
        let point = z.coefficients(q, &mut self.alpha[..j]);
        out.point = if q.inside { target } else { point };
        out.distance = if q.inside {
            0.0
        } else {
            (point - target).length()
        };
        out.robust_distance = out.distance;
        out.step = j;
        out.target_in_frt = q.inside;
        out.goal = target;
        out.inputs.clear();
        for t in 0..j {
            // Cannot fail: j <= k <= K.
            let _ = out
                .inputs
                .push(input.from_coefficient(self.alpha[j - 1 - t]));
        }
    }
}

impl<V: Vector, const K: usize> ForwardTube<V, K> {
    /// The closest point of one set, FRS_`j` (1 <= j <= k), to `target`, written into `out` as
    /// an intermediate target (eq. 19 restricted to that set): the point, its distance, the
    /// input sequence that reaches it, `target_in_frt` if the set holds the target.
    ///
    /// # Errors
    /// [`FrtError::NotComputed`] before the first tube or for j outside 1..=k,
    /// [`FrtError::NonFinite`] for a non-finite target.
    pub fn set_target(
        &mut self,
        j: usize,
        target: V,
        out: &mut IntermediateTarget<V, K>,
    ) -> Result<(), FrtError> {
        let Some(input) = self.input.filter(|_| (1..=self.k).contains(&j)) else {
            return Err(FrtError::NotComputed);
        };
        if !target.is_finite() {
            return Err(FrtError::NonFinite { what: "target" });
        }
        let scale: f64 = (self.centers[j - 1] - target).length()
            + self.generators[..j]
                .iter()
                .map(|g| g.norm_l1())
                .sum::<f64>();
        let z = ZonoRef::new(self.centers[j - 1], &self.generators[..j]);
        let q = z.distance_query(target, None, Some(scale))?;
        out.projections = 1;
        self.write_target(j, &q, target, input, out);
        Ok(())
    }
}

impl<V: Vector, const K: usize> ForwardTube<V, K> {
    /// The robust variant's intermediate target (module docs of [`crate::disturbance`]). For
    /// each FRS_j: d_j, the distance from the goal centre shifted by the disturbance's centre,
    /// c - c_{D_j}, to the nominal FRS_j, and s_j = d_j + R_j (R_j bounds the disturbance's spread
    /// around its centre), an upper bound on the distance from c at which the state lands at step
    /// j whatever the disturbance. x_int is the closest point of the step of least d_j (the
    /// earliest on ties) plus c_{D_j}, with `distance` = d_j and `inputs` reaching the nominal
    /// point, as in the nominal tube; `robust_distance` = min over j of s_j, so that "the goal
    /// is in the FRT" (`robust_distance` <= the goal radius) means robustly inside. (Choosing
    /// x_int by s_j instead would favour the first steps, where R_j is small: an open-loop worst
    /// case that the replanning feedback does not face; on the pendulum it stalled the run.)
    /// A step is projected only if the last separating hyperplane's lower bound on d_j leaves
    /// it able to improve the least d_j or the least s_j.
    ///
    /// # Errors
    /// As [`ForwardTube::intermediate_target`]; [`FrtError::NotComputed`] also when
    /// `disturbance` holds fewer steps than the tube.
    pub fn robust_intermediate_target<const G: usize>(
        &mut self,
        target: V,
        disturbance: &crate::disturbance::DisturbanceTube<V, K, G>,
        out: &mut IntermediateTarget<V, K>,
    ) -> Result<(), FrtError> {
        let Some(input) = self.input.filter(|_| self.k > 0) else {
            return Err(FrtError::NotComputed);
        };
        if disturbance.horizon() < self.k {
            return Err(FrtError::NotComputed);
        }
        if !target.is_finite() {
            return Err(FrtError::NonFinite { what: "target" });
        }
        out.target_in_frt = false;
        out.inputs.clear();
        out.projections = 0;
        let k = self.k;
        // FRS_k first, as in the nominal search: far from the goal it is usually the closest,
        // and its separating hyperplane then rules out most earlier steps without GJK (a step
        // is skipped when the lower bound on its d_j leaves it able to improve neither the least
        // d_j nor the least s_j).
        let total_scale: f64 = self.generators[..k].iter().map(|g| g.norm_l1()).sum();
        let project = |j: usize, warm: Option<V>, scale: f64| {
            let shifted = target - disturbance.center(j);
            let z = ZonoRef::new(self.centers[j - 1], &self.generators[..j]);
            let scale = (self.centers[j - 1] - shifted).length() + scale;
            z.distance_query(shifted, warm, Some(scale))
        };
        let qk = project(k, None, total_scale)?;
        out.projections = 1;
        let mut best: (usize, DistanceQuery<V>) = (k, qk);
        let mut robust = qk.distance + disturbance.radius(k);
        let mut bound_dir = if qk.inside { None } else { Some(qk.direction) };
        let mut warm = bound_dir.map(|d| -d);
        let mut gen_scale = 0.0;
        for j in 1..k {
            gen_scale += self.generators[j - 1].norm_l1();
            let shifted = target - disturbance.center(j);
            if let Some(d) = bound_dir {
                let lower = d.dot(shifted - self.centers[j - 1])
                    - self.generators[..j]
                        .iter()
                        .map(|g| d.dot(*g).abs())
                        .sum::<f64>();
                let scale = (self.centers[j - 1] - shifted).length() + gen_scale;
                let slack = CUT_REL_TOL * scale;
                if lower > best.1.distance + slack && lower + disturbance.radius(j) > robust + slack
                {
                    continue;
                }
            }
            let q = project(j, warm, gen_scale)?;
            out.projections += 1;
            warm = if q.inside { None } else { Some(-q.direction) };
            bound_dir = if q.inside { None } else { Some(q.direction) };
            robust = robust.min(q.distance + disturbance.radius(j));
            // Strictly better, or equal to FRS_k's: the earliest j wins ties.
            if q.distance < best.1.distance || (q.distance == best.1.distance && best.0 == k) {
                best = (j, q);
            }
        }
        let (j, q) = best;
        let shifted = target - disturbance.center(j);
        let z = ZonoRef::new(self.centers[j - 1], &self.generators[..j]);
        let point = z.coefficients(&q, &mut self.alpha[..j]);
        let nominal = if q.inside { shifted } else { point };
        out.point = nominal + disturbance.center(j);
        out.distance = if q.inside { 0.0 } else { q.distance };
        out.robust_distance = robust;
        out.step = j;
        out.target_in_frt = q.inside;
        out.goal = target;
        for t in 0..j {
            // Cannot fail: j <= k <= K.
            let _ = out
                .inputs
                .push(input.from_coefficient(self.alpha[j - 1 - t]));
        }
        Ok(())
    }
}

impl<V: Vector, const K: usize> ForwardTube<V, K> {
    /// Eq. (19) for a moving target: FRS_j is compared with the ball of `radius`
    /// around `goal(j)`, the target's centre at the time of step j (t + j dt). The first step
    /// whose FRS meets its ball is the intercept: `step` = j*, `goal` = `goal(j*)`,
    /// `target_in_frt` set and `distance` = dist(goal(j*), FRS_j*) (<= `radius`). When no FRS
    /// meets its ball, x_int is the point of the tube closest to its own step's centre: the step
    /// of least dist(goal(j), FRS_j) (the earliest on ties), `goal` that step's centre. Every
    /// step is projected in order, FRS_1 first (the per-step centres leave no common separating
    /// hyperplane to skip steps with); the search stops at the intercept. `inputs` reach the
    /// closest point of FRS_`step`, as in [`ForwardTube::intermediate_target`], which the static
    /// target keeps (its arithmetic unchanged).
    ///
    /// # Errors
    /// [`FrtError::NotComputed`] before [`ForwardTube::compute`], [`FrtError::NonFinite`] for a
    /// non-finite centre or radius, or the zonotope query's failure.
    pub fn moving_intermediate_target(
        &mut self,
        goal: impl Fn(usize) -> V,
        radius: f64,
        out: &mut IntermediateTarget<V, K>,
    ) -> Result<(), FrtError> {
        let Some(input) = self.input.filter(|_| self.k > 0) else {
            return Err(FrtError::NotComputed);
        };
        if !radius.is_finite() {
            return Err(FrtError::NonFinite { what: "target" });
        }
        out.distance = f64::INFINITY;
        out.target_in_frt = false;
        out.step = 0;
        out.inputs.clear();
        out.projections = 0;
        let k = self.k;
        let mut best: Option<(usize, V, DistanceQuery<V>, f64)> = None;
        let mut warm = None;
        let mut gen_scale = 0.0;
        for j in 1..=k {
            let c = goal(j);
            if !c.is_finite() {
                return Err(FrtError::NonFinite { what: "target" });
            }
            gen_scale += self.generators[j - 1].norm_l1();
            let z = ZonoRef::new(self.centers[j - 1], &self.generators[..j]);
            let scale = (self.centers[j - 1] - c).length() + gen_scale;
            let q = z.distance_query(c, warm, Some(scale))?;
            out.projections += 1;
            warm = if q.inside { None } else { Some(-q.direction) };
            let d = if q.inside { 0.0 } else { q.distance };
            if d <= radius {
                // Line 5 for the moving ball: the earliest step that meets it.
                best = Some((j, c, q, d));
                out.target_in_frt = true;
                break;
            }
            if best.as_ref().is_none_or(|b| d < b.3) {
                best = Some((j, c, q, d));
            }
        }
        let Some((j, c, q, d)) = best else {
            return Err(FrtError::NotComputed);
        };
        let z = ZonoRef::new(self.centers[j - 1], &self.generators[..j]);
        let point = z.coefficients(&q, &mut self.alpha[..j]);
        out.point = if q.inside { c } else { point };
        out.distance = d;
        out.robust_distance = d;
        out.step = j;
        out.goal = c;
        for t in 0..j {
            // Cannot fail: j <= k <= K.
            let _ = out
                .inputs
                .push(input.from_coefficient(self.alpha[j - 1 - t]));
        }
        Ok(())
    }
}

/// Relative slack (times the problem's length scale) of the lower-bound skip in
/// [`ForwardTube::intermediate_target`]: GJK's containment tolerance, 1e-11, times 10.
const CUT_REL_TOL: f64 = 1e-10;

/// Applies an input sequence to the discrete model from `x0`: the state after the last input.
#[must_use]
pub fn simulate_inputs<V: Vector>(model: &DiscreteModel<V>, x0: V, inputs: &[f64]) -> V {
    inputs.iter().fold(x0, |x, &u| model.step(x, u))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::discretize::discretize;
    use crate::testutil::Rng;
    use crate::{DoubleIntegrator, DubinsCar, Dynamics, Pendulum, PendulumGravity};
    use glam::{DMat2, DVec2, DVec3};
    use std::prelude::rust_2024::*;

    fn di_model() -> DiscreteModel<DVec2> {
        let lin = DoubleIntegrator::default()
            .linearize(DVec2::new(0.5, 0.25), 0.0)
            .unwrap();
        discretize(&lin, 0.01).unwrap()
    }

    fn di_input() -> InputBox {
        DoubleIntegrator::default().input_box()
    }

    #[test]
    fn frs_sets_match_step_by_step_propagation() {
        // Eq. (17) by explicit zonotope operations: X_{j+1} = A_d X_j + B_d U + E_d.
        use crate::zonotope::Zonotope;
        let lin = DubinsCar::default()
            .linearize(DVec3::new(-2.0, 0.5, 0.5), 0.2)
            .unwrap();
        let model = discretize(&lin, 0.01).unwrap();
        let u = InputBox::new(-1.0, 0.5).unwrap();
        let mut tube = ForwardTube::<DVec3, 16>::new();
        tube.compute(&model, DVec3::new(-2.0, 0.5, 0.5), u, 12)
            .unwrap();
        let mut x = Zonotope::<DVec3, 16>::point(DVec3::new(-2.0, 0.5, 0.5)).unwrap();
        let mut rng = Rng::new(3);
        for j in 1..=12 {
            x.affine_map(model.ad, model.ed);
            x.add_input_box(model.bd, u).unwrap();
            let frs = tube.frs(j).unwrap();
            for _ in 0..50 {
                let d: DVec3 = rng.vector(1.0);
                assert!((frs.support(d) - x.support(d)).abs() < 1e-13, "FRS_{j}");
            }
        }
        assert!(tube.frs(0).is_none() && tube.frs(13).is_none());
    }

    fn check_inputs_land<V: Vector, const K: usize>(
        model: &DiscreteModel<V>,
        x0: V,
        u: InputBox,
        it: &IntermediateTarget<V, K>,
    ) {
        assert_eq!(it.inputs.len(), it.step);
        assert!(it.inputs.iter().all(|&v| u.contains(v)), "inputs outside U");
        let x = simulate_inputs(model, x0, &it.inputs);
        assert!(
            (x - it.point).length() <= 1e-9,
            "inputs land at {x:?}, x_int {:?}",
            it.point
        );
    }

    #[test]
    fn double_integrator_intermediate_target_is_reached_by_its_inputs() {
        let model = di_model();
        let u = DoubleIntegrator::default().input_box();
        let x0 = DVec2::new(0.5, 0.25);
        let mut tube = ForwardTube::<DVec2, 64>::new();
        tube.compute(&model, x0, u, 50).unwrap();
        let mut it = IntermediateTarget::new();
        tube.intermediate_target(DVec2::ZERO, &mut it).unwrap();
        assert!(!it.target_in_frt);
        check_inputs_land(&model, x0, u, &it);
        // It is the closest point over all FRSs: no FRS is closer (distance computed separately).
        for j in 1..=50 {
            let d = tube.frs(j).unwrap().distance(DVec2::ZERO).unwrap();
            assert!(
                d >= it.distance - 1e-12,
                "FRS_{j} is closer: {d} < {}",
                it.distance
            );
        }
        assert!((it.point.length() - it.distance).abs() < 1e-15);
        assert!(!tube.contains(DVec2::ZERO).unwrap());
    }

    #[test]
    fn target_inside_the_tube_becomes_the_intermediate_target() {
        let model = di_model();
        let u = DoubleIntegrator::default().input_box();
        let x0 = DVec2::new(0.02, 0.05);
        let mut tube = ForwardTube::<DVec2, 64>::new();
        tube.compute(&model, x0, u, 50).unwrap();
        let mut it = IntermediateTarget::new();
        tube.intermediate_target(DVec2::ZERO, &mut it).unwrap();
        assert!(it.target_in_frt);
        assert_eq!(it.point, DVec2::ZERO);
        assert_eq!(it.distance, 0.0);
        check_inputs_land(&model, x0, u, &it);
        // The first FRS that contains the target.
        assert!(
            !tube
                .frs(it.step - 1)
                .is_some_and(|z| z.contains(DVec2::ZERO).unwrap())
        );
        assert!(tube.contains(DVec2::ZERO).unwrap());
    }

    #[test]
    fn a_moving_target_is_met_at_its_first_step_or_approached_step_by_step() {
        let model = di_model();
        let u = DoubleIntegrator::default().input_box();
        let x0 = DVec2::new(0.5, 0.25);
        let mut tube = ForwardTube::<DVec2, 64>::new();
        tube.compute(&model, x0, u, 50).unwrap();
        // A fixed centre through the per-step search: the static search's answer (eq. 19).
        let (mut a, mut b) = (IntermediateTarget::new(), IntermediateTarget::new());
        let far = DVec2::new(-1.0, 0.0);
        tube.intermediate_target(far, &mut a).unwrap();
        tube.moving_intermediate_target(|_| far, 1e-3, &mut b)
            .unwrap();
        assert!(!b.target_in_frt);
        assert!(
            (a.distance - b.distance).abs() < 1e-9,
            "{} {}",
            a.distance,
            b.distance
        );
        assert!((a.point - b.point).length() < 1e-6);
        check_inputs_land(&model, x0, u, &b);
        // A centre that passes through the tube: met at the first step whose FRS comes within
        // the radius of the centre at that step (which lies outside the earlier ones' balls).
        let path = |j: usize| DVec2::new(0.9 - 0.01 * j as f64, 0.25);
        let r = 0.02;
        tube.moving_intermediate_target(path, r, &mut b).unwrap();
        assert!(b.target_in_frt);
        assert_eq!(b.goal, path(b.step));
        assert!(b.distance <= r);
        assert!(b.step > 1);
        for j in 1..b.step {
            let q = tube
                .frs(j)
                .unwrap()
                .distance_query(path(j), None, None)
                .unwrap();
            assert!(q.distance > r, "step {j} met already");
        }
    }

    #[test]
    fn random_linearisations_land_on_x_int() {
        let mut rng = Rng::new(21);
        let car = DubinsCar::default();
        let pend = Pendulum::paper(PendulumGravity::CentreOfMass);
        let mut tube3 = ForwardTube::<DVec3, 64>::new();
        let mut tube2 = ForwardTube::<DVec2, 64>::new();
        let mut it3 = IntermediateTarget::new();
        let mut it2 = IntermediateTarget::new();
        for trial in 0..40 {
            let x0 = DVec3::new(
                rng.uniform() * 3.0,
                rng.uniform() * 3.0,
                rng.uniform() * 3.0,
            );
            let model = discretize(&car.linearize(x0, rng.uniform()).unwrap(), 0.01).unwrap();
            let target: DVec3 = x0 + rng.vector::<DVec3>(if trial % 2 == 0 { 0.05 } else { 2.0 });
            let k = 1 + trial % 50;
            tube3.compute(&model, x0, car.input_box(), k).unwrap();
            tube3.intermediate_target(target, &mut it3).unwrap();
            check_inputs_land(&model, x0, car.input_box(), &it3);

            let x0 = DVec2::new(rng.uniform(), rng.uniform() * 3.0);
            let model = discretize(&pend.linearize(x0, 0.0).unwrap(), 0.01).unwrap();
            let target = x0 + rng.vector::<DVec2>(if trial % 2 == 0 { 0.01 } else { 1.0 });
            tube2.compute(&model, x0, pend.input_box(), k).unwrap();
            tube2.intermediate_target(target, &mut it2).unwrap();
            check_inputs_land(&model, x0, pend.input_box(), &it2);
        }
    }

    #[test]
    fn small_tube_matches_vertex_enumeration() {
        // k = 6: every FRS has at most 2^6 vertices; the closest vertex-hull point by brute force.
        let model = di_model();
        let u = DoubleIntegrator::default().input_box();
        let mut rng = Rng::new(22);
        let mut tube = ForwardTube::<DVec2, 8>::new();
        let mut it = IntermediateTarget::new();
        for _ in 0..50 {
            let x0 = DVec2::new(rng.uniform() * 0.01, rng.uniform() * 0.05);
            let target = x0 + rng.vector::<DVec2>(0.002);
            tube.compute(&model, x0, u, 6).unwrap();
            tube.intermediate_target(target, &mut it).unwrap();
            // Brute force: distance from target to the densest sampling of each FRS's
            // vertices and edges (all 2^j sign patterns, segments between neighbours along each
            // generator).
            let mut best = f64::INFINITY;
            for j in 1..=6 {
                let z = tube.frs(j).unwrap();
                for mask in 0..1usize << j {
                    let mut v = z.center;
                    for (i, &g) in z.generators.iter().enumerate() {
                        v += if mask & (1 << i) != 0 { g } else { -g };
                    }
                    for (i, &g) in z.generators.iter().enumerate() {
                        if mask & (1 << i) != 0 {
                            // Edge from v to v - 2g: closest point on the segment.
                            let e = -g * 2.0;
                            let t = ((target - v).dot(e) / e.dot(e)).clamp(0.0, 1.0);
                            best = best.min((v + e * t - target).length());
                        }
                    }
                }
            }
            if it.target_in_frt {
                assert_eq!(it.distance, 0.0);
            } else {
                // Outside every FRS the closest point lies on an edge of one of them.
                assert!(
                    (it.distance - best).abs() < 1e-12,
                    "{} vs {best}",
                    it.distance
                );
            }
        }
    }

    /// The reference the skipping in `intermediate_target` must reproduce: every FRS
    /// projected in order (`ZonoRef::distance`, cold GJK), the least distance, the first set
    /// holding the target.
    fn in_order<V: Vector, const K: usize>(tube: &ForwardTube<V, K>, target: V) -> (usize, f64) {
        let mut best = (0, f64::INFINITY);
        for j in 1..=tube.horizon() {
            let z = tube.frs(j).unwrap();
            if z.contains(target).unwrap() {
                return (j, 0.0);
            }
            let d = z.distance(target).unwrap();
            if d < best.1 {
                best = (j, d);
            }
        }
        best
    }

    /// A point of a random FRS of the tube, coefficients uniform in [-0.9, 0.9].
    fn random_point<V: Vector, const K: usize>(tube: &ForwardTube<V, K>, rng: &mut Rng) -> V {
        let j = 1 + ((rng.uniform() + 1.0) * 0.5 * tube.horizon() as f64) as usize;
        let z = tube.frs(j.min(tube.horizon())).unwrap();
        let alpha: std::vec::Vec<f64> = (0..z.len()).map(|_| 0.9 * rng.uniform()).collect();
        z.point_at(&alpha)
    }

    /// One tube from x0 and one target (inside a random FRS if `spread` is 0, else x0 plus up to
    /// `spread` per axis) against [`in_order`]: (1 if the target is inside, GJK projections).
    fn check_one<V: Vector>(
        model: &DiscreteModel<V>,
        x0: V,
        u: InputBox,
        k: usize,
        spread: f64,
        rng: &mut Rng,
    ) -> (usize, usize) {
        let mut tube = ForwardTube::<V, 64>::new();
        let mut it = IntermediateTarget::new();
        tube.compute(model, x0, u, k).unwrap();
        let target = if spread == 0.0 {
            random_point(&tube, rng)
        } else {
            x0 + rng.vector::<V>(spread)
        };
        tube.intermediate_target(target, &mut it).unwrap();
        let (j, d) = in_order(&tube, target);
        // Equal up to GJK's tolerances: containment is decided within 1e-11 of the problem's
        // scale (here at most a few units), so a target that close to a boundary may be "inside"
        // for one warm start and 1e-11 away for another.
        assert!(
            (it.distance - d).abs() <= 1e-12 * (1.0 + d) + 1e-10,
            "n = {}, k = {k}: {} vs {d}",
            V::DIM,
            it.distance
        );
        if it.target_in_frt != (d == 0.0) {
            assert!(
                d <= 1e-10,
                "n = {}: inside {} vs {d}",
                V::DIM,
                it.target_in_frt
            );
        } else if d == 0.0 {
            assert_eq!(it.step, j, "the first FRS that holds the target");
        } else {
            // The step found is one of least distance (the earliest, up to rounding).
            let dj = tube.frs(it.step).unwrap().distance(target).unwrap();
            assert!((dj - d).abs() <= 1e-12 * (1.0 + d));
        }
        check_inputs_land(model, x0, u, &it);
        assert!((1..=k).contains(&it.projections));
        (usize::from(d == 0.0), it.projections)
    }

    #[test]
    fn skipping_sets_gives_the_in_order_answer() {
        use crate::ChainOfIntegrators4;
        use glam::DVec4;
        let mut rng = Rng::new(23);
        let chain = ChainOfIntegrators4::new(1.0).unwrap();
        let car = DubinsCar::default();
        let mut inside = 0;
        // Far targets: GJK projections run, against the k a plain loop would run.
        let (mut far_projections, mut far_sets) = (0, 0);
        for trial in 0..120 {
            let k = 1 + trial % 40;
            // Targets inside a random FRS (so not always the last), near ones and far ones.
            let spread = [0.0, 0.05, 1.5][trial % 3];
            let x0: DVec4 = rng.vector(1.0);
            let model = discretize(&chain.linearize(x0, 0.0).unwrap(), 0.04).unwrap();
            let mut cases = [(0, 0); 3];
            cases[0] = check_one(&model, x0, chain.input_box(), k, spread, &mut rng);
            let x0 = DVec3::new(rng.uniform(), rng.uniform(), rng.uniform() * 3.0);
            let model = discretize(&car.linearize(x0, rng.uniform()).unwrap(), 0.05).unwrap();
            cases[1] = check_one(&model, x0, car.input_box(), k, spread, &mut rng);
            let x0 = DVec2::new(rng.uniform(), rng.uniform());
            cases[2] = check_one(&di_model(), x0, di_input(), k, spread, &mut rng);
            for (a, projections) in cases {
                inside += a;
                if spread > 1.0 {
                    far_projections += projections;
                    far_sets += k;
                }
            }
        }
        // Both branches were exercised, and far from the target the bound rules out most sets.
        assert!(inside > 15, "{inside} inside");
        assert!(
            4 * far_projections < far_sets,
            "{far_projections} projections for {far_sets} sets"
        );
    }

    #[test]
    fn ties_go_to_the_earliest_set() {
        // A_d = I, no input, no drift: every FRS is the point x0, at the same distance from any
        // target, and the first FRS must win (also when it holds the target).
        let model = DiscreteModel {
            ad: <DMat2 as Matrix<DVec2>>::IDENTITY,
            bd: DVec2::ZERO,
            ed: DVec2::ZERO,
            dt: 0.01,
        };
        let x0 = DVec2::new(0.3, -0.2);
        let mut tube = ForwardTube::<DVec2, 16>::new();
        let mut it = IntermediateTarget::new();
        tube.compute(&model, x0, di_input(), 12).unwrap();
        for target in [DVec2::new(1.0, 1.0), x0] {
            tube.intermediate_target(target, &mut it).unwrap();
            assert_eq!(it.step, 1, "target {target}");
            assert_eq!(it.distance, (x0 - target).length());
        }
    }

    #[test]
    fn bad_input_is_a_typed_error() {
        let model = di_model();
        let u = DoubleIntegrator::default().input_box();
        let mut tube = ForwardTube::<DVec2, 8>::new();
        let mut it = IntermediateTarget::new();
        assert_eq!(
            tube.intermediate_target(DVec2::ZERO, &mut it),
            Err(FrtError::NotComputed)
        );
        assert_eq!(
            tube.compute(&model, DVec2::ZERO, u, 0),
            Err(FrtError::ZeroHorizon)
        );
        assert_eq!(
            tube.compute(&model, DVec2::ZERO, u, 9),
            Err(FrtError::HorizonAboveCapacity { k: 9, capacity: 8 })
        );
        assert!(matches!(
            tube.compute(&model, DVec2::new(f64::NAN, 0.0), u, 5),
            Err(FrtError::NonFinite { .. })
        ));
        let mut bad = model;
        bad.bd.x = f64::INFINITY;
        assert!(matches!(
            tube.compute(&bad, DVec2::ZERO, u, 5),
            Err(FrtError::NonFinite { .. })
        ));
        tube.compute(&model, DVec2::ZERO, u, 5).unwrap();
        assert!(matches!(
            tube.intermediate_target(DVec2::new(0.0, f64::NAN), &mut it),
            Err(FrtError::NonFinite { what: "target" })
        ));
        let msg = FrtError::HorizonAboveCapacity { k: 9, capacity: 8 }.to_string();
        assert!(msg.contains("k = 9") && msg.contains("8"), "{msg}");
        // Infinite results of a wildly unstable model are reported, not propagated.
        let unstable = DiscreteModel {
            ad: <glam::DMat2 as Matrix<DVec2>>::IDENTITY * 1e200,
            bd: DVec2::ONE,
            ed: DVec2::ZERO,
            dt: 0.01,
        };
        assert!(matches!(
            tube.compute(&unstable, DVec2::ONE, u, 5),
            Err(FrtError::NonFinite {
                what: "propagated reachable set"
            })
        ));
        assert_eq!(tube.horizon(), 0);
    }
}
