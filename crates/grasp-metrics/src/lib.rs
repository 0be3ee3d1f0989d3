//! The rectangle metric, exact: polygon IoU of grasp rectangles, angle differences modulo pi,
//! image-level success over threshold sweeps in one pass, and false-positive checks.
//!
//! A prediction matches a ground-truth rectangle when the angle difference (modulo pi) is
//! strictly below `tau_a` and the Jaccard index (exact areas) strictly above `tau_j`; an image is
//! a success when one of its top-n predictions matches any ground truth (SPEC.md).
//!
//! - [`rect_iou`], [`polygon_iou`], [`angle_diff`], [`matches()`]: the pair metric.
//! - [`Evaluator`], [`evaluate_image`], [`EvalSummary`], [`SweepConfig`]: data-set evaluation.
//! - [`center_on_object`]: whether a grasp's centre is on the object of a mask (the data set's, or
//!   `grasp_dataset::object_mask_from_depth`, the one depth mask).
//! - [`raster`]: the anchors' rasterised IoU, for comparison only.
//! - [`mod@bench`]: the accuracy and throughput check behind `grasp bench-metric`.
//!
//! Choices where SPEC.md is silent:
//! - Zero-area rectangles (and non-finite ones) have IoU 0 with everything, themselves
//!   included: a zero union has no ratio, and a degenerate grasp must not match.
//! - A value within [`TIE_TOLERANCE`] (1e-12) of a threshold is a tie and fails the strict test,
//!   so pairs whose exact IoU is the threshold (the fixture holds 50 at exactly 0.25) are decided
//!   by geometry, not by the last bit of rounding.
//! - "Centre on the object": the mask pixel nearest to the predicted centre or to a point of the
//!   opening axis within a quarter of the opening of it (outside the image: off); see
//!   [`center_on_object`]. An empty mask counts as no mask. Centre distances go to the nearest ground-truth centre; the relative one divides by
//!   that rectangle's length. Summary means use the top-1 prediction of images with ground truth.
//! - The raster comparison follows GR-ConvNet and `skimage.draw.polygon` pixel for pixel; see
//!   [`raster`].
//!
//! ```
//! use grasp_core::{Grasp, GraspRect};
//! use grasp_metrics::{angle_diff, matches, rect_iou, Evaluator, SweepConfig};
//!
//! let gt = GraspRect::new(0.0, 0.0, 0.0, 4.0, 2.0);
//! let pred = GraspRect::new(2.0, 0.0, 0.1, 4.0, 2.0);
//! // Shifted by half its length and turned by 0.1 rad: a bit under a third of the union is shared.
//! assert!(rect_iou(&pred, &gt) > 0.25);
//! assert!(angle_diff(&pred, &gt) < 30f64.to_radians());
//! assert!(matches(&pred, &gt, 0.25, 30f64.to_radians()));
//!
//! // A data set: images, best-first predictions, ground truth; every sweep in one pass.
//! let mut ev = Evaluator::new(SweepConfig::default());
//! ev.add_image("hit", &[Grasp { rect: pred, quality: 0.9 }], &[gt], None);
//! ev.add_image("miss", &[Grasp { rect: gt.translated(10.0, 0.0), quality: 0.8 }], &[gt], None);
//! let s = ev.summary();
//! assert_eq!((s.images, s.successes), (2, 1));
//! assert_eq!(s.jaccard_sweep["0.25"], 0.5);
//! assert!(!ev.records()[1].success);
//! ```

pub mod bench;
mod error;
mod eval;
mod iou;
mod polygon;
pub mod raster;
mod sweep;

pub use error::MetricsError;
pub use eval::{center_on_object, evaluate_image, EvalSummary, Evaluator, ImageRecord, PredictionRecord};
pub use iou::{angle_below, angle_diff, iou_above, matches, polygon_iou, rect_iou, TIE_TOLERANCE};
pub use sweep::{angle_key, jaccard_key, SweepConfig};
