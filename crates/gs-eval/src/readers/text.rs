//! Shared helpers for whitespace/comma separated numeric text files.

use crate::{EvalError, Result};
use std::path::Path;

/// Reads a whole text file.
pub fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| EvalError::io(path, e))
}

/// Writes a whole text file.
pub fn write_text(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).map_err(|e| EvalError::io(path, e))
}

/// The data lines of `text`: (1-based line number, fields split on commas and whitespace),
/// skipping blank lines and lines starting with '#'.
pub fn data_lines(text: &str) -> impl Iterator<Item = (usize, Vec<&str>)> {
    text.lines().enumerate().filter_map(|(i, line)| {
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            return None;
        }
        let fields = t
            .split(|c: char| c == ',' || c.is_whitespace())
            .filter(|f| !f.is_empty())
            .collect();
        Some((i + 1, fields))
    })
}

/// Parses every field as f64, requiring at least `min` fields; errors name `path` and `line`.
pub fn numbers(fields: &[&str], min: usize, path: &Path, line: usize) -> Result<Vec<f64>> {
    if fields.len() < min {
        return Err(EvalError::parse(
            path,
            line,
            format!("expected at least {min} fields, found {}", fields.len()),
        ));
    }
    fields
        .iter()
        .map(|f| {
            f.parse::<f64>()
                .map_err(|_| EvalError::parse(path, line, format!("not a number: {f:?}")))
        })
        .collect()
}

/// An integral value (frame number, id) given as a number; errors when it is not integral.
pub fn integral(v: f64, what: &str, path: &Path, line: usize) -> Result<i64> {
    if v.is_finite() && v.fract() == 0.0 && v.abs() < 9.0e15 {
        Ok(v as i64)
    } else {
        Err(EvalError::parse(
            path,
            line,
            format!("{what} is not an integer: {v}"),
        ))
    }
}
