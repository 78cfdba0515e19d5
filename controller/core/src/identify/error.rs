//! Why no model could be identified ([`IdentifyError`]).

use core::fmt;

/// Why no model could be identified.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum IdentifyError {
    /// Fewer transitions than the regression has unknowns per state component.
    NotEnoughData {
        /// Transitions in the window.
        have: usize,
        /// Transitions needed (n + 2).
        need: usize,
    },
    /// The regression has no unique solution (a zero pivot without a prior to fall back on).
    RankDeficient,
    /// A transition, the state or the result is not finite.
    NonFinite,
    /// The identified A_d has no real logarithm the grid backend can use (an eigenvalue on or
    /// near the negative real axis, or far from 1 for this dt).
    NoContinuousModel,
}

impl fmt::Display for IdentifyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NotEnoughData { have, need } => write!(
                f,
                "{have} transitions observed, the regression needs at least {need} (n + 2)"
            ),
            Self::RankDeficient => write!(
                f,
                "the regression is rank deficient (the window's inputs and states do not excite \
                 every direction); give zonoreach.identify.prior_weight > 0"
            ),
            Self::NonFinite => write!(f, "a transition, the state or the estimate is not finite"),
            Self::NoContinuousModel => write!(
                f,
                "the identified A_d has no usable real logarithm (an eigenvalue near the negative \
                 real axis): the grid backend has no continuous-time model"
            ),
        }
    }
}

impl core::error::Error for IdentifyError {}
