//! The identified policy against plants whose equations it is never given.
use crate::discretize::discretize;
use crate::exact::ExactBrt;
use crate::policy::{BrtBackend, ModelSource, ZonoReach, ZonoReachSettings};
use crate::{Dynamics, InputBox, Matrix, Unknown};
use glam::{DMat2, DVec2};

/// A damped spring-mass plant with an actuator gain: none of the crate's models.
#[derive(Debug, Clone, Copy)]
struct SpringMass;

impl Dynamics for SpringMass {
    type State = DVec2;
    fn name(&self) -> &'static str {
        "spring-mass"
    }
    fn f(&self, x: DVec2, u: f64) -> DVec2 {
        DVec2::new(x.y, -2.0 * x.x - 0.4 * x.y + 1.5 * u)
    }
    fn jacobians(&self, _x: DVec2, _u: f64) -> (DMat2, DVec2) {
        (
            DMat2::from_cols(DVec2::new(0.0, -2.0), DVec2::new(1.0, -0.4)),
            DVec2::new(0.0, 1.5),
        )
    }
    fn input_box(&self) -> InputBox {
        InputBox::symmetric(1.0).unwrap()
    }
}

fn rk4<D: Dynamics>(d: &D, x: D::State, u: f64, dt: f64) -> D::State {
    let k1 = d.f(x, u);
    let k2 = d.f(x + k1 * (0.5 * dt), u);
    let k3 = d.f(x + k2 * (0.5 * dt), u);
    let k4 = d.f(x + k3 * dt, u);
    x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0)
}

/// The identified settings most of these tests share: the exact backend, four start-up
/// steps, the paper's k and n_c.
fn identified() -> ZonoReachSettings {
    let mut s = ZonoReachSettings::paper(50, 5);
    s.brt.backend = BrtBackend::Exact;
    s.model = ModelSource::Identified;
    s.identify.startup_steps = 4;
    s
}

/// A policy with `settings` on the spring-mass plant's `Unknown` twin (no f, no
/// Jacobians): goal 0, radius 0.05, dt 0.01, the exact backend.
fn blind(settings: ZonoReachSettings) -> ZonoReach<Unknown<DVec2>, 64, ExactBrt<DVec2, 64>> {
    let unknown = Unknown::<DVec2>::new("spring-mass", SpringMass.input_box(), &[]);
    ZonoReach::new(unknown, settings, 0.01, DVec2::ZERO, 0.05, ExactBrt::new()).unwrap()
}

/// Runs `policy` on `plant` from x0 for at most `steps`; the time to reach.
fn run<D: Dynamics<State = DVec2>>(
    policy: &mut ZonoReach<D, 64, ExactBrt<DVec2, 64>>,
    plant: &SpringMass,
    x0: DVec2,
    dt: f64,
) -> Option<f64> {
    let mut x = x0;
    for k in 0..600 {
        if policy.reached(x) {
            return Some(k as f64 * dt);
        }
        let info = policy.step(x).unwrap();
        assert!(info.u.is_finite() && plant.input_box().contains(info.u));
        x = rk4(plant, x, info.u, dt);
    }
    None
}

#[test]
fn an_identified_policy_drives_a_plant_it_does_not_know() {
    // The policy's model is `Unknown`: its f and Jacobians panic, so completing the run
    // shows the identified path never used a model. The same policy with the plant's
    // Jacobians is the reference: within 10 % of its time to reach, the start-up's four
    // steps included.
    let dt = 0.01;
    let mut settings = ZonoReachSettings::paper(50, 5);
    settings.brt.backend = BrtBackend::Exact;
    settings.brt.exact_intermediate_radius = 0.005;
    settings.identify.startup_steps = 4;
    let (x0, goal, radius) = (DVec2::new(0.6, 0.0), DVec2::ZERO, 0.05);
    let plant = SpringMass;
    let blind = Unknown::<DVec2>::new("spring-mass", plant.input_box(), &[]);
    let identified = ZonoReachSettings {
        model: ModelSource::Identified,
        ..settings
    };
    let mut p = ZonoReach::new(blind, identified, dt, goal, radius, ExactBrt::new()).unwrap();
    let t_id = run(&mut p, &plant, x0, dt).expect("the identified policy reaches");
    // The plant is linear: the last plan's model is its exact ZOH (to the ridge's 1e-3 pull
    // where the window is poorly excited, and rounding).
    let truth = discretize(&plant.linearize(DVec2::ZERO, 0.0).unwrap(), dt).unwrap();
    let local = p.plan().local_model().expect("an identified plan");
    let err = (0..2)
        .flat_map(|i| (0..2).map(move |j| (i, j)))
        .map(|(i, j)| (local.discrete.ad.get(i, j) - truth.ad.get(i, j)).abs())
        .fold(0.0, f64::max);
    assert!(err < 1e-6, "A_d error {err:.3e}");
    assert!((local.discrete.bd - truth.bd).length() < 1e-6 * truth.bd.length());
    let stats = p.identify_stats();
    assert_eq!(stats.excitation_steps, 4);
    assert!(stats.trusted > 0);
    let mut p = ZonoReach::new(plant, settings, dt, goal, radius, ExactBrt::new()).unwrap();
    let t_jac = run(&mut p, &plant, x0, dt).expect("the Jacobian policy reaches");
    std::eprintln!("spring-mass: identified {t_id:.2} s, Jacobian {t_jac:.2} s");
    assert!(
        t_id <= 1.1 * t_jac,
        "identified {t_id} s vs Jacobian {t_jac} s"
    );
}

#[test]
fn the_hysteresis_filter_holds_no_start_up_command() {
    // The hysteresis filter holds the last planned command while |B^T grad V| is inside
    // its band; the start-up excitation's last symbol (+1 here: +1 -1 -1 +1) is no
    // decision, so the first planned command is the plain one, as without the filter, and
    // only planned commands are held after it. A band of 1e3 holds every planned command.
    let plant = SpringMass;
    let plain = identified();
    let mut held = plain;
    held.chattering.mode = crate::policy::ChatteringMode::Hysteresis;
    held.chattering.hysteresis_band = 1e3;
    let (mut a, mut b) = (blind(plain), blind(held));
    let dt = 0.01;
    let mut x = DVec2::new(0.6, 0.0);
    let mut last_excitation = 0.0;
    for _ in 0..4 {
        let (ua, ub) = (a.step(x).unwrap().u, b.step(x).unwrap().u);
        assert_eq!(ua, ub);
        last_excitation = ua;
        x = rk4(&plant, x, ua, dt);
    }
    let (first_a, first_b) = (a.step(x).unwrap(), b.step(x).unwrap());
    assert!(first_a.replanned && first_b.replanned);
    // The plain first command differs from the excitation's last symbol (so that a held
    // start-up command would show), and the filtered one is the plain one.
    assert_eq!(last_excitation, 1.0);
    assert_eq!(first_a.u, -1.0);
    assert_eq!(first_b.u, first_a.u);
    // From then on the filter holds the planned command.
    x = rk4(&plant, x, first_b.u, dt);
    for _ in 0..20 {
        let info = b.step(x).unwrap();
        assert_eq!(info.u, first_b.u);
        x = rk4(&plant, x, info.u, dt);
    }
}

#[test]
fn a_jacobian_prior_replaces_the_start_up() {
    // With `identify.prior = "jacobian"` the first plans use the prior's model: no start-up
    // excitation, and the first replan at step 0.
    let plant = SpringMass;
    let mut settings = identified();
    settings.identify.prior = crate::policy::IdentifyPrior::Jacobian;
    let mut p = ZonoReach::new(plant, settings, 0.01, DVec2::ZERO, 0.05, ExactBrt::new()).unwrap();
    let info = p.step(DVec2::new(0.6, 0.0)).unwrap();
    assert!(info.replanned);
    assert_eq!(p.identify_stats().prior_models, 1);
    assert!(run(&mut p, &plant, DVec2::new(0.6, 0.0), 0.01).is_some());
    let stats = p.identify_stats();
    assert_eq!(stats.excitation_steps, 0);
    assert!(stats.trusted > 0, "{stats:?}");
}

#[test]
fn the_robust_check_sees_an_identified_input_channel() {
    // An identified B is not exactly sparse; the robust variant's check that the
    // disturbance does not overpower the input still finds the driven component (here 1,
    // B = 1.5 there: a box of half-width 2 is 1.33 in input units) at the first replan.
    let plant = SpringMass;
    let mut settings = identified();
    settings.robust.enabled = true;
    settings.robust.disturbance_lo = crate::policy::Entries::new(&[0.0, -2.0]).unwrap();
    settings.robust.disturbance_hi = crate::policy::Entries::new(&[0.0, 2.0]).unwrap();
    let mut p = blind(settings);
    let mut x = DVec2::new(0.6, 0.0);
    let mut failed = None;
    for k in 0..6 {
        match p.step(x) {
            Ok(info) => x = rk4(&plant, x, info.u, 0.01),
            Err(e) => {
                failed = Some((k, e));
                break;
            }
        }
    }
    match failed {
        Some((4, crate::policy::PolicyError::DisturbanceExceedsInput { axis: 1, .. })) => {}
        other => panic!("expected the check at step 4, got {other:?}"),
    }
}

#[test]
fn a_forgotten_state_records_no_transition() {
    // `forget_transition` before every step: no transition is ever recorded, so no fit
    // is possible and the start-up goes on (one extension per step after the first 4);
    // without it the fifth step replans with a trusted fit.
    let plant = SpringMass;
    for forget in [true, false] {
        let mut p = blind(identified());
        let mut x = DVec2::new(0.6, 0.0);
        for _ in 0..10 {
            if forget {
                p.forget_transition();
            }
            let info = p.step(x).unwrap();
            x = rk4(&plant, x, info.u, 0.01);
        }
        let stats = p.identify_stats();
        if forget {
            assert_eq!(
                (stats.trusted, stats.startup_extensions),
                (0, 6),
                "{stats:?}"
            );
        } else {
            assert_eq!((stats.trusted, stats.excitation_steps), (2, 4), "{stats:?}");
        }
    }
}

#[test]
fn a_rank_deficient_regression_is_a_counted_fallback() {
    // Without a ridge, a window of constant input (bang-bang between switches) has no
    // unique solution: the previous fit is kept and counted, every command stays finite
    // and in the box (`run` asserts it), and the run still reaches.
    let plant = SpringMass;
    let mut settings = identified();
    settings.identify.prior_weight = 0.0;
    settings.identify.window = 8;
    let mut p = blind(settings);
    assert!(run(&mut p, &plant, DVec2::new(0.6, 0.0), 0.01).is_some());
    let stats = p.identify_stats();
    assert!(stats.fallbacks > 0, "{stats:?}");
    assert!(stats.trusted > 0, "{stats:?}");
}

#[test]
#[should_panic(expected = "not given")]
fn the_jacobian_path_on_an_unknown_model_panics() {
    // The guard itself: the Jacobian policy on `Unknown` calls its Jacobians at once.
    let mut settings = ZonoReachSettings::paper(50, 5);
    settings.brt.backend = BrtBackend::Exact;
    let mut p = blind(settings);
    let _ = p.step(DVec2::new(0.6, 0.0));
}
