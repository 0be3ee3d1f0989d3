//! `report.md` and the files beside it: the evaluation as JSON, one record per image, and the
//! plots.
use crate::checkpoint::CheckpointMeta;
use crate::error::{Result, TrainError};
use crate::eval::{EvalOutcome, EvalReport};
use crate::log::EpochRecord;
use crate::plots;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn pct(v: f64) -> String {
    format!("{:.1} %", 100.0 * v)
}

fn opt_pct(v: Option<f64>) -> String {
    v.map_or("n/a (no object mask)".into(), pct)
}

/// Writes `dir/eval.json`, `dir/images.jsonl`, the plots and `dir/report.md`; returns the report
/// path and the plots.
pub fn write_eval_dir(
    dir: &Path,
    out: &EvalOutcome,
    meta: Option<&CheckpointMeta>,
    history: &[EpochRecord],
) -> Result<(PathBuf, Vec<PathBuf>)> {
    std::fs::create_dir_all(dir).map_err(|e| TrainError::io(dir, e))?;
    crate::fsutil::write_json(&dir.join("eval.json"), &out.report)?;
    let mut lines = String::new();
    for r in &out.records {
        lines.push_str(
            &serde_json::to_string(r)
                .map_err(|e| TrainError::Json { path: dir.join("images.jsonl"), message: e.to_string() })?,
        );
        lines.push('\n');
    }
    crate::fsutil::write_bytes(&dir.join("images.jsonl"), lines.as_bytes())?;
    let name = out.report.model.clone();
    let mut plots_written = Vec::new();
    let j = dir.join("jaccard_sweep.png");
    plots::jaccard_sweep_plot(&j, &[(name.clone(), &out.report.summary.jaccard_sweep)])?;
    plots_written.push(j);
    let a = dir.join("angle_sweep.png");
    plots::angle_sweep_plot(&a, &[(name, &out.report.summary.angle_sweep)])?;
    plots_written.push(a);
    if !history.is_empty() {
        let t = dir.join("training_curves.png");
        plots::training_curves(&t, history)?;
        plots_written.push(t);
    }
    let md = dir.join("report.md");
    crate::fsutil::write_bytes(&md, render_markdown(&out.report, meta, history, &plots_written).as_bytes())?;
    Ok((md, plots_written))
}

pub fn render_markdown(
    r: &EvalReport,
    meta: Option<&CheckpointMeta>,
    history: &[EpochRecord],
    plots: &[PathBuf],
) -> String {
    let s = &r.summary;
    let mut m = String::new();
    let _ = writeln!(m, "# Grasp detection report\n");
    let _ = writeln!(
        m,
        "- model: `{}`, precision {}, device {}, {} threads",
        r.model, r.precision, r.device, r.threads
    );
    let _ = writeln!(m, "- data: {} ({}), {}", r.dataset, r.data_path.as_deref().unwrap_or("-"), r.split);
    if let Some(c) = &r.checkpoint {
        let _ = writeln!(m, "- checkpoint: `{c}`");
    }
    if let (Some(w), Some(f)) = (r.window_m, r.focal_px) {
        let _ = writeln!(
            m,
            "- test window: {w} m of table at a focal length of {f} px, each image's from its depth"
        );
    }
    let _ = writeln!(m, "- code version: {}", r.code_version);
    if let Some(meta) = meta {
        let c = &meta.config;
        let _ = writeln!(
            m,
            "- trained: preset {}, labels {}, input {}, S = {} px (window {} px), {} epochs (best epoch {}), batch {}, lr {}, {}",
            c.experiment.preset,
            c.experiment.labels,
            c.experiment.input().map_or_else(|_| "?".into(), |i| i.to_string()),
            c.experiment.crop.size_px,
            c.experiment.crop.window_px.map_or(c.experiment.crop.size_px as f64, |w| w),
            meta.epoch,
            meta.best_epoch.map_or("-".into(), |e| e.to_string()),
            c.experiment.schedule.batch,
            c.experiment.schedule.lr,
            c.runtime.precision.name()
        );
        let n = &meta.net;
        let _ = writeln!(
            m,
            "- network switches: deformable {}, GLFF {}, multi-scale {}",
            n.deformable, n.glff, n.multi_scale
        );
    }
    let _ = writeln!(m, "\n## Rectangle metric ({} images, top-{})\n", s.images, s.top_n);
    let _ = writeln!(
        m,
        "Success rate (Jaccard > {}, angle < {} degrees): **{}** ({} of {}).\n",
        s.default_jaccard,
        s.default_angle_deg,
        pct(s.success_rate),
        s.successes,
        s.images
    );
    let _ = writeln!(m, "| Jaccard threshold (angle < {} deg) | success |", s.default_angle_deg);
    let _ = writeln!(m, "|---|---|");
    for (x, v) in plots::sweep_points(&s.jaccard_sweep) {
        let _ = writeln!(m, "| {x:.2} | {} |", pct(v));
    }
    let _ = writeln!(m, "\n| angle threshold (Jaccard > {}) | success |", s.default_jaccard);
    let _ = writeln!(m, "|---|---|");
    for (x, v) in plots::sweep_points(&s.angle_sweep).into_iter().rev() {
        let _ = writeln!(m, "| {x} deg | {} |", pct(v));
    }
    let _ = writeln!(m, "\n## False-positive checks\n");
    let _ = writeln!(
        m,
        "The rectangle metric can accept a grasp that is not on the object; these count how often.\n"
    );
    let _ = writeln!(m, "- top-1 centre on the object: {}", opt_pct(s.center_on_object_rate));
    let _ =
        writeln!(m, "- success with the matching grasp on the object: {}", opt_pct(s.success_on_object_rate));
    let _ = writeln!(
        m,
        "- successes with no matching grasp on the object: {}",
        s.successes_off_object.map_or("n/a".into(), |v| v.to_string())
    );
    let _ = writeln!(
        m,
        "- mean top-1 centre distance to the nearest ground truth: {:.1} px ({:.2} of its length)",
        s.mean_center_dist_px, s.mean_center_dist_rel
    );
    let _ = writeln!(m, "- mean best IoU of the top-1 grasp: {:.3}", s.mean_best_iou);
    let _ = writeln!(
        m,
        "- images without a prediction: {}, without ground truth: {}",
        s.images_without_predictions, s.images_without_gt
    );
    let _ = writeln!(
        m,
        "\n## Speed\n\n{:.1} ms per image (forward pass and decoding at batch {}, data loading excluded).",
        r.ms_per_image, r.batch
    );
    if let (Some(first), Some(last)) = (history.first(), history.last()) {
        let _ = writeln!(m, "\n## Training\n");
        let _ = writeln!(m, "| epoch | lr | train loss | val loss | val success |");
        let _ = writeln!(m, "|---|---|---|---|---|");
        for h in history {
            let _ = writeln!(
                m,
                "| {}{} | {:.0e} | {:.4} | {} | {} |",
                h.epoch,
                if h.best { " (best)" } else { "" },
                h.lr,
                h.train_loss,
                h.val_loss.map_or("-".into(), |v| format!("{v:.4}")),
                h.val_success.map_or("-".into(), pct)
            );
        }
        let total_s: f64 = history.iter().map(|h| h.epoch_s).sum();
        let _ = writeln!(
            m,
            "\nEpochs {}-{}: {:.0} s in all, {:.1} samples/s in the last epoch.",
            first.epoch, last.epoch, total_s, last.samples_per_s
        );
    }
    if !plots.is_empty() {
        let _ = writeln!(m, "\n## Plots\n");
        for p in plots {
            let f = p.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default();
            let _ = writeln!(m, "![{f}]({f})");
        }
    }
    m
}
