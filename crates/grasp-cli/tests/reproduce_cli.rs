//! `grasp reproduce`'s flags after the move into `grasp-reproduce`: the same names and values, and
//! selections that cannot be meant refused before any run is trained.
use std::process::Command;

fn grasp(args: &[&str]) -> (bool, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_grasp")).args(args).output().expect("run grasp");
    let (out, err) =
        (String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned());
    assert!(!err.contains("panicked"), "grasp {args:?} panicked: {err}");
    (o.status.success(), out, err)
}

#[test]
fn help_lists_every_flag_and_both_budgets() {
    let (ok, out, err) = grasp(&["reproduce", "--help"]);
    assert!(ok, "{err}");
    for flag in [
        "--budget",
        "--device",
        "--out",
        "--work",
        "--seeds",
        "--cornell",
        "--jacquard",
        "--datasets",
        "--variants",
        "--threads",
        "--label-sizes",
        "--bank",
        "--plan",
        "--scale-loss",
    ] {
        assert!(out.contains(flag), "--help lacks {flag}: {out}");
    }
    assert!(out.contains("possible values: quick, full"), "{out}");
    assert!(out.contains("[default: quick]"), "{out}");
    assert!(out.contains("[default: pixels]"), "the paper's weighting is the default: {out}");
}

#[test]
fn bad_selections_are_refused_before_training() {
    let work = std::env::temp_dir().join(format!("grasp-reproduce-cli-{}", std::process::id()));
    let w = work.to_str().unwrap();
    for (args, want) in [
        (vec!["--budget", "medium"], "possible values: quick, full"),
        (vec!["--seeds", "0"], "--seeds must be at least 1"),
        (vec!["--datasets", "nothing"], "selects no data set"),
        (vec!["--variants", "paper-ish"], "selects no configuration"),
        (vec!["--cornell", "/nonexistent/cornell"], "data folder /nonexistent/cornell is missing"),
    ] {
        let mut all = vec!["reproduce", "--work", w, "--out", w];
        all.extend(args.iter().copied());
        let (ok, _, err) = grasp(&all);
        assert!(!ok, "{args:?} was accepted");
        assert!(err.contains(want), "{args:?}: expected {want:?} in {err}");
    }
    assert!(!work.exists(), "a refused reproduction wrote {}", work.display());
}

#[test]
fn plan_lists_what_is_left_and_writes_nothing_and_a_damaged_bank_is_named() {
    let dir = std::env::temp_dir().join(format!("grasp-reproduce-plan-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (work, bank) = (dir.join("work"), dir.join("runs.json"));
    let (w, b) = (work.to_str().unwrap(), bank.to_str().unwrap());
    let base = ["reproduce", "--plan", "--work", w, "--out", w, "--bank", b, "--datasets", "synthetic"];
    let (ok, out, err) = grasp(&[&base[..], &["--variants", "no-glff,grconvnet"]].concat());
    assert!(ok, "{err}");
    assert!(out.contains("synthetic / no-glff / seed 2: to train"), "{out}");
    assert!(out.contains("6 runs: 0 done, 6 to train (at most 144 epochs in all)"), "{out}");
    assert!(!work.exists() && !bank.exists(), "--plan wrote something");

    std::fs::write(&bank, "[\n{\"dataset\": \"synthetic\",,\n]").unwrap();
    let (ok, _, err) = grasp(&base);
    assert!(!ok, "a damaged bank was accepted");
    assert!(err.contains(b) && err.contains("line 2"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}
