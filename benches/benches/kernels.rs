//! Criterion benchmarks of the ZonoReach kernels: discretisation, FRT + intermediate target,
//! the identified model's fit, the state estimators' step.
//!
//! Inputs are prepared outside the timed closures and passed through `black_box`.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use glam::{DVec2, DVec3};
use std::hint::black_box;
use zonoreach_core::discretize::DiscreteModel;
use zonoreach_core::discretize::discretize;
use zonoreach_core::frt::{ForwardTube, IntermediateTarget};
use zonoreach_core::hj::SolverSettings;
use zonoreach_core::identify::{
    Fit, MAX_WINDOW, Regression, TransitionWindow, continuous, fit, refine_output_error,
};
use zonoreach_core::policy::ZonoReachSettings;
use zonoreach_core::zonotope::{ReductionMethod, Zonotope};
use zonoreach_core::{DoubleIntegrator, DubinsCar, Dynamics, Pendulum, PendulumGravity};
use zonoreach_runtime::harness::{grid_brt, grid_brt_in};

const DT: f64 = 0.01;

fn bench_discretize(c: &mut Criterion) {
    let mut g = c.benchmark_group("discretize");
    let di = DoubleIntegrator::default()
        .linearize(DVec2::new(0.5, 0.25), 0.0)
        .expect("valid state");
    let pend = Pendulum::paper(PendulumGravity::CentreOfMass)
        .linearize(DVec2::new(core::f64::consts::PI / 12.0, 0.0), 0.0)
        .expect("valid state");
    let car = DubinsCar::default()
        .linearize(DVec3::new(-2.0, 0.5, core::f64::consts::FRAC_PI_6), 0.0)
        .expect("valid state");
    g.bench_function("double-integrator", |b| {
        b.iter(|| discretize(black_box(&di), black_box(DT)))
    });
    g.bench_function("pendulum", |b| {
        b.iter(|| discretize(black_box(&pend), black_box(DT)))
    });
    g.bench_function("dubins", |b| {
        b.iter(|| discretize(black_box(&car), black_box(DT)))
    });
    g.finish();
}

fn bench_frt(c: &mut Criterion) {
    let mut g = c.benchmark_group("frt_intermediate_target");
    let di = DoubleIntegrator::default();
    let x0 = DVec2::new(0.5, 0.25);
    let m2 = discretize(&di.linearize(x0, 0.0).expect("valid"), DT).expect("valid");
    let mut tube2 = Box::new(ForwardTube::<DVec2, 256>::new());
    let mut it2 = Box::new(IntermediateTarget::<DVec2, 256>::new());
    g.bench_function("double-integrator/k=50", |b| {
        b.iter(|| {
            tube2
                .compute(black_box(&m2), black_box(x0), di.input_box(), 50)
                .expect("ok");
            tube2
                .intermediate_target(black_box(DVec2::ZERO), &mut it2)
                .expect("ok");
            black_box(it2.distance)
        })
    });
    let car = DubinsCar::default();
    let y0 = DVec3::new(-2.0, 0.5, core::f64::consts::FRAC_PI_6);
    let m3 = discretize(&car.linearize(y0, 0.0).expect("valid"), DT).expect("valid");
    let mut tube3 = Box::new(ForwardTube::<DVec3, 256>::new());
    let mut it3 = Box::new(IntermediateTarget::<DVec3, 256>::new());
    g.bench_function("dubins/k=40", |b| {
        b.iter(|| {
            tube3
                .compute(black_box(&m3), black_box(y0), car.input_box(), 40)
                .expect("ok");
            tube3
                .intermediate_target(black_box(DVec3::ZERO), &mut it3)
                .expect("ok");
            black_box(it3.distance)
        })
    });
    g.finish();

    // Scaling with the horizon k.
    let mut g = c.benchmark_group("frt_scaling_k");
    for k in [10usize, 25, 50, 100, 200] {
        g.bench_with_input(BenchmarkId::new("double-integrator", k), &k, |b, &k| {
            b.iter(|| {
                tube2
                    .compute(&m2, black_box(x0), di.input_box(), k)
                    .expect("ok");
                tube2
                    .intermediate_target(black_box(DVec2::ZERO), &mut it2)
                    .expect("ok");
                black_box(it2.distance)
            })
        });
        g.bench_with_input(BenchmarkId::new("dubins", k), &k, |b, &k| {
            b.iter(|| {
                tube3
                    .compute(&m3, black_box(y0), car.input_box(), k)
                    .expect("ok");
                tube3
                    .intermediate_target(black_box(DVec3::ZERO), &mut it3)
                    .expect("ok");
                black_box(it3.distance)
            })
        });
    }
    g.finish();
}

fn bench_brt(c: &mut Criterion) {
    let settings = SolverSettings::default(); // WENO5 + RK3, CFL 0.75
    let mut g = c.benchmark_group("brt_solve");
    g.sample_size(10);
    let di = zonoreach_benches::di_brt_problem();
    let du = zonoreach_benches::dubins_brt_problem();
    // f64 under the names these benchmarks had before the solver became generic; f32 with a
    // suffix.
    macro_rules! solves {
        ($t:ty, $suffix:literal) => {
            for n in [51, 101] {
                let mut s = grid_brt_in::<DVec2, $t>(n).expect("2-D");
                g.bench_function(
                    format!("double-integrator/{n}x{n}/weno5-rk3{}", $suffix),
                    |b| b.iter(|| s.solve(black_box(&di), &settings).expect("solves")),
                );
            }
            for n in [21, 41] {
                let mut s = grid_brt_in::<DVec3, $t>(n).expect("3-D");
                g.bench_function(format!("dubins/{n}^3/weno5-rk3{}", $suffix), |b| {
                    b.iter(|| s.solve(black_box(&du), &settings).expect("solves"))
                });
            }
        };
    }
    solves!(f64, "");
    solves!(f32, "-f32");
    g.finish();

    let mut s101 = grid_brt::<DVec2>(101).expect("2-D");
    s101.solve(&di, &settings).expect("solves");
    let mut s41 = grid_brt::<DVec3>(41).expect("3-D");
    s41.solve(&du, &settings).expect("solves");
    let mut g = c.benchmark_group("brt_query");
    let x2 = DVec2::new(0.5, 0.25);
    g.bench_function("double-integrator/101x101", |b| {
        b.iter(|| s101.query(black_box(x2)).expect("inside"))
    });
    let x3 = du.target_center + DVec3::new(0.11, -0.07, 0.05);
    g.bench_function("dubins/41^3", |b| {
        b.iter(|| s41.query(black_box(x3)).expect("inside"))
    });
    g.finish();
}

/// The FRT propagated step by step as one zonotope with Girard order reduction to order 4 after
/// every step (the classical reachability-toolbox recursion), and the distance of every FRS to
/// the target: the alternative to the policy's unreduced tube, whose generators are shared
/// between the FRSs.
fn frt_reduced<V: zonoreach_core::Vector>(
    m: &DiscreteModel<V>,
    x0: V,
    input: zonoreach_core::InputBox,
    k: usize,
    target: V,
) -> f64 {
    let mut z = Zonotope::<V, 64>::point(x0).expect("finite");
    let mut best = f64::INFINITY;
    for _ in 0..k {
        z.affine_map(m.ad, m.ed);
        z.add_input_box(m.bd, input).expect("capacity");
        z.reduce(ReductionMethod::Girard, 4).expect("order");
        best = best.min(z.as_ref().distance(target).expect("finite"));
    }
    best
}

fn bench_frt_reduced(c: &mut Criterion) {
    let di = DoubleIntegrator::default();
    let x0 = DVec2::new(0.5, 0.25);
    let m2 = discretize(&di.linearize(x0, 0.0).expect("valid"), DT).expect("valid");
    let car = DubinsCar::default();
    let y0 = DVec3::new(-2.0, 0.5, core::f64::consts::FRAC_PI_6);
    let m3 = discretize(&car.linearize(y0, 0.0).expect("valid"), DT).expect("valid");
    let mut g = c.benchmark_group("frt_scaling_k_reduced");
    for k in [10usize, 25, 50, 100, 200] {
        g.bench_with_input(BenchmarkId::new("double-integrator", k), &k, |b, &k| {
            b.iter(|| frt_reduced(&m2, black_box(x0), di.input_box(), k, DVec2::ZERO))
        });
        g.bench_with_input(BenchmarkId::new("dubins", k), &k, |b, &k| {
            b.iter(|| frt_reduced(&m3, black_box(y0), car.input_box(), k, DVec3::ZERO))
        });
    }
    g.finish();
}

/// A window of 32 transitions of `model` (RK4 at DT, Thue-Morse inputs after a turn of the
/// start-up, as the policy sees them) ending at the returned state.
fn window<D: Dynamics>(
    model: &D,
    x0: D::State,
) -> (TransitionWindow<D::State, MAX_WINDOW>, D::State) {
    let mut w = TransitionWindow::new();
    let mut x = x0;
    let u_max = model.input_box().hi();
    for i in 0..32_u32 {
        let u = if (i / 3).count_ones() % 2 == 0 {
            u_max
        } else {
            -u_max
        };
        let k1 = model.f(x, u);
        let k2 = model.f(x + k1 * (0.5 * DT), u);
        let k3 = model.f(x + k2 * (0.5 * DT), u);
        let k4 = model.f(x + k3 * DT, u);
        let next = model.wrap_state(x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (DT / 6.0));
        w.push(x, u, next).expect("finite");
        x = next;
    }
    (w, x)
}

fn bench_identify(c: &mut Criterion) {
    // The identified model of one replan, per scenario, at the presets' settings
    // (window 32, lambda 1, ridge 1e-3 towards the previous fit): the fit alone (Givens
    // square-root form, the excitation's pivot, back substitution), and with the
    // continuous model the grid backend and eq. (21) use (matrix logarithm, Phi, two solves),
    // with the sensor noise's compensation (`identify.noise`), and with the output-error
    // refinement on top of that (`identify.output_error`).
    let mut g = c.benchmark_group("identify");
    let reg = ZonoReachSettings::paper(50, 5).regression();
    fn pair<D: Dynamics>(
        g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
        name: &str,
        model: &D,
        x0: D::State,
        reg: &Regression,
    ) {
        let (w, x) = window(model, x0);
        let angles = model.angle_axes();
        let prior = Fit::persistence(x);
        g.bench_function(format!("{name}/fit"), |b| {
            b.iter(|| fit(black_box(&w), black_box(x), angles, reg, &prior).expect("fits"))
        });
        // Told the sensor noise: the noise ridge's n rows and the compensation's forward
        // substitution on top.
        let noisy = Regression {
            noise_sd: [0.01; 4],
            ..*reg
        };
        g.bench_function(format!("{name}/fit+noise"), |b| {
            b.iter(|| fit(black_box(&w), black_box(x), angles, &noisy, &prior).expect("fits"))
        });
        // With the output-error refinement (`identify.output_error = 3`): three Gauss-Newton
        // steps on the window's simulated run, each folding (N + 1) n data rows and n p ridge
        // rows of n p + n entries (and one pass more for the last iterate's cost).
        let refined = Regression {
            output_error_iterations: 3,
            ..noisy
        };
        g.bench_function(format!("{name}/fit+noise+output-error"), |b| {
            b.iter(|| {
                let f = fit(black_box(&w), black_box(x), angles, &refined, &prior).expect("fits");
                refine_output_error(black_box(&w), x, angles, &refined, &f).expect("refines")
            })
        });
        g.bench_function(format!("{name}/fit+continuous"), |b| {
            b.iter(|| {
                let f = fit(black_box(&w), black_box(x), angles, reg, &prior).expect("fits");
                continuous(&f.discrete(DT)).expect("a logarithm")
            })
        });
    }
    pair(
        &mut g,
        "double-integrator",
        &DoubleIntegrator::default(),
        DVec2::new(0.5, 0.25),
        &reg,
    );
    pair(
        &mut g,
        "pendulum",
        &Pendulum::paper(PendulumGravity::CentreOfMass),
        DVec2::new(core::f64::consts::PI / 12.0, 0.0),
        &reg,
    );
    pair(
        &mut g,
        "dubins",
        &DubinsCar::default(),
        DVec3::new(-2.0, 0.5, core::f64::consts::FRAC_PI_6),
        &reg,
    );
    g.finish();
}

/// One estimator step (correction by the position, prediction) of the double integrator and the
/// chain of four integrators, the set-membership estimator against the EKF. The simulated state
/// follows the estimator's model under an alternating input, so every measurement is consistent
/// and the state stays bounded over the benchmark's iterations.
fn bench_estimate(c: &mut Criterion) {
    use glam::{DMat2, DMat4, DVec4};
    use zonoreach_core::ChainOfIntegrators4;
    use zonoreach_core::estimate::{Ekf, Sensor, SetEstimator};
    let mut g = c.benchmark_group("estimate");
    let di = DoubleIntegrator::default();
    let m2 = discretize(&di.linearize(DVec2::ZERO, 0.0).expect("valid"), DT).expect("valid");
    let s2 = Sensor::<DVec2>::components(&[0], &[0.01]).expect("valid");
    let start2 = Zonotope::from_box(DVec2::splat(-1.0), DVec2::splat(1.0)).expect("valid");
    let mut set2 = SetEstimator::<DVec2, 32>::new(start2, s2.clone()).expect("valid");
    let mut ekf2 =
        Ekf::new(DVec2::ZERO, DMat2::IDENTITY, DMat2::IDENTITY * 1e-6, s2).expect("valid");
    let (mut x, mut xe, mut k) = (DVec2::ZERO, DVec2::ZERO, 0u64);
    g.bench_function("set/double-integrator/P=32", |b| {
        b.iter(|| {
            k += 1;
            let u = if k % 2 == 0 { 1.0 } else { -1.0 };
            set2.correct(black_box(&[x.x])).expect("consistent");
            set2.predict(&m2, u, DVec2::ZERO).expect("finite");
            x = m2.step(x, u);
        })
    });
    g.bench_function("ekf/double-integrator", |b| {
        b.iter(|| {
            k += 1;
            let u = if k % 2 == 0 { 1.0 } else { -1.0 };
            ekf2.correct(black_box(&[xe.x])).expect("finite");
            ekf2.predict(&m2, u).expect("finite");
            xe = m2.step(xe, u);
        })
    });
    let quad = ChainOfIntegrators4::default();
    let m4 = discretize(&quad.linearize(DVec4::ZERO, 0.0).expect("valid"), 0.04).expect("valid");
    let s4 = Sensor::<DVec4>::components(&[0], &[0.01]).expect("valid");
    let start4 = Zonotope::from_box(DVec4::splat(-1.0), DVec4::splat(1.0)).expect("valid");
    let mut set4 = SetEstimator::<DVec4, 48>::new(start4, s4.clone()).expect("valid");
    let mut ekf4 =
        Ekf::new(DVec4::ZERO, DMat4::IDENTITY, DMat4::IDENTITY * 1e-6, s4).expect("valid");
    let (mut x4, mut x4e) = (DVec4::ZERO, DVec4::ZERO);
    g.bench_function("set/quad-integrator/P=48", |b| {
        b.iter(|| {
            k += 1;
            let u = if k % 2 == 0 { 1.0 } else { -1.0 };
            set4.correct(black_box(&[x4.x])).expect("consistent");
            set4.predict(&m4, u, DVec4::ZERO).expect("finite");
            x4 = m4.step(x4, u);
        })
    });
    g.bench_function("ekf/quad-integrator", |b| {
        b.iter(|| {
            k += 1;
            let u = if k % 2 == 0 { 1.0 } else { -1.0 };
            ekf4.correct(black_box(&[x4e.x])).expect("finite");
            ekf4.predict(&m4, u).expect("finite");
            x4e = m4.step(x4e, u);
        })
    });
    g.finish();
}

criterion_group!(
    benches,
    bench_estimate,
    bench_discretize,
    bench_frt,
    bench_frt_reduced,
    bench_brt,
    bench_identify
);
criterion_main!(benches);
