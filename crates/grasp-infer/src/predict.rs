//! `grasp predict`: grasps of one RGB-D image in original pixels, optionally with the gripper
//! pose of each in the robot's frame (robot-pose), and the overlay image (fig. 12 style).
use crate::checkpoint::ModelCheckpoint;
use crate::error::{InferError, Result};
use crate::overlay::write_overlay;
use crate::predictor::{Predictor, SamplePrediction, WindowChoice};
use grasp_core::GraspRect;
use grasp_dataset::{io, Sample};
use grasp_net::Precision;
use robot_pose::{CameraIntrinsics, DepthImage, DepthKind, GripperPose, ImageGrasp, Isometry3, PoseConfig};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;
use tch::Device;

/// Camera calibration for robot-frame poses.
#[derive(Clone, Debug)]
pub struct Calibration {
    pub camera_info: PathBuf,
    pub robot_from_camera: PathBuf,
    pub pose: PoseConfig,
}

#[derive(Clone, Debug)]
pub struct PredictRequest {
    pub checkpoint: PathBuf,
    pub rgb: PathBuf,
    pub depth: PathBuf,
    pub top_n: usize,
    pub precision: Precision,
    pub device: Device,
    pub overlay: Option<PathBuf>,
    pub calibration: Option<Calibration>,
    /// Test-time crop window instead of the checkpoint's ([`Predictor::choose_window`]; a metric
    /// window takes the calibration's focal length unless it names one).
    pub window: WindowChoice,
}

#[derive(Clone, Debug, Serialize)]
pub struct PredictedGrasp {
    /// 1 = best.
    pub rank: usize,
    /// Centre in original image pixels (x = column, y = row).
    pub x: f64,
    pub y: f64,
    /// Opening direction `(cos theta, -sin theta)`, radians in [-pi/2, pi/2), and in degrees.
    pub theta_rad: f64,
    pub theta_deg: f64,
    /// Opening width along the opening axis, pixels.
    pub length_px: f64,
    /// Jaw size across it, pixels.
    pub jaw_px: f64,
    pub quality: f64,
    /// Corners in Cornell order (corner0 -> corner1 along the opening axis), pixels.
    pub corners: [[f64; 2]; 4],
    /// Robot-frame gripper pose when calibration was given and the depth allows it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pose: Option<GripperPose>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pose_error: Option<String>,
}

/// The JSON of `grasp predict --json` and `grasp serve`: schema 1 of docs/formats.md.
#[derive(Clone, Debug, Serialize)]
pub struct PredictOutput {
    /// [`crate::grasps_json::SCHEMA_VERSION`].
    pub schema: u32,
    /// `"predict"` or `"serve"`.
    pub command: String,
    pub rgb: String,
    pub depth: String,
    pub checkpoint: String,
    pub image_cols: usize,
    pub image_rows: usize,
    pub crop_size_px: usize,
    pub crop_window_px: f64,
    /// Wall time of the prediction (crop, network, decoding); the schema-1 key is `ms`.
    #[serde(rename = "ms")]
    pub wall_ms: f64,
    pub grasps: Vec<PredictedGrasp>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub overlay: Option<String>,
}

/// A calibration read from its files: what a robot-frame pose needs besides the grasp and the
/// depth. `grasp serve` reads it once at start-up.
#[derive(Clone, Debug)]
pub struct PoseFrame {
    pub camera: CameraIntrinsics,
    pub robot_from_camera: Isometry3<f64>,
    pub pose: PoseConfig,
}

impl Calibration {
    pub fn load(&self) -> Result<PoseFrame> {
        Ok(PoseFrame {
            camera: CameraIntrinsics::from_camera_info_yaml(&self.camera_info)?,
            robot_from_camera: robot_pose::load_robot_from_camera(&self.robot_from_camera)?,
            pose: self.pose,
        })
    }
}

/// An RGB-D pair as read from its files: the network's sample (depth holes inpainted) and the
/// depth as read (holes kept), which robot poses use so that a hole is not a made-up depth.
#[derive(Clone, Debug)]
pub struct RgbdInput {
    pub sample: Sample,
    pub depth: DepthImage,
}

/// Reads an RGB image and its aligned depth (float TIFF in metres; integer PNG or TIFF in
/// millimetres, see `grasp_dataset::io::read_depth_tiff`). Errors name the file at fault.
pub fn read_input(rgb: &Path, depth: &Path) -> Result<RgbdInput> {
    let rgb_a = io::read_rgb(rgb)?;
    let mut d = io::read_depth_tiff(depth)?;
    let (r, c, _) = rgb_a.dim();
    if d.dim() != (r, c) {
        return Err(InferError::Config(format!(
            "{} is {}x{} (rows x cols) but {} is {r}x{c}: the depth must be aligned to the colour image",
            depth.display(),
            d.nrows(),
            d.ncols(),
            rgb.display()
        )));
    }
    let as_read = DepthImage::from_metres(c as u32, r as u32, d.iter().copied().collect())?;
    grasp_dataset::inpaint::inpaint_depth(&mut d);
    let id = rgb.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let sample = Sample {
        id: id.clone(),
        object_id: id,
        rgb: rgb_a,
        depth: d,
        mask: None,
        positives: vec![],
        negatives: vec![],
    };
    Ok(RgbdInput { sample, depth: as_read })
}

/// Reads an RGB image and its depth (metres; holes inpainted) into a sample without labels.
pub fn read_rgbd(rgb: &Path, depth: &Path) -> Result<Sample> {
    Ok(read_input(rgb, depth)?.sample)
}

fn describe(rank: usize, r: &GraspRect, quality: f64) -> PredictedGrasp {
    let c = r.corners();
    PredictedGrasp {
        rank,
        x: r.x,
        y: r.y,
        theta_rad: r.theta,
        theta_deg: r.theta.to_degrees(),
        length_px: r.length_px,
        jaw_px: r.jaw_px,
        quality,
        corners: [[c[0].x, c[0].y], [c[1].x, c[1].y], [c[2].x, c[2].y], [c[3].x, c[3].y]],
        pose: None,
        pose_error: None,
    }
}

/// What the JSON says the inputs were: `command` and the names of the files.
#[derive(Clone, Debug)]
pub struct Sources {
    pub command: &'static str,
    pub rgb: String,
    pub depth: String,
    pub checkpoint: String,
}

/// The one prediction path of `grasp predict` and `grasp serve`: the ranked grasps of `input`,
/// each with its robot-frame pose (or why it has none) when `frame` is given.
pub fn predict_input(
    predictor: &Predictor,
    input: &RgbdInput,
    frame: Option<&PoseFrame>,
    sources: Sources,
) -> Result<(PredictOutput, SamplePrediction)> {
    let t = Instant::now();
    let pred = predictor.predict_sample(&input.sample)?;
    let wall_ms = 1e3 * t.elapsed().as_secs_f64();
    let mut grasps: Vec<PredictedGrasp> =
        pred.grasps.iter().enumerate().map(|(i, g)| describe(i + 1, &g.rect, g.quality)).collect();
    if let Some(f) = frame {
        let image_grasps: Vec<ImageGrasp> =
            pred.grasps.iter().map(|g| ImageGrasp::from_rect(&g.rect)).collect();
        let poses = robot_pose::try_poses_for_grasps(
            &image_grasps,
            Some(&input.depth),
            &f.camera,
            &f.robot_from_camera,
            &f.pose,
        )?;
        for (g, p) in grasps.iter_mut().zip(poses) {
            match p {
                Ok(pose) => g.pose = Some(pose),
                Err(e) => g.pose_error = Some(e.to_string()),
            }
        }
    }
    let out = PredictOutput {
        schema: crate::grasps_json::SCHEMA_VERSION,
        command: sources.command.into(),
        rgb: sources.rgb,
        depth: sources.depth,
        checkpoint: sources.checkpoint,
        image_cols: input.sample.cols(),
        image_rows: input.sample.rows(),
        crop_size_px: predictor.crop.size_px,
        crop_window_px: predictor.crop.window_for(&input.sample.depth),
        wall_ms,
        grasps,
        overlay: None,
    };
    Ok((out, pred))
}

pub fn predict_files(req: &PredictRequest) -> Result<PredictOutput> {
    let ckpt = ModelCheckpoint::open(&req.checkpoint)?;
    let mut predictor = Predictor::from_checkpoint(&ckpt, req.device, req.precision)?;
    predictor.set_top_n(req.top_n);
    let frame = req.calibration.as_ref().map(Calibration::load).transpose()?;
    predictor.choose_window(req.window, frame.as_ref().map(|f| focal_px(&f.camera)))?;
    let input = read_input(&req.rgb, &req.depth)?;
    let sources = Sources {
        command: "predict",
        rgb: req.rgb.display().to_string(),
        depth: req.depth.display().to_string(),
        checkpoint: ckpt.sidecar.display().to_string(),
    };
    let (mut out, pred) = predict_input(&predictor, &input, frame.as_ref(), sources)?;
    if let Some(path) = &req.overlay {
        write_overlay(path, &input.sample.rgb, &pred)?;
        out.overlay = Some(path.display().to_string());
    }
    Ok(out)
}

/// A camera's focal length for a square window: the mean of `fx` and `fy` (pixels).
pub fn focal_px(camera: &CameraIntrinsics) -> f64 {
    0.5 * (camera.fx + camera.fy)
}

/// What `--depth-kind` means for a depth TIFF.
pub fn pose_config(depth_kind: DepthKind) -> PoseConfig {
    PoseConfig { depth_kind, ..PoseConfig::default() }
}
