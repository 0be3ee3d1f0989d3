//! `grasp pose` on the fixture's camera and transform (shared/fixtures/pose.json), written out
//! as the YAML and JSON files a user would have. The fixture's values were made by
//! `../shared/fixtures/make_pose_fixtures.py` (OpenCV `undistortPoints` + numpy).
use std::path::PathBuf;
use std::process::Command;

use serde_json::Value;

fn shared_dir() -> PathBuf {
    let dir = std::env::var("GRASP_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|_| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared")));
    assert!(dir.is_dir(), "shared folder {} is missing: set GRASP_SHARED", dir.display());
    dir
}

fn floats(v: &Value) -> String {
    let items: Vec<String> =
        v.as_array().unwrap().iter().map(|x| format!("{:?}", x.as_f64().unwrap())).collect();
    format!("[{}]", items.join(", "))
}

/// A ROS calibration file (camera_calibration_parsers layout) with the fixture's values.
fn camera_yaml(ci: &Value) -> String {
    format!(
        "image_width: {}\nimage_height: {}\ncamera_name: {}\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: {}\n\
         distortion_model: {}\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n  data: {}\n",
        ci["image_width"],
        ci["image_height"],
        ci["camera_name"].as_str().unwrap(),
        floats(&ci["camera_matrix"]["data"]),
        ci["distortion_model"].as_str().unwrap(),
        floats(&ci["distortion_coefficients"]["data"]),
    )
}

struct Setup {
    dir: PathBuf,
    fixture: Value,
}

fn setup(name: &str) -> Setup {
    let path = shared_dir().join("fixtures/pose.json");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let fixture: Value = serde_json::from_str(&text).unwrap();
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("pose-cli").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("cam.yaml"), camera_yaml(&fixture["camera_info"])).unwrap();
    let t = serde_json::json!({ "matrix": fixture["robot_from_camera"] });
    std::fs::write(dir.join("T.json"), t.to_string()).unwrap();
    let grasps: Vec<Value> = fixture["cases"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            serde_json::json!({"u": c["u"], "v": c["v"], "theta": c["theta"], "width_px": c["width_px"], "depth_m": c["depth_m"]})
        })
        .collect();
    std::fs::write(dir.join("grasps.json"), Value::Array(grasps).to_string()).unwrap();
    Setup { dir, fixture }
}

fn grasp(s: &Setup, extra: &[&str]) -> std::process::Output {
    let d = &s.dir;
    Command::new(env!("CARGO_BIN_EXE_grasp"))
        .arg("pose")
        .arg("--camera-info")
        .arg(d.join("cam.yaml"))
        .arg("--robot-from-camera")
        .arg(d.join("T.json"))
        .arg("--input")
        .arg(d.join("grasps.json"))
        .args(extra)
        .output()
        .expect("run grasp")
}

#[test]
fn json_output_matches_the_fixture() {
    let s = setup("json");
    let out = s.dir.join("poses.json");
    let run = grasp(&s, &["--json", "--output", out.to_str().unwrap()]);
    assert!(run.status.success(), "grasp pose failed: {}", String::from_utf8_lossy(&run.stderr));
    let printed: Value = serde_json::from_slice(&run.stdout).expect("stdout is JSON");
    let written: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(printed, written);
    assert_eq!((&printed["schema"], &printed["command"]), (&Value::from(1), &Value::from("pose")));
    let grasps = printed["grasps"].as_array().unwrap();
    let cases = s.fixture["cases"].as_array().unwrap();
    assert_eq!(grasps.len(), cases.len());
    for (i, (g, c)) in grasps.iter().zip(cases).enumerate() {
        assert_eq!(g["rank"], i + 1);
        for (ours, input) in [("x", "u"), ("y", "v"), ("theta_rad", "theta"), ("length_px", "width_px")] {
            assert_eq!(g[ours].as_f64(), c[input].as_f64(), "case {i} {ours}");
        }
        let p = &g["pose"];
        for key in [
            "center_in_camera",
            "center_in_robot",
            "jaw_a_in_camera",
            "jaw_b_in_camera",
            "closing_axis_in_robot",
        ] {
            let (got, want) = (p[key].as_array().unwrap(), c[key].as_array().unwrap());
            assert_eq!(got.len(), 3);
            for k in 0..3 {
                let (g, w) = (got[k].as_f64().unwrap(), want[k].as_f64().unwrap());
                assert!((g - w).abs() < 1e-6, "case {i} {key}: {g} vs {w}");
            }
        }
        assert!((p["width_m"].as_f64().unwrap() - c["width_m"].as_f64().unwrap()).abs() < 1e-6);
        let q: Vec<f64> =
            p["orientation_in_robot"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        assert_eq!(q.len(), 4);
        assert!((q.iter().map(|x| x * x).sum::<f64>() - 1.0).abs() < 1e-12);
    }
}

#[test]
fn table_output_and_errors() {
    let s = setup("table");
    let run = grasp(&s, &[]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let text = String::from_utf8(run.stdout).unwrap();
    assert!(text.lines().next().unwrap().contains("center_in_robot"));
    assert_eq!(text.lines().count(), 1 + s.fixture["cases"].as_array().unwrap().len());

    // A non-rigid transform names the file.
    std::fs::write(s.dir.join("T.json"), r#"{"matrix": [[2,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}"#).unwrap();
    let run = grasp(&s, &["--json"]);
    assert!(!run.status.success());
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(err.contains("T.json") && err.contains("orthonormal"), "{err}");

    // Grasps without depth_m need --depth.
    let s = setup("no_depth");
    std::fs::write(s.dir.join("grasps.json"), r#"[{"u": 300, "v": 200, "theta": 0.1, "width_px": 40}]"#)
        .unwrap();
    let run = grasp(&s, &["--json"]);
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr).contains("no depth_m"));

    // Malformed grasps name the file and the line.
    std::fs::write(s.dir.join("grasps.json"), "[\n  {\"u\": 300, \"v\": 200,\n  \"theta\": }\n]").unwrap();
    let run = grasp(&s, &["--json"]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success() && err.contains("grasps.json") && err.contains("line 3"), "{err}");
}

#[test]
fn depth_from_a_png_with_a_scale() {
    let s = setup("depth_png");
    std::fs::write(s.dir.join("grasps.json"), r#"[{"u": 300, "v": 200, "theta": 0.1, "width_px": 40}]"#)
        .unwrap();
    let raw = vec![650u16; 640 * 480];
    let png = s.dir.join("depth.png");
    image::ImageBuffer::<image::Luma<u16>, _>::from_raw(640, 480, raw).unwrap().save(&png).unwrap();
    let run = grasp(&s, &["--json", "--depth", png.to_str().unwrap(), "--depth-scale", "0.001"]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let poses: Value = serde_json::from_slice(&run.stdout).unwrap();
    let z = poses["grasps"][0]["pose"]["center_in_camera"][2].as_f64().unwrap();
    assert!((z - 0.65).abs() < 1e-6, "{z}");
}
