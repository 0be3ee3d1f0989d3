//! Image-level evaluation: every threshold pair of the sweeps in one pass per image, per-image
//! records for reports, and the false-positive checks beside the success rates.

use crate::iou::{angle_below, angle_diff, iou_above, rect_iou};
use crate::sweep::{angle_key, jaccard_key, SweepConfig};
use crate::MetricsError;
use grasp_core::{Grasp, GraspRect};
use ndarray::ArrayView2;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One of an image's top-n predictions, measured against all of its ground truth.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PredictionRecord {
    /// 0-based position in the prediction list (0 = best).
    pub rank: usize,
    pub quality: f64,
    pub rect: GraspRect,
    /// Largest IoU with any ground-truth rectangle, whatever the angle.
    pub best_iou: f64,
    /// The ground truth giving `best_iou`; `None` when no ground truth overlaps.
    pub best_iou_gt: Option<usize>,
    /// Angle difference (modulo 180 degrees) to `best_iou_gt`.
    pub angle_error_deg: Option<f64>,
    /// The ground truth this prediction matches at the default thresholds (the one with the
    /// largest IoU if several match).
    pub matched_gt: Option<usize>,
    /// Matches some ground truth at the default thresholds.
    pub success: bool,
    /// The object lies under the grasp's centre ([`center_on_object`]); `None` without an
    /// object mask (or with one that holds no object pixel). Pixels outside the mask count as
    /// off the object.
    pub center_on_object: Option<bool>,
    /// The ground truth whose centre is nearest to this prediction's centre.
    pub nearest_gt: Option<usize>,
    pub center_dist_px: Option<f64>,
    /// `center_dist_px` over the length (opening width) of `nearest_gt`.
    pub center_dist_rel: Option<f64>,
}

/// The evaluation of one image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ImageRecord {
    pub id: String,
    pub gt_count: usize,
    pub has_mask: bool,
    /// One of the top-n predictions matches at the default thresholds.
    pub success: bool,
    /// Rank of the first prediction that matches at the default thresholds.
    pub matched_rank: Option<usize>,
    /// A success whose matching prediction (one of them) is centred on the object; `None`
    /// without a mask. `success && success_on_object == Some(false)` is a false positive the
    /// rectangle metric admits.
    pub success_on_object: Option<bool>,
    /// Success at each `SweepConfig::jaccard` threshold (at the default angle), in order.
    pub jaccard_success: Vec<bool>,
    /// Success at each `SweepConfig::angle_deg` threshold (at the default Jaccard), in order.
    pub angle_success: Vec<bool>,
    pub predictions: Vec<PredictionRecord>,
}

/// Totals over a data set. Rates are fractions of `images` (0 when there is none); the means
/// are over the images with at least one prediction and one ground truth, using the top-1
/// prediction, and are `null` in JSON when there is no such image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalSummary {
    pub images: usize,
    pub top_n: usize,
    pub default_jaccard: f64,
    pub default_angle_deg: f64,
    pub successes: usize,
    pub success_rate: f64,
    /// `"0.25"` -> success rate at that Jaccard threshold and the default angle.
    pub jaccard_sweep: BTreeMap<String, f64>,
    /// `"30"` -> success rate at that angle threshold (degrees) and the default Jaccard.
    pub angle_sweep: BTreeMap<String, f64>,
    pub images_without_predictions: usize,
    pub images_without_gt: usize,
    pub images_with_mask: usize,
    /// Over images with a mask and a prediction: the top-1 centre lies on the object.
    pub center_on_object_rate: Option<f64>,
    /// Over images with a mask: success with a matching prediction centred on the object.
    pub success_on_object_rate: Option<f64>,
    /// Successes (among images with a mask) with no matching prediction on the object.
    pub successes_off_object: Option<usize>,
    #[serde(with = "nan_as_null")]
    pub mean_center_dist_px: f64,
    #[serde(with = "nan_as_null")]
    pub mean_center_dist_rel: f64,
    #[serde(with = "nan_as_null")]
    pub mean_best_iou: f64,
}

/// Accumulates image records; [`Evaluator::summary`] reads them.
#[derive(Debug, Clone)]
pub struct Evaluator {
    cfg: SweepConfig,
    records: Vec<ImageRecord>,
}

impl Evaluator {
    /// Takes the configuration as given (a `top_n` of 0 scores nothing); see
    /// [`Evaluator::try_new`] to validate it first.
    pub fn new(cfg: SweepConfig) -> Self {
        Self { cfg, records: Vec::new() }
    }

    pub fn try_new(cfg: SweepConfig) -> Result<Self, MetricsError> {
        cfg.validate()?;
        Ok(Self::new(cfg))
    }

    pub fn config(&self) -> &SweepConfig {
        &self.cfg
    }

    /// Evaluates one image. `preds` are best first; only the first `top_n` count.
    /// `object_mask` is `rows x cols` (true on the object), e.g. Jacquard's mask or
    /// `grasp_dataset::object_mask_from_depth`. A mask without any object pixel (an object too
    /// flat for the depth sensor, such as Cornell's glasses) says nothing about where the object
    /// is: the image counts as one without a mask.
    pub fn add_image(
        &mut self,
        id: &str,
        preds: &[Grasp],
        gts: &[GraspRect],
        object_mask: Option<ArrayView2<bool>>,
    ) -> &ImageRecord {
        let record = evaluate_image(&self.cfg, id, preds, gts, object_mask);
        self.push_record(record)
    }

    /// Adds a record made by [`evaluate_image`] with the same configuration (for callers that
    /// evaluate images in parallel).
    pub fn push_record(&mut self, record: ImageRecord) -> &ImageRecord {
        self.records.push(record);
        &self.records[self.records.len() - 1]
    }

    /// Appends another evaluator's records; both must use the same configuration.
    pub fn merge(&mut self, other: Evaluator) -> Result<(), MetricsError> {
        if other.cfg != self.cfg {
            return Err(MetricsError::Config("cannot merge evaluators with different sweeps".into()));
        }
        self.records.extend(other.records);
        Ok(())
    }

    pub fn records(&self) -> &[ImageRecord] {
        &self.records
    }

    pub fn summary(&self) -> EvalSummary {
        summarize(&self.cfg, &self.records)
    }
}

/// Thresholds in the units the inner loop compares.
struct Grid {
    jaccard: Vec<f64>,
    angle_rad: Vec<f64>,
    default_j: f64,
    default_a_rad: f64,
}

impl Grid {
    fn new(cfg: &SweepConfig) -> Self {
        Self {
            jaccard: cfg.jaccard.clone(),
            angle_rad: cfg.angle_deg.iter().map(|a| a.to_radians()).collect(),
            default_j: cfg.default_jaccard,
            default_a_rad: cfg.default_angle_deg.to_radians(),
        }
    }
}

/// Evaluates one image without an [`Evaluator`]: IoU and angle of each top-n prediction and
/// ground-truth pair are computed once, then every threshold pair of the sweeps is tested.
pub fn evaluate_image(
    cfg: &SweepConfig,
    id: &str,
    preds: &[Grasp],
    gts: &[GraspRect],
    object_mask: Option<ArrayView2<bool>>,
) -> ImageRecord {
    // An empty mask is no evidence (see `Evaluator::add_image`).
    let object_mask = object_mask.filter(|m| m.iter().any(|&v| v));
    let grid = Grid::new(cfg);
    let mut jaccard_success = vec![false; grid.jaccard.len()];
    let mut angle_success = vec![false; grid.angle_rad.len()];
    let top = &preds[..preds.len().min(cfg.top_n)];
    let mut predictions = Vec::with_capacity(top.len());
    for (rank, pred) in top.iter().enumerate() {
        let p = &pred.rect;
        let mut rec = PredictionRecord {
            rank,
            quality: pred.quality,
            rect: *p,
            best_iou: 0.0,
            best_iou_gt: None,
            angle_error_deg: None,
            matched_gt: None,
            success: false,
            center_on_object: object_mask.as_ref().map(|m| center_on_object(m, p)),
            nearest_gt: None,
            center_dist_px: None,
            center_dist_rel: None,
        };
        let mut matched_iou = f64::NEG_INFINITY;
        let mut nearest = f64::INFINITY;
        for (g, gt) in gts.iter().enumerate() {
            let iou = rect_iou(p, gt);
            let diff = angle_diff(p, gt);
            if iou > rec.best_iou {
                rec.best_iou = iou;
                rec.best_iou_gt = Some(g);
                rec.angle_error_deg = Some(diff.to_degrees());
            }
            let default_angle = angle_below(diff, grid.default_a_rad);
            if default_angle {
                for (hit, &tj) in jaccard_success.iter_mut().zip(&grid.jaccard) {
                    *hit |= iou_above(iou, tj);
                }
            }
            if iou_above(iou, grid.default_j) {
                for (hit, &ta) in angle_success.iter_mut().zip(&grid.angle_rad) {
                    *hit |= angle_below(diff, ta);
                }
                if default_angle && iou > matched_iou {
                    matched_iou = iou;
                    rec.matched_gt = Some(g);
                }
            }
            let dist = (p.x - gt.x).hypot(p.y - gt.y);
            if dist < nearest {
                nearest = dist;
                rec.nearest_gt = Some(g);
                rec.center_dist_px = Some(dist);
                rec.center_dist_rel = (gt.length_px.abs() > 0.0).then(|| dist / gt.length_px.abs());
            }
        }
        rec.success = rec.matched_gt.is_some();
        predictions.push(rec);
    }
    let matched_rank = predictions.iter().position(|r| r.success);
    let success = matched_rank.is_some();
    let success_on_object = object_mask
        .as_ref()
        .map(|_| predictions.iter().any(|r| r.success && r.center_on_object == Some(true)));
    ImageRecord {
        id: id.to_string(),
        gt_count: gts.len(),
        has_mask: object_mask.is_some(),
        success,
        matched_rank,
        success_on_object,
        jaccard_success,
        angle_success,
        predictions,
    }
}

/// The object lies under the grasp's centre: the mask pixel nearest to the centre, or to a point
/// of the opening axis within a quarter of the opening of it, is on the object (integers are
/// pixel centres; outside the image is off). The centre pixel alone flags one in ten of
/// Jacquard's own ground-truth grasps with Jacquard's true masks (a ring, a ladder's rungs or a
/// handle is grasped across a gap); along the inner half of the opening none are
/// (`examples/object_masks.rs`, `docs/masks/README.md`).
pub fn center_on_object(mask: &ArrayView2<bool>, r: &GraspRect) -> bool {
    let at = |x: f64, y: f64| {
        let (row, col) = (y.round(), x.round());
        row >= 0.0 && col >= 0.0 && mask.get((row as usize, col as usize)).copied().unwrap_or(false)
    };
    let d = r.opening_dir();
    let reach_px = if r.length_px.is_finite() { (r.length_px / 4.0).clamp(0.0, 1e4) } else { 0.0 };
    // Steps of at most half a pixel, so that no pixel on the segment is skipped.
    let steps = (2.0 * reach_px).ceil() as i64;
    at(r.x, r.y)
        || (1..=steps).any(|k| {
            let t = reach_px * k as f64 / steps as f64;
            at(r.x + t * d.x, r.y + t * d.y) || at(r.x - t * d.x, r.y - t * d.y)
        })
}

fn rate(count: usize, of: usize) -> f64 {
    if of == 0 {
        0.0
    } else {
        count as f64 / of as f64
    }
}

fn mean(values: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    if n == 0 {
        f64::NAN
    } else {
        sum / n as f64
    }
}

fn summarize(cfg: &SweepConfig, records: &[ImageRecord]) -> EvalSummary {
    let images = records.len();
    let count = |f: &dyn Fn(&ImageRecord) -> bool| records.iter().filter(|r| f(r)).count();
    let successes = count(&|r| r.success);
    let sweep = |keys: Vec<String>, pick: &dyn Fn(&ImageRecord) -> &[bool]| {
        keys.into_iter()
            .enumerate()
            .map(|(i, k)| (k, rate(count(&|r| pick(r).get(i).copied().unwrap_or(false)), images)))
            .collect::<BTreeMap<_, _>>()
    };
    let jaccard_sweep = sweep(cfg.jaccard.iter().map(|&j| jaccard_key(j)).collect(), &|r| &r.jaccard_success);
    let angle_sweep = sweep(cfg.angle_deg.iter().map(|&a| angle_key(a)).collect(), &|r| &r.angle_success);
    let masked: Vec<&ImageRecord> = records.iter().filter(|r| r.has_mask).collect();
    let masked_with_pred: Vec<bool> =
        masked.iter().filter_map(|r| r.predictions.first().and_then(|p| p.center_on_object)).collect();
    let center_on_object_rate = (!masked_with_pred.is_empty())
        .then(|| rate(masked_with_pred.iter().filter(|&&b| b).count(), masked_with_pred.len()));
    let on_object = masked.iter().filter(|r| r.success_on_object == Some(true)).count();
    let success_on_object_rate = (!masked.is_empty()).then(|| rate(on_object, masked.len()));
    let successes_off_object = (!masked.is_empty())
        .then(|| masked.iter().filter(|r| r.success && r.success_on_object == Some(false)).count());
    let top1 = || records.iter().filter(|r| r.gt_count > 0).filter_map(|r| r.predictions.first());
    EvalSummary {
        images,
        top_n: cfg.top_n,
        default_jaccard: cfg.default_jaccard,
        default_angle_deg: cfg.default_angle_deg,
        successes,
        success_rate: rate(successes, images),
        jaccard_sweep,
        angle_sweep,
        images_without_predictions: count(&|r| r.predictions.is_empty()),
        images_without_gt: count(&|r| r.gt_count == 0),
        images_with_mask: masked.len(),
        center_on_object_rate,
        success_on_object_rate,
        successes_off_object,
        mean_center_dist_px: mean(top1().filter_map(|p| p.center_dist_px)),
        mean_center_dist_rel: mean(top1().filter_map(|p| p.center_dist_rel)),
        mean_best_iou: mean(top1().map(|p| p.best_iou)),
    }
}

/// An undefined mean (NaN) is written as JSON `null` and read back as NaN.
mod nan_as_null {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_nan() {
            s.serialize_none()
        } else {
            s.serialize_f64(*v)
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }
}
