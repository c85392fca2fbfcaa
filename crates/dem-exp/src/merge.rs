//! `dem merge`: the output folders of the shards of one sweep joined into the folder one
//! run would have written, or a refusal that says why not.
//!
//! A shard folder records the resolved configuration it ran (`fingerprint.json`). A merge
//! takes only shards of the very configuration it finishes, each shard once, all of one
//! split of the sweep, and computes nothing unless told to fill the gaps.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::ExpError;
use crate::experiment::{Prepared, run_prepared};
use crate::provenance::{Fingerprint, first_difference};
use crate::run::{Missing, RunOptions};
use crate::store::{CaseStore, Shard};

/// What a merge did.
#[derive(Clone, Debug)]
pub struct Merged {
    /// The experiment's one-paragraph summary.
    pub line: String,
    /// Case files copied from the shards.
    pub copied: usize,
    /// Cases computed here because no shard had them (`--compute-missing`), by name.
    pub computed: Vec<String>,
}

/// Merges the shard folders `shards` of the experiment in `path` (run with the law `law`
/// instead of the file's, when given) into `out`, then finishes the experiment there.
/// With `compute_missing`, cases that no shard has are computed (and listed in the
/// result); without it they are refused before anything is computed. The shards' mode
/// (`--quick`) is the merge's.
pub fn merge(
    path: &Path,
    out: &Path,
    shards: &[PathBuf],
    law: Option<&Path>,
    compute_missing: bool,
    quiet: bool,
) -> Result<Merged, ExpError> {
    let mut prints = vec![];
    for s in shards {
        let f = Fingerprint::read(s)?.ok_or_else(|| ExpError::NotAShard { folder: s.clone() })?;
        prints.push(f);
    }
    let quick = prints
        .first()
        .and_then(|f| f.resolved.get("quick"))
        .and_then(serde_json::Value::as_bool)
        .unwrap_or(false);
    let prepared = Prepared::new(path, quick, Shard::ALL, law)?;
    let here = &prepared.fingerprint;
    let mut by_shard: BTreeMap<String, &PathBuf> = BTreeMap::new();
    let mut split: Option<(Shard, &PathBuf)> = None;
    for (folder, print) in shards.iter().zip(&prints) {
        if print.fingerprint != here.fingerprint {
            let d = first_difference(&here.resolved, &print.resolved);
            let (key, this, that) = d.map_or_else(
                || {
                    (
                        "fingerprint".into(),
                        here.fingerprint.clone(),
                        print.fingerprint.clone(),
                    )
                },
                |d| (d.key, d.this, d.that),
            );
            return Err(ExpError::ForeignShard {
                shard: folder.clone(),
                key,
                here: this,
                there: that,
            });
        }
        let shard = Shard::parse(&print.shard).map_err(|_| ExpError::NotAShard {
            folder: folder.clone(),
        })?;
        if let Some(first) = by_shard.insert(print.shard.clone(), folder) {
            return Err(ExpError::DuplicateShard {
                first: first.clone(),
                second: folder.clone(),
                shard: print.shard.clone(),
            });
        }
        match split {
            Some((s, other)) if s.count != shard.count => {
                return Err(ExpError::MixedSplits {
                    folder: folder.clone(),
                    shard: shard.to_string(),
                    other_folder: other.clone(),
                    other: s.to_string(),
                });
            }
            None => split = Some((shard, folder)),
            _ => {}
        }
    }
    // The same folder twice under two names is one shard given twice.
    let mut seen: BTreeMap<PathBuf, &PathBuf> = BTreeMap::new();
    for folder in shards {
        let real = std::fs::canonicalize(folder).map_err(|e| ExpError::io(folder, e))?;
        if let Some(first) = seen.insert(real, folder) {
            return Err(ExpError::DuplicateShard {
                first: first.clone(),
                second: folder.clone(),
                shard: "the same folder".into(),
            });
        }
    }
    if let Some((s, _)) = split
        && !compute_missing
    {
        let missing: Vec<usize> = (1..=s.count)
            .filter(|i| !by_shard.contains_key(&format!("{i}/{}", s.count)))
            .collect();
        if !missing.is_empty() {
            return Err(ExpError::MissingShards {
                missing,
                count: s.count,
            });
        }
    }
    // A folder of an earlier merge may be merged into again, but only of this experiment.
    if let Some(old) = Fingerprint::read(out)?
        && old.fingerprint != here.fingerprint
    {
        let d = first_difference(&here.resolved, &old.resolved);
        let (key, now, was) = d.map_or_else(
            || {
                (
                    "fingerprint".into(),
                    here.fingerprint.clone(),
                    old.fingerprint.clone(),
                )
            },
            |d| (d.key, d.this, d.that),
        );
        return Err(ExpError::ForeignResults {
            folder: out.to_path_buf(),
            key,
            now,
            was,
        });
    }
    let made_out = !out.exists();
    let result = (|| {
        prepared.write_fingerprint(out)?;
        let store = CaseStore::new(out);
        let mut copied = 0;
        for s in shards {
            copied += store.absorb(s)?;
        }
        let before = store.ids();
        let options = RunOptions {
            resume: true,
            quiet,
            quick,
            missing: if compute_missing {
                Missing::Compute
            } else {
                Missing::Refuse
            },
            ..RunOptions::new(out)
        };
        let line = run_prepared(&prepared, &options)?;
        let computed = store
            .ids()
            .into_iter()
            .filter(|id| before.binary_search(id).is_err())
            .collect();
        Ok(Merged {
            line,
            copied,
            computed,
        })
    })();
    if result.is_err() && made_out {
        // A refused merge leaves no half-merged folder behind; it made this one.
        let _ = std::fs::remove_dir_all(out);
    }
    result
}
