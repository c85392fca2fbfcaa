//! An experiment file prepared for a run: read, checked, resolved and hashed before anything
//! is computed or written (what `dem check` prints), then run into its output folder.

use std::path::{Path, PathBuf};

use super::*;
/// An experiment file read, checked and resolved: everything that can be known before
/// anything runs or is written.
#[derive(Clone, Debug)]
pub struct Prepared {
    /// The experiment file as given.
    pub path: PathBuf,
    source: Source,
    experiment: Experiment,
    /// Every file the run reads, hashed.
    pub inputs: Vec<InputFile>,
    /// The resolved configuration.
    pub fingerprint: Fingerprint,
    /// What was allowed although it makes the results doubtful (a law of another protocol).
    pub warnings: Vec<String>,
    /// What the run will hold in memory at its largest.
    pub footprint: Footprint,
    /// The estimated run time.
    pub run_time: RunTime,
}

impl Prepared {
    /// Reads the experiment in `path`, checks it, shrinks it in quick mode, replaces its
    /// `law` by `law` when given, and reads and hashes every input file.
    pub fn new(
        path: &Path,
        quick: bool,
        shard: Shard,
        law: Option<&Path>,
    ) -> Result<Self, ExpError> {
        let source = Source::read(path)?;
        let mut experiment = Experiment::parse(&source)?;
        experiment.validate(&source)?;
        let kind = experiment.kind();
        if quick {
            if let Some(ignores) = experiment.quick_ignored() {
                return Err(ExpError::FlagNotUsed {
                    flag: "--quick",
                    kind,
                    ignores,
                });
            }
            experiment.shrink();
        }
        let base = path.parent().unwrap_or(Path::new(".")).to_path_buf();
        let (experiment_file, _) = InputFile::read(
            "experiment",
            path,
            GivenIn::ExperimentFile,
            path,
            ExpError::io,
        )?;
        let mut inputs = vec![experiment_file];
        let mut hashed = experiment.clone();
        let mut law_used = false;
        for ((key, file), (_, hashed_file)) in
            experiment.inputs_mut().into_iter().zip(hashed.inputs_mut())
        {
            let (given, given_in, resolved) = match law {
                Some(l) if key == LAW_KEY => {
                    law_used = true;
                    (l.to_path_buf(), GivenIn::LawOption, l.to_path_buf())
                }
                _ => (file.clone(), GivenIn::ExperimentFile, base.join(&*file)),
            };
            let missing = |p: &Path, e: std::io::Error| ExpError::MissingInput {
                experiment: match given_in {
                    GivenIn::LawOption => PathBuf::from("<command line>"),
                    GivenIn::ExperimentFile => path.to_path_buf(),
                },
                line: match given_in {
                    GivenIn::LawOption => None,
                    GivenIn::ExperimentFile => source.line_of(key),
                },
                key: match given_in {
                    GivenIn::LawOption => "--law".into(),
                    GivenIn::ExperimentFile => key.into(),
                },
                file: p.to_path_buf(),
                source: e,
            };
            let (input, _) = InputFile::read(key, &given, given_in, &resolved, missing)?;
            file.clone_from(&input.absolute);
            *hashed_file = PathBuf::from(format!("sha256:{}", input.sha256));
            inputs.push(input);
        }
        // A sample state is read whole here, before any compute: a bad file is refused
        // with its line, and its CSV files are hashed beside its header.
        if let Some(header) = inputs.iter().find(|i| i.key == STATE_KEY).cloned() {
            crate::samples::read_state(&header.absolute)?;
            let files = crate::samples::state_files(&header.absolute);
            for (key, file) in [
                ("sample.state/elements.csv", &files[1]),
                ("sample.state/bonds.csv", &files[2]),
            ] {
                let given = header
                    .given
                    .with_file_name(file.file_name().unwrap_or_default());
                let (input, _) =
                    InputFile::read(key, &given, GivenIn::ExperimentFile, file, ExpError::io)?;
                inputs.push(input);
            }
        }
        if law.is_some() && !law_used {
            return Err(ExpError::LawNotUsed { kind });
        }
        // An imported sample is read and checked here, so that files that are not a bonded
        // packing are refused before anything is written (the run reads them again).
        let imported_elements = match experiment.imported_sample() {
            Some((elements, bonds)) => {
                Some(crate::samples::load_csv(&source, elements, bonds)?.len() as f64)
            }
            None => None,
        };
        let mut warnings = vec![];
        if let Some((protocol, allow_key, allowed)) = experiment.law_protocol() {
            for input in inputs.iter().filter(|i| i.key.ends_with(LAW_KEY)) {
                let law = crate::law_file::read(&input.absolute)?;
                let differences = law.protocol_differences(&protocol, crate::config::CN_DEFINITION);
                if differences.is_empty() {
                    continue;
                }
                if !allowed {
                    return Err(source.invalid(
                        allow_key,
                        crate::Problem::ProtocolMismatch {
                            law: input.absolute.clone(),
                            differences,
                        },
                    ));
                }
                for d in differences {
                    let w = format!("{}: {d} ({allow_key} = true)", input.absolute.display());
                    eprintln!("warning: {w}");
                    warnings.push(w);
                }
            }
        }
        if shard.count > 1 && matches!(kind, Kind::Tensile | Kind::Sample) {
            return Err(ExpError::NothingToShard { kind });
        }
        // Free text changes no result, nor does what is shown of a run as it goes.
        let mut config = serde_json::to_value(&hashed).map_err(|e| ExpError::json(path, e))?;
        if let Some(c) = config.as_object_mut() {
            for key in ["description", "snapshots", "log"] {
                c.remove(key);
            }
        }
        let resolved = serde_json::json!({
            "version": crate::VERSION,
            "quick": quick,
            "config": config,
        });
        let fingerprint = Fingerprint::new(resolved, shard.to_string());
        let footprint = experiment.footprint(&base);
        let run_time = experiment.run_time(imported_elements.unwrap_or(footprint.elements));
        Ok(Self {
            path: path.to_path_buf(),
            source,
            experiment,
            inputs,
            fingerprint,
            warnings,
            footprint,
            run_time,
        })
    }

    /// What `dem check` prints: the kind, the inputs with their hashes, the law's protocol,
    /// the memory estimate against `limit`, every warning, and the resolved configuration.
    pub fn check_report(&self, limit: MemoryLimit) -> String {
        let mut out = format!(
            "{}: a {} experiment, valid.\n",
            self.path.display(),
            serde_json::to_value(self.kind())
                .ok()
                .and_then(|v| v.as_str().map(String::from))
                .unwrap_or_default()
        );
        out.push_str("inputs:\n");
        for i in &self.inputs {
            out.push_str(&format!(
                "  {} = {} (sha256 {})\n",
                i.key,
                i.absolute.display(),
                i.sha256
            ));
        }
        if let Some((protocol, _, _)) = self.experiment.law_protocol() {
            out.push_str(&format!("protocol the law must have: {protocol}\n"));
        }
        let limit = limit.bytes();
        out.push_str(&format!(
            "memory: about {:.2} GB at its largest ({:.0} elements, {:.0} inclusions){}\n",
            self.footprint.bytes / 1e9,
            self.footprint.elements,
            self.footprint.inclusions,
            limit.map_or(String::new(), |l| format!(
                ", of {:.1} GB it may use",
                l / 1e9
            ))
        ));
        out.push_str(&format!(
            "run time: {} on 2 cores (an order of magnitude; a cooling takes as long as it cracks)\n",
            self.run_time
        ));
        if self.warnings.is_empty() {
            out.push_str("warnings: none\n");
        }
        for w in &self.warnings {
            out.push_str(&format!("warning: {w}\n"));
        }
        out.push_str(&format!(
            "resolved configuration (fingerprint {}):\n{}",
            self.fingerprint.fingerprint,
            serde_json::to_string_pretty(&self.fingerprint.resolved).unwrap_or_default()
        ));
        out
    }

    /// Refuses a run whose footprint is over `limit`.
    pub fn check_memory(&self, limit: MemoryLimit) -> Result<(), ExpError> {
        self.footprint.check(limit, &self.path)
    }

    /// The experiment's kind.
    pub fn kind(&self) -> Kind {
        self.experiment.kind()
    }

    /// Makes `out` and records there the resolved configuration.
    pub(crate) fn write_fingerprint(&self, out: &Path) -> Result<(), ExpError> {
        std::fs::create_dir_all(out).map_err(|e| ExpError::io(out, e))?;
        crate::store::write_json(&out.join(FINGERPRINT_FILE), &self.fingerprint)
    }

    /// Runs into `options.out`, which must be `quick` and `shard` as prepared; gives the
    /// one-paragraph summary.
    fn run(&self, options: &RunOptions) -> Result<String, ExpError> {
        let path = &self.path;
        tracing::info!(file = %path.display(), kind = ?self.kind(), out = %options.out.display(), quick = options.quick, resume = options.resume, "running experiment");
        let previous = Fingerprint::read(&options.out)?;
        // Resuming is only sound into a folder made by the same experiment, mode, code and
        // input files: a recalibration must not leave stale validation rows.
        if options.resume
            && let Some(old) = &previous
            && old.fingerprint != self.fingerprint.fingerprint
        {
            let d =
                first_difference(&self.fingerprint.resolved, &old.resolved).unwrap_or_else(|| {
                    Difference {
                        key: "fingerprint".into(),
                        this: self.fingerprint.fingerprint.clone(),
                        that: old.fingerprint.clone(),
                    }
                });
            return Err(ExpError::ForeignResults {
                folder: options.out.clone(),
                key: d.key,
                now: d.this,
                was: d.that,
            });
        }
        // Cases without a record of what made them (an earlier code's folder) cannot be
        // trusted to be of this configuration.
        if options.resume && previous.is_none() && options.out.join("cases").is_dir() {
            return Err(ExpError::ForeignResults {
                folder: options.out.clone(),
                key: FINGERPRINT_FILE.into(),
                now: "recorded".into(),
                was: "absent".into(),
            });
        }
        self.write_fingerprint(&options.out)?;
        let mut copy = String::new();
        if let Some(law) = self
            .inputs
            .iter()
            .find(|i| i.given_in == GivenIn::LawOption)
        {
            copy.push_str(&format!(
                "# Run with --law {} ({}, sha256 {}), which replaced the `law` below.\n",
                law.given.display(),
                law.absolute.display(),
                law.sha256
            ));
        }
        copy.push_str(&self.source.text);
        write_atomic(&options.out.join("experiment.toml"), copy.as_bytes())?;
        let (result, line) = self.experiment.execute(&self.source, options)?;
        let summary = Summary {
            kind: self.kind(),
            version: crate::VERSION.into(),
            experiment_file: path.display().to_string(),
            quick: options.quick,
            shard: options.shard.to_string(),
            config_fingerprint: self.fingerprint.fingerprint.clone(),
            inputs: self.inputs.clone(),
            warnings: self.warnings.clone(),
            config: self.experiment.clone(),
            result,
        };
        // Through a JSON value: its maps sort their keys, the layout the file has always had.
        let file = options.out.join("summary.json");
        let value = serde_json::to_value(&summary).map_err(|e| ExpError::json(&file, e))?;
        write_json(&file, &value)?;
        Ok(line)
    }
}

/// Runs the experiment in `path` into `options.out` (with the law `law` instead of the
/// file's, when given); returns a one-paragraph summary, which also opens the folder's
/// `report.md` (followed by the list of files written). Nothing is written when the file
/// or an input it names is refused.
pub fn run_file(path: &Path, options: &RunOptions, law: Option<&Path>) -> Result<String, ExpError> {
    let prepared = Prepared::new(path, options.quick, options.shard, law)?;
    run_prepared(&prepared, options)
}

/// [`run_file`] of an experiment already prepared with `options.quick` and `options.shard`.
pub fn run_prepared(prepared: &Prepared, options: &RunOptions) -> Result<String, ExpError> {
    let kind = prepared.kind();
    if options.resume && matches!(kind, Kind::Tensile | Kind::Sample) {
        return Err(ExpError::FlagNotUsed {
            flag: "--resume",
            kind,
            ignores: "runs one case, so there are no finished cases to skip; run it again into its folder",
        });
    }
    prepared.check_memory(options.memory_limit)?;
    let path = &prepared.path;
    let line = prepared.run(options)?;
    let mut files: Vec<String> = std::fs::read_dir(&options.out)
        .map(|d| {
            d.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n != "report.md" && !n.contains(".tmp."))
                .collect()
        })
        .unwrap_or_default();
    files.sort();
    let list: String = files.iter().map(|f| format!("- `{f}`\n")).collect();
    let warnings: String = prepared
        .warnings
        .iter()
        .map(|w| format!("**Warning:** {w}\n\n"))
        .collect();
    let report = format!(
        "# {}\n\n{line}\n\n{warnings}Experiment file: `{}`{}. Every figure with its unit, the resolved configuration, the input files with their hashes and the wall time of each stage are in `summary.json`.\n\n## Files\n\n{list}",
        path.file_name()
            .map_or("experiment".into(), |n| n.to_string_lossy().into_owned()),
        path.display(),
        if options.quick { " (quick mode)" } else { "" }
    );
    write_atomic(&options.out.join("report.md"), report.as_bytes())?;
    Ok(line)
}
