//! The run fingerprints are pinned: `result.json` files are keyed by them and reused across
//! sessions, so a change throws away every finished run. The values are those of issue 18's
//! matrix (cos/sin angle maps in the quick budget, runs ended by convergence, 200 synthetic test
//! scenes, the real samples cross-validated; they replaced the pins of commit b5bc626 on
//! purpose; in stop 18 the quick synthetic runs moved to 112 px and 480 training scenes, in stop
//! 19 the quick real runs to 112 px, in stop 20 the quick synthetic runs to 960 training scenes
//! with patience from epoch 9, in stop 28 to a cap of 24 epochs with patience from epoch 18
//! (the label study kept its 12), each on purpose, the full runs unchanged): four
//! configurations written out in `fixtures/fingerprints.tsv` (readable when one differs), and an
//! FNV-1a hash of the lines of the whole matrix of both budgets, 3 seeds, on fixed paths.
//!
//! A deliberate change of `TrainConfig` changes these values; then every finished run is trained
//! again, and this test is the place to see that happen and to update the pins on purpose.
use grasp_reproduce::{fingerprint, runs, Budget, RunSpec};
use std::path::Path;

/// One line per run: budget, data set, configuration, seed, fingerprint. The precision is set to
/// fp32 because the quick budget's `auto` depends on the CPU (bf16 where it is native); the device
/// is the CLI's default.
fn line(budget: Budget, spec: &RunSpec) -> String {
    let mut cfg = spec.config.clone();
    cfg.runtime.precision = grasp_net::Precision::Fp32;
    cfg.runtime.device = grasp_train::DeviceKind::Cpu;
    let (d, v, s) = (spec.dataset.name(), spec.variant.name(), spec.seed);
    format!("{budget:?}\t{d}\t{v}\t{s}\t{}\n", fingerprint(&cfg))
}

fn matrix_lines() -> Vec<String> {
    let (c, j, w) = (Path::new("/data/cornell"), Path::new("/data/jacquard"), Path::new("/runs/reproduce"));
    Budget::ALL.into_iter().flat_map(|b| runs(b, 3, c, j, w).into_iter().map(move |s| line(b, &s))).collect()
}

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
}

#[test]
fn four_fingerprints_are_the_pinned_ones() {
    let pinned = include_str!("fixtures/fingerprints.tsv");
    let lines = matrix_lines();
    let mut checked = 0;
    for want in pinned.lines() {
        let key: Vec<&str> = want.splitn(5, '\t').take(4).collect();
        let got = lines
            .iter()
            .find(|l| l.splitn(5, '\t').take(4).eq(key.iter().copied()))
            .unwrap_or_else(|| panic!("the matrix has no run {key:?}"));
        assert_eq!(got.trim_end(), want, "fingerprint of {key:?} changed");
        checked += 1;
    }
    assert_eq!(checked, 4);
}

#[test]
fn the_whole_matrix_has_the_pinned_fingerprints() {
    let lines = matrix_lines();
    assert_eq!(lines.len(), 2 * 7 * 3 * 3);
    let all = lines.concat();
    assert_eq!(all.len(), 144_153, "length of all fingerprint lines");
    assert_eq!(fnv1a(all.as_bytes()), 0x0875_fcde_ee07_0969, "hash of all fingerprint lines");
}

#[test]
fn the_fingerprint_ignores_where_and_how_fast_a_run_trains() {
    let spec = &runs(Budget::Quick, 1, Path::new("/c"), Path::new("/j"), Path::new("/w"))[0];
    let mut moved = spec.config.clone();
    moved.runtime.out = "/elsewhere".into();
    moved.runtime.threads = Some(7);
    moved.runtime.workers = 3;
    assert_eq!(fingerprint(&moved), fingerprint(&spec.config));
    moved.experiment.seed += 1;
    assert_ne!(fingerprint(&moved), fingerprint(&spec.config));
}
