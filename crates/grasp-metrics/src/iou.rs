//! The rectangle metric of SPEC.md: exact Jaccard index, angle difference modulo pi, match test.

use crate::polygon::{clipped_area, convex_hull4, convex_iou, iou_from_areas, HalfPlane};
use grasp_core::{angle_diff_mod_pi, GraspRect, Point};

/// Exact Jaccard index (intersection over union of the areas) of two grasp rectangles.
///
/// The rectangle `a` is expressed in the frame of `b`, where `b` is the axis-aligned box
/// `|x| <= length / 2, |y| <= jaw / 2`, and clipped by that box's four sides. Working about
/// `b`'s centre keeps the arithmetic at the size of the rectangles, whatever their position.
///
/// Always in `[0, 1]`; `rect_iou(a, a) == 1` up to rounding. A rectangle of zero area (or with
/// non-finite fields) has IoU 0 with everything, itself included: a union of zero area has no
/// meaningful ratio, and a degenerate grasp must never count as a match.
#[inline]
pub fn rect_iou(a: &GraspRect, b: &GraspRect) -> f64 {
    let (la, ja) = (a.length_px.abs(), a.jaw_px.abs());
    let (lb, jb) = (b.length_px.abs(), b.jaw_px.abs());
    let area_a = la * ja;
    let area_b = lb * jb;
    if !(area_a > 0.0 && area_b > 0.0) {
        return 0.0;
    }
    let (dx, dy) = (a.x - b.x, a.y - b.y);
    // Circumscribed circles apart: disjoint. Most ground-truth rectangles of an image are far
    // from a given prediction, so this saves the trigonometry for them.
    let reach = 0.5 * (la.hypot(ja) + lb.hypot(jb));
    if dx * dx + dy * dy > reach * reach {
        return 0.0;
    }
    let (sb, cb) = b.theta.sin_cos();
    // b's axes in the image: opening u = (cos, -sin), jaw v = (sin, cos).
    let cx = dx * cb - dy * sb;
    let cy = dx * sb + dy * cb;
    // a's axes in b's frame follow the same convention with the relative angle.
    let (sp, cp) = (a.theta - b.theta).sin_cos();
    let (hla, hja) = (0.5 * la, 0.5 * ja);
    let (ux, uy) = (hla * cp, -hla * sp);
    let (vx, vy) = (hja * sp, hja * cp);
    let subject = [
        Point::new(cx - ux - vx, cy - uy - vy),
        Point::new(cx + ux - vx, cy + uy - vy),
        Point::new(cx + ux + vx, cy + uy + vy),
        Point::new(cx - ux + vx, cy - uy + vy),
    ];
    let (hlb, hjb) = (0.5 * lb, 0.5 * jb);
    let planes = [
        HalfPlane { nx: 1.0, ny: 0.0, c: hlb },
        HalfPlane { nx: -1.0, ny: 0.0, c: hlb },
        HalfPlane { nx: 0.0, ny: 1.0, c: hjb },
        HalfPlane { nx: 0.0, ny: -1.0, c: hjb },
    ];
    iou_from_areas(area_a, area_b, clipped_area(&subject, &planes))
}

/// Exact Jaccard index of two quadrilaterals given by their corners in any order and either
/// orientation (Cornell order, reversed, or shuffled).
///
/// The corners of each are taken as their convex hull, so any rectangle (or convex
/// quadrilateral) is measured exactly; for four points not in convex position the inner one
/// is ignored. Degenerate (zero-area) quadrilaterals give 0, as in [`rect_iou`].
pub fn polygon_iou(a: &[Point; 4], b: &[Point; 4]) -> f64 {
    let pa = convex_hull4(a);
    let pb = convex_hull4(b);
    convex_iou(&pa, &pb)
}

/// Smallest angle between the two grasps' opening axes modulo pi, in radians, in `[0, pi/2]`.
#[inline]
pub fn angle_diff(a: &GraspRect, b: &GraspRect) -> f64 {
    angle_diff_mod_pi(a.theta, b.theta)
}

/// Values within this of a threshold are taken to equal it, and equality fails both strict
/// tests. The IoU and angles computed here carry about 1e-15 of rounding, while pairs whose
/// exact IoU is a threshold are common in constructed data (a half-length, half-jaw rectangle
/// inside another has IoU 0.25 exactly; angles of classified grasps are multiples of 10
/// degrees): without the tolerance such a pair would match or not by its last bit.
pub const TIE_TOLERANCE: f64 = 1e-12;

/// `iou > tau_j`, with ties (within [`TIE_TOLERANCE`]) failing.
#[inline]
pub fn iou_above(iou: f64, tau_j: f64) -> bool {
    iou > tau_j + TIE_TOLERANCE
}

/// `diff_rad < tau_a_rad`, with ties (within [`TIE_TOLERANCE`]) failing.
#[inline]
pub fn angle_below(diff_rad: f64, tau_a_rad: f64) -> bool {
    diff_rad < tau_a_rad - TIE_TOLERANCE
}

/// SPEC.md's match test: the Jaccard index strictly above `tau_j` and the angle difference
/// (modulo pi) strictly below `tau_a_rad` (see [`TIE_TOLERANCE`] for values at a threshold).
#[inline]
pub fn matches(pred: &GraspRect, gt: &GraspRect, tau_j: f64, tau_a_rad: f64) -> bool {
    angle_below(angle_diff(pred, gt), tau_a_rad) && iou_above(rect_iou(pred, gt), tau_j)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

    #[test]
    fn axis_aligned_overlaps() {
        let a = GraspRect::new(0.0, 0.0, 0.0, 4.0, 2.0);
        // Shifted by half the length: intersection 2 x 2 = 4, union 8 + 8 - 4 = 12.
        let b = a.translated(2.0, 0.0);
        assert_relative_eq!(rect_iou(&a, &b), 4.0 / 12.0, epsilon = 1e-15);
        // Contained: a 2 x 1 box in the middle.
        let c = GraspRect::new(0.5, 0.0, 0.0, 2.0, 1.0);
        assert_relative_eq!(rect_iou(&a, &c), 2.0 / 8.0, epsilon = 1e-15);
        assert_relative_eq!(rect_iou(&c, &a), 2.0 / 8.0, epsilon = 1e-15);
        // Touching along an edge: zero.
        assert_eq!(rect_iou(&a, &a.translated(4.0, 0.0)), 0.0);
        assert_eq!(rect_iou(&a, &a.translated(100.0, 0.0)), 0.0);
    }

    #[test]
    fn crossed_rectangles() {
        // A 4 x 2 box and the same turned by 90 degrees: the overlap is the central 2 x 2.
        let a = GraspRect::new(10.0, 10.0, 0.0, 4.0, 2.0);
        let b = GraspRect::new(10.0, 10.0, FRAC_PI_2, 4.0, 2.0);
        assert_relative_eq!(rect_iou(&a, &b), 4.0 / 12.0, epsilon = 1e-12);
        // A square and itself turned by 45 degrees: a regular octagon of area 8 (sqrt2 - 1) s^2.
        let s = GraspRect::new(0.0, 0.0, 0.0, 1.0, 1.0);
        let t = GraspRect::new(0.0, 0.0, FRAC_PI_4, 1.0, 1.0);
        let oct = 2.0 * (2f64.sqrt() - 1.0);
        assert_relative_eq!(rect_iou(&s, &t), oct / (2.0 - oct), epsilon = 1e-12);
    }

    #[test]
    fn identical_and_turned_by_pi() {
        let a = GraspRect::new(300.0, 200.0, 0.7, 60.0, 20.0);
        assert_relative_eq!(rect_iou(&a, &a), 1.0, epsilon = 1e-14);
        let b = GraspRect::new(300.0, 200.0, 0.7 + PI, 60.0, 20.0);
        assert_relative_eq!(rect_iou(&a, &b), 1.0, epsilon = 1e-12);
        assert_relative_eq!(angle_diff(&a, &b), 0.0, epsilon = 1e-12);
    }

    #[test]
    fn degenerate_and_tiny() {
        let a = GraspRect::new(5.0, 5.0, 0.3, 10.0, 5.0);
        let flat = GraspRect::new(5.0, 5.0, 0.3, 10.0, 0.0);
        assert_eq!(rect_iou(&a, &flat), 0.0);
        assert_eq!(rect_iou(&flat, &flat), 0.0);
        let tiny = GraspRect::new(5.0, 5.0, 0.3, 1e-6, 1e-6);
        assert_relative_eq!(rect_iou(&tiny, &tiny), 1.0, epsilon = 1e-9);
        assert_relative_eq!(rect_iou(&a, &tiny), 1e-12 / 50.0, max_relative = 1e-6);
        let nan = GraspRect { x: f64::NAN, ..a };
        assert_eq!(rect_iou(&a, &nan), 0.0);
    }

    #[test]
    fn strict_thresholds() {
        let a = GraspRect::new(0.0, 0.0, 0.0, 4.0, 2.0);
        // IoU 1/3.
        let b = a.translated(2.0, 0.0);
        assert!(matches(&a, &b, 0.25, 30f64.to_radians()));
        assert!(!matches(&a, &b, 0.34, 30f64.to_radians()));
        // Angle exactly at the threshold does not match (strictly below).
        let turned = GraspRect::new(0.0, 0.0, 0.25, 4.0, 2.0);
        let d = angle_diff(&a, &turned);
        assert!(!matches(&a, &turned, 0.25, d));
        assert!(!matches(&a, &turned, 0.25, d + 1e-13));
        assert!(matches(&a, &turned, 0.25, d + 1e-9));
        // IoU exactly at the threshold does not match (strictly above).
        let iou = rect_iou(&a, &b);
        assert!(!matches(&a, &b, iou, 1.0));
        // IoU 1 never exceeds a threshold of 1.
        assert!(!matches(&a, &a, 1.0, 1.0));
        // A quarter-area rectangle inside, at an awkward angle and position: IoU 0.25 exactly,
        // up to rounding, which must not decide the match.
        let big = GraspRect::new(123.456, 78.9, 0.987, 47.3, 21.1);
        let quarter = GraspRect::new(big.x, big.y, big.theta, big.length_px / 2.0, big.jaw_px / 2.0);
        let iou = rect_iou(&big, &quarter);
        assert!((iou - 0.25).abs() < 1e-14, "{iou}");
        assert!(!matches(&big, &quarter, 0.25, 0.1));
        assert!(matches(&big, &quarter, 0.2499, 0.1));
    }

    #[test]
    fn polygon_iou_matches_rect_iou() {
        let a = GraspRect::new(100.0, 80.0, 0.4, 50.0, 20.0);
        let b = GraspRect::new(110.0, 85.0, -0.2, 40.0, 25.0);
        let (ca, cb) = (a.corners(), b.corners());
        assert_relative_eq!(polygon_iou(&ca, &cb), rect_iou(&a, &b), epsilon = 1e-12);
        let rev = [cb[3], cb[2], cb[1], cb[0]];
        let shuffled = [ca[2], ca[0], ca[3], ca[1]];
        assert_relative_eq!(polygon_iou(&shuffled, &rev), rect_iou(&a, &b), epsilon = 1e-12);
    }
}
