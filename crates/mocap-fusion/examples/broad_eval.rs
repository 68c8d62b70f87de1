//! Accuracy of the filters on BROAD trials (metric of the BROAD paper, see docs/accuracy.md).
//!
//! ```text
//! cargo run --release -p mocap-fusion --example broad_eval -- --data-dir DIR \
//!     [--trials 02,10] [--filters vqf,madgwick] [--params FILE.toml] [--set vqf.tau_mag_s=12]
//! ```
//!
//! `DIR` holds `*.csv.gz` trials with reference and movement columns. `--params` and `--set`
//! change filter parameters (a `FusionConfig` TOML document; `--set` entries are appended).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use glam::DQuat;
use mocap_fusion::{Filter, FilterKind, FusionConfig, OrientationFilter, RecordingSample};

/// RMSEs of one run, degrees.
#[derive(Debug, Clone, Copy, Default)]
struct Errors {
    total: f64,
    heading: f64,
    inclination: f64,
}

#[derive(Debug)]
struct Args {
    data_dir: PathBuf,
    trials: Vec<String>,
    filters: Vec<FilterKind>,
    config: FusionConfig,
    dump_dir: Option<PathBuf>,
}

fn usage() -> &'static str {
    "usage: broad_eval --data-dir DIR [--trials 02,10,...] [--filters vqf,madgwick,mahony] \
     [--params FILE.toml] [--set section.key=value ...]"
}

fn parse_args() -> Result<Args, String> {
    let mut data_dir = None;
    let mut trials = Vec::new();
    let mut filters = FilterKind::ALL.to_vec();
    let mut toml_text = String::new();
    let mut dump_dir = None;
    let mut sets: BTreeMap<String, Vec<String>> = BTreeMap::new();
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        let mut value = || {
            it.next()
                .ok_or_else(|| format!("{a} needs a value\n{}", usage()))
        };
        match a.as_str() {
            "--data-dir" => data_dir = Some(PathBuf::from(value()?)),
            "--trials" => trials = value()?.split(',').map(str::to_owned).collect(),
            "--filters" => {
                filters = value()?
                    .split(',')
                    .map(|s| s.parse::<FilterKind>().map_err(|e| e.to_string()))
                    .collect::<Result<_, _>>()?;
            }
            "--params" => {
                let p = value()?;
                toml_text = std::fs::read_to_string(&p).map_err(|e| format!("{p}: {e}"))?;
            }
            "--set" => {
                let s = value()?;
                let (key, v) = s
                    .split_once('=')
                    .ok_or(format!("--set {s}: expected k=v"))?;
                let (section, name) = key
                    .split_once('.')
                    .ok_or(format!("--set {s}: expected section.key"))?;
                sets.entry(section.to_owned())
                    .or_default()
                    .push(format!("{name} = {v}"));
            }
            "--dump" => dump_dir = Some(PathBuf::from(value()?)),
            "-h" | "--help" => return Err(usage().to_owned()),
            other => return Err(format!("unknown argument {other}\n{}", usage())),
        }
    }
    for (section, lines) in sets {
        let _ = write!(toml_text, "\n[{section}]\n{}\n", lines.join("\n"));
    }
    let config: FusionConfig = toml::from_str(&toml_text).map_err(|e| e.to_string())?;
    let data_dir = data_dir.ok_or_else(|| format!("--data-dir is required\n{}", usage()))?;
    Ok(Args {
        data_dir,
        trials,
        filters,
        config,
        dump_dir,
    })
}

/// Runs one filter over a trial and scores it.
fn evaluate(
    samples: &[RecordingSample],
    kind: FilterKind,
    cfg: &FusionConfig,
    use_mag: bool,
    dump: Option<&Path>,
) -> Errors {
    let mut filter = match Filter::new(kind, cfg) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    let mut errors: Vec<DQuat> = Vec::with_capacity(samples.len());
    let mut times = Vec::with_capacity(samples.len());
    let mut biases = Vec::with_capacity(samples.len());
    let mut last_t = None;
    for s in samples {
        if !s.is_finite(use_mag) {
            continue;
        }
        #[allow(clippy::cast_possible_truncation)] // sample intervals fit f32
        let dt = last_t.map_or(0.0, |t| (s.t_s - t) as f32);
        last_t = Some(s.t_s);
        filter.update(
            s.gyro_rad_s,
            s.accel,
            if use_mag { s.mag_ut } else { None },
            dt,
        );
        if let (true, Some(r)) = (s.movement, s.reference) {
            let est = if use_mag {
                filter.quat_9d()
            } else {
                filter.quat_6d()
            };
            errors.push(est.as_dquat() * r.as_dquat().inverse());
            times.push(s.t_s);
            biases.push(filter.gyro_bias_rad_s());
        }
    }
    let result = score(&mut errors, !use_mag);
    if let Some(path) = dump {
        let mut text =
            String::from("t,total_deg,heading_deg,inclination_deg,bias_x,bias_y,bias_z\n");
        for ((t, q), b) in times.iter().zip(&errors).zip(&biases) {
            let heading = 2.0 * q.z.atan2(q.w);
            let incl = 2.0 * (q.w * q.w + q.z * q.z).sqrt().min(1.0).acos();
            let total = 2.0 * q.w.abs().min(1.0).acos();
            let _ = writeln!(
                text,
                "{t},{:.4},{:.4},{:.4},{},{},{}",
                total.to_degrees(),
                heading.to_degrees(),
                incl.to_degrees(),
                b.x,
                b.y,
                b.z
            );
        }
        if let Err(e) = std::fs::write(path, text) {
            eprintln!("{}: {e}", path.display());
        }
    }
    result
}

fn score(errors: &mut [DQuat], remove_heading: bool) -> Errors {
    if errors.is_empty() {
        return Errors::default();
    }
    for q in errors.iter_mut() {
        if q.w < 0.0 {
            *q = -*q;
        }
    }
    if remove_heading {
        let (mut s, mut c) = (0.0, 0.0);
        for q in errors.iter() {
            let h = 2.0 * q.z.atan2(q.w);
            s += h.sin();
            c += h.cos();
        }
        let offset = DQuat::from_rotation_z(-f64::atan2(s, c));
        for q in errors.iter_mut() {
            *q = offset * *q;
            if q.w < 0.0 {
                *q = -*q;
            }
        }
    }
    let (mut t2, mut h2, mut i2) = (0.0, 0.0, 0.0);
    for q in errors.iter() {
        let total = 2.0 * q.w.abs().min(1.0).acos();
        let heading = 2.0 * (q.z / q.w).abs().atan();
        let incl = 2.0 * (q.w * q.w + q.z * q.z).sqrt().min(1.0).acos();
        t2 += total * total;
        h2 += heading * heading;
        i2 += incl * incl;
    }
    let n = errors.len() as f64;
    Errors {
        total: (t2 / n).sqrt().to_degrees(),
        heading: (h2 / n).sqrt().to_degrees(),
        inclination: (i2 / n).sqrt().to_degrees(),
    }
}

fn trial_files(dir: &Path, wanted: &[String]) -> std::io::Result<Vec<PathBuf>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.to_string_lossy().ends_with(".csv.gz") || p.extension().is_some_and(|e| e == "csv")
        })
        .filter(|p| {
            let name = p
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            wanted.is_empty() || wanted.iter().any(|w| name.starts_with(w.as_str()))
        })
        .collect();
    files.sort();
    Ok(files)
}

fn trial_name(p: &Path) -> String {
    let name = p
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    name.trim_end_matches(".gz")
        .trim_end_matches(".csv")
        .to_owned()
}

/// One trial's errors per (filter, uses magnetometer).
type TrialResult = (String, Vec<(FilterKind, bool, Errors)>);

/// Evaluates every filter and mode on every trial; trials run on two threads.
fn run_all(args: &Args, files: &[PathBuf]) -> Vec<TrialResult> {
    // (trial, filter, mode) → errors; trials run on two threads.
    std::thread::scope(|scope| {
        let chunks: Vec<Vec<PathBuf>> = (0..2)
            .map(|k| files.iter().skip(k).step_by(2).cloned().collect())
            .collect();
        let handles: Vec<_> = chunks
            .into_iter()
            .map(|chunk| {
                let args = &args;
                scope.spawn(move || {
                    let mut out = Vec::new();
                    for path in chunk {
                        let rec = match mocap_fusion::read_recording(&path) {
                            Ok(r) => r,
                            Err(e) => {
                                eprintln!("{e}");
                                std::process::exit(1);
                            }
                        };
                        let mut row = Vec::new();
                        for &kind in &args.filters {
                            for use_mag in [true, false] {
                                let dump = args.dump_dir.as_ref().map(|d| {
                                    let mode = if use_mag { "9d" } else { "6d" };
                                    d.join(format!("{}_{kind}_{mode}.csv", trial_name(&path)))
                                });
                                let e = evaluate(
                                    &rec.samples,
                                    kind,
                                    &args.config,
                                    use_mag,
                                    dump.as_deref(),
                                );
                                row.push((kind, use_mag, e));
                            }
                        }
                        out.push((trial_name(&path), row));
                    }
                    out
                })
            })
            .collect();
        let mut all: Vec<_> = handles
            .into_iter()
            .flat_map(|h| h.join().unwrap_or_default())
            .collect();
        all.sort_by(|a, b| a.0.cmp(&b.0));
        all
    })
}

/// Prints one markdown table per filter and mode.
fn print_tables(filters: &[FilterKind], results: &[TrialResult]) {
    for &kind in filters {
        for use_mag in [true, false] {
            let mode = if use_mag {
                "9D"
            } else {
                "6D, mean heading offset removed"
            };
            println!("\n### {kind} {mode}\n");
            println!("| trial | total ° | heading ° | inclination ° |\n|---|---|---|---|");
            let mut sum = Errors::default();
            for (trial, row) in results {
                if let Some((_, _, e)) = row.iter().find(|(k, m, _)| *k == kind && *m == use_mag) {
                    println!(
                        "| {trial} | {:.2} | {:.2} | {:.2} |",
                        e.total, e.heading, e.inclination
                    );
                    sum.total += e.total;
                    sum.heading += e.heading;
                    sum.inclination += e.inclination;
                }
            }
            let n = results.len() as f64;
            println!(
                "| **mean of {}** | **{:.3}** | **{:.3}** | **{:.3}** |",
                results.len(),
                sum.total / n,
                sum.heading / n,
                sum.inclination / n
            );
        }
    }
    print_split_means(filters, results);
}

/// Trials on which the default parameters were chosen; the others are held out.
const TUNING_TRIALS: [&str; 4] = ["02_", "10_", "24_", "30_"];

/// Prints the means over the tuning trials, the held-out trials and all trials.
fn print_split_means(filters: &[FilterKind], results: &[TrialResult]) {
    println!(
        "\n### Means (total / heading / inclination, °)\n\n\
         | filter | tuning set | held-out set | all |\n|---|---|---|---|"
    );
    for &kind in filters {
        for use_mag in [true, false] {
            let mut cells = Vec::with_capacity(3);
            for subset in [Some(true), Some(false), None] {
                let (mut sum, mut n) = (Errors::default(), 0u32);
                for (trial, row) in results {
                    let tuning = TUNING_TRIALS.iter().any(|p| trial.starts_with(p));
                    if subset.is_some_and(|want| want != tuning) {
                        continue;
                    }
                    if let Some((_, _, e)) =
                        row.iter().find(|(k, m, _)| *k == kind && *m == use_mag)
                    {
                        sum.total += e.total;
                        sum.heading += e.heading;
                        sum.inclination += e.inclination;
                        n += 1;
                    }
                }
                let n = f64::from(n.max(1));
                cells.push(format!(
                    "{:.3} / {:.3} / {:.3}",
                    sum.total / n,
                    sum.heading / n,
                    sum.inclination / n
                ));
            }
            let mode = if use_mag { "9D" } else { "6D" };
            println!("| {kind} {mode} | {} |", cells.join(" | "));
        }
    }
}

fn main() -> ExitCode {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    if !args.data_dir.is_dir() {
        eprintln!(
            "data directory {} does not exist; point --data-dir at the BROAD trials",
            args.data_dir.display()
        );
        return ExitCode::from(1);
    }
    let files = match trial_files(&args.data_dir, &args.trials) {
        Ok(f) if !f.is_empty() => f,
        Ok(_) => {
            eprintln!("no trials (*.csv.gz) found in {}", args.data_dir.display());
            return ExitCode::from(1);
        }
        Err(e) => {
            eprintln!("{}: {e}", args.data_dir.display());
            return ExitCode::from(1);
        }
    };
    let results = run_all(&args, &files);
    print_tables(&args.filters, &results);
    ExitCode::SUCCESS
}
