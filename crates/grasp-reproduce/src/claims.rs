//! The paper's three claims, each compared on every data set under both decoders, and their
//! verdicts: a difference counts only when it is larger than the seeds' spread.
use crate::matrix::{RunResult, Variant, DATASETS};
use crate::report::{pct, test_images};
use crate::stats::{self, compare, Decoder, Verdict};
use grasp_train::DatasetKind;
use std::collections::BTreeMap;
use std::fmt::Write as _;

fn word(v: Verdict) -> &'static str {
    match v {
        Verdict::Higher => "higher, by more than the spread",
        Verdict::Lower => "lower, by more than the spread",
        Verdict::WithinSpread => "within the spread",
        Verdict::OneRun => "one run on a side: not counted",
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

/// A data set's verdict from its comparisons; those with a single run on a side do not count.
fn verdict(all: &[Verdict]) -> &'static str {
    let vs: Vec<Verdict> = all.iter().copied().filter(|v| *v != Verdict::OneRun).collect();
    if vs.is_empty() {
        "not measurable here"
    } else if vs.iter().all(|v| *v == Verdict::Higher) {
        "reproduced"
    } else if vs.contains(&Verdict::Lower) {
        "not reproduced"
    } else if vs.contains(&Verdict::Higher) {
        "partly reproduced"
    } else {
        "not distinguishable at this budget (every difference counted is within the seeds' spread)"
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
        let Some(images) = test_images(results, d) else { continue };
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

pub(crate) fn claims(out: &mut String, results: &[RunResult]) {
    use Variant::*;
    let _ = writeln!(out, "## The claims\n");
    let _ = writeln!(out, "A difference counts only when the two means differ by more than the sum of their standard deviations over seeds, each side with two runs at least (a comparison with a single run on a side is listed but not counted: one run has no spread). A claim is *reproduced* on a data set when every comparison listed goes its way by more than the spread, *not reproduced* when one goes the other way by more than the spread, *partly reproduced* when some go its way and the rest are within the spread. Each comparison is made twice: with the decoder of training (a peak must exceed 0.2, as in GR-ConvNet's evaluation, so a net whose quality map is still faint finds no grasp; the column *no grasp found* counts those images) and with every image's best peak (where the net points, however faint).\n");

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn verdict_needs_every_comparison_higher() {
        use Verdict::*;
        assert_eq!(verdict(&[Higher, Higher]), "reproduced");
        assert_eq!(verdict(&[Higher, Lower]), "not reproduced");
        assert_eq!(verdict(&[Higher, WithinSpread]), "partly reproduced");
        assert!(verdict(&[WithinSpread]).starts_with("not distinguishable"));
        assert_eq!(verdict(&[]), "not measurable here");
        assert_eq!(verdict(&[Higher, OneRun]), "reproduced");
        assert_eq!(verdict(&[OneRun, OneRun]), "not measurable here");
    }

    /// The module claim with `no-dcn` trained once: its comparison is listed, marked, and left out
    /// of the verdict, which then rests on `no-glff` alone (three seeds far below `paper`'s).
    #[test]
    fn a_comparison_with_one_run_is_listed_but_not_counted() {
        use crate::test_support::run_result;
        let d = DatasetKind::Synthetic;
        let mut results: Vec<RunResult> =
            (0..3).map(|s| run_result(d, Variant::Paper, s, 0.80 + 0.01 * s as f64)).collect();
        results.push(run_result(d, Variant::NoDcn, 0, 0.10));
        let only_dcn = [Comparison { other: Variant::NoDcn, label: "success", pick: at_default }];
        let mut out = String::new();
        claim(&mut out, &results, &only_dcn);
        assert!(out.contains("vs `no-dcn` 10.0 (one run) (one run on a side: not counted)"), "{out}");
        assert!(out.contains("verdict: **not measurable here**"), "{out}");

        results.extend((0..3).map(|s| run_result(d, Variant::NoGlff, s, 0.50 + 0.01 * s as f64)));
        let both = [
            Comparison { other: Variant::NoDcn, label: "success", pick: at_default },
            Comparison { other: Variant::NoGlff, label: "success", pick: at_default },
        ];
        let mut out = String::new();
        claim(&mut out, &results, &both);
        assert!(out.contains("verdict: **reproduced**"), "{out}");
    }
}
