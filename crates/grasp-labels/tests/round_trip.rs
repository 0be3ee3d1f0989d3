//! Encode rectangles, decode the full-scale maps, get the rectangles back: centre within 1 px,
//! angle within half a bin, length within 2 %.
use grasp_core::{angle_diff_mod_pi, Grasp, GraspRect};
use grasp_labels::{
    decode, decode_cos_sin, encode, encode_regression, DecodeConfig, EncodeConfig, LabelMode,
};
use proptest::prelude::*;
use std::f64::consts::PI;

const SIZE: usize = 224;
const HALF_BIN: f64 = PI / 36.0 + 1e-9;

fn decode_full(rects: &[GraspRect], mode: LabelMode, dc: &DecodeConfig) -> Vec<Grasp> {
    let cfg = EncodeConfig::new(SIZE, mode);
    let maps = encode(rects, &cfg);
    let m = &maps.scales[0];
    decode(m.quality.view(), m.angle.view(), m.width.view(), dc)
}

fn default_decode(top_n: usize) -> DecodeConfig {
    DecodeConfig { top_n, ..DecodeConfig::for_encoding(&EncodeConfig::new(SIZE, LabelMode::Ggt)) }
}

fn recovered(want: &GraspRect, got: &Grasp) -> Result<(), String> {
    let g = &got.rect;
    let centre = (g.x - want.x).hypot(g.y - want.y);
    let angle = angle_diff_mod_pi(g.theta, want.theta);
    let length = (g.length_px - want.length_px).abs() / want.length_px;
    if centre <= 1.0 && angle <= HALF_BIN && length <= 0.02 {
        Ok(())
    } else {
        Err(format!("want {want:?}, got {g:?}: centre off {centre:.3} px, angle off {angle:.4}, length off {length:.4}"))
    }
}

/// The decoded grasp that matches `want`, if any.
fn find(want: &GraspRect, got: &[Grasp]) -> Result<(), String> {
    let errs: Vec<String> = got.iter().map(|g| recovered(want, g)).filter_map(Result::err).collect();
    if errs.len() < got.len() {
        Ok(())
    } else {
        Err(format!("{want:?} not among {} grasps: {errs:?}", got.len()))
    }
}

#[test]
fn every_mode_every_angle() {
    for mode in LabelMode::ALL {
        for step in 0..90 {
            let theta = -PI / 2.0 + step as f64 * PI / 90.0;
            for &(length, jaw) in &[(60.0, 24.0), (30.0, 12.0), (100.0, 40.0)] {
                let want = GraspRect::new(110.3, 97.6, theta, length, jaw);
                let got = decode_full(&[want], mode, &default_decode(1));
                assert_eq!(got.len(), 1, "{mode} {want:?}");
                recovered(&want, &got[0]).unwrap_or_else(|e| panic!("{mode}: {e}"));
                assert_eq!(got[0].rect.jaw_px, got[0].rect.length_px * 0.5);
            }
        }
    }
}

#[test]
fn near_the_border() {
    // The regions end 0-2 px from the border; the rectangles themselves leave the image.
    for mode in LabelMode::ALL {
        for theta in [0.0, 0.3, PI / 4.0, -1.1, -PI / 2.0] {
            for (x, y) in [(0.0, 0.0), (223.0, 0.0), (0.0, 223.0), (223.0, 223.0), (112.0, 0.0)] {
                let (length, jaw) = (72.0, 20.0);
                let probe = GraspRect::new(0.0, 0.0, theta, length, jaw);
                let u = probe.opening_dir();
                let v = probe.jaw_dir();
                // Half extents of the region's bounding box, plus 1 px of margin.
                let ex = length / 6.0 * u.x.abs() + jaw / 2.0 * v.x.abs() + 1.0;
                let ey = length / 6.0 * u.y.abs() + jaw / 2.0 * v.y.abs() + 1.0;
                let cx = if x == 0.0 {
                    ex
                } else if x == 223.0 {
                    223.0 - ex
                } else {
                    x
                };
                let cy = if y == 0.0 { ey } else { 223.0 - ey };
                let want = GraspRect::new(cx, cy, theta, length, jaw);
                let got = decode_full(&[want], mode, &default_decode(1));
                assert_eq!(got.len(), 1, "{mode} {want:?}");
                recovered(&want, &got[0]).unwrap_or_else(|e| panic!("{mode} near border: {e}"));
            }
        }
    }
}

#[test]
fn border_peaks_are_kept_unless_excluded() {
    let want = GraspRect::new(6.0, 120.0, 0.0, 30.0, 30.0);
    let keep = decode_full(&[want], LabelMode::Ggt, &default_decode(1));
    assert_eq!(keep.len(), 1);
    let dc = DecodeConfig { exclude_border_px: 20, ..default_decode(1) };
    assert!(decode_full(&[want], LabelMode::Ggt, &dc).is_empty());
}

#[test]
fn two_crossing_rectangles_both_recoverable() {
    // The rectangles cross; their middle thirds do not overlap.
    let a = GraspRect::new(80.0, 112.0, 0.0, 90.0, 30.0);
    let b = GraspRect::new(120.0, 75.0, PI / 2.0 - 0.2, 80.0, 30.0);
    for mode in LabelMode::ALL {
        let got = decode_full(&[a, b], mode, &DecodeConfig { min_distance_px: 10, ..default_decode(5) });
        assert_eq!(got.len(), 2, "{mode}: {got:?}");
        find(&a, &got).unwrap_or_else(|e| panic!("{mode}: {e}"));
        find(&b, &got).unwrap_or_else(|e| panic!("{mode}: {e}"));
    }
}

#[test]
fn two_rectangles_through_one_centre_give_two_angles_at_one_peak() {
    // Max-combined angle channels hold both angles where the regions overlap.
    let a = GraspRect::new(100.0, 100.0, 0.1, 60.0, 30.0);
    let b = GraspRect::new(100.0, 100.0, 1.4, 60.0, 30.0);
    let dc = DecodeConfig { angles_per_peak: 2, ..default_decode(5) };
    for mode in LabelMode::ALL {
        let got = decode_full(&[a, b], mode, &dc);
        assert_eq!(got.len(), 2, "{mode}: {got:?}");
        find(&a, &got).unwrap_or_else(|e| panic!("{mode}: {e}"));
        find(&b, &got).unwrap_or_else(|e| panic!("{mode}: {e}"));
    }
    // One angle per peak unless asked.
    assert_eq!(decode_full(&[a, b], LabelMode::Ggt, &default_decode(5)).len(), 1);
}

#[test]
fn small_gauss2d_regions_need_a_lower_threshold() {
    // A 15 x 3 px rectangle: its 5 x 3 px 2-D Gaussian peaks near 0.1 once blurred.
    let want = GraspRect::new(100.0, 100.0, 0.0, 15.0, 3.0);
    assert!(decode_full(&[want], LabelMode::Gauss2d, &default_decode(1)).is_empty());
    let low = DecodeConfig { threshold: 0.05, ..default_decode(1) };
    let got = decode_full(&[want], LabelMode::Gauss2d, &low);
    recovered(&want, &got[0]).unwrap();
    // The same rectangle decodes at the default threshold with ggt and binary labels.
    for mode in [LabelMode::Ggt, LabelMode::Binary] {
        recovered(&want, &decode_full(&[want], mode, &default_decode(1))[0]).unwrap();
    }
}

#[test]
fn fixed_jaw_overrides_the_ratio() {
    let want = GraspRect::new(100.0, 90.0, 0.7, 50.0, 20.0);
    let got =
        decode_full(&[want], LabelMode::Ggt, &DecodeConfig { fixed_jaw_px: Some(17.0), ..default_decode(1) });
    assert_eq!(got[0].rect.jaw_px, 17.0);
}

#[test]
fn cos_sin_maps_round_trip() {
    let cfg = EncodeConfig::new(SIZE, LabelMode::Binary);
    for step in 0..36 {
        let theta = -PI / 2.0 + step as f64 * PI / 36.0;
        let want = GraspRect::new(120.4, 101.2, theta, 66.0, 26.0);
        let maps = encode_regression(&[want], &cfg);
        let m = &maps[0];
        let got = decode_cos_sin(
            m.quality.view(),
            m.cos2.view(),
            m.sin2.view(),
            m.width.view(),
            &default_decode(1),
        );
        assert_eq!(got.len(), 1);
        let g = &got[0].rect;
        assert!((g.x - want.x).hypot(g.y - want.y) <= 1.0, "{g:?} vs {want:?}");
        // Regression keeps the exact angle.
        assert!(angle_diff_mod_pi(g.theta, want.theta) < 1e-5, "{g:?} vs {want:?}");
        assert!((g.length_px - want.length_px).abs() / want.length_px <= 0.02);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn random_rectangles_round_trip(
        x in 40.0f64..184.0, y in 40.0f64..184.0, theta in -PI..PI,
        length in 20.0f64..110.0, jaw_ratio in 0.2f64..0.8, mode in 0usize..3,
    ) {
        // Jaws of at least 8 px: smaller gauss2d regions blur below the default threshold.
        let want = GraspRect::new(x, y, theta, length, (length * jaw_ratio).max(8.0));
        let got = decode_full(&[want], LabelMode::ALL[mode], &default_decode(1));
        prop_assert_eq!(got.len(), 1);
        prop_assert!(recovered(&want, &got[0]).is_ok(), "{}", recovered(&want, &got[0]).unwrap_err());
    }
}
