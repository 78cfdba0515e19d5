//! Identified local models in the policy: the observed transitions, the fits made
//! from them at each replan and their fallbacks, the start-up excitation, and the counts.

use super::{ControlSource, IdentifyPrior, PolicyError, StepInfo, ZonoReach};
use crate::brt::Brt;
use crate::discretize::{DiscreteModel, discretize};
use crate::identify::{Fit, IdentifyError, MAX_WINDOW, TransitionWindow};
use crate::{Dynamics, Vector};

/// The identified model's side of the policy: the observed transitions, the last trusted fit,
/// the counts.
#[derive(Debug, Clone)]
pub(super) struct Identification<V: Vector> {
    pub(super) observed: TransitionWindow<V, MAX_WINDOW>,
    pub(super) last_x: Option<V>,
    pub(super) fit: Option<Fit<V>>,
    pub(super) stats: IdentifyStats,
}

/// What the identified model did over a run: the summary's `identify` figures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdentifyStats {
    /// Replans with a fresh fit (excitation at or above the minimum).
    pub trusted: usize,
    /// Replans whose fit was not trusted (excitation below the minimum, or no solution): the
    /// previous trusted fit, moved to the current state, was used.
    pub fallbacks: usize,
    /// Fits tried after the start-up before any was trusted: each is one more step of the
    /// start-up excitation (the fit is tried again at the next step).
    pub startup_extensions: usize,
    /// Replans before any trusted fit that used the prior's model (`identify.prior =
    /// "jacobian"`: no start-up excitation).
    pub prior_models: usize,
    /// Steps of start-up excitation applied (`identify.startup_steps` plus one per extension).
    pub excitation_steps: usize,
    /// The least excitation of the fits made (1 before any).
    pub excitation_min: f64,
    /// The largest.
    pub excitation_max: f64,
    /// Fits refined by the output-error steps (`identify.output_error`).
    pub refined: usize,
    /// Refinements that failed (the equation-error fit was used as it is).
    pub refine_failures: usize,
}

impl Default for IdentifyStats {
    fn default() -> Self {
        Self {
            trusted: 0,
            fallbacks: 0,
            startup_extensions: 0,
            prior_models: 0,
            excitation_steps: 0,
            excitation_min: 1.0,
            excitation_max: 0.0,
            refined: 0,
            refine_failures: 0,
        }
    }
}

/// An identified replan's model: the fit, its discrete form (the FRT's and the exact
/// backend's, eq. 16) and its continuous form (the grid backend's, and eq. 21's B).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalModel<V: Vector> {
    /// The fit, centred at the replan's state.
    pub fit: Fit<V>,
    /// x_{k+1} = A_d x_k + B_d u_k + E_d.
    pub discrete: DiscreteModel<V>,
    /// x' = A x + B u + E whose exact ZOH is `discrete`.
    pub continuous: crate::LinearModel<V>,
    /// Whether the fit is this replan's own (false: the previous trusted fit, a fallback).
    pub trusted: bool,
}

/// The start-up excitation's coefficient at step `i` (`identify.startup_steps`): u_c + u_r times
/// the Thue-Morse sequence in +-1 (+1 where i has an even number of one bits): +1 -1 -1 +1 -1 +1 +1
/// -1 ... Each block of 2^m steps sums to zero (the state returns near its start) and the sequence
/// is not periodic (a periodic one can be an exact combination of the states it drives: a repeated
/// doublet on the Dubins car is).
fn excitation(i: usize) -> f64 {
    if i.count_ones().is_multiple_of(2) {
        1.0
    } else {
        -1.0
    }
}

impl<D: Dynamics, const K: usize, B: Brt<D::State>> ZonoReach<D, K, B> {
    /// Forgets the last observed state, so that the next step records no transition: for a
    /// caller that knows the step since it was not one period under the last command (a lost
    /// state in a realtime run).
    pub fn forget_transition(&mut self) {
        self.identify.last_x = None;
    }

    /// What the identified model did so far (all zero with the Jacobian model).
    #[must_use]
    pub fn identify_stats(&self) -> IdentifyStats {
        self.identify.stats
    }

    /// [`ZonoReach::step`] with identified models: the transition into `x` is observed; the
    /// start-up excitation until `identify.startup_steps` transitions exist (and on until a first
    /// fit is trusted); at each replan the model is fitted to the window, or the previous trusted
    /// fit is kept. The model's equations are not used (unless `identify.prior = "jacobian"`).
    pub(super) fn step_identified(
        &mut self,
        x: D::State,
    ) -> Result<StepInfo<D::State>, PolicyError> {
        let id = &mut self.identify;
        if let Some(prev) = id.last_x {
            // Both states are finite (checked at their steps) and so is the command.
            let _ = id.observed.push(prev, self.last_u, x);
        }
        id.last_x = Some(x);
        if self.since_replan == 0 {
            match self.identify(x)? {
                Some(local) => {
                    self.replan(x, Some(&local))?;
                    self.adopted = true;
                }
                None => return Ok(self.excite(x)),
            }
        }
        let info = self.control(x)?;
        self.since_replan %= self.settings.n_c;
        Ok(info)
    }

    /// The model of a replan at `x` with identified models: `None` while the start-up
    /// excitation goes on.
    fn identify(&mut self, x: D::State) -> Result<Option<LocalModel<D::State>>, PolicyError> {
        let s = &self.settings;
        let angles = self.dynamics.angle_axes();
        let id = &mut self.identify;
        let with_prior = s.identify.prior == IdentifyPrior::Jacobian;
        if !with_prior && id.stats.excitation_steps < s.identify.startup_steps {
            return Ok(None);
        }
        let prior = match s.identify.prior {
            IdentifyPrior::Jacobian => {
                let lin = self
                    .dynamics
                    .linearize(x, self.last_u)
                    .map_err(PolicyError::Model)?;
                Fit::from_discrete(
                    &discretize(&lin, self.dt).map_err(PolicyError::Discretize)?,
                    x,
                )
            }
            IdentifyPrior::None => id.fit.unwrap_or_else(|| Fit::persistence(x)),
        };
        let reg = s.regression();
        let fresh = match crate::identify::fit(&id.observed, x, angles, &reg, &prior) {
            Ok(f) if reg.output_error_iterations > 0 => {
                match crate::identify::refine_output_error(&id.observed, x, angles, &reg, &f) {
                    Ok(refined) => {
                        id.stats.refined += 1;
                        Ok(refined)
                    }
                    // Too short a chained run (the first fits): the equation-error fit.
                    Err(IdentifyError::NotEnoughData { .. }) => Ok(f),
                    // A refinement that fails (rank deficient without a ridge, or a simulated
                    // run that overflows): the equation-error fit, counted.
                    Err(_) => {
                        id.stats.refine_failures += 1;
                        Ok(f)
                    }
                }
            }
            other => other,
        };
        if let Ok(f) = &fresh {
            let st = &mut id.stats;
            st.excitation_min = st.excitation_min.min(f.excitation);
            st.excitation_max = st.excitation_max.max(f.excitation);
        }
        let local = |fit: Fit<D::State>, trusted: bool| {
            let discrete = fit.discrete(self.dt);
            crate::identify::continuous(&discrete)
                .ok()
                .map(|continuous| LocalModel {
                    fit,
                    discrete,
                    continuous,
                    trusted,
                })
        };
        let trusted = fresh
            .ok()
            .filter(|f| f.excitation >= s.identify.min_excitation)
            .and_then(|f| local(f, true));
        if let Some(m) = trusted {
            id.fit = Some(m.fit);
            id.stats.trusted += 1;
            return Ok(Some(m));
        }
        // The fallback: the previous trusted fit, moved to x (its continuous form exists: only
        // the offset changed).
        if let Some(m) = id.fit.and_then(|f| local(f.recentred(x, angles), false)) {
            id.stats.fallbacks += 1;
            return Ok(Some(m));
        }
        // No trusted fit yet: the Jacobian prior's own model when there is one (no start-up
        // excitation), else the excitation goes on.
        if with_prior && let Some(m) = local(prior, false) {
            id.stats.prior_models += 1;
            return Ok(Some(m));
        }
        id.stats.startup_extensions += 1;
        Ok(None)
    }

    /// One step of the start-up excitation at `x`: no plan, the Thue-Morse sequence's next
    /// command.
    fn excite(&mut self, x: D::State) -> StepInfo<D::State> {
        let st = &mut self.identify.stats;
        let u = self
            .dynamics
            .input_box()
            .from_coefficient(excitation(st.excitation_steps));
        st.excitation_steps += 1;
        self.last_u = u;
        self.last_u_planned = false;
        self.steps += 1;
        StepInfo {
            u,
            replanned: false,
            x_int: x,
            value: f64::NAN,
            switching: f64::NAN,
            source: ControlSource::Excitation,
            frs_step: 0,
            frt_distance: f64::NAN,
            unreachable: None,
        }
    }
}
