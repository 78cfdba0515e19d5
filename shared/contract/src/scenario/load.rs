//! Loading: the preset, then a TOML file merged over it, then `--set key=value` overrides
//! (dotted keys, TOML values; `zonoreach.plan.preset` stands for the plan's keys), then the
//! validation.

use zonoreach_core::policy::ZonoReachSettings;

use super::config::err;
use super::moved::moved_to;
use super::{ConfigError, SCENARIOS, ScenarioConfig, SystemKind};

impl ScenarioConfig {
    /// The preset for `scenario`, then the TOML text `file` merged over it (fields present in
    /// the file win), then each `key=value` override (TOML values, dotted keys), then
    /// [`ScenarioConfig::validate`].
    ///
    /// # Errors
    /// A [`ConfigError`] naming the field: unknown scenario, unknown key, wrong type, value out
    /// of range.
    pub fn load(
        scenario: &str,
        file: Option<&str>,
        overrides: &[String],
    ) -> Result<Self, ConfigError> {
        let preset = Self::preset_named(scenario).ok_or_else(|| {
            err(
                "scenario",
                format!(
                    "unknown scenario '{scenario}'; use {}",
                    SCENARIOS.join(", ")
                ),
            )
        })?;
        let kind = preset.system;
        let system = kind.name();
        // The `[zonoreach]` keys the file and the overrides set (the plan's defaults depend on
        // them: `resolve_plan`).
        let mut set_keys: Vec<String> = Vec::new();
        let mut table =
            toml::Table::try_from(preset).map_err(|e| err("", format!("internal: {e}")))?;
        if let Some(text) = file {
            let t: toml::Table = text
                .parse()
                .map_err(|e: toml::de::Error| err("", format!("config file: {e}")))?;
            if let Some(toml::Value::String(s)) = t.get("system")
                && s != system
            {
                return Err(err(
                    "system",
                    format!(
                        "the file is for the system '{s}', but the scenario '{scenario}' runs \
                         '{system}': name a scenario of '{s}' or change the file's system"
                    ),
                ));
            }
            let mut t = t;
            if let Some(toml::Value::Table(z)) = t.get_mut("zonoreach") {
                refuse_moved(z)?;
                // `plan.preset = "paper" | "adaptive"` stands for the plan's four keys; the
                // file's own keys among them win.
                if let Some(toml::Value::Table(plan)) = z.get_mut("plan")
                    && let Some(v) = plan.remove("preset")
                {
                    for (k, v) in plan_keys(&v, kind)? {
                        let leaf = k.strip_prefix("plan.").unwrap_or(k);
                        if !plan.contains_key(leaf) {
                            plan.insert(leaf.to_owned(), v);
                        }
                    }
                }
                set_keys.extend(dotted_keys(z));
            }
            merge(&mut table, t);
        }
        for o in overrides {
            let (key, value) = o
                .split_once('=')
                .ok_or_else(|| err(o, "an override is key=value, e.g. zonoreach.k=60"))?;
            let key = key.trim();
            let value: toml::Value = parse_value(value.trim())
                .map_err(|m| err(key, format!("cannot read the value '{value}': {m}")))?;
            if let Some(k) = key.strip_prefix("zonoreach.")
                && let Some(new) = moved_to(k, value.is_table())
            {
                return Err(moved(k, new));
            }
            check_key(&table, key)?;
            if let Some(k) = key.strip_prefix("zonoreach.") {
                if k == "plan.preset" {
                    for (k, v) in plan_keys(&value, kind)? {
                        set_keys.push(k.to_owned());
                        set_path(&mut table, &format!("zonoreach.{k}"), v)?;
                    }
                    continue;
                }
                set_keys.push(k.to_owned());
            } else if key == "zonoreach" {
                if let toml::Value::Table(z) = &value {
                    refuse_moved(z)?;
                }
                set_keys.extend(ZonoReachSettings::PLAN_KEYS.map(str::to_owned));
            }
            set_path(&mut table, key, value)?;
        }
        crate::uncertainty::check_seed(&table).map_err(|m| err("plant.seed", m.to_string()))?;
        let mut config: Self = toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| in_words(&e.to_string()))?;
        config.resolve_plan(&set_keys);
        config.validate()?;
        Ok(config)
    }

    /// The scenario as a complete TOML file, every key with its value, headed by a comment: what
    /// [`ScenarioConfig::load`] reads back to this configuration.
    ///
    /// # Errors
    /// A [`ConfigError`] if TOML cannot write a value (a non-finite number).
    pub fn to_toml(&self) -> Result<String, ConfigError> {
        let body = toml::to_string(self).map_err(|e| err("", format!("to TOML: {e}")))?;
        Ok(format!(
            "# Scenario `{}`: every key with its value (the book's settings reference has each\n\
             # setting's default and limit). Read it back with --config FILE.\n\n{body}",
            self.system.name()
        ))
    }

    /// Where the adaptive plan does not apply (an identified model, the robust variant, a
    /// moving target), the plan's settings not set explicitly (`set_keys`) take Algorithm 1's
    /// values ([`ZonoReachSettings::with_paper_plan`]); explicit ones stay, for the validation
    /// to judge.
    fn resolve_plan(&mut self, set_keys: &[String]) {
        if self.zonoreach.adaptive_plan_applies() && self.target_path.is_none() {
            return;
        }
        let paper = self.zonoreach.with_paper_plan();
        let z = &mut self.zonoreach;
        let unset = |k: &str| !set_keys.iter().any(|s| s == k);
        if unset("plan.frt_model") {
            z.plan.frt_model = paper.plan.frt_model;
        }
        if unset("plan.frt_stretch") {
            z.plan.frt_stretch = paper.plan.frt_stretch;
        }
        if unset("plan.approach") {
            z.plan.approach = paper.plan.approach;
        }
        if unset("plan.target_metric") {
            z.plan.target_metric = paper.plan.target_metric;
        }
    }
}

/// Why the value of a `--set key=value` override could not be read.
#[derive(Debug, thiserror::Error)]
enum ValueError {
    /// The value is empty.
    #[error("empty value")]
    Empty,
    /// A number too large for an f64 (e.g. 1e400): give a finite number.
    #[error("{text} is out of the range of a 64-bit float (about 1.8e308); give a finite number")]
    OutOfRange {
        /// The value given.
        text: String,
    },
    /// Not a TOML value (nor a bare word).
    #[error(transparent)]
    Toml(#[from] toml::de::Error),
}

fn parse_value(text: &str) -> Result<toml::Value, ValueError> {
    // A bare word that is not a TOML literal is taken as a string (e.g. chattering=low-pass).
    let doc = format!("v = {text}");
    match doc.parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").ok_or(ValueError::Empty),
        // 1e400: a number, too large for an f64 (not a bare word).
        Err(_) if text.parse::<f64>().is_ok_and(f64::is_infinite) => Err(ValueError::OutOfRange {
            text: text.to_string(),
        }),
        Err(_)
            if !text.is_empty()
                && text
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_') =>
        {
            Ok(toml::Value::String(text.to_string()))
        }
        Err(e) => Err(ValueError::Toml(e)),
    }
}

fn merge(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// `zonoreach.plan.preset`: `"paper"`, Algorithm 1's plan ([`ZonoReachSettings::with_paper_plan`]), or
/// `"adaptive"`, the presets' ([`ZonoReachSettings::with_adaptive_plan`], ranked by time to go
/// on the Dubins car), as the four keys it stands for.
fn plan_keys(
    value: &toml::Value,
    system: SystemKind,
) -> Result<[(&'static str, toml::Value); 4], ConfigError> {
    let base = ScenarioConfig::paper_preset(system).zonoreach;
    let z = match value.as_str() {
        Some("paper") => base.with_paper_plan(),
        Some("adaptive") => base.with_adaptive_plan(
            ScenarioConfig::paper_preset(system)
                .model()
                .is_ok_and(|m| m.has_time_to_go()),
        ),
        _ => {
            return Err(err(
                "zonoreach.plan.preset",
                format!("'{value}' is not a plan; use \"paper\" or \"adaptive\""),
            ));
        }
    };
    let value = |v: Result<toml::Value, toml::ser::Error>| {
        v.map_err(|e| err("zonoreach.plan.preset", format!("internal: {e}")))
    };
    let [m, s, a, t] = ZonoReachSettings::PLAN_KEYS;
    Ok([
        (m, value(toml::Value::try_from(z.plan.frt_model))?),
        (s, value(toml::Value::try_from(z.plan.frt_stretch))?),
        (a, value(toml::Value::try_from(z.plan.approach))?),
        (t, value(toml::Value::try_from(z.plan.target_metric))?),
    ])
}

/// The keys below `zonoreach` a table gives, dotted one section deep (`k`, `plan.frt_model`).
fn dotted_keys(z: &toml::Table) -> Vec<String> {
    let mut keys = Vec::new();
    for (k, v) in z {
        match v {
            toml::Value::Table(section) => keys.extend(section.keys().map(|s| format!("{k}.{s}"))),
            _ => keys.push(k.clone()),
        }
    }
    keys
}

/// A deserialisation error of the merged configuration as a [`ConfigError`]: the field from
/// its path, the types in words rather than Rust's (`expected usize` is "expected a whole
/// number").
fn in_words(text: &str) -> ConfigError {
    let (message, field) = match text.split_once("\nin `") {
        Some((m, rest)) => (m, rest.split('`').next().unwrap_or_default()),
        None => (text.trim_end(), ""),
    };
    let mut m = float_respelled(message.trim());
    for (rust, words) in [
        ("expected usize", "expected a whole number (0 or more)"),
        ("expected u64", "expected a whole number (0 or more)"),
        ("expected u32", "expected a whole number (0 or more)"),
        ("expected u16", "expected a whole number (0 or more)"),
        ("expected f64", "expected a number"),
        ("expected a sequence", "expected a list, e.g. [0.5, 0.25]"),
        ("expected a boolean", "expected true or false"),
        ("expected a string", "expected a word in quotes"),
        ("invalid type: string", "got the text"),
        ("invalid type: integer", "got the number"),
        ("invalid type: floating point", "got the number"),
        ("invalid type: sequence", "got a list"),
        ("invalid type: boolean", "got"),
        ("invalid type: map", "got a table"),
        ("invalid value: integer", "got the number"),
    ] {
        m = m.replace(rust, words);
    }
    err(field, shortened(&m.replace('`', "")))
}

/// serde's message with the float of a type error ("floating point" and the number in
/// backquotes) spelled as `{:?}` does (`1e300`), not as serde's `{}` (301 digits).
fn float_respelled(m: &str) -> String {
    const FLOAT: &str = "floating point `";
    let Some(start) = m.find(FLOAT).map(|at| at + FLOAT.len()) else {
        return m.to_owned();
    };
    let Some(len) = m[start..].find('`') else {
        return m.to_owned();
    };
    match m[start..start + len].parse::<f64>() {
        Ok(v) => format!("{}{v:?}{}", &m[..start], &m[start + len..]),
        Err(_) => m.to_owned(),
    }
}

/// A message of at most [`MESSAGE_CHARS`] characters: a long value echoed in it (a 10 MB string
/// in a file) is cut, with the length said.
fn shortened(m: &str) -> String {
    let n = m.chars().count();
    if n <= MESSAGE_CHARS {
        return m.to_owned();
    }
    let head: String = m.chars().take(MESSAGE_CHARS - 60).collect();
    let tail: String = m.chars().skip(n - 40).collect();
    format!(
        "{head} ... ({} characters left out) ... {tail}",
        n - (MESSAGE_CHARS - 20)
    )
}

/// The longest message a configuration error gives.
const MESSAGE_CHARS: usize = 300;

/// A `--set` key that names nothing in the scenario (`table`, the preset with the file over it):
/// a [`ConfigError`] saying so, with the closest key there is. The optional `[target_path]` and
/// the preset pseudo-key `zonoreach.plan.preset` are not in the table and pass.
fn check_key(table: &toml::Table, key: &str) -> Result<(), ConfigError> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts[0] == "target_path" || key == "zonoreach.plan.preset" {
        return Ok(());
    }
    let mut t = table;
    for (i, part) in parts.iter().enumerate() {
        match t.get(*part) {
            Some(toml::Value::Table(inner)) if i + 1 < parts.len() => t = inner,
            // A value, or a whole section replaced (a non-table value with more parts is
            // `set_path`'s to refuse).
            Some(_) => return Ok(()),
            None => {
                let prefix: String = parts[..i].iter().map(|p| format!("{p}.")).collect();
                let hint = closest(t.keys(), part)
                    .map(|c| format!("; did you mean {prefix}{c}?"))
                    .unwrap_or_default();
                return Err(err(
                    key,
                    format!(
                        "--set names no setting{hint} (`zonoreach scenario <name>` prints every \
                         key of a scenario with its value)"
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// The candidate closest to `word` (Jaro-Winkler similarity above 0.8), as clap suggests.
fn closest<'a>(candidates: impl Iterator<Item = &'a String>, word: &str) -> Option<&'a str> {
    candidates
        .map(|c| (strsim::jaro_winkler(word, c), c))
        .filter(|(score, _)| *score > 0.8)
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, c)| c.as_str())
}

/// A [`ConfigError`] for a flat key of the `[zonoreach]` table that has a new key in a section.
fn refuse_moved(z: &toml::Table) -> Result<(), ConfigError> {
    for (k, v) in z {
        if let Some(new) = moved_to(k, v.is_table()) {
            return Err(moved(k, new));
        }
    }
    Ok(())
}

fn moved(old: &str, new: &str) -> ConfigError {
    err(
        &format!("zonoreach.{old}"),
        format!(
            "this key is now zonoreach.{new} (the [zonoreach] table has sections: plan, brt, \
             schedule, chattering, robust, identify; the settings reference lists every key)"
        ),
    )
}

fn set_path(table: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), ConfigError> {
    let mut parts: Vec<&str> = key.split('.').collect();
    let last = parts.pop().unwrap_or_default();
    let mut t = table;
    for p in parts {
        t = match t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
        {
            toml::Value::Table(inner) => inner,
            _ => return Err(err(key, format!("'{p}' is not a section"))),
        };
    }
    t.insert(last.to_string(), value);
    Ok(())
}
