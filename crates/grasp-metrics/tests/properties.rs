//! Invariants of the exact IoU that hold for every pair of rectangles.

use grasp_core::{GraspRect, Point};
use grasp_metrics::{angle_diff, polygon_iou, rect_iou};
use proptest::prelude::*;
use std::f64::consts::PI;

fn rect() -> impl Strategy<Value = GraspRect> {
    (-50.0f64..700.0, -50.0f64..500.0, -4.0f64..4.0, 0.01f64..150.0, 0.01f64..80.0)
        .prop_map(|(x, y, t, l, j)| GraspRect::new(x, y, t, l, j))
}

/// A second rectangle near the first, so that most pairs overlap partly.
fn pair() -> impl Strategy<Value = (GraspRect, GraspRect)> {
    (rect(), -1.0f64..1.0, -1.0f64..1.0, -2.0f64..2.0, 0.3f64..2.0, 0.3f64..2.0).prop_map(
        |(a, dx, dy, dt, sl, sj)| {
            let b = GraspRect::new(
                a.x + dx * a.length_px,
                a.y + dy * a.length_px,
                a.theta + dt,
                a.length_px * sl,
                a.jaw_px * sj,
            );
            (a, b)
        },
    )
}

fn turn(p: Point, angle: f64, pivot: Point) -> Point {
    let (s, c) = angle.sin_cos();
    let (dx, dy) = (p.x - pivot.x, p.y - pivot.y);
    Point::new(pivot.x + c * dx + s * dy, pivot.y - s * dx + c * dy)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn symmetric_and_bounded((a, b) in pair()) {
        let ab = rect_iou(&a, &b);
        let ba = rect_iou(&b, &a);
        prop_assert!((0.0..=1.0).contains(&ab), "{ab}");
        prop_assert!((ab - ba).abs() < 1e-12, "{ab} vs {ba}");
        let d = angle_diff(&a, &b);
        prop_assert!((0.0..=PI / 2.0 + 1e-15).contains(&d));
        prop_assert!((d - angle_diff(&b, &a)).abs() < 1e-15);
    }

    #[test]
    fn self_iou_is_one(a in rect()) {
        prop_assert!((rect_iou(&a, &a) - 1.0).abs() < 1e-12);
        prop_assert!((polygon_iou(&a.corners(), &a.corners()) - 1.0).abs() < 1e-12);
        // The same grasp turned by pi has the same corners, in another order.
        let flipped = GraspRect::new(a.x, a.y, a.theta + PI, a.length_px, a.jaw_px);
        prop_assert!((rect_iou(&a, &flipped) - 1.0).abs() < 1e-9);
    }

    #[test]
    fn polygon_and_rect_paths_agree((a, b) in pair()) {
        let r = rect_iou(&a, &b);
        let p = polygon_iou(&a.corners(), &b.corners());
        prop_assert!((r - p).abs() < 1e-9, "{r} vs {p}");
        prop_assert!((polygon_iou(&b.corners(), &a.corners()) - p).abs() < 1e-12);
    }

    #[test]
    fn corner_order_does_not_matter((a, b) in pair(), pa in 0usize..24, pb in 0usize..24) {
        let perm = |k: usize| {
            // The k-th of the 24 permutations of 0..4 (Lehmer code).
            let mut pool = vec![0usize, 1, 2, 3];
            let mut out = [0usize; 4];
            let mut k = k;
            for (i, f) in [6usize, 2, 1, 1].iter().enumerate() {
                out[i] = pool.remove(k / f);
                k %= f;
            }
            out
        };
        let (ca, cb) = (a.corners(), b.corners());
        let (qa, qb) = (perm(pa), perm(pb));
        let sa = [ca[qa[0]], ca[qa[1]], ca[qa[2]], ca[qa[3]]];
        let sb = [cb[qb[0]], cb[qb[1]], cb[qb[2]], cb[qb[3]]];
        let want = polygon_iou(&ca, &cb);
        let got = polygon_iou(&sa, &sb);
        prop_assert!((got - want).abs() < 1e-12, "{got} vs {want}");
    }

    #[test]
    fn invariant_under_moving_both((a, b) in pair(), dx in -1e3f64..1e3, dy in -1e3f64..1e3, t in -4.0f64..4.0) {
        let want = rect_iou(&a, &b);
        let moved = rect_iou(&a.translated(dx, dy), &b.translated(dx, dy));
        prop_assert!((moved - want).abs() < 1e-9, "translated {moved} vs {want}");
        let pivot = Point::new(dx, dy);
        let turned = rect_iou(&a.rotated(t, pivot), &b.rotated(t, pivot));
        prop_assert!((turned - want).abs() < 1e-9, "rotated {turned} vs {want}");
        let ca = a.corners().map(|p| turn(p, t, pivot));
        let cb = b.corners().map(|p| turn(p, t, pivot));
        let poly = polygon_iou(&ca, &cb);
        prop_assert!((poly - want).abs() < 1e-9, "rotated corners {poly} vs {want}");
        prop_assert!((angle_diff(&a.rotated(t, pivot), &b.rotated(t, pivot)) - angle_diff(&a, &b)).abs() < 1e-9);
    }

    #[test]
    fn scaling_both_keeps_iou((a, b) in pair(), k in 1e-3f64..1e3) {
        let want = rect_iou(&a, &b);
        let got = rect_iou(&a.scaled(k), &b.scaled(k));
        prop_assert!((got - want).abs() < 1e-9, "{got} vs {want}");
    }

    #[test]
    fn containment_gives_area_ratio(a in rect(), f in 0.05f64..1.0, g in 0.05f64..1.0) {
        let inner = GraspRect::new(a.x, a.y, a.theta, a.length_px * f, a.jaw_px * g);
        let got = rect_iou(&a, &inner);
        prop_assert!((got - f * g).abs() < 1e-9, "{got} vs {}", f * g);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]

    /// Sliding a rectangle along its own axis: two pairs of collinear (in floating point, nearly
    /// collinear) edges, the case that breaks careless clippers.
    #[test]
    fn sliding_along_an_axis(a in rect(), s in 0.0f64..1.2, along_jaw in any::<bool>()) {
        let (dir, size) = if along_jaw { (a.jaw_dir(), a.jaw_px) } else { (a.opening_dir(), a.length_px) };
        let b = a.translated(dir.x * s * size, dir.y * s * size);
        let want = if s >= 1.0 { 0.0 } else { (1.0 - s) / (1.0 + s) };
        let got = rect_iou(&a, &b);
        prop_assert!((got - want).abs() < 1e-9, "{got} vs {want}");
        let poly = polygon_iou(&a.corners(), &b.corners());
        prop_assert!((poly - want).abs() < 1e-9, "polygon {poly} vs {want}");
    }
}
