//! The label claim at other input sizes (issue 18, item 4): the paper net with ggt, binary and
//! 2-D Gaussian labels on the synthetic scenes at each size of `--label-sizes` (the paper's is
//! 224 px), the same seeds, data and schedule at every size, and whether the ranking of the three
//! changes with the size. Its runs are the main matrix's synthetic ones at another size (since
//! stop 29; before, the quick study trained stop 18's 240 scenes for 12 epochs, where some of its
//! nets had not learned: 0-71 % at every size), so at the matrix's own size (112 px) they are the
//! matrix's runs, reused from the bank, and the study's verdict is between converged nets.
use crate::matrix::{base_config, Budget, RunResult, RunSpec, Variant};
use crate::report::{convergence, curves_png, mean_curve, pct};
use crate::stats::{self, compare, Decoder, Verdict};
use crate::ReproduceError;
use grasp_train::DatasetKind;
use grasp_train::TrainConfig;
use std::fmt::Write as _;
use std::path::Path;

/// The three label modes, as configurations of the matrix.
pub const LABEL_VARIANTS: [Variant; 3] = [Variant::Paper, Variant::BinaryLabels, Variant::Gauss2dLabels];

/// The configuration every run of the study starts from (before its label mode, size and seed):
/// the main matrix's synthetic one.
pub fn study_base(budget: Budget, work: &Path) -> TrainConfig {
    base_config(budget, DatasetKind::Synthetic, work, work, work)
}

/// The study's runs: every label mode, seed and size on the synthetic scenes. Seed by seed, so
/// that a study cut short (a 224 px run is about 4x a 112 px one) has compared all three label
/// modes on its first seeds.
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

/// The label modes at one size with their success at J > 0.25 (decoder of training), best first.
type Ranked = Vec<(Variant, stats::Spread)>;

/// The label modes at one size ranked by success at J > 0.25 (decoder of training), best first
/// (`None` unless all three have a result there).
fn ranking(at: &[RunResult]) -> Option<Ranked> {
    let pick = stats::success(Decoder::Default);
    let mut scored: Ranked = LABEL_VARIANTS
        .iter()
        .map(|&v| stats::metric(at, DatasetKind::Synthetic, v, &pick).map(|s| (v, s)))
        .collect::<Option<_>>()?;
    scored.sort_by(|a, b| b.1.mean.total_cmp(&a.1.mean));
    Some(scored)
}

/// Whether `a` is above `b` by more than the seeds' spread (`compare` wants two seeds a side).
fn clearly_above(a: &stats::Spread, b: &stats::Spread) -> bool {
    compare(a, b) == Verdict::Higher
}

/// A ranking as text, with whether each step down is larger than the seeds' spread.
fn ranking_text(scored: &Ranked) -> String {
    let mut text = format!("`{}` {}", scored[0].0.name(), pct(Some(scored[0].1)));
    for w in scored.windows(2) {
        let sep = if clearly_above(&w[0].1, &w[1].1) { " > " } else { " ≈ " };
        let _ = write!(text, "{sep}`{}` {}", w[1].0.name(), pct(Some(w[1].1)));
    }
    text
}

/// Whether the ranking changes between sizes (`(size_px, ranking)`, one a size). A change counts
/// only where two label modes swap places by more than the seeds' spread at both sizes; a swap of
/// the means within the spread is told apart from it. A size with a single run of a label mode
/// has no spread there, so nothing is measured until each mode has two runs at every size (the
/// claims' rule, `stats::compare`).
fn across_sizes(sized: &[(usize, Ranked)]) -> String {
    let lone: Vec<String> = sized
        .iter()
        .filter(|(_, r)| r.iter().any(|(_, s)| s.n < 2))
        .map(|(size, _)| format!("{size} px"))
        .collect();
    if sized.len() >= 2 && !lone.is_empty() {
        return format!(
            "not measurable yet: a label mode has a single run at {} (a ranking needs two runs a mode)",
            lone.join(" and ")
        );
    }
    let rankings: Vec<&Ranked> = sized.iter().map(|(_, r)| r).collect();
    let order = |r: &Ranked| r.iter().map(|(v, _)| *v).collect::<Vec<_>>();
    match rankings.as_slice() {
        [] | [_] => return "not measurable: fewer than two sizes have all three label modes".into(),
        [first, rest @ ..] if rest.iter().all(|r| order(r) == order(first)) => {
            return "the same order at every size".into()
        }
        _ => {}
    }
    let spread = |r: &Ranked, v: Variant| r.iter().find(|(w, _)| *w == v).map(|(_, s)| *s);
    let above = |r: &Ranked, u: Variant, v: Variant| match (spread(r, u), spread(r, v)) {
        (Some(a), Some(b)) => clearly_above(&a, &b),
        _ => false,
    };
    let swapped = LABEL_VARIANTS.iter().any(|&u| {
        LABEL_VARIANTS
            .iter()
            .any(|&v| rankings.iter().any(|a| above(a, u, v)) && rankings.iter().any(|b| above(b, v, u)))
    });
    if swapped {
        "the order changes with the input size, beyond the seeds' spread".into()
    } else {
        "the means' order changes with the input size, but within the seeds' spread: not distinguishable"
            .into()
    }
}

/// The epochs each run trained, by seed, and how it ended: "18 (patience), 24 (cap)".
fn epochs_text(runs: &[&RunResult]) -> String {
    let mut runs = runs.to_vec();
    runs.sort_by_key(|r| r.seed);
    let each: Vec<String> = runs
        .iter()
        .map(|r| format!("{} ({})", r.epochs, if r.stopped_early { "patience" } else { "cap" }))
        .collect();
    if each.is_empty() {
        "–".into()
    } else {
        each.join(", ")
    }
}

/// The report's section: per size the three label modes, their epochs and ranking, the learning
/// curves (`label_study_learning_curves.png` in `dir`), then whether the ranking changes (`study`:
/// the study's results).
pub(crate) fn section(out: &mut String, dir: &Path, study: &[RunResult]) -> Result<(), ReproduceError> {
    let _ = writeln!(out, "## The label claim at other input sizes\n");
    if study.is_empty() {
        let _ = writeln!(out, "Not run in this invocation: `--label-sizes 112,224` compares the paper net's three label modes on the synthetic scenes at those sizes (9 runs a size, the main matrix's at another size: at 112 px its own runs; 224 px is about 4x the time of 112 px).\n");
        return Ok(());
    }
    let _ = writeln!(out, "The paper net with each label mode on the synthetic scenes; the same data, seeds and schedule at every size (the same 224 px window, resampled; the main matrix's synthetic data, schedule and 200 test scenes, so at the matrix's size the runs are its own). Ranked by success at J > 0.25 (decoder of training): `>` a step larger than the seeds' spread, `≈` within it. *Epochs* are each seed's, ended by patience or at the cap.\n");
    let mut sizes: Vec<usize> = study.iter().filter_map(|r| r.size_px).collect();
    sizes.sort_unstable();
    sizes.dedup();
    let _ = writeln!(out, "| input px | configuration | J > 0.25 | J > 0.45 | θ < 10° | runs | epochs |");
    let _ = writeln!(out, "|---|---|---|---|---|---|---|");
    let mut rankings = Vec::new();
    let mut curves = Vec::new();
    for &size in &sizes {
        let at: Vec<RunResult> = study.iter().filter(|r| r.size_px == Some(size)).cloned().collect();
        for v in LABEL_VARIANTS {
            let m = |pick: &dyn Fn(&RunResult) -> Option<f64>| {
                pct(stats::metric(&at, DatasetKind::Synthetic, v, pick))
            };
            let runs: Vec<&RunResult> = at.iter().filter(|r| r.variant == v).collect();
            let (j25, j45) =
                (stats::jaccard(Decoder::Default, "0.25"), stats::jaccard(Decoder::Default, "0.45"));
            let a10 = stats::angle(Decoder::Default, "10");
            let _ = writeln!(
                out,
                "| {size} | `{}` | {} | {} | {} | {} | {} |",
                v.name(),
                m(&j25),
                m(&j45),
                m(&a10),
                runs.len(),
                epochs_text(&runs)
            );
            curves.push((format!("{size} px {}", v.name()), mean_curve(&runs)));
        }
        if let Some(r) = ranking(&at) {
            rankings.push((size, r));
        }
    }
    let _ = writeln!(out);
    if curves.iter().any(|(_, pts)| !pts.is_empty()) {
        let path = dir.join("label_study_learning_curves.png");
        curves_png(&path, "label study: validation success after each epoch (mean over seeds)", curves)?;
        let _ = writeln!(out, "![label_study_learning_curves.png](label_study_learning_curves.png)\n");
    }
    for &size in &sizes {
        let _ = writeln!(out, "- convergence at {size} px: {}", convergence_text(study, size));
    }
    for (size, r) in &rankings {
        let _ = writeln!(out, "- {size} px: {}", ranking_text(r));
    }
    let verdict = across_sizes(&rankings);
    let _ =
        writeln!(out, "- **Ranking across sizes: {verdict}** (by the means and the seeds' spread above).\n");
    Ok(())
}

/// "N of M runs ended by patience" at one size, with how much the runs at the cap still gained.
fn convergence_text(study: &[RunResult], size: usize) -> String {
    let at: Vec<&RunResult> = study.iter().filter(|r| r.size_px == Some(size)).collect();
    let early = at.iter().filter(|r| r.stopped_early).count();
    let patience = at.first().and_then(|r| r.config()).and_then(|c| c.experiment.schedule.stop_patience);
    let note = patience.map_or(String::new(), |p| convergence::at_cap_note(&at, p));
    format!("{early} of {} runs ended by patience{note}", at.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_study_is_the_three_label_modes_at_each_size_with_every_seed() {
        let w = Path::new("/w");
        let runs = label_runs(Budget::Quick, 3, &[112, 224], w);
        assert_eq!(runs.len(), 2 * 3 * 3);
        let main = crate::matrix::runs(Budget::Quick, 3, w, w, w);
        for r in &runs {
            assert_eq!(r.config.experiment.crop.size_px, r.size_px.unwrap());
            assert_eq!(r.dataset, DatasetKind::Synthetic);
            // The main matrix's run of the same label mode and seed, but for the size.
            let twin = main
                .iter()
                .find(|m| m.dataset == r.dataset && m.variant == r.variant && m.seed == r.seed)
                .unwrap();
            let mut resized = twin.config.clone();
            resized.experiment.crop.size_px = r.size_px.unwrap();
            assert_eq!(crate::fingerprint(&resized), crate::fingerprint(&r.config));
            // So at the matrix's own size the study's run is the matrix's (reused, not retrained).
            let same_size = twin.config.experiment.crop.size_px == r.size_px.unwrap();
            assert_eq!(crate::fingerprint(&twin.config) == crate::fingerprint(&r.config), same_size);
        }
        assert!(runs.iter().any(|r| r.size_px == Some(crate::matrix::QUICK_SIZE)));
    }

    /// The study's runs at `size_px`: per label mode (paper, binary, 2-D Gaussian) its seeds'
    /// success rates.
    fn at(size_px: usize, rates: [&[f64]; 3]) -> Vec<RunResult> {
        let mut out = Vec::new();
        for (v, seeds) in LABEL_VARIANTS.into_iter().zip(rates) {
            for (seed, &rate) in seeds.iter().enumerate() {
                let mut r = crate::test_support::run_result(DatasetKind::Synthetic, v, seed as u64, rate);
                r.size_px = Some(size_px);
                out.push(r);
            }
        }
        out
    }

    /// The section's text (its plot into a temporary folder).
    fn text(study: &[RunResult]) -> String {
        let dir = tempfile::tempdir().unwrap();
        let mut out = String::new();
        section(&mut out, dir.path(), study).unwrap();
        out
    }

    fn verdict(study: &[RunResult]) -> String {
        let out = text(study);
        let line = out.lines().find(|l| l.contains("Ranking across sizes")).unwrap();
        line.to_string()
    }

    #[test]
    fn a_swap_counts_only_beyond_the_spread_and_with_two_seeds_a_side() {
        let small = at(112, [&[0.80, 0.81, 0.79], &[0.70, 0.71, 0.69], &[0.60, 0.61, 0.59]]);
        let same = [small.clone(), at(224, [&[0.90, 0.91, 0.89], &[0.80, 0.81, 0.79], &[0.5, 0.5, 0.5]])];
        assert!(verdict(&same.concat()).contains("the same order at every size"));
        let clear = [small.clone(), at(224, [&[0.70, 0.71, 0.69], &[0.80, 0.81, 0.79], &[0.5, 0.5, 0.5]])];
        assert!(verdict(&clear.concat()).contains("changes with the input size, beyond the seeds' spread"));
        // paper and binary swap means at 224 px, but there by less than their spread
        let noisy = [small.clone(), at(224, [&[0.70, 0.90, 0.80], &[0.85, 0.75, 0.83], &[0.5, 0.5, 0.5]])];
        assert!(verdict(&noisy.concat()).contains("within the seeds' spread: not distinguishable"));
        // one seed a mode at 224 px: no spread there, so nothing measured, whatever the means
        let one_seed = [small.clone(), at(224, [&[0.70], &[0.80], &[0.5]])];
        let lone = "not measurable yet: a label mode has a single run at 224 px";
        assert!(verdict(&one_seed.concat()).contains(lone));
        let one_seed_same = [small.clone(), at(224, [&[0.90], &[0.80], &[0.5, 0.6]])];
        assert!(
            verdict(&one_seed_same.concat()).contains(lone),
            "the same means' order is no measurement either"
        );
        let text = text(&one_seed.concat());
        assert!(
            text.contains("- 224 px: `binary-labels` 80.0 (one run) ≈ `paper` 70.0 (one run) ≈"),
            "{text}"
        );
        assert!(text.contains("- 112 px: `paper` 80.0 ± 1.0 > `binary-labels` 70.0 ± 1.0 >"), "{text}");
        // 224 px without the 2-D Gaussian runs: one size ranked only
        let partial = [small, at(224, [&[0.70], &[0.80], &[]])];
        assert!(verdict(&partial.concat()).contains("not measurable"));
    }

    /// Each run's epochs and how it ended are in the table, the curves plotted, and the runs that
    /// ended by patience counted per size.
    #[test]
    fn the_section_shows_each_runs_epochs_and_the_learning_curves() {
        let mut study = at(224, [&[0.8, 0.82], &[0.7], &[]]);
        for (r, (epochs, early)) in study.iter_mut().zip([(18, true), (24, false), (20, true)]) {
            r.epochs = epochs;
            r.stopped_early = early;
            r.curve = (1..=epochs)
                .map(|e| crate::matrix::CurvePoint {
                    epoch: e,
                    val_success: Some(0.5 + 0.01 * e as f64),
                    train_loss: 0.0,
                })
                .collect();
        }
        let dir = tempfile::tempdir().unwrap();
        let mut out = String::new();
        section(&mut out, dir.path(), &study).unwrap();
        assert!(out.contains("| 2 | 18 (patience), 24 (cap) |\n| 224 | `binary-labels` |"), "{out}");
        assert!(out.contains("| 1 | 20 (patience) |"), "{out}");
        assert!(out.contains("| 224 | `gauss2d-labels` | – | – | – | 0 | – |"), "{out}");
        assert!(out.contains("![label_study_learning_curves.png](label_study_learning_curves.png)"));
        assert!(dir.path().join("label_study_learning_curves.png").is_file());
        // `run_result`'s fingerprint holds no configuration, so no patience to judge the cap by
        assert!(out.contains("- convergence at 224 px: 2 of 3 runs ended by patience\n"), "{out}");
    }
}
