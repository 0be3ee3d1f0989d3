//! `docs/results/README.md` and its plots, from the runs' results.
use crate::claims::claims;
use crate::matrix::{Budget, RunResult, Variant, DATASETS};
use crate::stats::{self, Decoder, Spread, ANGLE_KEYS, JACCARD_KEYS};
use crate::{write_atomic, ReproduceError};
use grasp_train::{plots, DatasetKind, DeviceKind};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

pub(crate) mod convergence;
mod provenance;
use provenance::{code_version, utc_now};
pub(crate) use provenance::{machine, merged_runs};

/// What the report says about the invocation that made it.
#[derive(Clone, Debug)]
pub struct Context {
    pub command: String,
    pub budget: Budget,
    pub device: DeviceKind,
    pub wall_s: f64,
    pub seeds: u64,
    /// The multi-scale loss's weighting of its scales (the multi-scale nets' runs only).
    pub scale_loss: grasp_net::ScaleWeights,
    /// The selected runs not finished anywhere (`--report-only`), named in the report.
    pub unfinished: Vec<crate::Planned>,
}

/// A rate in % with its seeds' spread; a single run has no spread, so it says so rather than
/// print "± 0.0", which would read as a measured agreement of seeds.
pub(crate) fn pct(s: Option<Spread>) -> String {
    match s {
        None => "–".into(),
        Some(s) if s.n == 1 => format!("{:.1} (one run)", 100.0 * s.mean),
        Some(s) => format!("{:.1} ± {:.1}", 100.0 * s.mean, 100.0 * s.std),
    }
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

/// Validation success after each epoch, the mean over the `runs` that trained that epoch (a
/// converged run stops early); epochs on the x axis, for [`plots::learning_curves_plot`].
pub(crate) fn mean_curve(runs: &[&RunResult]) -> Vec<(f64, f64)> {
    let last = runs.iter().flat_map(|r| r.curve.iter().map(|p| p.epoch)).max().unwrap_or(0);
    (1..=last)
        .filter_map(|e| {
            let at: Vec<f64> = runs
                .iter()
                .filter_map(|r| r.curve.iter().find(|p| p.epoch == e).and_then(|p| p.val_success))
                .collect();
            (!at.is_empty()).then(|| (e as f64, at.iter().sum::<f64>() / at.len() as f64))
        })
        .collect()
}

/// A learning-curve plot of `series` (name, [`mean_curve`]) at `path`, series without a point left out.
pub(crate) fn curves_png(
    path: &Path,
    title: &str,
    series: Vec<(String, Vec<(f64, f64)>)>,
) -> Result<(), ReproduceError> {
    let series: Vec<_> = series.into_iter().filter(|(_, pts)| !pts.is_empty()).collect();
    plots::learning_curves_plot(path, title, &series).map_err(|e| ReproduceError::train("plotting", path, e))
}

/// The learning curves of a data set: per configuration its runs' [`mean_curve`].
fn curves_plot(dir: &Path, results: &[RunResult], d: DatasetKind) -> Result<PathBuf, ReproduceError> {
    let series = Variant::ALL
        .iter()
        .map(|&v| {
            let runs: Vec<&RunResult> = results.iter().filter(|r| r.dataset == d && r.variant == v).collect();
            (v.name().to_string(), mean_curve(&runs))
        })
        .collect();
    let path = dir.join(format!("{}_learning_curves.png", d.name()));
    let title = format!("{}: validation success after each epoch (mean over runs)", d.name());
    curves_png(&path, &title, series)?;
    Ok(path)
}

/// The precisions the runs trained in: one name, or with their counts when runs made on
/// different machines differ (bf16 where the CPU computes it natively, fp32 elsewhere).
fn precisions(rs: &[&RunResult]) -> String {
    let mut counts: BTreeMap<&str, usize> = BTreeMap::new();
    for r in rs {
        *counts.entry(r.config().map_or("?", |c| c.runtime.precision.name())).or_default() += 1;
    }
    match counts.len() {
        1 => counts.keys().next().map_or(String::new(), |p| p.to_string()),
        _ => counts.iter().map(|(p, n)| format!("{p} ({n} runs)")).collect::<Vec<_>>().join(", "),
    }
}

/// How a data set's runs were split and how long they trained, from the first run's settings.
fn setup_row(out: &mut String, results: &[RunResult], d: DatasetKind) {
    let rs = on_dataset(results, d);
    let (Some(r0), Some(images)) = (rs.first(), test_images(results, d)) else { return };
    let cfg = r0.config();
    let (size, window, extra) = cfg.as_ref().map_or(("?".into(), "?".into(), 0), |c| {
        (
            c.experiment.crop.size_px.to_string(),
            c.experiment.crop.window_px.map_or(c.experiment.crop.size_px.to_string(), |w| format!("{w:.0}")),
            c.experiment.data.extra_synthetic,
        )
    });
    let prec = precisions(&rs);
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
                "{mean:.1} of at most {} (patience {p}{}; {early} of {} runs converged before the cap{})",
                c.experiment.schedule.epochs,
                c.experiment.schedule.stop_min_epochs.map_or(String::new(), |m| format!(", from epoch {m}")),
                rs.len(),
                convergence::at_cap_note(&rs, p),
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
        machine(),
        tch::get_num_threads(),
        ctx.device
    );
    if let Some(line) = merged_runs(results.iter().chain(study), ctx.device, &machine()) {
        let _ = writeln!(out, "{line}");
    }
    if let Some(line) = provenance::unfinished_runs(&ctx.unfinished, results.len() + study.len()) {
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
    let budget = ctx.budget.describe();
    let weights = match ctx.scale_loss {
        grasp_net::ScaleWeights::Equal => {
            "each scale's mean loss, the three scales weighed alike (1 : 1 : 1)"
        }
        grasp_net::ScaleWeights::Pixels => {
            "each scale by its pixel count (16 : 4 : 1 for S, S/2, S/4: eq. 15's sum over a scale's pixels)"
        }
    };
    let _ = writeln!(out, "- budget: {budget}");
    let _ = writeln!(out, "- multi-scale loss (`--scale-loss {}`): {weights}\n", ctx.scale_loss);
    let _ = writeln!(out, "| data set | input px | crop window px | epochs trained | precision | train images (real + synthetic) | test images | mean train time / run |");
    let _ = writeln!(out, "|---|---|---|---|---|---|---|---|");
    for d in DATASETS {
        setup_row(&mut out, results, d);
    }
    let _ = writeln!(out, "\nRates are success rates in % (mean ± standard deviation over seeds, or \"(one run)\" where a single seed ran; on the real samples the seeds are also the folds of the cross-validation, so the spread there includes which images were tested) on the held-apart test images; `J > t` at θ < 30°, `θ < a°` at J > 0.25 (SPEC.md's sweeps). With few test images one image is a large step: read the spread.\n");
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
    crate::label_study::section(&mut out, dir, study)?;
    claims(&mut out, results);
    let json = dir.join("results.json");
    write_atomic(&json, &crate::to_json(&json, results)?)?;
    let study_json = dir.join("label_study.json");
    write_atomic(&study_json, &crate::to_json(&study_json, study)?)?;
    let readme = dir.join("README.md");
    write_atomic(&readme, out.as_bytes())?;
    Ok(readme)
}
