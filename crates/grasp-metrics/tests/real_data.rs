//! The false-positive checks on the shared Cornell and Jacquard samples: the depth-derived
//! object mask against Jacquard's own mask, and ground-truth centres on the object.

use grasp_core::{Grasp, GraspRect, Point};
use grasp_metrics::{object_mask_from_depth, Evaluator, SweepConfig};
use ndarray::Array2;
use std::path::{Path, PathBuf};

fn shared_dir() -> PathBuf {
    let dir = std::env::var_os("GRASP_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared")));
    assert!(
        dir.join("datasets").is_dir(),
        "shared folder not found at {} (set GRASP_SHARED to the folder holding datasets/)",
        dir.display()
    );
    dir
}

fn read_depth(path: &Path) -> Array2<f32> {
    use tiff::decoder::{Decoder, DecodingResult, Limits};
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut dec = Decoder::new(std::io::BufReader::new(file)).unwrap().with_limits(Limits::unlimited());
    let (cols, rows) = dec.dimensions().unwrap();
    let data = match dec.read_image().unwrap() {
        DecodingResult::F32(v) => v,
        _ => panic!("{}: expected float32 depth", path.display()),
    };
    Array2::from_shape_vec((rows as usize, cols as usize), data).unwrap()
}

fn read_mask(path: &Path) -> Array2<bool> {
    let img = image::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())).into_luma8();
    let (cols, rows) = img.dimensions();
    Array2::from_shape_vec(
        (rows as usize, cols as usize),
        img.into_raw().into_iter().map(|v| v > 0).collect(),
    )
    .unwrap()
}

fn files_ending(dir: &Path, suffix: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.to_string_lossy().ends_with(suffix))
        .collect();
    v.sort();
    v
}

fn jacquard_grasps(path: &Path) -> Vec<GraspRect> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let v: Vec<f64> = l.trim().split(';').map(|t| t.parse().unwrap()).collect();
            GraspRect::new(v[0], v[1], -v[2].to_radians(), v[3], v[4])
        })
        .collect()
}

fn cornell_rects(path: &Path) -> Vec<GraspRect> {
    let text = std::fs::read_to_string(path).unwrap();
    let pts: Vec<Option<Point>> = text
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|t| t.parse().unwrap()).collect();
            (v[0].is_finite() && v[1].is_finite()).then(|| Point::new(v[0], v[1]))
        })
        .collect();
    pts.chunks(4)
        .filter_map(|c| match c {
            [Some(a), Some(b), Some(c), Some(d)] => Some(GraspRect::from_corners(&[*a, *b, *c, *d])),
            _ => None,
        })
        .collect()
}

fn mask_iou(a: &Array2<bool>, b: &Array2<bool>) -> f64 {
    let inter = a.iter().zip(b).filter(|(x, y)| **x && **y).count();
    let union = a.iter().zip(b).filter(|(x, y)| **x || **y).count();
    inter as f64 / union as f64
}

#[test]
fn depth_mask_agrees_with_jacquard_masks() {
    let root = shared_dir().join("datasets/jacquard");
    let mut seen = 0;
    for obj in std::fs::read_dir(&root).unwrap().map(|e| e.unwrap().path()).filter(|p| p.is_dir()) {
        for depth_path in files_ending(&obj, "_perfect_depth.tiff") {
            let stem = depth_path.to_string_lossy().replace("_perfect_depth.tiff", "");
            let truth = read_mask(Path::new(&format!("{stem}_mask.png")));
            let depth = read_depth(&depth_path);
            let ours = object_mask_from_depth(depth.view(), 0.005).unwrap();
            let iou = mask_iou(&ours, &truth);
            eprintln!("{}: depth mask IoU with mask.png {iou:.3}", depth_path.display());
            assert!(iou > 0.9, "{}: IoU {iou}", depth_path.display());
            seen += 1;
        }
    }
    assert!(seen > 0, "no Jacquard depth images under {}", root.display());
}

#[test]
fn ground_truth_is_a_success_on_the_object() {
    // Ground truth scored against itself: every image succeeds, and the centres of most
    // ground-truth rectangles lie on the object by either definition.
    let root = shared_dir().join("datasets");
    let mut jacquard = Evaluator::new(SweepConfig::default());
    for obj in
        std::fs::read_dir(root.join("jacquard")).unwrap().map(|e| e.unwrap().path()).filter(|p| p.is_dir())
    {
        for grasps in files_ending(&obj, "_grasps.txt") {
            let stem = grasps.to_string_lossy().replace("_grasps.txt", "");
            let mask = read_mask(Path::new(&format!("{stem}_mask.png")));
            let gts = jacquard_grasps(&grasps);
            let preds: Vec<Grasp> = gts.iter().take(1).map(|r| Grasp { rect: *r, quality: 1.0 }).collect();
            jacquard.add_image(&stem, &preds, &gts, Some(mask.view()));
        }
    }
    let mut cornell_ev = Evaluator::new(SweepConfig::default());
    let cornell = root.join("cornell/01");
    for pos in files_ending(&cornell, "cpos.txt") {
        let stem = pos.to_string_lossy().replace("cpos.txt", "");
        let depth = read_depth(Path::new(&format!("{stem}d.tiff")));
        let mask = object_mask_from_depth(depth.view(), 0.01).unwrap();
        let gts = cornell_rects(&pos);
        if gts.is_empty() {
            continue;
        }
        let preds = [Grasp { rect: gts[0], quality: 1.0 }];
        cornell_ev.add_image(&stem, &preds, &gts, Some(mask.view()));
    }
    for (name, ev, min_images) in [("jacquard", &jacquard, 20), ("cornell", &cornell_ev, 20)] {
        let s = ev.summary();
        eprintln!("{name}: {}", serde_json::to_string(&s).unwrap());
        assert!(s.images >= min_images, "{name}: only {} images", s.images);
        assert_eq!(s.success_rate, 1.0, "{name}");
        assert!(s.jaccard_sweep.values().chain(s.angle_sweep.values()).all(|&v| v == 1.0), "{name}");
        assert_eq!(s.mean_center_dist_px, 0.0, "{name}");
        let on = s.center_on_object_rate.unwrap();
        assert!(on > 0.9, "{name}: only {on} of ground-truth centres on the object");
    }
}
