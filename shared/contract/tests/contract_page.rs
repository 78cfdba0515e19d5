//! The contract page (`shared/IPC-CONTRACT.md`) against the code: its table of the presets'
//! values is what `RunDescription::of` puts on the wire, scenario by scenario.

// A test fails by panicking; unwrap is how these tests say "this must work".
#![allow(clippy::unwrap_used)]

use zonoreach_contract::handshake::RunDescription;
use zonoreach_contract::ipc::{Mode, Role};
use zonoreach_contract::scenario::{SCENARIOS, ScenarioConfig};

const PAGE: &str = include_str!("../../IPC-CONTRACT.md");

/// The table's row of `name`: what a plant of that scenario describes and publishes, every
/// float in Rust's shortest round-trip form (`{:?}`).
fn row(name: &str) -> String {
    let cfg = ScenarioConfig::preset_named(name).unwrap();
    let d = RunDescription::of(&cfg, Mode::Lockstep, Role::Plant).unwrap();
    let n = d.dim as usize;
    let list = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:?}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    format!(
        "| `{name}` | {} | {n} | {:?} | {} | {:?} | {} | {} | {} | {:?} |",
        d.header.system,
        d.dt,
        d.dt_ns,
        d.u_max,
        list(&d.params),
        list(&cfg.x0),
        list(&d.x0[..n]),
        cfg.time_limit
    )
}

#[test]
fn the_pages_presets_are_the_wire_values() {
    let want: Vec<String> = SCENARIOS.iter().map(|n| row(n)).collect();
    let start = PAGE
        .find("| scenario | system | dim |")
        .expect("the page has the presets' table");
    let got: Vec<&str> = PAGE[start..]
        .lines()
        .skip(2)
        .take_while(|l| l.starts_with('|'))
        .collect();
    assert_eq!(
        got,
        want,
        "shared/IPC-CONTRACT.md's presets table is not the code's; its rows are:\n{}",
        want.join("\n")
    );
}
