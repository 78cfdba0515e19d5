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
//! step i and disturbed component k: j m generators (m = the components with r_k > 0). As
//! generators ([`DisturbanceTube::set_into`], for the robust FRT FRS_j (+) D_j in figures and
//! tests) it is held with at most `G`: D_{i+1} = D_i (+) A_d^i Phi W is formed from the reduced
//! D_i, and when the m new generators would not fit, D_i is first reduced (Girard's method,
//! [`Zonotope::reduce`], to order floor((G - n) / n)), which over-approximates it (the cost is
//! measured in the tests against the unreduced set).
//!
//! What the policy uses needs no generator and is exact: per step D_j's centre, its interval
//! hull's half-widths (summed term by term: sum_{i<j} |A_d^i Phi r_k e_k|) and R_j, the hull's
//! half-diagonal, the radius of a ball around the centre that holds the hull and so D_j (never
//! more than the sum of the generators' lengths, by the triangle inequality): what the robust
//! goal test and the exact backend's Pontryagin difference use (a state whose nominal successor lies within r - R_j of
//! c - c_{D_j} lands in the ball (c, r) whatever the disturbance; ARCHITECTURE.md, "The robust
//! variant").

use crate::discretize::exp_and_phi;
use crate::frt::FrtError;
use crate::zonotope::{ReductionMethod, Zonotope};
use crate::{LinearModel, Vector};

/// Generators kept per step of the disturbance tube in the policy: order 11 in 2-D, 7 in 3-D, 5
/// in 4-D after a reduction. A box on both components of the double integrator, 40 steps (80
/// generators): 12 kept over-approximate by up to 21 % of the set's size, 16 by 16 %, 24 by
/// 8.2 %, 32 by 2.8 % (`cargo test -p zonoreach-core --release reduction_over -- --nocapture`
/// prints this one's); a box on the input's channel alone adds one generator a step and stays
/// exact for 24 steps.
pub const DISTURBANCE_GENERATORS: usize = 24;

/// D_1..D_k of a disturbance box along a tube (module docs): each step's centre, interval hull
/// and radius R_j, exact; D_j as at most `G` generators on demand
/// ([`DisturbanceTube::set_into`]). Create once; [`DisturbanceTube::compute`] at every replan
/// (O(k n^2)); nothing is allocated. `size_of` is about K (2 n + 1) 8 bytes (5 KiB for n = 2,
/// K = 128).
#[derive(Debug, Clone)]
pub struct DisturbanceTube<V: Vector, const K: usize, const G: usize> {
    k: usize,
    /// centers[j - 1]: D_j's centre.
    centers: [V; K],
    /// half[j - 1]: the half-widths of D_j's interval hull (exact: a reduction keeps the hull).
    half: [V; K],
    /// radii[j - 1]: R_j.
    radii: [f64; K],
    /// A_d, Phi and the box's centre and half-widths, for [`DisturbanceTube::set_into`].
    step: (V::Matrix, V::Matrix, V, V),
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
            step: (
                <V::Matrix as crate::Matrix<V>>::IDENTITY,
                <V::Matrix as crate::Matrix<V>>::IDENTITY,
                V::ZERO,
                V::ZERO,
            ),
        }
    }

    /// The steps of the last compute (0 before the first).
    #[must_use]
    pub fn horizon(&self) -> usize {
        self.k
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
        // D_{j+1} = D_j (+) A_d^j Phi W, summarised: the centre and the interval hull's
        // half-widths grow by the new term's (exact; no generator is stored).
        let mut power = phi; // A_d^j Phi
        let mut center = V::ZERO;
        let mut half = V::ZERO;
        for j in 0..k {
            center += power * cw;
            for i in (0..n).filter(|&i| rw[i] > 0.0) {
                half += (power * V::unit(i) * rw[i]).abs();
            }
            power = ad * power;
            self.centers[j] = center;
            self.half[j] = half;
            self.radii[j] = half.length();
        }
        self.step = (ad, phi, cw, rw);
        if !(self.centers[k - 1].is_finite() && self.radii[k - 1].is_finite()) {
            return Err(FrtError::NonFinite {
                what: "disturbance reachable set",
            });
        }
        self.k = k;
        Ok(())
    }

    /// D_j as a zonotope with at most `G` generators into `out` (1 <= j <= k), reduced where
    /// the capacity needs it (module docs); returns the number of reductions. The robust FRT
    /// FRS_j (+) D_j as generators, for figures and tests: the policy itself needs only the
    /// centres, hulls and radii, which are exact.
    ///
    /// # Errors
    /// [`FrtError::NotComputed`] for j outside 1..=k; a zonotope failure (cannot happen with
    /// `G` >= 2 n).
    pub fn set_into(&self, j: usize, out: &mut Zonotope<V, G>) -> Result<usize, FrtError> {
        if !(1..=self.k).contains(&j) {
            return Err(FrtError::NotComputed);
        }
        let (ad, phi, _, rw) = self.step;
        let n = V::DIM;
        let order = ((G.saturating_sub(n)) / n).max(1);
        let m = (0..n).filter(|&i| rw[i] > 0.0).count();
        // D_{i+1} = D_i (+) A_d^i Phi W: the newest term is added in front, the accumulated set
        // is never mapped again, so a reduction boxes its smallest generators once and a later
        // one re-boxes a box exactly (no wrapping effect compounds over the steps).
        *out = Zonotope::origin();
        let mut reductions = 0;
        let mut power = phi;
        for _ in 0..j {
            if out.generators().len() + m > G {
                out.reduce(ReductionMethod::Girard, order)
                    .map_err(FrtError::Zonotope)?;
                reductions += 1;
            }
            for i in (0..n).filter(|&i| rw[i] > 0.0) {
                out.push_generators(&[power * V::unit(i) * rw[i]])
                    .map_err(FrtError::Zonotope)?;
            }
            power = ad * power;
        }
        out.translate(self.centers[j - 1]);
        Ok(reductions)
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

    /// R_j: a bound on |d - centre| over d in D_j, its interval hull's half-diagonal (0 for
    /// j = 0 or past the horizon).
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
    use crate::zonotope::ZonoRef;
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
        let mut dist = DisturbanceTube::<D::State, 64, DISTURBANCE_GENERATORS>::new();
        dist.compute(&lin, dt, lo, hi, k).unwrap();
        let sets: Vec<Zonotope<D::State, DISTURBANCE_GENERATORS>> = (1..=k)
            .map(|j| {
                let mut z = Zonotope::origin();
                dist.set_into(j, &mut z).unwrap();
                z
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
                let dj = sets[j - 1].as_ref();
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
        let mut tube = DisturbanceTube::<DVec2, 64, DISTURBANCE_GENERATORS>::new();
        tube.compute(&lin, 0.01, lo, hi, 40).unwrap();
        let mut wide = DisturbanceTube::<DVec2, 64, 128>::new();
        wide.compute(&lin, 0.01, lo, hi, 40).unwrap();
        let sets = |j: usize| {
            let mut r = Zonotope::<DVec2, DISTURBANCE_GENERATORS>::origin();
            let reductions = tube.set_into(j, &mut r).unwrap();
            let mut e = Zonotope::<DVec2, 128>::origin();
            assert_eq!(
                wide.set_into(j, &mut e).unwrap(),
                0,
                "128 generators: exact"
            );
            (r, e, reductions)
        };
        let (_, _, reductions) = sets(40);
        assert!(reductions > 20, "{reductions}");
        for j in [1, 10, 40] {
            // The centre and the hull are exact whatever the reduction; R_j bounds the set.
            let (r, e, _) = sets(j);
            let (hr, he) = (r.interval_hull(), e.interval_hull());
            assert!((hr.1 - he.1).length() < 1e-15 && (hr.0 - he.0).length() < 1e-15);
            assert!((tube.hull(j).1 - he.1).length() < 1e-15);
            assert!((e.center() - tube.center(j)).length() < 1e-15);
            for d in [
                DVec2::new(1.0, 0.3),
                DVec2::new(-0.2, 1.0),
                DVec2::new(0.7, -0.7),
            ] {
                let far = e.support_point(d);
                assert!((far - tube.center(j)).length() <= tube.radius(j) + 1e-15);
            }
        }
        let mut rng = Rng::new(5);
        // The excess of the reduced set's support over the exact one, relative to the exact
        // set's size (its largest support, i.e. a Hausdorff distance over the set's radius).
        let mut worst = 0.0_f64;
        for j in 1..=40 {
            let (rz, ez, _) = sets(j);
            let (r, e) = (rz.as_ref(), ez.as_ref());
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
            reductions,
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
