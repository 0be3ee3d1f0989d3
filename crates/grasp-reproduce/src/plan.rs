//! `grasp reproduce --plan`: where each selected run would come from, without training,
//! evaluating or writing anything, so that a session with a fixed budget of time (or a GPU lent
//! for a quarter of an hour) sees what is left before it starts.
use crate::bank::Bank;
use crate::matrix::{self, RunSpec, Variant};
use crate::run::{merge_from, read_result, resumable, Request};
use crate::ReproduceError;
use grasp_train::DatasetKind;
use std::path::PathBuf;

/// Where a run of the plan comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum Source {
    /// Its own run folder holds its finished `result.json`.
    Folder,
    /// The bank holds a finished run of the same experiment, made on `machine` and `device`.
    Bank { machine: Option<String>, device: String },
    /// Another device's run folder holds one.
    OtherDevice(PathBuf),
    /// Interrupted after `epochs` epochs: it continues from its `last` checkpoint.
    Resume { epochs: usize },
    /// Nothing of it yet: trained from the start.
    Train,
}

/// One run of the plan.
#[derive(Clone, Debug)]
pub struct Planned {
    pub dataset: DatasetKind,
    pub size_px: Option<usize>,
    pub variant: Variant,
    pub seed: u64,
    /// The most epochs it trains (its cap).
    pub epochs: usize,
    pub source: Source,
}

/// The runs `req` selects, in training order, with where each would come from.
pub fn plan(req: &Request) -> Result<Vec<Planned>, ReproduceError> {
    let bank = Bank::open(&req.bank)?;
    Ok(req.specs()?.iter().map(|spec| planned(req, &bank, spec)).collect())
}

fn planned(req: &Request, bank: &Bank, spec: &RunSpec) -> Planned {
    let cfg = req.config(spec);
    let fingerprint = matrix::fingerprint(&cfg);
    let own = read_result(&cfg.runtime.out.join("result.json")).filter(|r| r.fingerprint == fingerprint);
    let source = if own.is_some() {
        Source::Folder
    } else if let Some(r) = bank.find(spec, &cfg) {
        let device = r.config().map_or_else(|| "?".to_string(), |c| c.runtime.device.to_string());
        Source::Bank { machine: r.machine.clone(), device }
    } else if let Some(path) = req
        .elsewhere(spec)
        .into_iter()
        .find(|p| merge_from(std::slice::from_ref(p), &cfg, &mut |_| {}).is_some())
    {
        Source::OtherDevice(path)
    } else if let Some(epochs) = resumable(&cfg, &fingerprint) {
        Source::Resume { epochs }
    } else {
        Source::Train
    };
    Planned {
        dataset: spec.dataset,
        size_px: spec.size_px,
        variant: spec.variant,
        seed: spec.seed,
        epochs: cfg.experiment.schedule.epochs,
        source,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::matrix::Budget;

    #[test]
    fn a_banked_run_is_planned_as_such_and_the_rest_as_training() {
        let dir = tempfile::tempdir().unwrap();
        let mut req = Request::new(Budget::Quick, "/data/cornell", "/data/jacquard");
        req.work = dir.path().join("work");
        req.bank = dir.path().join("runs.json");
        req.datasets = vec!["synthetic".into()];
        req.variants = vec!["no-glff".into()];
        let specs = req.specs().unwrap();
        let mut done: crate::RunResult = serde_json::from_value(serde_json::json!({
            "dataset": "synthetic", "variant": "no-glff", "seed": 1,
            "fingerprint": matrix::fingerprint(&req.config(&specs[1])),
            "eval": serde_json::from_str::<serde_json::Value>(include_str!("../tests/fixtures/eval_report.json")).unwrap(),
            "train_wall_s": 1.0, "epochs": 24,
        }))
        .unwrap();
        done.best_guess = Some(done.eval.clone());
        Bank::open(&req.bank).unwrap().add(&done).unwrap();

        let plan = plan(&req).unwrap();
        let sources: Vec<&Source> = plan.iter().map(|p| &p.source).collect();
        assert_eq!(
            sources,
            [&Source::Train, &Source::Bank { machine: None, device: "cpu".into() }, &Source::Train]
        );
        assert!(plan.iter().all(|p| p.epochs == matrix::QUICK_SYNTH_EPOCHS && p.variant == Variant::NoGlff));
        assert!(!req.work.exists(), "planning writes nothing");
    }
}
