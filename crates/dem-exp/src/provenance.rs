//! What a result was made from: the input files with their content hashes, and the
//! fingerprint of the resolved configuration that a resumed run and the shards of a merge
//! must share.
//!
//! The fingerprint hashes the configuration as run (defaults filled in, shrunk in quick
//! mode) with every input path replaced by the hash of the file's bytes: moving a law to
//! another folder keeps it, editing one byte of it does not, and neither do comments or the
//! order of keys in the experiment file.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::ExpError;

/// SHA-256 of `bytes`, as 64 lowercase hex digits.
pub fn sha256_hex(bytes: &[u8]) -> String {
    format!("{:x}", Sha256::digest(bytes))
}

/// Where an input path was given.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GivenIn {
    /// A key of the experiment file (relative paths are relative to that file).
    ExperimentFile,
    /// The `--law` option (relative paths are relative to the working folder).
    LawOption,
}

/// One input file of a run, as `summary.json` records it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InputFile {
    /// The key that names the file (`law`, `target.law`, `sample.elements_csv`, …), or
    /// `experiment` for the experiment file itself.
    pub key: String,
    /// The path as the user wrote it.
    pub given: PathBuf,
    /// Where it was written.
    pub given_in: GivenIn,
    /// The absolute path it was read from (symbolic links resolved).
    pub absolute: PathBuf,
    /// SHA-256 of its bytes.
    pub sha256: String,
}

impl InputFile {
    /// Reads the file at `resolved` (the path `given` as seen from here), hashes it, and
    /// finds its absolute path. `missing` makes the error for a file that is not there.
    pub fn read(
        key: &str,
        given: &Path,
        given_in: GivenIn,
        resolved: &Path,
        missing: impl Fn(&Path, std::io::Error) -> ExpError,
    ) -> Result<(Self, Vec<u8>), ExpError> {
        let bytes = std::fs::read(resolved).map_err(|e| missing(resolved, e))?;
        let absolute = std::fs::canonicalize(resolved).map_err(|e| missing(resolved, e))?;
        Ok((
            Self {
                key: key.to_string(),
                given: given.to_path_buf(),
                given_in,
                absolute,
                sha256: sha256_hex(&bytes),
            },
            bytes,
        ))
    }
}

/// The resolved configuration of a run as its output folder records it
/// (`fingerprint.json`): what `--resume` and `dem merge` compare.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Fingerprint {
    /// SHA-256 of `resolved` (compact JSON, keys sorted).
    pub fingerprint: String,
    /// The shard this folder ran, "I/N" (1-based).
    pub shard: String,
    /// The resolved configuration: the code version, the mode and the experiment as run,
    /// with input paths replaced by the hashes of their files.
    pub resolved: serde_json::Value,
}

impl Fingerprint {
    /// The fingerprint of `resolved`.
    pub fn new(resolved: serde_json::Value, shard: String) -> Self {
        // serde_json's maps keep their keys sorted, so equal values give equal text.
        let fingerprint = sha256_hex(resolved.to_string().as_bytes());
        Self {
            fingerprint,
            shard,
            resolved,
        }
    }

    /// Reads the `fingerprint.json` of an output folder; `None` when it has none.
    pub fn read(folder: &Path) -> Result<Option<Self>, ExpError> {
        let path = folder.join(FINGERPRINT_FILE);
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(ExpError::io(&path, e)),
        };
        serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| ExpError::json(&path, e))
    }
}

/// The file of an output folder that records its resolved configuration.
pub const FINGERPRINT_FILE: &str = "fingerprint.json";

/// A key where two resolved configurations differ, with the value each has.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Difference {
    /// The dotted key (`config.sample.elements`, `quick`).
    pub key: String,
    /// Its value in the first configuration (`absent` when it has none).
    pub this: String,
    /// Its value in the second.
    pub that: String,
}

/// The first key, in sorted order, where `a` and `b` differ.
pub fn first_difference(a: &serde_json::Value, b: &serde_json::Value) -> Option<Difference> {
    use serde_json::Value;
    fn walk(a: Option<&Value>, b: Option<&Value>, key: &mut Vec<String>) -> Option<Difference> {
        match (a, b) {
            (Some(Value::Object(x)), Some(Value::Object(y))) => {
                let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
                for k in keys {
                    key.push(k.clone());
                    if let Some(d) = walk(x.get(k), y.get(k), key) {
                        return Some(d);
                    }
                    key.pop();
                }
                None
            }
            (Some(Value::Array(x)), Some(Value::Array(y))) if x.len() == y.len() => {
                for (k, (p, q)) in x.iter().zip(y).enumerate() {
                    key.push(k.to_string());
                    if let Some(d) = walk(Some(p), Some(q), key) {
                        return Some(d);
                    }
                    key.pop();
                }
                None
            }
            (p, q) if p == q => None,
            (p, q) => {
                let show = |v: Option<&Value>| v.map_or("absent".to_string(), Value::to_string);
                Some(Difference {
                    key: key.join("."),
                    this: show(p),
                    that: show(q),
                })
            }
        }
    }
    walk(Some(a), Some(b), &mut vec![])
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn sha256_matches_the_standard_test_vectors() {
        // FIPS 180-2, appendix B.1, and the hash of no bytes.
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
        assert_eq!(
            sha256_hex(b""),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
        );
    }

    #[test]
    fn the_first_difference_names_the_dotted_key_and_both_values() {
        let a = json!({"config": {"sample": {"elements": 300, "seed": 3}, "material": [{"name": "glass"}]}, "quick": false});
        let b = json!({"config": {"sample": {"elements": 400, "seed": 3}, "material": [{"name": "glass"}]}, "quick": false});
        let d = first_difference(&a, &b).unwrap();
        assert_eq!(
            d,
            Difference {
                key: "config.sample.elements".into(),
                this: "300".into(),
                that: "400".into()
            }
        );
        let c = json!({"config": {"sample": {"elements": 300, "seed": 3}, "material": [{"name": "alumina"}]}, "quick": false});
        assert_eq!(
            first_difference(&a, &c).unwrap().key,
            "config.material.0.name"
        );
        let e = json!({"config": {"sample": {"elements": 300}, "material": [{"name": "glass"}]}, "quick": false});
        let d = first_difference(&a, &e).unwrap();
        assert_eq!(
            (d.key.as_str(), d.that.as_str()),
            ("config.sample.seed", "absent")
        );
        assert!(first_difference(&a, &a.clone()).is_none());
        // Equal values give equal fingerprints, whatever the order the keys were built in.
        let x = Fingerprint::new(json!({"b": 1, "a": 2}), "1/1".into());
        let y = Fingerprint::new(json!({"a": 2, "b": 1}), "2/2".into());
        assert_eq!(x.fingerprint, y.fingerprint);
    }
}
