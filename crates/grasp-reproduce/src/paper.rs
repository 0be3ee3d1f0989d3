//! The paper's own figures, read from its text (`../shared/paper/`), to stand beside ours.
//!
//! Only what the text states is here: its tables I and II and the one sweep point its section V
//! gives in words (93.9 % at J > 0.4 on Cornell). The paper's fig. 9, 10 and 11 are plots whose
//! image files the shared copy does not carry (empty `\includegraphics`), so their other points
//! cannot be read; the report says so rather than guessing them.
use crate::matrix::Variant;
use grasp_train::DatasetKind;

/// One figure the paper reports.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperFigure {
    pub dataset: DatasetKind,
    pub variant: Variant,
    /// The Jaccard threshold (at θ < 30°) the rate is counted at, as our sweep keys write it.
    pub jaccard: &'static str,
    /// The paper's split: `image-wise` or `object-wise`.
    pub split: &'static str,
    /// Success rate, 0..1.
    pub rate: f64,
    /// Where in the paper.
    pub source: &'static str,
}

const fn fig(
    dataset: DatasetKind,
    variant: Variant,
    jaccard: &'static str,
    split: &'static str,
    rate: f64,
    source: &'static str,
) -> PaperFigure {
    PaperFigure { dataset, variant, jaccard, split, rate, source }
}

/// "Ours" of the paper is our `paper` configuration; Kumra et al. \[22\] is GR-ConvNet.
pub const PAPER_FIGURES: [PaperFigure; 7] = [
    fig(DatasetKind::Cornell, Variant::Paper, "0.25", "image-wise", 0.990, "table I"),
    fig(DatasetKind::Cornell, Variant::Paper, "0.25", "object-wise", 0.983, "table I"),
    fig(DatasetKind::Cornell, Variant::Paper, "0.40", "image-wise", 0.939, "section V-C, on fig. 9"),
    fig(DatasetKind::Cornell, Variant::GrConvNet, "0.25", "image-wise", 0.977, "table I (Kumra et al. [22])"),
    fig(
        DatasetKind::Cornell,
        Variant::GrConvNet,
        "0.25",
        "object-wise",
        0.959,
        "table I (Kumra et al. [22])",
    ),
    fig(DatasetKind::Jacquard, Variant::Paper, "0.25", "not stated", 0.959, "table II"),
    fig(
        DatasetKind::Jacquard,
        Variant::GrConvNet,
        "0.25",
        "not stated",
        0.946,
        "table II (Kumra et al. [22])",
    ),
];

/// The paper's points of one configuration's Jaccard sweep on one data set (one split: the
/// image-wise where the paper gives both), for drawing beside ours.
pub fn jaccard_points(dataset: DatasetKind, variant: Variant) -> Vec<(f64, f64)> {
    let mut pts: Vec<(f64, f64)> = PAPER_FIGURES
        .iter()
        .filter(|f| f.dataset == dataset && f.variant == variant && f.split != "object-wise")
        .filter_map(|f| f.jaccard.parse::<f64>().ok().map(|j| (j, f.rate)))
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    pts
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_figures_are_those_of_the_paper_text() {
        let shared = std::env::var_os("GRASP_SHARED").map_or_else(
            || std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared")),
            std::path::PathBuf::from,
        );
        let paper = shared.join("paper/gaussian-guided-grasp-detection.tex");
        let tex = std::fs::read_to_string(&paper)
            .unwrap_or_else(|e| panic!("{}: {e} (set GRASP_SHARED to the shared folder)", paper.display()));
        for f in PAPER_FIGURES {
            let written = format!("{:.1}", 100.0 * f.rate);
            assert!(
                tex.contains(&format!("{written}\\%")) || tex.contains(&format!("{written}$\\%")),
                "{written} % ({}) is not in the paper",
                f.source
            );
        }
        assert_eq!(jaccard_points(DatasetKind::Cornell, Variant::Paper), vec![(0.25, 0.990), (0.40, 0.939)]);
        assert!(jaccard_points(DatasetKind::Synthetic, Variant::Paper).is_empty());
    }
}
