//! Calibration-law files (TOML): the 32 coefficients with their provenance.

use std::path::Path;

use dem_calib::CalibrationLaw;

use crate::ExpError;
use crate::config::Source;
use crate::store::write_atomic;

/// Writes a law, atomically, with a header saying what it is.
pub fn write(path: &Path, law: &CalibrationLaw) -> Result<(), ExpError> {
    let body = toml::to_string_pretty(law).map_err(|e| ExpError::TomlWrite {
        path: path.to_path_buf(),
        source: e,
    })?;
    let text = format!(
        "# dem calibration law: nu_M = f1(r_m), E_M = E_m f2(r_m) (seed paper eqs. 2-5).\n\
         # g1 rows are a1, b1, c1, d1 as [A, B, C, D] of A + B tanh(C (cn - 7) + D);\n\
         # g2 rows are a2, b2, c2, d2 as [A, B, C, D] of A + B cn + C cn^2 + D cn^3.\n\
         # Valid only for the protocol and cn definition recorded in [provenance].\n\n{body}"
    );
    write_atomic(path, text.as_bytes())
}

/// Reads a law file and checks that it can be used: a number that is not finite is
/// refused with its line and key (TOML spells them `nan` and `inf`, and a law with one gives
/// NaN beams without any error of its own), then the law as a whole
/// ([`CalibrationLaw::check`]: ordered ranges, a positive stiffness growing with r_m).
pub fn read(path: &Path) -> Result<CalibrationLaw, ExpError> {
    // A file that is there but is not text is a damaged law, not a missing one.
    let source = Source::read(path).map_err(|e| match e {
        ExpError::Io { path, source } if source.kind() != std::io::ErrorKind::InvalidData => {
            ExpError::NoLaw { path, source }
        }
        other => other,
    })?;
    let law: CalibrationLaw = source.parse()?;
    let table: toml::Table = source.parse()?;
    if let Some((key, value)) = first_non_finite(&toml::Value::Table(table), &mut vec![]) {
        return Err(source.invalid(&key, crate::Problem::NotFinite { value }));
    }
    match law.check() {
        Ok(()) => Ok(law),
        Err(dem_calib::CalibError::Law(defect)) => Err(ExpError::UnusableLaw {
            path: path.to_path_buf(),
            defect,
        }),
        Err(other) => Err(other.into()),
    }
}

/// The dotted key and value of the first number of `value` that is not finite.
fn first_non_finite(value: &toml::Value, key: &mut Vec<String>) -> Option<(String, f64)> {
    let mut within = |k: String, v: &toml::Value| {
        key.push(k);
        let found = first_non_finite(v, key);
        key.pop();
        found
    };
    match value {
        toml::Value::Float(x) if !x.is_finite() => Some((key.join("."), *x)),
        toml::Value::Array(items) => items
            .iter()
            .enumerate()
            .find_map(|(k, v)| within(k.to_string(), v)),
        toml::Value::Table(t) => t.iter().find_map(|(k, v)| within(k.clone(), v)),
        _ => None,
    }
}
