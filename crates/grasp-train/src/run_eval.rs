//! What a run evaluates: the validation part after every epoch (loss and success), and at the
//! end the `best` checkpoint on the held-apart test part, with the report and plots; plus the
//! split file that names the images of each part.
use crate::checkpoint::Checkpoint;
use crate::config::TrainConfig;
use crate::data::{input_tensor, target_tensors, RunData};
use crate::engine::{Engine, StepLoss};
use crate::error::Result;
use crate::eval::{evaluate, EvalOptions, EvalReport};
use crate::layout::RunLayout;
use crate::log::EpochRecord;
use grasp_infer::{OutputMaps, Predictor};
use grasp_metrics::{Evaluator, SweepConfig};
use serde::Serialize;
use std::path::PathBuf;

pub(crate) fn validate(
    engine: &Engine,
    cfg: &TrainConfig,
    vl: &grasp_dataset::Loader<crate::data::Item>,
    sweep: &SweepConfig,
    rec: &mut EpochRecord,
) -> Result<()> {
    let mut evaluator = Evaluator::try_new(sweep.clone())?;
    let decode = cfg.experiment.decode_config();
    let mut sum = StepLoss::default();
    let mut n = 0usize;
    for batch in vl.epoch(0) {
        let items = batch?;
        let x = input_tensor(&items, engine.device);
        let targets = target_tensors(&items, engine.device);
        let (loss, out) = engine.eval_loss(&x, &targets);
        let k = items.len() as f64;
        sum.total += loss.total * k;
        sum.quality += loss.quality * k;
        sum.angle += loss.angle * k;
        sum.width += loss.width * k;
        n += items.len();
        let maps = OutputMaps::new(&out);
        for (b, item) in items.iter().enumerate() {
            let grasps = grasp_infer::predictor::to_original(&maps.decode(b, &decode)?, &item.transform);
            evaluator.add_image(&item.id, &grasps, &item.gts, item.mask.as_ref().map(|m| m.view()));
        }
    }
    let nf = n.max(1) as f64;
    let s = evaluator.summary();
    rec.val_loss = Some(sum.total / nf);
    rec.val_quality = Some(sum.quality / nf);
    rec.val_angle = Some(sum.angle / nf);
    rec.val_width = Some(sum.width / nf);
    rec.val_success = Some(s.success_rate);
    rec.val_jaccard_sweep = s.jaccard_sweep;
    rec.val_angle_sweep = s.angle_sweep;
    Ok(())
}

#[derive(Serialize)]
struct SplitIds<'a> {
    train: Vec<&'a str>,
    val: Vec<&'a str>,
    test: Vec<&'a str>,
}

pub(crate) fn write_split(layout: &RunLayout, data: &RunData) -> Result<()> {
    use grasp_dataset::Dataset;
    let ds = data.dataset.as_ref();
    let ids = |v: &[usize]| v.iter().map(|&i| ds.sample_id(i)).collect::<Vec<_>>();
    let doc =
        SplitIds { train: ids(&data.split.train), val: ids(&data.split.val), test: ids(&data.split.test) };
    crate::fsutil::write_json(&layout.split(), &doc)
}

/// Evaluates `best` on the test part (or validation part) and writes `eval/`.
pub(crate) fn final_evaluation(
    cfg: &TrainConfig,
    layout: &RunLayout,
    data: &RunData,
    history: &[EpochRecord],
    device: tch::Device,
) -> Result<(EvalReport, PathBuf, Vec<PathBuf>)> {
    let ck = Checkpoint::open(&layout.best())?;
    // fp32 inference whatever the training precision: the report states the model's accuracy.
    let predictor = Predictor::from_checkpoint(&ck.model, device, grasp_net::Precision::Fp32)?;
    let (indices, part) = if data.split.test.is_empty() {
        (data.split.val.clone(), "validation part (no test part: train_fraction 1)")
    } else {
        (data.split.test.clone(), "held-apart test part")
    };
    let opts = EvalOptions {
        sweep: SweepConfig { top_n: cfg.experiment.top_n.max(1), ..SweepConfig::default() },
        batch: 1,
        workers: cfg.runtime.workers,
        peak_threshold: None,
        window: grasp_infer::WindowChoice::Checkpoint,
    };
    let mut out = evaluate(&predictor, cfg, &data.dataset, indices, &opts)?;
    out.report.dataset = cfg.experiment.data.dataset.to_string();
    out.report.data_path =
        crate::data::primary_dir(&cfg.experiment.data, &layout.root).map(|p| p.display().to_string());
    out.report.split = format!("{}-wise {part}", cfg.experiment.data.split);
    out.report.checkpoint = Some(ck.sidecar.display().to_string());
    let dir = layout.eval_dir();
    let (md, plots) = crate::report::write_eval_dir(&dir, &out, Some(&ck.meta), history)?;
    Ok((out.report, md, plots))
}
