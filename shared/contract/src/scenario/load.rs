//! Loading: the preset, then a TOML file merged over it, then `--set key=value` overrides
//! (dotted keys, TOML values; `zonoreach.plan` stands for the plan's keys), then the
//! validation.

use zonoreach_core::policy::ZonoReachSettings;

use super::config::err;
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
                    format!("the file is for '{s}' but the scenario '{scenario}' is '{system}'"),
                ));
            }
            let mut t = t;
            if let Some(toml::Value::Table(z)) = t.get_mut("zonoreach") {
                // `plan = "paper" | "adaptive"` stands for the plan's four keys; the file's own
                // keys among them win.
                if let Some(v) = z.remove("plan") {
                    for (k, v) in plan_keys(&v, kind)? {
                        if !z.contains_key(k) {
                            z.insert(k.to_owned(), v);
                        }
                    }
                }
                set_keys.extend(z.keys().cloned());
            }
            merge(&mut table, t);
        }
        for o in overrides {
            let (key, value) = o
                .split_once('=')
                .ok_or_else(|| err(o, "an override is key=value, e.g. zonoreach.k=60"))?;
            let key = key.trim();
            if let Some(k) = key.strip_prefix("zonoreach.") {
                set_keys.push(k.to_owned());
            } else if key == "zonoreach" {
                set_keys.extend(ZonoReachSettings::PLAN_KEYS.map(str::to_owned));
            }
            let value: toml::Value = parse_value(value.trim())
                .map_err(|m| err(key, format!("cannot read the value '{value}': {m}")))?;
            if key == "zonoreach.plan" {
                for (k, v) in plan_keys(&value, kind)? {
                    set_keys.push(k.to_owned());
                    set_path(&mut table, &format!("zonoreach.{k}"), v)?;
                }
                continue;
            }
            set_path(&mut table, key, value)?;
        }
        crate::uncertainty::check_seed(&table).map_err(|m| err("plant.seed", m.to_string()))?;
        let mut config: Self = toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| err("", format!("configuration: {e}")))?;
        config.resolve_plan(&set_keys);
        config.validate()?;
        Ok(config)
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
        if unset("frt_model") {
            z.frt_model = paper.frt_model;
        }
        if unset("frt_stretch") {
            z.frt_stretch = paper.frt_stretch;
        }
        if unset("approach") {
            z.approach = paper.approach;
        }
        if unset("target_metric") {
            z.target_metric = paper.target_metric;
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

/// `zonoreach.plan`: `"paper"`, Algorithm 1's plan ([`ZonoReachSettings::with_paper_plan`]), or
/// `"adaptive"`, the presets' ([`ZonoReachSettings::with_adaptive_plan`], ranked by time to go
/// on the Dubins car), as the four keys it stands for.
fn plan_keys(
    value: &toml::Value,
    system: SystemKind,
) -> Result<[(&'static str, toml::Value); 4], ConfigError> {
    let base = ScenarioConfig::paper_preset(system).zonoreach;
    let z = match value.as_str() {
        Some("paper") => base.with_paper_plan(),
        Some("adaptive") => base.with_adaptive_plan(system == SystemKind::Dubins),
        _ => {
            return Err(err(
                "zonoreach.plan",
                format!("'{value}' is not a plan; use \"paper\" or \"adaptive\""),
            ));
        }
    };
    let value = |v: Result<toml::Value, toml::ser::Error>| {
        v.map_err(|e| err("zonoreach.plan", format!("internal: {e}")))
    };
    Ok([
        ("frt_model", value(toml::Value::try_from(z.frt_model))?),
        ("frt_stretch", value(toml::Value::try_from(z.frt_stretch))?),
        ("approach", value(toml::Value::try_from(z.approach))?),
        (
            "target_metric",
            value(toml::Value::try_from(z.target_metric))?,
        ),
    ])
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
