//! The synthetic generator writes the Cornell layout; the Cornell loader reads it back exactly.
mod common;

use common::TempDir;
use grasp_core::angle_diff_mod_pi;
use grasp_dataset::synth::{generate, read_config, render_scene, SynthConfig, SynthDataset, SUMMARY_FILE};
use grasp_dataset::{open, stats, CornellDataset, CornellOptions, Dataset, DatasetFormat};

fn small(count: usize, seed: u64) -> SynthConfig {
    SynthConfig { count, seed, size_px: 200, ..SynthConfig::default() }
}

#[test]
fn synthetic_set_round_trips_through_the_cornell_loader() {
    let tmp = TempDir::new("synth-roundtrip");
    let cfg = small(5, 11);
    let summary = generate(tmp.path(), &cfg).unwrap();
    assert_eq!(summary.images, 5);
    assert!(tmp.path().join("01/pcd0100r.png").is_file() && tmp.path().join("01/pcd0104d.tiff").is_file());
    let ds = open(DatasetFormat::Cornell, tmp.path()).unwrap();
    assert_eq!(ds.len(), 5);
    let (mut pos, mut neg) = (0, 0);
    for i in 0..5 {
        let want = render_scene(&cfg, i).unwrap();
        let got = ds.get(i).unwrap();
        assert_eq!(got.id, want.id);
        assert_eq!(got.rgb, want.rgb);
        assert_eq!(got.mask.as_ref(), Some(&want.mask));
        assert_eq!(got.positives.len(), want.positives.len());
        assert_eq!(got.negatives.len(), want.negatives.len());
        for (a, b) in
            got.positives.iter().chain(&got.negatives).zip(want.positives.iter().chain(&want.negatives))
        {
            assert!((a.x - b.x).abs() < 1e-9 && (a.y - b.y).abs() < 1e-9, "{a:?} {b:?}");
            assert!(
                (a.length_px - b.length_px).abs() < 1e-9 && (a.jaw_px - b.jaw_px).abs() < 1e-9,
                "{a:?} {b:?}"
            );
            assert!(angle_diff_mod_pi(a.theta, b.theta) < 1e-9, "{a:?} {b:?}");
        }
        // d.tiff keeps the sensor holes; the loader fills exactly those.
        for (raw, loaded) in want.depth_raw.iter().zip(got.depth.iter()) {
            if *raw > 0.0 {
                assert_eq!(raw, loaded);
            } else {
                assert!(*loaded > 0.0);
            }
        }
        pos += want.positives.len();
        neg += want.negatives.len();
    }
    assert_eq!((summary.positive_grasps, summary.negative_grasps), (pos, neg));
    let s = stats(DatasetFormat::Cornell, tmp.path()).unwrap();
    assert_eq!((s.images, s.positive_grasps, s.negative_grasps, s.dropped_nan_grasps), (5, pos, neg, 0));
    assert!(tmp.path().join("synth.json").is_file());
}

#[test]
fn generation_is_seeded() {
    let a = render_scene(&small(1, 3), 0).unwrap();
    let b = render_scene(&small(1, 3), 0).unwrap();
    let c = render_scene(&small(1, 4), 0).unwrap();
    assert_eq!(a.rgb, b.rgb);
    assert_eq!(a.positives, b.positives);
    assert_ne!(a.rgb, c.rgb);
}

#[test]
fn scenes_look_like_cornell() {
    let cfg = SynthConfig { size_px: 320, ..SynthConfig::default() };
    let mut with_grasps = 0;
    for i in 0..12 {
        let s = render_scene(&cfg, i).unwrap();
        assert_eq!(s.rgb.dim(), (240, 320, 3));
        assert!((1..=4).contains(&s.kinds.len()));
        let valid: Vec<f32> = s.depth_raw.iter().copied().filter(|d| *d > 0.0).collect();
        assert!(valid.len() * 10 > s.depth_raw.len() * 9, "at most a tenth of holes");
        let centre = s.depth_raw[(120, 160)];
        assert!(centre == 0.0 || (0.85..1.5).contains(&centre), "range at the centre {centre}");
        // Every positive's centre is on an object, and its corners inside the image.
        for r in &s.positives {
            assert!(s.mask[(r.y.round() as usize, r.x.round() as usize)]);
            assert!(r.corners().iter().all(|c| c.x >= -0.5 && c.y >= -0.5 && c.x < 319.5 && c.y < 239.5));
            assert!(r.length_px > r.jaw_px * 0.3 && r.length_px < 160.0, "{r:?}");
        }
        with_grasps += usize::from(!s.positives.is_empty());
    }
    assert!(with_grasps >= 11);
}

#[test]
fn point_cloud_path_gives_the_same_depth_and_can_write_d_tiff() {
    let tmp = TempDir::new("synth-pcd");
    let cfg = SynthConfig { write_pcd: true, write_depth_tiff: false, ..small(2, 5) };
    generate(tmp.path(), &cfg).unwrap();
    assert!(!tmp.path().join("01/pcd0100d.tiff").exists());
    let want = render_scene(&cfg, 0).unwrap();
    let ds =
        CornellDataset::open(tmp.path(), &CornellOptions { write_depth_tiff: true, ..Default::default() })
            .unwrap();
    let s = ds.get(0).unwrap();
    for (raw, loaded) in want.depth_raw.iter().zip(s.depth.iter()) {
        if *raw > 0.0 {
            assert!((raw - loaded).abs() < 2e-6, "{raw} {loaded}");
        }
    }
    let tiff = tmp.path().join("01/pcd0100d.tiff");
    assert!(tiff.is_file(), "the option writes d.tiff once");
    let again = ds.get(0).unwrap();
    assert_eq!(again.depth, s.depth);
    assert!(!tmp.path().join("01/pcd0101d.tiff").exists());
    let st = stats(DatasetFormat::Cornell, tmp.path()).unwrap();
    assert_eq!(st.images_without_depth_tiff, 1);
}

#[test]
fn in_memory_synthetic_dataset_matches_the_files() {
    let cfg = small(2, 9);
    let ds = SynthDataset::new(cfg.clone()).unwrap();
    assert_eq!(ds.len(), 2);
    assert_eq!(ds.sample_id(1), "pcd0101");
    let s = ds.get(1).unwrap();
    assert_eq!(s.positives, render_scene(&cfg, 1).unwrap().positives);
    assert!(s.depth.iter().all(|d| *d > 0.0));
    assert!(ds.get(2).is_err());
}

/// A generated folder tells which camera made it, so a net trained on it knows its window in
/// metres (the main job's 224 px at 560 px and 1.125 m: 0.45 m); a real folder has no settings,
/// and a broken settings file is an error naming it.
#[test]
fn a_generated_folder_records_its_camera() {
    let tmp = TempDir::new("synth-camera");
    let cfg = SynthConfig { size_px: 320, ..SynthConfig::top_down() };
    let cfg = SynthConfig { count: 2, ..cfg };
    generate(tmp.path(), &cfg).unwrap();
    let back = read_config(tmp.path()).unwrap().expect("settings");
    assert_eq!(back, cfg);
    // Half the width, half the focal length: the same field of view, twice the metres per pixel.
    assert!((back.window_m(112.0) - 112.0 * 0.615 / 280.0).abs() < 1e-12);
    assert!((SynthConfig::default().window_m(224.0) - 0.45).abs() < 1e-12);
    let plain = TempDir::new("synth-camera-none");
    assert_eq!(read_config(plain.path()).unwrap(), None);
    std::fs::write(tmp.path().join(SUMMARY_FILE), "{\n\"config\": 3}").unwrap();
    let e = read_config(tmp.path()).unwrap_err().to_string();
    assert!(e.contains("synth.json, line 2"), "{e}");
}

/// `backdrop` changes what lies around the objects and nothing else: the same seed keeps the
/// objects, their mask and their grasps (the random negative on the empty table may move: the
/// holes at the table's edges draw from the scene's generator), while the table ends somewhere in most scenes (its
/// edge shows as a change of colour beyond the objects) and the settings file records it.
#[test]
fn a_backdrop_keeps_the_objects_and_ends_the_table() {
    let plain = small(6, 21);
    let walled = SynthConfig { backdrop: true, ..plain.clone() };
    let mut changed = 0;
    for i in 0..6 {
        let (a, b) = (render_scene(&plain, i).unwrap(), render_scene(&walled, i).unwrap());
        assert_eq!(a.positives, b.positives, "scene {i}");
        let same_mask = a.mask.iter().zip(b.mask.iter()).filter(|(x, y)| x == y).count();
        // Only the objects' shadows on the floor may differ; the mask is the objects'.
        assert!(same_mask as f64 > 0.99 * a.mask.len() as f64, "scene {i}: mask changed");
        let off: usize = a.rgb.iter().zip(b.rgb.iter()).filter(|(x, y)| x.abs_diff(**y) > 40).count();
        changed += usize::from(off > a.rgb.len() / 20);
    }
    assert!(changed >= 3, "only {changed} of 6 scenes show the table's edge");
    let tmp = TempDir::new("synth-backdrop");
    generate(tmp.path(), &SynthConfig { count: 1, ..walled.clone() }).unwrap();
    assert!(read_config(tmp.path()).unwrap().expect("settings").backdrop);
    let config_of = |dir: &std::path::Path| {
        let text = std::fs::read_to_string(dir.join(SUMMARY_FILE)).unwrap();
        serde_json::from_str::<serde_json::Value>(&text).unwrap()["config"].clone()
    };
    assert_eq!(config_of(tmp.path())["backdrop"], serde_json::json!(true));
    generate(&tmp.path().join("plain"), &SynthConfig { count: 1, ..plain }).unwrap();
    let c = config_of(&tmp.path().join("plain"));
    assert!(c.get("backdrop").is_none(), "an endless table writes the settings as before: {c}");
}
