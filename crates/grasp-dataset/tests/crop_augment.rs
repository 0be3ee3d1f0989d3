//! Crops and augmentation move images, mask and rectangles together.
use grasp_core::{angle_diff_mod_pi, GraspRect, Point};
use grasp_dataset::synth::{render_scene, SynthConfig};
use grasp_dataset::*;
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn scene(i: usize) -> Sample {
    render_scene(&SynthConfig { size_px: 320, ..SynthConfig::default() }, i).unwrap().to_sample()
}

/// Full-size (640 x 480) scenes, rendered once: at this size thin handles are several pixels wide.
fn full_scene(i: usize) -> &'static Sample {
    static SCENES: std::sync::OnceLock<Vec<Sample>> = std::sync::OnceLock::new();
    &SCENES.get_or_init(|| {
        (0..6).map(|k| render_scene(&SynthConfig::default(), k).unwrap().to_sample()).collect()
    })[i]
}

fn rect_close(a: &GraspRect, b: &GraspRect) -> bool {
    (a.x - b.x).abs() < 1e-6
        && (a.y - b.y).abs() < 1e-6
        && (a.length_px - b.length_px).abs() < 1e-6
        && (a.jaw_px - b.jaw_px).abs() < 1e-6
        && angle_diff_mod_pi(a.theta, b.theta) < 1e-9
}

#[test]
fn test_crop_at_one_to_one_copies_pixels() {
    let s = scene(0);
    let cfg = CropConfig { size_px: 100, ..CropConfig::default() };
    let c = test_crop(&s, &cfg);
    // 320 x 240 image: the centred 100 px window starts at column 110, row 70.
    for i in 0..100 {
        for j in 0..100 {
            assert_eq!(c.rgb[(i, j, 1)], s.rgb[(i + 70, j + 110, 1)]);
            assert_eq!(c.depth[(i, j)], s.depth[(i + 70, j + 110)]);
        }
    }
    assert_eq!(c.transform.to_original(Point::new(0.0, 0.0)), Point::new(110.0, 70.0));
    for r in &c.positives {
        let back = c.transform.rect_to_original(r);
        assert!(s.positives.iter().any(|o| rect_close(o, &back)));
    }
}

#[test]
fn test_crop_modes() {
    let s = scene(3);
    let label = test_crop(
        &s,
        &CropConfig { mode: CropMode::LabelCentred, size_px: 64, window_px: None, ..CropConfig::default() },
    );
    let pts: Vec<Point> = s.positives.iter().flat_map(|r| r.corners()).collect();
    let mx = pts.iter().map(|p| p.x).sum::<f64>() / pts.len() as f64;
    let centre = label.transform.to_original(Point::new(31.5, 31.5));
    assert!((centre.x - mx).abs() <= 0.5 + 1e-9, "{} vs {mx}", centre.x);
    let obj = test_crop(
        &s,
        &CropConfig {
            mode: CropMode::ObjectFromDepth,
            size_px: 64,
            window_px: None,
            ..CropConfig::default()
        },
    );
    let oc = obj.transform.to_original(Point::new(31.5, 31.5));
    let want = object_centre(&s.object_mask()).unwrap();
    assert!((oc.x - want.x).abs() <= 0.5 + 1e-9 && (oc.y - want.y).abs() <= 0.5 + 1e-9);
    // A window bigger than the image is resampled to the output size.
    let whole = test_crop(&s, &CropConfig { size_px: 80, window_px: Some(240.0), ..CropConfig::default() });
    assert!((whole.transform.scale() - 3.0).abs() < 1e-12);
    assert_eq!(whole.rgb.dim(), (80, 80, 3));
}

#[test]
fn flips_and_quarter_turns_permute_pixels() {
    let s = scene(1);
    let crop = CropConfig { size_px: 96, ..CropConfig::default() };
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let plain = augmented_crop(&s, &crop, &AugmentConfig::none(), &mut rng);
    let flip = AugmentConfig { hflip_prob: 1.0, ..AugmentConfig::none() };
    let flipped = augmented_crop(&s, &crop, &flip, &mut rng);
    for i in 0..96 {
        for j in 0..96 {
            assert_eq!(flipped.rgb[(i, j, 0)], plain.rgb[(i, 95 - j, 0)]);
        }
    }
    assert_eq!(flipped.positives.len(), plain.positives.len());
    for (a, b) in flipped.positives.iter().zip(&plain.positives) {
        assert!(rect_close(a, &b.flipped_horizontally(96)), "{a:?} {b:?}");
    }
    let quarter = AugmentConfig { rotation: Rotation::QuarterTurns, ..AugmentConfig::none() };
    for seed in 0..8 {
        let t = augmented_crop(&s, &crop, &quarter, &mut ChaCha8Rng::seed_from_u64(seed));
        // Every crop pixel comes from a whole pixel of the original.
        let p = t.transform.to_original(Point::new(10.0, 20.0));
        assert!((p.x - p.x.round()).abs() < 1e-9 && (p.y - p.y.round()).abs() < 1e-9);
        let (x, y) = (p.x.round() as usize, p.y.round() as usize);
        assert_eq!(t.depth[(20, 10)], s.depth[(y, x)]);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// After any augmentation, each kept positive's centre pixel is still on the object, and the
    /// rectangle maps back onto an original one.
    #[test]
    fn rect_centres_stay_on_the_object(scene_index in 0usize..6, seed in any::<u64>(), size in prop_oneof![Just(224usize), Just(96)]) {
        let s = full_scene(scene_index);
        let crop = CropConfig { size_px: size, mode: CropMode::ObjectFromDepth, window_px: None, ..CropConfig::default() };
        let aug = AugmentConfig::strong();
        let c = augmented_crop(s, &crop, &aug, &mut ChaCha8Rng::seed_from_u64(seed));
        let mut on = 0;
        for r in &c.positives {
            let (i, j) = (r.y.round() as usize, r.x.round() as usize);
            prop_assert!(i < size && j < size);
            on += usize::from(c.mask[(i, j)]);
            let back = c.transform.rect_to_original(r);
            prop_assert!(s.positives.iter().any(|o| rect_close(o, &back)));
        }
        prop_assert_eq!(on, c.positives.len());
        // Kept rectangles are exactly those whose centre lands inside the crop.
        let inside = s.positives.iter().filter(|r| c.transform.contains(c.transform.to_crop(r.center()))).count();
        prop_assert_eq!(inside, c.positives.len());
    }

    #[test]
    fn crop_maps_invert(seed in any::<u64>(), x in -50.0f64..400.0, y in -50.0f64..300.0, t in -4.0f64..4.0) {
        let s = scene(2);
        let c = augmented_crop(&s, &CropConfig::default(), &AugmentConfig::strong(), &mut ChaCha8Rng::seed_from_u64(seed));
        let r = GraspRect::new(x, y, t, 30.0, 12.0);
        prop_assert!(rect_close(&c.transform.rect_to_original(&c.transform.rect_to_crop(&r)), &r));
        let scale = c.transform.scale();
        prop_assert!((c.transform.rect_to_crop(&r).length_px * scale - 30.0).abs() < 1e-6);
    }
}

#[test]
fn input_tensor_layout_and_normalisation() {
    let s = scene(4);
    let c = test_crop(&s, &CropConfig::default());
    let x = to_input(&c, InputMode::Rgbd);
    assert_eq!(x.dim(), (4, 224, 224));
    let mean_d = c.depth.iter().map(|&v| f64::from(v)).sum::<f64>() / c.depth.len() as f64;
    let mean_rgb = c.rgb.iter().map(|&v| f64::from(v)).sum::<f64>() / c.rgb.len() as f64 / 255.0;
    for (i, j) in [(0, 0), (100, 120), (223, 223)] {
        let want_d = ((f64::from(c.depth[(i, j)]) - mean_d) as f32).clamp(-1.0, 1.0);
        assert!((x[(0, i, j)] - want_d).abs() < 1e-5);
        for k in 0..3 {
            let want = f64::from(c.rgb[(i, j, k)]) / 255.0 - mean_rgb;
            assert!((f64::from(x[(1 + k, i, j)]) - want).abs() < 1e-5);
        }
    }
    assert!(x.iter().all(|v| (-1.0..=1.0).contains(v)));
    let d = to_input(&c, InputMode::Depth);
    assert_eq!(d.dim(), (1, 224, 224));
    assert_eq!(d.index_axis(ndarray::Axis(0), 0), x.index_axis(ndarray::Axis(0), 0));
    let rgb = to_input(&c, InputMode::Rgb);
    assert_eq!(rgb.dim(), (3, 224, 224));
    assert_eq!(rgb.index_axis(ndarray::Axis(0), 2), x.index_axis(ndarray::Axis(0), 3));
    assert_eq!("rgbd".parse::<InputMode>().unwrap(), InputMode::Rgbd);
    assert_eq!("d".parse::<InputMode>().unwrap().channels(), 1);
    assert!("rgb-x".parse::<InputMode>().is_err());
}

/// The principal axis of a mask in SPEC's convention (counter-clockwise as seen, y down).
fn mask_axis(mask: &ndarray::Array2<bool>) -> Option<f64> {
    let pts: Vec<(f64, f64)> =
        mask.indexed_iter().filter(|(_, &m)| m).map(|((r, c), _)| (c as f64, r as f64)).collect();
    if pts.len() < 50 {
        return None;
    }
    let n = pts.len() as f64;
    let (mx, my) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for (x, y) in &pts {
        sxx += (x - mx) * (x - mx);
        syy += (y - my) * (y - my);
        sxy += (x - mx) * (y - my);
    }
    // Elongated enough that the axis is well defined.
    let (l1, l2) = {
        let t = (sxx + syy) / 2.0;
        let d = (((sxx - syy) / 2.0).powi(2) + sxy * sxy).sqrt();
        (t + d, t - d)
    };
    (l1 > 2.0 * l2).then(|| -0.5 * (2.0 * sxy).atan2(sxx - syy))
}

#[test]
fn rectangle_angles_turn_with_the_image_content() {
    // Rotation only: the object's axis and every kept rectangle must turn by the same angle.
    let aug =
        AugmentConfig { rotation: Rotation::Any { max_rad: std::f64::consts::PI }, ..AugmentConfig::none() };
    let cfg = SynthConfig { min_objects: 1, max_objects: 1, ..SynthConfig::default() };
    let mut checked = 0;
    for i in 0..12 {
        let s = render_scene(&cfg, i).unwrap().to_sample();
        let crop = CropConfig { size_px: 224, ..CropConfig::default() };
        let mask = s.mask.clone().expect("synthetic scenes have masks");
        let plain = test_crop_with_mask(&s, &mask, &crop);
        let Some(before) = mask_axis(&plain.mask) else { continue };
        for seed in 0..4 {
            let c = augmented_crop_with_mask(&s, &mask, &crop, &aug, &mut ChaCha8Rng::seed_from_u64(seed));
            let Some(after) = mask_axis(&c.mask) else { continue };
            let turn = after - before;
            for r in &c.positives {
                let orig = c.transform.rect_to_original(r);
                let orig_crop = plain.transform.rect_to_crop(&orig);
                let d = angle_diff_mod_pi(r.theta - orig_crop.theta, turn);
                assert!(
                    d < 4f64.to_radians(),
                    "scene {i} seed {seed}: rect turned by {:.1} deg, object by {:.1} deg",
                    (r.theta - orig_crop.theta).to_degrees(),
                    turn.to_degrees()
                );
                checked += 1;
            }
        }
    }
    assert!(checked > 20, "only {checked} rectangles checked");
}
