//! The exact metric against `fixtures/rect_iou.json` (shapely 2.2), and the anchors' raster
//! method against the same pairs. The reference values were made by
//! `../shared/fixtures/make_rect_fixtures.py`.

use grasp_core::{GraspRect, Point};
use grasp_metrics::bench::{load_fixture, PairCase};
use grasp_metrics::{angle_diff, iou_above, polygon_iou, raster, rect_iou};
use std::path::PathBuf;

fn shared_dir() -> PathBuf {
    let dir = std::env::var_os("GRASP_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared")));
    assert!(
        dir.join("fixtures").is_dir(),
        "shared folder not found at {} (set GRASP_SHARED to the folder holding fixtures/)",
        dir.display()
    );
    dir
}

fn cases() -> Vec<PairCase> {
    let path = shared_dir().join("fixtures/rect_iou.json");
    let cases = load_fixture(&path).unwrap_or_else(|e| panic!("{e}"));
    assert!(cases.len() >= 100, "{}: only {} cases", path.display(), cases.len());
    assert!(cases.iter().all(|c| c.iou.is_some() && c.angle_diff_deg.is_some()));
    cases
}

const TOL: f64 = 1e-9;

#[test]
fn polygon_iou_matches_shapely_on_every_case() {
    for (i, c) in cases().iter().enumerate() {
        let want = c.iou.unwrap();
        let got = polygon_iou(&c.a, &c.b);
        assert!((got - want).abs() <= TOL, "case {i}: polygon_iou {got} != {want}");
        let rev = |p: &[Point; 4]| [p[3], p[2], p[1], p[0]];
        let got_rev = polygon_iou(&rev(&c.b), &rev(&c.a));
        assert!((got_rev - want).abs() <= TOL, "case {i}: reversed/swapped {got_rev} != {want}");
    }
}

#[test]
fn rect_iou_and_angle_match_shapely_on_every_case() {
    for (i, c) in cases().iter().enumerate() {
        let (a, b) = (GraspRect::from_corners(&c.a), GraspRect::from_corners(&c.b));
        let want = c.iou.unwrap();
        let got = rect_iou(&a, &b);
        assert!((got - want).abs() <= TOL, "case {i}: rect_iou {got} != {want}");
        let got_ba = rect_iou(&b, &a);
        assert!((got_ba - want).abs() <= TOL, "case {i}: rect_iou(b, a) {got_ba} != {want}");
        let want_deg = c.angle_diff_deg.unwrap();
        let got_deg = angle_diff(&a, &b).to_degrees();
        assert!((got_deg - want_deg).abs() <= TOL, "case {i}: angle {got_deg} != {want_deg} degrees");
    }
}

#[test]
fn fixture_covers_the_hard_cases() {
    // The cases the README promises must be there for the tolerance above to mean anything.
    let cs = cases();
    let ious: Vec<f64> = cs.iter().map(|c| c.iou.unwrap()).collect();
    assert!(ious.iter().filter(|&&v| v == 0.0).count() >= 10, "disjoint");
    assert!(ious.iter().filter(|&&v| (v - 1.0).abs() < 1e-12).count() >= 10, "identical");
    assert!(ious.iter().filter(|&&v| v > 0.0 && v < 1.0 - 1e-9).count() >= 50, "partial overlaps");
    assert!(cs.iter().any(|c| c.a.iter().chain(&c.b).any(|p| p.x < 0.0 || p.y < 0.0)), "negative coords");
}

/// The issue measured in Python that GR-ConvNet's raster IoU errs by up to 0.093 and flips the
/// `> 0.25` decision on 9% of these pairs. Ours flips none; the anchors' way, reproduced in
/// `raster`, must flip some, and on float corners (how that measurement was made) it must
/// reproduce the measurement. Decisions use `iou_above` throughout: the fixture holds 50 pairs
/// whose exact IoU is 0.25 (shapely's value is 0.25 give or take 1e-14), a tie that never matches.
#[test]
fn raster_method_flips_decisions_and_ours_does_not() {
    let cs = cases();
    let n = cs.len() as f64;
    let decide = |v: f64| iou_above(v, 0.25);
    let mut flips = [0usize; 3];
    let mut max_err = [0.0f64; 3];
    for c in &cs {
        let want = c.iou.unwrap();
        let (a, b) = (GraspRect::from_corners(&c.a), GraspRect::from_corners(&c.b));
        let as_given = raster::Corners::AsGiven;
        let got =
            [rect_iou(&a, &b), raster::iou(&a, &b), raster::iou_corners(&c.a, &c.b, as_given, as_given)];
        for k in 0..3 {
            max_err[k] = max_err[k].max((got[k] - want).abs());
            flips[k] += usize::from(decide(got[k]) != decide(want));
        }
    }
    eprintln!(
        "flips at 0.25 of {n}: ours {}, raster (integer corners) {} ({:.1}%, max |error| {:.4}), \
         raster (float corners) {} ({:.1}%, max |error| {:.4})",
        flips[0],
        flips[1],
        100.0 * flips[1] as f64 / n,
        max_err[1],
        flips[2],
        100.0 * flips[2] as f64 / n,
        max_err[2]
    );
    assert_eq!(flips[0], 0);
    assert!(flips[1] > 0, "the raster method agreed on every decision");
    assert!(max_err[1] > 0.01, "the raster method was within {} everywhere", max_err[1]);
    let frac = flips[2] as f64 / n;
    assert!(
        (0.08..0.10).contains(&frac),
        "float-corner raster flipped {:.1}%, the issue measured 9%",
        100.0 * frac
    );
    assert!(
        (0.090..0.096).contains(&max_err[2]),
        "float-corner raster error {}, the issue measured 0.093",
        max_err[2]
    );
}
