//! Every parser of the crate, fed arbitrary bytes and mutations of valid files, returns a value
//! or an error, never a panic (issue 14, "a proptest harness for every parser"). Case counts are
//! bounded so the whole file runs in about a second.
mod common;

use proptest::prelude::*;
use robot_pose::{
    poses_for_grasps, robot_from_camera_from_str, CameraIntrinsics, DepthFile, ImageGrasp, Isometry3,
    PoseConfig,
};

const CAMERA_INFO: &str = "image_width: 64\nimage_height: 48\ndistortion_model: plumb_bob\n\
D: [0.1, -0.2, 0.001, 0.002, 0.0]\nK: [600.0, 0.0, 32.0, 0.0, 600.0, 24.0, 0.0, 0.0, 1.0]\n\
R: [1, 0, 0, 0, 1, 0, 0, 0, 1]\nP: [600.0, 0.0, 32.0, 0.0, 0.0, 600.0, 24.0, 0.0, 0.0, 0.0, 1.0, 0.0]\n";
const TRANSFORM_JSON: &str = r#"{"translation": [0.5, 0.0, 0.8], "quaternion": [0.0, 0.0, 0.0, 1.0]}"#;
const GRASPS_JSON: &str = r#"[{"u": 20, "v": 20, "theta": 0.3, "width_px": 10, "depth_m": 0.7}]"#;

/// Arbitrary bytes, or a valid text with a few bytes replaced, cut or repeated.
fn mutated(valid: &'static str) -> impl Strategy<Value = Vec<u8>> {
    let edits = prop::collection::vec((any::<prop::sample::Index>(), any::<u8>(), 0u8..3), 1..6);
    prop_oneof![
        prop::collection::vec(any::<u8>(), 0..256),
        edits.prop_map(move |edits| {
            let mut b = valid.as_bytes().to_vec();
            for (at, byte, kind) in edits {
                let i = at.index(b.len().max(1)).min(b.len().saturating_sub(1));
                match kind {
                    0 if !b.is_empty() => b[i] = byte,
                    1 => b.truncate(i),
                    _ => b.insert(i, byte),
                }
            }
            b
        }),
    ]
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn camera_info_never_panics(b in mutated(CAMERA_INFO)) {
        if let Ok(cam) = CameraIntrinsics::from_camera_info_str(&text(&b), "fuzz.yaml") {
            let _ = cam.deproject(10.0, 10.0, 0.5);
        }
    }

    #[test]
    fn robot_from_camera_never_panics(b in mutated(TRANSFORM_JSON), json in any::<bool>()) {
        let _ = robot_from_camera_from_str(&text(&b), "fuzz", json);
    }

    #[test]
    fn grasps_json_never_panics(b in mutated(GRASPS_JSON)) {
        if let Ok(grasps) = serde_json::from_slice::<Vec<ImageGrasp>>(&b) {
            let cam = CameraIntrinsics::pinhole(600.0, 600.0, 32.0, 24.0, 64, 48);
            let _ = poses_for_grasps(&grasps, None, &cam, &Isometry3::identity(), &PoseConfig::default());
        }
    }
}

/// Depth files: a real float TIFF and 16-bit PNG, mutated, under both extensions.
#[test]
fn depth_files_never_panic() {
    let dir = common::temp_dir("fuzz_depth");
    let tiff = dir.join("seed.tiff");
    {
        let file = std::fs::File::create(&tiff).unwrap();
        let mut enc = tiff::encoder::TiffEncoder::new(file).unwrap();
        enc.write_image::<tiff::encoder::colortype::Gray32Float>(3, 2, &[0.5f32; 6]).unwrap();
    }
    let png = dir.join("seed.png");
    image::ImageBuffer::<image::Luma<u16>, _>::from_raw(3, 2, vec![700u16; 6]).unwrap().save(&png).unwrap();
    let seeds = [std::fs::read(&tiff).unwrap(), std::fs::read(&png).unwrap()];
    let mut runner = proptest::test_runner::TestRunner::new(ProptestConfig {
        cases: 300,
        failure_persistence: None,
        ..ProptestConfig::default()
    });
    let case =
        (0usize..2, prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..8), any::<bool>());
    runner
        .run(&case, |(seed, edits, as_png)| {
            let mut b = seeds[seed].clone();
            for (at, byte) in edits {
                let i = at.index(b.len());
                b[i] = byte;
            }
            let path = dir.join(if as_png { "case.png" } else { "case.tiff" });
            std::fs::write(&path, &b).unwrap();
            if let Ok(f) = DepthFile::read(&path) {
                let _ = f.into_metres(Some(0.001)).map(|d| d.depth_at(1.0, 1.0, 3));
            }
            Ok(())
        })
        .unwrap();
}
