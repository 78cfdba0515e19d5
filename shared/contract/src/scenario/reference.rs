//! The settings reference (the book's `settings-reference.md`), generated from the settings'
//! one table ([`ZonoReachSettings::SECTIONS`]: keys, documentation, limits), the sections'
//! defaults and the presets, so that it cannot drift from the code.

use core::fmt::Write as _;
use zonoreach_core::policy::{ScheduleSettings, Section, Setting, ZonoReachSettings};

use super::{MAX_FRT_STEPS, SCENARIOS, ScenarioConfig};

/// The settings reference in Markdown: every key of the `[zonoreach]` table with its default,
/// its limit and what it does, then each preset as its differences from the defaults.
#[must_use]
pub fn settings_reference() -> String {
    let presets: Vec<(&str, toml::Table)> = SCENARIOS
        .iter()
        .filter_map(|name| Some((*name, policy_table(&ScenarioConfig::preset_named(name)?))))
        .collect();
    // The sections' own defaults (`paper` sets the planner's delay to its n_c).
    let mut settings = ZonoReachSettings::paper(0, 0);
    settings.schedule = ScheduleSettings::default();
    let defaults = policy_table_of(&settings);
    let mut out = String::from(HEADER);
    for section in ZonoReachSettings::SECTIONS {
        write_section(&mut out, &section, &defaults, &presets);
    }
    out.push_str(PRESETS_HEADER);
    for (name, table) in &presets {
        let differences: Vec<String> = every_key()
            .filter(|key| lookup(table, key) != lookup(&defaults, key))
            .filter_map(|key| Some(format!("`zonoreach.{key} = {}`", lookup(table, key)?)))
            .collect();
        let _ = writeln!(out, "- `{name}`: {}", differences.join(", "));
    }
    out
}

const HEADER: &str = "# Settings reference

<!-- Generated from the settings' table (`controller/core/src/policy/sections.rs`); do not edit:
     `ZONOREACH_BLESS=1 cargo test -p zonoreach-contract settings_reference` rewrites it. -->

The `[zonoreach]` table of a scenario file, key by key: the policy's settings, nested by
concern. A file gives a key in its section (`[zonoreach.plan]` then `frt_stretch = 4`); the
command line gives it dotted (`--set zonoreach.plan.frt_stretch=4`). Every key is optional: a
missing key keeps the scenario's preset, which is the default below unless the preset says
otherwise (the presets' differences are at the end). The validation refuses a value outside its
limit, naming the key and the limit; a key of the old flat table (`zonoreach.frt_stretch`) is
refused with its new name. The scenario's other keys (`x0`, `dt`, `[model]`, `[plant]`,
`[target_path]`) are in [What the paper leaves open](settings.md) and the example file
`shared/scenarios/double-integrator.toml`.

`zonoreach.plan.preset = \"paper\" | \"adaptive\"` stands for the first four keys of
`[zonoreach.plan]`: `paper` is Algorithm 1 as printed (their defaults), `adaptive` the presets'
plan; keys given with it win.
";

const PRESETS_HEADER: &str = "
## The presets

Each scenario's `[zonoreach]` table as its differences from the defaults above (`zonoreach simulate
<scenario>` runs it; `--set` changes a key).

";

fn write_section(
    out: &mut String,
    section: &Section,
    defaults: &toml::Table,
    presets: &[(&str, toml::Table)],
) {
    let title = if section.key.is_empty() {
        "[zonoreach]".to_owned()
    } else {
        format!("[zonoreach.{}]", section.key)
    };
    let _ = writeln!(out, "\n## `{title}`\n\n{}\n", prose(section.doc));
    out.push_str("| key | default | allowed | what it does |\n|---|---|---|---|\n");
    for setting in section.settings {
        let default = match lookup(defaults, setting.key) {
            Some(v) if section.key.is_empty() && matches!(setting.key, "k" | "n_c") => {
                let _ = v;
                per_preset(setting, presets)
            }
            Some(v) => format!("`{v}`"),
            None => String::new(),
        };
        let _ = writeln!(
            out,
            "| `zonoreach.{}` | {default} | {} | {} |",
            setting.key,
            allowed(setting),
            cell(&prose(setting.doc)),
        );
    }
}

/// A key every preset sets (k, n_c): its value per scenario.
fn per_preset(setting: &Setting, presets: &[(&str, toml::Table)]) -> String {
    let values: Vec<String> = presets
        .iter()
        .filter_map(|(name, t)| Some(format!("{name} `{}`", lookup(t, setting.key)?)))
        .collect();
    format!("per scenario: {}", values.join(", "))
}

fn allowed(setting: &Setting) -> String {
    let limit = match setting.limit {
        zonoreach_core::policy::Limit::Any => String::new(),
        limit => limit.to_string(),
    };
    let also = cell(setting.also).replace(
        "the compiled FRT capacity",
        &format!("the compiled FRT capacity ({MAX_FRT_STEPS})"),
    );
    match (limit.is_empty(), also.is_empty()) {
        (true, true) => "its type's values".to_owned(),
        (true, false) => also,
        (false, true) => limit,
        (false, false) => format!("{limit}; {also}"),
    }
}

/// A doc comment as one line of Markdown: lines joined, rustdoc's link brackets dropped.
fn prose(doc: &str) -> String {
    let text = doc.lines().map(str::trim).collect::<Vec<_>>().join(" ");
    text.replace("[`", "`").replace("`]", "`")
}

fn cell(text: &str) -> String {
    text.replace('|', "\\|")
}

fn every_key() -> impl Iterator<Item = &'static str> {
    ZonoReachSettings::SECTIONS
        .into_iter()
        .flat_map(|s| s.settings.iter().map(|s| s.key))
}

fn policy_table(config: &ScenarioConfig) -> toml::Table {
    policy_table_of(&config.zonoreach)
}

fn policy_table_of(settings: &ZonoReachSettings) -> toml::Table {
    toml::Table::try_from(settings).unwrap_or_default()
}

/// The value of a dotted key (one section deep) as TOML writes it.
fn lookup(table: &toml::Table, key: &str) -> Option<String> {
    let value = match key.split_once('.') {
        Some((section, leaf)) => table.get(section)?.as_table()?.get(leaf)?,
        None => table.get(key)?,
    };
    Some(value.to_string())
}
