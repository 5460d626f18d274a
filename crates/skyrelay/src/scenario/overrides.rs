//! `--set KEY=VALUE`: a scenario value replaced without editing the file
//! (docs/studies.md).
//!
//! `KEY` is the dotted path of the value in the file's TOML layout
//! (`router.coverage_radius`, `sensors.beta`, `scenario.duration`; a
//! number picks one table of an array, `sensor.0.pose`), `VALUE` a TOML
//! value (`1.2`, `[0.3, 0.12, 0.1]`, `"rk4"`; a bare word such as `rk4`
//! is read as a string). Overrides are applied to the parsed document
//! before it is read, so they are checked exactly like the file's own
//! values; a value that is wrong is reported with the override that gave
//! it rather than a line of the file.

use std::fmt;
use std::str::FromStr;
use toml::Spanned;
use toml::de::{DeArray, DeString, DeTable, DeValue};

/// One `KEY=VALUE`.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Override {
    key: Vec<String>,
    /// The value as TOML text (a bare word quoted).
    value: String,
}

/// Why `KEY=VALUE` is not an override.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("--set {text}: {message}")]
pub struct OverrideError {
    /// The argument as given.
    pub text: String,
    /// What is wrong and what was expected.
    pub message: String,
}

impl Override {
    /// An override of the value at dotted `key` by the TOML text `value`.
    pub fn new(key: &str, value: &str) -> Result<Override, OverrideError> {
        format!("{key}={value}").parse()
    }

    /// The dotted key.
    pub fn key(&self) -> String {
        self.key.join(".")
    }

    /// The value, as TOML text.
    pub fn value(&self) -> &str {
        &self.value
    }
}

impl fmt::Display for Override {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}={}", self.key(), self.value)
    }
}

/// A key segment: a bare TOML key (letters, digits, `_`, `-`).
fn bare_key(segment: &str) -> bool {
    !segment.is_empty() && segment.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

impl FromStr for Override {
    type Err = OverrideError;

    fn from_str(text: &str) -> Result<Override, OverrideError> {
        let fail = |message: String| OverrideError { text: text.to_string(), message };
        let Some((key, value)) = text.split_once('=') else {
            return Err(fail("expected KEY=VALUE, e.g. router.coverage_radius=1.2".into()));
        };
        let (key, value) = (key.trim(), value.trim());
        let segments: Vec<String> = key.split('.').map(str::to_string).collect();
        if let Some(bad) = segments.iter().find(|s| !bare_key(s)) {
            return Err(fail(format!(
                "key segment {bad:?} is not a TOML key, expected dotted names such as sensors.beta"
            )));
        }
        if value.is_empty() {
            return Err(fail("the value is empty, expected a TOML value such as 1.2, [1, 2] or \"rk4\"".into()));
        }
        let value = match DeValue::parse(value) {
            Ok(_) => value.to_string(),
            // A bare word (`rk4`, `policies/a.json`) stands for a string.
            Err(_) if value.chars().all(|c| c.is_ascii_alphanumeric() || "_-./:+".contains(c)) => {
                toml::Value::String(value.to_string()).to_string()
            }
            Err(e) => {
                return Err(fail(format!(
                    "the value is not TOML ({}), expected e.g. 1.2, [1, 2] or \"text\"",
                    e.message().trim()
                )));
            }
        };
        Ok(Override { key: segments, value })
    }
}

/// The scenario text with the overrides' values appended, one per line,
/// and where each value lies in it: the span that errors about it point
/// into.
pub(super) fn appended(text: &str, overrides: &[Override]) -> (String, Vec<std::ops::Range<usize>>) {
    let mut combined = String::with_capacity(text.len() + 64 * overrides.len());
    combined.push_str(text);
    combined.push('\n');
    let spans = overrides
        .iter()
        .map(|o| {
            let start = combined.len();
            combined.push_str(&o.value);
            let end = combined.len();
            combined.push('\n');
            start..end
        })
        .collect();
    (combined, spans)
}

/// Why an override cannot be placed in the document.
pub(super) struct Misplaced(pub String);

/// Places each override's value (parsed from `combined` at `spans`) at
/// its key in `document`, creating tables that do not exist; the new keys
/// carry the value's span.
pub(super) fn apply<'i>(
    document: &mut DeTable<'i>,
    combined: &'i str,
    overrides: &[Override],
    spans: &[std::ops::Range<usize>],
) -> Result<(), (usize, Misplaced)> {
    for (i, (o, span)) in overrides.iter().zip(spans).enumerate() {
        let value = DeValue::parse(&combined[span.clone()])
            .map_err(|e| (i, Misplaced(format!("the value is not TOML: {}", e.message().trim()))))?;
        let value = shifted(value, span.start);
        place(document, &o.key, value, span).map_err(|m| (i, m))?;
    }
    Ok(())
}

fn place<'i>(
    table: &mut DeTable<'i>,
    key: &[String],
    value: Spanned<DeValue<'i>>,
    span: &std::ops::Range<usize>,
) -> Result<(), Misplaced> {
    let (first, rest) = key.split_first().expect("keys have a segment");
    let name = Spanned::new(span.clone(), DeString::Owned(first.clone()));
    if rest.is_empty() {
        match table.get_mut(first.as_str()) {
            Some(slot) => *slot = value,
            None => {
                table.insert(name, value);
            }
        }
        return Ok(());
    }
    let slot = table.entry(name).or_insert_with(|| Spanned::new(span.clone(), DeValue::Table(DeTable::new())));
    descend(slot.get_mut(), first, rest, value, span)
}

fn descend<'i>(
    node: &mut DeValue<'i>,
    at: &str,
    rest: &[String],
    value: Spanned<DeValue<'i>>,
    span: &std::ops::Range<usize>,
) -> Result<(), Misplaced> {
    match node {
        DeValue::Table(t) => place(t, rest, value, span),
        DeValue::Array(items) => {
            let (index, after) = rest.split_first().expect("rest is not empty");
            let len = items.len();
            let i = index.parse::<usize>().map_err(|_| {
                Misplaced(format!("`{at}` is an array, expected an index in 0..{len} after it, not `{index}`"))
            })?;
            let item = items.get_mut(i).ok_or_else(|| {
                Misplaced(format!("`{at}` has {len} entries, expected an index in 0..{len}, got {i}"))
            })?;
            if after.is_empty() {
                *item = value;
                return Ok(());
            }
            descend(item.get_mut(), &format!("{at}.{i}"), after, value, span)
        }
        other => Err(Misplaced(format!("`{at}` is a {}, not a table with keys below it", other.type_str()))),
    }
}

/// `value` with every span moved `by` bytes later.
fn shifted(value: Spanned<DeValue<'_>>, by: usize) -> Spanned<DeValue<'_>> {
    let span = value.span();
    let inner = match value.into_inner() {
        DeValue::Array(items) => {
            let mut moved = DeArray::new();
            for item in items.iter() {
                moved.push(shifted(item.clone(), by));
            }
            DeValue::Array(moved)
        }
        DeValue::Table(table) => {
            let mut moved = DeTable::new();
            for (k, v) in table.iter() {
                let ks = k.span();
                moved.insert(Spanned::new(ks.start + by..ks.end + by, k.get_ref().clone()), shifted(v.clone(), by));
            }
            DeValue::Table(moved)
        }
        other => other,
    };
    Spanned::new(span.start + by..span.end + by, inner)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arguments_parse() {
        let o: Override = "router.coverage_radius=1.2".parse().unwrap();
        assert_eq!((o.key().as_str(), o.value()), ("router.coverage_radius", "1.2"));
        let o: Override = "sensors.beta = [0.3,0.12,0.1]".parse().unwrap();
        assert_eq!(o.to_string(), "sensors.beta=[0.3,0.12,0.1]");
        let o: Override = "integrator.method=rk4".parse().unwrap();
        assert_eq!(o.value(), "\"rk4\"");
        let o: Override = "router.lspi.policy=policies/a.json".parse().unwrap();
        assert_eq!(o.value(), "\"policies/a.json\"");
        for bad in ["router.coverage_radius", "=1", "a..b=1", "a=", "a b=1", "a=[1,", "a=\"x"] {
            assert!(bad.parse::<Override>().is_err(), "{bad}");
        }
        let e = "a=[1,".parse::<Override>().unwrap_err();
        assert!(e.to_string().starts_with("--set a=[1,: the value is not TOML"), "{e}");
    }
}
