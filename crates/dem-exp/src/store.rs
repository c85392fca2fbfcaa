//! Results that survive: atomic files, a per-case store for sweeps, shards.
//!
//! Every result file is written to a temporary name in the same folder and renamed into
//! place, so a reader (or a resumed run) sees a whole file or none. A sweep keeps one file per
//! finished case under `cases/`; `--resume` skips the cases whose file is there, so a
//! `kill -9` loses at most the cases in flight. `--shard I/N` runs the cases whose index is
//! I mod N; merging the shards' `cases/` folders gives exactly the folder one run writes.

use std::path::{Path, PathBuf};

use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::ExpError;

/// Writes `bytes` to `path` atomically (temporary file + rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ExpError> {
    let io = |e| ExpError::io(path, e);
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(io)?;
    }
    let tmp = path.with_extension(format!("tmp.{}", std::process::id()));
    std::fs::write(&tmp, bytes).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)
}

/// [`write_atomic`], and on disk before the rename: the temporary file is synced, then
/// renamed over `path`, then the folder is synced, so that after a crash or a power cut
/// `path` holds the old bytes or the new ones, whole.
pub fn write_durable(path: &Path, bytes: &[u8]) -> Result<(), ExpError> {
    use std::io::Write;
    let io = |e| ExpError::io(path, e);
    let dir = path.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(io)?;
    let tmp = path.with_extension(format!("tmp.{}", std::process::id()));
    let mut file = std::fs::File::create(&tmp).map_err(io)?;
    file.write_all(bytes).map_err(io)?;
    file.sync_all().map_err(io)?;
    drop(file);
    std::fs::rename(&tmp, path).map_err(io)?;
    // A folder cannot be opened for syncing everywhere; the rename is done either way.
    if let Ok(d) = std::fs::File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

/// Serialises `value` as pretty JSON, atomically.
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), ExpError> {
    let text = serde_json::to_string_pretty(value).map_err(|e| ExpError::json(path, e))?;
    write_atomic(path, text.as_bytes())
}

/// Reads a number that may be NaN, which JSON writes as `null`: `null` reads back as NaN.
pub fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    use serde::Deserialize;
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// Which slice of a sweep this process runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// This shard, 0-based.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

impl Shard {
    /// The whole sweep.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Parses a `--shard`: "I/N" (1-based I, as most job arrays number their tasks: 1 ≤ I ≤
    /// N), "I:N" (0-based: 0 ≤ I < N, for arrays numbered from 0), or "env" (the task of the
    /// job array this process runs in, from the scheduler's variables: see
    /// [`Shard::from_scheduler`]).
    pub fn parse(text: &str) -> Result<Self, ShardError> {
        if text.trim() == "env" {
            return Self::from_scheduler(|name| std::env::var(name).ok());
        }
        let (sep, first) = if text.contains('/') {
            ('/', 1)
        } else if text.contains(':') {
            (':', 0)
        } else {
            return Err(ShardError::NotIOverN {
                text: text.to_string(),
            });
        };
        let (i, n) = text.split_once(sep).expect("has the separator");
        let number = |part: &str, what| {
            part.trim().parse().map_err(|_| ShardError::NotANumber {
                what,
                text: part.to_string(),
            })
        };
        let (i, n): (usize, usize) = (number(i, "index")?, number(n, "count")?);
        if n == 0 || i < first || i - first >= n {
            return Err(ShardError::OutOfRange {
                index: i,
                count: n,
                separator: sep,
            });
        }
        Ok(Self {
            index: i - first,
            count: n,
        })
    }

    /// The task of the job array this process runs in, from the variables of its scheduler
    /// (`var` reads one): Slurm (`SLURM_ARRAY_TASK_ID`, `SLURM_ARRAY_TASK_MIN`,
    /// `SLURM_ARRAY_TASK_COUNT`, and `SLURM_ARRAY_TASK_STEP` and `SLURM_ARRAY_TASK_MAX` when
    /// set) or Grid Engine (`SGE_TASK_ID`, `SGE_TASK_FIRST`, `SGE_TASK_LAST`,
    /// `SGE_TASK_STEPSIZE`). The k-th task of the array, whatever its first index and
    /// step, is shard k+1 of as many as the array has tasks. PBS (`PBS_ARRAY_INDEX`,
    /// `PBS_ARRAYID`) and LSF (`LSB_JOBINDEX`) give a task its index but not the array's
    /// size: they are refused with the advice to write `I/N`.
    pub fn from_scheduler(var: impl Fn(&str) -> Option<String>) -> Result<Self, ShardError> {
        // Grid Engine sets its task variables to "undefined" outside an array.
        let get = |name: &'static str| {
            var(name).filter(|v| !v.trim().is_empty() && v.trim() != "undefined")
        };
        let int = |name: &'static str| -> Result<Option<i64>, ShardError> {
            get(name)
                .map(|v| {
                    v.trim()
                        .parse::<i64>()
                        .map_err(|_| ShardError::BadVariable {
                            variable: name,
                            value: v.clone(),
                        })
                })
                .transpose()
        };
        let need = |name: &'static str, by: &'static str| -> Result<i64, ShardError> {
            int(name)?.ok_or(ShardError::NoCount { variable: by })
        };
        let (id, first, step, count, last) = if let Some(id) = int("SLURM_ARRAY_TASK_ID")? {
            let first = need("SLURM_ARRAY_TASK_MIN", "SLURM_ARRAY_TASK_ID")?;
            let count = need("SLURM_ARRAY_TASK_COUNT", "SLURM_ARRAY_TASK_ID")?;
            let step = int("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1);
            (id, first, step, count, int("SLURM_ARRAY_TASK_MAX")?)
        } else if let Some(id) = int("SGE_TASK_ID")? {
            let first = need("SGE_TASK_FIRST", "SGE_TASK_ID")?;
            let last = need("SGE_TASK_LAST", "SGE_TASK_ID")?;
            let step = int("SGE_TASK_STEPSIZE")?.unwrap_or(1);
            if step <= 0 || last < first {
                return Err(ShardError::Uneven {
                    first,
                    last: Some(last),
                    step,
                    count: 0,
                });
            }
            (id, first, step, (last - first) / step + 1, Some(last))
        } else {
            for name in ["PBS_ARRAY_INDEX", "PBS_ARRAYID", "LSB_JOBINDEX"] {
                if get(name).is_some() {
                    return Err(ShardError::NoCount { variable: name });
                }
            }
            return Err(ShardError::NoScheduler);
        };
        let evenly_spaced =
            step > 0 && count > 0 && last.is_none_or(|last| first + (count - 1) * step == last);
        if !evenly_spaced {
            return Err(ShardError::Uneven {
                first,
                last,
                step,
                count,
            });
        }
        let offset = id - first;
        if offset < 0 || offset % step != 0 || offset / step >= count {
            return Err(ShardError::NotInArray {
                id,
                first,
                step,
                count,
            });
        }
        Ok(Self {
            index: usize::try_from(offset / step).expect("checked ≥ 0"),
            count: usize::try_from(count).expect("checked > 0"),
        })
    }

    /// Whether case `k` belongs to this shard.
    pub fn owns(&self, k: usize) -> bool {
        k % self.count == self.index
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index + 1, self.count)
    }
}

/// A `--shard` that is not I/N with 1 ≤ I ≤ N, I:N with 0 ≤ I < N, or `env` in a job array
/// of a scheduler this code reads.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ShardError {
    /// Neither `/` nor `:`, nor `env`.
    #[error("shard \"{text}\" is not I/N (1-based), I:N (0-based) or env")]
    NotIOverN {
        /// What was given.
        text: String,
    },
    /// A part that is not a number.
    #[error("shard {what} \"{text}\" is not a number")]
    NotANumber {
        /// "index" or "count".
        what: &'static str,
        /// What was given.
        text: String,
    },
    /// I outside 1..=N (or 0..N).
    #[error("shard {index}{separator}{count}: need {}", if *separator == '/' { "1 ≤ I ≤ N in I/N" } else { "0 ≤ I < N in I:N" })]
    OutOfRange {
        /// I.
        index: usize,
        /// N.
        count: usize,
        /// `/` (1-based) or `:` (0-based).
        separator: char,
    },
    /// `env` outside a job array.
    #[error(
        "--shard env: no job-array task in the environment (read: SLURM_ARRAY_TASK_ID, SGE_TASK_ID; PBS_ARRAY_INDEX, PBS_ARRAYID and LSB_JOBINDEX give no array size): run in a job array, or give I/N"
    )]
    NoScheduler,
    /// A task index without the array's size.
    #[error(
        "--shard env: {variable} is set, but the scheduler's variables give no number of tasks: give --shard I/N (1-based) or I:N (0-based) with the array's size"
    )]
    NoCount {
        /// The index variable found.
        variable: &'static str,
    },
    /// A scheduler variable that is not a whole number.
    #[error("--shard env: {variable}={value:?} is not a whole number")]
    BadVariable {
        /// The variable.
        variable: &'static str,
        /// Its value.
        value: String,
    },
    /// An array whose indexes are not first, first + step, … (a list such as 1,3,7).
    #[error(
        "--shard env: the job array (first {first}, last {}, step {step}, {count} tasks) is not an evenly spaced range: give --shard I/N",
        last.map_or("unknown".into(), |l| l.to_string())
    )]
    Uneven {
        /// First index.
        first: i64,
        /// Last index, when known.
        last: Option<i64>,
        /// Step.
        step: i64,
        /// Number of tasks.
        count: i64,
    },
    /// A task index that is not one of the array's.
    #[error(
        "--shard env: task {id} is not one of the array's {count} tasks {first}, {first}+{step}, …"
    )]
    NotInArray {
        /// The task's index.
        id: i64,
        /// First index.
        first: i64,
        /// Step.
        step: i64,
        /// Number of tasks.
        count: i64,
    },
}

/// One JSON file per finished case.
#[derive(Clone, Debug)]
pub struct CaseStore {
    dir: PathBuf,
}

impl CaseStore {
    /// The store under `out/cases`.
    pub fn new(out: &Path) -> Self {
        Self {
            dir: out.join("cases"),
        }
    }

    fn path(&self, id: &str) -> PathBuf {
        self.dir.join(format!("{id}.json"))
    }

    /// The stored result of case `id`, if it finished (a damaged file counts as unfinished).
    pub fn load<T: DeserializeOwned>(&self, id: &str) -> Option<T> {
        let text = std::fs::read_to_string(self.path(id)).ok()?;
        serde_json::from_str(&text).ok()
    }

    /// Stores a finished case atomically.
    pub fn save<T: Serialize>(&self, id: &str, value: &T) -> Result<(), ExpError> {
        write_json(&self.path(id), value)
    }

    /// The names of the finished cases.
    pub fn ids(&self) -> Vec<String> {
        let mut ids: Vec<String> = std::fs::read_dir(&self.dir)
            .map(|d| {
                d.filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|p| p.extension().is_some_and(|x| x == "json"))
                    .filter_map(|p| Some(p.file_stem()?.to_string_lossy().into_owned()))
                    .collect()
            })
            .unwrap_or_default();
        ids.sort();
        ids
    }

    /// Copies every case file of the output folder `other` into this store (the merge of
    /// shards); gives how many.
    pub fn absorb(&self, other: &Path) -> Result<usize, ExpError> {
        let io = ExpError::io;
        let from = other.join("cases");
        let mut n = 0;
        let entries = match std::fs::read_dir(&from) {
            Ok(d) => d,
            // A shard that owned no case of a short sweep has none.
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(0),
            Err(e) => return Err(io(&from, e)),
        };
        let mut names: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "json"))
            .collect();
        names.sort();
        for p in names {
            let bytes = std::fs::read(&p).map_err(|e| io(&p, e))?;
            write_atomic(&self.dir.join(p.file_name().expect("file")), &bytes)?;
            n += 1;
        }
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_cases() {
        let shards: Vec<Shard> = (1..=3)
            .map(|i| Shard::parse(&format!("{i}/3")).unwrap())
            .collect();
        for k in 0..100 {
            assert_eq!(shards.iter().filter(|s| s.owns(k)).count(), 1);
        }
        assert!(Shard::parse("0/3").is_err());
        assert!(Shard::parse("4/3").is_err());
        assert!(Shard::parse("x").is_err());
    }

    #[test]
    fn the_0_based_form_names_the_same_shards_as_the_1_based_one() {
        for n in 1..=4 {
            for i in 0..n {
                let zero = Shard::parse(&format!("{i}:{n}")).unwrap();
                assert_eq!(zero, Shard::parse(&format!("{}/{n}", i + 1)).unwrap());
                assert_eq!(zero.to_string(), format!("{}/{n}", i + 1));
            }
        }
        assert!(matches!(
            Shard::parse("3:3"),
            Err(ShardError::OutOfRange { separator: ':', .. })
        ));
        assert!(Shard::parse("-1:3").is_err());
        let message = Shard::parse("3:3").unwrap_err().to_string();
        assert!(message.contains("0 ≤ I < N"), "{message}");
    }

    fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |name| {
            vars.iter()
                .find(|(k, _)| *k == name)
                .map(|(_, v)| v.to_string())
        }
    }

    #[test]
    fn a_job_array_task_is_read_from_the_scheduler() {
        let shard = |vars: &[(&str, &str)]| Shard::from_scheduler(env(vars));
        // sbatch --array=1-8: task 3 is the third of eight.
        let slurm = [
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_MAX", "8"),
            ("SLURM_ARRAY_TASK_COUNT", "8"),
        ];
        assert_eq!(shard(&slurm), Ok(Shard { index: 2, count: 8 }));
        // --array=0-14:2 has eight tasks 0, 2, …, 14; task 6 is the fourth.
        let stepped = [
            ("SLURM_ARRAY_TASK_ID", "6"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_MAX", "14"),
            ("SLURM_ARRAY_TASK_STEP", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "8"),
        ];
        assert_eq!(shard(&stepped), Ok(Shard { index: 3, count: 8 }));
        // --array=1,3,7: no shard can be named from the index alone.
        let list = [
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_MAX", "7"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ];
        assert!(matches!(shard(&list), Err(ShardError::Uneven { .. })));
        // qsub -t 5-20:5 has four tasks 5, 10, 15, 20.
        let sge = [
            ("SGE_TASK_ID", "20"),
            ("SGE_TASK_FIRST", "5"),
            ("SGE_TASK_LAST", "20"),
            ("SGE_TASK_STEPSIZE", "5"),
        ];
        assert_eq!(shard(&sge), Ok(Shard { index: 3, count: 4 }));
        let sge_outside = [("SGE_TASK_ID", "undefined")];
        assert_eq!(shard(&sge_outside), Err(ShardError::NoScheduler));
        assert_eq!(shard(&[]), Err(ShardError::NoScheduler));
        assert_eq!(
            shard(&[("PBS_ARRAY_INDEX", "2")]),
            Err(ShardError::NoCount {
                variable: "PBS_ARRAY_INDEX"
            })
        );
        assert_eq!(
            shard(&[("SLURM_ARRAY_TASK_ID", "2")]),
            Err(ShardError::NoCount {
                variable: "SLURM_ARRAY_TASK_ID"
            })
        );
        assert!(matches!(
            shard(&[("SLURM_ARRAY_TASK_ID", "x2")]),
            Err(ShardError::BadVariable { .. })
        ));
        let outside = [
            ("SLURM_ARRAY_TASK_ID", "9"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "8"),
        ];
        assert!(matches!(
            shard(&outside),
            Err(ShardError::NotInArray { .. })
        ));
    }

    #[test]
    fn nan_is_written_as_null_and_read_back_as_nan() {
        #[derive(serde::Serialize, serde::Deserialize)]
        struct Row {
            #[serde(deserialize_with = "nan_if_null")]
            x: f64,
        }
        let text = serde_json::to_string(&Row { x: f64::NAN }).unwrap();
        assert_eq!(text, r#"{"x":null}"#);
        let back: Row = serde_json::from_str(&text).unwrap();
        assert!(back.x.is_nan());
        let back: Row = serde_json::from_str(r#"{"x":0.25}"#).unwrap();
        assert_eq!(back.x, 0.25);
        assert!(
            serde_json::from_str::<Row>("{}").is_err(),
            "a missing field is an error"
        );
    }
}
