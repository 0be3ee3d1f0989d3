//! The commands that read one Cornell folder (`dataset-stats`, `show-sample`, `encode-labels`),
//! run on the shared real samples: the same `--format/--path` pair, the same sample lookup.
use std::path::PathBuf;
use std::process::{Command, Output};

mod common;

use common::cornell;

fn grasp(args: &[&str]) -> Output {
    let path = cornell();
    Command::new(env!("CARGO_BIN_EXE_grasp"))
        .args(&args[..1])
        .args(["--format", "cornell", "--path"])
        .arg(&path)
        .args(&args[1..])
        .output()
        .expect("run grasp")
}

fn out_dir(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("dataset-cli").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn dataset_stats_counts_the_shared_cornell_samples() {
    let o = grasp(&["dataset-stats", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["images"], 32);
    assert_eq!(v["dropped_nan_grasps"], 1);
}

#[test]
fn a_sample_is_found_by_id_or_by_index_and_both_give_the_same_image() {
    let d = out_dir("show");
    let (by_id, by_index) = (d.join("id.png"), d.join("index.png"));
    for (sample, png) in [("pcd0100", &by_id), ("0", &by_index)] {
        let o = grasp(&["show-sample", "--sample", sample, "--out", png.to_str().unwrap()]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert_eq!(std::fs::read(&by_id).unwrap(), std::fs::read(&by_index).unwrap());
}

#[test]
fn an_unknown_sample_names_the_folder_and_the_ids_it_holds() {
    let d = out_dir("encode");
    let o = grasp(&["encode-labels", "--sample", "pcd9999", "--out", d.to_str().unwrap()]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("pcd9999") && err.contains("pcd0100") && err.contains("cornell"), "{err}");
    assert!(std::fs::read_dir(&d).unwrap().next().is_none(), "wrote files for a missing sample");
}
