//! `grasp predict`: grasps of one RGB-D image in original pixels, an overlay image, and with
//! calibration each grasp's gripper pose in the robot frame (library: `grasp_infer::predict_files`).
use anyhow::{Context, Result};
use grasp_infer::{Calibration, DeviceKind, PredictRequest};
use grasp_net::Precision;
use robot_pose::DepthKind;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Checkpoint: its .safetensors or .json sidecar, or a run folder (its best checkpoint).
    #[arg(long, value_name = "FILE")]
    pub checkpoint: PathBuf,
    #[arg(long, value_name = "IMG")]
    pub rgb: PathBuf,
    /// Depth aligned to the RGB image: float32 TIFF in metres (uint16 taken as millimetres).
    #[arg(long, value_name = "TIFF")]
    pub depth: PathBuf,
    #[arg(long, default_value_t = 1, value_parser = super::at_least_one)]
    pub top_n: usize,
    #[arg(long, default_value = "fp32")]
    pub precision: Precision,
    #[arg(long, default_value = "cpu")]
    pub device: DeviceKind,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Write the image with the grasps and the quality map (PNG).
    #[arg(long, value_name = "OUT.png")]
    pub overlay: Option<PathBuf>,
    /// ROS camera_info YAML of the camera: with --robot-from-camera, each grasp gets its robot-frame pose.
    #[arg(long, value_name = "CAM.yaml", requires = "robot_from_camera")]
    pub camera_info: Option<PathBuf>,
    /// robot_from_camera transform (JSON or YAML, see `grasp pose`).
    #[arg(long, value_name = "T.json", requires = "camera_info")]
    pub robot_from_camera: Option<PathBuf>,
    /// What the depth values measure: z along the optical axis, or range along the ray (Cornell d.tiff).
    #[arg(long, value_enum, default_value_t = DepthKindArg::Z)]
    pub depth_kind: DepthKindArg,
    #[command(flatten)]
    pub window: super::WindowArgs,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum DepthKindArg {
    Z,
    Range,
}

impl DepthKindArg {
    pub fn kind(self) -> DepthKind {
        match self {
            Self::Z => DepthKind::ZDepth,
            Self::Range => DepthKind::Range,
        }
    }
}

pub fn run(a: Args) -> Result<()> {
    let calibration = match (&a.camera_info, &a.robot_from_camera) {
        (Some(c), Some(t)) => Some(Calibration {
            camera_info: c.clone(),
            robot_from_camera: t.clone(),
            pose: grasp_infer::predict::pose_config(a.depth_kind.kind()),
        }),
        _ => None,
    };
    let req = PredictRequest {
        checkpoint: a.checkpoint.clone(),
        rgb: a.rgb.clone(),
        depth: a.depth.clone(),
        top_n: a.top_n.max(1),
        precision: a.precision,
        device: a.device.device()?,
        overlay: a.overlay.clone(),
        calibration,
        window: a.window.choice(grasp_infer::WindowChoice::ForCamera)?,
    };
    let out =
        grasp_infer::predict_files(&req).with_context(|| format!("predicting on {}", a.rgb.display()))?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    println!(
        "{} grasps in {} ({}x{} px; crop window {:.1} px), {:.1} ms",
        out.grasps.len(),
        out.rgb,
        out.image_cols,
        out.image_rows,
        out.crop_window_px,
        out.wall_ms
    );
    for g in &out.grasps {
        print!(
            "#{} centre ({:.1}, {:.1}) px  angle {:.1} deg  length {:.1} px  jaw {:.1} px  quality {:.3}",
            g.rank, g.x, g.y, g.theta_deg, g.length_px, g.jaw_px, g.quality
        );
        match (&g.pose, &g.pose_error) {
            (Some(p), _) => println!(
                "  robot ({:.4}, {:.4}, {:.4}) m, width {:.4} m",
                p.center_in_robot[0], p.center_in_robot[1], p.center_in_robot[2], p.width_m
            ),
            (None, Some(e)) => println!("  (no pose: {e})"),
            _ => println!(),
        }
    }
    if let Some(o) = &out.overlay {
        println!("overlay: {o}");
    }
    Ok(())
}
