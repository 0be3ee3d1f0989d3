//! Whether the runs that trained to the epoch cap had converged anyway: a run at the cap still
//! improved within its last `patience` epochs (else patience would have ended it), so what the
//! reader needs is by how much.
use crate::matrix::RunResult;

/// Points (%) of validation success that `r` gained in its last `window` epochs: the best of
/// those epochs minus the best before them. `None` when the curve is too short or has no
/// validation success before or within the window.
pub(super) fn late_gain_points(r: &RunResult, window: usize) -> Option<f64> {
    let last = r.curve.iter().map(|p| p.epoch).max()?;
    let cut = last.checked_sub(window).filter(|&c| c > 0)?;
    let best = |within: &dyn Fn(usize) -> bool| {
        r.curve.iter().filter(|p| within(p.epoch)).filter_map(|p| p.val_success).reduce(f64::max)
    };
    Some(100.0 * (best(&|e| e > cut)? - best(&|e| e <= cut)?))
}

/// "; the N runs at the cap gained A to B points of validation success in their last P epochs"
/// ("the one run ... gained A points ... in its last P epochs"), or nothing when no run reached
/// the cap (or none has a curve to tell).
pub(crate) fn at_cap_note(runs: &[&RunResult], patience: usize) -> String {
    let gains: Vec<f64> =
        runs.iter().filter(|r| !r.stopped_early).filter_map(|r| late_gain_points(r, patience)).collect();
    let (Some(lo), Some(hi)) =
        (gains.iter().copied().reduce(f64::min), gains.iter().copied().reduce(f64::max))
    else {
        return String::new();
    };
    let epochs = if patience == 1 { "epoch".to_string() } else { format!("{patience} epochs") };
    match gains.len() {
        1 => format!("; the one run at the cap gained {lo:.1} points of validation success in its last {epochs}"),
        n => format!(
            "; the {n} runs at the cap gained {lo:.1} to {hi:.1} points of validation success in their last {epochs}"
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::matrix::{CurvePoint, Variant};
    use grasp_train::DatasetKind;

    fn run(vals: &[f64], stopped_early: bool) -> RunResult {
        let mut r = crate::test_support::run_result(DatasetKind::Synthetic, Variant::Paper, 0, 0.8);
        r.epochs = vals.len();
        r.stopped_early = stopped_early;
        r.curve = vals
            .iter()
            .enumerate()
            .map(|(i, &v)| CurvePoint { epoch: i + 1, val_success: Some(v), train_loss: 0.0 })
            .collect();
        r
    }

    #[test]
    fn the_late_gain_is_the_best_of_the_window_over_the_best_before() {
        let rising = run(&[0.2, 0.5, 0.6, 0.7, 0.8], false);
        assert!((late_gain_points(&rising, 2).unwrap() - 20.0).abs() < 1e-9);
        let flat = run(&[0.2, 0.8, 0.7, 0.75, 0.79], false);
        assert!((late_gain_points(&flat, 3).unwrap() + 1.0).abs() < 1e-9);
        assert_eq!(late_gain_points(&flat, 5), None, "nothing before the window");
        assert_eq!(late_gain_points(&run(&[], false), 2), None);
    }

    #[test]
    fn the_note_covers_the_runs_at_the_cap_only() {
        let capped = [run(&[0.5, 0.6, 0.6], false), run(&[0.5, 0.7, 0.72], false)];
        let early = run(&[0.1, 0.9, 0.2], true);
        let all: Vec<&RunResult> = capped.iter().chain([&early]).collect();
        let note = at_cap_note(&all, 1);
        assert_eq!(
            note,
            "; the 2 runs at the cap gained 0.0 to 2.0 points of validation success in their last epoch"
        );
        assert_eq!(at_cap_note(&[&early], 1), "");
        assert_eq!(
            at_cap_note(&[&capped[1]], 2),
            "; the one run at the cap gained 22.0 points of validation success in its last 2 epochs"
        );
    }
}
