//! Tests of the `linear_mpc` baseline.

use super::*;
use zonoreach_plant_sim::Plant;

fn scenario() -> ScenarioConfig {
    ScenarioConfig::preset(SystemKind::DoubleIntegrator)
}

#[test]
fn riccati_solution_satisfies_the_equation() {
    let c = scenario();
    for r in [0.0, 1e-3, 1.0] {
        for q in [DVec2::ONE, DVec2::new(1.0, 0.1)] {
            let mpc = LinearMpc::new(
                &c,
                MpcSettings {
                    q,
                    control_weight: r,
                    ..MpcSettings::paper()
                },
            )
            .unwrap();
            let p = mpc.terminal_weight();
            let (a, b) = mpc.model();
            let qm = DMat2::from_diagonal(q);
            let atpb = a.transpose() * (p * b);
            let rhs = qm + a.transpose() * p * a
                - DMat2::from_fn(|i, j| atpb[i] * atpb[j] / ((p * b).dot(b) + r));
            let res = (0..2)
                .flat_map(|i| (0..2).map(move |j| (i, j)))
                .map(|(i, j)| (rhs.get(i, j) - p.get(i, j)).abs())
                .fold(0.0, f64::max);
            let size = p.x_axis.x.abs().max(p.y_axis.y.abs());
            assert!(
                res <= 1e-10 * size,
                "DARE residual {res:e} (|P| {size}), r = {r}"
            );
            assert!(
                p.determinant() > 0.0 && p.x_axis.x > 0.0,
                "P is positive definite"
            );
        }
    }
}

/// Unconstrained (huge box) with a control penalty: receding-horizon MPC with the LQR
/// terminal cost is exactly the LQR law u = -K e, K = (B^T P B + r)^{-1} B^T P A.
#[test]
fn unconstrained_mpc_is_the_lqr_gain() {
    let mut c = scenario();
    c.model.u_max = 1e6;
    for r in [1.0, 0.01] {
        let mut mpc = LinearMpc::new(
            &c,
            MpcSettings {
                horizon: 10,
                control_horizon: 1,
                control_weight: r,
                solver: QpSettings {
                    max_iter: 200,
                    tolerance: 1e-10,
                },
                ..MpcSettings::paper()
            },
        )
        .unwrap();
        let p = mpc.terminal_weight();
        let (a, b) = mpc.model();
        let k_gain = (a.transpose() * (p * b)) / ((p * b).dot(b) + r);
        for x in [DVec2::new(0.5, 0.25), DVec2::new(-1.0, 2.0)] {
            let s = mpc.step(x).unwrap();
            let want = -k_gain.dot(x);
            assert!(
                (s.u - want).abs() <= 1e-6 * (1.0 + want.abs()),
                "MPC {} vs LQR {want} at {x:?}, r = {r}",
                s.u
            );
        }
    }
}

/// The applied plan is admissible, optimal within the box (KKT by perturbation) and its
/// prediction is the plant's own trajectory (the plant is RK4, exact for the double
/// integrator under zero-order hold): the model equations hold to 1e-12.
#[test]
fn qp_solution_is_admissible_and_consistent_with_the_plant() {
    let c = scenario();
    let mut mpc = LinearMpc::new(&c, MpcSettings::paper()).unwrap();
    let x0 = DVec2::new(0.5, 0.25);
    let s = mpc.step(x0).unwrap();
    assert_eq!(s.status, SolveStatus::Solved);
    let plan = mpc.plan().to_vec();
    assert!(plan.iter().all(|u| u.abs() <= 1.0));
    let mut pred = vec![DVec2::ZERO; plan.len()];
    mpc.predict(x0, &plan, &mut pred);
    let mut plant = Plant::new(DoubleIntegrator::default(), x0, c.dt).unwrap();
    for (j, &u) in plan.iter().enumerate() {
        let x = plant.step(u).unwrap();
        assert!(
            (x - pred[j]).length() < 1e-12,
            "step {j}: {x:?} vs {:?}",
            pred[j]
        );
    }
    // No admissible coordinate perturbation lowers the cost (to the solver's accuracy).
    let j0 = mpc.qp_cost(x0, &plan);
    for i in 0..plan.len() {
        for d in [-1e-3, 1e-3] {
            let mut v = plan.clone();
            v[i] = (v[i] + d).clamp(-1.0, 1.0);
            assert!(
                mpc.qp_cost(x0, &v) >= j0 - 1e-9 * (1.0 + j0.abs()),
                "coordinate {i}"
            );
        }
    }
}

#[test]
fn control_horizon_and_reset() {
    let c = scenario();
    let mut mpc = LinearMpc::new(&c, MpcSettings::paper()).unwrap();
    let x = DVec2::new(0.5, 0.25);
    let resolved: Vec<bool> = (0..11).map(|_| mpc.step(x).unwrap().resolved).collect();
    let want = [
        true, false, false, false, false, true, false, false, false, false, true,
    ];
    assert_eq!(resolved, want);
    assert_eq!(mpc.stats().solves, 3);
    mpc.reset();
    assert_eq!(mpc.stats(), SolveStats::default());
    assert!(mpc.step(x).unwrap().resolved);
}

/// A solve that cannot succeed (iteration limit 1) is never applied: the previous plan goes
/// on, shifted, and the fallback is counted.
#[test]
fn failed_solves_fall_back_to_the_shifted_plan() {
    let c = scenario();
    let mut good = LinearMpc::new(&c, MpcSettings::paper()).unwrap();
    let x = DVec2::new(0.5, 0.25);
    good.step(x).unwrap();
    let plan = good.plan().to_vec();
    let mut mpc = LinearMpc::new(&c, MpcSettings::paper()).unwrap();
    mpc.step(x).unwrap();
    // Swap in a solver limited to one iteration for the next solves.
    mpc.solver
        .update_settings(DefaultSettings {
            max_iter: 1,
            ..mpc.solver.settings().clone()
        })
        .unwrap();
    for i in 1..12 {
        let s = mpc.step(x).unwrap();
        assert_eq!(s.u, plan[i], "step {i} follows the first plan");
        if s.resolved {
            assert!(s.fallback && s.status == SolveStatus::NotConverged, "{s:?}");
        }
    }
    assert_eq!(mpc.stats().fallbacks, 2);
}

#[test]
fn bad_settings_are_typed_errors() {
    let c = scenario();
    let e = |s: MpcSettings| LinearMpc::new(&c, s).unwrap_err();
    let p = MpcSettings::paper();
    assert!(matches!(
        e(MpcSettings { horizon: 0, ..p }),
        BaselineError::HorizonOutOfRange {
            name: "horizon",
            ..
        }
    ));
    assert!(matches!(
        e(MpcSettings {
            horizon: MPC_MAX_HORIZON + 1,
            ..p
        }),
        BaselineError::HorizonOutOfRange { .. }
    ));
    assert_eq!(
        e(MpcSettings { horizon: 4, ..p }),
        BaselineError::ControlHorizonTooLong { n_c: 5, k: 4 }
    );
    assert!(matches!(
        e(MpcSettings {
            control_horizon: 0,
            ..p
        }),
        BaselineError::HorizonOutOfRange { .. }
    ));
    assert!(matches!(
        e(MpcSettings {
            q: DVec2::new(-1.0, 1.0),
            ..p
        }),
        BaselineError::InvalidSetting { name: "q[0]", .. }
    ));
    assert!(matches!(
        e(MpcSettings {
            q: DVec2::new(1.0, f64::NAN),
            ..p
        }),
        BaselineError::InvalidSetting { name: "q[1]", .. }
    ));
    assert!(matches!(
        e(MpcSettings {
            q: DVec2::ZERO,
            ..p
        }),
        BaselineError::InvalidSetting { name: "q", .. }
    ));
    assert!(matches!(
        e(MpcSettings {
            control_weight: f64::INFINITY,
            ..p
        }),
        BaselineError::InvalidSetting { .. }
    ));
    let mut bad = c.clone();
    bad.system = SystemKind::Dubins;
    assert!(matches!(
        LinearMpc::new(&bad, p),
        Err(BaselineError::WrongSystem { .. })
    ));
    let mut bad = c.clone();
    bad.dt = 0.0;
    assert!(matches!(
        LinearMpc::new(&bad, p),
        Err(BaselineError::Discretize(_))
    ));
    let msg = e(MpcSettings { horizon: 4, ..p }).to_string();
    assert!(msg.contains("n_c = 5") && msg.contains("n_c <= k"), "{msg}");
    let mut mpc = LinearMpc::new(&c, p).unwrap();
    assert_eq!(
        mpc.step(DVec2::new(0.0, f64::INFINITY)),
        Err(BaselineError::NonFiniteState)
    );
    assert_eq!(mpc.stats().steps, 0, "a refused state changes nothing");
}
