//! The robust variant's disturbance tube: the reachable set of an additive disturbance along the
//! forward tube (eq. 17 with a disturbance term).
//!
//! With x' = A x + B u + E + w, w in the box W = c_w + diag(r_w) [-1, 1]^n held over each
//! period, the exact zero-order hold gives x+ = A_d x + B_d u + E_d + Phi w (Phi = the integral
//! of e^{A s} over one period, as in B_d = Phi B), so the reachable set j steps ahead is
//!
//! ```text
//! FRS_j^W = FRS_j (+) D_j,   D_j = sum_{i<j} A_d^i Phi W,   D_0 = {0}       (Minkowski sums)
//! ```
//!
//! D_j is a zonotope with centre sum_{i<j} A_d^i Phi c_w and one generator A_d^i Phi r_k e_k per
//! step i and disturbed component k: j m generators (m = the components with r_k > 0). The tube
//! keeps at most `G` generators per step: D_{j+1} = D_j (+) A_d^j Phi W is formed from the reduced
//! D_j, and when the m new generators would not fit, D_j is first reduced (Girard's method,
//! [`Zonotope::reduce`], to order floor((G - n) / n)), which over-approximates it; the number of
//! reductions of the last compute is [`DisturbanceTube::reductions`] (its cost is measured in the
//! tests against the unreduced set and in the benchmarks).
//!
//! For each step the tube keeps D_j's centre, its interval hull (exact: Girard's reduction keeps
//! the hull) and R_j, the smaller of the sum of the generators' lengths and the hull's
//! half-diagonal, a radius of a ball around the centre that holds D_j: what the robust goal test and the exact backend's
//! Pontryagin difference use (a state whose nominal successor lies within r - R_j of
//! c - c_{D_j} lands in the ball (c, r) whatever the disturbance; ARCHITECTURE.md, "The robust
//! variant").

use crate::discretize::exp_and_phi;
use crate::frt::FrtError;
use crate::zonotope::{ReductionMethod, ZonoRef, Zonotope};
use crate::{LinearModel, Vector};

/// Generators kept per step of the disturbance tube in the policy: order 11 in 2-D, 7 in 3-D, 5
/// in 4-D after a reduction. A box on both components of the double integrator, 40 steps (80
/// generators): 12 kept over-approximate by up to 21 % of the set's size, 16 by 16 %, 24 by
/// 8.2 %, 32 by 2.8 % (`cargo test -p zonoreach-core --release reduction_over -- --nocapture`
/// prints this one's); a box on the input's channel alone adds one generator a step and stays
/// exact for 24 steps.
pub const DISTURBANCE_GENERATORS: usize = 24;

/// D_1..D_k of a disturbance box along a tube, each with at most `G` generators (module docs):
/// each step's centre, interval hull and radius R_j, and D_k itself. Create once;
/// [`DisturbanceTube::compute`] at every replan; nothing is allocated.
/// `size_of` is about K (2 n + 1) 8 + G n 8 bytes (5 KiB for n = 2, K = 128, G = 24).
#[derive(Debug, Clone)]
pub struct DisturbanceTube<V: Vector, const K: usize, const G: usize> {
    k: usize,
    /// centers[j - 1]: D_j's centre.
    centers: [V; K],
    /// half[j - 1]: the half-widths of D_j's interval hull (exact: a reduction keeps the hull).
    half: [V; K],
    /// radii[j - 1]: R_j.
    radii: [f64; K],
    /// D_k itself, with at most G generators.
    last: Zonotope<V, G>,
    reductions: usize,
}

impl<V: Vector, const K: usize, const G: usize> Default for DisturbanceTube<V, K, G> {
    fn default() -> Self {
        Self::new()
    }
}

impl<V: Vector, const K: usize, const G: usize> DisturbanceTube<V, K, G> {
    /// An empty tube.
    #[must_use]
    pub fn new() -> Self {
        Self {
            k: 0,
            centers: [V::ZERO; K],
            half: [V::ZERO; K],
            radii: [0.0; K],
            last: Zonotope::origin(),
            reductions: 0,
        }
    }

    /// The steps of the last compute (0 before the first).
    #[must_use]
    pub fn horizon(&self) -> usize {
        self.k
    }

    /// Reductions made by the last compute (0: D_j is exact at every step).
    #[must_use]
    pub fn reductions(&self) -> usize {
        self.reductions
    }

    /// D_1..D_k for the model `model` (its A; exact hold over `dt`) and the box [`lo`, `hi`] on
    /// the state derivative.
    ///
    /// # Errors
    /// [`FrtError::ZeroHorizon`], [`FrtError::HorizonAboveCapacity`], [`FrtError::NonFinite`]
    /// (a bad box or model, or a set that overflows).
    pub fn compute(
        &mut self,
        model: &LinearModel<V>,
        dt: f64,
        lo: V,
        hi: V,
        k: usize,
    ) -> Result<(), FrtError> {
        self.k = 0;
        if k == 0 {
            return Err(FrtError::ZeroHorizon);
        }
        if k > K {
            return Err(FrtError::HorizonAboveCapacity { k, capacity: K });
        }
        let n = V::DIM;
        if !(lo.is_finite() && hi.is_finite()) || (0..n).any(|i| lo[i] > hi[i]) {
            return Err(FrtError::NonFinite {
                what: "disturbance box",
            });
        }
        let (ad, phi) = exp_and_phi::<V>(model.a, dt).map_err(|_| FrtError::NonFinite {
            what: "discrete model (A_d, Phi)",
        })?;
        let cw = (lo + hi) * 0.5;
        let rw = (hi - lo) * 0.5;
        // The per-step generators Phi r_k e_k (k with r_k > 0) and centre Phi c_w.
        // D_{j+1} = D_j (+) A_d^j Phi W: the newest term is added in front, the accumulated set
        // is never mapped again, so a reduction boxes its smallest generators once and a later
        // one re-boxes a box exactly (no wrapping effect compounds over the steps).
        let order = ((G.saturating_sub(n)) / n).max(1);
        let mut z: Zonotope<V, G> = Zonotope::origin();
        self.reductions = 0;
        let m = (0..n).filter(|&i| rw[i] > 0.0).count();
        let mut power = phi; // A_d^j Phi
        let mut center = V::ZERO;
        for j in 0..k {
            center += power * cw;
            if z.generators().len() + m > G {
                z.reduce(ReductionMethod::Girard, order)
                    .map_err(FrtError::Zonotope)?;
                self.reductions += 1;
            }
            for i in (0..n).filter(|&i| rw[i] > 0.0) {
                z.push_generators(&[power * V::unit(i) * rw[i]])
                    .map_err(FrtError::Zonotope)?;
            }
            power = ad * power;
            let gens = z.generators();
            self.centers[j] = center;
            let half = gens.iter().fold(V::ZERO, |h, g| h + g.abs());
            self.half[j] = half;
            // Two bounds on |d - centre| over D_j: the sum of the generators' lengths, and the
            // half-diagonal of the interval hull (never above sqrt(n) times the other); the
            // smaller.
            let lengths: f64 = gens.iter().map(|g| g.length()).sum();
            self.radii[j] = lengths.min(half.length());
        }
        self.last = z;
        if !(self.centers[k - 1].is_finite() && self.radii[k - 1].is_finite()) {
            return Err(FrtError::NonFinite {
                what: "disturbance reachable set",
            });
        }
        self.k = k;
        Ok(())
    }

    /// D_k, the last step's set, with its (reduced) generators (`None` before a compute). The
    /// policy needs only each step's centre, hull and radius; compute with a shorter horizon
    /// for an earlier D_j.
    #[must_use]
    pub fn last_set(&self) -> Option<ZonoRef<'_, V>> {
        (self.k > 0).then(|| ZonoRef::new(self.centers[self.k - 1], self.last.generators()))
    }

    /// D_j's centre (zero for j = 0 or past the horizon).
    #[must_use]
    pub fn center(&self, j: usize) -> V {
        if (1..=self.k).contains(&j) {
            self.centers[j - 1]
        } else {
            V::ZERO
        }
    }

    /// R_j: a bound on |d - centre| over d in D_j, the smaller of the sum of its generators'
    /// lengths and its interval hull's half-diagonal (0 for j = 0 or past the horizon).
    #[must_use]
    pub fn radius(&self, j: usize) -> f64 {
        if (1..=self.k).contains(&j) {
            self.radii[j - 1]
        } else {
            0.0
        }
    }

    /// The smallest R_j over the steps.
    #[must_use]
    pub fn min_radius(&self) -> f64 {
        self.radii[..self.k]
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
    }

    /// The interval hull of D_j as (lo, hi) offsets (zero outside 1..=k).
    #[must_use]
    pub fn hull(&self, j: usize) -> (V, V) {
        if (1..=self.k).contains(&j) {
            let (c, h) = (self.centers[j - 1], self.half[j - 1]);
            (c - h, c + h)
        } else {
            (V::ZERO, V::ZERO)
        }
    }
}

/// The robust variant's matched part: when the input drives exactly one state component `i`
/// (B = b e_i) and the disturbance box is zero elsewhere (lo = hi = 0 on every other component), the
/// disturbance enters as an input disturbance v = w_i / b, and the game min over u max over w
/// of p.(B u + w) is that of the nominal problem with the input box shrunk to
/// [u_lo + v_hi, u_hi + v_lo] (the control answers the disturbance through feedback).
/// Returns (i, v_lo, v_hi) for such a box, `None` otherwise.
#[must_use]
pub fn matched_part<V: Vector>(b: V, lo: V, hi: V) -> Option<(usize, f64, f64)> {
    let n = V::DIM;
    let nonzero: heapless::Vec<usize, 4> = (0..n).filter(|&i| b[i] != 0.0).collect();
    let &[i] = nonzero.as_slice() else {
        return None;
    };
    if (0..n).any(|j| j != i && (lo[j] != 0.0 || hi[j] != 0.0)) {
        return None;
    }
    let (a, c) = (lo[i] / b[i], hi[i] / b[i]);
    Some((i, a.min(c), a.max(c)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::discretize::discretize;
    use crate::frt::ForwardTube;
    use crate::testutil::Rng;
    use crate::{DoubleIntegrator, DubinsCar, Dynamics};
    use glam::{DVec2, DVec3};
    use std::prelude::rust_2024::*;

    /// Disturbed trajectories of the discrete model (inputs in U and disturbances in W drawn per
    /// step, corners and interiors) stay in FRS_j (+) D_j at every step.
    fn sampled_runs_stay_inside<D: Dynamics>(d: &D, x0: D::State, lo: D::State, hi: D::State)
    where
        D::State: Vector,
    {
        let dt = 0.01;
        let lin = d.linearize(x0, 0.0).unwrap();
        let model = discretize(&lin, dt).unwrap();
        let (_, phi) = exp_and_phi::<D::State>(lin.a, dt).unwrap();
        let input = d.input_box();
        let k = 40;
        let mut tube = ForwardTube::<D::State, 64>::new();
        tube.compute(&model, x0, input, k).unwrap();
        // D_j for every j (the tube keeps the last step's set).
        let sets: Vec<DisturbanceTube<D::State, 64, DISTURBANCE_GENERATORS>> = (1..=k)
            .map(|j| {
                let mut t = DisturbanceTube::new();
                t.compute(&lin, dt, lo, hi, j).unwrap();
                t
            })
            .collect();
        let mut rng = Rng::new(11);
        let mut gens = [D::State::ZERO; 64 + DISTURBANCE_GENERATORS];
        for run in 0..200 {
            let mut x = x0;
            for j in 1..=k {
                let pick = |rng: &mut Rng, a: f64, b: f64| {
                    let t = 0.5 * (rng.uniform() + 1.0);
                    if run % 2 == 0 {
                        if t < 0.5 { a } else { b }
                    } else {
                        a + (b - a) * t
                    }
                };
                let u = pick(&mut rng, input.lo(), input.hi());
                let w = D::State::from_fn(|i| pick(&mut rng, lo[i], hi[i]));
                x = model.step(x, u) + phi * w;
                let frs = tube.frs(j).unwrap();
                let dj = sets[j - 1].last_set().unwrap();
                let (a, b) = (frs.generators.len(), dj.generators.len());
                gens[..a].copy_from_slice(frs.generators);
                gens[a..a + b].copy_from_slice(dj.generators);
                let outer = ZonoRef::new(frs.center + dj.center, &gens[..a + b]);
                let depth = outer.signed_distance(x).unwrap();
                assert!(depth <= 1e-9, "run {run} step {j}: outside by {depth}");
            }
        }
    }

    #[test]
    fn the_robust_tube_holds_sampled_disturbed_trajectories() {
        sampled_runs_stay_inside(
            &DoubleIntegrator::default(),
            DVec2::new(0.5, 0.25),
            DVec2::new(0.0, -0.1),
            DVec2::new(0.0, 0.1),
        );
        // Unmatched, asymmetric, on every component (reductions happen: 3 new generators a step,
        // 24 kept).
        sampled_runs_stay_inside(
            &DubinsCar::default(),
            DVec3::new(-2.0, 0.5, 0.5),
            DVec3::new(-0.05, -0.02, -0.1),
            DVec3::new(0.03, 0.02, 0.1),
        );
    }

    #[test]
    fn reduction_over_approximates_by_a_measured_amount() {
        // The double integrator with a box on both components: 2 generators a step, so 40 steps
        // need 80 and the policy's tube reduces; the unreduced one (capacity 128) is exact.
        let lin = DoubleIntegrator::default()
            .linearize(DVec2::ZERO, 0.0)
            .unwrap();
        let (lo, hi) = (DVec2::new(-0.02, -0.1), DVec2::new(0.02, 0.1));
        let tube = |j: usize| {
            let mut r = DisturbanceTube::<DVec2, 64, DISTURBANCE_GENERATORS>::new();
            r.compute(&lin, 0.01, lo, hi, j).unwrap();
            let mut e = DisturbanceTube::<DVec2, 64, 128>::new();
            e.compute(&lin, 0.01, lo, hi, j).unwrap();
            (r, e)
        };
        let (reduced, exact) = tube(40);
        assert_eq!(exact.reductions(), 0);
        assert!(reduced.reductions() > 20, "{}", reduced.reductions());
        for j in [1, 10, 40] {
            // The hull and the centre are exact; the radius is a bound on the exact set.
            let (r, e) = tube(j);
            assert!((r.hull(j).1 - e.hull(j).1).length() < 1e-15);
            let far = e.last_set().unwrap().support_point(DVec2::new(1.0, 0.3));
            assert!((far - e.center(j)).length() <= r.radius(j) + 1e-15);
        }
        let mut rng = Rng::new(5);
        // The excess of the reduced set's support over the exact one, relative to the exact
        // set's size (its largest support, i.e. a Hausdorff distance over the set's radius).
        let mut worst = 0.0_f64;
        for j in 1..=40 {
            let (rt, et) = tube(j);
            let (r, e) = (rt.last_set().unwrap(), et.last_set().unwrap());
            let dirs: Vec<DVec2> = (0..256)
                .map(|i| {
                    let a = i as f64 * core::f64::consts::TAU / 256.0;
                    DVec2::new(a.cos(), a.sin())
                })
                .chain((0..64).map(|_| rng.vector::<DVec2>(1.0).normalize()))
                .collect();
            let size = dirs.iter().map(|d| e.support(*d)).fold(0.0, f64::max);
            for d in &dirs {
                // Contains the exact set, in every direction.
                assert!(r.support(*d) >= e.support(*d) - 1e-12);
                worst = worst.max((r.support(*d) - e.support(*d)) / size);
            }
        }
        std::println!(
            "disturbance tube: {} reductions in 40 steps; reduced support exceeds the exact by at \
             most {:.2} % of the set's size",
            reduced.reductions(),
            100.0 * worst
        );
        assert!(worst < 0.10, "relative excess {worst}");
        // Matched boxes are found; unmatched are not.
        let b = DVec2::new(0.0, 1.0);
        assert_eq!(
            matched_part(b, DVec2::new(0.0, -0.1), DVec2::new(0.0, 0.2)),
            Some((1, -0.1, 0.2))
        );
        assert_eq!(matched_part(b, lo, hi), None);
    }

    #[test]
    fn the_robust_intermediate_target_is_the_nominal_one_shifted_and_scored() {
        use crate::frt::IntermediateTarget;
        let d = DoubleIntegrator::default();
        let x0 = DVec2::new(0.5, 0.25);
        let lin = d.linearize(x0, 0.0).unwrap();
        let model = discretize(&lin, 0.01).unwrap();
        let mut tube = ForwardTube::<DVec2, 64>::new();
        tube.compute(&model, x0, d.input_box(), 50).unwrap();
        let goal = DVec2::ZERO;
        let mut nominal = IntermediateTarget::new();
        tube.intermediate_target(goal, &mut nominal).unwrap();
        // A zero box: the nominal target, and the worst case is the nominal distance.
        let mut zero = DisturbanceTube::<DVec2, 64, DISTURBANCE_GENERATORS>::new();
        zero.compute(&lin, 0.01, DVec2::ZERO, DVec2::ZERO, 50)
            .unwrap();
        let mut r0 = IntermediateTarget::new();
        tube.robust_intermediate_target(goal, &zero, &mut r0)
            .unwrap();
        assert!((r0.point - nominal.point).length() < 1e-9);
        assert!((r0.distance - nominal.distance).abs() < 1e-9);
        assert!((r0.robust_distance - nominal.distance).abs() < 1e-9);
        // An asymmetric box: x_int is the nominal point plus c_{D_j}, its inputs reach the
        // nominal point, and the worst case is min_j (d_j + R_j) >= the nominal distance.
        let (lo, hi) = (DVec2::new(0.0, -0.05), DVec2::new(0.0, 0.15));
        let mut dist = DisturbanceTube::<DVec2, 64, DISTURBANCE_GENERATORS>::new();
        dist.compute(&lin, 0.01, lo, hi, 50).unwrap();
        let mut r = IntermediateTarget::new();
        tube.robust_intermediate_target(goal, &dist, &mut r)
            .unwrap();
        let landed = crate::frt::simulate_inputs(&model, x0, &r.inputs);
        assert_eq!(r.inputs.len(), r.step);
        assert!((landed + dist.center(r.step) - r.point).length() < 1e-9);
        let brute = (1..=50)
            .map(|j| {
                let z = tube.frs(j).unwrap();
                z.distance_query(goal - dist.center(j), None, None)
                    .unwrap()
                    .distance
                    + dist.radius(j)
            })
            .fold(f64::INFINITY, f64::min);
        assert!(
            (r.robust_distance - brute).abs() < 1e-9,
            "{} {brute}",
            r.robust_distance
        );
        assert!(r.robust_distance >= r.distance);
    }
}
