//! Scores predictions with the exact rectangle metric: a few images with ground truth and
//! best-first predictions, the headline success rate, the sweeps and the per-image records.
//!
//! `cargo run -p grasp-metrics --example score_predictions`
use grasp_core::{Grasp, GraspRect};
use grasp_metrics::{angle_diff, rect_iou, Evaluator, SweepConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let gt = [GraspRect::new(100.0, 100.0, 0.0, 60.0, 20.0), GraspRect::new(200.0, 120.0, 1.2, 50.0, 20.0)];
    let images: [(&str, Vec<Grasp>); 3] = [
        ("close", vec![grasp(104.0, 98.0, 5.0, 0.9)]),
        ("turned too far", vec![grasp(100.0, 100.0, 35.0, 0.8)]),
        ("second ground truth", vec![grasp(198.0, 121.0, 70.0, 0.7)]),
    ];
    let mut ev = Evaluator::try_new(SweepConfig::default())?;
    for (id, preds) in &images {
        let best = &preds[0].rect;
        let (iou, diff) = gt
            .iter()
            .map(|g| (rect_iou(best, g), angle_diff(best, g).to_degrees()))
            .fold((0.0, 0.0), |a, b| if b.0 > a.0 { b } else { a });
        let rec = ev.add_image(id, preds, &gt, None);
        println!("{id:>20}: best IoU {iou:.3} at {diff:.1} degrees -> success {}", rec.success);
    }
    let s = ev.summary();
    println!("success rate {:.3} over {} images", s.success_rate, s.images);
    println!("Jaccard sweep {:?}", s.jaccard_sweep);
    println!("angle sweep {:?}", s.angle_sweep);
    Ok(())
}

fn grasp(x: f64, y: f64, theta_deg: f64, quality: f64) -> Grasp {
    Grasp { rect: GraspRect::new(x, y, theta_deg.to_radians(), 55.0, 20.0), quality }
}
