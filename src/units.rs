//! Quantities with units at the edges (CLI, files): `92.3bar`, `9.23MPa`, `40mL`, `10kHz`.
//!
//! Everything inside the crate is SI (Pa, m^3, m, kg, s, Hz). These parsers turn a
//! user's text into SI once, at the boundary, and refuse anything they cannot read.

use std::fmt;

/// The physical dimension a quantity must have.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dimension {
    Pressure,
    Volume,
    Frequency,
    Length,
    Mass,
    Time,
    VolumeFlow,
    /// Dimensionless number (no unit accepted).
    Ratio,
}

impl Dimension {
    /// Units accepted for the dimension with their factor to SI.
    fn units(self) -> &'static [(&'static str, f64)] {
        match self {
            Dimension::Pressure => &[
                ("Pa", 1.0),
                ("kPa", 1e3),
                ("MPa", 1e6),
                ("GPa", 1e9),
                ("bar", 1e5),
                ("mbar", 1e2),
                ("psi", 6894.757293168361),
            ],
            Dimension::Volume => &[
                ("m3", 1.0),
                ("m^3", 1.0),
                ("L", 1e-3),
                ("l", 1e-3),
                ("mL", 1e-6),
                ("ml", 1e-6),
                ("cc", 1e-6),
                ("cm3", 1e-6),
                ("cm^3", 1e-6),
            ],
            Dimension::Frequency => &[("Hz", 1.0), ("kHz", 1e3), ("MHz", 1e6)],
            Dimension::Length => &[("m", 1.0), ("cm", 1e-2), ("mm", 1e-3), ("um", 1e-6)],
            Dimension::Mass => &[("kg", 1.0), ("g", 1e-3)],
            Dimension::Time => &[("s", 1.0), ("ms", 1e-3), ("us", 1e-6)],
            Dimension::VolumeFlow => &[
                ("m3/s", 1.0),
                ("m^3/s", 1.0),
                ("L/min", 1e-3 / 60.0),
                ("l/min", 1e-3 / 60.0),
                ("L/s", 1e-3),
                ("mL/s", 1e-6),
            ],
            Dimension::Ratio => &[],
        }
    }

    fn si_name(self) -> &'static str {
        match self {
            Dimension::Pressure => "Pa",
            Dimension::Volume => "m^3",
            Dimension::Frequency => "Hz",
            Dimension::Length => "m",
            Dimension::Mass => "kg",
            Dimension::Time => "s",
            Dimension::VolumeFlow => "m^3/s",
            Dimension::Ratio => "(no unit)",
        }
    }
}

/// Why a quantity could not be read.
#[derive(Debug, Clone, PartialEq)]
pub struct UnitError(pub String);

impl fmt::Display for UnitError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UnitError {}

/// Parses `text` as a finite number with an optional unit of `dim` and returns it in SI.
/// A bare number is taken as SI already.
pub fn parse_quantity(text: &str, dim: Dimension) -> Result<f64, UnitError> {
    let s = text.trim();
    if s.is_empty() {
        return Err(UnitError("empty value".into()));
    }
    // Split at the first character that cannot belong to a float literal.
    let split = number_prefix_len(s);
    let (num, unit) = s.split_at(split);
    let unit = unit.trim();
    let value: f64 = num.parse().map_err(|_| {
        UnitError(format!(
            "'{text}' is not a number with an optional unit ({})",
            accepted(dim)
        ))
    })?;
    if !value.is_finite() {
        return Err(UnitError(format!("'{text}' is not a finite number")));
    }
    if unit.is_empty() {
        return Ok(value);
    }
    dim.units()
        .iter()
        .find(|(name, _)| *name == unit)
        .map(|(_, factor)| value * factor)
        .ok_or_else(|| {
            UnitError(format!(
                "unknown unit '{unit}' in '{text}' (expected {})",
                accepted(dim)
            ))
        })
}

fn accepted(dim: Dimension) -> String {
    let names: Vec<&str> = dim.units().iter().map(|(n, _)| *n).collect();
    if names.is_empty() {
        "a plain number".to_string()
    } else {
        format!("{} or a bare number in {}", names.join(", "), dim.si_name())
    }
}

/// Length of the leading float literal (digits, sign, point, exponent).
fn number_prefix_len(s: &str) -> usize {
    let b = s.as_bytes();
    let mut i = 0;
    if i < b.len() && (b[i] == b'+' || b[i] == b'-') {
        i += 1;
    }
    while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'.') {
        i += 1;
    }
    // Exponent only if followed by digits (so "1e5" is a number but "1ebar" is not).
    if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
        let mut j = i + 1;
        if j < b.len() && (b[j] == b'+' || b[j] == b'-') {
            j += 1;
        }
        if j < b.len() && b[j].is_ascii_digit() {
            while j < b.len() && b[j].is_ascii_digit() {
                j += 1;
            }
            i = j;
        }
    }
    // Words such as "nan"/"inf" have no digits: let f64::from_str judge the whole string.
    if i == 0 || (i == 1 && !b[0].is_ascii_digit()) {
        return s.len();
    }
    i
}

/// Parses a `start:stop:step` range of quantities (all in `dim`), inclusive of `stop`
/// when it falls on the grid.
pub fn parse_range(text: &str, dim: Dimension) -> Result<Vec<f64>, UnitError> {
    let parts: Vec<&str> = text.split(':').collect();
    if parts.len() != 3 {
        return Err(UnitError(format!(
            "'{text}' is not a range start:stop:step (e.g. 10bar:200bar:1bar)"
        )));
    }
    let start = parse_quantity(parts[0], dim)?;
    let stop = parse_quantity(parts[1], dim)?;
    let step = parse_quantity(parts[2], dim)?;
    if step <= 0.0 || stop < start {
        return Err(UnitError(format!(
            "range '{text}' needs step > 0 and stop >= start"
        )));
    }
    let n = ((stop - start) / step + 1e-9).floor() as usize + 1;
    if n > 1_000_000 {
        return Err(UnitError(format!(
            "range '{text}' has more than 1e6 points"
        )));
    }
    Ok((0..n).map(|k| start + k as f64 * step).collect())
}

/// Parses a comma-separated list of quantities.
pub fn parse_list(text: &str, dim: Dimension) -> Result<Vec<f64>, UnitError> {
    text.split(',').map(|p| parse_quantity(p, dim)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accuracy::close;

    /// `text` read as a `dim` is `want` to rounding.
    fn reads_as(text: &str, dim: Dimension, want: f64) {
        close(text, parse_quantity(text, dim).unwrap(), want, 1e-15);
    }

    #[test]
    fn pressures() {
        reads_as("92.3bar", Dimension::Pressure, 9.23e6);
        reads_as("9.23MPa", Dimension::Pressure, 9.23e6);
        assert_eq!(
            parse_quantity("9.23e6", Dimension::Pressure).unwrap(),
            9.23e6
        );
        assert_eq!(
            parse_quantity(" 210 bar ", Dimension::Pressure).unwrap(),
            2.1e7
        );
    }

    #[test]
    fn volumes_and_rates() {
        reads_as("40mL", Dimension::Volume, 4e-5);
        reads_as("0.04L", Dimension::Volume, 4e-5);
        assert_eq!(parse_quantity("4e-5", Dimension::Volume).unwrap(), 4e-5);
        assert_eq!(parse_quantity("10kHz", Dimension::Frequency).unwrap(), 1e4);
        reads_as("30L/min", Dimension::VolumeFlow, 5e-4);
    }

    #[test]
    fn refusals() {
        assert!(parse_quantity("92.3furlong", Dimension::Pressure).is_err());
        assert!(parse_quantity("NaN", Dimension::Pressure).is_err());
        assert!(parse_quantity("inf", Dimension::Pressure).is_err());
        assert!(parse_quantity("", Dimension::Pressure).is_err());
        assert!(parse_quantity("bar", Dimension::Pressure).is_err());
        assert!(parse_quantity("40mL", Dimension::Pressure).is_err());
    }

    #[test]
    fn ranges() {
        let r = parse_range("10bar:200bar:1bar", Dimension::Pressure).unwrap();
        assert_eq!(r.len(), 191);
        close("the range's last point", r[190], 2e7, 1e-15);
        assert!(parse_range("10bar:5bar:1bar", Dimension::Pressure).is_err());
        let l = parse_list("10mL,20mL,40mL,80mL", Dimension::Volume).unwrap();
        assert_eq!(l.len(), 4);
    }
}
