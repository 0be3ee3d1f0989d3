//! Properties of the rendered maps that SPEC.md fixes.
use approx::assert_relative_eq;
use grasp_core::GraspRect;
use grasp_labels::angle_class::{angle_class, bin_distance};
use grasp_labels::encode::to_scale;
use grasp_labels::{encode, EncodeConfig, LabelMode};
use proptest::prelude::*;
use std::f64::consts::PI;

fn rect_strategy() -> impl Strategy<Value = GraspRect> {
    (-20.0f64..150.0, -20.0f64..150.0, -4.0f64..4.0, 3.0f64..120.0, 2.0f64..60.0)
        .prop_map(|(x, y, t, l, j)| GraspRect::new(x, y, t, l, j))
}

/// The point of `rect` at offsets `a` (along the opening axis) and `b` (along the jaw).
fn point(rect: &GraspRect, a: f64, b: f64) -> (f64, f64) {
    let (u, v) = (rect.opening_dir(), rect.jaw_dir());
    (rect.x + a * u.x + b * v.x, rect.y + a * u.y + b * v.y)
}

#[test]
fn ggt_is_one_on_the_axis_and_half_at_the_region_edge() {
    // theta = 0: the central axis is the column x = 50, the region |x - 50| <= 10.
    let cfg = EncodeConfig::new(128, LabelMode::Ggt);
    let maps = encode(&[GraspRect::new(50.0, 60.0, 0.0, 60.0, 30.0)], &cfg);
    let q = &maps.scales[0].quality;
    for row in 45..=75 {
        assert_eq!(q[[row, 50]], 1.0);
        assert_relative_eq!(q[[row, 40]], 0.5, epsilon = 1e-6);
        assert_relative_eq!(q[[row, 60]], 0.5, epsilon = 1e-6);
        assert!(q[[row, 45]] > 0.5 && q[[row, 45]] < 1.0);
        assert_eq!(q[[row, 39]], 0.0);
        assert_eq!(q[[row, 61]], 0.0);
    }
    assert_eq!(q[[44, 50]], 0.0);
    assert_eq!(q[[76, 50]], 0.0);
}

#[test]
fn binary_and_gauss2d_inside_the_region() {
    let rect = GraspRect::new(50.0, 60.0, 0.0, 60.0, 30.0);
    let b = encode(&[rect], &EncodeConfig::new(128, LabelMode::Binary));
    assert!((40..=60).all(|c| b.scales[0].quality[[45, c]] == 1.0));
    let g = encode(&[rect], &EncodeConfig::new(128, LabelMode::Gauss2d));
    let q = &g.scales[0].quality;
    assert_eq!(q[[60, 50]], 1.0);
    // sigma along the opening axis = 20 / 6, along the jaw = 30 / 6.
    let sa: f64 = 20.0 / 6.0;
    assert_relative_eq!(q[[60, 53]], (-9.0 / (2.0 * sa * sa)).exp() as f32, epsilon = 1e-6);
    assert_relative_eq!(q[[55, 50]], (-0.5f64).exp() as f32, epsilon = 1e-6);
    assert_eq!(q[[60, 61]], 0.0);
}

#[test]
fn angle_channels_wrap_around_pi() {
    // theta = -pi/18 is 17 pi/18 in [0, pi): class 17, so channels 14..=17 and, across the wrap,
    // 0..=2 are lit.
    let cfg = EncodeConfig::new(64, LabelMode::Ggt);
    let rect = GraspRect::new(30.0, 30.0, -PI / 18.0, 30.0, 12.0);
    let k = angle_class(rect.theta, 18);
    assert_eq!(k, 17);
    let m = encode(&[rect], &cfg);
    let a = &m.scales[0].angle;
    assert_eq!(a[[17, 30, 30]], 1.0);
    for c in [14, 15, 16, 0, 1, 2] {
        assert!(a[[c, 30, 30]] > 0.0, "channel {c}");
    }
    assert_relative_eq!(a[[0, 30, 30]], a[[16, 30, 30]]);
    assert_relative_eq!(a[[2, 30, 30]], (-4.5f64).exp() as f32, epsilon = 1e-7);
    for c in 3..=13 {
        assert_eq!(a[[c, 30, 30]], 0.0, "channel {c}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn maps_are_finite_and_in_unit_range(
        rects in prop::collection::vec(rect_strategy(), 0..6), mode in 0usize..3,
    ) {
        let cfg = EncodeConfig::new(128, LabelMode::ALL[mode]);
        let maps = encode(&rects, &cfg);
        prop_assert_eq!(maps.scales.len(), 3);
        for (s, m) in maps.scales.iter().enumerate() {
            let n = 128 >> s;
            prop_assert_eq!(m.quality.dim(), (n, n));
            prop_assert_eq!(m.angle.dim(), (18, n, n));
            for v in m.quality.iter().chain(m.angle.iter()).chain(m.width.iter()) {
                prop_assert!(v.is_finite() && (0.0..=1.0).contains(v));
            }
            // Quality, width and angles are zero at the same pixels.
            for ((&q, &w), col) in m.quality.iter().zip(m.width.iter()).zip(m.angle.lanes(ndarray::Axis(0))) {
                let lit = col.iter().any(|&v| v > 0.0);
                prop_assert_eq!(q > 0.0, lit);
                prop_assert_eq!(w > 0.0, lit);
            }
        }
    }

    #[test]
    fn ggt_axis_edge_and_angle_vector_at_any_pose(r in rect_strategy(), along in -0.999f64..0.999) {
        // Points on the central axis and just inside the region's edge, away from the border.
        let r = GraspRect { x: 64.0 + r.x.rem_euclid(1.0), y: 64.0 + r.y.rem_euclid(1.0), length_px: r.length_px.min(90.0), jaw_px: r.jaw_px.min(60.0), ..r };
        let cfg = EncodeConfig::new(128, LabelMode::Ggt);
        let m = encode(&[r], &cfg);
        let top = &m.scales[0];
        let k = angle_class(r.theta, 18);
        // Sample exact pixel positions: the pixel nearest a point, with its own offsets.
        let (ux, uy) = (r.theta.cos(), -r.theta.sin());
        let (vx, vy) = (r.theta.sin(), r.theta.cos());
        let (px, py) = point(&r, 0.0, along * r.jaw_px / 2.0);
        let (col, row) = (px.round() as usize, py.round() as usize);
        let (dx, dy) = (col as f64 - r.x, row as f64 - r.y);
        let (a, b) = (dx * ux + dy * uy, dx * vx + dy * vy);
        let half_a = r.length_px / 6.0;
        if a.abs() <= half_a && b.abs() <= r.jaw_px / 2.0 {
            let sigma = half_a / (2.0 * std::f64::consts::LN_2).sqrt();
            let q = (-a * a / (2.0 * sigma * sigma)).exp();
            prop_assert!((top.quality[[row, col]] as f64 - q).abs() < 1e-6);
            prop_assert!(top.quality[[row, col]] >= 0.5);
            for c in 0..18 {
                let d = bin_distance(c, k, 18);
                let want = if d > 3 { 0.0 } else { (-((d * d) as f64) / 2.0).exp() };
                prop_assert!((top.angle[[c, row, col]] as f64 - want).abs() < 1e-7);
            }
            prop_assert!((top.width[[row, col]] as f64 - (r.length_px / 64.0).min(1.0)).abs() < 1e-6);
        }
    }

    #[test]
    fn lower_scales_render_the_scaled_rectangles(r in rect_strategy(), mode in 0usize..3) {
        // Rendering the S/2 rectangle at full scale of a half-size config gives the S/2 map.
        let cfg = EncodeConfig::new(128, LabelMode::ALL[mode]);
        let half = EncodeConfig { size: 64, width_max_px: cfg.width_max_px / 2.0, ..cfg.clone() };
        let m = encode(&[r], &cfg);
        let h = encode(&[to_scale(&r, 1)], &half);
        prop_assert_eq!(&m.scales[1].quality, &h.scales[0].quality);
        prop_assert_eq!(&m.scales[1].angle, &h.scales[0].angle);
        prop_assert_eq!(&m.scales[1].width, &h.scales[0].width);
    }
}
