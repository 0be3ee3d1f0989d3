//! Where and when the report and its runs were made: the code version, the machine, the date,
//! which runs came from elsewhere (another machine, device or precision) and which are not
//! finished yet.
use crate::matrix::{RunResult, Variant};
use crate::{Planned, Source};
use grasp_train::DeviceKind;
use std::collections::BTreeMap;
use std::path::Path;

/// The code the report was made with: the commit, and `-dirty` when a tracked file outside the
/// report's own folder `dir` differs from it (the report's plots and JSON are rewritten before
/// this is asked, so they would always make it dirty).
pub(super) fn code_version(dir: &Path) -> String {
    code_version_in(Path::new("."), dir)
}

/// [`code_version`] of the repository at `cwd` (`dir` relative to it).
fn code_version_in(cwd: &Path, dir: &Path) -> String {
    let git = |args: &[&str]| {
        std::process::Command::new("git")
            .current_dir(cwd)
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    let Some(head) = git(&["rev-parse", "--short", "HEAD"]) else {
        return grasp_train::checkpoint::code_version();
    };
    let exclude = format!(":(exclude){}", dir.display());
    let status = ["status", "--porcelain", "--untracked-files=no", "--", "."];
    // Git refuses to exclude a folder outside the repository; such a report cannot dirty it.
    let changes = git(&[&status[..], &[exclude.as_str()]].concat()).or_else(|| git(&status));
    match changes {
        Some(changes) if changes.is_empty() => head,
        _ => format!("{head}-dirty"),
    }
}

/// This machine's CPU as the report and each run's result name it: the model and its bf16
/// flags (`grasp_train`'s one reading of `/proc/cpuinfo`) and the cores.
pub(crate) fn machine() -> String {
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    format!("{}, {cores} cores", grasp_train::against_pytorch::cpu_name())
}

/// `YYYY-MM-DD HH:MM UTC` without a date crate (days-from-civil, inverted).
pub(super) fn utc_now() -> String {
    let secs =
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs()) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02} {:02}:{:02} UTC", rem / 3600, rem % 3600 / 60)
}

/// The runs made elsewhere than this invocation's machine and device (merged from another
/// device's folder or reused from the bank), one list per machine, device and precision; `None`
/// when every run was made here.
pub(crate) fn merged_runs<'a>(
    results: impl IntoIterator<Item = &'a RunResult>,
    device: DeviceKind,
    machine: &str,
) -> Option<String> {
    // Origin -> (data set and size, configuration) -> seeds, in the report's order.
    type Seeds = BTreeMap<(String, Variant), Vec<u64>>;
    let mut by_origin: BTreeMap<String, (usize, Seeds)> = BTreeMap::new();
    for r in results {
        let Some(cfg) = r.config() else { continue };
        if cfg.runtime.device == device && r.machine.as_deref() == Some(machine) {
            continue;
        }
        let made_on = r.machine.as_deref().unwrap_or("a machine not recorded");
        let origin = format!("{made_on}, {}, {}", cfg.runtime.device, cfg.runtime.precision.name());
        let size = r.size_px.map_or(String::new(), |px| format!(" at {px} px"));
        let (count, runs) = by_origin.entry(origin).or_default();
        *count += 1;
        runs.entry((format!("{}{size}", r.dataset), r.variant)).or_default().push(r.seed);
    }
    (!by_origin.is_empty()).then(|| {
        let lists: Vec<String> = by_origin
            .iter()
            .map(|(origin, (count, runs))| {
                let runs: Vec<String> = runs
                    .iter()
                    .map(|((data, v), seeds)| {
                        let seeds: Vec<String> = seeds.iter().map(u64::to_string).collect();
                        let s = if seeds.len() == 1 { "seed" } else { "seeds" };
                        format!("{data} `{}` {s} {}", v.name(), seeds.join(", "))
                    })
                    .collect();
                format!("on {origin} ({count} run{}): {}", if *count == 1 { "" } else { "s" }, runs.join("; "))
            })
            .collect();
        format!(
            "- runs made elsewhere (the same experiment, reused from the bank `runs.json` or another device's folder; before stop 28 the machine was not recorded): {}",
            lists.join(". ")
        )
    })
}

/// The report's line on the selected runs that are not finished (`--report-only`): each with
/// how far it got, so a reader sees what the tables do not rest on yet. `None` when all are.
pub(super) fn unfinished_runs(unfinished: &[Planned], finished: usize) -> Option<String> {
    if unfinished.is_empty() {
        return None;
    }
    let runs: Vec<String> = unfinished
        .iter()
        .map(|p| {
            let state = match &p.source {
                Source::Resume { epochs } => format!("{epochs} of at most {} epochs trained", p.epochs),
                Source::Earlier { .. } => "the same experiment as another run named here".to_string(),
                _ => "not started".to_string(),
            };
            let size = p.size_px.map_or(String::new(), |px| format!(" at {px} px"));
            format!("{}{size} / `{}` / seed {} ({state})", p.dataset, p.variant.name(), p.seed)
        })
        .collect();
    Some(format!(
        "- not finished, so not in this report (`--report-only` trains nothing): {} of the {} selected runs, the tables and verdicts resting on the other {finished}: {}",
        unfinished.len(),
        unfinished.len() + finished,
        runs.join(", ")
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_now_is_a_plausible_date() {
        let s = utc_now();
        let year: i32 = s[..4].parse().unwrap();
        assert!((2024..2100).contains(&year), "{s}");
        assert_eq!(&s[4..5], "-");
        assert!(s.ends_with("UTC"));
    }

    #[test]
    fn the_code_version_is_dirty_for_changed_code_but_not_for_the_report_itself() {
        let repo = tempfile::tempdir().unwrap();
        let git = |args: &[&str]| {
            let ok = std::process::Command::new("git").current_dir(repo.path()).args(args).status().unwrap();
            assert!(ok.success(), "git {args:?}");
        };
        std::fs::create_dir(repo.path().join("results")).unwrap();
        std::fs::write(repo.path().join("code.rs"), "fn a() {}").unwrap();
        std::fs::write(repo.path().join("results/README.md"), "old").unwrap();
        git(&["init", "-q"]);
        git(&["add", "."]);
        git(&["-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "x"]);
        let (cwd, dir) = (repo.path(), Path::new("results"));
        let head = code_version_in(cwd, dir);
        assert!(!head.is_empty() && !head.ends_with("-dirty"), "{head}");
        let elsewhere = tempfile::tempdir().unwrap();
        assert_eq!(code_version_in(cwd, elsewhere.path()), head, "a report outside the repository");
        std::fs::write(repo.path().join("results/README.md"), "new").unwrap();
        assert_eq!(code_version_in(cwd, dir), head, "the report's own folder is not the code");
        std::fs::write(repo.path().join("code.rs"), "fn b() {}").unwrap();
        assert_eq!(code_version_in(cwd, dir), format!("{head}-dirty"));
    }

    #[test]
    fn unfinished_runs_are_named_with_how_far_each_got() {
        let planned = |seed, source| Planned {
            dataset: grasp_train::DatasetKind::Synthetic,
            size_px: Some(224),
            variant: Variant::Paper,
            seed,
            epochs: 24,
            source,
        };
        assert_eq!(unfinished_runs(&[], 5), None);
        let line =
            unfinished_runs(&[planned(0, Source::Resume { epochs: 13 }), planned(1, Source::Train)], 5)
                .unwrap();
        assert!(
            line.contains("2 of the 7 selected runs, the tables and verdicts resting on the other 5"),
            "{line}"
        );
        assert!(
            line.contains("synthetic at 224 px / `paper` / seed 0 (13 of at most 24 epochs trained)"),
            "{line}"
        );
        assert!(line.contains("synthetic at 224 px / `paper` / seed 1 (not started)"), "{line}");
    }
}
