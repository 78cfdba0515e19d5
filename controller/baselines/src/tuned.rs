//! The tuned baselines (`mpc-tuned`, `nmpc-tuned`): the weights the lab's weight sweep
//! (`zonoreach tune`) found best on the presets, and the settings each combination of the
//! sweep's grid builds.

use crate::linear_mpc::{MpcSettings, TerminalCost};
use crate::nmpc::{NmpcSettings, NmpcWeights, TerminalWeight};
use glam::{DVec2, DVec3};

/// The linear MPC of the double integrator with `q`, `r`, `terminal`.
#[must_use]
pub fn mpc_settings(q: [f64; 2], r: f64, terminal: TerminalCost) -> MpcSettings {
    MpcSettings {
        q: DVec2::from_array(q),
        control_weight: r,
        terminal,
        ..MpcSettings::paper()
    }
}

/// The pendulum's NMPC with the given weights (horizon 15, n_c = 5).
#[must_use]
pub fn pendulum_settings(
    q: [f64; 2],
    r: f64,
    r_rate: f64,
    terminal: TerminalWeight<DVec2>,
) -> NmpcSettings<DVec2> {
    NmpcSettings {
        weights: NmpcWeights {
            q: DVec2::from_array(q),
            terminal,
            r,
            r_rate,
        },
        ..NmpcSettings::pendulum(15)
    }
}

/// The Dubins car's NMPC with the given weights (horizon 40, n_c = 10).
#[must_use]
pub fn dubins_settings(
    q: [f64; 3],
    r: f64,
    r_rate: f64,
    terminal: TerminalWeight<DVec3>,
) -> NmpcSettings<DVec3> {
    NmpcSettings {
        weights: NmpcWeights {
            q: DVec3::from_array(q),
            terminal,
            r,
            r_rate,
        },
        ..NmpcSettings::dubins()
    }
}

/// `mpc-tuned`: the double integrator's linear MPC with the sweep's best weights on the preset
/// scenario, Q = diag(1, 0.1), r = 0, LQR terminal cost (1.65 s; a test checks they are still
/// the best).
#[must_use]
pub fn tuned_mpc() -> MpcSettings {
    mpc_settings([1.0, 0.1], 0.0, TerminalCost::Lqr)
}

/// `nmpc-tuned` for the pendulum: Q = diag(1, 0) (the angle alone), r = 0, r_rate = 0, LQR
/// terminal weight, N = 15 (0.58 s on the preset).
#[must_use]
pub fn tuned_pendulum() -> NmpcSettings<DVec2> {
    pendulum_settings([1.0, 0.0], 0.0, 0.0, TerminalWeight::Lqr)
}

/// `nmpc-tuned` for the Dubins car: Q = diag(1, 1, 0.1), r = 0, r_rate = 0.1, no terminal
/// weight, N = 40 (1.82 s on the preset).
#[must_use]
pub fn tuned_dubins() -> NmpcSettings<DVec3> {
    dubins_settings([1.0, 1.0, 0.1], 0.0, 0.1, TerminalWeight::None)
}
