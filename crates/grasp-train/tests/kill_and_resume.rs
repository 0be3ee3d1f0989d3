//! The fault test of issue 14: a tiny run is trained in a child process that is killed with
//! SIGKILL at random moments (during batches, during each step of a checkpoint save, and at
//! random delays after them) 20 times, resumed after each kill, and must end with the weights of
//! an uninterrupted run. Also: a second live process on the same folder is refused, and the lock
//! of a killed one is no obstacle.
//!
//! The child is this test binary itself, running the ignored test `child` with the run's
//! configuration in `GRASP_FAULT_CHILD`: at every fault point it prints `POINT ...` and waits for
//! a line on stdin, so the parent decides exactly where the kill lands.
mod common;

use grasp_net::Precision;
use grasp_train::{set_fault_hook, train, train_with, BatchProgress, TrainObserver, TrainOptions};
use rand::{Rng, SeedableRng};
use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::process::{Child, Command, Stdio};

fn tiny(dir: &Path, name: &str) -> grasp_train::TrainConfig {
    let mut c = common::tiny_config(&dir.join(name), &dir.join("data"), 8, 32);
    c.experiment.schedule.epochs = 3;
    c.experiment.schedule.max_batches_per_epoch = Some(2);
    c.runtime.precision = Precision::Fp32;
    c.experiment.net.base_channels = 8;
    c.runtime.threads = Some(1);
    c
}

fn wait_for_parent(point: &str) {
    println!("POINT {point}");
    std::io::stdout().flush().unwrap();
    let mut line = String::new();
    std::io::stdin().read_line(&mut line).unwrap();
}

struct PauseAtBatches;
impl TrainObserver for PauseAtBatches {
    fn on_batch(&mut self, p: &BatchProgress) {
        wait_for_parent(&format!("batch {}.{}", p.epoch, p.batch));
    }
}

/// The child process: resumes (or starts) the run described by `GRASP_FAULT_CHILD`.
#[test]
#[ignore = "the child process of the fault tests; they start it"]
fn child() {
    let cfg: grasp_train::TrainConfig =
        serde_json::from_str(&std::env::var("GRASP_FAULT_CHILD").expect("run by the fault tests")).unwrap();
    set_fault_hook(Some(Box::new(wait_for_parent)));
    train_with(&cfg, &TrainOptions { resume: true }, &mut PauseAtBatches).unwrap();
    println!("DONE");
}

fn spawn_child(cfg: &grasp_train::TrainConfig) -> Child {
    Command::new(std::env::current_exe().unwrap())
        .args(["child", "--exact", "--ignored", "--nocapture", "--test-threads", "1"])
        .env("GRASP_FAULT_CHILD", serde_json::to_string(cfg).unwrap())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

/// Runs a child, answering its fault points until the `kill_at`-th (1-based), where it is
/// killed after `delay_ms`. Returns the point it was killed at, or `None` when it finished.
fn run_child(cfg: &grasp_train::TrainConfig, kill_at: usize, delay_ms: u64) -> Option<String> {
    let mut child = spawn_child(cfg);
    let mut stdin = child.stdin.take().unwrap();
    let lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let mut points = 0;
    for line in lines {
        let line = line.unwrap();
        // libtest may print "test child ... " on the same line before the first point.
        let Some(point) = line.split_once("POINT ").map(|(_, p)| p) else { continue };
        points += 1;
        if points == kill_at {
            if delay_ms > 0 {
                // Let it run on into the next step, then kill it wherever it is.
                let _ = writeln!(stdin, "go");
                std::thread::sleep(std::time::Duration::from_millis(delay_ms));
            }
            child.kill().unwrap(); // SIGKILL
            child.wait().unwrap();
            return Some(point.to_string());
        }
        let _ = writeln!(stdin, "go");
    }
    let status = child.wait().unwrap();
    assert!(status.success(), "the child failed on its own: {status}");
    None
}

#[test]
fn twenty_kills_at_random_moments_still_end_with_the_uninterrupted_weights() {
    let dir = tempfile::tempdir().unwrap();
    let reference = tiny(dir.path(), "reference");
    train(&reference).unwrap();
    let expected = common::last_weights(&reference.runtime.out);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(14);
    let (mut kills, mut round) = (Vec::new(), 0);
    while kills.len() < 20 {
        round += 1;
        let cfg = tiny(dir.path(), &format!("killed{round}"));
        // Kill, resume, kill ... until a child finishes the run; then compare and start again.
        loop {
            // About 20 points per epoch: most kills land within the next epoch, so runs progress.
            let (kill_at, delay_ms) = (rng.random_range(1..=24), [0, 0, 1, 5][rng.random_range(0..4)]);
            match run_child(&cfg, kill_at, delay_ms) {
                Some(point) => kills.push(format!("{point} +{delay_ms} ms")),
                None => break,
            }
        }
        let got = common::last_weights(&cfg.runtime.out);
        common::assert_same_weights(&expected, &got, &format!("after the kills {kills:#?}"));
        let log = grasp_train::log::read(&cfg.runtime.out.join("log.jsonl")).unwrap();
        assert_eq!(log.iter().map(|r| r.epoch).collect::<Vec<_>>(), [1, 2, 3], "{kills:#?}");
    }
    // The kills hit batches and saves alike.
    assert!(kills.iter().any(|k| k.starts_with("batch")), "{kills:#?}");
    assert!(kills.iter().any(|k| k.starts_with("save")), "{kills:#?}");
}

#[test]
fn a_second_live_process_on_the_same_folder_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny(dir.path(), "busy");
    train(&tiny(dir.path(), "warmup")).unwrap(); // the data set exists before the child starts
    let mut child = spawn_child(&cfg);
    let mut out = BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    while !line.contains("POINT ") {
        line.clear();
        assert!(out.read_line(&mut line).unwrap() > 0, "the child ended early");
    }
    // The child holds the folder (it waits at its first fault point).
    let e =
        train_with(&cfg, &TrainOptions { resume: true }, &mut grasp_train::Silent).unwrap_err().to_string();
    assert!(e.contains("another `grasp train` is running"), "{e}");
    child.kill().unwrap();
    child.wait().unwrap();
    // Killed, it holds nothing: the run resumes here.
    train_with(&cfg, &TrainOptions { resume: true }, &mut grasp_train::Silent).unwrap();
}
