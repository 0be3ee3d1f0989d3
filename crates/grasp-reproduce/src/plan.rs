//! `grasp reproduce --plan`: where each selected run would come from, without training,
//! evaluating or writing anything, so that a session with a fixed budget of time (or a GPU lent
//! for a quarter of an hour) sees what is left before it starts.
use crate::bank::Bank;
use crate::matrix::{self, RunSpec, Variant};
use crate::request::Request;
use crate::run::{merge_from, read_result, resumable};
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
    /// An earlier run of this plan is the same experiment (the label study's at the matrix's
    /// size): trained once, there.
    Earlier { dataset: DatasetKind, size_px: Option<usize>, variant: Variant, seed: u64 },
    /// Interrupted after `epochs` epochs: it continues from its `last` checkpoint.
    Resume { epochs: usize },
    /// Nothing of it yet: trained from the start.
    Train,
}

impl Source {
    /// Whether the run is done (its folder, the bank, another device): nothing left to train.
    pub fn is_finished(&self) -> bool {
        matches!(self, Source::Folder | Source::Bank { .. } | Source::OtherDevice(_))
    }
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
    let specs = req.specs()?;
    let mut out: Vec<Planned> = Vec::with_capacity(specs.len());
    for (i, spec) in specs.iter().enumerate() {
        let earlier = specs[..i].iter().zip(&out).find(|(e, p)| {
            matches!(p.source, Source::Train | Source::Resume { .. })
                && crate::bank::same_experiment(&e.config, &spec.config)
        });
        out.push(match earlier {
            Some((_, p)) => Planned {
                source: Source::Earlier {
                    dataset: p.dataset,
                    size_px: p.size_px,
                    variant: p.variant,
                    seed: p.seed,
                },
                ..planned(req, &bank, spec)
            },
            None => planned(req, &bank, spec),
        });
    }
    Ok(out)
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

    /// A quick request for the synthetic runs of `variant`, its work folder and bank in `dir`.
    fn synthetic_request(dir: &std::path::Path, variant: &str) -> Request {
        let mut req = Request::new(Budget::Quick, "/data/cornell", "/data/jacquard");
        req.work = dir.join("work");
        req.bank = dir.join("runs.json");
        req.datasets = vec!["synthetic".into()];
        req.variants = vec![variant.into()];
        req
    }

    #[test]
    fn a_banked_run_is_planned_as_such_and_the_rest_as_training() {
        let dir = tempfile::tempdir().unwrap();
        let req = synthetic_request(dir.path(), "no-glff");
        let specs = req.specs().unwrap();
        let mut done = crate::test_support::run_result(DatasetKind::Synthetic, Variant::NoGlff, 1, 0.8);
        done.fingerprint = matrix::fingerprint(&req.config(&specs[1]));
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

    #[test]
    fn the_label_study_at_the_matrix_size_is_the_matrix_run_and_trains_once() {
        let dir = tempfile::tempdir().unwrap();
        let mut req = synthetic_request(dir.path(), "gauss2d-labels");
        req.label_sizes = vec![matrix::QUICK_SIZE, 224];
        let plan = plan(&req).unwrap();
        assert_eq!(plan.len(), 9, "3 seeds of the matrix, of the study at 112 px and at 224 px");
        for p in &plan {
            let want = match p.size_px {
                Some(px) if px == matrix::QUICK_SIZE => {
                    Source::Earlier { dataset: p.dataset, size_px: None, variant: p.variant, seed: p.seed }
                }
                _ => Source::Train,
            };
            assert_eq!(p.source, want, "{:?} at {:?}", p.variant, p.size_px);
        }
    }
}
