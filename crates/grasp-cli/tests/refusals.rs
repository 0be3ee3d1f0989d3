//! Flags that cannot be meant are refused before any work (issue 14, cases 6 and 13): counts of
//! 0, a peak threshold outside [0, 1), crop sizes beyond any camera, image names that are not PNG.
use std::path::PathBuf;
use std::process::Command;

mod common;

use common::cornell;

/// Runs `grasp ARGS`, expects a failure, returns stderr.
fn refused(args: &[&str]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_grasp")).args(args).output().expect("run grasp");
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(!o.status.success(), "grasp {args:?} was accepted: {err}");
    assert!(!err.contains("panicked"), "grasp {args:?} panicked: {err}");
    err
}

#[test]
fn counts_of_zero_and_thresholds_outside_the_unit_interval_are_refused() {
    let base = ["eval", "--checkpoint", "nowhere.json", "--dataset", "synthetic"];
    for (flag, value, want) in [
        ("--top-n", "0", "at least 1"),
        ("--batch", "0", "at least 1"),
        ("--peak-threshold", "-1", "[0, 1)"),
        ("--peak-threshold", "1.5", "[0, 1)"),
    ] {
        let mut args = base.to_vec();
        args.extend([flag, value]);
        let err = refused(&args);
        assert!(err.contains(flag) && err.contains(want), "{flag} {value}: {err}");
    }
    let err = refused(&[
        "predict",
        "--checkpoint",
        "x.json",
        "--rgb",
        "r.png",
        "--depth",
        "d.tiff",
        "--top-n",
        "0",
    ]);
    assert!(err.contains("--top-n") && err.contains("at least 1"), "{err}");
    // Crop windows: a side in pixels above 0, and a range that runs upwards.
    let eval = ["eval", "--checkpoint", "x.json", "--dataset", "cornell", "--window", "0"];
    let predict =
        ["predict", "--checkpoint", "x.json", "--rgb", "r.png", "--depth", "d.tiff", "--window", "-3"];
    let serve =
        ["serve", "--checkpoint", "x", "--camera-info", "c", "--robot-from-camera", "t", "--window", "inf"];
    let calibrate = [
        "calibrate-window",
        "--checkpoint",
        "x.json",
        "--dataset",
        "cornell",
        "--path",
        ".",
        "--windows",
        "300:200:8",
    ];
    let metres =
        ["eval", "--checkpoint", "x.json", "--dataset", "cornell", "--window", "auto", "--window-m", "0"];
    let focal =
        ["predict", "--checkpoint", "x.json", "--rgb", "r.png", "--depth", "d.tiff", "--focal-px", "-585"];
    let word = ["eval", "--checkpoint", "x.json", "--dataset", "cornell", "--window", "big"];
    for args in [&eval[..], &predict[..], &serve[..], &calibrate[..], &metres[..], &focal[..], &word[..]] {
        let (flag, value) = (args[args.len() - 2], args[args.len() - 1]);
        let err = refused(args);
        assert!(err.contains(flag) && err.contains(value), "{args:?}: {err}");
    }
    // Metres or a focal length without `--window auto` would be ignored: refused before any work.
    let err =
        refused(&["eval", "--checkpoint", "nowhere.json", "--dataset", "cornell", "--window-m", "0.45"]);
    assert!(err.contains("--window auto") && !err.contains("nowhere.json"), "{err}");
}

#[test]
fn huge_crops_and_non_png_image_names_are_refused() {
    let path = cornell();
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("refusals");
    std::fs::create_dir_all(&out).unwrap();
    let show = |extra: &[&str]| {
        let mut a =
            vec!["show-sample", "--format", "cornell", "--path", path.to_str().unwrap(), "--sample", "0"];
        a.extend(extra);
        a.iter().map(|s| s.to_string()).collect::<Vec<_>>()
    };
    let png = out.join("ok.png");
    let a = show(&["--out", png.to_str().unwrap(), "--crop", "image-centre", "--crop-size", "100000"]);
    let err = refused(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(err.contains("crop size 100000 px is out of range"), "{err}");
    let jpg = out.join("x.jpg");
    let a = show(&["--out", jpg.to_str().unwrap()]);
    let err = refused(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(err.contains("x.jpg") && err.contains("name the file .png"), "{err}");
    assert!(!jpg.exists(), "PNG bytes were written into {}", jpg.display());
}

#[test]
fn devices_are_read_by_the_one_parser_of_every_command() {
    // `train`, `eval`, `predict` and `serve` (DeviceKind) and `bench-infer` (a name) share
    // `grasp_net::parse_device_name`: `cuda:N` is a device everywhere, `gpu` nowhere.
    let eval = ["eval", "--checkpoint", "nowhere.json", "--dataset", "synthetic", "--device"];
    let bench = ["bench-infer", "--device"];
    for base in [&eval[..], &bench[..]] {
        let mut args = base.to_vec();
        args.push("gpu");
        let err = refused(&args);
        assert!(err.contains("gpu") && err.contains("cpu, cuda, cuda:N"), "{args:?}: {err}");
    }
    if tch::Cuda::device_count() == 0 {
        let mut args = eval.to_vec();
        args.push("cuda:1");
        let err = refused(&args);
        assert!(err.contains("cuda:1") && err.contains("CUDA device(s)"), "{err}");
    }
}

/// The paper net's switches mean nothing for GR-ConvNet: `train` refuses them as `model-info`
/// does, before any data is made.
#[test]
fn paper_net_switches_on_grconvnet_are_refused() {
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("refusals-grconvnet");
    for flag in ["--no-dcn", "--no-glff", "--single-scale", "--tail"] {
        let err = refused(&["train", "--model", "grconvnet", flag, "--out", out.to_str().unwrap()]);
        assert!(err.contains("--model paper only") && err.contains(flag), "{flag}: {err}");
        assert!(!out.exists(), "{flag}: the refused run created {}", out.display());
    }
}
