//! Tests of the `nmpc` baseline.

use super::*;

use crate::testutil::Rng;
use zonoreach_plant_sim::Plant;

fn check_gradient<D: Dynamics + Clone>(nmpc: &Nmpc<D>, x0: D::State, rng: &mut Rng) {
    let n = nmpc.settings.horizon;
    let r = nmpc.input.radius();
    let u: Vec<f64> = (0..n).map(|_| rng.uniform() * r).collect();
    let mut g = vec![0.0; n];
    let j = nmpc.gradient_of(x0, &u, &mut g);
    assert!((j - nmpc.cost_of(x0, &u)).abs() <= 1e-12 * (1.0 + j.abs()));
    let h = 1e-6;
    for i in 0..n {
        let mut up = u.clone();
        let mut dn = u.clone();
        up[i] += h;
        dn[i] -= h;
        let fd = (nmpc.cost_of(x0, &up) - nmpc.cost_of(x0, &dn)) / (2.0 * h);
        assert!(
            (fd - g[i]).abs() <= 1e-6 * (1.0 + g[i].abs()),
            "{}: dJ/du[{i}] adjoint {} vs central difference {fd}",
            nmpc.dynamics.name(),
            g[i]
        );
    }
}

#[test]
fn gradient_matches_central_differences() {
    let mut rng = Rng::new(0xad10);
    for system in [SystemKind::Pendulum, SystemKind::PendulumAsPrinted] {
        let c = ScenarioConfig::preset(system);
        let mut s = NmpcSettings::pendulum(30);
        s.weights.terminal = TerminalWeight::Diagonal(DVec2::new(3.0, 0.5));
        s.weights.r = 0.05;
        let mut nmpc = Nmpc::pendulum(&c, s).unwrap();
        nmpc.u_prev = 0.7;
        check_gradient(&nmpc, DVec2::new(0.4, -1.0), &mut rng);
    }
    // The default pendulum setting: the full LQR terminal matrix.
    let c = ScenarioConfig::preset(SystemKind::Pendulum);
    let nmpc = Nmpc::pendulum(&c, NmpcSettings::pendulum(20)).unwrap();
    assert!(nmpc.terminal.x_axis.y != 0.0, "P is a full matrix");
    check_gradient(&nmpc, DVec2::new(-0.3, 2.0), &mut rng);
    let c = ScenarioConfig::preset(SystemKind::Dubins);
    let mut s = NmpcSettings::dubins();
    s.weights.q = DVec3::new(1.0, 2.0, 0.5);
    let nmpc = Nmpc::dubins(&c, s).unwrap();
    // A heading near pi so that the wrapped error is exercised.
    check_gradient(&nmpc, DVec3::new(-2.0, 0.5, 3.0), &mut rng);
}

/// The solution is admissible, and its cost is the cost of the model trajectory that the
/// plant reproduces exactly (same RK4): the model equations hold bit for bit.
#[test]
fn solution_is_admissible_and_matches_the_plant() {
    let c = ScenarioConfig::preset(SystemKind::Pendulum);
    let mut nmpc = Nmpc::pendulum(&c, NmpcSettings::pendulum(15)).unwrap();
    let x0 = DVec2::new(c.x0[0], c.x0[1]);
    let s = nmpc.step(x0).unwrap();
    assert_eq!(s.status, SolveStatus::Solved, "{s:?}");
    assert!(s.iterations > 0);
    let plan = nmpc.plan().to_vec();
    assert!(plan.iter().all(|u| u.abs() <= 2.0));
    // Replay the plan on the plant and recompute the cost from the plant's states.
    let p = c.pendulum().unwrap();
    let mut plant = Plant::new(p, x0, c.dt).unwrap();
    let w = NmpcWeights::<DVec2>::matlab_defaults();
    let mut j = 0.0;
    let mut prev = 0.0;
    let mut x = x0;
    for &u in &plan {
        x = plant.step(u).unwrap();
        j += x.dot(x) * w.q.x + w.r_rate * (u - prev) * (u - prev);
        prev = u;
    }
    j += (nmpc.terminal * x).dot(x);
    let model = cost(
        &CostData {
            u_prev: 0.0,
            ..nmpc.cost_data(x0)
        },
        &plan,
    );
    assert!((j - model).abs() <= 1e-12 * j, "plant {j} vs model {model}");
    // PANOC's reported cost is the cost of its result.
    assert!((nmpc.last_cost() - model).abs() <= 1e-12 * model);
    // Warm start: the warm-started plan of the next solve starts from the shifted plan.
    for _ in 1..5 {
        assert!(!nmpc.step(x0).unwrap().resolved);
    }
    assert_eq!(nmpc.plan_cursor(), 5);
}

#[test]
fn not_converged_solves_fall_back() {
    let c = ScenarioConfig::preset(SystemKind::Pendulum);
    let mut s = NmpcSettings::pendulum(15);
    s.solver.max_iter = 1;
    s.solver.tolerance = 1e-14;
    let mut nmpc = Nmpc::pendulum(&c, s).unwrap();
    let x0 = DVec2::new(c.x0[0], c.x0[1]);
    for _ in 0..12 {
        let st = nmpc.step(x0).unwrap();
        assert_eq!(st.u, 0.0, "the initial plan (box centre) is kept");
        if st.resolved {
            assert!(st.fallback && st.status == SolveStatus::NotConverged);
        }
    }
    assert_eq!(nmpc.stats().fallbacks, 3);
    assert_eq!(nmpc.stats().solves, 3);
}

#[test]
fn bad_settings_are_typed_errors() {
    let c = ScenarioConfig::preset(SystemKind::Pendulum);
    let p = NmpcSettings::pendulum(15);
    let e = |s: NmpcSettings<DVec2>| Nmpc::pendulum(&c, s).unwrap_err();
    assert!(matches!(
        e(NmpcSettings { horizon: 0, ..p }),
        BaselineError::HorizonOutOfRange { .. }
    ));
    assert!(matches!(
        e(NmpcSettings {
            horizon: NMPC_MAX_HORIZON + 1,
            control_horizon: 5,
            ..p
        }),
        BaselineError::HorizonOutOfRange {
            max: NMPC_MAX_HORIZON,
            ..
        }
    ));
    assert_eq!(
        e(NmpcSettings { horizon: 3, ..p }),
        BaselineError::ControlHorizonTooLong { n_c: 5, k: 3 }
    );
    let mut bad = p;
    bad.weights.q = DVec2::new(1.0, -0.1);
    assert!(matches!(
        e(bad),
        BaselineError::InvalidSetting {
            name: "weights.q",
            ..
        }
    ));
    let mut bad = p;
    bad.weights.r_rate = f64::NAN;
    assert!(matches!(
        e(bad),
        BaselineError::InvalidSetting {
            name: "weights.r_rate",
            ..
        }
    ));
    let mut bad = p;
    bad.weights.q = DVec2::ZERO;
    assert!(matches!(e(bad), BaselineError::InvalidSetting { .. }));
    let mut bad = p;
    bad.solver.max_iter = 0;
    assert!(matches!(
        e(bad),
        BaselineError::InvalidSetting {
            name: "solver.max_iter",
            ..
        }
    ));
    let mut bad = p;
    bad.solver.tolerance = 0.0;
    assert!(matches!(e(bad), BaselineError::InvalidSetting { .. }));
    let mut bad = p;
    bad.solver.lbfgs_memory = 0;
    assert!(matches!(e(bad), BaselineError::InvalidSetting { .. }));
    let d = ScenarioConfig::preset(SystemKind::Dubins);
    assert!(matches!(
        Nmpc::pendulum(&d, p),
        Err(BaselineError::WrongSystem { .. })
    ));
    assert!(matches!(
        Nmpc::dubins(&c, NmpcSettings::dubins()),
        Err(BaselineError::WrongSystem { .. })
    ));
    let mut ds = NmpcSettings::dubins();
    ds.weights.terminal = TerminalWeight::Lqr;
    let err = Nmpc::dubins(&d, ds).unwrap_err();
    assert!(
        matches!(err, BaselineError::RiccatiNotConverged { .. }),
        "{err:?}"
    );
    let mut nmpc = Nmpc::pendulum(&c, p).unwrap();
    assert_eq!(
        nmpc.step(DVec2::new(f64::NAN, 0.0)),
        Err(BaselineError::NonFiniteState)
    );
    assert!(
        e(NmpcSettings { horizon: 0, ..p })
            .to_string()
            .contains("from 1 to 200")
    );
}
