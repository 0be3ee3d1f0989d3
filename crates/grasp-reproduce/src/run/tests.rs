//! Where runs live, resuming, and merging runs of another device.
use super::*;
use crate::matrix::Budget;
use crate::request::run_dir;
use grasp_net::ScaleWeights;
use grasp_train::{BatchProgress, DatasetKind, SynthSpec, TrainObserver};

fn request(budget: Budget, device: DeviceKind) -> Request {
    Request {
        budget,
        device,
        out: "docs/results".into(),
        work: "runs/reproduce".into(),
        bank: "docs/results/runs.json".into(),
        seeds: 3,
        cornell: "/data/cornell".into(),
        jacquard: "/data/jacquard".into(),
        datasets: Vec::new(),
        variants: Vec::new(),
        only_seeds: Vec::new(),
        threads: None,
        label_sizes: vec![224],
        scale_loss: ScaleWeights::Equal,
        report_only: false,
        command: String::new(),
    }
}

#[test]
fn pixel_scale_weights_change_the_multi_scale_runs_only_and_keep_them_apart() {
    let equal = request(Budget::Quick, DeviceKind::Cpu);
    let mut pixels = request(Budget::Quick, DeviceKind::Cpu);
    pixels.scale_loss = ScaleWeights::Pixels;
    let specs = equal.specs().unwrap();
    let mut changed = 0;
    for spec in &specs {
        let (e, p) = (equal.config(spec), pixels.config(spec));
        let multi = spec.config.experiment.net.num_scales() > 1;
        assert_eq!(p.experiment.loss.scale_weights == ScaleWeights::Pixels, multi, "{:?}", spec.variant);
        // A single-output run is one experiment for both, so the bank serves it to either.
        assert_eq!(matrix::fingerprint(&e) == matrix::fingerprint(&p), !multi, "{:?}", spec.variant);
        assert_ne!(e.runtime.out, p.runtime.out, "each weighting's runs in a folder of their own");
        changed += usize::from(multi);
    }
    assert!(changed > 0 && changed < specs.len(), "{changed} of {} runs", specs.len());
    let out = pixels.config(&specs[0]).runtime.out;
    assert!(out.starts_with("runs/reproduce/quick-cpu-pixels"), "{}", out.display());
}

#[test]
fn each_budget_and_device_keeps_its_runs_in_its_own_folder() {
    let folders = |b, d| -> Vec<PathBuf> {
        let req = request(b, d);
        req.specs().unwrap().iter().map(|s| req.config(s).runtime.out).collect()
    };
    let quick_cpu = folders(Budget::Quick, DeviceKind::Cpu);
    // The layout of the runs made so far, so that they are found again.
    assert!(quick_cpu.contains(&PathBuf::from("runs/reproduce/synthetic/paper/seed0")));
    assert!(quick_cpu.contains(&PathBuf::from("runs/reproduce/synthetic-224px/gauss2d-labels/seed2")));
    let others = [
        (Budget::Full, DeviceKind::Cuda(0), "runs/reproduce/full-cuda/cornell/paper/seed1"),
        (Budget::Quick, DeviceKind::Cuda(1), "runs/reproduce/quick-cuda1/cornell/paper/seed1"),
        (Budget::Full, DeviceKind::Cpu, "runs/reproduce/full-cpu/cornell/paper/seed1"),
    ];
    for (b, d, example) in others {
        let f = folders(b, d);
        assert!(f.contains(&PathBuf::from(example)), "{b:?} {d}: {:?}", &f[..3]);
        assert!(f.iter().all(|p| !quick_cpu.contains(p)), "{b:?} {d} shares a folder with quick cpu");
    }
}

#[test]
fn only_seeds_picks_runs_without_changing_the_folds() {
    let all = request(Budget::Quick, DeviceKind::Cpu).specs().unwrap();
    let mut req = request(Budget::Quick, DeviceKind::Cpu);
    req.only_seeds = vec![2];
    let some = req.specs().unwrap();
    assert_eq!(some.len() * 3, all.len());
    assert!(some.iter().all(|s| s.seed == 2));
    // Each picked run is the same experiment as in the full matrix (the real samples' fold is
    // still 2 of 3), so a run trained alone is found again by a later full reproduction.
    let key = |s: &RunSpec| (s.dataset.name(), s.variant.name(), s.size_px, s.seed);
    for s in &some {
        let twin = all.iter().find(|a| key(a) == key(s)).unwrap();
        assert_eq!(format!("{:?}", twin.config), format!("{:?}", s.config), "{:?}", key(s));
    }
    assert!(some.iter().any(|s| s.config.experiment.data.fold.is_some_and(|f| f.index == 2 && f.count == 3)));
    req.only_seeds = vec![1, 3];
    let err = req.specs().unwrap_err().to_string();
    assert!(err.contains("--only-seeds names seed 3") && err.contains("0 to 2"), "{err}");
}

fn tiny(dir: &Path) -> TrainConfig {
    let mut c = TrainConfig::quick(DatasetKind::Synthetic);
    c.runtime.out = dir.join("run");
    c.runtime.precision = Precision::Fp32;
    c.runtime.workers = 1;
    c.runtime.final_eval = false;
    let e = &mut c.experiment;
    e.data.path = Some(dir.join("data"));
    e.data.synth = SynthSpec { count: 8, seed: 7, image_width_px: 320, objects: (1, 1), backdrop: false };
    e.crop.size_px = 32;
    e.crop.window_px = Some(160.0);
    e.net.base_channels = 8;
    e.schedule.batch = 4;
    e.schedule.epochs = 2;
    e.schedule.max_batches_per_epoch = Some(1);
    c
}

/// Stands for a killed session: the run stops in its second epoch, after `last` of the first.
struct KilledInEpochTwo;
impl TrainObserver for KilledInEpochTwo {
    fn on_batch(&mut self, p: &BatchProgress) {
        if p.epoch == 2 {
            std::panic::panic_any("killed".to_string());
        }
    }
}

fn events(cfg: &TrainConfig) -> (TrainOutcome, f64, Vec<usize>) {
    let mut resumed = Vec::new();
    let (outcome, earlier_s) = train_or_resume(cfg, &matrix::fingerprint(cfg), &mut |p| {
        if let Progress::Resuming { epochs, .. } = p {
            resumed.push(epochs);
        }
    })
    .unwrap();
    (outcome, earlier_s, resumed)
}

#[test]
fn an_interrupted_run_of_the_same_configuration_resumes_and_another_starts_afresh() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny(dir.path());
    let killed = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        grasp_train::train_with(&cfg, &TrainOptions::default(), &mut KilledInEpochTwo)
    }));
    assert!(killed.is_err(), "the run was meant to stop in epoch 2");

    let (outcome, earlier_s, resumed) = events(&cfg);
    assert_eq!(resumed, [1], "resumed after the one finished epoch");
    assert_eq!(outcome.epochs_completed, 2);
    assert!(earlier_s > 0.0, "the first epoch's time is counted");
    let log = grasp_train::log::read(&grasp_train::RunLayout::new(&cfg.runtime.out).log()).unwrap();
    assert_eq!(log.iter().map(|r| r.epoch).collect::<Vec<_>>(), [1, 2]);

    // Another configuration in the same folder: cleared and trained from the start.
    let mut other = cfg.clone();
    other.experiment.schedule.lr *= 0.5;
    let (outcome, earlier_s, resumed) = events(&other);
    assert!(resumed.is_empty() && earlier_s == 0.0);
    assert_eq!(outcome.epochs_completed, 2);
    let first = Checkpoint::open(&grasp_train::RunLayout::new(&other.runtime.out).last()).unwrap();
    assert_eq!(first.meta.config.experiment.schedule.lr, other.experiment.schedule.lr);
}

/// A finished run with its configuration as if trained on `device`: the same result file, its
/// fingerprint rewritten (nothing here can train on CUDA).
fn as_if_trained_on(done: &RunResult, device: DeviceKind) -> RunResult {
    let mut cfg = done.config().unwrap();
    cfg.runtime.device = device;
    RunResult { fingerprint: matrix::fingerprint(&cfg), ..done.clone() }
}

#[test]
fn a_finished_run_of_the_same_experiment_on_another_device_is_merged_and_marked() {
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = tiny(dir.path());
    cfg.runtime.final_eval = true;
    let spec = RunSpec {
        dataset: DatasetKind::Synthetic,
        variant: matrix::Variant::Paper,
        seed: 0,
        config: cfg.clone(),
        size_px: None,
    };
    let done = run_one(&spec, &cfg, &mut |_| {}).unwrap();
    let gpu = as_if_trained_on(&done, DeviceKind::Cuda(0));
    let path = dir.path().join("full-cuda").join("result.json");
    write_atomic(&path, &to_json(&path, &gpu).unwrap()).unwrap();

    let mut merged_from = Vec::new();
    let got = merge_from(std::slice::from_ref(&path), &cfg, &mut |p| {
        if let Progress::Merging { device, .. } = p {
            merged_from.push(device);
        }
    });
    assert_eq!(got.map(|r| r.fingerprint), Some(gpu.fingerprint.clone()));
    assert_eq!(merged_from, [DeviceKind::Cuda(0)]);
    // Another experiment is not merged, nor a run of this very device (that one is `reused`).
    let mut other = cfg.clone();
    other.experiment.schedule.lr *= 2.0;
    assert!(merge_from(std::slice::from_ref(&path), &other, &mut |_| {}).is_none());
    let cpu_path = dir.path().join("run").join("result.json");
    assert!(merge_from(&[cpu_path], &cfg, &mut |_| {}).is_none());

    // The report names the merged run, its machine, device and precision, and says nothing when
    // every run was made here; a run that did not record its machine (before stop 28) is listed.
    let here = report::machine();
    assert_eq!(done.machine.as_deref(), Some(here.as_str()), "a run records its machine");
    let line = report::merged_runs(&[done.clone(), gpu], DeviceKind::Cpu, &here).unwrap();
    assert!(line.contains(&format!("on {here}, cuda, fp32 (1 run): synthetic `paper` seed 0")), "{line}");
    assert_eq!(report::merged_runs(std::slice::from_ref(&done), DeviceKind::Cpu, &here), None);
    let unrecorded = RunResult { machine: None, ..done };
    let seed1 = RunResult { seed: 1, ..unrecorded.clone() };
    let line = report::merged_runs(&[unrecorded, seed1], DeviceKind::Cpu, &here).unwrap();
    assert!(
        line.contains("on a machine not recorded, cpu, fp32 (2 runs): synthetic `paper` seeds 0, 1"),
        "{line}"
    );
}

#[test]
fn the_other_devices_of_the_same_budget_are_looked_in_and_nothing_else() {
    let work = tempfile::tempdir().unwrap();
    for d in ["quick-cuda", "full-cuda", "data", "synthetic"] {
        std::fs::create_dir_all(work.path().join(d)).unwrap();
    }
    let mut req = request(Budget::Quick, DeviceKind::Cpu);
    req.work = work.path().to_path_buf();
    let spec = &req.specs().unwrap()[0];
    let tail = run_dir(spec).join("result.json");
    assert_eq!(req.elsewhere(spec), [work.path().join("quick-cuda").join(&tail)]);
    req.device = DeviceKind::Cuda(0);
    assert_eq!(req.elsewhere(spec), [work.path().join(&tail)], "the CPU's runs, not its own");
    req.budget = Budget::Full;
    assert!(req.elsewhere(spec).is_empty(), "{:?}", req.elsewhere(spec));
}

#[test]
fn report_only_trains_nothing_and_names_the_runs_it_left_out() {
    let dir = tempfile::tempdir().unwrap();
    let mut req = request(Budget::Quick, DeviceKind::Cpu);
    (req.work, req.bank, req.out) =
        (dir.path().join("work"), dir.path().join("runs.json"), dir.path().join("out"));
    (req.cornell, req.jacquard) = (dir.path().to_path_buf(), dir.path().to_path_buf());
    (req.datasets, req.variants, req.label_sizes) =
        (vec!["synthetic".into()], vec!["paper".into()], Vec::new());
    req.report_only = true;
    let specs = req.specs().unwrap();
    assert_eq!(specs.len(), 3);
    let mut bank = Bank::open(&req.bank).unwrap();
    for spec in &specs[..2] {
        let mut done = crate::test_support::run_result(DatasetKind::Synthetic, spec.variant, spec.seed, 0.8);
        done.fingerprint = matrix::fingerprint(&req.config(spec));
        bank.add(&done).unwrap();
    }
    let mut left_out = 0;
    let readme = reproduce(&req, &mut |p| left_out += matches!(p, Progress::Unfinished) as usize).unwrap();
    assert_eq!(left_out, 1);
    assert!(!req.work.exists(), "nothing trained");
    let text = std::fs::read_to_string(readme).unwrap();
    assert!(text.contains("1 of the 3 selected runs, the tables and verdicts resting on the other 2: synthetic / `paper` / seed 2 (not started)"), "{text}");
    let reported: Vec<RunResult> =
        serde_json::from_slice(&std::fs::read(req.out.join("results.json")).unwrap()).unwrap();
    assert_eq!(reported.iter().map(|r| r.seed).collect::<Vec<_>>(), [0, 1]);
}
