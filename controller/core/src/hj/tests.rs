//! Grid solver tests against the exact linear value (crate::exact) and structural properties.

use super::kernel::{WithStencil as _, rhs, rhs_lanes};
use super::stencil::{
    Eno2Stencil, LINE_WORK_ARRAYS, Stencil, Weno5PlainStencil, Weno5Stencil, line_per_node, weno5,
    weno5_plain,
};
use super::*;
use crate::discretize::discretize;
use crate::exact::{ExactBrt, HorizonRule};
use crate::{DoubleIntegrator, DubinsCar, Dynamics};
use glam::{DVec2, DVec3};
use std::prelude::rust_2024::*;

/// A solver for `nodes` with its arrays on the heap (the test's allocator; the crate has none).
fn grid<V: Vector>(nodes: [usize; 3]) -> Result<HjSolver<V, Box<[f64]>>, HjError> {
    grid_t::<V, f64>(nodes)
}

/// [`grid`] in the real type `T`.
fn grid_t<V: Vector, T: Real>(nodes: [usize; 3]) -> Result<HjSolver<V, Box<[T]>, T>, HjError> {
    HjSolver::with_buffers(nodes, |len| vec![T::ZERO; len].into_boxed_slice())
}

fn di_problem(horizon: f64) -> BrtProblem<DVec2> {
    BrtProblem {
        model: DoubleIntegrator::default()
            .linearize(DVec2::ZERO, 0.0)
            .unwrap(),
        input: InputBox::symmetric(1.0).unwrap(),
        target_center: DVec2::ZERO,
        target_radius: 0.1,
        horizon,
        lo: DVec2::splat(-1.0),
        hi: DVec2::splat(1.0),
        periodic: [false; 3],
        disturbance: None,
        early_stop: None,
    }
}

/// The Dubins car linearised at `x0`, target r = 0.1 there, box x0 +- `half`, no early stop.
fn dubins_problem(x0: DVec3, half: f64, horizon: f64) -> BrtProblem<DVec3> {
    let car = DubinsCar::default();
    BrtProblem {
        model: car.linearize(x0, 0.0).unwrap(),
        input: car.input_box(),
        target_center: x0,
        target_radius: 0.1,
        horizon,
        lo: x0 - DVec3::splat(half),
        hi: x0 + DVec3::splat(half),
        periodic: [false; 3],
        disturbance: None,
        early_stop: None,
    }
}

/// Exact value of the discretised problem with a fine ZOH step (reference for the grid): the
/// exact BRT backend itself over the whole horizon.
struct Reference<V: Vector> {
    exact: Box<ExactBrt<V, 512>>,
}

impl<V: Vector> Reference<V> {
    fn new(p: &BrtProblem<V>, dt: f64) -> Self {
        let k = (p.horizon / dt).round() as usize;
        let model = discretize(&p.model, p.horizon / k as f64).unwrap();
        let mut exact = Box::new(ExactBrt::new());
        exact
            .prepare(
                &model,
                p.input,
                p.target_center,
                p.target_radius,
                k,
                HorizonRule::Full,
            )
            .unwrap();
        Self { exact }
    }
    fn value(&mut self, x: V) -> f64 {
        self.exact.query(x).unwrap().value
    }
}

/// Max and mean |V_grid - V_exact| over the 51 x 51 subgrid nodes within 0.5 of the target.
fn di_errors<const N: usize>(reference: &[(DVec2, f64)]) -> (f64, f64, usize) {
    let mut s = grid::<DVec2>([N, N, 1]).unwrap();
    let rep = s
        .solve(&di_problem(0.5), &SolverSettings::default())
        .unwrap();
    let mut max: f64 = 0.0;
    let mut sum = 0.0;
    for &(x, v) in reference {
        let e = (s.interpolate_value(x).unwrap() - v).abs();
        max = max.max(e);
        sum += e;
    }
    (max, sum / reference.len() as f64, rep.steps)
}

#[test]
fn double_integrator_converges_to_the_exact_value() {
    let p = di_problem(0.5);
    let mut r = Reference::new(&p, 0.002);
    // Nodes of the 51-node grid (shared by the 101- and 201-node grids) within 0.5 of the target.
    let mut pts = std::vec::Vec::new();
    for i in 0..51 {
        for j in 0..51 {
            let x = DVec2::new(-1.0 + 0.04 * i as f64, -1.0 + 0.04 * j as f64);
            if x.length() <= 0.5 {
                pts.push((x, r.value(x)));
            }
        }
    }
    let (m51, a51, s51) = di_errors::<51>(&pts);
    let (m101, a101, s101) = di_errors::<101>(&pts);
    let (m201, a201, s201) = di_errors::<201>(&pts);
    let order = |e1: f64, e2: f64| (e1 / e2).log2();
    eprintln!(
        "double integrator WENO5+RK3 vs exact, {} nodes within 0.5: \
         max error 51: {m51:.2e} ({s51} steps), 101: {m101:.2e} ({s101}), 201: {m201:.2e} ({s201}); \
         mean 51: {a51:.2e}, 101: {a101:.2e}, 201: {a201:.2e}; \
         observed order (mean) {:.2} then {:.2}, (max) {:.2} then {:.2}",
        pts.len(),
        order(a51, a101),
        order(a101, a201),
        order(m51, m101),
        order(m101, m201)
    );
    assert_eq!(
        s101, 67,
        "hj_reachability takes 67 CFL steps for this problem"
    );
    assert!(
        a101 < a51 && a201 < a101,
        "mean error must fall with refinement"
    );
    assert!(
        m101 < m51 && m201 < m101,
        "max error must fall with refinement"
    );
}

#[test]
fn double_integrator_max_error_at_101_nodes_within_half_of_the_target() {
    let p = di_problem(0.5);
    let mut r = Reference::new(&p, 0.002);
    let mut s = grid::<DVec2>([101, 101, 1]).unwrap();
    s.solve(&p, &SolverSettings::default()).unwrap();
    let mut max: f64 = 0.0;
    let mut max_away: f64 = 0.0;
    let mut count = 0;
    let mut over = 0;
    for i in 0..101 {
        for j in 0..101 {
            let x = s.node_position([i, j, 0]);
            if x.length() <= 0.5 {
                let exact = r.value(x);
                let e = (s.node_value([i, j, 0]) - exact).abs();
                max = max.max(e);
                if e > 0.01 {
                    over += 1;
                }
                // Away from the valley V = -r (states from which the target's centre itself is
                // reachable: a kink of the exact value that any grid smooths over about dx).
                if exact > -p.target_radius + 2.0 * s.spacing()[0] {
                    max_away = max_away.max(e);
                }
                count += 1;
            }
        }
    }
    eprintln!(
        "101 x 101 WENO5+RK3: max error {max:.3e} over {count} nodes within 0.5 ({over} above 0.01); \
         {max_away:.3e} away from the V = -r valley"
    );
    assert!(count > 1900);
    assert!(
        max_away <= 0.01,
        "max error away from the valley {max_away}"
    );
    assert!(max <= 0.025, "max error {max}");
}

#[test]
fn control_sign_agrees_with_the_exact_gradient() {
    let p = di_problem(0.5);
    let mut r = Reference::new(&p, 0.002);
    let mut s = grid::<DVec2>([101, 101, 1]).unwrap();
    s.solve(&p, &SolverSettings::default()).unwrap();
    // B^T grad V = dV/dx2 for the double integrator; exact by central differences.
    let h = 1e-5;
    let mut rows = std::vec::Vec::new();
    for i in 0..101 {
        for j in 0..101 {
            let x = s.node_position([i, j, 0]);
            if x.length() <= 0.5 {
                let g =
                    (r.value(x + DVec2::new(0.0, h)) - r.value(x - DVec2::new(0.0, h))) / (2.0 * h);
                rows.push((x, g));
            }
        }
    }
    let gmax = rows.iter().fold(0.0_f64, |m, r| m.max(r.1.abs()));
    let mut agree = 0;
    let mut total = 0;
    for &(x, g) in &rows {
        if g.abs() > 0.05 * gmax {
            total += 1;
            let q = s.query(x).unwrap();
            if q.grad.y.signum() == g.signum() {
                agree += 1;
            }
            // eq. (21): u = -sign(B^T grad V).
            assert_eq!(
                q.control,
                if q.grad.y > 0.0 {
                    -1.0
                } else if q.grad.y < 0.0 {
                    1.0
                } else {
                    0.0
                }
            );
        }
    }
    let frac = agree as f64 / total as f64;
    eprintln!(
        "sign(B^T grad V) agrees at {agree} of {total} nodes ({:.1} %)",
        100.0 * frac
    );
    assert!(total > 500);
    assert!(frac >= 0.95, "agreement {frac}");
}

#[test]
fn dubins_linearised_3d_against_the_exact_value() {
    let car = DubinsCar::default();
    let x0 = DVec3::new(-2.0, 0.5, core::f64::consts::FRAC_PI_6);
    let p = BrtProblem {
        model: car.linearize(x0, 0.0).unwrap(),
        input: car.input_box(),
        target_center: x0,
        target_radius: 0.1,
        horizon: 0.4,
        lo: x0 - DVec3::new(0.5, 0.5, 0.5),
        hi: x0 + DVec3::new(0.5, 0.5, 0.5),
        periodic: [false; 3],
        disturbance: None,
        early_stop: None,
    };
    let mut r = Reference::new(&p, 0.002);
    let mut s = grid::<DVec3>([41, 41, 41]).unwrap();
    let rep = s.solve(&p, &SolverSettings::default()).unwrap();
    let mut max: f64 = 0.0;
    let mut sum = 0.0;
    let mut count = 0;
    for i in (0..41).step_by(2) {
        for j in (0..41).step_by(2) {
            for k in (0..41).step_by(2) {
                let x = s.node_position([i, j, k]);
                if (x - x0).length() <= 0.3 {
                    let e = (s.node_value([i, j, k]) - r.value(x)).abs();
                    max = max.max(e);
                    sum += e;
                    count += 1;
                }
            }
        }
    }
    eprintln!(
        "Dubins 41^3 WENO5+RK3 ({} steps): max error {max:.3e}, mean {:.3e} over {count} nodes within 0.3",
        rep.steps,
        sum / count as f64
    );
    assert!(count > 400);
    assert!(max <= 0.02, "max error {max}");
}

#[test]
fn value_stays_below_target_and_tube_grows_with_horizon() {
    for settings in [
        SolverSettings {
            scheme: UpwindScheme::FirstOrder,
            integrator: TimeIntegrator::Rk1,
            cfl: 0.9,
        },
        SolverSettings {
            scheme: UpwindScheme::Eno2,
            integrator: TimeIntegrator::Rk2,
            cfl: 0.75,
        },
        SolverSettings::default(),
    ] {
        let mut short = grid::<DVec2>([51, 51, 1]).unwrap();
        let mut long = grid::<DVec2>([51, 51, 1]).unwrap();
        short.solve(&di_problem(0.2), &settings).unwrap();
        long.solve(&di_problem(0.5), &settings).unwrap();
        let mut strictly_grew = 0;
        for i in 0..51 {
            for j in 0..51 {
                let x = short.node_position([i, j, 0]);
                let l = x.length() - 0.1;
                let (vs, vl) = (short.node_value([i, j, 0]), long.node_value([i, j, 0]));
                assert!(vs <= l && vl <= l, "V above l at {x:?}");
                // The tube (zero sublevel set) only grows; values agree with the exact
                // monotonicity up to the scheme's dissipation near the box edge.
                assert!(
                    !(vs <= 0.0 && vl > 0.0),
                    "tube shrank at {x:?}: {vl} > 0 >= {vs}"
                );
                assert!(vl <= vs + 1e-3, "value grew at {x:?}: {vl} > {vs}");
                if vl < 0.0 && vs > 0.0 {
                    strictly_grew += 1;
                }
            }
        }
        assert!(
            strictly_grew > 20,
            "{settings:?}: the longer tube should contain more nodes"
        );
    }
}

#[test]
fn lower_order_schemes_are_less_accurate() {
    let p = di_problem(0.5);
    let mut r = Reference::new(&p, 0.002);
    let mut pts = std::vec::Vec::new();
    for i in 0..26 {
        for j in 0..26 {
            let x = DVec2::new(-1.0 + 0.08 * i as f64, -1.0 + 0.08 * j as f64);
            if x.length() <= 0.5 {
                pts.push((x, r.value(x)));
            }
        }
    }
    let mut errs = [0.0; 3];
    for (e, scheme) in errs.iter_mut().zip([
        UpwindScheme::FirstOrder,
        UpwindScheme::Eno2,
        UpwindScheme::Weno5,
    ]) {
        let mut s = grid::<DVec2>([101, 101, 1]).unwrap();
        let settings = SolverSettings {
            scheme,
            integrator: TimeIntegrator::Rk3,
            cfl: 0.75,
        };
        s.solve(&p, &settings).unwrap();
        *e = pts
            .iter()
            .map(|&(x, v)| (s.interpolate_value(x).unwrap() - v).abs())
            .sum::<f64>()
            / pts.len() as f64;
    }
    eprintln!(
        "mean error first-order {:.2e}, ENO2 {:.2e}, WENO5 {:.2e}",
        errs[0], errs[1], errs[2]
    );
    assert!(errs[0] > errs[1] && errs[1] > errs[2], "{errs:?}");
}

#[test]
fn periodic_axis_wraps() {
    // x' = (0, u) with axis 0 periodic of period 2: shifting the target by one period changes
    // nothing, and the duplicated end nodes stay equal.
    let mut p = di_problem(0.3);
    p.model.a = glam::DMat2::ZERO;
    p.periodic = [true, false, false];
    let mut a = grid::<DVec2>([41, 41, 1]).unwrap();
    let mut b = grid::<DVec2>([41, 41, 1]).unwrap();
    a.solve(&p, &SolverSettings::default()).unwrap();
    p.target_center = DVec2::new(2.0, 0.0);
    b.solve(&p, &SolverSettings::default()).unwrap();
    for i in 0..41 {
        for j in 0..41 {
            assert!((a.node_value([i, j, 0]) - b.node_value([i, j, 0])).abs() < 1e-12);
        }
        assert!((a.node_value([0, i, 0]) - a.node_value([40, i, 0])).abs() < 1e-12);
    }
    // Queries wrap on the periodic axis and are refused outside on the other.
    let q1 = a.query(DVec2::new(0.3, 0.2)).unwrap();
    let q2 = a.query(DVec2::new(2.3, 0.2)).unwrap();
    assert!((q1.value - q2.value).abs() < 1e-12);
    assert!(matches!(
        a.query(DVec2::new(0.0, 1.5)),
        Err(QueryError::OutsideBox { axis: 1, .. })
    ));
}

#[test]
fn queries_answer_membership_and_refuse_bad_points() {
    let mut s = grid::<DVec2>([51, 51, 1]).unwrap();
    assert_eq!(s.query(DVec2::ZERO), Err(QueryError::NotSolved));
    s.solve(&di_problem(0.5), &SolverSettings::default())
        .unwrap();
    let inside = s.query(DVec2::new(0.1, -0.1)).unwrap();
    assert_eq!(inside.membership, TubeMembership::InTube);
    let outside = s.query(DVec2::new(0.9, 0.9)).unwrap();
    assert_eq!(outside.membership, TubeMembership::NotInTube);
    assert!(outside.value > 0.0);
    // At a node the interpolants reproduce the node data.
    let x = s.node_position([30, 20, 0]);
    let q = s.query(x).unwrap();
    assert!((q.value - s.node_value([30, 20, 0])).abs() < 1e-12);
    assert!((q.grad - s.node_gradient([30, 20, 0])).length() < 1e-12);
    assert!(matches!(
        s.query(DVec2::new(1.2, 0.0)),
        Err(QueryError::OutsideBox { axis: 0, .. })
    ));
    assert_eq!(
        s.query(DVec2::new(f64::NAN, 0.0)),
        Err(QueryError::NonFinite)
    );
    assert!(
        s.query(DVec2::new(1.0, -1.0)).is_ok(),
        "the box's corners are inside"
    );
}

#[test]
fn early_stop_ends_once_the_state_is_in_the_tube() {
    // From (0.15, 0) the ball of radius 0.1 in (position, velocity) is entered after about 0.47 s.
    let mut p = di_problem(1.0);
    p.early_stop = Some(EarlyStop {
        state: DVec2::new(0.15, 0.0),
        threshold: 0.0,
    });
    let mut s = grid::<DVec2>([51, 51, 1]).unwrap();
    let rep = s.solve(&p, &SolverSettings::default()).unwrap();
    assert!(rep.stopped_early);
    assert!(rep.time > 0.4 && rep.time < 0.55, "{rep:?}");
    assert!(s.interpolate_value(DVec2::new(0.15, 0.0)).unwrap() <= 0.0);
    // One step earlier it was not yet in the tube.
    let mut q = di_problem(rep.time - rep.dt);
    q.early_stop = None;
    let mut t = grid::<DVec2>([51, 51, 1]).unwrap();
    t.solve(&q, &SolverSettings::default()).unwrap();
    assert!(t.interpolate_value(DVec2::new(0.15, 0.0)).unwrap() > 0.0);
}

#[test]
fn bad_input_is_a_typed_error() {
    let mut s = grid::<DVec2>([51, 51, 1]).unwrap();
    let ok = di_problem(0.5);
    let set = SolverSettings::default();
    let mut p = ok;
    p.model.a = glam::DMat2::from_cols(DVec2::new(f64::NAN, 0.0), DVec2::ZERO);
    assert_eq!(s.solve(&p, &set), Err(HjError::NonFiniteModel));
    let mut p = ok;
    p.lo = DVec2::new(1.0, -1.0);
    assert_eq!(
        s.solve(&p, &set),
        Err(HjError::InvalidBox {
            axis: 0,
            lo: 1.0,
            hi: 1.0
        })
    );
    let mut p = ok;
    p.hi.y = f64::INFINITY;
    assert!(matches!(
        s.solve(&p, &set),
        Err(HjError::InvalidBox { axis: 1, .. })
    ));
    let mut p = ok;
    p.target_radius = 0.0;
    assert_eq!(
        s.solve(&p, &set),
        Err(HjError::InvalidRadius { radius: 0.0 })
    );
    let mut p = ok;
    p.horizon = -1.0;
    assert_eq!(
        s.solve(&p, &set),
        Err(HjError::InvalidHorizon { horizon: -1.0 })
    );
    for cfl in [0.0, 1.5, f64::NAN] {
        let bad = SolverSettings { cfl, ..set };
        assert!(matches!(
            s.solve(&ok, &bad),
            Err(HjError::InvalidCfl { .. })
        ));
    }
    let mut tiny = grid::<DVec2>([4, 51, 1]).unwrap();
    assert_eq!(
        tiny.solve(&ok, &set),
        Err(HjError::TooFewNodes {
            axis: 0,
            nodes: 4,
            scheme: UpwindScheme::Weno5,
            min: 5
        })
    );
    let eno = SolverSettings {
        scheme: UpwindScheme::Eno2,
        ..set
    };
    assert!(tiny.solve(&ok, &eno).is_ok());
    assert!(matches!(
        grid::<DVec2>([5, 5, 5]),
        Err(HjError::UnsupportedShape { dim: 2 })
    ));
    let msg = HjError::TooFewNodes {
        axis: 0,
        nodes: 4,
        scheme: UpwindScheme::Weno5,
        min: 5,
    }
    .to_string();
    assert!(msg.contains("weno5") && msg.contains("at least 5"), "{msg}");
    // A failed solve leaves no stale answer behind.
    assert_eq!(s.query(DVec2::ZERO), Err(QueryError::NotSolved));
}

#[test]
fn blow_up_is_reported_with_node_and_time() {
    // Values near the top of the f64 range overflow in WENO5's smoothness indicators.
    let mut p = di_problem(0.5);
    p.lo = DVec2::splat(-1e307);
    p.hi = DVec2::splat(1e307);
    let mut s = grid::<DVec2>([21, 21, 1]).unwrap();
    match s.solve(&p, &SolverSettings::default()) {
        Err(HjError::NonFiniteValue { node, time }) => {
            assert!(node[0] < 21 && node[1] < 21 && time > 0.0);
        }
        other => std::panic!("expected a non-finite report, got {other:?}"),
    }
}

#[test]
fn an_absurd_cfl_step_count_is_refused() {
    let mut p = di_problem(0.5);
    p.model.a = glam::DMat2::from_cols(DVec2::new(1e300, 0.0), DVec2::new(0.0, 1e300));
    let mut s = grid::<DVec2>([21, 21, 1]).unwrap();
    assert!(matches!(
        s.solve(&p, &SolverSettings::default()),
        Err(HjError::TooManySteps {
            limit: MAX_STEPS,
            ..
        })
    ));
}

#[test]
fn vector_builds_match_the_portable_kernel_bit_for_bit() {
    fn check<V: Vector, S: Stencil, const D: usize>(
        nodes: [usize; 3],
        p: &BrtProblem<V>,
        settings: &SolverSettings,
    ) {
        check_t::<V, S, D, f64>(nodes, p, settings, |v| v.to_bits());
        check_t::<V, S, D, f32>(nodes, p, settings, |v| u64::from(v.to_bits()));
    }
    fn check_t<V: Vector, S: Stencil, const D: usize, T: Real>(
        nodes: [usize; 3],
        p: &BrtProblem<V>,
        settings: &SolverSettings,
        bits: impl Fn(T) -> u64,
    ) {
        let mut s = grid_t::<V, T>(nodes).unwrap();
        s.solve(p, settings).unwrap();
        let co = s.coeffs(p);
        let n = s.lay.nodes();
        let mut scratch = std::vec![T::ZERO; s.line.len()];
        let mut portable = std::vec![T::ZERO; n];
        let mut dispatched = std::vec![T::from_f64(1.0); n];
        rhs_lanes::<S, D, T>(&s.lay, &co, &s.value, &mut portable, &mut scratch);
        rhs::<S, D, T>(&s.lay, &co, &s.value, &mut dispatched, &mut scratch);
        assert!(
            portable
                .iter()
                .zip(&dispatched)
                .all(|(a, b)| bits(*a) == bits(*b))
        );
        assert!(portable.iter().any(|&v| v != T::ZERO));
    }
    let p3 = dubins_problem(DVec3::new(-2.0, 0.5, 0.5), 0.4, 0.1);
    check::<DVec3, Weno5Stencil, 3>([13, 15, 17], &p3, &SolverSettings::default());
    let eno = SolverSettings {
        scheme: UpwindScheme::Eno2,
        ..SolverSettings::default()
    };
    check::<DVec2, Eno2Stencil, 2>([23, 37, 1], &di_problem(0.2), &eno);
    check::<DVec2, Weno5Stencil, 2>([23, 37, 1], &di_problem(0.2), &SolverSettings::default());
}

#[test]
fn f32_agrees_with_f64_within_1e_4_near_the_target() {
    // The criterion for single precision: max |V_f32 - V_f64| <= 1e-4 over the nodes
    // within 0.5 of the target centre, same problem, same scheme. The scheme's own error
    // against the exact value is about 1e-2 (module tests above), so f32 rounding is two
    // orders of magnitude below it. Also the node gradients (the command's input), to 1e-3.
    fn check<V: Vector>(nodes: [usize; 3], p: &BrtProblem<V>) -> (f64, f64) {
        let settings = SolverSettings::default();
        let mut s64 = grid_t::<V, f64>(nodes).unwrap();
        let mut s32 = grid_t::<V, f32>(nodes).unwrap();
        let r64 = s64.solve(p, &settings).unwrap();
        let r32 = s32.solve(p, &settings).unwrap();
        assert_eq!(r64.steps, r32.steps, "same CFL steps (computed in f64)");
        assert_eq!(s32.precision(), Precision::F32);
        let (mut dv, mut dg) = (0.0_f64, 0.0_f64);
        let mut count = 0;
        for i0 in 0..nodes[0] {
            for i1 in 0..nodes[1] {
                for i2 in 0..nodes[2] {
                    let i = [i0, i1, i2];
                    let x = s64.node_position(i);
                    if (x - p.target_center).length() > 0.5 {
                        continue;
                    }
                    count += 1;
                    dv = dv.max((s64.node_value(i) - s32.node_value(i)).abs());
                    let g = s64.node_gradient(i) - s32.node_gradient(i);
                    for a in 0..V::DIM {
                        dg = dg.max(g[a].abs());
                    }
                }
            }
        }
        assert!(count > 100, "{count}");
        (dv, dg)
    }
    let (dv, dg) = check::<DVec2>([101, 101, 1], &di_problem(0.5));
    eprintln!("double integrator 101^2: max |dV| {dv:.2e}, max |d grad V| {dg:.2e}");
    assert!(dv <= 1e-4 && dg <= 1e-3, "{dv} {dg}");
    let x0 = DVec3::new(-2.0, 0.5, core::f64::consts::FRAC_PI_6);
    let (dv, dg) = check::<DVec3>([21, 21, 21], &dubins_problem(x0, 0.5, 0.4));
    eprintln!("Dubins 21^3: max |dV| {dv:.2e}, max |d grad V| {dg:.2e}");
    assert!(dv <= 1e-4 && dg <= 1e-3, "{dv} {dg}");
}

#[test]
fn workspace_bytes_match_the_documented_table() {
    let b2 = |n: usize| grid::<DVec2>([n, n, 1]).unwrap().workspace_bytes();
    let b2_32 = |n: usize| grid_t::<DVec2, f32>([n, n, 1]).unwrap().workspace_bytes();
    let b3 = |n: usize| grid::<DVec3>([n, n, n]).unwrap().workspace_bytes();
    let b3_32 = |n: usize| grid_t::<DVec3, f32>([n, n, n]).unwrap().workspace_bytes();
    assert_eq!((b2(21), b2_32(21)), (33912, 17532));
    assert_eq!((b2(101), b2_32(101)), (609272, 305212));
    assert_eq!((b2(201), b2_32(201)), (2336760, 1168668));
    assert_eq!((b3(21), b3_32(21)), (845520, 423400));
    assert_eq!((b3(41), b3_32(41)), (5253392, 2626984));
}

#[test]
fn exact_backend_control_agrees_with_the_weno5_grid() {
    // The exact backend's command (eq. 21 from its gradient, the policy's dt = 0.01 and
    // horizon 0.5 s = 50 steps, the whole horizon as the grid without early stop) against the
    // grid's (WENO5 + RK3, 201 x 201 nodes on [-1, 1]^2), at every node within 0.5 of the target
    // where both |B^T grad V| exceed 5 % of their maxima (away from the switching surface and
    // from the flat interior). Required: the same command at >= 97 % of those nodes.
    let p = di_problem(0.5);
    let mut s = grid::<DVec2>([201, 201, 1]).unwrap();
    s.solve(&p, &SolverSettings::default()).unwrap();
    let exact = Reference::new(&p, 0.01).exact;
    let b = p.model.b;
    let mut rows = std::vec::Vec::new();
    for i in 0..201 {
        for j in 0..201 {
            let x = s.node_position([i, j, 0]);
            if x.length() <= 0.5 {
                let q = s.query(x).unwrap();
                let e = exact.query(x).unwrap();
                rows.push((
                    b.dot(q.grad),
                    b.dot(e.grad),
                    q.control,
                    bang_bang(b, e.grad, p.input),
                ));
            }
        }
    }
    let gmax = rows.iter().fold(0.0_f64, |m, r| m.max(r.0.abs()));
    let emax = rows.iter().fold(0.0_f64, |m, r| m.max(r.1.abs()));
    let (mut agree, mut total) = (0, 0);
    for &(g, e, ug, ue) in &rows {
        if g.abs() > 0.05 * gmax && e.abs() > 0.05 * emax {
            total += 1;
            agree += usize::from(ug == ue);
        }
    }
    let frac = agree as f64 / total as f64;
    eprintln!(
        "exact vs WENO5 201^2 grid: same command at {agree} of {total} nodes ({:.1} %)",
        100.0 * frac
    );
    assert!(total > 2000, "{total}");
    assert!(frac >= 0.97, "agreement {frac}");
}

/// |weno5 - weno5_plain| / (eps M) over draws of five differences, M = max |v_k|: the one-division
/// form against the textbook one.
fn weno5_ulps<T: Real>(v: [f64; 5], eps: f64) -> f64 {
    let t = v.map(T::from_f64);
    let m = t.iter().fold(0.0_f64, |m, x| m.max(x.to_f64().abs()));
    let fast = weno5(t[0], t[1], t[2], t[3], t[4]).to_f64();
    let plain = weno5_plain(t[0], t[1], t[2], t[3], t[4]).to_f64();
    if m == 0.0 {
        0.0
    } else {
        (fast - plain).abs() / (eps * m)
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig {
        cases: 4096,
        rng_algorithm: proptest::test_runner::RngAlgorithm::ChaCha,
        ..proptest::prelude::ProptestConfig::default()
    })]

    /// The one-division WENO5 (candidates scaled by 6, weights by 10 q1 q2 q3)
    /// against the textbook form, in both precisions, over smooth, kinked and random stencils at
    /// scales from 1e-4 to 1e4. The two are the same expression in exact arithmetic; each rounds
    /// a convex combination of three candidates whose terms are at most (2 + 7 + 11) M / 6 in
    /// magnitude, so they differ by a few units of eps M: at most 16.
    #[test]
    fn weno5_one_division_matches_the_textbook_form(
        v in proptest::array::uniform5(-1.0_f64..1.0),
        kind in 0..3_usize,
        scale in -4.0_f64..4.0,
    ) {
        let scale = 10f64.powf(scale);
        let v = match kind {
            // Smooth: differences of a quadratic (a + b k + c k^2).
            0 => core::array::from_fn(|k| (v[0] + v[1] * k as f64 + 0.1 * v[2] * (k * k) as f64) * scale),
            // A kink: one slope, then another.
            1 => core::array::from_fn(|k| if k < 2 + (v[3] > 0.0) as usize { v[0] } else { v[1] } * scale),
            _ => v.map(|x| x * scale),
        };
        let u64_ = weno5_ulps::<f64>(v, f64::EPSILON);
        let u32_ = weno5_ulps::<f32>(v, f64::from(f32::EPSILON));
        proptest::prop_assert!(u64_ <= 16.0 && u32_ <= 16.0, "{v:?}: {u64_} {u32_} ulps");
    }
}

#[test]
fn one_division_weno5_solves_agree_with_the_textbook_kernel() {
    // The whole solve with the production WENO5 against the same solve with the textbook
    // reconstruction, in both precisions: max |dV| over every node, relative
    // to max |V|, within 1e-13 (f64; measured 3e-15 and 4e-15) and 2e-5 (f32; 1.3e-6 and 2.4e-6), far below the scheme's 1e-2 and the 1e-4
    // asked of f32 against f64. The per-stencil difference is a few ulps (the property test
    // above); it is carried through the time steps without growth.
    fn check<V: Vector, T: Real, const D: usize>(nodes: [usize; 3], p: &BrtProblem<V>) -> f64 {
        let settings = SolverSettings::default();
        let mut fast = grid_t::<V, T>(nodes).unwrap();
        let mut plain = grid_t::<V, T>(nodes).unwrap();
        let r1 = fast.solve(p, &settings).unwrap();
        let r2 = plain
            .solve_by(p, &settings, |run| run.run::<Weno5PlainStencil, D>())
            .unwrap();
        assert_eq!(r1.steps, r2.steps);
        let (mut dv, mut vmax) = (0.0_f64, 0.0_f64);
        let mut differ = 0;
        let mut i = [0usize; 3];
        for i0 in 0..nodes[0] {
            for i1 in 0..nodes[1] {
                for i2 in 0..nodes[2] {
                    i = [i0, i1, i2];
                    let (a, b) = (fast.node_value(i), plain.node_value(i));
                    differ += usize::from(a != b);
                    dv = dv.max((a - b).abs());
                    vmax = vmax.max(a.abs());
                }
            }
        }
        assert!(
            i[0] > 0 && differ > 0,
            "the two kernels differ somewhere (else this tests nothing)"
        );
        dv / vmax
    }
    let x0 = DVec3::new(-2.0, 0.5, core::f64::consts::FRAC_PI_6);
    let dubins = dubins_problem(x0, 0.5, 0.4);
    let di = di_problem(0.5);
    let rel = [
        check::<DVec2, f64, 2>([101, 101, 1], &di),
        check::<DVec3, f64, 3>([21, 21, 21], &dubins),
    ];
    eprintln!("f64: max |dV| / max |V| = {:.2e} {:.2e}", rel[0], rel[1]);
    assert!(rel.iter().all(|&r| r <= 1e-13), "{rel:?}");
    let rel = [
        check::<DVec2, f32, 2>([101, 101, 1], &di),
        check::<DVec3, f32, 3>([21, 21, 21], &dubins),
    ];
    eprintln!("f32: max |dV| / max |V| = {:.2e} {:.2e}", rel[0], rel[1]);
    assert!(rel.iter().all(|&r| r <= 2e-5), "{rel:?}");
}

/// The WENO5 line with weights shared per interface (contiguous axis) against the per-node
/// stencil on `values` (line of `chunks` vectors, three ghost values before, slack after).
fn shared_line_matches<T: Real, const L: usize>(values: &[f64], chunks: usize, scale: f64) -> bool {
    let len = chunks * L;
    let base = 3;
    let src: Vec<T> = values[..base + len + 2 * L + 3]
        .iter()
        .map(|&v| T::from_f64(v * scale))
        .collect();
    let inv_dx = T::from_f64(12.5);
    let (mut pm1, mut pp1) = (vec![T::ZERO; len], vec![T::ZERO; len]);
    let one = T::from_f64(1.0);
    let (mut pm2, mut pp2) = (vec![one; len], vec![one; len]);
    let mut work = vec![T::ZERO; LINE_WORK_ARRAYS * (len + L)];
    Weno5Stencil::line::<T, L>(&src, base, 1, len, inv_dx, &mut pm1, &mut pp1, &mut work);
    line_per_node::<Weno5Stencil, T, L>(&src, base, 1, len, inv_dx, &mut pm2, &mut pp2);
    let same = |a: &[T], b: &[T]| {
        a.iter()
            .zip(b)
            .all(|(x, y)| x.to_f64().to_bits() == y.to_f64().to_bits())
    };
    same(&pm1, &pm2) && same(&pp1, &pp2)
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig {
        cases: 512,
        rng_algorithm: proptest::test_runner::RngAlgorithm::ChaCha,
        ..proptest::prelude::ProptestConfig::default()
    })]

    /// The per-interface WENO5 along the contiguous axis gives the per-node
    /// stencil's values bit for bit (both precisions, 1-3 vectors a line, values from 1e-4 to
    /// 1e4 in magnitude, random or a kinked ramp), since its indicators are written
    /// mirror-symmetrically.
    #[test]
    fn shared_weno5_lines_match_the_per_node_stencil_bit_for_bit(
        values in proptest::collection::vec(-1.0_f64..1.0, 3 + 3 * 16 + 2 * 16 + 3),
        chunks in 1..=3_usize,
        scale in -4.0_f64..4.0,
        kinked in proptest::bool::ANY,
    ) {
        let values: Vec<f64> = if kinked {
            values.iter().enumerate().map(|(k, v)| (k as f64 - 20.0).abs() * 0.1 + 1e-3 * v).collect()
        } else {
            values
        };
        let scale = 10f64.powf(scale);
        proptest::prop_assert!(shared_line_matches::<f64, 8>(&values, chunks, scale));
        proptest::prop_assert!(shared_line_matches::<f32, 16>(&values, chunks, scale));
    }
}

#[test]
fn the_smallest_weno5_grids_solve_in_both_precisions() {
    // Five nodes an axis (WENO5's minimum) leave the whole-vector lines mostly padding (5 of 8
    // or 16 lanes) and the widest reads nearest the arrays' ends; every read is a checked slice,
    // so an undersized slack would panic here. The values must be finite and, the tube being
    // V <- min(V, l), at most l(x) = |x - c| - r at every node (f32: to its rounding of l).
    fn check<V: Vector, T: Real>(nodes: [usize; 3], p: &BrtProblem<V>) {
        let mut s = grid_t::<V, T>(nodes).unwrap();
        s.solve(p, &SolverSettings::default()).unwrap();
        for i0 in 0..nodes[0] {
            for i1 in 0..nodes[1] {
                for i2 in 0..nodes[2] {
                    let i = [i0, i1, i2];
                    let v = s.node_value(i);
                    let l = (s.node_position(i) - p.target_center).length() - p.target_radius;
                    assert!(v.is_finite(), "{nodes:?} {:?} {i:?}", T::PRECISION);
                    assert!(
                        v <= l + 1e-6 * (1.0 + l.abs()),
                        "{nodes:?} {i:?}: V {v} > l {l}"
                    );
                }
            }
        }
    }
    let di = di_problem(0.2);
    let dubins = dubins_problem(DVec3::new(-2.0, 0.5, 0.5), 0.5, 0.1);
    for n in [5, 6, 9, 17] {
        check::<DVec2, f64>([n, n, 1], &di);
        check::<DVec2, f32>([n, n, 1], &di);
        check::<DVec3, f64>([n, n, n], &dubins);
        check::<DVec3, f32>([n, n, n], &dubins);
    }
}

/// The robust game on the double integrator against its exact value. A disturbance on the
/// acceleration, |w| <= 0.3, is on the input's own channel: min over u max over w of
/// p2 (u + w) = -(1 - 0.3) |p2|, so the game's value is the nominal exact value with the input
/// box shrunk to [-0.7, 0.7] (ARCHITECTURE.md, "The robust variant"). The grid solves the game
/// with the disturbance term in the Hamiltonian and the dissipation, from the full box; its
/// error against that value falls with the grid as the nominal solver's does.
#[test]
fn the_robust_game_converges_to_the_exact_robust_value() {
    let w = 0.3;
    let mut p = di_problem(0.5);
    p.disturbance = Some((DVec2::new(0.0, -w), DVec2::new(0.0, w)));
    let mut shrunk = p;
    shrunk.disturbance = None;
    shrunk.input = InputBox::symmetric(1.0 - w).unwrap();
    let mut r = Reference::new(&shrunk, 0.002);
    let mut pts = std::vec::Vec::new();
    for i in 0..51 {
        for j in 0..51 {
            let x = DVec2::new(-1.0 + 0.04 * i as f64, -1.0 + 0.04 * j as f64);
            if x.length() <= 0.5 {
                pts.push((x, r.value(x)));
            }
        }
    }
    let errors = |n: usize| {
        let mut s = grid::<DVec2>([n, n, 1]).unwrap();
        s.solve(&p, &SolverSettings::default()).unwrap();
        let mut max: f64 = 0.0;
        let mut sum = 0.0;
        for &(x, v) in &pts {
            let e = (s.interpolate_value(x).unwrap() - v).abs();
            max = max.max(e);
            sum += e;
        }
        (max, sum / pts.len() as f64)
    };
    let (m51, a51) = errors(51);
    let (m101, a101) = errors(101);
    let (m201, a201) = errors(201);
    eprintln!(
        "robust game (|w| <= {w} on the acceleration) vs the exact value with u in [-0.7, 0.7], \
         {} nodes within 0.5: max error 51: {m51:.2e}, 101: {m101:.2e}, 201: {m201:.2e}; mean \
         51: {a51:.2e}, 101: {a101:.2e}, 201: {a201:.2e}",
        pts.len()
    );
    assert!(
        a101 < a51 && a201 < a101,
        "mean error must fall with the grid"
    );
    assert!(m201 < m51, "max error must fall with the grid");
    assert!(a101 < 5e-3 && m101 < 4e-2, "101: {a101:.2e} / {m101:.2e}");
}

/// A disturbance the input cannot answer on its own channel (on the position too): the exact
/// backend's robust value (the Pontryagin difference, an open-loop guarantee) over-approximates
/// the game's value, which the grid solves (feedback answers the disturbance), and both lie
/// above the nominal value.
#[test]
fn the_pontryagin_value_bounds_the_game_from_above() {
    let (lo, hi) = (DVec2::new(-0.05, -0.2), DVec2::new(0.05, 0.2));
    let mut p = di_problem(0.5);
    p.disturbance = Some((lo, hi));
    let mut s = grid::<DVec2>([101, 101, 1]).unwrap();
    s.solve(&p, &SolverSettings::default()).unwrap();
    let mut nominal = grid::<DVec2>([101, 101, 1]).unwrap();
    nominal
        .solve(&di_problem(0.5), &SolverSettings::default())
        .unwrap();
    let k = 250;
    let model = discretize(&p.model, 0.5 / k as f64).unwrap();
    let mut exact: Box<ExactBrt<DVec2, 512>> = Box::default();
    exact
        .prepare(&model, p.input, DVec2::ZERO, 0.1, k, HorizonRule::Full)
        .unwrap();
    exact.disturb(&p.model, 0.5 / k as f64, lo, hi).unwrap();
    let (mut checked, mut above_nominal) = (0, 0);
    let mut worst_gap = f64::INFINITY;
    for i in 0..51 {
        for j in 0..51 {
            let x = DVec2::new(-1.0 + 0.04 * i as f64, -1.0 + 0.04 * j as f64);
            if x.length() > 0.5 {
                continue;
            }
            let game = s.interpolate_value(x).unwrap();
            let pontryagin = exact.query(x).unwrap().value;
            // The grid's own error is about 2e-2 at most (the nominal test): allow it.
            worst_gap = worst_gap.min(pontryagin - game);
            assert!(pontryagin >= game - 3e-2, "{x:?}: {pontryagin} < {game}");
            if game >= nominal.interpolate_value(x).unwrap() - 1e-9 {
                above_nominal += 1;
            }
            checked += 1;
        }
    }
    eprintln!(
        "Pontryagin value - game value over {checked} nodes: at least {worst_gap:.2e}; game >= \
         nominal at {above_nominal}"
    );
    assert!(
        above_nominal * 100 >= checked * 99,
        "{above_nominal} of {checked}"
    );
}
