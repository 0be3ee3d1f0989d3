//! Cost of undistorting a pixel and of a full grasp pose (run: `cargo bench -p robot-pose`).
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use robot_pose::{grasp_pose, CameraIntrinsics, Distortion, ImageGrasp, Isometry3, PoseConfig};

fn camera() -> CameraIntrinsics {
    // Coefficients of the fixture's camera (a 640x480 plumb_bob calibration).
    CameraIntrinsics::pinhole(733.87, 1062.85, 309.32, 253.46, 640, 480).with_distortion(
        Distortion::PlumbBob { k1: -0.0753, k2: -0.00767, p1: 0.000655, p2: -0.000182, k3: 0.000992 },
    )
}

fn bench(c: &mut Criterion) {
    let cam = camera();
    c.bench_function("undistort_pixel plumb_bob", |b| {
        b.iter(|| cam.undistort_pixel(black_box(600.0), black_box(20.0)))
    });
    let grasp = ImageGrasp { u: 500.0, v: 100.0, theta: 0.7, width_px: 60.0, depth_m: Some(0.6) };
    let robot_from_camera = Isometry3::translation(0.1, 0.2, 0.3);
    let cfg = PoseConfig::default();
    c.bench_function("grasp_pose plumb_bob", |b| {
        b.iter(|| grasp_pose(black_box(&grasp), &cam, &robot_from_camera, &cfg).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
