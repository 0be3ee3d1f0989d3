//! `grasp calibrate-window`: the test-time crop window that suits a camera, chosen on labelled
//! images, and a nested cross-validated estimate of what choosing it that way gives on objects
//! the choice never saw.
//!
//! Why: a net sees objects at the scale of its training crops. A camera nearer the table, or with
//! a longer lens, shows the same object larger in pixels, and the crop window (original pixels
//! resampled to the net's input) is what undoes that. Picking the window that scores best on the
//! test images themselves is optimistic, so the estimate is nested: for each fold the window is
//! chosen on the other folds' images and scored on the fold's.
use crate::error::{Result, TrainError};
use crate::eval::{open_eval, EvalRequest};
use grasp_dataset::Dataset;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// One window scored on every image.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WindowScore {
    pub window_px: f64,
    pub successes: usize,
    pub success_rate: f64,
}

/// One fold of the nested estimate: the window chosen on the other folds, scored on this one.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CalibrationFold {
    pub fold: usize,
    pub images: usize,
    pub window_px: f64,
    pub successes: usize,
}

/// What `grasp calibrate-window --json` prints and writes to `calibration.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WindowCalibration {
    pub checkpoint: String,
    pub dataset: String,
    pub data_path: String,
    pub images: usize,
    /// The window the checkpoint was trained and tested with.
    pub checkpoint_window_px: f64,
    /// Every window on every image. Its best rate was chosen on the same images: optimistic.
    pub windows: Vec<WindowScore>,
    /// The window to use with this camera (`--window`): the best on every image.
    pub best_window_px: f64,
    /// Whether the folds keep each object's images together (the data set names its objects).
    pub by_object: bool,
    /// Seed of the folds' deal (`--seed`).
    pub seed: u64,
    pub folds: Vec<CalibrationFold>,
    /// Successes of the nested estimate, over every image (each scored once).
    pub nested_successes: usize,
    /// The honest figure: success on unseen objects with a window chosen on other objects.
    pub nested_success_rate: f64,
}

impl WindowCalibration {
    /// Writes the calibration as JSON, atomically (temporary file, then rename).
    pub fn write(&self, path: &std::path::Path) -> Result<()> {
        crate::fsutil::write_json(path, self)
    }
}

/// Scores `windows_px` (original pixels) with the checkpoint of `req` on its images, then the
/// nested estimate over `folds` folds (object-wise when the data set names its objects).
pub fn calibrate_window(
    req: &EvalRequest,
    windows_px: &[f64],
    folds: usize,
    seed: u64,
) -> Result<WindowCalibration> {
    if windows_px.is_empty() {
        return Err(TrainError::Config("calibrate-window needs at least one window".into()));
    }
    let mut setup = open_eval(req)?;
    let reference = setup.predictor.crop.window();
    let n = setup.indices.len();
    if folds < 2 || folds > n {
        return Err(TrainError::Config(format!("--folds {folds}: expected 2 to {n} (the images)")));
    }
    let position: HashMap<&str, usize> =
        setup.indices.iter().enumerate().map(|(k, &i)| (setup.dataset.sample_id(i), k)).collect();
    let mut success = Vec::with_capacity(windows_px.len());
    for &w in windows_px {
        setup.predictor.set_window(w)?;
        let out = setup.evaluate(req)?;
        let mut row = vec![false; n];
        for r in &out.records {
            if let Some(&k) = position.get(r.id.as_str()) {
                row[k] = r.success;
            }
        }
        success.push(row);
    }
    let by_object = setup.dataset.object_ids_known();
    // Fold k's images as positions in `indices` (k_fold deals dataset indices).
    let keep: HashMap<usize, usize> = setup.indices.iter().enumerate().map(|(p, &i)| (i, p)).collect();
    let fold_sets: Vec<Vec<usize>> = (0..folds)
        .map(|k| {
            let (_, test) = grasp_dataset::split::k_fold(setup.dataset.as_ref(), folds, k, true, seed);
            test.iter().filter_map(|i| keep.get(i).copied()).collect()
        })
        .collect();
    let everything: Vec<usize> = (0..n).collect();
    let best = choose(&success, &everything, windows_px, reference);
    let folds_out = nested(&success, &fold_sets, windows_px, reference);
    let nested_successes = folds_out.iter().map(|f| f.successes).sum();
    let scored: usize = folds_out.iter().map(|f| f.images).sum();
    Ok(WindowCalibration {
        checkpoint: setup.ckpt.sidecar.display().to_string(),
        dataset: req.dataset.to_string(),
        data_path: setup.path.display().to_string(),
        images: n,
        checkpoint_window_px: reference,
        windows: windows_px
            .iter()
            .zip(&success)
            .map(|(&w, row)| {
                let s = row.iter().filter(|&&b| b).count();
                WindowScore { window_px: w, successes: s, success_rate: s as f64 / n as f64 }
            })
            .collect(),
        best_window_px: windows_px[best],
        by_object,
        seed,
        folds: folds_out,
        nested_successes,
        nested_success_rate: nested_successes as f64 / scored.max(1) as f64,
    })
}

/// The window (index) with the most successes on `images`; ties go to the window nearest the
/// checkpoint's own (by ratio), then to the smaller one, so that the choice is deterministic and
/// leaves the checkpoint as it is unless another window does better.
pub fn choose(success: &[Vec<bool>], images: &[usize], windows_px: &[f64], reference_px: f64) -> usize {
    let count = |w: usize| images.iter().filter(|&&i| success[w][i]).count();
    let distance = |w: usize| (windows_px[w] / reference_px).ln().abs();
    (0..windows_px.len())
        .min_by(|&a, &b| {
            count(b)
                .cmp(&count(a))
                .then(distance(a).total_cmp(&distance(b)))
                .then(windows_px[a].total_cmp(&windows_px[b]))
        })
        .unwrap_or(0)
}

/// For each fold, the window chosen on every other fold's images, scored on the fold's.
pub fn nested(
    success: &[Vec<bool>],
    folds: &[Vec<usize>],
    windows_px: &[f64],
    reference_px: f64,
) -> Vec<CalibrationFold> {
    folds
        .iter()
        .enumerate()
        .map(|(k, test)| {
            let rest: Vec<usize> = folds
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != k)
                .flat_map(|(_, f)| f.iter().copied())
                .collect();
            let w = choose(success, &rest, windows_px, reference_px);
            CalibrationFold {
                fold: k,
                images: test.len(),
                window_px: windows_px[w],
                successes: test.iter().filter(|&&i| success[w][i]).count(),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(s: &[&str]) -> Vec<Vec<bool>> {
        s.iter().map(|r| r.chars().map(|c| c == '1').collect()).collect()
    }

    #[test]
    fn choose_takes_the_most_successes_and_breaks_ties_towards_the_checkpoint_window() {
        let w = [192.0, 224.0, 256.0];
        let s = rows(&["1100", "1010", "0111"]);
        assert_eq!(choose(&s, &[0, 1, 2, 3], &w, 224.0), 2, "3 successes beat 2");
        assert_eq!(choose(&s, &[0, 1], &w, 224.0), 0, "192 has 2, 224 and 256 have 1");
        assert_eq!(choose(&s, &[0], &w, 224.0), 1, "192 and 224 tie at 1: the checkpoint's wins");
        assert_eq!(choose(&s, &[0], &w, 192.0), 0, "the same tie, another checkpoint window");
        assert_eq!(choose(&rows(&["0", "0", "0"]), &[0], &w, 240.0), 2, "all 0: 256 is nearest 240");
    }

    #[test]
    fn nested_chooses_without_the_fold_it_scores() {
        // Window 0 is right on images 0-1 only, window 1 on 2-5: fold {0, 1} is scored with the
        // window chosen on the others (1), so it scores 0 although window 0 would get both.
        let w = [200.0, 240.0];
        let s = rows(&["110000", "001111"]);
        let f = nested(&s, &[vec![0, 1], vec![2, 3, 4, 5]], &w, 224.0);
        assert_eq!(f[0], CalibrationFold { fold: 0, images: 2, window_px: 240.0, successes: 0 });
        assert_eq!(f[1], CalibrationFold { fold: 1, images: 4, window_px: 200.0, successes: 0 });
    }
}
