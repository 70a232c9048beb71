//! Validation check records (the JSON objects printed by `jamflow validate SUITE --json`).

use serde::Serialize;
use serde_json::Value;

/// One validation check. `pass` is decided by the code that measured it; for numeric
/// `expected`/`measured`/`tolerance`, [`Check::numeric`] sets `pass = |measured − expected| ≤ tolerance`.
#[derive(Debug, Clone, Serialize)]
pub struct Check {
    pub id: String,
    pub quantity: String,
    pub expected: Value,
    pub measured: Value,
    pub tolerance: Value,
    pub pass: bool,
    /// Free-text detail (units, parameters, what was run).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

impl Check {
    /// A numeric check with an absolute tolerance: pass iff |measured − expected| ≤ tolerance
    /// (and measured is finite).
    pub fn numeric(id: &str, quantity: &str, expected: f64, measured: f64, tolerance: f64) -> Self {
        let pass = measured.is_finite() && (measured - expected).abs() <= tolerance;
        Check {
            id: id.to_string(),
            quantity: quantity.to_string(),
            expected: num(expected),
            measured: num(measured),
            tolerance: num(tolerance),
            pass,
            note: None,
        }
    }

    /// A check whose measured value must not exceed a bound: expected = 0, tolerance = bound,
    /// so the numeric rule |measured − 0| ≤ bound still holds literally.
    pub fn at_most(id: &str, quantity: &str, measured: f64, bound: f64) -> Self {
        Self::numeric(id, quantity, 0.0, measured, bound)
    }

    /// A check with a non-numeric outcome (for example "bit-identical").
    pub fn boolean(id: &str, quantity: &str, expected: Value, measured: Value, pass: bool) -> Self {
        Check {
            id: id.to_string(),
            quantity: quantity.to_string(),
            expected,
            measured,
            tolerance: Value::Null,
            pass,
            note: None,
        }
    }

    pub fn with_note(mut self, note: impl Into<String>) -> Self {
        self.note = Some(note.into());
        self
    }

    /// A check that could not be carried out (error while running it): reported as failed.
    pub fn failed(id: &str, quantity: &str, why: impl Into<String>) -> Self {
        Check {
            id: id.to_string(),
            quantity: quantity.to_string(),
            expected: Value::Null,
            measured: Value::Null,
            tolerance: Value::Null,
            pass: false,
            note: Some(why.into()),
        }
    }
}

fn num(x: f64) -> Value {
    serde_json::Number::from_f64(x)
        .map(Value::Number)
        .unwrap_or_else(|| Value::String(format!("{x}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numeric_check_passes_only_inside_tolerance() {
        assert!(Check::numeric("a", "q", 1.0, 1.05, 0.1).pass);
        assert!(!Check::numeric("a", "q", 1.0, 1.2, 0.1).pass);
        assert!(!Check::numeric("a", "q", 1.0, f64::NAN, 0.1).pass);
    }
}
