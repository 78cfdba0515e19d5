//! The sections of the `[zonoreach]` table, each field declared once with its documentation,
//! default and limit ([`settings_section!`]): `[zonoreach.plan]`, `[zonoreach.brt]`,
//! `[zonoreach.schedule]`, `[zonoreach.chattering]`, `[zonoreach.robust]`,
//! `[zonoreach.identify]`.

use super::limits::{
    Limit, MAX_BOX_MARGIN, MAX_BRT_HORIZON_FACTOR, MAX_FRT_STRETCH, MAX_LENGTH, MIN_CFL,
    settings_section,
};
use super::{
    Approach, BrtBackend, ChatteringMode, Entries, FrtModel, IdentifyPrior, PlanFrom, PolicyError,
    ReplanSchedule, TargetMetric, TargetSet,
};
#[cfg(doc)]
use crate::Dynamics;
use crate::hj::{Precision, TimeIntegrator, UpwindScheme};
use crate::identify::MAX_WINDOW;

settings_section! {
    /// How a replan makes its forward tube and picks the intermediate target (Algorithm 1,
    /// lines 2-9). `zonoreach.plan.preset` stands for the first four: `"paper"` (Algorithm 1:
    /// `local`, 1, `brt`, `distance`, the defaults) or `"adaptive"` (the presets' plan).
    pub struct PlanSettings = "plan" {
        /// The forward tube's model: `local`, the plant linearised at the current state (the
        /// paper), or `rollout`, the plant linearised anew at every step of a nominal rollout
        /// (the plan in force carried on, or the lowest, the middle or the highest input held),
        /// the tube of that time-varying model with every input in U; a replan keeps the
        /// nominal whose tube comes within the goal ball soonest (the carried-on plan first),
        /// or else comes closest to it (with `frt_stretch`, over every stretch too).
        pub frt_model: FrtModel = FrtModel::Local =>
            "\"local\" with robust.enabled, model = \"identified\" or a moving target";
        /// The adaptive FRT horizon: the largest stretch s (1, 2, 4, ...) of the FRT's step. A
        /// replan computes the tube with steps of dt, then of 2 dt, 4 dt, ... (each input held
        /// over s periods, exact ZOH at s dt, eq. 18), until the target is in the tube
        /// (Algorithm 1, line 5), and keeps the first stretch that holds it, or else the one of
        /// least closest approach; the BRT is solved at the same step. 1 is the paper's tube of
        /// k steps of dt.
        pub frt_stretch: usize = 1, Limit::count(1, MAX_FRT_STRETCH) =>
            "1 with robust.enabled or model = \"identified\"";
        /// How the policy steers while the target is not in the FRT: `brt`, eq. (21) from the
        /// BRT around x_int (the paper), or `plan`, the input sequence of the intermediate
        /// target (the FRS point's coefficients: an admissible sequence that takes the local
        /// model to x_int), held open loop until the next replan. Once the target is in the FRT
        /// both use the BRT (with `frt_model = "rollout"`, `plan` uses it only where it holds
        /// the state, V <= 0). `plan-only` follows the plan into the target too: its
        /// intermediate target is then the point of the first set within the target's radius
        /// closest to the centre, and no BRT is solved.
        pub approach: Approach = Approach::Brt =>
            "\"plan-only\" needs frt_model = \"rollout\"";
        /// How the intermediate target is chosen while the target is not in the FRT:
        /// `distance`, the point closest to the target (eq. 19, the paper), or `time-to-go`,
        /// the nominal rollout's state of least estimated arrival time, its step's time plus the
        /// model's closed-form estimate of the minimum time from it into the target ball
        /// ([`Dynamics::time_to_go`]; the Dubins car's shortest paths); the progress watch then
        /// watches that estimate.
        pub target_metric: TargetMetric = TargetMetric::Distance =>
            "\"time-to-go\" needs frt_model = \"rollout\" and a model with a time to go";
        /// Where the intermediate target lies while the target is not in the FRT: `closest`,
        /// the point of the whole tube closest to the target (eq. 19, the paper), or `last`,
        /// the point of the tube's last set FRS_k closest to it.
        pub target_set: TargetSet = TargetSet::Closest;
    }
}

settings_section! {
    /// The local backward reachable tube around the intermediate target (Algorithm 1, line 10;
    /// eqs. 7, 8 and 20) and the grid solver's numerics.
    pub struct BrtSettings = "brt" {
        /// The BRT backend: `grid`, the HJ grid solver (the paper; states of 2 and 3
        /// dimensions), or `exact`, the grid-free exact value of the linear model (`--brt`).
        pub backend: BrtBackend = BrtBackend::Grid =>
            "\"exact\" for a state of more than 3 dimensions";
        /// Radius of the BRT's target ball around x_int while the goal is not yet in the FRT
        /// (grid backend: a ball the grid resolves).
        pub intermediate_radius: f64 = 0.02, Limit::above(0.0, MAX_LENGTH);
        /// The same radius for the exact backend, which has no grid to resolve the ball, so it
        /// can be smaller (closer to the paper's point x_int).
        pub exact_intermediate_radius: f64 = 0.02, Limit::above(0.0, MAX_LENGTH);
        /// Margin added on every side of the BRT box, as a fraction of the box's extent.
        pub box_margin: f64 = 0.25, Limit::closed(0.0, MAX_BOX_MARGIN);
        /// The smallest extent of the BRT box on any axis (keeps a degenerate axis usable).
        pub min_box_extent: f64 = 0.1, Limit::above(0.0, MAX_LENGTH);
        /// BRT horizon as a multiple of the FRT horizon k dt.
        pub horizon_factor: f64 = 1.0, Limit::above(0.0, MAX_BRT_HORIZON_FACTOR) =>
            "exact backend: round(horizon_factor k) in 1..=the compiled FRT capacity";
        /// Stop the BRT solve as soon as the current state is in the tube (then the state lies
        /// on the tube's boundary, where eq. (9) gives the time-optimal control).
        pub early_stop: bool = true;
        /// Upwind scheme (grid backend): `first-order`, `eno2` or `weno5`.
        pub scheme: UpwindScheme = UpwindScheme::Weno5;
        /// Time integrator (grid backend): `rk1` (forward Euler), `rk2` or `rk3` (TVD Runge-Kutta).
        pub integrator: TimeIntegrator = TimeIntegrator::Rk3;
        /// CFL number (grid backend).
        pub cfl: f64 = 0.75, Limit::closed(MIN_CFL, 1.0);
        /// The grid solver's real type (grid backend): `f32` (the same closed-loop results as
        /// f64, faster plans) or `f64`: its arrays and kernel; geometry, the CFL step and the
        /// queries stay f64.
        pub precision: Precision = Precision::F32;
    }
}

settings_section! {
    /// When plans are made: inline on the control path (Algorithm 1) or on a planner thread.
    pub struct ScheduleSettings = "schedule" {
        /// `inline` (Algorithm 1: the replan in the control step) or `planner` (a planner
        /// thread; the plan is adopted `plan_delay` steps after its request).
        pub replan: ReplanSchedule = ReplanSchedule::Inline;
        /// With `replan = "planner"`: the steps from a plan's request to its adoption.
        pub plan_delay: usize = 1, Limit::count(1, usize::MAX) =>
            "at most n_c (one plan in flight) and k, with replan = \"planner\"";
        /// With `replan = "planner"`: plan from the newest state (`newest`) or the one
        /// predicted for the adoption step (`predicted`).
        pub plan_from: PlanFrom = PlanFrom::Predicted;
    }
}

settings_section! {
    /// Chattering mitigation on the bang-bang command of eq. (21) (off by default).
    pub struct ChatteringSettings = "chattering" {
        /// `off`, `low-pass` or `hysteresis`.
        pub mode: ChatteringMode = ChatteringMode::Off;
        /// Low-pass gain per step (with `mode = "low-pass"`).
        pub low_pass_alpha: f64 = 0.3, Limit::above(0.0, 1.0);
        /// Dead band on B^T grad V (with `mode = "hysteresis"`).
        pub hysteresis_band: f64 = 0.05, Limit::closed(0.0, MAX_LENGTH);
    }
}

settings_section! {
    /// The robust variant: plan against the additive disturbance box `disturbance_lo` ..
    /// `disturbance_hi` on the state derivative (x' = f(x, u) + w, w held over each period):
    /// the FRT carries the disturbance's reachable set, the intermediate target aims at the goal
    /// shifted by the disturbance's centre and the "goal in FRT" test uses its worst case, and
    /// the BRT is the game with the disturbance as the opponent. Off by default.
    pub struct RobustSettings = "robust" {
        /// Plan against the disturbance box.
        pub enabled: bool = false;
        /// The disturbance box's lower corner (n entries; `[]` when not enabled).
        pub disturbance_lo: Entries = Entries::EMPTY =>
            "n finite entries of magnitude at most 1e6, each at most disturbance_hi's, when enabled";
        /// The disturbance box's upper corner.
        pub disturbance_hi: Entries = Entries::EMPTY =>
            "n finite entries of magnitude at most 1e6, when enabled";
    }
}

settings_section! {
    /// The identified model (`zonoreach.model = "identified"`): the local model estimated from
    /// the observed transitions ([`crate::identify`]; inline replans only).
    pub struct IdentifySettings = "identify" {
        /// The transitions the regression uses (the newest).
        pub window: usize = 32, Limit::count(3, MAX_WINDOW) => "at least n + 2 (n: the state's dimension)";
        /// The forgetting factor lambda (weight lambda^age).
        pub forgetting: f64 = 1.0, Limit::above(0.0, 1.0);
        /// What the ridge pulls towards: `none` or `jacobian`.
        pub prior: IdentifyPrior = IdentifyPrior::None;
        /// The ridge weight rho, a fraction of the data's own weight in every direction.
        pub prior_weight: f64 = 1e-3, Limit::closed(0.0, MAX_LENGTH);
        /// The least excitation (the sine of the angle between the input's scaled column and
        /// the span of the states' and the constant's, of the constant's alone while the state
        /// columns are held; [`crate::identify::Fit::excitation`]) at which a fit is trusted;
        /// below it the previous trusted fit is kept (a counted fallback), or before the first
        /// one the start-up excitation goes on.
        pub min_excitation: f64 = 1e-3, Limit::closed(0.0, 1.0);
        /// The standard deviation of the sensor noise on each measured state component
        /// (n entries, `[]` for none). Given, the fit compensates the bias the noisy regressors
        /// put on A_d and takes the prior's columns where the data's signal is below the noise
        /// ([`crate::identify`], "Sensor noise").
        pub noise: Entries = Entries::EMPTY =>
            "[] or n finite entries in [0, 1e6]";
        /// With `noise`: the noise ridge's weight mu: a state column of the fit follows the data
        /// where its RMS variation over the window is well above sqrt(1 + mu) times its noise's
        /// standard deviation, and the prior below.
        pub noise_weight: f64 = 64.0, Limit::closed(0.0, MAX_LENGTH);
        /// Gauss-Newton steps of the output-error refinement of each fit (0: none). It fits the
        /// model's own simulation of the window to the measured states; for noisy data only
        /// ([`crate::identify`], "Output error").
        pub output_error: usize = 0, Limit::count(0, 20);
        /// With `output_error`: the refinement's ridge weight r towards "no motion".
        pub output_error_ridge: f64 = 3.0, Limit::closed(0.0, MAX_LENGTH);
        /// The fits keep the prior's state columns of A_d (the identity with no model) and fit
        /// only B_d and the offset until this many transitions have been observed (0: from the
        /// first fit; [`crate::identify`], "Held state columns").
        pub state_after: usize = 0, Limit::count(0, MAX_WINDOW);
        /// With no Jacobian prior: the start-up phase, in steps, before the first fit: the
        /// excitation sequence u_c + u_r (+1, -1, -1, +1, -1, +1, +1, -1, ...) (Thue-Morse: the
        /// state returns near its start). With `prior = "jacobian"` the prior's model plans
        /// until a fit is trusted, and there is no start-up.
        pub startup_steps: usize = 6, Limit::count(3, 100_000) => "at least n + 2";
    }
}
