//! The report of a finished reproduction (the repository's own `docs/results/results.json`)
//! rewritten into a temporary folder: every section, plot and paper figure is there.
use grasp_reproduce::{write_report, Budget, Context, RunResult, PAPER_FIGURES};
use std::path::Path;

fn context() -> Context {
    Context {
        command: "test".into(),
        budget: Budget::Quick,
        device: grasp_train::DeviceKind::Cpu,
        wall_s: 0.0,
        seeds: 3,
        scale_loss: grasp_net::ScaleWeights::Equal,
        unfinished: Vec::new(),
    }
}

#[test]
fn the_report_of_the_committed_results_has_every_section_plot_and_paper_figure() {
    let json = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/results/results.json");
    let results: Vec<RunResult> = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert!(!results.is_empty());
    let dir = tempfile::tempdir().unwrap();
    let ctx = context();
    let readme = write_report(dir.path(), &results, &[], &ctx).unwrap();
    let text = std::fs::read_to_string(&readme).unwrap();
    for section in [
        "## synthetic",
        "## cornell",
        "## jacquard",
        "## Beside the paper",
        "## The label claim at other input sizes",
        "## The claims",
    ] {
        assert!(text.contains(section), "no {section}");
    }
    for d in ["synthetic", "cornell", "jacquard"] {
        let curves = format!("{d}_learning_curves.png");
        assert!(text.contains(&format!("![{curves}]({curves})")), "{curves} not shown");
        assert!(dir.path().join(&curves).is_file(), "{curves} not written");
    }
    for f in PAPER_FIGURES {
        let row = format!(
            "| {} | `{}` | J > {}, θ < 30° | {:.1} (",
            f.dataset,
            f.variant.name(),
            f.jaccard,
            100.0 * f.rate
        );
        assert!(text.contains(&row), "no row {row}");
    }
    let back: Vec<RunResult> =
        serde_json::from_slice(&std::fs::read(dir.path().join("results.json")).unwrap()).unwrap();
    assert_eq!(back.len(), results.len());
}

/// The label study's section: the committed synthetic label runs copied as a "96 px" and a
/// "112 px" study give the same order at both sizes; with the 112 px `paper` copies' successes
/// zeroed the means' order changes within the spread, and beyond it when the 96 px ones are 100 %.
#[test]
fn the_label_study_says_whether_the_ranking_changes_with_the_size() {
    let json = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/results/results.json");
    let results: Vec<RunResult> = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let labels = grasp_reproduce::label_study::LABEL_VARIANTS;
    let study: Vec<RunResult> = [96, 112]
        .into_iter()
        .flat_map(|px| {
            results
                .iter()
                .filter(|r| r.dataset == grasp_train::DatasetKind::Synthetic && labels.contains(&r.variant))
                .cloned()
                .map(move |mut r| {
                    r.size_px = Some(px);
                    r
                })
        })
        .collect();
    assert_eq!(study.len(), 18);
    let ctx = context();
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(write_report(dir.path(), &results, &study, &ctx).unwrap()).unwrap();
    assert!(text.contains("- 96 px: `") && text.contains("- 112 px: `"), "{text}");
    assert!(text.contains("**Ranking across sizes: the same order at every size**"));
    assert!(dir.path().join("label_study.json").is_file());
    assert!(dir.path().join("label_study_learning_curves.png").is_file(), "the study's curves not plotted");
    assert!(text.contains("- convergence at 112 px: "), "{text}");

    // The 112 px `paper` copies at -100 % (below any rate): below `binary-labels` there, which is within the
    // seeds' spread of it at 96 px: the means' order changes, not beyond the spread.
    let set_paper = |study: &[RunResult], px: usize, rate: f64| -> Vec<RunResult> {
        study
            .iter()
            .cloned()
            .map(|mut r| {
                if r.variant == grasp_reproduce::Variant::Paper && r.size_px == Some(px) {
                    r.eval.summary.success_rate = rate;
                }
                r
            })
            .collect()
    };
    let worse = set_paper(&study, 112, -1.0);
    let text = std::fs::read_to_string(write_report(dir.path(), &results, &worse, &ctx).unwrap()).unwrap();
    assert!(text.contains("**Ranking across sizes: the means' order changes with the input size, but within the seeds' spread: not distinguishable**"), "{text}");
    // and the 96 px ones at 100 %: above every other mode there, below them at 112 px.
    let swapped = set_paper(&worse, 96, 1.0);
    let text = std::fs::read_to_string(write_report(dir.path(), &results, &swapped, &ctx).unwrap()).unwrap();
    assert!(
        text.contains(
            "**Ranking across sizes: the order changes with the input size, beyond the seeds' spread**"
        ),
        "{text}"
    );
}
