//! `zonoreach scenario`: a scenario's complete TOML, every key with its value (the preset, the
//! `--config` file over it, then the `--set` values, `--brt` and `--replan`), in the form
//! `--config` reads.

use crate::simulate::ScenarioArgs;
use std::error::Error;

/// `zonoreach scenario` arguments.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Examples:\n  zonoreach scenario dubins > dubins.toml\n  \
                  zonoreach simulate dubins --config dubins.toml\n  \
                  zonoreach scenario pendulum --set zonoreach.plan.preset=paper"
)]
pub struct ScenarioCmdArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
}

/// Prints the scenario's TOML on stdout.
///
/// # Errors
/// A bad scenario, file or `--set` value.
pub fn run(args: &ScenarioCmdArgs) -> Result<(), Box<dyn Error>> {
    let (_, config) = args.scenario.load()?;
    print!("{}", config.to_toml()?);
    Ok(())
}
