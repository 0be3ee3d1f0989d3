//! What the Rust API computes on the shared samples and fixtures, written for the Python tests
//! (`pytests/`) to compare the bindings against: `rust_reference OUT_DIR` writes
//! `OUT_DIR/reference.json` and the full-scale label maps as `.npy` files.
//!
//! The shared folder is `$GRASP_SHARED`, else `../shared` beside the workspace.
use grasp_core::{Grasp, GraspRect, Point};
use grasp_dataset::{CornellDataset, Dataset, JacquardDataset};
use grasp_labels::{decode, decode_cos_sin, encode, DecodeConfig, EncodeConfig, LabelMode};
use grasp_metrics::{angle_diff, polygon_iou, Evaluator, SweepConfig};
use ndarray::Array2;
use ndarray_npy::write_npy;
use robot_pose::{grasp_pose, isometry_from_matrix, CameraIntrinsics, ImageGrasp, PoseConfig};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

type Res<T> = Result<T, Box<dyn std::error::Error>>;

fn shared_dir() -> PathBuf {
    std::env::var_os("GRASP_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared"))
}

fn rect_row(r: &GraspRect) -> [f64; 5] {
    [r.x, r.y, r.theta, r.length_px, r.jaw_px]
}

/// Sums and shapes of the first `n` samples: enough to catch a changed pixel or rectangle.
fn samples(ds: &dyn Dataset, n: usize) -> Res<Value> {
    let mut out = Vec::new();
    for i in 0..n.min(ds.len()) {
        let s = ds.get(i)?;
        out.push(json!({
            "id": s.id,
            "object_id": s.object_id,
            "rgb_shape": s.rgb.shape(),
            "rgb_sum": s.rgb.iter().map(|&v| u64::from(v)).sum::<u64>(),
            "depth_sum": s.depth.iter().map(|&v| f64::from(v)).sum::<f64>(),
            "mask_count": s.mask.as_ref().map(|m| m.iter().filter(|&&b| b).count()),
            "positives": s.positives.iter().map(rect_row).collect::<Vec<_>>(),
            "negatives": s.negatives.iter().map(rect_row).collect::<Vec<_>>(),
        }));
    }
    Ok(json!({ "ids": (0..ds.len()).map(|i| ds.sample_id(i)).collect::<Vec<_>>(), "samples": out }))
}

fn grasps(g: &[Grasp]) -> Value {
    g.iter().map(|g| json!({ "rect": rect_row(&g.rect), "quality": g.quality })).collect()
}

/// Labels of the first Cornell sample at size 480, their decoding, and an evaluation.
fn labels(cornell: &CornellDataset, out_dir: &Path) -> Res<Value> {
    let sample = cornell.get(0)?;
    let cfg = EncodeConfig::new(480, LabelMode::Ggt);
    let maps = encode(&sample.positives, &cfg);
    for (s, m) in maps.scales.iter().enumerate() {
        write_npy(out_dir.join(format!("quality_{s}.npy")), &m.quality)?;
        write_npy(out_dir.join(format!("angle_{s}.npy")), &m.angle)?;
        write_npy(out_dir.join(format!("width_{s}.npy")), &m.width)?;
    }
    let full = &maps.scales[0];
    let dcfg = DecodeConfig { top_n: 5, ..DecodeConfig::for_encoding(&cfg) };
    let decoded = decode(full.quality.view(), full.angle.view(), full.width.view(), &dcfg);
    // GR-ConvNet-style heads: one angle everywhere (0.3 rad), the encoded quality and width.
    let cos2 = Array2::from_elem(full.quality.dim(), (0.6f32).cos());
    let sin2 = Array2::from_elem(full.quality.dim(), (0.6f32).sin());
    let cos_sin = decode_cos_sin(full.quality.view(), cos2.view(), sin2.view(), full.width.view(), &dcfg);
    let mut ev = Evaluator::new(SweepConfig { top_n: 5, ..SweepConfig::default() });
    ev.add_image(&sample.id, &decoded, &sample.positives, None);
    ev.add_image("cos_sin", &cos_sin, &sample.positives, Some(sample.object_mask().view()));
    Ok(json!({
        "sample": sample.id,
        "size": 480,
        "decoded": grasps(&decoded),
        "decoded_cos_sin": grasps(&cos_sin),
        "records": ev.records(),
        "summary": ev.summary(),
    }))
}

fn iou_cases(shared: &Path) -> Res<Value> {
    let text = std::fs::read_to_string(shared.join("fixtures/rect_iou.json"))?;
    let doc: Value = serde_json::from_str(&text)?;
    let quad = |v: &Value| -> [Point; 4] {
        std::array::from_fn(|k| {
            Point::new(v[k][0].as_f64().unwrap_or(f64::NAN), v[k][1].as_f64().unwrap_or(f64::NAN))
        })
    };
    let cases = doc["cases"].as_array().ok_or("rect_iou.json: no cases")?;
    Ok(cases
        .iter()
        .map(|c| {
            let (a, b) = (quad(&c["a"]), quad(&c["b"]));
            let (ra, rb) = (GraspRect::from_corners(&a), GraspRect::from_corners(&b));
            // The corners as parsed here: serde_json's float parsing may differ from Python's in
            // the last bit, so the Python side feeds these back rather than the fixture's text.
            let pts = |q: &[Point; 4]| q.iter().map(|p| [p.x, p.y]).collect::<Vec<_>>();
            json!({ "a": pts(&a), "b": pts(&b), "iou": polygon_iou(&a, &b), "angle_diff": angle_diff(&ra, &rb) })
        })
        .collect())
}

fn poses(shared: &Path) -> Res<Value> {
    let doc: Value = serde_json::from_str(&std::fs::read_to_string(shared.join("fixtures/pose.json"))?)?;
    let cam =
        CameraIntrinsics::from_camera_info_str(&doc["camera_info"].to_string(), "pose.json camera_info")?;
    let m: [[f64; 4]; 4] = serde_json::from_value(doc["robot_from_camera"].clone())?;
    let iso = isometry_from_matrix(&nalgebra::Matrix4::from_fn(|i, j| m[i][j]), "pose.json")?;
    let mut out = Vec::new();
    for c in doc["cases"].as_array().ok_or("pose.json: no cases")? {
        let g: ImageGrasp = serde_json::from_value(c.clone())?;
        let pose = grasp_pose(&g, &cam, &iso, &PoseConfig::default())?;
        out.push(json!({ "grasp": g, "pose": pose }));
    }
    // The inputs as parsed here (see `iou_cases`).
    Ok(json!({ "camera_info": doc["camera_info"], "robot_from_camera": m, "cases": out }))
}

fn main() -> Res<()> {
    let out_dir = PathBuf::from(std::env::args().nth(1).ok_or("usage: rust_reference OUT_DIR")?);
    std::fs::create_dir_all(&out_dir)?;
    let shared = shared_dir();
    let cornell = CornellDataset::open(&shared.join("datasets/cornell"), &Default::default())?;
    let jacquard = JacquardDataset::open(&shared.join("datasets/jacquard"), &Default::default())?;
    let doc = json!({
        "cornell": samples(&cornell, 3)?,
        "jacquard": samples(&jacquard, 2)?,
        "labels": labels(&cornell, &out_dir)?,
        "iou": iou_cases(&shared)?,
        "pose": poses(&shared)?,
    });
    std::fs::write(out_dir.join("reference.json"), serde_json::to_string_pretty(&doc)?)?;
    println!("{}", out_dir.display());
    Ok(())
}
