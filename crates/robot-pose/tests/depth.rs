//! Depth at a grasp: median of valid pixels, holes ignored; loading TIFF and PNG depth.
mod common;

use robot_pose::{depth_at, DepthImage, PoseError};

fn image(values: &[f32], w: u32, h: u32) -> DepthImage {
    DepthImage::from_metres(w, h, values.to_vec()).unwrap()
}

#[test]
fn median_ignores_holes_zeros_nan_and_negatives() {
    #[rustfmt::skip]
    let d = [
        0.0, 0.0,      0.0,  0.0,   0.0,
        0.0, 0.50,     0.0,  f32::NAN, 0.0,
        0.0, -1.0,     0.52, 0.51,  0.0,
        0.0, f32::INFINITY, 0.0, 0.90, 0.0,
        0.0, 0.0,      0.0,  0.0,   0.0,
    ];
    let img = image(&d, 5, 5);
    // 3x3 around (2, 2): valid 0.50, 0.52, 0.51, 0.90 -> median (0.51 + 0.52) / 2.
    let z = img.depth_at(2.0, 2.0, 3).unwrap();
    assert!((z - 0.515).abs() < 1e-6, "{z}");
    // Sub-pixel centres round to the nearest pixel.
    assert_eq!(img.depth_at(2.4, 1.6, 1).unwrap(), img.depth_at(2.0, 2.0, 1).unwrap());
    // An even window grows to stay centred; 0 means the single pixel.
    assert_eq!(img.depth_at(2.0, 2.0, 2).unwrap(), z);
    assert!((img.depth_at(2.0, 2.0, 0).unwrap() - 0.52).abs() < 1e-6);
}

#[test]
fn all_holes_is_an_error_and_a_bigger_window_finds_depth() {
    let mut d = vec![0.0f32; 49];
    d[0] = 0.7;
    let img = image(&d, 7, 7);
    let e = img.depth_at(3.0, 3.0, 5).unwrap_err();
    assert!(matches!(e, PoseError::NoValidDepth { window_px: 5, .. }), "{e:?}");
    assert!(e.to_string().contains("no valid depth"));
    assert!((img.depth_at(3.0, 3.0, 7).unwrap() - 0.7).abs() < 1e-6);
}

#[test]
fn window_is_clipped_at_the_border_and_outside_is_an_error() {
    let d: Vec<f32> = (1..=12).map(|i| i as f32).collect();
    let img = image(&d, 4, 3);
    // Corner (0, 0) with a 3x3 window sees 1, 2, 5, 6 -> 3.5.
    assert_eq!(img.depth_at(0.0, 0.0, 3).unwrap(), 3.5);
    assert_eq!(img.depth_at(3.0, 2.0, 1).unwrap(), 12.0);
    for (u, v) in [(-0.6, 0.0), (3.6, 0.0), (0.0, 2.5), (f64::NAN, 1.0)] {
        assert!(matches!(img.depth_at(u, v, 3), Err(PoseError::OutsideImage { .. })), "({u}, {v})");
    }
}

#[test]
fn raw_slices_with_a_depth_scale() {
    let raw_mm = [0.0f32, 600.0, 610.0, 0.0];
    assert!((depth_at(&raw_mm, 2, 2, 0.0, 0.0, 3, 0.001).unwrap() - 0.605).abs() < 1e-9);
    assert!(depth_at(&raw_mm, 3, 2, 0.0, 0.0, 3, 0.001).is_err(), "size mismatch must be an error");
    let img = DepthImage::from_raw_u16(2, 2, &[0, 600, 610, 0], 0.001).unwrap();
    assert!((img.depth_at(1.0, 1.0, 3).unwrap() - 0.605).abs() < 1e-6);
    assert!(DepthImage::from_raw_u16(2, 2, &[1, 2, 3, 4], 0.0).is_err());
    assert!(DepthImage::from_metres(2, 2, vec![1.0; 3]).is_err());
}

#[test]
fn uint16_png_needs_a_scale() {
    let dir = common::temp_dir("depth_png");
    let path = dir.join("depth.png");
    let raw: Vec<u16> = (0..12).map(|i| if i == 5 { 0 } else { 500 + i }).collect();
    image::ImageBuffer::<image::Luma<u16>, _>::from_raw(4, 3, raw).unwrap().save(&path).unwrap();
    let img = DepthImage::load(&path, Some(0.001)).unwrap();
    assert_eq!((img.width_px(), img.height_px()), (4, 3));
    assert!((img.depth_m()[6] - 0.506).abs() < 1e-6);
    assert_eq!(img.depth_m()[5], 0.0);
    let e = DepthImage::load(&path, None).unwrap_err();
    assert!(e.to_string().contains("depth scale") && e.to_string().contains("depth.png"), "{e}");

    let rgb = dir.join("rgb.png");
    image::RgbImage::new(2, 2).save(&rgb).unwrap();
    let e = DepthImage::load(&rgb, Some(0.001)).unwrap_err();
    assert!(e.to_string().contains("16-bit"), "{e}");
}

#[test]
fn float_tiff_is_metres() {
    let dir = common::temp_dir("depth_tiff");
    let path = dir.join("depth.tiff");
    let values: Vec<f32> = vec![0.5, f32::NAN, 0.0, 0.7, 0.6, 0.55];
    {
        let file = std::fs::File::create(&path).unwrap();
        let mut enc = tiff::encoder::TiffEncoder::new(file).unwrap();
        enc.write_image::<tiff::encoder::colortype::Gray32Float>(3, 2, &values).unwrap();
    }
    let img = DepthImage::load(&path, None).unwrap();
    assert_eq!((img.width_px(), img.height_px()), (3, 2));
    assert!((img.depth_at(1.0, 1.0, 3).unwrap() - 0.575).abs() < 1e-6);
    // Issue 14, case 10: a scale with float (metre) depth is an error, not a silent 1000x.
    let e = DepthImage::load(&path, Some(0.001)).unwrap_err().to_string();
    assert!(e.contains("integer depth only") && e.contains("depth.tiff"), "{e}");
    assert!(DepthImage::load(&dir.join("depth.exr"), None).is_err());
    let missing = DepthImage::load(&dir.join("missing.tiff"), None).unwrap_err();
    assert!(missing.to_string().contains("missing.tiff"));
}

/// Real depth: Jacquard's LZW float32 TIFFs (stereo holes are -1) and Cornell's d.tiff.
#[test]
fn real_dataset_depth_loads() {
    let shared = common::shared_dir();
    let jq = shared.join("datasets/jacquard/1a9fa4c269cfcc1b738e43095496b061");
    let stereo =
        DepthImage::load(&jq.join("0_1a9fa4c269cfcc1b738e43095496b061_stereo_depth.tiff"), None).unwrap();
    assert_eq!((stereo.width_px(), stereo.height_px()), (1024, 1024));
    let z = stereo.depth_at(512.0, 512.0, 9).unwrap();
    assert!((0.3..3.0).contains(&z), "Jacquard centre depth {z} m");
    let cornell = DepthImage::load(&shared.join("datasets/cornell/01/pcd0100d.tiff"), None).unwrap();
    assert_eq!((cornell.width_px(), cornell.height_px()), (640, 480));
    let z = cornell.depth_at(320.0, 240.0, 5).unwrap();
    assert!((0.3..3.0).contains(&z), "Cornell centre depth {z} m");
}
