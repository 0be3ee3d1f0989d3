//! Image-level success, the sweeps and the false-positive checks.

use grasp_core::{Grasp, GraspRect};
use grasp_metrics::{evaluate_image, EvalSummary, Evaluator, SweepConfig};
use ndarray::Array2;

fn g(rect: GraspRect, quality: f64) -> Grasp {
    Grasp { rect, quality }
}

/// A 60 x 20 rectangle shifted along its axis by `s` of its length has IoU (1 - s) / (1 + s).
fn shifted(gt: &GraspRect, s: f64, dtheta_deg: f64) -> GraspRect {
    GraspRect::new(gt.x + s * gt.length_px, gt.y, gt.theta + dtheta_deg.to_radians(), gt.length_px, gt.jaw_px)
}

fn gt() -> GraspRect {
    GraspRect::new(100.0, 100.0, 0.0, 60.0, 20.0)
}

#[test]
fn sweeps_follow_the_strict_thresholds() {
    let mut ev = Evaluator::new(SweepConfig::default());
    // IoU 0.5 / 1.5 = 0.333: passes 0.25 and 0.30, fails 0.35 and up; angle 0.
    ev.add_image("a", &[g(shifted(&gt(), 0.5, 0.0), 0.9)], &[gt()], None);
    // IoU 1 at 22 degrees: the turned rectangle's IoU is well above 0.25; fails 20, 15, 10.
    let rec = ev.add_image("b", &[g(shifted(&gt(), 0.0, 22.0), 0.8)], &[gt()], None).clone();
    assert!(rec.success);
    assert_eq!(rec.angle_success, vec![true, true, false, false, false]);
    // No match: angle 40 degrees.
    ev.add_image("c", &[g(shifted(&gt(), 0.0, 40.0), 0.7)], &[gt()], None);
    // No prediction at all.
    ev.add_image("d", &[], &[gt()], None);
    let s = ev.summary();
    assert_eq!(s.images, 4);
    assert_eq!(s.successes, 2);
    assert!((s.success_rate - 0.5).abs() < 1e-15);
    let j: Vec<f64> = ["0.25", "0.30", "0.35", "0.40", "0.45"].iter().map(|k| s.jaccard_sweep[*k]).collect();
    // Image b's IoU at 22 degrees:
    let iou_b = grasp_metrics::rect_iou(&shifted(&gt(), 0.0, 22.0), &gt());
    let b_passes = |t: f64| usize::from(iou_b > t);
    let want: Vec<f64> = [0.25, 0.30, 0.35, 0.40, 0.45]
        .iter()
        .map(|&t| (usize::from(1.0 / 3.0 > t) + b_passes(t)) as f64 / 4.0)
        .collect();
    assert_eq!(j, want);
    let a: Vec<f64> = ["30", "25", "20", "15", "10"].iter().map(|k| s.angle_sweep[*k]).collect();
    assert_eq!(a, vec![0.5, 0.5, 0.25, 0.25, 0.25]);
    assert_eq!(s.images_without_predictions, 1);
    assert_eq!(ev.records().len(), 4);
}

#[test]
fn top_n_and_matched_indices() {
    let gts = [GraspRect::new(300.0, 50.0, 0.0, 60.0, 20.0), gt()];
    let preds = [g(shifted(&gt(), 0.0, 80.0), 0.9), g(shifted(&gt(), 0.1, 5.0), 0.8)];
    let top1 = evaluate_image(&SweepConfig::default(), "x", &preds, &gts, None);
    assert!(!top1.success);
    assert_eq!(top1.predictions.len(), 1);
    let p = &top1.predictions[0];
    assert_eq!(p.best_iou_gt, Some(1));
    assert!((p.best_iou - grasp_metrics::rect_iou(&preds[0].rect, &gt())).abs() < 1e-15);
    assert!((p.angle_error_deg.unwrap() - 80.0).abs() < 1e-9);
    assert_eq!(p.matched_gt, None);
    let cfg3 = SweepConfig { top_n: 3, ..SweepConfig::default() };
    let top3 = evaluate_image(&cfg3, "x", &preds, &gts, None);
    assert!(top3.success);
    assert_eq!(top3.matched_rank, Some(1));
    assert_eq!(top3.predictions[1].matched_gt, Some(1));
    assert_eq!(top3.predictions[1].nearest_gt, Some(1));
    assert!((top3.predictions[1].center_dist_px.unwrap() - 6.0).abs() < 1e-9);
    assert!((top3.predictions[1].center_dist_rel.unwrap() - 0.1).abs() < 1e-12);
}

#[test]
fn off_object_successes_are_reported() {
    // The object covers columns 95..=105 only; a prediction shifted by 0.4 lengths (24 px)
    // still passes the rectangle metric (IoU 0.43) but is centred off the object: the inner half
    // of its opening (columns 109..=139) misses it.
    let mut mask = Array2::from_elem((200, 200), false);
    for r in 90..=110 {
        for c in 95..=105 {
            mask[[r, c]] = true;
        }
    }
    let mut ev = Evaluator::new(SweepConfig::default());
    let on = ev.add_image("on", &[g(shifted(&gt(), 0.05, 0.0), 1.0)], &[gt()], Some(mask.view())).clone();
    assert_eq!(on.success_on_object, Some(true));
    let off = ev.add_image("off", &[g(shifted(&gt(), 0.4, 0.0), 1.0)], &[gt()], Some(mask.view())).clone();
    assert!(off.success);
    assert_eq!(off.predictions[0].center_on_object, Some(false));
    assert_eq!(off.success_on_object, Some(false));
    ev.add_image("nomask", &[g(gt(), 1.0)], &[gt()], None);
    let s = ev.summary();
    assert_eq!(s.success_rate, 1.0);
    assert_eq!(s.images_with_mask, 2);
    assert_eq!(s.center_on_object_rate, Some(0.5));
    assert_eq!(s.success_on_object_rate, Some(0.5));
    assert_eq!(s.successes_off_object, Some(1));
    // Mean over the three top-1 predictions: 3 px, 24 px, 0 px.
    assert!((s.mean_center_dist_px - 9.0).abs() < 1e-9, "{}", s.mean_center_dist_px);
    assert!((s.mean_center_dist_rel - 0.15).abs() < 1e-9);
}

#[test]
fn summary_round_trips_through_json_and_empty_means_are_null() {
    let ev = Evaluator::new(SweepConfig::default());
    let s = ev.summary();
    assert_eq!(s.images, 0);
    assert_eq!(s.success_rate, 0.0);
    let text = serde_json::to_string(&s).unwrap();
    assert!(text.contains("\"mean_center_dist_px\":null"), "{text}");
    let back: EvalSummary = serde_json::from_str(&text).unwrap();
    assert!(back.mean_center_dist_px.is_nan());
    assert_eq!(serde_json::to_string(&back).unwrap(), text);

    let mut ev = Evaluator::new(SweepConfig::default());
    ev.add_image("a", &[g(gt(), 1.0)], &[gt()], None);
    let s = ev.summary();
    let back: EvalSummary = serde_json::from_str(&serde_json::to_string(&s).unwrap()).unwrap();
    assert_eq!(back, s);
    let rec = serde_json::to_string(&ev.records()[0]).unwrap();
    assert!(rec.contains("\"matched_gt\":0"), "{rec}");
}

#[test]
fn merge_and_push_record() {
    let cfg = SweepConfig::default();
    let mut a = Evaluator::new(cfg.clone());
    a.add_image("1", &[g(gt(), 1.0)], &[gt()], None);
    let mut b = Evaluator::new(cfg.clone());
    b.push_record(evaluate_image(&cfg, "2", &[], &[gt()], None));
    a.merge(b).unwrap();
    assert_eq!(a.summary().images, 2);
    assert_eq!(a.summary().success_rate, 0.5);
    let other = Evaluator::new(SweepConfig { top_n: 5, ..cfg });
    assert!(a.merge(other).is_err());
    assert!(Evaluator::try_new(SweepConfig { top_n: 0, ..SweepConfig::default() }).is_err());
}

#[test]
fn a_grasp_across_a_gap_is_on_the_object_and_an_empty_mask_is_no_mask() {
    // A ring: material at columns 80..=85 and 115..=120, a hole in between. The ground truth
    // grasps the near side of the ring with its centre in the hole, 12 px from the material:
    // within a quarter of its 60 px opening, so on the object; 20 px away is not.
    let mut mask = Array2::from_elem((200, 200), false);
    for r in 80..=120 {
        for c in (80..=85).chain(115..=120) {
            mask[[r, c]] = true;
        }
    }
    let across = GraspRect::new(97.0, 100.0, 0.0, 60.0, 20.0);
    assert!(!mask[[100, 97]]);
    assert!(grasp_metrics::center_on_object(&mask.view(), &across));
    let far = GraspRect::new(100.0, 100.0, 0.0, 36.0, 20.0);
    assert!(!grasp_metrics::center_on_object(&mask.view(), &far), "9 px reach misses 15 px gaps");
    let turned = GraspRect::new(100.0, 100.0, std::f64::consts::FRAC_PI_2, 60.0, 20.0);
    assert!(!grasp_metrics::center_on_object(&mask.view(), &turned), "the opening axis runs down the hole");

    let empty = Array2::from_elem((200, 200), false);
    let rec = evaluate_image(&SweepConfig::default(), "flat", &[g(gt(), 1.0)], &[gt()], Some(empty.view()));
    assert!(!rec.has_mask);
    assert_eq!((rec.success_on_object, rec.predictions[0].center_on_object), (None, None));
}
