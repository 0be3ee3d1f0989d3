//! Resume reproduces an uninterrupted run; damaged or mismatched checkpoints are refused with
//! errors that say what is wrong.
mod common;

use grasp_infer::checkpoint::load_weights;
use grasp_infer::InferError;
use grasp_net::{ModelKind, NetConfig, Precision};
use grasp_train::{train, train_with, Checkpoint, Silent, TrainError, TrainOptions};
use std::collections::BTreeMap;
use tch::{nn::VarStore, Device, Kind, Tensor};

fn weights(path: &std::path::Path) -> BTreeMap<String, Tensor> {
    Tensor::read_safetensors(path).unwrap().into_iter().collect()
}

fn tiny(dir: &std::path::Path, name: &str, epochs: usize) -> grasp_train::TrainConfig {
    let mut c = common::tiny_config(&dir.join(name), &dir.join("data"), 8, 32);
    c.experiment.schedule.epochs = epochs;
    c.experiment.schedule.max_batches_per_epoch = Some(2);
    c.runtime.precision = Precision::Fp32;
    c
}

#[test]
fn resume_gives_the_same_weights_as_an_uninterrupted_run() {
    let dir = tempfile::tempdir().unwrap();
    let full = train(&tiny(dir.path(), "full", 3)).unwrap();
    assert_eq!(full.epochs_completed, 3);
    // Interrupted after epoch 1, then resumed to 3.
    train(&tiny(dir.path(), "parts", 1)).unwrap();
    let resumed =
        train_with(&tiny(dir.path(), "parts", 3), &TrainOptions { resume: true }, &mut Silent).unwrap();
    assert_eq!(resumed.resumed_from_epoch, Some(1));
    let a = weights(&Checkpoint::open(&full.last_checkpoint).unwrap().weights);
    let b = weights(&Checkpoint::open(&resumed.last_checkpoint).unwrap().weights);
    assert_eq!(a.len(), b.len());
    let mut max_diff = 0f64;
    for (k, t) in &a {
        let d = (t - &b[k]).abs().max().to_kind(Kind::Double).double_value(&[]);
        max_diff = max_diff.max(d);
    }
    assert!(max_diff == 0.0, "resumed weights differ by up to {max_diff}");
    let la = grasp_train::log::read(&dir.path().join("full/log.jsonl")).unwrap();
    let lb = grasp_train::log::read(&dir.path().join("parts/log.jsonl")).unwrap();
    assert_eq!(la.len(), 3);
    assert_eq!(lb.len(), 3);
    for (x, y) in la.iter().zip(&lb) {
        assert_eq!((x.epoch, x.train_loss, x.val_loss, x.lr), (y.epoch, y.train_loss, y.val_loss, y.lr));
    }
    // A different configuration is refused, naming the field.
    let mut other = tiny(dir.path(), "parts", 4);
    other.experiment.schedule.lr = 0.5;
    let e = train_with(&other, &TrainOptions { resume: true }, &mut Silent).unwrap_err().to_string();
    assert!(e.contains("lr"), "{e}");
    // And a fresh run into an existing run folder is refused.
    let e = train(&tiny(dir.path(), "parts", 3)).unwrap_err().to_string();
    assert!(e.contains("--resume"), "{e}");
}

#[test]
fn damaged_and_mismatched_checkpoints_are_refused_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let out = train(&tiny(dir.path(), "run", 1)).unwrap();
    let ck = Checkpoint::open(&out.best_checkpoint).unwrap();
    assert_eq!(ck.meta.epoch, 1);
    assert!(ck.meta.config.experiment.net.deformable);

    // The paper net's weights do not fit GR-ConvNet: both kinds of keys are named.
    let mut vs = VarStore::new(Device::Cpu);
    let _net = grasp_net::build(&vs.root(), &NetConfig::for_model(ModelKind::GrConvNet, 4));
    let e = load_weights(&mut vs, &ck.weights).unwrap_err();
    match &e {
        InferError::KeyMismatch { missing, unexpected, .. } => {
            assert!(missing.iter().any(|k| k == "conv1.weight"), "{missing:?}");
            assert!(unexpected.iter().any(|k| k.starts_with("res5.conv2.offset")), "{unexpected:?}");
        }
        other => panic!("expected a key mismatch, got {other}"),
    }
    let msg = e.to_string();
    assert!(
        msg.contains("50 missing key(s)") && msg.contains("unexpected key(s)") && msg.contains("bn1.bias"),
        "{msg}"
    );

    // A file with one key removed and one renamed.
    let mut tensors: Vec<(String, Tensor)> = Tensor::read_safetensors(&ck.weights).unwrap();
    tensors.retain(|(k, _)| k != "stem.conv.weight");
    for (k, _) in tensors.iter_mut() {
        if k == "stage3.head.width.bias" {
            *k = "stage3.head.wdth.bias".into();
        }
    }
    let edited = dir.path().join("edited.safetensors");
    Tensor::write_safetensors(&tensors, &edited).unwrap();
    let mut vs = VarStore::new(Device::Cpu);
    let _net = grasp_net::build(&vs.root(), &ck.meta.net);
    let msg = load_weights(&mut vs, &edited).unwrap_err().to_string();
    assert!(msg.contains("stem.conv.weight") && msg.contains("stage3.head.width.bias"), "{msg}");
    assert!(msg.contains("stage3.head.wdth.bias"), "{msg}");

    // A truncated weights file: the sidecar's hash catches it, and the raw reader refuses it.
    let bytes = std::fs::read(&ck.weights).unwrap();
    std::fs::write(&ck.weights, &bytes[..bytes.len() / 2]).unwrap();
    let msg = Checkpoint::open(&out.best_checkpoint).unwrap_err().to_string();
    assert!(msg.contains("does not match its sidecar"), "{msg}");
    let msg = load_weights(&mut vs, &ck.weights).unwrap_err().to_string();
    assert!(msg.contains("not a readable safetensors file"), "{msg}");

    // A missing sidecar is named.
    let msg = Checkpoint::open(&dir.path().join("nothing.safetensors")).unwrap_err().to_string();
    assert!(msg.contains("nothing.json") && msg.contains("missing checkpoint sidecar"), "{msg}");
}

#[test]
fn an_exploding_loss_stops_with_a_clear_message_and_keeps_the_last_good_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    // A good first epoch.
    let mut c = tiny(dir.path(), "boom", 1);
    c.experiment.net.deformable = false;
    train(&c).unwrap();
    // Then an absurd learning rate, planted in the checkpoint so that --resume accepts it.
    let last = dir.path().join("boom/checkpoints/last.json");
    let mut meta: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&last).unwrap()).unwrap();
    meta["config"]["lr"] = serde_json::json!(1e30);
    meta["schedule"]["lr"] = serde_json::json!(1e30);
    std::fs::write(&last, serde_json::to_string(&meta).unwrap()).unwrap();
    c.experiment.schedule.lr = 1e30;
    c.experiment.schedule.epochs = 3;
    let e = train_with(&c, &TrainOptions { resume: true }, &mut Silent).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, TrainError::NonFiniteLoss { epoch: 2, .. }), "{msg}");
    assert!(
        msg.contains("training stopped: the loss became") && msg.contains("last good checkpoint is kept at"),
        "{msg}"
    );
    assert!(msg.contains("last.json"), "{msg}");
    let kept = Checkpoint::open(&last).unwrap();
    assert_eq!(kept.meta.epoch, 1);
    assert_eq!(grasp_train::log::read(&dir.path().join("boom/log.jsonl")).unwrap().len(), 1);
}

/// Runs started at the same moment in one process (threads) end as each would alone: the
/// initialisation's draws from libtorch's global generator are not interleaved between them.
#[test]
fn runs_started_together_in_one_process_each_give_the_weights_of_a_run_alone() {
    let dir = tempfile::tempdir().unwrap();
    train(&tiny(dir.path(), "alone", 1)).unwrap();
    let alone = common::last_weights(&dir.path().join("alone"));
    std::thread::scope(|s| {
        let runs: Vec<_> = (0..3)
            .map(|i| {
                let cfg = tiny(dir.path(), &format!("together{i}"), 1);
                s.spawn(move || train(&cfg).map(|_| ()).map_err(|e| e.to_string()))
            })
            .collect();
        for r in runs {
            r.join().unwrap().unwrap();
        }
    });
    for i in 0..3 {
        let got = common::last_weights(&dir.path().join(format!("together{i}")));
        common::assert_same_weights(&alone, &got, &format!("in run {i} of three started together"));
    }
}

/// `stop_patience`: the run goes on exactly while `best` improved within the last N epochs, and
/// a converged run, resumed, stops at once with the same state.
#[test]
fn a_run_with_stop_patience_ends_once_best_has_not_improved_for_that_many_epochs() {
    let dir = tempfile::tempdir().unwrap();
    for patience in [1, 2] {
        let mut c = tiny(dir.path(), &format!("p{patience}"), 8);
        c.experiment.schedule.stop_patience = Some(patience);
        let out = train(&c).unwrap();
        let log = grasp_train::log::read(&dir.path().join(format!("p{patience}/log.jsonl"))).unwrap();
        assert_eq!(log.len(), out.epochs_completed);
        let mut last_best = 0;
        for r in &log {
            assert!(r.epoch - last_best <= patience, "epoch {} ran {patience} epochs after best", r.epoch);
            if r.best {
                last_best = r.epoch;
            }
        }
        assert_eq!(out.best_epoch, Some(last_best));
        let converged = out.epochs_completed - last_best >= patience;
        assert_eq!(out.stopped_early, converged && out.epochs_completed < 8, "{log:?}");
        assert_eq!(out.stopped_early, out.epochs_completed < 8);
        if out.stopped_early {
            let again = train_with(&c, &TrainOptions { resume: true }, &mut Silent).unwrap();
            assert!(again.stopped_early);
            assert_eq!(again.epochs_completed, out.epochs_completed);
        }
    }
    let mut zero = tiny(dir.path(), "p0", 2);
    zero.experiment.schedule.stop_patience = Some(0);
    assert!(train(&zero).unwrap_err().to_string().contains("stop_patience"));
}

/// `stop_min_epochs`: patience ends a run no sooner than that, and then as before.
#[test]
fn stop_min_epochs_holds_patience_back_until_that_many_epochs() {
    let dir = tempfile::tempdir().unwrap();
    let mut c = tiny(dir.path(), "min", 8);
    c.experiment.schedule.stop_patience = Some(1);
    c.experiment.schedule.stop_min_epochs = Some(5);
    let out = train(&c).unwrap();
    assert!(out.epochs_completed >= 5, "{} epochs", out.epochs_completed);
    let log = grasp_train::log::read(&dir.path().join("min/log.jsonl")).unwrap();
    let last_best = log.iter().filter(|r| r.best).map(|r| r.epoch).max().unwrap();
    // Stopped early exactly when the patience rule holds at an epoch past the minimum.
    assert_eq!(out.stopped_early, out.epochs_completed < 8);
    if out.stopped_early {
        assert!(out.epochs_completed == 5 || out.epochs_completed == last_best + 1, "{log:?}");
    }
    for (min, patience) in [(9, Some(1)), (3, None)] {
        let mut bad = tiny(dir.path(), &format!("bad{min}"), 8);
        bad.experiment.schedule.stop_patience = patience;
        bad.experiment.schedule.stop_min_epochs = Some(min);
        assert!(train(&bad).unwrap_err().to_string().contains("stop_min_epochs"));
    }
}
