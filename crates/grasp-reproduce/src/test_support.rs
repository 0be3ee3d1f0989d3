//! What the crate's tests build finished runs from, in one place: the evaluation of a synthetic
//! run of stop 21 (`tests/fixtures/eval_report.json`) under a run of any configuration.
use crate::matrix::{RunResult, Variant};
use grasp_train::{DatasetKind, EvalReport};

/// The fixture's evaluation with its success rate (J > 0.25) set to `success`.
fn eval_report(success: f64) -> EvalReport {
    let mut eval: EvalReport =
        serde_json::from_str(include_str!("../tests/fixtures/eval_report.json")).unwrap();
    eval.summary.success_rate = success;
    eval
}

/// A finished run of `variant` and `seed` on `dataset` whose evaluation (both decoders) is
/// [`eval_report`]`(success)`: fingerprint `{}`, 24 epochs at the cap, no curve, no machine.
pub(crate) fn run_result(dataset: DatasetKind, variant: Variant, seed: u64, success: f64) -> RunResult {
    let eval = eval_report(success);
    RunResult {
        dataset,
        variant,
        seed,
        fingerprint: "{}".into(),
        best_guess: Some(eval.clone()),
        eval,
        size_px: None,
        machine: None,
        train_wall_s: 1.0,
        epochs: 24,
        stopped_early: false,
        curve: Vec::new(),
    }
}
