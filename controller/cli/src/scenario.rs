//! `zonoreach scenario`: a scenario's complete TOML, every key with its value (the preset, the
//! `--config` file over it, then the `--set` values), in the form `--config` reads.

use std::error::Error;
use std::path::PathBuf;

/// `zonoreach scenario` arguments.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Examples:\n  zonoreach scenario dubins > dubins.toml\n  \
                        zonoreach scenario pendulum --set zonoreach.plan.preset=paper"
)]
pub struct ScenarioArgs {
    /// The scenario: double-integrator, pendulum, pendulum-as-printed, dubins,
    /// quad-integrator, double-integrator-chase, dubins-chase.
    pub scenario: String,
    /// A scenario file (TOML) merged over the preset.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override one value, e.g. --set zonoreach.k=60 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

/// Prints the scenario's TOML on stdout.
///
/// # Errors
/// A bad scenario, file or `--set` value.
pub fn run(args: &ScenarioArgs) -> Result<(), Box<dyn Error>> {
    let config = crate::simulate::load_config(&args.scenario, args.config.as_deref(), &args.set)?;
    print!("{}", config.to_toml()?);
    Ok(())
}
