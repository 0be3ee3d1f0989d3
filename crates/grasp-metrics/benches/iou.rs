//! Exact IoU + angle against the anchors' rasterised IoU on the same seeded pairs.
//! `cargo bench -p grasp-metrics --bench iou`

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use grasp_core::Grasp;
use grasp_core::GraspRect;
use grasp_metrics::bench::random_pairs;
use grasp_metrics::{angle_diff, evaluate_image, polygon_iou, raster, rect_iou, SweepConfig};
use std::hint::black_box;

fn pairs(n: usize) -> (Vec<(GraspRect, GraspRect)>, Vec<grasp_metrics::bench::PairCase>) {
    let cases = random_pairs(42, n);
    let rects =
        cases.iter().map(|c| (GraspRect::from_corners(&c.a), GraspRect::from_corners(&c.b))).collect();
    (rects, cases)
}

fn metric(c: &mut Criterion) {
    let (rects, cases) = pairs(1000);
    let mut group = c.benchmark_group("iou_plus_angle");
    group.throughput(Throughput::Elements(rects.len() as u64));
    group.bench_function("rect_iou", |b| {
        b.iter(|| rects.iter().map(|(p, q)| rect_iou(p, q) + angle_diff(p, q)).sum::<f64>())
    });
    group.bench_function("polygon_iou", |b| {
        b.iter(|| cases.iter().map(|c| polygon_iou(black_box(&c.a), black_box(&c.b))).sum::<f64>())
    });
    group.finish();

    let few = &rects[..50];
    let mut group = c.benchmark_group("raster");
    group.throughput(Throughput::Elements(few.len() as u64));
    group.sample_size(20);
    group.bench_function("raster_iou", |b| {
        b.iter(|| few.iter().map(|(p, q)| raster::iou(p, q) + angle_diff(p, q)).sum::<f64>())
    });
    group.finish();
}

fn image(c: &mut Criterion) {
    // One image: 5 predictions (top-5) against 20 ground-truth rectangles, all threshold pairs.
    let (rects, _) = pairs(25);
    let preds: Vec<Grasp> = rects[..5].iter().map(|(p, _)| Grasp { rect: *p, quality: 1.0 }).collect();
    let gts: Vec<GraspRect> = rects[5..].iter().map(|(_, q)| *q).collect();
    let cfg = SweepConfig { top_n: 5, ..SweepConfig::default() };
    c.bench_function("evaluate_image_5x20", |b| {
        b.iter_batched(
            || (),
            |()| evaluate_image(&cfg, "img", black_box(&preds), black_box(&gts), None),
            BatchSize::SmallInput,
        )
    });
}

criterion_group!(benches, metric, image);
criterion_main!(benches);
