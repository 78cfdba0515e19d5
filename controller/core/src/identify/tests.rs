use super::output_error::refine;
use super::{
    Fit, IdentifyError, Regression, TransitionWindow, continuous, fit, refine_output_error,
};
use crate::discretize::{DiscreteModel, discretize};
use crate::testutil::Rng;
use crate::{DoubleIntegrator, DubinsCar, Dynamics, Pendulum, PendulumGravity};
use crate::{LinearModel, Matrix, Vector};
use glam::{DMat2, DMat3, DVec2, DVec3};
use std::prelude::rust_2024::*;

fn max_abs<V: Vector>(m: V::Matrix) -> f64 {
    let mut r = 0.0_f64;
    for i in 0..V::DIM {
        for j in 0..V::DIM {
            r = r.max(m.get(i, j).abs());
        }
    }
    r
}

const EXACT: Regression = Regression {
    window: 64,
    forgetting: 1.0,
    prior_weight: 0.0,
    noise_sd: [0.0; 4],
    noise_weight: 0.0,
    output_error_iterations: 0,
    output_error_ridge: 0.0,
    hold_state_below: 0,
};

/// RK4 step of the true dynamics (an independent plant for the tests).
fn rk4<D: Dynamics>(d: &D, x: D::State, u: f64, dt: f64) -> D::State {
    let k1 = d.f(x, u);
    let k2 = d.f(x + k1 * (0.5 * dt), u);
    let k3 = d.f(x + k2 * (0.5 * dt), u);
    let k4 = d.f(x + k3 * dt, u);
    x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0)
}

#[test]
fn a_linear_plant_is_identified_exactly() {
    // The double integrator is linear: its exact ZOH model, from 12 transitions of random
    // inputs, to rounding.
    let di = DoubleIntegrator::default();
    let dt = 0.01;
    let truth = discretize(&di.linearize(DVec2::ZERO, 0.0).unwrap(), dt).unwrap();
    let mut rng = Rng::new(7);
    let mut w = TransitionWindow::<DVec2, 16>::new();
    let mut x = DVec2::new(0.5, 0.25);
    for _ in 0..12 {
        let u = rng.uniform();
        let next = truth.step(x, u);
        w.push(x, u, next).unwrap();
        x = next;
    }
    let f = fit(&w, x, &[], &EXACT, &Fit::persistence(x)).unwrap();
    let m = f.discrete(dt);
    assert!(max_abs::<DVec2>(m.ad - truth.ad) < 1e-11, "{:?}", m.ad);
    assert!((m.bd - truth.bd).abs().max_element() < 1e-13);
    assert!((m.ed - truth.ed).abs().max_element() < 1e-13);
    assert!(f.excitation > 1e-3, "{}", f.excitation);
    assert_eq!(f.samples, 12);
}

/// `n` transitions of the exact ZOH double integrator (dt 0.01) from (0.5, 0.25) under
/// random inputs in [-1, 1), measured with uniform noise of half-widths `half`.
fn noisy_double_integrator(
    rng: &mut Rng,
    n: usize,
    half: [f64; 2],
) -> (TransitionWindow<DVec2, 64>, DVec2, DiscreteModel<DVec2>) {
    let truth = discretize(
        &DoubleIntegrator::default()
            .linearize(DVec2::ZERO, 0.0)
            .unwrap(),
        0.01,
    )
    .unwrap();
    let mut w = TransitionWindow::<DVec2, 64>::new();
    let mut x = DVec2::new(0.5, 0.25);
    let noisy =
        |x: DVec2, rng: &mut Rng| x + DVec2::new(rng.uniform() * half[0], rng.uniform() * half[1]);
    let mut y = noisy(x, rng);
    for _ in 0..n {
        let u = rng.uniform();
        x = truth.step(x, u);
        let next = noisy(x, rng);
        w.push(y, u, next).unwrap();
        y = next;
    }
    (w, y, truth)
}

#[test]
fn the_output_error_fit_converges_to_a_linear_plant() {
    // Noise-free, no ridge: Gauss-Newton from a model far off (A_d's coupling twice the
    // truth and a diagonal entry of 1.05, B_d 30 % low, an offset) reaches the exact ZOH
    // model to rounding; from the exact model it stays there. (From "no motion", M = 0,
    // the simulated run does not move and the state columns cannot be told from the
    // constant's: rank deficient without a ridge. The policy starts from the
    // equation-error fit.) The sensitivities' correctness is the next test's.
    let (w, x, truth) = noisy_double_integrator(&mut Rng::new(7), 24, [0.0, 0.0]);
    let reg = Regression {
        output_error_iterations: 12,
        ..EXACT
    };
    let far = Fit {
        ad: DMat2::from_cols_array(&[1.05, 0.0, 0.02, 1.0]),
        bd: truth.bd * 0.7,
        g: DVec2::new(0.01, -0.02),
        ..Fit::from_discrete(&truth, x)
    };
    assert_eq!(
        refine_output_error(&w, x, &[], &reg, &Fit::persistence(x)),
        Err(IdentifyError::RankDeficient)
    );
    for init in [far, Fit::from_discrete(&truth, x)] {
        let f = refine_output_error(&w, x, &[], &reg, &init).unwrap();
        let m = f.discrete(0.01);
        assert!(max_abs::<DVec2>(m.ad - truth.ad) < 1e-9, "{:?}", m.ad);
        assert!((m.bd - truth.bd).abs().max_element() < 1e-9, "{:?}", m.bd);
        assert!((m.ed - truth.ed).abs().max_element() < 1e-9, "{:?}", m.ed);
        assert_eq!(f.samples, 24);
    }
    // An overwhelming ridge returns "no motion" (M = 0).
    let held = Regression {
        output_error_ridge: 1e12,
        ..reg
    };
    let f = refine_output_error(&w, x, &[], &held, &Fit::from_discrete(&truth, x)).unwrap();
    assert!(
        max_abs::<DVec2>(f.ad - DMat2::IDENTITY) < 1e-6,
        "{:?}",
        f.ad
    );
    assert!(f.bd.abs().max_element() < 1e-6 && f.g.abs().max_element() < 1e-6);
}

#[test]
fn the_output_error_fit_is_a_least_squares_minimum() {
    // Brute force: the output error (module docs, "Output error"), simulated here
    // independently from the fit's M and first-state offset, on noisy double-integrator data
    // (32 transitions, with the default ridge, without, and with forgetting 0.95 a step
    // weighting the older states' residuals): moving any one parameter either
    // way by a small step does not lower it (to 1e-10 of it), and it is below the
    // equation-error fit's. Gauss-Newton converges linearly on noisy data (the residuals
    // are not small): 60 steps here, where the policy's 3 are a refinement of the
    // equation-error fit. (A sensitivity recursion without the M_z S_k term stops where
    // one step lowers the cost by 6e-6 of it: checked by mutation in development.)
    let half = [0.002, 0.01];
    let sd = [half[0] / 3f64.sqrt(), half[1] / 3f64.sqrt()];
    let (w, x0, _) = noisy_double_integrator(&mut Rng::new(21), 32, half);
    for (ridge, lambda) in [(3.0, 1.0), (0.0, 1.0), (3.0, 0.95)] {
        let reg = Regression {
            window: 32,
            forgetting: lambda,
            noise_sd: [sd[0], sd[1], 0.0, 0.0],
            output_error_iterations: 60,
            output_error_ridge: ridge,
            ..EXACT
        };
        // theta: M = [A_d - I | B_d | g] row by row, then delta.
        let cost = |t: &[f64; 10]| {
            let y = |k: usize| {
                if k < 32 {
                    w.get(31 - k).x
                } else {
                    w.get(0).next
                }
            };
            let mut xh = y(0) + DVec2::new(t[8], t[9]);
            let mut c = 0.0;
            let (mut s2, mut count) = ([0.0_f64; 4], 0.0);
            for k in 0..=32 {
                let r = y(k) - xh;
                let weight = lambda.powi(32 - k as i32);
                c += weight * ((r.x / sd[0]).powi(2) + (r.y / sd[1]).powi(2));
                if k == 32 {
                    break;
                }
                let (z, u) = (y(k) - x0, w.get(31 - k).u);
                for (j, v) in [z.x, z.y, u, 1.0].iter().enumerate() {
                    s2[j] += v * v;
                }
                count += 1.0;
                let zh = xh - x0;
                let phi = [zh.x, zh.y, u, 1.0];
                let step = |row: usize| (0..4).map(|j| t[row * 4 + j] * phi[j]).sum::<f64>();
                xh += DVec2::new(step(0), step(1));
            }
            for i in 0..2 {
                for j in 0..4 {
                    let scale2 = s2[j] / count;
                    c += ridge * 32.0 * scale2 / (sd[i] * sd[i]) * t[i * 4 + j].powi(2);
                }
            }
            c
        };
        let theta = |f: &Fit<DVec2>, delta: DVec2| {
            let mut t = [0.0; 10];
            for i in 0..2 {
                for j in 0..4 {
                    t[i * 4 + j] = f.m(i, j);
                }
            }
            t[8] = delta.x;
            t[9] = delta.y;
            t
        };
        let ee = fit(&w, x0, &[], &reg, &Fit::persistence(x0)).unwrap();
        let (oe, delta) = refine(&w, x0, &[], &reg, &ee).unwrap();
        let best = theta(&oe, delta);
        let c0 = cost(&best);
        assert!(
            c0 < cost(&theta(&ee, DVec2::ZERO)),
            "ridge {ridge}, lambda {lambda}"
        );
        for a in 0..10 {
            for sign in [-1.0, 1.0] {
                let mut t = best;
                t[a] += sign * 1e-4 * best[a].abs().max(1e-3);
                let c = cost(&t);
                assert!(
                    c >= c0 * (1.0 - 1e-10),
                    "ridge {ridge}, parameter {a}: {c} < {c0}"
                );
            }
        }
    }
}

#[test]
fn the_output_error_ridge_tilts_the_dubins_heading_column_along_the_path() {
    // The mechanism behind the released refinement's Dubins car figures (book, "The
    // output-error refinement"). Noise-free: the car (speed 1.1, as under the mismatch) from
    // heading 0.55 under blocks of 10 steps of u = +-1 ending with `last` (the switching
    // seen in closed loop), 32 transitions, the regression told the Dubins sensor noise
    // (so each residual and ridge row is weighted as in the noisy runs). The true heading
    // column of A_d is v dt (-sin, cos) of the heading, across the path. The ridge pulls
    // the offset g, the increment at x0 (the velocity), towards "no motion"; the simulated
    // run then lags, and the regressors collinear with the time to go make up the speed:
    // the position diagonal, and, inside the last block, where the heading ramps towards
    // x0's, the heading column along the path with the sign of -last: 0.063, almost 6
    // times the true coupling across the path, of which it gets about half. So the refined
    // model's heading mostly speeds or slows the car, and the sign flips with every block
    // (the refined fits of the noisy seed 20 alternate so, and its commands with them), and
    // its B_d's heading entry is about 27 % low. The equation-error fit keeps the
    // prior's heading column (here 0: a window's heading spread is below its noise ridge).
    let car = DubinsCar::new(1.1, 1.0).unwrap();
    let dt = 0.01;
    let reg = Regression {
        window: 32,
        forgetting: 1.0,
        prior_weight: 1e-3,
        noise_sd: [
            0.01 / 3f64.sqrt(),
            0.01 / 3f64.sqrt(),
            0.02 / 3f64.sqrt(),
            0.0,
        ],
        noise_weight: 64.0,
        output_error_iterations: 3,
        output_error_ridge: 3.0,
        hold_state_below: 0,
    };
    for last in [1.0, -1.0] {
        let mut w = TransitionWindow::<DVec3, 64>::new();
        let mut x = DVec3::new(-1.8, 0.6, 0.55);
        for k in 0..32 {
            let u = if ((31 - k) / 10) % 2 == 0 {
                last
            } else {
                -last
            };
            let next = rk4(&car, x, u, dt);
            w.push(x, u, next).unwrap();
            x = next;
        }
        let ee = fit(&w, x, &[2], &reg, &Fit::persistence(x)).unwrap();
        let oe = refine_output_error(&w, x, &[2], &reg, &ee).unwrap();
        let (along_dir, vdt) = (DVec2::new(x[2].cos(), x[2].sin()), 1.1 * dt);
        let parts = |f: &Fit<DVec3>| {
            let c = DVec2::new(f.ad.get(0, 2), f.ad.get(1, 2));
            (c.dot(along_dir), along_dir.perp_dot(c))
        };
        let ((ee_along, ee_across), (along, across)) = (parts(&ee), parts(&oe));
        println!(
            "last {last:+}: heading column along / across the path: refined {along:.4} / \
             {across:.4}, equation error {ee_along:.4} / {ee_across:.4}, truth 0 / {vdt:.4}; \
             B_d heading {:.5} (truth {dt})",
            oe.bd[2]
        );
        assert!(along * last < 0.0 && along.abs() > 3.0 * vdt, "{along}");
        assert!(across.abs() < 0.75 * vdt, "{across}");
        assert!(oe.bd[2] < 0.8 * dt, "{}", oe.bd[2]);
        assert!(ee_along.abs().max(ee_across.abs()) < 0.2 * vdt);
    }
}

#[test]
fn the_output_error_fit_needs_a_chained_run() {
    // Below p + 2 = 6 chained transitions it refuses (the policy then keeps the
    // equation-error fit); a break in the chain (a state the controller forgot) starts the
    // run after it.
    let reg = Regression {
        output_error_iterations: 3,
        output_error_ridge: 3.0,
        ..EXACT
    };
    let (mut w, x, _) = noisy_double_integrator(&mut Rng::new(3), 5, [0.0, 0.0]);
    let f = fit(&w, x, &[], &EXACT, &Fit::persistence(x)).unwrap();
    assert_eq!(
        refine_output_error(&w, x, &[], &reg, &f),
        Err(IdentifyError::NotEnoughData { have: 5, need: 6 })
    );
    // A transition that does not start where the last one ended: a run of 1.
    w.push(x + DVec2::X, 0.5, x + DVec2::Y).unwrap();
    assert_eq!(
        refine_output_error(&w, x, &[], &reg, &f),
        Err(IdentifyError::NotEnoughData { have: 1, need: 6 })
    );
    // Eight more chained transitions after the break: the run is those 8 and the one
    // that starts the chain (9), not the window's 14.
    let mut x = x + DVec2::Y;
    for k in 0..8 {
        let next = x + DVec2::new(0.01 * x.y, 0.01 * (k as f64 - 3.5));
        w.push(x, 1.0, next).unwrap();
        x = next;
    }
    assert_eq!(w.len(), 14);
    let f = fit(&w, x, &[], &EXACT, &Fit::persistence(x)).unwrap();
    assert_eq!(
        refine_output_error(&w, x, &[], &reg, &f).unwrap().samples,
        9
    );
    assert_eq!(
        refine_output_error(&w, DVec2::NAN, &[], &reg, &f),
        Err(IdentifyError::NonFinite)
    );
}

#[test]
fn sensor_noise_is_compensated() {
    // The double integrator under random +-1 inputs, measured with uniform noise (0.002 on
    // the position, 0.01 on the velocity; windows of 64): over 300 windows the plain fit's
    // A_d is attenuated (errors in variables: the velocity's diagonal about 0.91), the
    // compensated one's mean is within 5e-3 of the true A_d (`-- --nocapture` prints both
    // means). (A noise ridge that outweighs the data returns the prior's A_d.)
    let di = DoubleIntegrator::default();
    let dt = 0.01;
    let truth = discretize(&di.linearize(DVec2::ZERO, 0.0).unwrap(), dt).unwrap();
    let half = [0.002, 0.01];
    let sd = [half[0] / 3f64.sqrt(), half[1] / 3f64.sqrt(), 0.0, 0.0];
    let compensated = Regression {
        noise_sd: sd,
        ..EXACT
    };
    // A prior far from the truth, and a noise ridge that outweighs any data.
    let prior = Fit {
        ad: DMat2::from_cols_array(&[0.9, 0.05, 0.02, 0.8]),
        ..Fit::persistence(DVec2::ZERO)
    };
    let ridge = Regression {
        noise_weight: 1e8,
        ..compensated
    };
    let mut rng = Rng::new(5);
    let (mut plain, mut comp) = (DMat2::ZERO, DMat2::ZERO);
    let runs = 300;
    for _ in 0..runs {
        let mut w = TransitionWindow::<DVec2, 64>::new();
        let mut x = DVec2::new(rng.uniform(), rng.uniform());
        let noisy = |x: DVec2, rng: &mut Rng| {
            x + DVec2::new(rng.uniform() * half[0], rng.uniform() * half[1])
        };
        let mut y = noisy(x, &mut rng);
        for _ in 0..64 {
            let u = rng.uniform().signum();
            x = truth.step(x, u);
            let next = noisy(x, &mut rng);
            w.push(y, u, next).unwrap();
            y = next;
        }
        plain += fit(&w, y, &[], &EXACT, &Fit::persistence(y)).unwrap().ad;
        comp += fit(&w, y, &[], &compensated, &Fit::persistence(y))
            .unwrap()
            .ad;
        let held = fit(&w, y, &[], &ridge, &prior).unwrap();
        assert!(max_abs::<DVec2>(held.ad - prior.ad) < 1e-4, "{:?}", held.ad);
    }
    let (plain, comp) = (plain * (1.0 / runs as f64), comp * (1.0 / runs as f64));
    std::println!("mean A_d over {runs} windows: plain {plain:?}, compensated {comp:?}");
    assert!(plain.y_axis.y < 0.95, "plain {plain:?}");
    assert!(
        max_abs::<DVec2>(comp - truth.ad) < 5e-3,
        "compensated {comp:?}"
    );
}

#[test]
fn held_state_columns_keep_the_priors_and_fit_the_rest_by_least_squares() {
    // Ten noisy transitions of a coupled 3-D system, told a sensor noise, with a prior:
    // below `hold_state_below` the fit's A_d is the prior's exactly, and B_d and g are the
    // weighted ridge least squares of the increments less the prior's state part on
    // [u; 1] (brute force: 2 x 2 normal equations per component); from the threshold on,
    // the ordinary fit bit for bit; the output-error refinement keeps the held columns (bit
    // for bit: the prior's diagonal entry 0.3 does not survive (0.3 - 1) + 1).
    let mut rng = Rng::new(5);
    let mut w = TransitionWindow::<DVec3, 32>::new();
    let a = DMat3::from_cols_array(&[0.99, 0.01, 0.0, 0.02, 1.0, -0.01, 0.0, 0.03, 0.98]);
    let b = DVec3::new(0.0, 0.01, 0.02);
    let mut x = DVec3::new(0.3, -0.2, 0.1);
    for _ in 0..10 {
        let u = rng.uniform();
        let next = a * x + b * u + DVec3::splat(0.01) + rng.vector::<DVec3>(2e-3);
        w.push(x, u, next).unwrap();
        x = next;
    }
    let held = Regression {
        window: 32,
        forgetting: 0.9,
        prior_weight: 0.05,
        noise_sd: [2e-3, 2e-3, 2e-3, 0.0],
        noise_weight: 64.0,
        output_error_iterations: 3,
        output_error_ridge: 3.0,
        hold_state_below: 11,
    };
    let prior = Fit {
        ad: DMat3::from_cols_array(&[1.0, 0.05, 0.0, 0.0, 0.97, 0.0, 0.02, 0.0, 0.3]),
        bd: DVec3::new(0.1, 0.2, 0.3),
        g: DVec3::new(0.01, 0.0, -0.01),
        x_ref: DVec3::new(0.1, 0.1, 0.1),
        excitation: 1.0,
        samples: 0,
    };
    let f = fit(&w, x, &[], &held, &prior).unwrap();
    let pr = prior.recentred(x, &[]);
    assert_eq!(f.ad.to_cols_array(), pr.ad.to_cols_array());
    // The reference: weights 0.9^age, the ridge rho W s_j^2 (theta_j - P_j)^2 on the [u; 1]
    // columns, s_j their weighted RMS.
    let rows: Vec<(f64, f64, DVec3, DVec3)> = (0..10)
        .map(|age| {
            let t = w.get(age);
            (0.9_f64.powi(age as i32), t.u, t.x - x, t.next - t.x)
        })
        .collect();
    let total: f64 = rows.iter().map(|r| r.0).sum();
    let su2 = rows.iter().map(|r| r.0 * r.1 * r.1).sum::<f64>() / total;
    let ridge = [0.05 * total * su2, 0.05 * total];
    for i in 0..3 {
        let (mut m, mut v) = ([[0.0_f64; 2]; 2], [0.0_f64; 2]);
        for &(wt, u, z, d) in &rows {
            let phi = [u, 1.0];
            let target = d[i] - (pr.ad - DMat3::IDENTITY).row(i).dot(z);
            for r in 0..2 {
                v[r] += wt * phi[r] * target;
                for c in 0..2 {
                    m[r][c] += wt * phi[r] * phi[c];
                }
            }
        }
        let p = [pr.bd[i], pr.g[i]];
        for r in 0..2 {
            m[r][r] += ridge[r];
            v[r] += ridge[r] * p[r];
        }
        let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        let bd = (v[0] * m[1][1] - m[0][1] * v[1]) / det;
        let g = (m[0][0] * v[1] - m[1][0] * v[0]) / det;
        assert!((f.bd[i] - bd).abs() < 1e-12, "B_d[{i}] {} vs {bd}", f.bd[i]);
        assert!((f.g[i] - g).abs() < 1e-12, "g[{i}] {} vs {g}", f.g[i]);
    }
    // The refinement moves B_d and g (the output error, not the increments' equations),
    // never A_d.
    let r = refine_output_error(&w, x, &[], &held, &f).unwrap();
    assert_eq!(r.ad.to_cols_array(), f.ad.to_cols_array());
    assert!(
        (r.bd - f.bd).abs().max_element() > 1e-9,
        "{:?} {:?}",
        r.bd,
        f.bd
    );
    // At the threshold: the ordinary fit and refinement.
    let at = Regression {
        hold_state_below: 10,
        ..held
    };
    let never = Regression {
        hold_state_below: 0,
        ..held
    };
    let (fa, fn_) = (
        fit(&w, x, &[], &at, &prior).unwrap(),
        fit(&w, x, &[], &never, &prior).unwrap(),
    );
    assert_eq!(fa, fn_);
    assert_ne!(fa.ad.to_cols_array(), pr.ad.to_cols_array());
    assert_eq!(
        refine_output_error(&w, x, &[], &at, &fa).unwrap(),
        refine_output_error(&w, x, &[], &never, &fn_).unwrap()
    );
}

#[test]
fn the_fit_matches_weighted_normal_equations() {
    // Brute force: the weighted ridge problem solved by its normal equations (well posed
    // here), against the Givens square-root form, on noisy 3-D data with forgetting; plain,
    // and told a sensor noise (the module docs' "Sensor noise" equations).
    let mut rng = Rng::new(11);
    let mut w = TransitionWindow::<DVec3, 32>::new();
    let a = DMat3::from_cols_array(&[0.99, 0.01, 0.0, 0.02, 1.0, -0.01, 0.0, 0.03, 0.98]);
    let b = DVec3::new(0.0, 0.01, 0.02);
    let mut x = DVec3::new(0.3, -0.2, 0.1);
    for _ in 0..40 {
        let u = rng.uniform();
        let next = a * x + b * u + rng.vector::<DVec3>(1e-3);
        w.push(x, u, next).unwrap();
        x = next + rng.vector::<DVec3>(0.05);
    }
    let plain = Regression {
        window: 25,
        forgetting: 0.93,
        prior_weight: 0.05,
        noise_sd: [0.0; 4],
        noise_weight: 0.0,
        output_error_iterations: 0,
        output_error_ridge: 0.0,
        hold_state_below: 0,
    };
    // Told a sensor noise: the noise ridge and the compensation, in the same equations.
    let (sd, mu) = ([0.01, 0.02, 0.005], 3.0);
    let noisy = Regression {
        noise_sd: [sd[0], sd[1], sd[2], 0.0],
        noise_weight: mu,
        ..plain
    };
    let prior = Fit {
        ad: DMat3::IDENTITY * 0.9,
        bd: DVec3::new(0.1, 0.2, 0.3),
        g: DVec3::new(0.01, 0.0, -0.01),
        x_ref: DVec3::new(0.1, 0.1, 0.1),
        excitation: 1.0,
        samples: 0,
    };
    // Normal equations in the scaled coordinates, by Gaussian elimination.
    let p = 5;
    let rows: Vec<([f64; 5], DVec3, f64)> = (0..25)
        .map(|age| {
            let t = w.get(age);
            let z = t.x - x;
            (
                [z.x, z.y, z.z, t.u, 1.0],
                t.next - t.x,
                0.93_f64.powi(age as i32),
            )
        })
        .collect();
    let total: f64 = rows.iter().map(|r| r.2).sum();
    let s: Vec<f64> = (0..p)
        .map(|j| (rows.iter().map(|r| r.2 * r.0[j] * r.0[j]).sum::<f64>() / total).sqrt())
        .collect();
    let pr = prior.recentred(x, &[]);
    for reg in [plain, noisy] {
        let f = fit(&w, x, &[], &reg, &prior).unwrap();
        for i in 0..3 {
            let mut g = vec![vec![0.0; p + 1]; p];
            for (phi, d, wt) in &rows {
                for j in 0..p {
                    for k in 0..p {
                        g[j][k] += wt * phi[j] / s[j] * phi[k] / s[k];
                    }
                    g[j][p] += wt * phi[j] / s[j] * d[i];
                }
            }
            for j in 0..p {
                g[j][j] += 0.05 * total;
                g[j][p] += 0.05 * total * s[j] * pr.m(i, j);
                if reg.noise_weight > 0.0 && j < 3 {
                    let var = sd[j] * sd[j];
                    g[j][j] += mu * total * var / (s[j] * s[j]);
                    g[j][p] += mu * total * var * pr.m(i, j) / s[j];
                    g[j][p] += total * var * pr.ad.col(j)[i] / s[j];
                }
            }
            for c in 0..p {
                for r in c + 1..p {
                    let f = g[r][c] / g[c][c];
                    for k in c..=p {
                        g[r][k] -= f * g[c][k];
                    }
                }
            }
            let mut th = vec![0.0; p];
            for r in (0..p).rev() {
                th[r] = (g[r][p] - (r + 1..p).map(|k| g[r][k] * th[k]).sum::<f64>()) / g[r][r];
            }
            for j in 0..p {
                let want = th[j] / s[j];
                assert!(
                    (f.m(i, j) - want).abs() < 1e-9,
                    "M[{i}][{j}] {} vs {want}",
                    f.m(i, j)
                );
            }
        }
    }
}

#[test]
fn a_nonlinear_plant_is_identified_to_its_local_model() {
    // The pendulum near theta = 0.3 from 32 transitions of RK4 data (random inputs, small
    // moves): A_d and B_d within 1 % of the Jacobian model's exact ZOH at the fit's state.
    let pend = Pendulum::paper(PendulumGravity::CentreOfMass);
    let dt = 0.01;
    let mut rng = Rng::new(3);
    let mut w = TransitionWindow::<DVec2, 64>::new();
    let mut x = DVec2::new(0.3, 0.0);
    for _ in 0..32 {
        let u = 2.0 * rng.uniform();
        let next = rk4(&pend, x, u, dt);
        w.push(x, u, next).unwrap();
        x = next;
    }
    let f = fit(&w, x, &[0], &EXACT, &Fit::persistence(x)).unwrap();
    let truth = discretize(&pend.linearize(x, 0.0).unwrap(), dt).unwrap();
    let id = DMat2::IDENTITY;
    let rel_a = max_abs::<DVec2>(f.ad - truth.ad) / max_abs::<DVec2>(truth.ad - id);
    let rel_b = (f.bd - truth.bd).length() / truth.bd.length();
    assert!(rel_a < 5e-2, "relative error of A_d - I: {rel_a:.3e}");
    assert!(rel_b < 1e-2, "relative error of B_d: {rel_b:.3e}");
}

#[test]
fn angles_are_taken_the_short_way_round() {
    // Dubins car data across heading +-pi: the same fit as the same data shifted away from
    // the wrap (the heading column is local).
    let car = DubinsCar::default();
    let dt = 0.01;
    let run = |theta0: f64| {
        let mut w = TransitionWindow::<DVec3, 64>::new();
        let mut x = DVec3::new(0.0, 0.0, theta0);
        let mut rng = Rng::new(5);
        for _ in 0..30 {
            // Turning left: the heading crosses +pi.
            let u = 0.5 + 0.5 * rng.uniform();
            let next = car.wrap_state(rk4(&car, x, u, dt));
            w.push(x, u, next).unwrap();
            x = next;
        }
        let wrapped = (0..w.len()).any(|age| (w.get(age).next.z - w.get(age).x.z).abs() > 3.0);
        assert!(wrapped, "the data crosses the wrap");
        (fit(&w, x, &[2], &EXACT, &Fit::persistence(x)).unwrap(), x)
    };
    let (across, xa) = run(core::f64::consts::PI - 0.01);
    // Its one-step predictions at the last state match the car's.
    for u in [-1.0, 0.0, 0.5, 1.0] {
        let pred = car.wrap_state(across.discrete(dt).step(xa, u));
        let want = car.wrap_state(rk4(&car, xa, u, dt));
        assert!((pred - want).length() < 1e-5, "{pred} vs {want}");
    }
    // Without the wrap the heading column sees a 2 pi jump: a wrong model.
    let mut w = TransitionWindow::<DVec3, 64>::new();
    let mut x = DVec3::new(0.0, 0.0, core::f64::consts::PI - 0.01);
    let mut rng = Rng::new(5);
    for _ in 0..30 {
        let u = 0.5 + 0.5 * rng.uniform();
        let next = car.wrap_state(rk4(&car, x, u, dt));
        w.push(x, u, next).unwrap();
        x = next;
    }
    let naive = fit(&w, x, &[], &EXACT, &Fit::persistence(x)).unwrap();
    let pred = naive.discrete(dt).step(x, 0.5);
    assert!((pred - rk4(&car, x, 0.5, dt)).length() > 1e-2);
}

#[test]
fn a_constant_input_does_not_excite_and_the_prior_fills_in() {
    let di = DoubleIntegrator::default();
    let dt = 0.01;
    let truth = discretize(&di.linearize(DVec2::ZERO, 0.0).unwrap(), dt).unwrap();
    let mut w = TransitionWindow::<DVec2, 64>::new();
    let mut x = DVec2::new(0.5, 0.25);
    for _ in 0..20 {
        let next = truth.step(x, 1.0);
        w.push(x, 1.0, next).unwrap();
        x = next;
    }
    // u is collinear with the constant column: no unique solution without a ridge.
    assert_eq!(
        fit(&w, x, &[], &EXACT, &Fit::persistence(x)),
        Err(IdentifyError::RankDeficient)
    );
    let ridge = Regression {
        prior_weight: 1e-6,
        noise_sd: [0.0; 4],
        noise_weight: 0.0,
        ..EXACT
    };
    let prior = Fit::from_discrete(&truth, DVec2::ZERO);
    let f = fit(&w, x, &[], &ridge, &prior).unwrap();
    assert!(f.excitation < 1e-6, "{}", f.excitation);
    // Along the unexcited direction the prior's B_d and g are kept.
    assert!((f.bd - truth.bd).length() < 1e-8, "{}", f.bd);
    assert!(max_abs::<DVec2>(f.ad - truth.ad) < 1e-8);
}

#[test]
fn too_few_or_non_finite_transitions_are_errors() {
    let mut w = TransitionWindow::<DVec2, 8>::new();
    assert_eq!(
        w.push(DVec2::new(f64::NAN, 0.0), 0.0, DVec2::ZERO),
        Err(IdentifyError::NonFinite)
    );
    assert!(w.is_empty());
    for i in 0..3 {
        w.push(DVec2::splat(i as f64), 1.0, DVec2::ZERO).unwrap();
    }
    assert_eq!(
        fit(&w, DVec2::ZERO, &[], &EXACT, &Fit::persistence(DVec2::ZERO)),
        Err(IdentifyError::NotEnoughData { have: 3, need: 4 })
    );
    // A full window keeps the newest.
    for i in 0..20 {
        w.push(DVec2::splat(f64::from(i)), 0.0, DVec2::ZERO)
            .unwrap();
    }
    assert_eq!(w.len(), 8);
    assert_eq!(w.get(0).x, DVec2::splat(19.0));
    assert_eq!(w.get(7).x, DVec2::splat(12.0));
}

#[test]
fn the_continuous_model_discretises_back() {
    // Known continuous models -> exact ZOH -> continuous(): A, B, E back, for the three
    // paper systems' linearisations and random stable / unstable A with ||A dt|| up to 3
    // (square roots needed).
    let check = |lin: LinearModel<DVec2>, dt: f64| {
        let back = continuous(&discretize(&lin, dt).unwrap()).unwrap();
        let scale = 1.0 + max_abs::<DVec2>(lin.a);
        assert!(
            max_abs::<DVec2>(back.a - lin.a) < 1e-9 * scale,
            "{:?} vs {:?}",
            back.a,
            lin.a
        );
        assert!((back.b - lin.b).length() < 1e-9 * (1.0 + lin.b.length()));
        assert!((back.e - lin.e).length() < 1e-9 * (1.0 + lin.e.length()));
    };
    let pend = Pendulum::paper(PendulumGravity::CentreOfMass);
    check(pend.linearize(DVec2::new(0.4, 1.0), 0.5).unwrap(), 0.01);
    check(
        DoubleIntegrator::default()
            .linearize(DVec2::ZERO, 0.0)
            .unwrap(),
        0.01,
    );
    let mut rng = Rng::new(9);
    for _ in 0..50 {
        let a = DMat2::from_cols(rng.vector(1.0), rng.vector(1.0));
        let lin = LinearModel {
            a,
            b: rng.vector(1.0),
            e: rng.vector(1.0),
        };
        for dt in [0.01, 0.5, 1.5] {
            check(lin, dt);
        }
    }
    let car = DubinsCar::default();
    let lin = car.linearize(DVec3::new(1.0, 2.0, 0.7), 0.3).unwrap();
    let back = continuous(&discretize(&lin, 0.01).unwrap()).unwrap();
    assert!(max_abs::<DVec3>(back.a - lin.a) < 1e-9);
    assert!((back.b - lin.b).length() < 1e-9 && (back.e - lin.e).length() < 1e-9);
    // A reflection has no real logarithm.
    let flip = DiscreteModel {
        ad: DMat2::from_diagonal(DVec2::new(-1.0, 1.0)),
        bd: DVec2::X,
        ed: DVec2::ZERO,
        dt: 0.01,
    };
    assert_eq!(continuous(&flip), Err(IdentifyError::NoContinuousModel));
}
