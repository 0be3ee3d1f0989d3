//! The model and calibration a server holds, and one request: an RGB-D upload to ranked grasps
//! with robot-frame poses. Reading, prediction and poses are `grasp predict`'s own functions
//! (`grasp_infer::read_input`, `grasp_infer::predict_input`): this file only moves bytes.
use crate::error::ServeError;
use grasp_infer::grasps_json::SCHEMA_VERSION;
use grasp_infer::{Calibration, ModelCheckpoint, PoseFrame, PredictOutput, Predictor, Sources, WindowChoice};
use grasp_net::Precision;
use robot_pose::PoseConfig;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use tch::Device;

#[derive(Clone, Debug)]
pub struct ServeConfig {
    pub checkpoint: PathBuf,
    pub camera_info: PathBuf,
    pub robot_from_camera: PathBuf,
    pub pose: PoseConfig,
    /// Grasps per answer unless the request asks for another number (`?top_n=`).
    pub top_n: usize,
    pub device: Device,
    pub precision: Precision,
    /// Test-time crop window (`Predictor::choose_window`; a metric window takes the camera_info's
    /// focal length unless it names one). `ServeConfig::new`: `ForCamera`.
    pub window: WindowChoice,
}

impl ServeConfig {
    /// Z-depth, the best 5 grasps, fp32 on the CPU.
    pub fn new(checkpoint: PathBuf, camera_info: PathBuf, robot_from_camera: PathBuf) -> Self {
        Self {
            checkpoint,
            camera_info,
            robot_from_camera,
            pose: PoseConfig::default(),
            top_n: 5,
            device: Device::Cpu,
            precision: Precision::Fp32,
            window: WindowChoice::ForCamera,
        }
    }
}

/// One RGB-D pair as uploaded, with the names the client gave the files.
#[derive(Clone, Debug, Default)]
pub struct Upload {
    pub rgb: Vec<u8>,
    pub rgb_name: String,
    pub depth: Vec<u8>,
    pub depth_name: String,
}

/// The loaded network and calibration; shared by every request.
pub struct GraspService {
    // libtorch modules may move between threads but not be shared: one request at a time.
    predictor: Mutex<Predictor>,
    frame: PoseFrame,
    cfg: ServeConfig,
    sidecar: String,
}

impl std::fmt::Debug for GraspService {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GraspService").field("cfg", &self.cfg).finish()
    }
}

const PNG_MAGIC: &[u8] = b"\x89PNG\r\n\x1a\n";

fn is_tiff(bytes: &[u8]) -> bool {
    bytes.starts_with(b"II*\0") || bytes.starts_with(b"MM\0*")
}

impl GraspService {
    /// Opens the checkpoint, builds its inference model and reads the calibration, so that a
    /// broken file fails at start-up rather than on the first request.
    pub fn load(cfg: ServeConfig) -> Result<Self, ServeError> {
        let ckpt = ModelCheckpoint::open(&cfg.checkpoint)?;
        let mut predictor = Predictor::from_checkpoint(&ckpt, cfg.device, cfg.precision)?;
        predictor.set_top_n(cfg.top_n);
        let calibration = Calibration {
            camera_info: cfg.camera_info.clone(),
            robot_from_camera: cfg.robot_from_camera.clone(),
            pose: cfg.pose,
        };
        let frame = calibration.load()?;
        predictor.choose_window(cfg.window, Some(grasp_infer::predict::focal_px(&frame.camera)))?;
        let sidecar = ckpt.sidecar.display().to_string();
        Ok(Self { predictor: Mutex::new(predictor), frame, cfg, sidecar })
    }

    pub fn config(&self) -> &ServeConfig {
        &self.cfg
    }

    /// What `GET /health` answers.
    pub fn health(&self) -> serde_json::Value {
        let p = self.predictor.lock().unwrap_or_else(|e| e.into_inner());
        serde_json::json!({
            "status": "ok",
            "schema": SCHEMA_VERSION,
            "checkpoint": self.sidecar,
            "model": p.net.model.name(),
            "input": p.input.name(),
            "crop_size_px": p.crop.size_px,
            // The test-time window in original pixels (the checkpoint's, or `--window`); with
            // `--window auto` each image's follows its depth (`crop_window_m` at `focal_px`).
            "crop_window_px": p.crop.focal_px.is_none().then(|| p.crop.window()),
            "crop_window_m": p.crop.focal_px.and(p.crop.window_m),
            "focal_px": p.crop.focal_px,
            "top_n": self.cfg.top_n,
            "camera_info": self.cfg.camera_info.display().to_string(),
            "robot_from_camera": self.cfg.robot_from_camera.display().to_string(),
        })
    }

    /// Ranked grasps of one upload with their robot-frame poses (schema 1, `"command": "serve"`).
    pub fn predict(&self, up: &Upload, top_n: Option<usize>) -> Result<PredictOutput, ServeError> {
        if !up.rgb.starts_with(PNG_MAGIC) {
            return Err(ServeError::BadRequest(format!(
                "rgb ({}): expected a colour PNG image",
                up.rgb_name
            )));
        }
        let depth_ext = match &up.depth {
            d if d.starts_with(PNG_MAGIC) => "png",
            d if is_tiff(d) => "tiff",
            _ => {
                return Err(ServeError::BadRequest(format!(
                    "depth ({}): expected a 16-bit PNG or a TIFF (float32 metres or integer millimetres)",
                    up.depth_name
                )))
            }
        };
        // The readers take paths and pick the format by extension: through files, an upload is
        // read by exactly the code that reads the same files for `grasp predict`.
        let dir = tempfile::tempdir().map_err(|e| ServeError::io(std::env::temp_dir(), e))?;
        let (rgb_path, depth_path) =
            (dir.path().join("rgb.png"), dir.path().join(format!("depth.{depth_ext}")));
        std::fs::write(&rgb_path, &up.rgb).map_err(|e| ServeError::io(&rgb_path, e))?;
        std::fs::write(&depth_path, &up.depth).map_err(|e| ServeError::io(&depth_path, e))?;
        // A file that cannot be read is the upload's fault; the message names the upload, not
        // the temporary file the client never saw.
        let input = grasp_infer::read_input(&rgb_path, &depth_path).map_err(|e| {
            let named = |msg: String, path: &Path, field: &str, name: &str| {
                msg.replace(&path.display().to_string(), &format!("{field} upload {name:?}"))
            };
            let msg = named(e.to_string(), &rgb_path, "rgb", &up.rgb_name);
            ServeError::BadRequest(named(msg, &depth_path, "depth", &up.depth_name))
        })?;
        let sources = Sources {
            command: "serve",
            rgb: up.rgb_name.clone(),
            depth: up.depth_name.clone(),
            checkpoint: self.sidecar.clone(),
        };
        let mut p = self.predictor.lock().unwrap_or_else(|e| e.into_inner());
        p.set_top_n(top_n.unwrap_or(self.cfg.top_n));
        let (out, _) = grasp_infer::predict_input(&p, &input, Some(&self.frame), sources)?;
        Ok(out)
    }
}
