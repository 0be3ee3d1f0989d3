//! k-fold cross-validation (issue 13): every image of the data set is tested once, by a model
//! that never saw it (nor, with `split: object`, any view of its object). Each fold is an
//! ordinary run in `OUT/fold-N/`, so a killed cross-validation resumes fold by fold, and the
//! pooled rates are the folds' test rates weighted by their images.
use crate::config::{Fold, TrainConfig};
use crate::error::{Result, TrainError};
use crate::train::{train_with, TrainObserver, TrainOptions, TrainOutcome};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

/// One fold's held-apart result.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FoldResult {
    pub fold: usize,
    pub run_dir: PathBuf,
    pub test_images: usize,
    pub success_rate: f64,
    pub jaccard_sweep: BTreeMap<String, f64>,
    pub angle_sweep: BTreeMap<String, f64>,
    pub images_without_predictions: usize,
    pub wall_s: f64,
}

/// What `grasp train --folds K --json` prints.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CvOutcome {
    pub folds: usize,
    /// `object` or `image`: what the folds keep apart.
    pub split: String,
    /// Images tested, each once.
    pub images: usize,
    /// Pooled over every image (J > 0.25, theta < 30 deg).
    pub success_rate: f64,
    pub jaccard_sweep: BTreeMap<String, f64>,
    pub angle_sweep: BTreeMap<String, f64>,
    pub images_without_predictions: usize,
    /// Mean and standard deviation of the folds' success rates (population, over folds).
    pub fold_mean: f64,
    pub fold_std: f64,
    pub per_fold: Vec<FoldResult>,
    pub wall_s: f64,
}

fn fold_result(fold: usize, o: &TrainOutcome) -> Result<FoldResult> {
    let t = o.test.as_ref().ok_or_else(|| {
        TrainError::Config(format!("fold {fold} in {} has no test evaluation", o.run_dir.display()))
    })?;
    Ok(FoldResult {
        fold,
        run_dir: o.run_dir.clone(),
        test_images: t.summary.images,
        success_rate: t.summary.success_rate,
        jaccard_sweep: t.summary.jaccard_sweep.clone(),
        angle_sweep: t.summary.angle_sweep.clone(),
        images_without_predictions: t.summary.images_without_predictions,
        wall_s: o.wall_s,
    })
}

/// Weighted by images: the rate over all tested images.
fn pooled(
    per_fold: &[FoldResult],
    sweep: impl Fn(&FoldResult) -> &BTreeMap<String, f64>,
) -> BTreeMap<String, f64> {
    let total = per_fold.iter().map(|f| f.test_images).sum::<usize>().max(1) as f64;
    let mut out: BTreeMap<String, f64> = BTreeMap::new();
    for f in per_fold {
        for (k, v) in sweep(f) {
            *out.entry(k.clone()).or_default() += v * f.test_images as f64 / total;
        }
    }
    out
}

/// Trains `folds` models on `cfg` (each with `cfg.data.fold` set, into `cfg.out/fold-N`) and
/// pools their test results. Folds already finished (their `outcome.json`) are reused; a fold
/// with a checkpoint but no outcome is resumed.
pub fn cross_validate(cfg: &TrainConfig, folds: usize, obs: &mut dyn TrainObserver) -> Result<CvOutcome> {
    if folds < 2 {
        return Err(TrainError::Config(format!("cross-validation needs 2 or more folds, got {folds}")));
    }
    let wall = Instant::now();
    let mut per_fold = Vec::new();
    for k in 0..folds {
        let mut c = cfg.clone();
        c.experiment.data.fold = Some(Fold { index: k, count: folds });
        c.runtime.out = cfg.runtime.out.join(format!("fold-{k}"));
        c.runtime.final_eval = true;
        let done = c.runtime.out.join("outcome.json");
        let outcome = match std::fs::read_to_string(&done).ok().and_then(|t| serde_json::from_str(&t).ok()) {
            Some(o) => {
                obs.on_message(&format!("fold {}/{folds}: reusing {}", k + 1, done.display()));
                o
            }
            None => {
                obs.on_message(&format!("fold {}/{folds}: training into {}", k + 1, c.runtime.out.display()));
                let resume = c.runtime.out.join("checkpoints").join("last.json").is_file();
                train_with(&c, &TrainOptions { resume }, obs)?
            }
        };
        let r = fold_result(k, &outcome)?;
        obs.on_message(&format!(
            "fold {}/{folds}: {} test images, success {:.1} %",
            k + 1,
            r.test_images,
            100.0 * r.success_rate
        ));
        per_fold.push(r);
    }
    let images = per_fold.iter().map(|f| f.test_images).sum::<usize>();
    let rates: Vec<f64> = per_fold.iter().map(|f| f.success_rate).collect();
    let mean = rates.iter().sum::<f64>() / rates.len() as f64;
    let std = (rates.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / rates.len() as f64).sqrt();
    let pooled_rate =
        per_fold.iter().map(|f| f.success_rate * f.test_images as f64).sum::<f64>() / images.max(1) as f64;
    let out = CvOutcome {
        folds,
        split: cfg.experiment.data.split.to_string(),
        images,
        success_rate: pooled_rate,
        jaccard_sweep: pooled(&per_fold, |f| &f.jaccard_sweep),
        angle_sweep: pooled(&per_fold, |f| &f.angle_sweep),
        images_without_predictions: per_fold.iter().map(|f| f.images_without_predictions).sum(),
        fold_mean: mean,
        fold_std: std,
        per_fold,
        wall_s: wall.elapsed().as_secs_f64(),
    };
    std::fs::create_dir_all(&cfg.runtime.out).map_err(|e| TrainError::io(&cfg.runtime.out, e))?;
    crate::fsutil::write_json(&cfg.runtime.out.join("cv.json"), &out)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fold(images: usize, rate: f64) -> FoldResult {
        FoldResult {
            fold: 0,
            run_dir: PathBuf::new(),
            test_images: images,
            success_rate: rate,
            jaccard_sweep: [("0.25".to_string(), rate)].into(),
            angle_sweep: BTreeMap::new(),
            images_without_predictions: 0,
            wall_s: 0.0,
        }
    }

    #[test]
    fn pooling_weighs_folds_by_their_images() {
        let p = pooled(&[fold(3, 1.0), fold(1, 0.0)], |f| &f.jaccard_sweep);
        assert!((p["0.25"] - 0.75).abs() < 1e-12);
    }
}
