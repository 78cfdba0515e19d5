//! The in-process closed loop (`zonoreach simulate`): the plant library steps the true nonlinear
//! dynamics, the policy computes the command, and every step is logged.
//!
//! This is the only place the controller crate uses the plant simulator's library; the two
//! processes of `zonoreach run` use the same policy and plant code on either side of the IPC.

use crate::harness::Feedback;
use std::time::Instant;
use zonoreach_core::policy::{ControlSource, PolicyError};
use zonoreach_core::{Dynamics, Vector};
use zonoreach_plant_sim::{Plant, PlantError};

/// One logged step: the state at time t, the command applied over [t, t + dt], the intermediate
/// target, V at the state, whether the step replanned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Record<V> {
    /// Simulated time (s).
    pub t: f64,
    /// State at t.
    pub x: V,
    /// Command applied from t (0 on the final row, where no command is applied).
    pub u: f64,
    /// Intermediate target in force.
    pub x_int: V,
    /// V at the state (NaN outside the BRT box or on the final row).
    pub value: f64,
    /// Whether the policy replanned at this step.
    pub replan: bool,
    /// Where the command came from.
    pub source: Option<ControlSource>,
}

impl<V> Record<V> {
    /// The final row: the state where the run ended, no command, no value.
    #[must_use]
    pub fn final_row(t: f64, x: V, x_int: V) -> Self {
        Self {
            t,
            x,
            u: 0.0,
            x_int,
            value: f64::NAN,
            replan: false,
            source: None,
        }
    }
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// The state entered the target ball.
    Reached,
    /// The policy judged the target out of reach.
    Unreachable,
    /// The time limit passed first.
    TimeLimit,
    /// The policy or the plant failed.
    Error,
}

impl Status {
    /// `reached`, `unreachable`, `time_limit` or `error`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Reached => "reached",
            Self::Unreachable => "unreachable",
            Self::TimeLimit => "time_limit",
            Self::Error => "error",
        }
    }
}

/// The result of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// How it ended.
    pub status: Status,
    /// First time the state was inside the target ball.
    pub time_to_reach: Option<f64>,
    /// Plant steps taken.
    pub steps: u64,
    /// Replans.
    pub replans: usize,
    /// Wall time of each replan step (µs): the policy step that replanned.
    pub replan_us: Vec<f64>,
    /// A human explanation for `unreachable` and `error`.
    pub message: Option<String>,
}

/// Sign changes of the command: steps where sign(u_i) differs from sign(u_{i-1}) (signs in
/// {-1, 0, +1}).
#[must_use]
pub fn switches<V>(log: &[Record<V>]) -> usize {
    let sgn = |u: f64| {
        if u > 0.0 {
            1
        } else if u < 0.0 {
            -1
        } else {
            0
        }
    };
    let cmds: Vec<i32> = log
        .iter()
        .filter(|r| r.source.is_some())
        .map(|r| sgn(r.u))
        .collect();
    cmds.windows(2).filter(|w| w[0] != w[1]).count()
}

/// Integral of |u| dt over the commands applied.
#[must_use]
pub fn control_effort<V>(log: &[Record<V>], dt: f64) -> f64 {
    log.iter()
        .filter(|r| r.source.is_some())
        .map(|r| r.u.abs() * dt)
        .sum()
}

/// The (p50, p99, max) of a sample, nearest-rank; zeros when empty.
#[must_use]
pub fn percentiles(sample: &[f64]) -> (f64, f64, f64) {
    let p = zonoreach_shared::stats::Percentiles::of(&mut sample.to_vec());
    (p.p50, p.p99, p.max)
}

/// Runs the closed loop until the target is reached, the policy gives up, or `time_limit`
/// passes; appends every step to `log` and calls `on_replan` after every replan (for plots; the
/// wall time of the replan is measured before it). Any [`Feedback`] policy: ZonoReach or a
/// baseline.
pub fn run<D: Dynamics, F: Feedback<D::State> + ?Sized>(
    plant: &mut Plant<D>,
    policy: &mut F,
    time_limit: f64,
    log: &mut Vec<Record<D::State>>,
    mut on_replan: impl FnMut(&F, f64),
) -> Outcome {
    let mut out = Outcome {
        status: Status::TimeLimit,
        time_to_reach: None,
        steps: 0,
        replans: 0,
        replan_us: Vec::new(),
        message: None,
    };
    let mut last_x_int: Option<D::State> = None;
    loop {
        let x = plant.state();
        let t = plant.time();
        if policy.reached(x) || t > time_limit + 1e-9 {
            let reached = policy.reached(x);
            log.push(Record::final_row(t, x, last_x_int.unwrap_or(x)));
            if reached {
                out.status = Status::Reached;
                out.time_to_reach = Some(t);
            }
            break;
        }
        let t0 = Instant::now();
        let act = match policy.act(x, t) {
            Ok(a) => a,
            Err(m) => {
                out.status = Status::Error;
                out.message = Some(m);
                break;
            }
        };
        if act.replanned {
            out.replan_us.push(t0.elapsed().as_secs_f64() * 1e6);
            on_replan(policy, t);
        }
        log.push(Record {
            t,
            x,
            u: act.u,
            x_int: act.x_int,
            value: act.value,
            replan: act.replanned,
            source: Some(act.source),
        });
        last_x_int = Some(act.x_int);
        if act.unreachable {
            out.status = Status::Unreachable;
            out.message = Some(policy.unreachable_message(x, t));
            break;
        }
        if let Err(e) = plant.step(act.u) {
            out.status = Status::Error;
            out.message = Some(plant_error_message(&e, t));
            break;
        }
    }
    out.steps = plant.steps();
    out.replans = policy.replans();
    out
}

/// The human explanation of an `unreachable` verdict.
#[must_use]
pub fn unreachable_message(
    patience: usize,
    un: &zonoreach_core::policy::Unreachable,
    t: f64,
    why: Option<String>,
) -> String {
    format!(
        "target unreachable: the forward reachable tube moved away from the target for \
         {patience} consecutive replans (closest approach {:.3} -> {:.3}) after {} replans at t = {t:.2} s{}",
        un.first_distance,
        un.last_distance,
        un.replans,
        why.map(|w| format!("; {w}")).unwrap_or_default()
    )
}

/// The human explanation of a policy failure.
#[must_use]
pub fn policy_error_message(e: &PolicyError, t: f64) -> String {
    format!("controller failed at t = {t:.2} s: {e}")
}

/// The human explanation of a plant failure.
#[must_use]
pub fn plant_error_message(e: &PlantError, t: f64) -> String {
    format!("plant failed at t = {t:.2} s: {e}")
}

/// SHA-256 of the trajectory's exact bytes: for every row, in order, the little-endian f64
/// bytes of t, the state components, u, the intermediate-target components, V and the replan
/// flag (1.0 or 0.0). NaN values hash as their bit patterns.
#[must_use]
pub fn trajectory_bytes<V: Vector>(log: &[Record<V>]) -> Vec<u8> {
    let mut bytes = Vec::with_capacity(log.len() * 8 * (4 + 2 * V::DIM));
    for r in log {
        let mut put = |v: f64| bytes.extend_from_slice(&v.to_le_bytes());
        put(r.t);
        for i in 0..V::DIM {
            put(r.x[i]);
        }
        put(r.u);
        for i in 0..V::DIM {
            put(r.x_int[i]);
        }
        put(r.value);
        put(if r.replan { 1.0 } else { 0.0 });
    }
    bytes
}
