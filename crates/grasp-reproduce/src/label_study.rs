//! The label claim at other input sizes (issue 18, item 4): the paper net with ggt, binary and
//! 2-D Gaussian labels on the synthetic scenes at each size of `--label-sizes` (the paper's is
//! 224 px), the same seeds, data and schedule at every size, and whether the ranking of the three
//! changes with the size. The quick study trains on [`LABEL_STUDY_SYNTH_TRAIN`] scenes (the main
//! matrix's until it moved to 480), so that its 224 px runs stay valid; otherwise its runs are the
//! main matrix's synthetic ones at another size.
use crate::matrix::{
    base_config, synthetic_data, Budget, RunResult, RunSpec, Variant, LABEL_STUDY_EPOCHS,
    LABEL_STUDY_SYNTH_TRAIN,
};
use crate::report::pct;
use crate::stats::{self, compare, Decoder, Verdict};
use grasp_train::DatasetKind;
use grasp_train::TrainConfig;
use std::fmt::Write as _;
use std::path::Path;

/// The three label modes, as configurations of the matrix.
pub const LABEL_VARIANTS: [Variant; 3] = [Variant::Paper, Variant::BinaryLabels, Variant::Gauss2dLabels];

/// The configuration every run of the study starts from (before its label mode, size and seed).
pub fn study_base(budget: Budget, work: &Path) -> TrainConfig {
    let mut c = base_config(budget, DatasetKind::Synthetic, work, work, work);
    if budget == Budget::Quick {
        synthetic_data(&mut c.experiment.data, LABEL_STUDY_SYNTH_TRAIN, work);
        // The study keeps stop 18's schedule (its 224 px runs took 75 minutes; not retrained).
        c.experiment.schedule.epochs = LABEL_STUDY_EPOCHS;
        c.experiment.schedule.stop_min_epochs = None;
    }
    c
}

/// The study's runs: every label mode, seed and size on the synthetic scenes. Seed by seed, so
/// that a study cut short (a 224 px run takes a quarter of an hour on 2 cores) has compared all
/// three label modes on its first seeds.
pub fn label_runs(budget: Budget, seeds: u64, sizes: &[usize], work: &Path) -> Vec<RunSpec> {
    let mut out = Vec::new();
    for &size in sizes {
        for seed in 0..seeds {
            for variant in LABEL_VARIANTS {
                let mut config = study_base(budget, work);
                variant.apply(&mut config);
                config.experiment.crop.size_px = size;
                config.experiment.seed = seed;
                out.push(RunSpec {
                    dataset: DatasetKind::Synthetic,
                    variant,
                    seed,
                    config,
                    size_px: Some(size),
                });
            }
        }
    }
    out
}

/// The label modes at one size ranked by success at J > 0.25 (decoder of training), best first,
/// with whether each step down is larger than the seeds' spread.
fn ranking(at: &[RunResult]) -> Option<(Vec<Variant>, String)> {
    let pick = stats::success(Decoder::Default);
    let mut scored: Vec<(Variant, stats::Spread)> = LABEL_VARIANTS
        .iter()
        .map(|&v| stats::metric(at, DatasetKind::Synthetic, v, &pick).map(|s| (v, s)))
        .collect::<Option<_>>()?;
    scored.sort_by(|a, b| b.1.mean.total_cmp(&a.1.mean));
    let mut text = format!("`{}` {}", scored[0].0.name(), pct(Some(scored[0].1)));
    for w in scored.windows(2) {
        let sep = if compare(&w[0].1, &w[1].1) == Verdict::Higher { " > " } else { " ≈ " };
        let _ = write!(text, "{sep}`{}` {}", w[1].0.name(), pct(Some(w[1].1)));
    }
    Some((scored.iter().map(|s| s.0).collect(), text))
}

/// The report's section: per size the three label modes and their ranking, then whether it
/// changes (`study`: the study's results).
pub(crate) fn section(out: &mut String, study: &[RunResult]) {
    let _ = writeln!(out, "## The label claim at other input sizes\n");
    if study.is_empty() {
        let _ = writeln!(out, "Not run in this invocation: `--label-sizes 96,112,224` trains the paper net with each label mode on the synthetic scenes at those sizes (9 runs a size; 224 px is about 4x the time of 112 px).\n");
        return;
    }
    let _ = writeln!(out, "The paper net with each label mode on the synthetic scenes; the same data, seeds and schedule at every size (the same 224 px window, resampled; in the quick budget {LABEL_STUDY_SYNTH_TRAIN} training scenes, the main matrix's until it moved to more, and the same 200 test scenes). Ranked by success at J > 0.25 (decoder of training): `>` a step larger than the seeds' spread, `≈` within it.\n");
    let mut sizes: Vec<usize> = study.iter().filter_map(|r| r.size_px).collect();
    sizes.sort_unstable();
    sizes.dedup();
    let _ = writeln!(out, "| input px | configuration | J > 0.25 | J > 0.45 | θ < 10° | runs |");
    let _ = writeln!(out, "|---|---|---|---|---|---|");
    let mut rankings = Vec::new();
    for size in sizes {
        let at: Vec<RunResult> = study.iter().filter(|r| r.size_px == Some(size)).cloned().collect();
        for v in LABEL_VARIANTS {
            let m = |pick: &dyn Fn(&RunResult) -> Option<f64>| {
                pct(stats::metric(&at, DatasetKind::Synthetic, v, pick))
            };
            let runs = at.iter().filter(|r| r.variant == v).count();
            let (j25, j45) =
                (stats::jaccard(Decoder::Default, "0.25"), stats::jaccard(Decoder::Default, "0.45"));
            let a10 = stats::angle(Decoder::Default, "10");
            let _ = writeln!(
                out,
                "| {size} | `{}` | {} | {} | {} | {runs} |",
                v.name(),
                m(&j25),
                m(&j45),
                m(&a10)
            );
        }
        if let Some(r) = ranking(&at) {
            rankings.push((size, r));
        }
    }
    let _ = writeln!(out);
    for (size, (_, text)) in &rankings {
        let _ = writeln!(out, "- {size} px: {text}");
    }
    let orders: Vec<&Vec<Variant>> = rankings.iter().map(|(_, (order, _))| order).collect();
    let verdict = match orders.as_slice() {
        [] | [_] => "not measurable: fewer than two sizes have all three label modes".to_string(),
        [first, rest @ ..] if rest.iter().all(|o| o == first) => "the same order at every size".to_string(),
        _ => "the order changes with the input size".to_string(),
    };
    let _ = writeln!(out, "- **Ranking across sizes: {verdict}** (by the means; read the spread above).\n");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_study_is_the_three_label_modes_at_each_size_with_every_seed() {
        let runs = label_runs(Budget::Quick, 3, &[112, 224], Path::new("/w"));
        assert_eq!(runs.len(), 2 * 3 * 3);
        let base = study_base(Budget::Quick, Path::new("/w"));
        let main = base_config(
            Budget::Quick,
            DatasetKind::Synthetic,
            Path::new("/w"),
            Path::new("/w"),
            Path::new("/w"),
        );
        for r in &runs {
            assert_eq!(r.config.experiment.crop.size_px, r.size_px.unwrap());
            assert_eq!(r.dataset, DatasetKind::Synthetic);
            // Only the size (and the variant's labels) differ between the study's runs.
            let mut same = r.config.clone();
            same.experiment.crop.size_px = base.experiment.crop.size_px;
            same.experiment.labels = base.experiment.labels;
            same.experiment.seed = base.experiment.seed;
            assert_eq!(crate::fingerprint(&same), crate::fingerprint(&base));
            assert_eq!(r.config.experiment.data.synth.count, LABEL_STUDY_SYNTH_TRAIN + 200);
        }
        // And the study's from the main matrix's by the number of scenes and the schedule's
        // length (stop 18's 12 epochs, patience from the start) only.
        assert_eq!(base.experiment.schedule.epochs, 12);
        let mut same = base.clone();
        same.experiment.data = main.experiment.data.clone();
        same.experiment.schedule.epochs = main.experiment.schedule.epochs;
        same.experiment.schedule.stop_min_epochs = main.experiment.schedule.stop_min_epochs;
        same.experiment.crop.size_px = main.experiment.crop.size_px;
        assert_eq!(crate::fingerprint(&same), crate::fingerprint(&main));
    }
}
