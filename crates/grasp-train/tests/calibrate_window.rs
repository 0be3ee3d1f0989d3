//! `calibrate_window` scores each window as `grasp eval --window` does, deals the nested folds as
//! cross-validation does (every image scored once), and refuses what cannot be calibrated; a run
//! on synthetic scenes records its window in metres, which `--window auto` uses.
mod common;

use grasp_infer::WindowChoice;
use grasp_train::{calibrate_window, train, DatasetKind, EvalOptions, EvalRequest, RunLayout};
use std::collections::BTreeMap;

fn request(run: &std::path::Path, data: &std::path::Path, window: WindowChoice) -> EvalRequest {
    EvalRequest {
        checkpoint: RunLayout::new(run).best(),
        dataset: DatasetKind::Synthetic,
        path: Some(data.to_path_buf()),
        split: None,
        top_n: 1,
        precision: grasp_net::Precision::Fp32,
        device: tch::Device::Cpu,
        // Every image gets a grasp, so that windows differ in what they find.
        options: EvalOptions {
            peak_threshold: Some(grasp_train::BEST_GUESS_THRESHOLD),
            window,
            ..Default::default()
        },
    }
}

#[test]
fn windows_are_scored_as_eval_scores_them_and_every_image_once_in_the_nested_folds() {
    let dir = tempfile::tempdir().unwrap();
    let (run, data) = (dir.path().join("run"), dir.path().join("data"));
    let mut cfg = common::tiny_config(&run, &data, 12, 32);
    cfg.experiment.schedule.epochs = 2;
    train(&cfg).unwrap();
    let windows = [96.0, 160.0, 240.0];
    let cal = calibrate_window(&request(&run, &data, WindowChoice::Checkpoint), &windows, 3, 5).unwrap();
    assert_eq!((cal.images, cal.checkpoint_window_px, cal.windows.len()), (12, 160.0, 3));
    // Each window's successes per image, from `grasp eval --window`.
    let mut per_image: BTreeMap<u64, BTreeMap<String, bool>> = BTreeMap::new();
    for (w, score) in windows.iter().zip(&cal.windows) {
        let (out, _) = grasp_train::evaluate_checkpoint(&request(&run, &data, WindowChoice::Px(*w))).unwrap();
        assert_eq!(out.report.window_px, Some(*w));
        assert_eq!((score.window_px, score.successes), (*w, out.report.summary.successes), "window {w}");
        per_image.insert(w.to_bits(), out.records.iter().map(|r| (r.id.clone(), r.success)).collect());
    }
    let best = cal.windows.iter().map(|s| s.successes).max().unwrap();
    let chosen = cal.windows.iter().find(|s| s.window_px == cal.best_window_px).unwrap();
    assert_eq!(chosen.successes, best);
    // The folds are cross-validation's: their test images cover every image once, and each is
    // scored with its own window's per-image successes.
    let ds = grasp_dataset::open(grasp_dataset::DatasetFormat::Cornell, &data).unwrap();
    let mut scored = 0;
    for f in &cal.folds {
        let (_, test) = grasp_dataset::split::k_fold(ds.as_ref(), 3, f.fold, true, 5);
        assert_eq!(f.images, test.len());
        let row = &per_image[&f.window_px.to_bits()];
        let want = test.iter().filter(|&&i| row[ds.sample_id(i)]).count();
        assert_eq!(f.successes, want, "fold {}", f.fold);
        scored += f.images;
    }
    assert_eq!(scored, 12);
    assert_eq!(cal.nested_successes, cal.folds.iter().map(|f| f.successes).sum::<usize>());
    let out = dir.path().join("calibration.json");
    cal.write(&out).unwrap();
    let back: grasp_train::WindowCalibration =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(back, cal);
    for (w, folds, want) in
        [(&windows[..], 1, "--folds 1"), (&windows[..], 13, "--folds 13"), (&[][..], 3, "at least one")]
    {
        let err = calibrate_window(&request(&run, &data, WindowChoice::Checkpoint), w, folds, 0)
            .unwrap_err()
            .to_string();
        assert!(err.contains(want), "{err}");
    }
    let err = calibrate_window(&request(&run, &data, WindowChoice::Checkpoint), &[-1.0], 3, 0)
        .unwrap_err()
        .to_string();
    assert!(err.contains("window -1"), "{err}");
}

#[test]
fn a_synthetic_run_records_its_window_in_metres_and_auto_windows_follow_the_depth() {
    let dir = tempfile::tempdir().unwrap();
    let (run, data) = (dir.path().join("run"), dir.path().join("data"));
    let mut cfg = common::tiny_config(&run, &data, 6, 32);
    cfg.experiment.schedule.epochs = 1;
    train(&cfg).unwrap();
    // 160 px of a 320 px wide scene (focal length 280 px) at the mean table distance 1.125 m.
    let camera = grasp_dataset::synth::read_config(&data).unwrap().unwrap();
    let ck = grasp_train::Checkpoint::open(&RunLayout::new(&run).best()).unwrap();
    let window_m = ck.meta.crop.window_m.expect("a synthetic run records its window in metres");
    assert!((window_m - 160.0 * 1.125 / 280.0).abs() < 1e-12, "{window_m}");
    assert_eq!(ck.meta.crop.focal_px, None, "training sets no focal length");

    // `--window auto` on the run's own scenes: the generator's focal length, the recorded metres.
    let auto = WindowChoice::Metric { window_m: None, focal_px: None };
    let (out, _) = grasp_train::evaluate_checkpoint(&request(&run, &data, auto)).unwrap();
    assert_eq!((out.report.window_px, out.report.window_m), (None, Some(window_m)));
    assert_eq!(out.report.focal_px, Some(camera.camera().f_px));
    assert_eq!(out.report.summary.images, 6);
    // Each image's window is the one its depth gives, which the crop then covers.
    let setup = grasp_train::open_eval(&request(&run, &data, auto)).unwrap();
    let ds = grasp_dataset::open(grasp_dataset::DatasetFormat::Cornell, &data).unwrap();
    for i in 0..ds.len() {
        let sample = ds.get(i).unwrap();
        let d = grasp_dataset::centre_depth_m(&sample.depth).unwrap();
        let pred = setup.predictor.predict_sample(&sample).unwrap();
        let window = pred.transform.scale() * 32.0;
        assert!((window - window_m * 280.0 / d).abs() < 1e-6, "image {i}: {window} px at {d} m");
    }
    // A real data set brings no focal length; a nonsense one is refused.
    let mut cornell = request(&run, &data, auto);
    cornell.dataset = DatasetKind::Cornell;
    let err = grasp_train::evaluate_checkpoint(&cornell).unwrap_err().to_string();
    assert!(err.contains("--focal-px"), "{err}");
    let bad = WindowChoice::Metric { window_m: Some(-0.2), focal_px: None };
    let err = grasp_train::evaluate_checkpoint(&request(&run, &data, bad)).unwrap_err().to_string();
    assert!(err.contains("crop window -0.2 m"), "{err}");
}
