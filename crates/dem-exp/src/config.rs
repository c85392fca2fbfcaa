//! Experiment files: TOML in, validated values in SI units out.
//!
//! Unknown keys and wrong types are rejected by serde with toml's own message, which names
//! the line, the column and the key; physical nonsense (a negative modulus, ν ≥ 0.5, …) is
//! caught after parsing and reported with the line of the offending key, found again in the
//! document's spans. Units are in the key names (`young_modulus_gpa`, `temperature_c`) and
//! are converted here, once.

use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::{Allowed, ExpError, Problem};

pub use crate::protocol::{Axis, Protocol, TestConfig};

/// An experiment file's text and where it came from, for error messages.
#[derive(Clone, Debug)]
pub struct Source {
    /// The file.
    pub path: PathBuf,
    /// Its text.
    pub text: String,
}

impl Source {
    /// Reads a file.
    pub fn read(path: &Path) -> Result<Self, ExpError> {
        let text = std::fs::read_to_string(path).map_err(|e| ExpError::io(path, e))?;
        Ok(Self {
            path: path.to_path_buf(),
            text,
        })
    }

    /// Deserialises the whole document as `T`.
    pub fn parse<T: DeserializeOwned>(&self) -> Result<T, ExpError> {
        toml::from_str(&self.text).map_err(|e| self.parse_error(&e))
    }

    /// Deserialises the document without its `kind` key, which chose `T` (the schemas of
    /// the kinds do not repeat it). The document is deserialised from its parsed table, not
    /// from a buffered copy, so that every error keeps its line.
    pub fn parse_body<T: DeserializeOwned>(&self) -> Result<T, ExpError> {
        let mut doc = toml::de::DeTable::parse(&self.text).map_err(|e| self.parse_error(&e))?;
        doc.get_mut().remove("kind");
        T::deserialize(toml::Deserializer::from(doc)).map_err(|e| self.parse_error(&e))
    }

    /// [`ExpError::Parse`] from toml's error: its line and column, and the dotted key of
    /// the value it points at.
    fn parse_error(&self, e: &toml::de::Error) -> ExpError {
        // toml points errors about the whole document (a missing top-level key) at 0..0,
        // which is no place in it.
        let span = e.span().filter(|s| *s != (0..0));
        let start = span.as_ref().map(|s| s.start);
        let position = start.map(|offset| {
            let before = self.text.get(..offset).unwrap_or(&self.text);
            let line_start = before.rfind('\n').map_or(0, |k| k + 1);
            (
                before.matches('\n').count() + 1,
                before[line_start..].chars().count() + 1,
            )
        });
        ExpError::Parse {
            path: self.path.clone(),
            line: position.map(|p| p.0),
            column: position.map(|p| p.1),
            key: span.and_then(|span| self.key_at(span)),
            message: e.message().trim_end().to_string(),
        }
    }

    /// The dotted key path (`material.1.name`) of the innermost key or value whose text
    /// holds the bytes `span` of the document.
    pub fn key_at(&self, span: std::ops::Range<usize>) -> Option<String> {
        use toml::de::{DeTable, DeValue};
        type Item<'a> = toml::Spanned<DeValue<'a>>;
        let holds = |s: std::ops::Range<usize>| s.start <= span.start && span.end <= s.end;
        // Tables made by a `[header]` span their header only, so a table is searched
        // whether or not its own span holds `span`.
        fn walk(
            table: &DeTable<'_>,
            holds: &dyn Fn(std::ops::Range<usize>) -> bool,
            path: &mut Vec<String>,
        ) -> bool {
            for (name, value) in table.iter() {
                path.push(name.get_ref().to_string());
                if holds(name.span()) || within(value, holds, path) {
                    return true;
                }
                path.pop();
            }
            false
        }
        fn within(
            value: &Item<'_>,
            holds: &dyn Fn(std::ops::Range<usize>) -> bool,
            path: &mut Vec<String>,
        ) -> bool {
            let inner = match value.get_ref() {
                DeValue::Table(t) => walk(t, holds, path),
                DeValue::Array(items) => items.iter().enumerate().any(|(k, item)| {
                    path.push(k.to_string());
                    let found = within(item, holds, path);
                    if !found {
                        path.pop();
                    }
                    found
                }),
                _ => false,
            };
            inner || holds(value.span())
        }
        let doc = DeTable::parse(&self.text).ok()?;
        let mut path = vec![];
        walk(doc.get_ref(), &holds, &mut path).then(|| path.join("."))
    }

    /// An error about the value at `key` (dotted path; `material.1.young_modulus_gpa` for
    /// the second `[[material]]`), with its line when the key is in the file.
    pub fn invalid(&self, key: &str, problem: Problem) -> ExpError {
        ExpError::Invalid {
            path: self.path.clone(),
            line: self.line_of(key),
            key: key.to_string(),
            problem: Box::new(problem),
        }
    }

    /// Checks that `given` of `what` at `key` are at least `min`, else [`Problem::TooFew`]
    /// (`reason`: why, when not self-evident).
    pub fn at_least(
        &self,
        key: &str,
        what: &'static str,
        given: usize,
        min: usize,
        reason: Option<&'static str>,
    ) -> Result<(), ExpError> {
        if given >= min {
            return Ok(());
        }
        Err(self.invalid(
            key,
            Problem::TooFew {
                what,
                given,
                min,
                reason,
            },
        ))
    }

    /// Checks that `values` of `what` at `key` are distinct when written with `decimals`
    /// decimals (as the case names they make write them), else [`Problem::Repeated`].
    pub fn distinct(
        &self,
        key: &str,
        what: &'static str,
        values: &[f64],
        decimals: usize,
    ) -> Result<(), ExpError> {
        let written: Vec<String> = values.iter().map(|v| format!("{v:.decimals$}")).collect();
        for (j, w) in written.iter().enumerate() {
            if let Some(i) = written[..j].iter().position(|u| u == w) {
                return Err(self.invalid(
                    key,
                    Problem::Repeated {
                        what,
                        value: values[j],
                        first: i + 1,
                        second: j + 1,
                        decimals,
                    },
                ));
            }
        }
        Ok(())
    }

    /// Checks that the number at `key` lies where `allowed` says, else
    /// [`Problem::OutOfRange`].
    pub fn check(
        &self,
        key: &str,
        quantity: &'static str,
        value: f64,
        unit: &'static str,
        allowed: Allowed,
        reason: Option<&'static str>,
    ) -> Result<(), ExpError> {
        if allowed.holds(value) {
            return Ok(());
        }
        Err(self.invalid(
            key,
            Problem::OutOfRange {
                quantity,
                value,
                unit,
                allowed,
                reason,
            },
        ))
    }

    /// The 1-based line of a dotted key path, if the document has it.
    pub fn line_of(&self, key: &str) -> Option<usize> {
        use toml::de::{DeTable, DeValue};
        let doc = DeTable::parse(&self.text).ok()?;
        let mut table = doc.get_ref();
        let mut span = None;
        let parts: Vec<&str> = key.split('.').collect();
        let mut k = 0;
        while k < parts.len() {
            let (name, value) = table
                .iter()
                .find(|(n, _)| n.get_ref().as_ref() == parts[k])?;
            span = Some(name.span());
            k += 1;
            match value.get_ref() {
                DeValue::Table(t) => table = t,
                DeValue::Array(items) if k < parts.len() => {
                    let index: usize = parts[k].parse().ok()?;
                    k += 1;
                    match items.get(index)?.get_ref() {
                        DeValue::Table(t) => table = t,
                        _ => break,
                    }
                }
                _ => break,
            }
        }
        let offset = span?.start;
        Some(self.text[..offset].matches('\n').count() + 1)
    }
}

/// How a choice is spelt in an experiment file: its serde name, so that messages and
/// provenance texts cannot drift from what the parser accepts.
pub fn spelling<T: Serialize>(choice: &T) -> String {
    match serde_json::to_value(choice) {
        Ok(serde_json::Value::String(s)) => s,
        other => format!("{other:?}"),
    }
}

/// The container a sample is packed in (`[sample] shape`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Shape {
    /// A cube.
    #[default]
    Cube,
    /// A cylinder of height two diameters.
    Cylinder,
    /// A periodic cubic cell, for the periodic test protocol.
    Periodic,
}

/// How a sample is made.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SampleConfig {
    /// Number of elements.
    #[serde(default = "default_elements")]
    pub elements: usize,
    /// The container the sample is packed in.
    #[serde(default)]
    pub shape: Shape,
    /// Mean element radius, mm.
    #[serde(default = "default_radius_mm")]
    pub element_radius_mm: f64,
    /// Largest over smallest element radius (uniform distribution); 1 for monodisperse.
    #[serde(default = "default_polydispersity")]
    pub radius_max_over_min: f64,
    /// Coordination number to bond to (experiments with a single cn).
    #[serde(default)]
    pub coordination: Option<f64>,
    /// Packing seed (the first of a series: sample k uses seed + k).
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// A sample made elsewhere: element and bond CSV files (relative to the experiment file).
    #[serde(default)]
    pub elements_csv: Option<PathBuf>,
    /// Bond CSV of a sample made elsewhere.
    #[serde(default)]
    pub bonds_csv: Option<PathBuf>,
    /// A saved sample state (relative to the experiment file): its `state.json`, with the
    /// `elements.csv` and `bonds.csv` beside it. The sample with its bonds' reference
    /// geometry, damage, poses and phase materials, as a cooling saved it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub state: Option<PathBuf>,
}

fn default_elements() -> usize {
    5000
}
fn default_radius_mm() -> f64 {
    0.05
}
fn default_polydispersity() -> f64 {
    5.0 / 3.0
}
fn default_seed() -> u64 {
    1
}

impl Default for SampleConfig {
    fn default() -> Self {
        toml::from_str("").expect("every sample key has a default")
    }
}

impl SampleConfig {
    /// Checks ranges; `prefix` is the table the section sits in (for messages).
    pub fn validate(&self, source: &Source, prefix: &str) -> Result<(), ExpError> {
        let key = |k: &str| format!("{prefix}.{k}");
        if self.elements < 8 && self.elements_csv.is_none() && self.state.is_none() {
            return Err(source.invalid(
                &key("elements"),
                Problem::TooFew {
                    what: "elements",
                    given: self.elements,
                    min: 8,
                    reason: None,
                },
            ));
        }
        source.check(
            &key("element_radius_mm"),
            "element radius",
            self.element_radius_mm,
            " mm",
            Allowed::Positive,
            None,
        )?;
        source.check(
            &key("radius_max_over_min"),
            "radius ratio",
            self.radius_max_over_min,
            "",
            Allowed::Closed(1.0, 10.0),
            None,
        )?;
        if let Some(cn) = self.coordination {
            check_cn(source, &key("coordination"), cn)?;
        }
        if self.state.is_some() && self.elements_csv.is_some() {
            return Err(source.invalid(
                &key("state"),
                Problem::OneOf("a sample state", "sample CSV files"),
            ));
        }
        if self.elements_csv.is_some() != self.bonds_csv.is_some() {
            return Err(source.invalid(
                &key("elements_csv"),
                Problem::Unpaired("elements_csv", "bonds_csv"),
            ));
        }
        Ok(())
    }
}

impl SampleConfig {
    /// Refuses `elements_csv` and `bonds_csv` in a kind that packs its own samples (each
    /// case makes a new one), which would otherwise ignore them.
    pub fn refuse_imported(&self, source: &Source, kind: &'static str) -> Result<(), ExpError> {
        if self.state.is_some() {
            return Err(source.invalid(
                "sample.state",
                Problem::NotUsedHere {
                    kind,
                    what: "a sample state (each case packs its own sample)",
                    advice: "test a saved sample with kind = \"tensile\", cool or heat it with kind = \"cooling\"",
                },
            ));
        }
        if self.elements_csv.is_some() || self.bonds_csv.is_some() {
            let key = if self.elements_csv.is_some() {
                "sample.elements_csv"
            } else {
                "sample.bonds_csv"
            };
            return Err(source.invalid(
                key,
                Problem::NotUsedHere {
                    kind,
                    what: "sample files (each case packs its own sample)",
                    advice: "test an imported sample with kind = \"tensile\"",
                },
            ));
        }
        Ok(())
    }
}

/// Checks a coordination number lies where bonding can reach it.
pub fn check_cn(source: &Source, key: &str, cn: f64) -> Result<(), ExpError> {
    source.check(
        key,
        "coordination number",
        cn,
        "",
        Allowed::Closed(dem_domain::MIN_CN, dem_domain::MAX_CN),
        Some("others are unreachable by bonding"),
    )
}

/// Where a beam radius ratio r_m = r_μ / R̄ may lie: up to the largest r_m the direct
/// calibration searches. Thicker beams overlap the elements they join, where the beam model
/// means nothing and its stiffness is no longer that of a bond.
pub const BEAM_RADIUS_RATIO: Allowed = Allowed::OpenClosed(0.0, 2.0);

/// Why, in the message.
pub const BEAM_RADIUS_RATIO_REASON: &str =
    "r_m is the beam radius over the mean element radius; thicker beams are beyond the beam model";

/// The cn definition every sample here uses.
pub const CN_DEFINITION: &str = "2*bonds/elements over the whole sample";

/// A material's macroscopic properties (the paper's Tab. 1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialConfig {
    /// Name, e.g. "glass".
    pub name: String,
    /// Macroscopic Young's modulus E_M, GPa.
    pub young_modulus_gpa: f64,
    /// Macroscopic Poisson's ratio ν_M.
    pub poisson_ratio: f64,
    /// Macroscopic tensile strength σ_Mf, MPa.
    #[serde(default)]
    pub tensile_strength_mpa: Option<f64>,
    /// Linear thermal expansion coefficient α_M, 1/K.
    #[serde(default)]
    pub thermal_expansion_per_k: Option<f64>,
    /// Fracture energy G_f, J/m²: the phase's bonds soften after their strength and
    /// dissipate G_f per unit of crack area (`dem_solve::BondedModel::set_fracture_energies`).
    /// Absent: they break brittle at their strength, the paper's criterion.
    #[serde(default)]
    pub fracture_energy_j_m2: Option<f64>,
}

/// Checks the `[[material]]` tables: each one's values, and names that are unique and safe
/// as parts of file names (they name the cases and tables written into the output folder).
pub fn check_materials(source: &Source, materials: &[MaterialConfig]) -> Result<(), ExpError> {
    for (k, m) in materials.iter().enumerate() {
        let key = format!("material.{k}");
        m.validate(source, &key)?;
        if let Some(first) = materials[..k].iter().position(|o| o.name == m.name) {
            return Err(source.invalid(
                &format!("{key}.name"),
                Problem::DuplicateName {
                    name: m.name.clone(),
                    first: format!("material.{first}.name"),
                },
            ));
        }
    }
    Ok(())
}

/// Whether `name` may be part of a file name: letters, digits, `_`, `.` and `-`, not
/// starting with `.`, so that it can neither leave its folder nor hide in it.
pub fn is_safe_name(name: &str) -> bool {
    !name.is_empty()
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '-'))
}

impl MaterialConfig {
    /// Checks the name and the ranges; `key` is the table path, e.g. `material.0`.
    pub fn validate(&self, source: &Source, key: &str) -> Result<(), ExpError> {
        let k = |f: &str| format!("{key}.{f}");
        if !is_safe_name(&self.name) {
            return Err(source.invalid(
                &k("name"),
                Problem::UnsafeName {
                    name: self.name.clone(),
                },
            ));
        }
        source.check(
            &k("young_modulus_gpa"),
            "Young's modulus",
            self.young_modulus_gpa,
            " GPa",
            Allowed::Positive,
            None,
        )?;
        source.check(
            &k("poisson_ratio"),
            "Poisson's ratio",
            self.poisson_ratio,
            "",
            Allowed::Open(-1.0, 0.5),
            None,
        )?;
        if let Some(s) = self.tensile_strength_mpa {
            source.check(
                &k("tensile_strength_mpa"),
                "tensile strength",
                s,
                " MPa",
                Allowed::Positive,
                None,
            )?;
        }
        if let Some(a) = self.thermal_expansion_per_k {
            source.check(
                &k("thermal_expansion_per_k"),
                "thermal expansion",
                a,
                " /K",
                Allowed::Open(-1e-3, 1e-3),
                Some("a solid's is far smaller"),
            )?;
        }
        if let Some(g) = self.fracture_energy_j_m2 {
            source.check(
                &k("fracture_energy_j_m2"),
                "fracture energy",
                g,
                " J/m²",
                Allowed::Open(0.0, 1e6),
                Some("a ceramic's or a glass's is 1 to 100 J/m²"),
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn source(text: &str) -> Source {
        Source {
            path: PathBuf::from("t.toml"),
            text: text.into(),
        }
    }

    #[test]
    fn an_offset_is_named_by_its_dotted_key() {
        let text = "kind = \"x\"\n[sample]\nshape = \"cubee\"\n[[material]]\nname = \"a\"\n[[material]]\nname = \"b\"\ncolour = 3\n";
        let s = source(text);
        let at = |needle: &str| {
            let k = text.find(needle).unwrap();
            s.key_at(k..k + needle.len())
        };
        assert_eq!(at("\"cubee\"").as_deref(), Some("sample.shape"));
        assert_eq!(at("colour").as_deref(), Some("material.1.colour"));
        assert_eq!(at("\"a\"").as_deref(), Some("material.0.name"));
        assert_eq!(at("\"x\"").as_deref(), Some("kind"));
    }

    #[test]
    fn a_bad_choice_is_located_and_lists_the_choices() {
        let s = source("[sample]\nelements = 300\nshape = \"sphere\"\n");
        #[derive(Debug, Deserialize)]
        #[allow(dead_code)]
        struct Only {
            sample: SampleConfig,
        }
        let Err(ExpError::Parse {
            line, key, message, ..
        }) = s.parse::<Only>()
        else {
            panic!("a parse error expected")
        };
        assert_eq!((line, key.as_deref()), (Some(3), Some("sample.shape")));
        for choice in ["`cube`", "`cylinder`", "`periodic`"] {
            assert!(message.contains(choice), "{message}");
        }
        assert_eq!(spelling(&Shape::Periodic), "periodic");
        assert_eq!(spelling(&Protocol::AxialEnds), "axial_ends");
        assert_eq!(spelling(&Protocol::ClampedEnds), "clamped_ends");
    }

    #[test]
    fn material_names_are_unique_and_safe_in_file_names() {
        for ok in ["glass", "Al2O3", "glass-2.v1_x", "a.b"] {
            assert!(is_safe_name(ok), "{ok}");
        }
        for bad in [
            "",
            ".",
            "..",
            ".hidden",
            "../../evil",
            "a/b",
            "a\\b",
            "a b",
            "verre é",
            "a:b",
        ] {
            assert!(!is_safe_name(bad), "{bad:?}");
        }
        let s = source(
            "[[material]]\nname = \"glass\"\nyoung_modulus_gpa = 72.0\npoisson_ratio = 0.23\n[[material]]\nname = \"glass\"\nyoung_modulus_gpa = 340.0\npoisson_ratio = 0.24\n",
        );
        #[derive(Debug, Deserialize)]
        struct Materials {
            material: Vec<MaterialConfig>,
        }
        let m: Materials = s.parse().unwrap();
        let err = check_materials(&s, &m.material).unwrap_err();
        assert_eq!(
            err.to_string(),
            "t.toml:6: key `material.1.name`: name \"glass\" is also that of material.0.name: names must be unique (they name the output files)"
        );
        let s = source(
            "[[material]]\nname = \"../../evil\"\nyoung_modulus_gpa = 72.0\npoisson_ratio = 0.23\n",
        );
        let m: Materials = s.parse().unwrap();
        let err = check_materials(&s, &m.material).unwrap_err();
        assert!(
            err.to_string()
                .starts_with("t.toml:2: key `material.0.name`: name \"../../evil\""),
            "{err}"
        );
    }

    #[test]
    fn a_value_out_of_range_is_a_typed_problem_at_its_line() {
        let s = source(
            "[[material]]\nname = \"glass\"\nyoung_modulus_gpa = 72.0\npoisson_ratio = 0.5\n",
        );
        #[derive(Debug, Deserialize)]
        struct Materials {
            material: Vec<MaterialConfig>,
        }
        let m: Materials = s.parse().unwrap();
        let err = m.material[0].validate(&s, "material.0").unwrap_err();
        let ExpError::Invalid {
            line,
            ref key,
            ref problem,
            ..
        } = err
        else {
            panic!("an invalid value expected: {err}")
        };
        let Problem::OutOfRange {
            value,
            allowed: Allowed::Open(low, high),
            ..
        } = **problem
        else {
            panic!("an out-of-range problem expected: {problem}")
        };
        assert_eq!((line, key.as_str()), (Some(4), "material.0.poisson_ratio"));
        assert_eq!((value, low, high), (0.5, -1.0, 0.5));
        assert_eq!(
            err.to_string(),
            "t.toml:4: key `material.0.poisson_ratio`: Poisson's ratio 0.5 must lie in (-1, 0.5)"
        );
    }
}
