//! k-fold cross-validation tests every image exactly once, keeps objects apart, pools the folds'
//! rates by their images, and reuses finished folds when run again.
mod common;

use grasp_train::{cross_validate, Silent, SplitKind};
use std::collections::BTreeSet;

fn test_ids(run: &std::path::Path) -> Vec<String> {
    let text = std::fs::read_to_string(run.join("split.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["test"].as_array().unwrap().iter().map(|x| x.as_str().unwrap().to_string()).collect()
}

#[test]
fn every_image_is_tested_once_and_finished_folds_are_reused() {
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = common::tiny_config(&dir.path().join("cv"), &dir.path().join("data"), 10, 32);
    cfg.experiment.schedule.epochs = 1;
    cfg.experiment.data.split = SplitKind::Object;
    let cv = cross_validate(&cfg, 3, &mut Silent).unwrap();
    assert_eq!((cv.folds, cv.images, cv.per_fold.len()), (3, 10, 3));
    let mut seen = BTreeSet::new();
    for f in &cv.per_fold {
        let ids = test_ids(&f.run_dir);
        assert_eq!(ids.len(), f.test_images);
        for id in ids {
            assert!(seen.insert(id.clone()), "{id} tested twice");
        }
    }
    assert_eq!(seen.len(), 10);
    // `grasp eval --split` of a fold's checkpoint tests that fold's images, not a fraction split.
    for f in &cv.per_fold {
        let req = grasp_train::EvalRequest {
            checkpoint: grasp_train::RunLayout::new(&f.run_dir).best(),
            dataset: grasp_train::DatasetKind::Synthetic,
            path: None,
            split: Some(SplitKind::Object),
            top_n: 1,
            precision: grasp_net::Precision::Fp32,
            device: tch::Device::Cpu,
            options: Default::default(),
        };
        let (out, _) = grasp_train::evaluate_checkpoint(&req).unwrap();
        let ids: Vec<String> = out.records.iter().map(|r| r.id.clone()).collect();
        assert_eq!(ids, test_ids(&f.run_dir), "fold {}", f.fold);
    }
    let pooled: f64 = cv.per_fold.iter().map(|f| f.success_rate * f.test_images as f64).sum::<f64>() / 10.0;
    assert!((cv.success_rate - pooled).abs() < 1e-12);
    assert!(dir.path().join("cv/cv.json").is_file());
    // Again: every fold is reused, the result is the same.
    let again = cross_validate(&cfg, 3, &mut Silent).unwrap();
    assert_eq!(again.success_rate, cv.success_rate);
    assert_eq!(again.images, 10);
    assert!(cross_validate(&cfg, 1, &mut Silent).is_err(), "one fold is no cross-validation");
}
