//! A short training on a tiny synthetic set beats the untrained network clearly, in fp32 and in
//! bf16 mixed precision.
mod common;

use grasp_metrics::SweepConfig;
use grasp_net::Precision;
use grasp_train::data::prepare;
use grasp_train::{
    evaluate, evaluate_checkpoint, train, Checkpoint, DatasetKind, EvalOptions, EvalRequest, TrainConfig,
    BEST_GUESS_THRESHOLD,
};
use tch::Device;

/// Success rate (Jaccard 0.25, 30 degrees, top-3) of the network in `vs` on every image of the
/// run's data set.
fn success(cfg: &TrainConfig, vs: &tch::nn::VarStore) -> f64 {
    let data = prepare(cfg, &cfg.runtime.out).unwrap();
    let mut p = grasp_train::training_predictor(vs, cfg, Device::Cpu, Precision::Fp32).unwrap();
    p.set_top_n(3);
    let n = grasp_dataset::Dataset::len(data.dataset.as_ref());
    let opts = EvalOptions {
        sweep: SweepConfig { top_n: 3, ..SweepConfig::default() },
        batch: 8,
        workers: 1,
        ..EvalOptions::default()
    };
    evaluate(&p, cfg, &data.dataset, (0..n).collect(), &opts).unwrap().report.summary.success_rate
}

fn config(dir: &std::path::Path, name: &str, precision: Precision) -> TrainConfig {
    let mut c = common::tiny_config(&dir.join(name), &dir.join("data"), 16, 64);
    c.experiment.crop.window_px = Some(128.0);
    c.experiment.schedule.epochs = 40;
    c.experiment.schedule.lr_patience = 100;
    c.experiment.data.train_fraction = 1.0;
    c.experiment.data.val_fraction = 0.0;
    c.experiment.augment = grasp_dataset::AugmentConfig::none();
    c.runtime.precision = precision;
    c.experiment.top_n = 3;
    c
}

#[test]
fn short_training_beats_the_untrained_network_in_fp32_and_bf16() {
    let dir = tempfile::tempdir().unwrap();
    let base = config(dir.path(), "fp32", Precision::Fp32);
    tch::manual_seed(base.experiment.seed as i64);
    let vs = tch::nn::VarStore::new(Device::Cpu);
    let _net = grasp_net::build(&vs.root(), &base.experiment.net);
    let untrained = success(&base, &vs);

    let mut rates = Vec::new();
    for (name, precision) in [("fp32", Precision::Fp32), ("bf16", Precision::Bf16)] {
        let cfg = config(dir.path(), name, precision);
        let out = train(&cfg).unwrap();
        let log = grasp_train::log::read(&cfg.runtime.out.join("log.jsonl")).unwrap();
        assert!(
            log.last().unwrap().train_loss < 0.7 * log[0].train_loss,
            "{name}: the loss did not fall: {log:?}"
        );
        if precision == Precision::Fp32 {
            peak_threshold_override_decides_which_images_get_a_grasp(&out.last_checkpoint, &cfg);
        }
        let ck = Checkpoint::open(&out.last_checkpoint).unwrap();
        let (vs, _) = ck.load_model(Device::Cpu).unwrap();
        rates.push((name, success(&cfg, &vs)));
    }
    eprintln!("success on the training images: untrained {untrained:.3}, trained {rates:?}");
    for (name, rate) in &rates {
        assert!(
            *rate >= untrained + 0.3,
            "{name}: success {rate:.3} after training, {untrained:.3} untrained (all: {rates:?})"
        );
    }
}

fn peak_threshold_override_decides_which_images_get_a_grasp(checkpoint: &std::path::Path, cfg: &TrainConfig) {
    let eval = |threshold: f32| {
        let req = EvalRequest {
            checkpoint: checkpoint.to_path_buf(),
            dataset: DatasetKind::Synthetic,
            path: cfg.experiment.data.path.clone(),
            split: None,
            top_n: 1,
            precision: Precision::Fp32,
            device: Device::Cpu,
            options: EvalOptions { peak_threshold: Some(threshold), workers: 1, ..EvalOptions::default() },
        };
        evaluate_checkpoint(&req).unwrap().0.report
    };
    let every = eval(BEST_GUESS_THRESHOLD);
    assert_eq!(every.summary.images_without_predictions, 0, "{every:?}");
    assert_eq!(every.peak_threshold, Some(BEST_GUESS_THRESHOLD));
    let none = eval(f32::MAX);
    assert_eq!(none.summary.images_without_predictions, none.summary.images, "{none:?}");
    assert_eq!(none.summary.success_rate, 0.0);
}
