//! The loaders against the real Cornell and Jacquard samples in the shared folder.
mod common;

use common::{cornell_root, jacquard_root, TempDir};
use grasp_core::{GraspRect, Point};
use grasp_dataset::{open, stats, Dataset, DatasetFormat, JacquardDataset, JacquardDepth, JacquardOptions};
use std::collections::BTreeSet;
use std::path::Path;

/// An independent count of a Cornell corner file: non-blank lines in groups of four; a group
/// with any `nan` is one dropped rectangle.
fn count_cornell_file(path: &Path) -> (usize, usize) {
    let text = std::fs::read_to_string(path).unwrap();
    let lines: Vec<&str> = text.lines().map(str::trim).filter(|l| !l.is_empty()).collect();
    assert_eq!(lines.len() % 4, 0, "{}", path.display());
    let groups: Vec<&[&str]> = lines.chunks(4).collect();
    let dropped = groups.iter().filter(|g| g.iter().any(|l| l.to_lowercase().contains("nan"))).count();
    (groups.len() - dropped, dropped)
}

fn files_with_suffix(dir: &Path, suffix: &str) -> Vec<std::path::PathBuf> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().unwrap().to_string_lossy().ends_with(suffix))
        .collect();
    v.sort();
    v
}

#[test]
fn cornell_stats_equal_the_files() {
    let dir = cornell_root().join("01");
    let (mut pos, mut neg, mut dropped) = (0, 0, 0);
    for f in files_with_suffix(&dir, "cpos.txt") {
        let (k, d) = count_cornell_file(&f);
        pos += k;
        dropped += d;
    }
    for f in files_with_suffix(&dir, "cneg.txt") {
        let (k, d) = count_cornell_file(&f);
        neg += k;
        dropped += d;
    }
    let images = files_with_suffix(&dir, "r.png").len();
    let s = stats(DatasetFormat::Cornell, &cornell_root()).unwrap();
    assert_eq!(
        (s.images, s.positive_grasps, s.negative_grasps, s.dropped_nan_grasps),
        (images, pos, neg, dropped)
    );
    // Checked by hand: `cat *cpos.txt | tr -d '\r' | grep -c -v '^\s*$'` gives 612 lines (153
    // rectangles), of which pcd0165cpos.txt's third has two `NaN NaN` lines; cneg gives 364 lines
    // (91 rectangles); 32 r.png files. The shared folder's objects.json names 10 objects
    // (datasets/PROVENANCE.md).
    assert_eq!((s.images, s.positive_grasps, s.negative_grasps, s.dropped_nan_grasps), (32, 152, 91, 1));
    assert_eq!(s.objects, 10);
    assert!(s.object_ids_known);
    assert_eq!(s.files_with_nan.len(), 1);
    assert!(s.files_with_nan[0].ends_with("pcd0165cpos.txt"));
    assert_eq!(s.images_without_depth_tiff, 0);
}

#[test]
fn jacquard_stats_equal_the_files() {
    let root = jacquard_root();
    let (mut images, mut lines, mut objects, mut distinct) = (0, 0, BTreeSet::new(), 0);
    for obj in std::fs::read_dir(&root).unwrap().map(|e| e.unwrap().path()).filter(|p| p.is_dir()) {
        objects.insert(obj.file_name().unwrap().to_string_lossy().into_owned());
        images += files_with_suffix(&obj, "_RGB.png").len();
        for f in files_with_suffix(&obj, "_grasps.txt") {
            let text = std::fs::read_to_string(&f).unwrap();
            let rows: Vec<&str> = text.lines().map(str::trim).filter(|l| !l.is_empty()).collect();
            lines += rows.len();
            // Lines that differ only in the jaw size h are one grasp.
            let keys: BTreeSet<String> =
                rows.iter().map(|r| r.rsplit_once(';').unwrap().0.to_string()).collect();
            distinct += keys.len();
        }
    }
    let s = stats(DatasetFormat::Jacquard, &root).unwrap();
    assert_eq!(
        (s.images, s.positive_grasps, s.objects, s.distinct_positive_grasps),
        (images, lines, objects.len(), distinct)
    );
    // By hand: 23 *_RGB.png in 5 object folders; `cat */*_grasps.txt | tr -d '\r' | grep -c -v
    // '^\s*$'` = 2496, and 652 distinct `x;y;theta;w`.
    assert_eq!((s.images, s.positive_grasps, s.objects, s.distinct_positive_grasps), (23, 2496, 5, 652));
    assert_eq!((s.negative_grasps, s.dropped_nan_grasps), (0, 0));
}

#[test]
fn every_cornell_sample_loads_with_its_rectangles() {
    let ds = open(DatasetFormat::Cornell, &cornell_root()).unwrap();
    assert_eq!(ds.len(), 32);
    let ids: Vec<&str> = (0..ds.len()).map(|i| ds.sample_id(i)).collect();
    assert_eq!(ids[0], "pcd0100");
    assert!(ids.windows(2).all(|w| w[0] < w[1]));
    for i in 0..ds.len() {
        let s = ds.get(i).unwrap();
        assert_eq!(s.rgb.dim(), (480, 640, 3));
        assert_eq!(s.depth.dim(), (480, 640));
        assert!(s.depth.iter().all(|d| d.is_finite() && *d > 0.0 && *d < 3.0), "{}", s.id);
        assert!(s.mask.is_none());
        let (pos, _) = count_cornell_file(&cornell_root().join(format!("01/{}cpos.txt", s.id)));
        assert_eq!(s.positives.len(), pos, "{}", s.id);
        assert!(s.positives.iter().chain(&s.negatives).all(GraspRect::is_finite));
    }
    assert_eq!(ds.get(ds.find("pcd0165").unwrap()).unwrap().positives.len(), 2);
    assert!(ds.get(ds.find("pcd0154").unwrap()).unwrap().negatives.is_empty());
}

#[test]
fn cornell_rectangle_follows_the_corner_order_of_the_file() {
    let ds = open(DatasetFormat::Cornell, &cornell_root()).unwrap();
    let s = ds.get(0).unwrap();
    // pcd0100cpos.txt starts: 253 319.7 / 309 324 / 307 350 / 251 345.7.
    let c = [
        Point::new(253.0, 319.7),
        Point::new(309.0, 324.0),
        Point::new(307.0, 350.0),
        Point::new(251.0, 345.7),
    ];
    let r = s.positives[0];
    assert!((r.x - 280.0).abs() < 1e-9 && (r.y - 334.85).abs() < 1e-9);
    assert!((r.theta - (-(324.0f64 - 319.7)).atan2(309.0 - 253.0)).abs() < 1e-12);
    assert!((r.length_px - (56.0f64).hypot(4.3)).abs() < 1e-9);
    assert!((r.jaw_px - (2.0f64).hypot(26.0)).abs() < 1e-9);
    assert_eq!(r, GraspRect::from_corners(&c));
}

#[test]
fn every_jacquard_sample_loads() {
    let ds = open(DatasetFormat::Jacquard, &jacquard_root()).unwrap();
    assert_eq!(ds.len(), 23);
    let mut views_per_object = std::collections::BTreeMap::<String, usize>::new();
    for i in 0..ds.len() {
        let s = ds.get(i).unwrap();
        assert_eq!(s.rgb.dim(), (1024, 1024, 3));
        assert_eq!(s.depth.dim(), (1024, 1024));
        assert!(s.depth.iter().all(|d| d.is_finite() && *d > 0.0));
        let mask = s.mask.as_ref().expect("Jacquard has mask.png");
        assert!(mask.iter().any(|m| *m));
        assert!(s.id.ends_with(&s.object_id) && s.id.starts_with(char::is_numeric));
        assert_eq!(ds.object_id(i), s.object_id);
        *views_per_object.entry(s.object_id.clone()).or_default() += 1;
        assert!(!s.positives.is_empty() && s.negatives.is_empty());
    }
    assert_eq!(views_per_object.len(), 5);
    assert_eq!(views_per_object["1d7830c5d0322518d95aa859a460a9ec"], 3);
    assert!(views_per_object.contains_key("2f486fc43af412df22ebff72a57eff4"), "the 31-character id");
}

#[test]
fn jacquard_angles_are_negated_degrees() {
    let ds = open(DatasetFormat::Jacquard, &jacquard_root()).unwrap();
    let i = ds.find("0_2206259551e94d263321831d2245cf06").unwrap();
    let s = ds.get(i).unwrap();
    // First line: 774.60698;782.91826;52.1016;22.5;27.4022
    let r = s.positives[0];
    assert!((r.x - 774.60698).abs() < 1e-9 && (r.y - 782.91826).abs() < 1e-9);
    assert!((r.theta + 52.1016f64.to_radians()).abs() < 1e-12);
    assert!((r.length_px - 22.5).abs() < 1e-12 && (r.jaw_px - 27.4022).abs() < 1e-12);
}

#[test]
fn jacquard_stereo_depth_holes_are_inpainted() {
    let stereo =
        JacquardDataset::open(&jacquard_root(), &JacquardOptions { depth: JacquardDepth::Stereo }).unwrap();
    let raw = grasp_dataset::io::read_depth_tiff(&stereo.depth_path(0)).unwrap();
    assert!(raw.iter().any(|d| *d == -1.0), "the sample's stereo depth has -1 holes");
    let s = stereo.get(0).unwrap();
    assert!(s.depth.iter().all(|d| d.is_finite() && *d > 0.0));
    for (a, b) in raw.iter().zip(s.depth.iter()) {
        if *a > 0.0 {
            assert_eq!(a, b, "valid stereo depth must be kept as is");
        }
    }
}

#[test]
fn jacquard_nested_download_layout() {
    let tmp = TempDir::new("jacquard-nested");
    let nest = tmp.path().join("Jacquard_Dataset_0");
    std::fs::create_dir_all(&nest).unwrap();
    for e in std::fs::read_dir(jacquard_root()).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            std::os::unix::fs::symlink(&p, nest.join(p.file_name().unwrap())).unwrap();
        }
    }
    let nested = stats(DatasetFormat::Jacquard, tmp.path()).unwrap();
    let flat = stats(DatasetFormat::Jacquard, &jacquard_root()).unwrap();
    assert_eq!(
        (nested.images, nested.positive_grasps, nested.objects),
        (flat.images, flat.positive_grasps, flat.objects)
    );
}

#[test]
fn object_mask_from_depth_finds_cornell_objects() {
    let ds = open(DatasetFormat::Cornell, &cornell_root()).unwrap();
    let (mut near, mut far) = (0, 0);
    let n = ds.len();
    for i in 0..n {
        let s = ds.get(i).unwrap();
        let label: Vec<Point> = s.positives.iter().flat_map(|r| r.corners()).collect();
        let lx = label.iter().map(|p| p.x).sum::<f64>() / label.len() as f64;
        let ly = label.iter().map(|p| p.y).sum::<f64>() / label.len() as f64;
        if let Some(c) = grasp_dataset::object_centre(&s.object_mask()) {
            if (c.x - lx).hypot(c.y - ly) < 40.0 {
                near += 1;
            } else {
                far += 1;
            }
        }
    }
    assert!(far <= 2, "{far} object centres away from the labels");
    // Depth and colour are not registered exactly in Cornell and some objects (glasses) are too
    // flat for the sensor, so not every image has its object found; most do.
    assert!(near * 3 >= n * 2, "{near} of {n} object centres within 40 px of the labels");
}
