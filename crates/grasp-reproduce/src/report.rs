//! `docs/results/README.md` and its plots, from the runs' results.
use crate::claims::claims;
use crate::matrix::{Budget, RunResult, Variant, DATASETS};
use crate::stats::{self, Decoder, Spread, ANGLE_KEYS, JACCARD_KEYS};
use crate::{write_atomic, ReproduceError};
use grasp_train::{plots, DatasetKind, DeviceKind};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// What the report says about the invocation that made it.
#[derive(Clone, Debug)]
pub struct Context {
    pub command: String,
    pub budget: Budget,
    pub device: DeviceKind,
    pub wall_s: f64,
    pub seeds: u64,
}

pub(crate) fn pct(s: Option<Spread>) -> String {
    s.map_or("–".into(), |s| format!("{:.1} ± {:.1}", 100.0 * s.mean, 100.0 * s.std))
}

/// The code the report was made with: the commit, and `-dirty` when a tracked file outside the
/// report's own folder `dir` differs from it (the report's plots and JSON are rewritten before
/// this is asked, so they would always make it dirty).
fn code_version(dir: &Path) -> String {
    code_version_in(Path::new("."), dir)
}

/// [`code_version`] of the repository at `cwd` (`dir` relative to it).
fn code_version_in(cwd: &Path, dir: &Path) -> String {
    let git = |args: &[&str]| {
        std::process::Command::new("git")
            .current_dir(cwd)
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    let Some(head) = git(&["rev-parse", "--short", "HEAD"]) else {
        return grasp_train::checkpoint::code_version();
    };
    let exclude = format!(":(exclude){}", dir.display());
    match git(&["status", "--porcelain", "--untracked-files=no", "--", ".", &exclude]) {
        Some(changes) if changes.is_empty() => head,
        _ => format!("{head}-dirty"),
    }
}

fn cpu_model() -> String {
    let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let model = info.lines().find_map(|l| l.strip_prefix("model name")).and_then(|l| l.split(':').nth(1));
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    format!("{} ({cores} cores)", model.map_or("unknown CPU", str::trim))
}

/// `YYYY-MM-DD HH:MM UTC` without a date crate (days-from-civil, inverted).
fn utc_now() -> String {
    let secs =
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs()) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02} {:02}:{:02} UTC", rem / 3600, rem % 3600 / 60)
}

/// The runs trained on another device than this invocation's (merged from that device's
/// folder), one list per device; `None` when every run is this device's.
pub(crate) fn merged_runs(results: &[RunResult], device: DeviceKind) -> Option<String> {
    let mut by_device: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for r in results {
        let Some(theirs) = r.config().map(|c| c.runtime.device).filter(|d| *d != device) else { continue };
        let size = r.size_px.map_or(String::new(), |px| format!(" at {px} px"));
        by_device.entry(theirs.to_string()).or_default().push(format!(
            "{}{size} `{}` seed {}",
            r.dataset,
            r.variant.name(),
            r.seed
        ));
    }
    (!by_device.is_empty()).then(|| {
        let lists: Vec<String> = by_device
            .iter()
            .map(|(d, runs)| format!("on {d} ({} runs): {}", runs.len(), runs.join(", ")))
            .collect();
        format!(
            "- runs merged from another device (the same experiment, trained there): {}",
            lists.join("; ")
        )
    })
}

pub(crate) fn on_dataset(results: &[RunResult], d: DatasetKind) -> Vec<&RunResult> {
    results.iter().filter(|r| r.dataset == d).collect()
}

/// The images a configuration of `d` was tested on: one run's test part, or under
/// cross-validation its folds' together (every image once). `None` without runs on `d`.
pub(crate) fn test_images(results: &[RunResult], d: DatasetKind) -> Option<usize> {
    let rs = on_dataset(results, d);
    let r0 = rs.first()?;
    Some(match r0.config().and_then(|c| c.experiment.data.fold) {
        Some(_) => rs.iter().filter(|r| r.variant == r0.variant).map(|r| r.eval.summary.images).sum(),
        None => r0.eval.summary.images,
    })
}

/// Our rates beside the figures the paper's text gives ([`crate::paper`]).
fn beside_the_paper(out: &mut String, results: &[RunResult]) {
    let _ = writeln!(
        out,
        "## Beside the paper
"
    );
    let _ = writeln!(out, "The paper's figures as its text states them (tables I and II, and the one point of fig. 9 given in words); its fig. 9, 10 and 11 are plots whose images the shared copy of the paper does not carry, so no other point of them is read here. The paper trained on the full data sets (Cornell 885 images, Jacquard 54k) at 224 px for its schedule; ours are the runs above, so the gap is the budget's and the data's as much as the method's. Our Cornell runs are image-wise, Jacquard object-wise.\n");
    let _ = writeln!(out, "| data set | configuration | metric | the paper (read from the paper) | ours, decoder of training | ours, best guess |");
    let _ = writeln!(out, "|---|---|---|---|---|---|");
    for f in crate::paper::PAPER_FIGURES {
        let ours =
            |dec: Decoder| pct(stats::metric(results, f.dataset, f.variant, stats::jaccard(dec, f.jaccard)));
        let _ = writeln!(
            out,
            "| {} | `{}` | J > {}, θ < 30° | {:.1} ({}, {}) | {} | {} |",
            f.dataset,
            f.variant.name(),
            f.jaccard,
            100.0 * f.rate,
            f.split,
            f.source,
            ours(Decoder::Default),
            ours(Decoder::BestGuess)
        );
    }
    let _ = writeln!(out);
}

fn table(out: &mut String, results: &[RunResult], d: DatasetKind, dec: Decoder) {
    let head: Vec<String> = JACCARD_KEYS
        .iter()
        .map(|k| format!("J > {k}"))
        .chain(ANGLE_KEYS.iter().map(|k| format!("θ < {k}°")))
        .collect();
    let _ = writeln!(
        out,
        "| configuration | {} | centre on object | no grasp found | ms / image |",
        head.join(" | ")
    );
    let _ = writeln!(out, "|---|{}---|---|---|", "---|".repeat(head.len()));
    for v in Variant::ALL {
        let mut cells: Vec<String> =
            JACCARD_KEYS.iter().map(|k| pct(stats::metric(results, d, v, stats::jaccard(dec, k)))).collect();
        cells.extend(ANGLE_KEYS.iter().map(|k| pct(stats::metric(results, d, v, stats::angle(dec, k)))));
        cells.push(pct(stats::metric(results, d, v, |r| {
            dec.report(r).and_then(|e| e.summary.center_on_object_rate)
        })));
        cells.push(pct(stats::metric(results, d, v, stats::no_grasp(dec))));
        let ms = stats::metric(results, d, v, |r| dec.report(r).map(|e| e.ms_per_image));
        cells.push(ms.map_or("–".into(), |s| format!("{:.1}", s.mean)));
        let _ = writeln!(out, "| `{}` | {} |", v.name(), cells.join(" | "));
    }
}

fn mean_sweep(
    results: &[RunResult],
    d: DatasetKind,
    v: Variant,
    dec: Decoder,
    jaccard: bool,
) -> BTreeMap<String, f64> {
    let keys: &[&'static str] = if jaccard { &JACCARD_KEYS } else { &ANGLE_KEYS };
    keys.iter()
        .filter_map(|&k| {
            let pick = if jaccard {
                stats::metric(results, d, v, stats::jaccard(dec, k))
            } else {
                stats::metric(results, d, v, stats::angle(dec, k))
            };
            pick.map(|s| (k.to_string(), s.mean))
        })
        .collect()
}

fn plots_for(
    dir: &Path,
    results: &[RunResult],
    d: DatasetKind,
    dec: Decoder,
) -> Result<Vec<PathBuf>, ReproduceError> {
    let labels = [Variant::Paper, Variant::BinaryLabels, Variant::Gauss2dLabels, Variant::GrConvNet];
    let series = |jac: bool| -> Vec<(String, BTreeMap<String, f64>)> {
        labels.iter().map(|&v| (v.name().to_string(), mean_sweep(results, d, v, dec, jac))).collect()
    };
    let (mut js, as_) = (series(true), series(false));
    for v in labels {
        let pts = crate::paper::jaccard_points(d, v);
        if !pts.is_empty() {
            let map = pts.iter().map(|&(j, r)| (format!("{j:.2}"), r)).collect();
            js.push((format!("{} (read from the paper)", v.name()), map));
        }
    }
    let jr: Vec<(String, &BTreeMap<String, f64>)> = js.iter().map(|(n, m)| (n.clone(), m)).collect();
    let ar: Vec<(String, &BTreeMap<String, f64>)> = as_.iter().map(|(n, m)| (n.clone(), m)).collect();
    let name = match dec {
        Decoder::Default => d.name().to_string(),
        Decoder::BestGuess => format!("{}_best_guess", d.name()),
    };
    let jp = dir.join(format!("{name}_jaccard_sweep.png"));
    let ap = dir.join(format!("{name}_angle_sweep.png"));
    let bp = dir.join(format!("{name}_ablation.png"));
    plots::jaccard_sweep_plot(&jp, &jr).map_err(|e| ReproduceError::train("plotting", &jp, e))?;
    plots::angle_sweep_plot(&ap, &ar).map_err(|e| ReproduceError::train("plotting", &ap, e))?;
    let bars: Vec<(String, f64, Option<f64>)> = Variant::ALL
        .iter()
        .filter_map(|&v| {
            stats::metric(results, d, v, stats::success(dec))
                .map(|s| (v.name().to_string(), s.mean, Some(s.std)))
        })
        .collect();
    let title = format!("{}, {}: success at J > 0.25, θ < 30° (mean ± std)", d.name(), dec.describe());
    plots::bar_plot(&bp, &title, &bars).map_err(|e| ReproduceError::train("plotting", &bp, e))?;
    Ok(vec![jp, ap, bp])
}

/// The learning curves of a data set: validation success after each epoch, per configuration
/// the mean over the runs that trained that epoch (a converged run stops early).
fn curves_plot(dir: &Path, results: &[RunResult], d: DatasetKind) -> Result<PathBuf, ReproduceError> {
    let series: Vec<(String, Vec<(f64, f64)>)> = Variant::ALL
        .iter()
        .map(|&v| {
            let runs: Vec<&RunResult> = results.iter().filter(|r| r.dataset == d && r.variant == v).collect();
            let last = runs.iter().flat_map(|r| r.curve.iter().map(|p| p.epoch)).max().unwrap_or(0);
            let pts = (1..=last)
                .filter_map(|e| {
                    let at: Vec<f64> = runs
                        .iter()
                        .filter_map(|r| r.curve.iter().find(|p| p.epoch == e).and_then(|p| p.val_success))
                        .collect();
                    (!at.is_empty()).then(|| (e as f64, at.iter().sum::<f64>() / at.len() as f64))
                })
                .collect();
            (v.name().to_string(), pts)
        })
        .filter(|(_, pts): &(String, Vec<(f64, f64)>)| !pts.is_empty())
        .collect();
    let path = dir.join(format!("{}_learning_curves.png", d.name()));
    let title = format!("{}: validation success after each epoch (mean over runs)", d.name());
    plots::sweep_plot(&path, &title, "epoch", &series, false)
        .map_err(|e| ReproduceError::train("plotting", &path, e))?;
    Ok(path)
}

/// How a data set's runs were split and how long they trained, from the first run's settings.
fn setup_row(out: &mut String, results: &[RunResult], d: DatasetKind) {
    let rs = on_dataset(results, d);
    let (Some(r0), Some(images)) = (rs.first(), test_images(results, d)) else { return };
    let cfg = r0.config();
    let (size, window, prec, extra) = cfg.as_ref().map_or(("?".into(), "?".into(), "?".into(), 0), |c| {
        (
            c.experiment.crop.size_px.to_string(),
            c.experiment.crop.window_px.map_or(c.experiment.crop.size_px.to_string(), |w| format!("{w:.0}")),
            c.runtime.precision.name().to_string(),
            c.experiment.data.extra_synthetic,
        )
    });
    let wall = rs.iter().map(|r| r.train_wall_s).sum::<f64>() / rs.len() as f64;
    let split = cfg.as_ref().map_or("?".to_string(), |c| match c.experiment.data.fold {
        Some(f) => format!(
            "{}-fold cross-validation ({}-wise; run s tests fold s)",
            f.count, c.experiment.data.split
        ),
        None => format!(
            "{} split, {:.0}% train",
            c.experiment.data.split,
            100.0 * c.experiment.data.train_fraction
        ),
    });
    let epochs = cfg.as_ref().map_or("?".to_string(), |c| {
        let mean = rs.iter().map(|r| r.epochs as f64).sum::<f64>() / rs.len() as f64;
        let early = rs.iter().filter(|r| r.stopped_early).count();
        match c.experiment.schedule.stop_patience {
            Some(p) => format!(
                "{mean:.1} of at most {} (patience {p}{}; {early} of {} runs converged before the cap)",
                c.experiment.schedule.epochs,
                c.experiment.schedule.stop_min_epochs.map_or(String::new(), |m| format!(", from epoch {m}")),
                rs.len()
            ),
            None => c.experiment.schedule.epochs.to_string(),
        }
    });
    let _ = writeln!(
        out,
        "| {d} | {size} | {window} | {epochs} | {prec} | {split}, + {extra} synthetic | {images} | {wall:.0} s |"
    );
}

/// Writes `README.md`, `results.json` and the plots into `dir`; gives the README's path.
/// `study` holds the label study's runs ([`crate::label_study`]; `label_study.json`).
pub fn write(
    dir: &Path,
    results: &[RunResult],
    study: &[RunResult],
    ctx: &Context,
) -> Result<PathBuf, ReproduceError> {
    std::fs::create_dir_all(dir).map_err(|source| ReproduceError::io("create", dir, source))?;
    let mut out = String::new();
    let _ = writeln!(out, "# Reproducing the paper's claims\n");
    let _ =
        writeln!(out, "This page is the output of `grasp reproduce`; nothing in it was edited by hand.\n");
    let _ = writeln!(out, "- command: `{}`", ctx.command);
    let _ = writeln!(out, "- date: {}", utc_now());
    let _ = writeln!(out, "- code version: `{}`", code_version(dir));
    let _ = writeln!(
        out,
        "- machine: {}, libtorch threads {}, device {}",
        cpu_model(),
        tch::get_num_threads(),
        ctx.device
    );
    if let Some(line) = merged_runs(results, ctx.device) {
        let _ = writeln!(out, "{line}");
    }
    let _ = writeln!(
        out,
        "- wall time of this invocation: {:.1} min (runs reused from an earlier invocation take no time); training and evaluating the {} runs took {:.1} min in all",
        ctx.wall_s / 60.0,
        results.len(),
        results.iter().map(|r| r.train_wall_s).sum::<f64>() / 60.0
    );
    let _ = writeln!(out, "- seeds per configuration: {} (seed 0 .. {}); the split, data and schedule are the same for every seed and configuration of a data set", ctx.seeds, ctx.seeds - 1);
    let budget = match ctx.budget {
        Budget::Quick => "quick: a reduced schedule for a 2-core CPU (112 px inputs; synthetic runs train at most 12 epochs and end once the success on their 96 validation scenes has not improved for 4, the real samples' runs 10 epochs, their 2-3 validation images being too few to judge; bf16 mixed precision where the CPU computes it natively; the angle as cos/sin maps): far from the paper's 60 epochs at 224 px; the `full` budget is the paper's schedule, for a GPU",
        Budget::Full => "full: the paper's schedule (224 px, at most 60 epochs, ending after 10 without a better validation loss, Adam 1e-3, batch 8, the paper's K angle classes)",
    };
    let _ = writeln!(out, "- budget: {budget}\n");
    let _ = writeln!(out, "| data set | input px | crop window px | epochs trained | precision | train images (real + synthetic) | test images | mean train time / run |");
    let _ = writeln!(out, "|---|---|---|---|---|---|---|---|");
    for d in DATASETS {
        setup_row(&mut out, results, d);
    }
    let _ = writeln!(out, "\nRates are success rates in % (mean ± standard deviation over seeds; on the real samples the seeds are also the folds of the cross-validation, so the spread there includes which images were tested) on the held-apart test images; `J > t` at θ < 30°, `θ < a°` at J > 0.25 (SPEC.md's sweeps). With few test images one image is a large step: read the spread.\n");
    let _ = writeln!(out, "Configurations:\n");
    for v in Variant::ALL {
        let _ = writeln!(out, "- `{}`: {}", v.name(), v.describe());
    }
    for d in DATASETS {
        if on_dataset(results, d).is_empty() {
            continue;
        }
        let _ = writeln!(out, "\n## {d}\n");
        let curves = curves_plot(dir, results, d)?;
        let name = curves.file_name().and_then(|n| n.to_str()).unwrap_or_default();
        let _ = writeln!(out, "![{name}]({name})\n");
        for dec in [Decoder::Default, Decoder::BestGuess] {
            let _ = writeln!(out, "### {}\n", dec.describe());
            table(&mut out, results, d, dec);
            let files = plots_for(dir, results, d, dec)?;
            let _ = writeln!(out);
            for f in files {
                let name = f.file_name().and_then(|n| n.to_str()).unwrap_or_default();
                let _ = writeln!(out, "![{name}]({name})");
            }
            let _ = writeln!(out);
        }
    }
    let _ = writeln!(out);
    beside_the_paper(&mut out, results);
    crate::label_study::section(&mut out, study);
    claims(&mut out, results);
    let json = dir.join("results.json");
    write_atomic(&json, &crate::to_json(&json, results)?)?;
    let study_json = dir.join("label_study.json");
    write_atomic(&study_json, &crate::to_json(&study_json, study)?)?;
    let readme = dir.join("README.md");
    write_atomic(&readme, out.as_bytes())?;
    Ok(readme)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_now_is_a_plausible_date() {
        let s = utc_now();
        let year: i32 = s[..4].parse().unwrap();
        assert!((2024..2100).contains(&year), "{s}");
        assert_eq!(&s[4..5], "-");
        assert!(s.ends_with("UTC"));
    }

    #[test]
    fn the_code_version_is_dirty_for_changed_code_but_not_for_the_report_itself() {
        let repo = tempfile::tempdir().unwrap();
        let git = |args: &[&str]| {
            let ok = std::process::Command::new("git").current_dir(repo.path()).args(args).status().unwrap();
            assert!(ok.success(), "git {args:?}");
        };
        std::fs::create_dir(repo.path().join("results")).unwrap();
        std::fs::write(repo.path().join("code.rs"), "fn a() {}").unwrap();
        std::fs::write(repo.path().join("results/README.md"), "old").unwrap();
        git(&["init", "-q"]);
        git(&["add", "."]);
        git(&["-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "x"]);
        let (cwd, dir) = (repo.path(), Path::new("results"));
        let head = code_version_in(cwd, dir);
        assert!(!head.is_empty() && !head.ends_with("-dirty"), "{head}");
        std::fs::write(repo.path().join("results/README.md"), "new").unwrap();
        assert_eq!(code_version_in(cwd, dir), head, "the report's own folder is not the code");
        std::fs::write(repo.path().join("code.rs"), "fn b() {}").unwrap();
        assert_eq!(code_version_in(cwd, dir), format!("{head}-dirty"));
    }
}
