//! The JSON Schema of `summary.json` ([`Summary`], derived by schemars from the serde types and
//! their doc comments) and the book's reference page generated from it, so that neither can
//! drift from what the tools write.

use crate::report::Summary;
use core::fmt::Write as _;
use serde_json::{Map, Value};

/// The JSON Schema (draft 2020-12) of [`Summary`].
///
/// # Panics
/// Never: a schemars schema is always JSON.
#[must_use]
pub fn summary_schema() -> Value {
    // A schema is a JSON value by construction.
    #[allow(clippy::expect_used)]
    serde_json::to_value(schemars::schema_for!(Summary)).expect("a schema is JSON")
}

/// The schema as the checked-in file holds it: pretty JSON and a final newline.
#[must_use]
pub fn summary_schema_text() -> String {
    let mut s = serde_json::to_string_pretty(&summary_schema()).unwrap_or_default();
    s.push('\n');
    s
}

const HEADER: &str = "# summary.json reference

<!-- Generated from the summary's Rust types (schemars); do not edit:
     `ZONOREACH_BLESS=1 cargo test -p zonoreach-cli --test summary_schema` rewrites it and
     `summary.schema.json`. -->

Every key of `summary.json` (written by `simulate` and `run`; `compare.json` holds one per
policy under `runs`), in alphabetical order. Every key is present in every outcome,
null where it does not apply (`time_to_reach_s` when the target was not reached, `run` for a
run in one process). A key `a.b` is `b` inside the object `a`; `a[].b` is `b` in each element
of the list `a`. The machine-readable form is the JSON Schema
[`summary.schema.json`](summary.schema.json) (draft 2020-12), checked in CI against what the
tools write. `schema_version` is raised whenever a key is renamed, removed or changes meaning.
A type used in many places (`Percentiles`) is described once, under the table.

| key | type | what it is |
|---|---|---|
";

/// The reference page: one row per key (nested objects flattened to dotted paths).
#[must_use]
pub fn summary_reference(schema: &Value) -> String {
    let mut out = String::from(HEADER);
    let empty = Map::new();
    let defs = schema
        .get("$defs")
        .and_then(Value::as_object)
        .unwrap_or(&empty);
    let mut shared: Vec<&str> = defs
        .keys()
        .map(String::as_str)
        .filter(|name| refs_to(schema, name) >= SHARED_USES)
        .collect();
    shared.sort_unstable();
    let w = Walk {
        defs,
        shared: &shared,
    };
    w.rows(&mut out, "", schema, 0);
    for name in &shared {
        if let Some(def) = defs.get(*name) {
            let _ = write!(
                out,
                "\n## `{name}`\n\n{}\n\n| key | type | what it is |\n|---|---|---|\n",
                cell(def)
            );
            w.rows(&mut out, "", def, 0);
        }
    }
    out
}

/// A type referred to this often is described once, under the table.
const SHARED_USES: usize = 3;

/// How many `$ref`s in `v` name the definition `name`.
fn refs_to(v: &Value, name: &str) -> usize {
    match v {
        Value::Object(m) => m
            .iter()
            .map(|(k, x)| match (k.as_str(), x) {
                ("$ref", Value::String(r)) => usize::from(r == &format!("#/$defs/{name}")),
                _ => refs_to(x, name),
            })
            .sum(),
        Value::Array(a) => a.iter().map(|x| refs_to(x, name)).sum(),
        _ => 0,
    }
}

/// The name of the shared definition `s` (or its non-null alternative) refers to.
fn shared_ref<'a>(s: &Value, shared: &[&'a str]) -> Option<&'a str> {
    let direct = s.get("$ref").and_then(Value::as_str);
    let alt = ["anyOf", "oneOf"].iter().find_map(|k| {
        s.get(*k)?
            .as_array()?
            .iter()
            .find_map(|a| a.get("$ref").and_then(Value::as_str))
    });
    let name = direct.or(alt)?.strip_prefix("#/$defs/")?;
    shared.iter().copied().find(|n| *n == name)
}

/// Follows a `$ref` into `$defs`.
fn resolve<'a>(s: &'a Value, defs: &'a Map<String, Value>) -> &'a Value {
    match s.get("$ref").and_then(Value::as_str) {
        Some(r) => r
            .strip_prefix("#/$defs/")
            .and_then(|name| defs.get(name))
            .unwrap_or(s),
        None => s,
    }
}

/// The schema without its `null` alternative (an `Option`), and whether it had one.
fn non_null<'a>(s: &'a Value, defs: &'a Map<String, Value>) -> (&'a Value, bool) {
    let s = resolve(s, defs);
    for key in ["anyOf", "oneOf"] {
        if let Some(alts) = s.get(key).and_then(Value::as_array) {
            let rest: Vec<&Value> = alts
                .iter()
                .filter(|a| a.get("type").and_then(Value::as_str) != Some("null"))
                .collect();
            if rest.len() == 1 && alts.len() == 2 {
                return (resolve(rest[0], defs), true);
            }
        }
    }
    (s, false)
}

/// The type in words: `number`, `integer or null`, `"reached" | "unreachable"`, `object`, ...
fn type_words(s: &Value, nullable: bool) -> String {
    let mut t = if let Some(alts) = s.get("oneOf").and_then(Value::as_array) {
        let names: Vec<String> = alts
            .iter()
            .filter_map(|a| {
                a.get("const")
                    .or_else(|| a.get("enum").and_then(|e| e.get(0)))
            })
            .map(|c| format!("`{c}`"))
            .collect();
        if names.is_empty() {
            "one of several".to_string()
        } else {
            names.join(" \\| ")
        }
    } else if let Some(e) = s.get("enum").and_then(Value::as_array) {
        e.iter()
            .map(|c| format!("`{c}`"))
            .collect::<Vec<_>>()
            .join(" \\| ")
    } else {
        match s.get("type") {
            Some(Value::String(t)) => t.clone(),
            Some(Value::Array(ts)) => {
                let names: Vec<&str> = ts.iter().filter_map(Value::as_str).collect();
                names.join(" or ")
            }
            _ => "any".to_string(),
        }
    };
    if nullable && !t.ends_with("null") {
        t.push_str(" or null");
    }
    t
}

/// One line of a doc comment's text for a table cell.
fn cell(s: &Value) -> String {
    s.get("description")
        .and_then(Value::as_str)
        .unwrap_or("")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
        .replace('|', "\\|")
}

/// The schema's definitions, and those described once under the table.
struct Walk<'a> {
    defs: &'a Map<String, Value>,
    shared: &'a [&'a str],
}

impl Walk<'_> {
    /// Writes the rows of an object's properties, and of the objects inside them.
    fn rows(&self, out: &mut String, prefix: &str, s: &Value, depth: usize) {
        let Some(props) = s.get("properties").and_then(Value::as_object) else {
            return;
        };
        for (name, raw) in props {
            let path = format!("{prefix}{name}");
            let (prop, nullable) = non_null(raw, self.defs);
            // The description sits on the property (a field's doc) or else on its type.
            let doc = if raw.get("description").is_some() {
                raw
            } else {
                prop
            };
            if let Some(def) = shared_ref(raw, self.shared) {
                let null = if nullable { " or null" } else { "" };
                let anchor = def.to_lowercase();
                let _ = writeln!(
                    out,
                    "| `{path}` | [`{def}`](#{anchor}){null} | {} |",
                    cell(doc)
                );
                continue;
            }
            let is_array = prop.get("type").and_then(Value::as_str) == Some("array");
            let _ = writeln!(
                out,
                "| `{path}` | {} | {} |",
                type_words(prop, nullable),
                cell(doc)
            );
            if depth >= 6 {
                continue;
            }
            if is_array {
                if let Some(items) = prop.get("items") {
                    let (item, _) = non_null(items, self.defs);
                    self.rows(out, &format!("{path}[]."), item, depth + 1);
                }
            } else {
                self.rows(out, &format!("{path}."), prop, depth + 1);
            }
        }
    }
}
