//! The `--policy` setting ([`PolicyChoice`]).

use zonoreach_contract::scenario::SystemKind;

/// A `--policy` setting that names no policy, or one the scenario's system does not have.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ChoiceError {
    /// No policy has this name; pass one of [`PolicyChoice::ALL`]'s names.
    #[error(
        "unknown policy '{name}'; choose one of {}",
        PolicyChoice::ALL.map(PolicyChoice::name).join(", ")
    )]
    Unknown {
        /// The name given.
        name: String,
    },
    /// The policy exists but not for this system; pass one of [`PolicyChoice::for_system`].
    #[error(
        "policy '{}' is not defined for {}; choose one of {}",
        .policy.name(),
        .system.name(),
        names(PolicyChoice::for_system(*.system))
    )]
    NotDefined {
        /// The policy asked for.
        policy: PolicyChoice,
        /// The scenario's system.
        system: SystemKind,
    },
}

/// The `--policy` names of `choices`, comma-separated.
fn names(choices: Vec<PolicyChoice>) -> String {
    choices
        .iter()
        .map(|c| c.name())
        .collect::<Vec<_>>()
        .join(", ")
}

/// The `--policy` setting.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PolicyChoice {
    /// ZonoReach (Algorithm 1), every scenario. The default.
    ZonoReach,
    /// The minimum-time bang-bang law into the target ball (eq. 23, ref. \[27\]); double integrator.
    TimeOptimal,
    /// Linear MPC, the paper's setup: k = 50, n_c = 5, Q = I, no control penalty, LQR terminal
    /// cost (reproduces the paper's 2.51 s); double integrator.
    Mpc,
    /// Linear MPC with Q = diag(1, 0.1), LQR terminal cost; double integrator.
    MpcQDiag,
    /// Linear MPC, Q = I, no terminal cost; double integrator.
    MpcNoTerminal,
    /// NMPC with the true model: pendulum horizon 15, Dubins horizon 40 / control horizon 10.
    Nmpc,
    /// NMPC with horizon 100; pendulum.
    Nmpc100,
    /// Linear MPC with the weight sweep's best weights (`zonoreach tune`); double integrator.
    MpcTuned,
    /// NMPC with the weight sweep's best weights (`zonoreach tune`); pendulum and Dubins car.
    NmpcTuned,
}

impl PolicyChoice {
    /// Every choice, in the order `compare` lists them.
    pub const ALL: [Self; 9] = [
        Self::ZonoReach,
        Self::TimeOptimal,
        Self::Mpc,
        Self::MpcQDiag,
        Self::MpcNoTerminal,
        Self::MpcTuned,
        Self::Nmpc,
        Self::Nmpc100,
        Self::NmpcTuned,
    ];

    /// The `--policy` name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::ZonoReach => "zonoreach",
            Self::TimeOptimal => "time-optimal",
            Self::Mpc => "mpc",
            Self::MpcQDiag => "mpc-q-diag",
            Self::MpcNoTerminal => "mpc-no-terminal",
            Self::Nmpc => "nmpc",
            Self::Nmpc100 => "nmpc-100",
            Self::MpcTuned => "mpc-tuned",
            Self::NmpcTuned => "nmpc-tuned",
        }
    }

    /// From a `--policy` name.
    ///
    /// # Errors
    /// [`ChoiceError::Unknown`] (its message lists the names).
    pub fn parse(s: &str) -> Result<Self, ChoiceError> {
        Self::ALL
            .into_iter()
            .find(|c| c.name() == s)
            .ok_or_else(|| ChoiceError::Unknown { name: s.into() })
    }

    /// Whether the policy exists for `system`.
    #[must_use]
    pub fn available(self, system: SystemKind) -> bool {
        match self {
            Self::ZonoReach => true,
            Self::TimeOptimal
            | Self::Mpc
            | Self::MpcQDiag
            | Self::MpcNoTerminal
            | Self::MpcTuned => system.spec().linear_baselines,
            Self::Nmpc | Self::NmpcTuned => system.spec().nmpc,
            Self::Nmpc100 => matches!(system, SystemKind::Pendulum | SystemKind::PendulumAsPrinted),
        }
    }

    /// The policies of `system`, in order.
    #[must_use]
    pub fn for_system(system: SystemKind) -> Vec<Self> {
        Self::ALL
            .into_iter()
            .filter(|c| c.available(system))
            .collect()
    }

    /// Checks that the policy exists for the scenario.
    ///
    /// # Errors
    /// [`ChoiceError::NotDefined`] (its message names the policies that do).
    pub fn check(self, system: SystemKind) -> Result<(), ChoiceError> {
        if self.available(system) {
            return Ok(());
        }
        Err(ChoiceError::NotDefined {
            policy: self,
            system,
        })
    }
}
