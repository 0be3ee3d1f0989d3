//! Checkpoint sidecars and the epoch log, fed mutations of valid files and arbitrary bytes, give
//! a checkpoint or an error naming the file, never a panic (issue 14's parser harness; case 5:
//! an edited sidecar must not reach libtorch). Bounded case counts: a few seconds.
mod common;

use grasp_train::checkpoint::{self, code_version, FORMAT_VERSION};
use grasp_train::{Checkpoint, CheckpointMeta};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use tch::{nn::VarStore, Device};

fn seed_checkpoint(dir: &std::path::Path) -> std::path::PathBuf {
    let mut cfg = common::tiny_config(&dir.join("run"), &dir.join("data"), 8, 32);
    cfg.experiment.net.base_channels = 8;
    let vs = VarStore::new(Device::Cpu);
    let _net = grasp_net::try_build(&vs.root(), &cfg.experiment.net).unwrap();
    let meta = CheckpointMeta {
        format_version: FORMAT_VERSION,
        code_version: code_version(),
        role: "best".into(),
        epoch: 1,
        net: cfg.experiment.net.clone(),
        encode: cfg.experiment.encode_config(),
        decode: cfg.experiment.decode_config(),
        crop: cfg.experiment.crop,
        config: cfg,
        val_loss: None,
        val_success: None,
        best_val_loss: None,
        best_epoch: None,
        schedule: grasp_train::schedule::Plateau::new(1e-3, 0.5, 3, 1e-6),
        adam_step: 0,
        weights_file: String::new(),
        weights_hash: String::new(),
        optimizer_file: None,
        optimizer_hash: None,
        created_unix_s: 0,
    };
    checkpoint::save(dir, "best", &vs, None, meta).unwrap()
}

#[test]
fn edited_sidecars_never_panic() {
    let dir = tempfile::tempdir().unwrap();
    let sidecar = seed_checkpoint(dir.path());
    Checkpoint::open(&sidecar).unwrap().load_model(Device::Cpu).unwrap();
    let valid = std::fs::read(&sidecar).unwrap();
    let mut runner = TestRunner::new(Config { cases: 150, failure_persistence: None, ..Config::default() });
    let edits = prop::collection::vec((any::<prop::sample::Index>(), any::<u8>(), 0u8..3), 1..5);
    runner
        .run(&edits, |edits| {
            let mut b = valid.clone();
            for (at, byte, kind) in edits {
                let i = at.index(b.len().max(1)).min(b.len().saturating_sub(1));
                match kind {
                    0 if !b.is_empty() => b[i] = if byte.is_ascii_digit() { byte } else { b'0' + byte % 10 },
                    1 => b.truncate(i),
                    _ => b.insert(i, byte),
                }
            }
            std::fs::write(&sidecar, &b).unwrap();
            match Checkpoint::open(&sidecar) {
                Ok(ck) => {
                    let _ = ck.load_model(Device::Cpu);
                }
                Err(e) => prop_assert!(e.to_string().contains("best"), "{e}"),
            }
            Ok(())
        })
        .unwrap();
}

#[test]
fn epoch_logs_never_panic() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("log.jsonl");
    let mut runner = TestRunner::new(Config { cases: 200, failure_persistence: None, ..Config::default() });
    runner
        .run(&prop::collection::vec(any::<u8>(), 0..300), |b| {
            std::fs::write(&log, &b).unwrap();
            let _ = grasp_train::log::read(&log);
            Ok(())
        })
        .unwrap();
}
