//! The `dem` command line: a thin shell over the dem-exp library.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use dem_exp::run::{MemoryLimit, Missing, RunOptions};
use dem_exp::store::Shard;
use dem_exp::{Allowed, ExpError, Problem};

#[derive(Parser)]
#[command(
    name = "dem",
    version,
    about = "Quantitative DEM of brittle heterogeneous materials: calibrate, cool, test."
)]
struct Cli {
    /// No progress bars (for scripts).
    #[arg(long, global = true)]
    quiet: bool,
    /// Worker threads, 1 to 8 per core (default: all cores). Results do not depend on it.
    #[arg(long, global = true)]
    threads: Option<usize>,
    /// Draw the figures this many times larger than 900 × 640 px, text and lines alike
    /// (0.5 to 8; 2 gives print resolution).
    #[arg(long, global = true, default_value_t = 1.0)]
    figure_scale: f64,
    #[command(subcommand)]
    command: Command,
}

/// What `dem run` and `dem check` share: the mode, the law, the memory limit.
#[derive(clap::Args)]
struct HowToRun {
    /// Smaller samples, same pipeline.
    #[arg(long)]
    quick: bool,
    /// Calibration law file for validation experiments (overrides the file's `law`).
    #[arg(long)]
    law: Option<PathBuf>,
    /// The most memory the run may take, GB (default: what the machine has free). A run
    /// estimated above it is refused before anything is computed.
    #[arg(long, allow_negative_numbers = true)]
    max_memory_gb: Option<f64>,
}

#[derive(Subcommand)]
enum Command {
    /// Run an experiment file.
    ///
    /// Example: dem run configs/calibration.toml --out results/calibration --resume
    Run {
        /// The experiment file (TOML).
        experiment: PathBuf,
        /// Output folder.
        #[arg(long, default_value = "results/run")]
        out: PathBuf,
        /// Skip cases already finished in the output folder.
        #[arg(long)]
        resume: bool,
        /// Run only slice I of N of a sweep: I/N is 1-based (--shard 2/8), I:N 0-based
        /// (--shard 1:8, the same shard), and env reads the task of a Slurm or Grid Engine
        /// job array from the scheduler's variables.
        #[arg(long, value_parser = Shard::parse)]
        shard: Option<Shard>,
        #[command(flatten)]
        how: HowToRun,
    },
    /// Check an experiment file without running it: the resolved configuration, the law and
    /// protocol it will use, the memory it will need, and every warning.
    ///
    /// Example: dem check configs/fig7.toml
    Check {
        /// The experiment file (TOML).
        experiment: PathBuf,
        /// As `dem run` would run it.
        #[command(flatten)]
        how: HowToRun,
    },
    /// Merge the output folders of shards into one, then finish the experiment there.
    ///
    /// Refuses shards of another resolved configuration (or law), a shard given twice and
    /// shards of another split; cases no shard has are refused unless --compute-missing.
    ///
    /// Example: dem merge configs/calibration.toml --out results/all results/shard1 results/shard2
    Merge {
        /// The experiment file the shards ran.
        experiment: PathBuf,
        /// Merged output folder.
        #[arg(long)]
        out: PathBuf,
        /// The calibration law the shards ran with, when they were given --law.
        #[arg(long)]
        law: Option<PathBuf>,
        /// Compute here the cases that no shard has (and list them), instead of refusing.
        #[arg(long)]
        compute_missing: bool,
        /// The shards' output folders.
        #[arg(required = true)]
        shards: Vec<PathBuf>,
    },
    /// Build (or convert, from CSV) the sample of an experiment file, inclusions placed; write
    /// CSV, ParaView (VTK) or LAMMPS files.
    ///
    /// Example: dem sample configs/fig7.toml --fraction 0.3 --format vtk,lammps --out results/sample
    Sample {
        /// Any experiment file: its `[sample]` and `[inclusion]` sections are used.
        experiment: PathBuf,
        /// Output folder.
        #[arg(long, default_value = "results/sample")]
        out: PathBuf,
        /// Inclusion volume fraction to place (default: the file's `[inclusion]
        /// volume_fraction`, else the largest of its `fractions`).
        #[arg(long)]
        fraction: Option<f64>,
        /// Coordination number to bond to (default: `[sample] coordination`, else the file's
        /// top-level `coordination` or `[sweep] coordination`, the first of a list).
        #[arg(long)]
        cn: Option<f64>,
        /// Formats to write, comma-separated.
        #[arg(long, value_enum, value_delimiter = ',', default_values_t = dem_exp::samples::DEFAULT_FORMATS)]
        format: Vec<dem_exp::samples::SampleFormat>,
    },
    /// Time packing, a static tensile test and explicit steps on this machine.
    ///
    /// Example: dem bench --elements 10000,100000 --cholesky
    Bench {
        /// Sample sizes.
        #[arg(long, value_delimiter = ',', default_value = "10000")]
        elements: Vec<usize>,
        /// Also time the sparse Cholesky solver.
        #[arg(long)]
        cholesky: bool,
        /// Explicit steps to time.
        #[arg(long, default_value_t = 200)]
        steps: u64,
    },
    /// Hashin–Shtrikman bounds of a two-phase isotropic composite.
    ///
    /// Example: dem bounds --matrix 72,0.23 --inclusion 340,0.24 --fraction 0.15,0.30,0.45
    Bounds {
        /// Matrix E (GPa) and ν, comma-separated.
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        matrix: Vec<f64>,
        /// Inclusion E (GPa) and ν, comma-separated.
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        inclusion: Vec<f64>,
        /// Inclusion volume fractions.
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "0,0.15,0.30,0.45",
            allow_hyphen_values = true
        )]
        fraction: Vec<f64>,
    },
    /// Invert a calibration law: E_M, ν_M, cn → r_m, E_m.
    ///
    /// Example: dem inverse results/reproduce/calibration_law.toml --young-modulus-gpa 72 --poisson-ratio 0.23 --cn 6
    Inverse {
        /// The law file.
        law: PathBuf,
        /// Target E_M, GPa.
        #[arg(long, allow_negative_numbers = true)]
        young_modulus_gpa: f64,
        /// Target ν_M (auxetic targets are negative: --poisson-ratio -0.1).
        #[arg(long, allow_negative_numbers = true)]
        poisson_ratio: f64,
        /// Coordination number.
        #[arg(long, allow_negative_numbers = true)]
        cn: f64,
        /// Allow extrapolation beyond the fitted range (with a warning).
        #[arg(long)]
        extrapolate: bool,
    },
}

/// The most worker threads per core `--threads` accepts.
const MAX_THREADS_PER_CORE: usize = 8;

fn main() -> ExitCode {
    let cli = Cli::parse();
    if !cli.quiet {
        // Logs on stderr, off unless asked for (RUST_LOG=info), so stdout stays the result.
        tracing_subscriber::fmt()
            .with_env_filter(
                tracing_subscriber::EnvFilter::try_from_default_env()
                    .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn")),
            )
            .with_writer(std::io::stderr)
            .init();
    }
    if let Some(n) = cli.threads {
        // Results do not depend on the count, so one far above the cores is a typo that
        // would only cost memory and time.
        let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
        if n == 0 || n > MAX_THREADS_PER_CORE * cores {
            eprintln!(
                "error: --threads {n}: give 1 to {} (this machine has {cores} cores)",
                MAX_THREADS_PER_CORE * cores
            );
            return ExitCode::FAILURE;
        }
    }
    if let Some(n) = cli.threads
        && let Err(e) = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
    {
        eprintln!("error: cannot start {n} threads: {e}");
        return ExitCode::FAILURE;
    }
    if !(0.5..=8.0).contains(&cli.figure_scale) {
        eprintln!("error: --figure-scale {}: give 0.5 to 8", cli.figure_scale);
        return ExitCode::FAILURE;
    }
    dem_exp::plot::set_scale(cli.figure_scale);
    match execute(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn execute(cli: Cli) -> Result<(), ExpError> {
    match cli.command {
        Command::Run {
            experiment,
            out,
            resume,
            shard,
            how:
                HowToRun {
                    quick,
                    law,
                    max_memory_gb,
                },
        } => {
            let options = RunOptions {
                out,
                resume,
                shard: shard.unwrap_or(Shard::ALL),
                quiet: cli.quiet,
                quick,
                missing: Missing::Compute,
                memory_limit: memory_limit(max_memory_gb)?,
            };
            let summary = dem_exp::experiment::run_file(&experiment, &options, law.as_deref())?;
            println!("{summary}");
            Ok(())
        }
        Command::Check {
            experiment,
            how:
                HowToRun {
                    quick,
                    law,
                    max_memory_gb,
                },
        } => {
            let prepared =
                dem_exp::experiment::Prepared::new(&experiment, quick, Shard::ALL, law.as_deref())?;
            let limit = memory_limit(max_memory_gb)?;
            prepared.check_memory(limit)?;
            println!("{}", prepared.check_report(limit));
            Ok(())
        }
        Command::Merge {
            experiment,
            out,
            law,
            compute_missing,
            shards,
        } => {
            let merged = dem_exp::merge::merge(
                &experiment,
                &out,
                &shards,
                law.as_deref(),
                compute_missing,
                cli.quiet,
            )?;
            eprintln!(
                "merged {} case files from {} shards into {}",
                merged.copied,
                shards.len(),
                out.display()
            );
            if !merged.computed.is_empty() {
                eprintln!(
                    "computed {} missing cases here (--compute-missing): {}",
                    merged.computed.len(),
                    merged.computed.join(", ")
                );
            }
            println!("{}", merged.line);
            Ok(())
        }
        Command::Bench {
            elements,
            cholesky,
            steps,
        } => {
            for n in elements {
                let r = dem_exp::bench::bench(n, cholesky, steps)?;
                println!("{}", serde_json::to_string(&r).unwrap_or_default());
            }
            Ok(())
        }
        Command::Sample {
            experiment,
            out,
            fraction,
            cn,
            format,
        } => {
            println!(
                "{}",
                dem_exp::tensile::sample_command(&experiment, &out, fraction, cn, &format)?
            );
            Ok(())
        }
        Command::Bounds {
            matrix,
            inclusion,
            fraction,
        } => {
            use dem_exp::bounds::{Isotropic, hashin_shtrikman};
            let cli_error = |key: &str, problem| ExpError::Invalid {
                path: PathBuf::from("<command line>"),
                line: None,
                key: key.into(),
                problem: Box::new(problem),
            };
            for (key, v) in [("matrix", &matrix), ("inclusion", &inclusion)] {
                if v.len() != 2 || !(v[0].is_finite() && v[0] > 0.0) || !(v[1] > -1.0 && v[1] < 0.5)
                {
                    return Err(cli_error(key, Problem::NotAPhase { given: v.clone() }));
                }
            }
            let m = Isotropic {
                young_modulus: matrix[0] * 1e9,
                poisson_ratio: matrix[1],
            };
            let i = Isotropic {
                young_modulus: inclusion[0] * 1e9,
                poisson_ratio: inclusion[1],
            };
            println!(
                "fraction,K_lower_gpa,K_upper_gpa,G_lower_gpa,G_upper_gpa,E_lower_gpa,E_upper_gpa,nu_lower,nu_upper"
            );
            for f in fraction {
                let allowed = Allowed::Closed(0.0, 1.0);
                if !allowed.holds(f) {
                    return Err(cli_error(
                        "fraction",
                        Problem::OutOfRange {
                            quantity: "volume fraction",
                            value: f,
                            unit: "",
                            allowed,
                            reason: None,
                        },
                    ));
                }
                let b = hashin_shtrikman(m, i, f);
                println!(
                    "{f},{},{},{},{},{},{},{},{}",
                    b.bulk[0] / 1e9,
                    b.bulk[1] / 1e9,
                    b.shear[0] / 1e9,
                    b.shear[1] / 1e9,
                    b.lower.young_modulus / 1e9,
                    b.upper.young_modulus / 1e9,
                    b.lower.poisson_ratio,
                    b.upper.poisson_ratio
                );
            }
            Ok(())
        }
        Command::Inverse {
            law,
            young_modulus_gpa,
            poisson_ratio,
            cn,
            extrapolate,
        } => {
            // The values as given, against what they mean, before the law sees them in SI.
            let option = |key: &'static str, quantity, value, unit, allowed, reason| {
                if Allowed::holds(allowed, value) {
                    return Ok(());
                }
                Err(ExpError::Invalid {
                    path: PathBuf::from("<command line>"),
                    line: None,
                    key: key.into(),
                    problem: Box::new(Problem::OutOfRange {
                        quantity,
                        value,
                        unit,
                        allowed,
                        reason,
                    }),
                })
            };
            option(
                "--young-modulus-gpa",
                "Young's modulus",
                young_modulus_gpa,
                " GPa",
                Allowed::Positive,
                None,
            )?;
            option(
                "--poisson-ratio",
                "Poisson's ratio",
                poisson_ratio,
                "",
                Allowed::Open(-1.0, 0.5),
                None,
            )?;
            option(
                "--cn",
                "coordination number",
                cn,
                "",
                Allowed::Closed(dem_domain::MIN_CN, dem_domain::MAX_CN),
                Some("others are unreachable by bonding"),
            )?;
            let law = dem_exp::law_file::read(&law)?;
            let p = law.inverse(young_modulus_gpa * 1e9, poisson_ratio, cn, extrapolate)?;
            for w in &p.warnings {
                eprintln!("warning: {w}");
            }
            println!(
                "r_m = {:.6}\nE_m = {:.4} GPa",
                p.radius_ratio,
                p.micro_young_modulus / 1e9
            );
            Ok(())
        }
    }
}

/// The `--max-memory-gb` of a command: a finite positive number of GB, or the default.
fn memory_limit(gb: Option<f64>) -> Result<MemoryLimit, ExpError> {
    match gb {
        None => Ok(MemoryLimit::Available),
        Some(gb) if Allowed::holds(Allowed::Positive, gb) => Ok(MemoryLimit::Bytes(gb * 1e9)),
        Some(value) => Err(ExpError::Invalid {
            path: PathBuf::from("<command line>"),
            line: None,
            key: "--max-memory-gb".into(),
            problem: Box::new(Problem::OutOfRange {
                quantity: "memory limit",
                value,
                unit: " GB",
                allowed: Allowed::Positive,
                reason: None,
            }),
        }),
    }
}
