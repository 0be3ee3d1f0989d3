//! `grasp predict --json`, `grasp pose --json` and `grasp serve` write one schema
//! (docs/grasps.schema.json); `grasp serve`, started on 127.0.0.1 and asked over HTTP with a
//! real shared Cornell sample, answers what `grasp predict` says for the same files.
mod common;

use common::cornell;
use serde_json::Value;
use std::io::{BufRead, BufReader, Read};
use std::path::PathBuf;
use std::process::{Child, Command, Output, Stdio};
use std::sync::OnceLock;

/// A real shared Cornell sample: `r.png` (colour) or `d.tiff` (float32 depth, metres).
fn sample(suffix: &str) -> PathBuf {
    cornell().join(format!("01/pcd0100{suffix}"))
}

fn grasp(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_grasp")).args(args).output().expect("run grasp")
}

fn ok(o: &Output) -> Value {
    assert!(o.status.success(), "grasp failed: {}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).expect("stdout is JSON")
}

/// A tiny GR-ConvNet (one epoch on four real Cornell images at 32 px), a Kinect-like camera
/// and a robot_from_camera, made once for every test of this file.
struct Setup {
    dir: PathBuf,
}

impl Setup {
    fn path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    fn calibration(&self) -> Vec<std::ffi::OsString> {
        ["--camera-info", "--robot-from-camera"]
            .iter()
            .zip(["cam.yaml", "T.json"])
            .flat_map(|(flag, f)| [flag.into(), self.path(f).into_os_string()])
            .collect()
    }
}

fn setup() -> &'static Setup {
    static SETUP: OnceLock<Setup> = OnceLock::new();
    SETUP.get_or_init(|| {
        let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("serve-cli");
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
                let run = dir.join("run");
        let args = "train --dataset cornell --model grconvnet --size 32 --window 224 --epochs 1 --max-images 4 \
                    --batch 2 --no-eval --threads 2 --workers 1 --precision fp32";
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_grasp"));
        cmd.args(args.split_whitespace()).arg("--path").arg(cornell()).arg("--out").arg(&run);
        let o = cmd.output().unwrap();
        assert!(o.status.success(), "grasp train: {}", String::from_utf8_lossy(&o.stderr));
        // One epoch leaves every quality below the trained peak threshold (no grasps at all); the
        // threshold of `eval --peak-threshold best-guess` keeps every peak of the linear head, so
        // the tests see ranked grasps to compare.
        let sidecar = run.join("checkpoints/best.json");
        let mut meta: Value = serde_json::from_str(&std::fs::read_to_string(&sidecar).unwrap()).unwrap();
        meta["decode"]["threshold"] = Value::from(f64::from(grasp_train::BEST_GUESS_THRESHOLD));
        std::fs::write(&sidecar, serde_json::to_string_pretty(&meta).unwrap()).unwrap();
        let cam = "image_width: 640\nimage_height: 480\ncamera_name: kinect\ncamera_matrix:\n  rows: 3\n  cols: 3\n  \
                   data: [585.0, 0.0, 320.0, 0.0, 585.0, 240.0, 0.0, 0.0, 1.0]\ndistortion_model: plumb_bob\n\
                   distortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [0.0, 0.0, 0.0, 0.0, 0.0]\n";
        std::fs::write(dir.join("cam.yaml"), cam).unwrap();
        let t = r#"{"matrix": [[1, 0, 0, 0.5], [0, -1, 0, 0.0], [0, 0, -1, 1.2], [0, 0, 0, 1]]}"#;
        std::fs::write(dir.join("T.json"), t).unwrap();
        Setup { dir }
    })
}

/// Every error of `doc` against docs/grasps.schema.json.
fn schema_errors(doc: &Value) -> Vec<String> {
    let schema: Value = serde_json::from_str(grasp_infer::grasps_json::JSON_SCHEMA).unwrap();
    let v = jsonschema::validator_for(&schema).expect("the schema is valid JSON Schema");
    v.iter_errors(doc).map(|e| e.to_string()).collect()
}

fn assert_valid(doc: &Value, what: &str) {
    let errors = schema_errors(doc);
    assert!(errors.is_empty(), "{what} does not follow docs/grasps.schema.json: {errors:?}\n{doc:#}");
}

fn predict(s: &Setup, extra: &[&str]) -> Value {
    predict_on(s, &s.path("run"), extra)
}

fn predict_on(s: &Setup, checkpoint: &std::path::Path, extra: &[&str]) -> Value {
    let mut args: Vec<std::ffi::OsString> = vec!["predict".into(), "--checkpoint".into(), checkpoint.into()];
    for (flag, f) in [("--rgb", sample("r.png")), ("--depth", sample("d.tiff"))] {
        args.extend([flag.into(), f.into_os_string()]);
    }
    args.extend(["--top-n", "3", "--depth-kind", "range", "--json"].map(Into::into));
    args.extend(extra.iter().map(Into::into));
    args.extend(s.calibration());
    ok(&grasp(&args.iter().map(|a| a.as_os_str()).collect::<Vec<_>>()))
}

#[test]
fn predict_and_pose_write_the_documented_schema() {
    let s = setup();
    let p = predict(s, &[]);
    assert_valid(&p, "grasp predict --json");
    assert_eq!((&p["schema"], &p["command"]), (&Value::from(1), &Value::from("predict")));
    assert_eq!(p["grasps"].as_array().unwrap().len(), 3);
    assert_eq!(p["crop_window_px"], Value::from(224.0), "the checkpoint's window without --window");
    assert!(p["grasps"][0]["pose"].is_object() || p["grasps"][0]["pose_error"].is_string());

    // pose on predict's best grasp, with its depth from the same image.
    let g = &p["grasps"][0];
    let input = serde_json::json!([{"u": g["x"], "v": g["y"], "theta": g["theta_rad"], "width_px": g["length_px"], "depth_m": 0.7}]);
    std::fs::write(s.path("grasps.json"), input.to_string()).unwrap();
    let mut args: Vec<std::ffi::OsString> =
        vec!["pose".into(), "--input".into(), s.path("grasps.json").into()];
    args.extend(s.calibration());
    args.push("--json".into());
    let q = ok(&grasp(&args.iter().map(|a| a.as_os_str()).collect::<Vec<_>>()));
    assert_valid(&q, "grasp pose --json");
    assert_eq!((&q["command"], &q["grasps"][0]["x"]), (&Value::from("pose"), &g["x"]));

    // The schema is strict: a wrong version, a missing field or a NaN (null) coordinate fail.
    for broken in [
        serde_json::json!({"schema": 2, "command": "pose", "grasps": []}),
        serde_json::json!({"schema": 1, "command": "pose", "grasps": [{"rank": 1, "y": 0, "theta_rad": 0, "theta_deg": 0, "length_px": 1}]}),
        {
            let mut d = q.clone();
            d["grasps"][0]["pose"]["center_in_robot"][0] = Value::Null;
            d
        },
    ] {
        assert!(!schema_errors(&broken).is_empty(), "accepted {broken}");
    }
}

/// `grasp serve --port 0` as a child process; killed when dropped.
struct Served {
    child: Child,
    base: String,
}

impl Drop for Served {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn serve(s: &Setup, extra: &[&str]) -> Served {
    serve_on(s, &s.path("run"), extra)
}

fn serve_on(s: &Setup, checkpoint: &std::path::Path, extra: &[&str]) -> Served {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_grasp"));
    cmd.args(["serve", "--port", "0", "--top-n", "3", "--depth-kind", "range", "--threads", "2"])
        .arg("--checkpoint")
        .arg(checkpoint)
        .args(s.calibration())
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    let mut child = cmd.spawn().unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
    let Some(base) = line.trim().strip_prefix("listening on ").map(str::to_string) else {
        let mut err = String::new();
        let _ = child.stderr.take().unwrap().read_to_string(&mut err);
        let _ = child.kill();
        panic!("grasp serve did not start: {line:?} {err}");
    };
    assert!(base.starts_with("http://127.0.0.1:"), "not on loopback: {base}");
    Served { child, base }
}

fn post(url: &str, parts: &[(&str, &str, &[u8])]) -> (u16, Value) {
    let (ct, body) = grasp_serve::bench::multipart_body(parts);
    let (status, text) = grasp_serve::bench::post(&grasp_serve::bench::client(), url, &ct, &body).unwrap();
    (status, serde_json::from_str(&text).unwrap_or_else(|e| panic!("{status}: not JSON ({e}): {text}")))
}

fn close(a: &Value, b: &Value, what: &str) {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!((x - y).abs() <= 1e-6 * (1.0 + x.abs()), "{what}: {x} vs {y}");
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => {
            x.iter().zip(y).for_each(|(x, y)| close(x, y, what));
        }
        (Value::Object(x), Value::Object(y)) if x.len() == y.len() => {
            x.iter().for_each(|(k, v)| close(v, &y[k], &format!("{what}.{k}")));
        }
        _ => assert_eq!(a, b, "{what}"),
    }
}

#[test]
fn serve_answers_a_real_http_client_as_predict_does() {
    let s = setup();
    // Another crop window than the checkpoint's: serve and predict must both use it.
    let window = ["--window", "200"];
    let server = serve(s, &window);
    let mut health = grasp_serve::bench::client().get(format!("{}/health", server.base)).call().unwrap();
    let health: Value = serde_json::from_str(&health.body_mut().read_to_string().unwrap()).unwrap();
    assert_eq!((&health["status"], &health["schema"]), (&Value::from("ok"), &Value::from(1)));
    assert_eq!(health["crop_window_px"], Value::from(200.0), "{health}");

    let (rgb, depth) = (std::fs::read(sample("r.png")).unwrap(), std::fs::read(sample("d.tiff")).unwrap());
    let url = format!("{}/grasps", server.base);
    let (status, answer) = post(&url, &[("rgb", "pcd0100r.png", &rgb), ("depth", "pcd0100d.tiff", &depth)]);
    assert_eq!(status, 200, "{answer}");
    assert_valid(&answer, "grasp serve's answer");
    assert_eq!((&answer["command"], &answer["rgb"]), (&Value::from("serve"), &Value::from("pcd0100r.png")));
    let expected = predict(s, &window);
    assert_eq!(answer["crop_window_px"], Value::from(200.0), "{answer}");
    for key in ["image_cols", "image_rows", "crop_size_px", "crop_window_px"] {
        assert_eq!(answer[key], expected[key], "{key}");
    }
    close(&answer["grasps"], &expected["grasps"], "grasps");
    // Ranked, best first, and in the robot frame: the point of the endpoint.
    let grasps = answer["grasps"].as_array().unwrap();
    assert_eq!(grasps.len(), 3, "{answer}");
    for (i, g) in grasps.iter().enumerate() {
        assert_eq!(g["rank"], i + 1);
        assert!(i == 0 || g["quality"].as_f64() <= grasps[i - 1]["quality"].as_f64(), "not ranked: {answer}");
    }
    let best = &grasps[0]["pose"];
    assert_eq!(best["center_in_robot"].as_array().map(Vec::len), Some(3), "no robot pose: {answer}");
    assert!(best["depth_m"].as_f64().unwrap() > 0.3, "{best}");

    // ?top_n= and bad uploads: a JSON error that says what is wrong.
    let (status, one) =
        post(&format!("{url}?top_n=1"), &[("rgb", "a.png", &rgb), ("depth", "d.tiff", &depth)]);
    assert_eq!((status, one["grasps"].as_array().unwrap().len()), (200, 1));
    let (status, e) = post(&url, &[("rgb", "a.png", &rgb)]);
    assert!(status == 400 && e["error"].as_str().unwrap().contains("depth"), "{status} {e}");
    let (status, e) = post(&url, &[("rgb", "a.png", &rgb), ("depth", "notes.txt", b"hello")]);
    assert!(status == 400 && e["error"].as_str().unwrap().contains("notes.txt"), "{status} {e}");
    let (status, e) = post(&url, &[("rgb", "a.txt", b"hello"), ("depth", "d.tiff", &depth)]);
    assert!(status == 400 && e["error"].as_str().unwrap().contains("a.txt"), "{status} {e}");
    // A depth of another size: refused by predict's own check, naming the upload, not a temp file.
    let mut small = Vec::new();
    image::ImageBuffer::<image::Luma<u16>, _>::from_raw(8, 6, vec![700u16; 48])
        .unwrap()
        .write_to(&mut std::io::Cursor::new(&mut small), image::ImageFormat::Png)
        .unwrap();
    let (status, e) = post(&url, &[("rgb", "a.png", &rgb), ("depth", "small.png", &small)]);
    let msg = e["error"].as_str().unwrap_or_default();
    assert!(status == 400 && msg.contains("\"small.png\"") && msg.contains("aligned"), "{status} {e}");
    assert!(!msg.contains(&std::env::temp_dir().display().to_string()), "{msg}");
    let agent = grasp_serve::bench::client();
    let (status, text) = grasp_serve::bench::post(&agent, &url, "application/json", b"{}").unwrap();
    assert!(status == 400 && text.contains("multipart/form-data"), "{status} {text}");
    // A refusal whose body the server did not read closes the connection, and says so: the
    // agent's next request (below) must not be sent on it.
    let raw = raw_post(&server.base, "application/json", b"{}");
    assert!(raw.to_ascii_lowercase().contains("\r\nconnection: close\r\n"), "{raw}");
    let (ct, body) = grasp_serve::bench::rgbd_body(&sample("r.png"), &sample("d.tiff")).unwrap();
    let (status, text) = grasp_serve::bench::post(&agent, &format!("{url}?top_n=many"), &ct, &body).unwrap();
    assert!(status == 400 && text.contains("top_n"), "{status} {text}");
    // The server is still up after the refusals.
    let (status, _) = post(&url, &[("rgb", "a.png", &rgb), ("depth", "d.tiff", &depth)]);
    assert_eq!(status, 200);
}

/// `--window auto`: each image's window is `--window-m` metres at the camera's focal length (the
/// camera_info's unless `--focal-px` names one) and its depth, the same in predict and serve.
#[test]
fn auto_windows_take_the_focal_length_of_the_camera_info() {
    let s = setup();
    // The checkpoint was trained on real images, so it knows no metres: the user must say.
    let mut args: Vec<std::ffi::OsString> =
        vec!["predict".into(), "--checkpoint".into(), s.path("run").into()];
    for (flag, f) in [("--rgb", sample("r.png")), ("--depth", sample("d.tiff"))] {
        args.extend([flag.into(), f.into_os_string()]);
    }
    args.extend(["--window", "auto"].map(Into::into));
    args.extend(s.calibration());
    let o = grasp(&args.iter().map(|a| a.as_os_str()).collect::<Vec<_>>());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("--window-m"), "{err}");

    let auto = predict(s, &["--window", "auto", "--window-m", "0.3"]);
    let w = auto["crop_window_px"].as_f64().unwrap();
    // pcd0100's table is about 1.1 m away: 0.3 m at 585 px is about 160 px.
    assert!((130.0..200.0).contains(&w), "{auto}");
    let same = predict(s, &["--window", "auto", "--window-m", "0.3", "--focal-px", "585"]);
    assert_eq!(same["crop_window_px"], auto["crop_window_px"], "the camera_info's focal length");
    let longer = predict(s, &["--window", "auto", "--window-m", "0.3", "--focal-px", "1170"]);
    assert!((longer["crop_window_px"].as_f64().unwrap() - 2.0 * w).abs() < 1e-9, "{longer}");

    let server = serve(s, &["--window", "auto", "--window-m", "0.3"]);
    let mut health = grasp_serve::bench::client().get(format!("{}/health", server.base)).call().unwrap();
    let health: Value = serde_json::from_str(&health.body_mut().read_to_string().unwrap()).unwrap();
    assert_eq!((&health["crop_window_m"], &health["focal_px"]), (&Value::from(0.3), &Value::from(585.0)));
    assert_eq!(health["crop_window_px"], Value::Null, "{health}");
    let (rgb, depth) = (std::fs::read(sample("r.png")).unwrap(), std::fs::read(sample("d.tiff")).unwrap());
    let url = format!("{}/grasps", server.base);
    let (status, answer) = post(&url, &[("rgb", "pcd0100r.png", &rgb), ("depth", "pcd0100d.tiff", &depth)]);
    assert_eq!(status, 200, "{answer}");
    assert_eq!(answer["crop_window_px"], auto["crop_window_px"]);
    close(&answer["grasps"], &auto["grasps"], "grasps");
}

/// A checkpoint that records its window in metres (as runs on generated scenes do): with a
/// camera_info, predict and serve size each image's window from it unless told otherwise.
#[test]
fn a_checkpoint_that_knows_its_metres_follows_the_camera_by_default() {
    let s = setup();
    let (from, dir) = (s.path("run/checkpoints"), s.path("metric"));
    std::fs::create_dir_all(&dir).unwrap();
    let mut meta: Value =
        serde_json::from_str(&std::fs::read_to_string(from.join("best.json")).unwrap()).unwrap();
    meta["crop"]["window_m"] = Value::from(0.3);
    let weights = meta["weights_file"].as_str().unwrap().to_string();
    std::fs::copy(from.join(&weights), dir.join(&weights)).unwrap();
    std::fs::write(dir.join("best.json"), serde_json::to_string_pretty(&meta).unwrap()).unwrap();
    let ckpt = dir.join("best.json");

    let default = predict_on(s, &ckpt, &[]);
    let auto = predict(s, &["--window", "auto", "--window-m", "0.3"]);
    assert_eq!(default["crop_window_px"], auto["crop_window_px"], "{default}");
    assert_ne!(default["crop_window_px"], Value::from(224.0));
    let fixed = predict_on(s, &ckpt, &["--window", "checkpoint"]);
    assert_eq!(fixed["crop_window_px"], Value::from(224.0), "{fixed}");

    let server = serve_on(s, &ckpt, &[]);
    let mut health = grasp_serve::bench::client().get(format!("{}/health", server.base)).call().unwrap();
    let health: Value = serde_json::from_str(&health.body_mut().read_to_string().unwrap()).unwrap();
    assert_eq!((&health["crop_window_m"], &health["focal_px"]), (&Value::from(0.3), &Value::from(585.0)));
}

#[test]
fn bench_serve_reports_rate_and_percentiles() {
    let s = setup();
    let mut args: Vec<std::ffi::OsString> =
        vec!["bench-serve".into(), "--checkpoint".into(), s.path("run").into()];
    args.extend(s.calibration());
    for (flag, f) in [("--rgb", sample("r.png")), ("--depth", sample("d.tiff"))] {
        args.extend([flag.into(), f.into_os_string()]);
    }
    args.extend(
        ["--requests", "4", "--concurrency", "2", "--warmup", "1", "--threads", "2", "--json"]
            .map(Into::into),
    );
    let r = ok(&grasp(&args.iter().map(|a| a.as_os_str()).collect::<Vec<_>>()));
    assert_eq!((&r["requests"], &r["concurrency"]), (&Value::from(4), &Value::from(2)));
    assert!(r["url"].as_str().unwrap().starts_with("http://127.0.0.1:"));
    let l = &r["latency_ms"];
    let [p50, p90, p99, max] = ["p50", "p90", "p99", "max"].map(|k| l[k].as_f64().unwrap());
    assert!(0.0 < p50 && p50 <= p90 && p90 <= p99 && p99 <= max, "{l}");
    assert!(r["requests_per_s"].as_f64().unwrap() > 0.0);
}

/// The head of the answer to a POST of `body` to `base`/grasps over a bare socket.
fn raw_post(base: &str, content_type: &str, body: &[u8]) -> String {
    use std::io::{Read, Write};
    let addr = base.trim_start_matches("http://");
    let mut s = std::net::TcpStream::connect(addr).unwrap();
    let head = format!(
        "POST /grasps HTTP/1.1\r\nHost: {addr}\r\nContent-Type: {content_type}\r\nContent-Length: {}\r\n\r\n",
        body.len()
    );
    s.write_all(head.as_bytes()).unwrap();
    s.write_all(body).unwrap();
    // A server that keeps the connection open would leave this waiting: time out and judge the
    // answer read so far.
    s.set_read_timeout(Some(std::time::Duration::from_secs(10))).unwrap();
    let mut answer = Vec::new();
    let _ = s.read_to_end(&mut answer);
    let text = String::from_utf8_lossy(&answer).into_owned();
    text.split("\r\n\r\n").next().unwrap_or_default().to_string() + "\r\n"
}
