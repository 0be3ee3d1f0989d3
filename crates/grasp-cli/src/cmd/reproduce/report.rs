//! `docs/results/README.md` and its plots, from the runs' results.
use super::matrix::{Budget, RunResult, Variant, DATASETS};
use super::stats::{self, compare, Decoder, Spread, Verdict, ANGLE_KEYS, JACCARD_KEYS};
use anyhow::Context as _;
use grasp_train::{plots, DatasetKind, DeviceKind};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

pub struct Context {
    pub command: String,
    pub budget: Budget,
    pub device: DeviceKind,
    pub wall_s: f64,
    pub seeds: u64,
}

fn pct(s: Option<Spread>) -> String {
    s.map_or("–".into(), |s| format!("{:.1} ± {:.1}", 100.0 * s.mean, 100.0 * s.std))
}

fn git_describe() -> String {
    std::process::Command::new("git")
        .args(["describe", "--always", "--dirty", "--tags"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(grasp_train::checkpoint::code_version)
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

fn on_dataset(results: &[RunResult], d: DatasetKind) -> Vec<&RunResult> {
    results.iter().filter(|r| r.dataset == d).collect()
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
) -> anyhow::Result<Vec<PathBuf>> {
    let labels = [Variant::Paper, Variant::BinaryLabels, Variant::Gauss2dLabels, Variant::GrConvNet];
    let series = |jac: bool| -> Vec<(String, BTreeMap<String, f64>)> {
        labels.iter().map(|&v| (v.name().to_string(), mean_sweep(results, d, v, dec, jac))).collect()
    };
    let (js, as_) = (series(true), series(false));
    let jr: Vec<(String, &BTreeMap<String, f64>)> = js.iter().map(|(n, m)| (n.clone(), m)).collect();
    let ar: Vec<(String, &BTreeMap<String, f64>)> = as_.iter().map(|(n, m)| (n.clone(), m)).collect();
    let name = match dec {
        Decoder::Default => d.name().to_string(),
        Decoder::BestGuess => format!("{}_best_guess", d.name()),
    };
    let jp = dir.join(format!("{name}_jaccard_sweep.png"));
    let ap = dir.join(format!("{name}_angle_sweep.png"));
    let bp = dir.join(format!("{name}_ablation.png"));
    plots::jaccard_sweep_plot(&jp, &jr)?;
    plots::angle_sweep_plot(&ap, &ar)?;
    let bars: Vec<(String, f64, Option<f64>)> = Variant::ALL
        .iter()
        .filter_map(|&v| {
            stats::metric(results, d, v, stats::success(dec))
                .map(|s| (v.name().to_string(), s.mean, Some(s.std)))
        })
        .collect();
    let title = format!("{}, {}: success at J > 0.25, θ < 30° (mean ± std)", d.name(), dec.describe());
    plots::bar_plot(&bp, &title, &bars)?;
    Ok(vec![jp, ap, bp])
}

fn word(v: Verdict) -> &'static str {
    match v {
        Verdict::Higher => "higher, by more than the spread",
        Verdict::Lower => "lower, by more than the spread",
        Verdict::WithinSpread => "within the spread",
    }
}

fn cmp_line(
    results: &[RunResult],
    d: DatasetKind,
    a: Variant,
    b: Variant,
    label: &str,
    pick: &dyn Fn(&RunResult) -> Option<f64>,
) -> Option<(Verdict, String)> {
    let sa = stats::metric(results, d, a, pick)?;
    let sb = stats::metric(results, d, b, pick)?;
    let v = compare(&sa, &sb);
    Some((
        v,
        format!(
            "{label}: `{}` {} vs `{}` {} ({})",
            a.name(),
            pct(Some(sa)),
            b.name(),
            pct(Some(sb)),
            word(v)
        ),
    ))
}

fn verdict(vs: &[Verdict]) -> &'static str {
    if vs.is_empty() {
        "not measurable here"
    } else if vs.iter().all(|v| *v == Verdict::Higher) {
        "reproduced"
    } else if vs.contains(&Verdict::Lower) {
        "not reproduced"
    } else if vs.contains(&Verdict::Higher) {
        "partly reproduced"
    } else {
        "not distinguishable at this budget (every difference is within the seeds' spread)"
    }
}

/// One claim's verdict on each data set, and the sentence that sums them up.
fn summary(per_dataset: &[(DatasetKind, &'static str)]) -> String {
    let mut by_verdict: BTreeMap<&str, Vec<String>> = BTreeMap::new();
    for (d, v) in per_dataset {
        by_verdict.entry(v).or_default().push(d.to_string());
    }
    let parts: Vec<String> = by_verdict.iter().map(|(v, ds)| format!("{v} on {}", ds.join(", "))).collect();
    format!("**{}**", parts.join("; "))
}

type Pick = Box<dyn Fn(&RunResult) -> Option<f64>>;

/// One comparison of a claim: `paper` against `other` at one metric, under a given decoder.
struct Comparison {
    other: Variant,
    label: &'static str,
    pick: fn(Decoder) -> Pick,
}

fn at_default(dec: Decoder) -> Pick {
    Box::new(stats::success(dec))
}
fn at_j45(dec: Decoder) -> Pick {
    Box::new(stats::jaccard(dec, "0.45"))
}
fn at_a10(dec: Decoder) -> Pick {
    Box::new(stats::angle(dec, "10"))
}
fn keep_j(dec: Decoder) -> Pick {
    Box::new(stats::retention(dec, stats::Sweep::Jaccard, "0.45"))
}
fn keep_a(dec: Decoder) -> Pick {
    Box::new(stats::retention(dec, stats::Sweep::Angle, "10"))
}

/// Every data set's comparisons under both decoders, their verdicts, and the summing-up lines.
/// Below this many test images one image moves a rate by more than 5 points: the spread rule
/// still runs, but a verdict from so few images is not called.
const MIN_TEST_IMAGES: usize = 20;
const TOO_FEW: &str = "not measurable here (fewer than 20 test images)";

fn claim(out: &mut String, results: &[RunResult], comparisons: &[Comparison]) {
    let decoders = [Decoder::Default, Decoder::BestGuess];
    let mut verdicts: Vec<Vec<(DatasetKind, &'static str)>> = vec![Vec::new(); decoders.len()];
    for d in DATASETS {
        let Some(images) = on_dataset(results, d).first().map(|r| r.eval.summary.images) else { continue };
        let _ = writeln!(out, "- **{d}** ({images} test images):");
        for (k, dec) in decoders.into_iter().enumerate() {
            let _ = writeln!(out, "  - {}:", dec.describe());
            let mut vs = Vec::new();
            for c in comparisons {
                let pick = (c.pick)(dec);
                if let Some((v, line)) = cmp_line(results, d, Variant::Paper, c.other, c.label, &*pick) {
                    vs.push(v);
                    let _ = writeln!(out, "    - {line}");
                }
            }
            if images < MIN_TEST_IMAGES {
                let step = 100.0 / images.max(1) as f64;
                let _ = writeln!(
                    out,
                    "    - verdict: **{TOO_FEW}**: one image is {step:.1} points; by the spread rule alone: {}",
                    verdict(&vs)
                );
                verdicts[k].push((d, TOO_FEW));
            } else {
                let _ = writeln!(out, "    - verdict: **{}**", verdict(&vs));
                verdicts[k].push((d, verdict(&vs)));
            }
        }
    }
    let _ = writeln!(out);
    for (dec, vs) in decoders.iter().zip(&verdicts) {
        let _ = writeln!(out, "- In short, {}: {}.", dec.describe(), summary(vs));
    }
}

fn claims(out: &mut String, results: &[RunResult]) {
    use Variant::*;
    let _ = writeln!(out, "## The claims\n");
    let _ = writeln!(out, "A difference counts only when the two means differ by more than the sum of their standard deviations over seeds. A claim is *reproduced* on a data set when every comparison listed goes its way by more than the spread, *not reproduced* when one goes the other way by more than the spread, *partly reproduced* when some go its way and the rest are within the spread. Each comparison is made twice: with the decoder of training (a peak must exceed 0.2, as in GR-ConvNet's evaluation, so a net whose quality map is still faint finds no grasp; the column *no grasp found* counts those images) and with every image's best peak (where the net points, however faint).\n");

    let _ =
        writeln!(out, "### 1. Gaussian-guided labels keep accuracy as the thresholds tighten (fig. 9, 10)\n");
    let _ = writeln!(out, "Compared: the paper net with its labels (`paper`) against the same net with binary and with 2-D Gaussian labels, at the strictest thresholds of the sweeps, and by *retention*: the share of the successes at J > 0.25 (θ < 30°) still counted at J > 0.45 (θ < 10°).\n");
    let mut labels = Vec::new();
    for other in [BinaryLabels, Gauss2dLabels] {
        labels.push(Comparison { other, label: "J > 0.45", pick: at_j45 });
        labels.push(Comparison { other, label: "θ < 10°", pick: at_a10 });
        labels.push(Comparison { other, label: "retention J 0.25 → 0.45", pick: keep_j });
        labels.push(Comparison { other, label: "retention θ 30° → 10°", pick: keep_a });
    }
    claim(out, results, &labels);

    let _ = writeln!(out, "\n### 2. Each module adds accuracy (fig. 11)\n");
    let _ = writeln!(out, "Compared: the paper net against itself with one part removed or replaced, at the default J > 0.25, θ < 30°.\n");
    let modules: Vec<Comparison> = [NoDcn, NoGlff, SingleScale, BinaryLabels]
        .into_iter()
        .map(|other| Comparison { other, label: "success", pick: at_default })
        .collect();
    claim(out, results, &modules);

    let _ = writeln!(out, "\n### 3. The paper net beats GR-ConvNet\n");
    let _ = writeln!(out, "Compared: `paper` against GR-ConvNet3 of the same width, trained on the same data for the same epochs.\n");
    let baseline = [
        Comparison { other: GrConvNet, label: "J > 0.25", pick: at_default },
        Comparison { other: GrConvNet, label: "J > 0.45", pick: at_j45 },
        Comparison { other: GrConvNet, label: "θ < 10°", pick: at_a10 },
    ];
    claim(out, results, &baseline);
}

pub fn write(dir: &Path, results: &[RunResult], ctx: &Context) -> anyhow::Result<PathBuf> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut out = String::new();
    let _ = writeln!(out, "# Reproducing the paper's claims\n");
    let _ =
        writeln!(out, "This page is the output of `grasp reproduce`; nothing in it was edited by hand.\n");
    let _ = writeln!(out, "- command: `{}`", ctx.command);
    let _ = writeln!(out, "- date: {}", utc_now());
    let _ = writeln!(out, "- code version: `{}`", git_describe());
    let _ = writeln!(
        out,
        "- machine: {}, libtorch threads {}, device {}",
        cpu_model(),
        tch::get_num_threads(),
        ctx.device
    );
    let _ = writeln!(
        out,
        "- wall time of this invocation: {:.1} min (runs reused from an earlier invocation take no time); training and evaluating the {} runs took {:.1} min in all",
        ctx.wall_s / 60.0,
        results.len(),
        results.iter().map(|r| r.train_wall_s).sum::<f64>() / 60.0
    );
    let _ = writeln!(out, "- seeds per configuration: {} (seed 0 .. {}); the split, data and schedule are the same for every seed and configuration of a data set", ctx.seeds, ctx.seeds - 1);
    let budget = match ctx.budget {
        Budget::Quick => "quick: a reduced schedule for a 2-core CPU (smaller input, few epochs, bf16 mixed precision): far from the paper's 60 epochs at 224 px, so absolute rates are low and differences small; the `full` budget is the paper's schedule, for a GPU",
        Budget::Full => "full: the paper's schedule (224 px, 60 epochs, Adam 1e-3, batch 8)",
    };
    let _ = writeln!(out, "- budget: {budget}\n");
    let _ = writeln!(out, "| data set | input px | crop window px | epochs | precision | train images (real + synthetic) | test images | mean train time / run |");
    let _ = writeln!(out, "|---|---|---|---|---|---|---|---|");
    for d in DATASETS {
        let rs = on_dataset(results, d);
        let Some(r0) = rs.first() else { continue };
        let cfg: Option<grasp_train::TrainConfig> = serde_json::from_str(&r0.fingerprint).ok();
        let (size, window, prec, extra) = cfg.as_ref().map_or(("?".into(), "?".into(), "?".into(), 0), |c| {
            (
                c.size.to_string(),
                c.window_px.map_or(c.size.to_string(), |w| format!("{w:.0}")),
                c.precision.name().to_string(),
                c.data.extra_synthetic,
            )
        });
        let wall = rs.iter().map(|r| r.train_wall_s).sum::<f64>() / rs.len() as f64;
        let split = cfg.as_ref().map_or("?".to_string(), |c| {
            format!("{} split, {:.0}% train", c.data.split, 100.0 * c.data.train_fraction)
        });
        let _ = writeln!(
            out,
            "| {d} | {size} | {window} | {} | {prec} | {split}, + {extra} synthetic | {} | {wall:.0} s |",
            r0.epochs, r0.eval.summary.images
        );
    }
    let _ = writeln!(out, "\nRates are success rates in % (mean ± standard deviation over seeds) on the held-apart test images; `J > t` at θ < 30°, `θ < a°` at J > 0.25 (SPEC.md's sweeps). With few test images one image is a large step: read the spread.\n");
    let _ = writeln!(out, "Configurations:\n");
    for v in Variant::ALL {
        let _ = writeln!(out, "- `{}`: {}", v.name(), v.describe());
    }
    for d in DATASETS {
        if on_dataset(results, d).is_empty() {
            continue;
        }
        let _ = writeln!(out, "\n## {d}\n");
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
    claims(&mut out, results);
    let json = dir.join("results.json");
    super::write_atomic(&json, &serde_json::to_vec_pretty(results)?)?;
    let readme = dir.join("README.md");
    super::write_atomic(&readme, out.as_bytes())?;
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
    fn verdict_needs_every_comparison_higher() {
        use Verdict::*;
        assert_eq!(verdict(&[Higher, Higher]), "reproduced");
        assert_eq!(verdict(&[Higher, Lower]), "not reproduced");
        assert_eq!(verdict(&[Higher, WithinSpread]), "partly reproduced");
        assert!(verdict(&[WithinSpread]).starts_with("not distinguishable"));
        assert_eq!(verdict(&[]), "not measurable here");
    }
}
