//! A run stopped at any step of a checkpoint save resumes to the weights of an uninterrupted run
//! (issue 14, case 1), and a second run on a busy folder is refused (case 2).
mod common;

use grasp_net::Precision;
use grasp_train::{set_fault_hook, train, train_with, Checkpoint, Silent, TrainError, TrainOptions};
use std::cell::Cell;
use std::path::Path;
use std::rc::Rc;

fn tiny(dir: &Path, name: &str, epochs: usize) -> grasp_train::TrainConfig {
    let mut c = common::tiny_config(&dir.join(name), &dir.join("data"), 8, 32);
    c.experiment.schedule.epochs = epochs;
    c.experiment.schedule.max_batches_per_epoch = Some(1);
    c.runtime.precision = Precision::Fp32;
    c.experiment.net.base_channels = 8;
    c
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &to.join(e.file_name()));
        } else {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

/// Every file in the checkpoint folder is a sidecar or named by one (nothing stale is left).
fn assert_no_stale_files(run: &Path) {
    let dir = run.join("checkpoints");
    let mut named = vec!["best.json".to_string(), "last.json".to_string()];
    for s in ["best.json", "last.json"] {
        let ck = Checkpoint::open(&dir.join(s)).unwrap();
        named.push(ck.meta.weights_file.clone());
        named.extend(ck.meta.optimizer_file.clone());
    }
    for e in std::fs::read_dir(&dir).unwrap() {
        let f = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(named.contains(&f), "stale file {f} in {}", dir.display());
    }
}

/// Runs `cfg` (resuming) with a hook that panics at its `stop_at`-th fault point, which leaves the
/// files exactly as a kill there would (no clean-up code runs). Returns the step it stopped at.
fn run_stopped_at(cfg: &grasp_train::TrainConfig, stop_at: usize) -> Option<String> {
    let seen = Rc::new(Cell::new(0usize));
    let counter = seen.clone();
    set_fault_hook(Some(Box::new(move |step: &str| {
        counter.set(counter.get() + 1);
        if counter.get() == stop_at {
            std::panic::panic_any(format!("simulated kill at: {step}"));
        }
    })));
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        train_with(cfg, &TrainOptions { resume: true }, &mut Silent)
    }));
    set_fault_hook(None);
    match result {
        Ok(r) => {
            r.unwrap();
            None
        }
        Err(p) => Some(p.downcast_ref::<String>().cloned().unwrap_or_default()),
    }
}

#[test]
fn a_run_stopped_at_any_step_of_a_save_resumes_to_the_uninterrupted_weights() {
    let dir = tempfile::tempdir().unwrap();
    let full = dir.path().join("full");
    train(&tiny(dir.path(), "full", 2)).unwrap();
    let expected = common::last_weights(&full);
    let one = dir.path().join("one");
    train(&tiny(dir.path(), "one", 1)).unwrap();

    let mut steps = Vec::new();
    for stop_at in 1.. {
        let run = dir.path().join(format!("stop{stop_at}"));
        copy_dir(&one, &run);
        let cfg = tiny(dir.path(), &format!("stop{stop_at}"), 2);
        let Some(step) = run_stopped_at(&cfg, stop_at) else { break };
        steps.push(step.clone());
        // The resume right after: whatever was half-written, the newest complete checkpoint wins.
        let out = train_with(&cfg, &TrainOptions { resume: true }, &mut Silent)
            .unwrap_or_else(|e| panic!("resume after {step}: {e}"));
        assert_eq!(out.epochs_completed, 2);
        let got = common::last_weights(&run);
        common::assert_same_weights(&expected, &got, &format!("after a stop at {step}"));
        assert_no_stale_files(&run);
        let log = grasp_train::log::read(&run.join("log.jsonl")).unwrap();
        assert_eq!(log.iter().map(|r| r.epoch).collect::<Vec<_>>(), [1, 2], "after {step}");
        std::fs::remove_dir_all(&run).unwrap();
    }
    // The stops covered each step of the switch, and `best`'s save when epoch 2 was the best.
    let mut wanted =
        vec!["save last: tensors written", "save last: switched", "save last: old files", "temp written"];
    let full_log = grasp_train::log::read(&full.join("log.jsonl")).unwrap();
    if full_log[1].best {
        wanted.push("save best: switched");
    }
    for want in wanted {
        assert!(steps.iter().any(|s| s.contains(want)), "no stop at {want:?} in {steps:#?}");
    }
}

#[test]
fn a_second_run_on_a_busy_folder_is_refused_and_a_dead_runs_lock_is_not_an_obstacle() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny(dir.path(), "busy", 1);
    std::fs::create_dir_all(&cfg.runtime.out).unwrap();
    let lock = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(cfg.runtime.out.join("train.lock"))
        .unwrap();
    fs4::FileExt::try_lock(&lock).unwrap();
    let e = train(&cfg).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, TrainError::RunBusy { .. }), "{msg}");
    assert!(msg.contains("another `grasp train` is running") && msg.contains("train.lock"), "{msg}");
    // Nothing was written by the refused run.
    assert!(!cfg.runtime.out.join("log.jsonl").exists());
    // A lock file nobody holds (its process died) does not stop the next run.
    drop(lock);
    train(&cfg).unwrap();
}
