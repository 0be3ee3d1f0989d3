//! `grasp pose`: image grasps -> gripper poses in the robot's frame (library: `robot_pose`).
use std::io::Write;
use std::path::{Path, PathBuf};

use super::predict::DepthKindArg;
use anyhow::{Context, Result};
use grasp_infer::grasps_json::{PoseReport, PoseSources};
use robot_pose::{
    load_robot_from_camera, load_robot_from_camera_eye_in_hand, poses_for_grasps, CameraIntrinsics,
    DepthImage, GripperPose, ImageGrasp, PoseConfig,
};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// ROS camera_info YAML of the camera whose pixels the grasps are in (calibration file or
    /// `rostopic echo` / `ros2 topic echo` output).
    #[arg(long, value_name = "CAM.yaml")]
    pub camera_info: PathBuf,
    /// robot_from_camera, JSON or YAML: {"matrix": 4x4}, {"translation", "rotation_xyzw"},
    /// easy_handeye output, or {"robot_from_gripper", "gripper_from_camera"}.
    #[arg(long, value_name = "T.json", required_unless_present = "robot_from_gripper")]
    pub robot_from_camera: Option<PathBuf>,
    /// Eye-in-hand: the arm's pose when the image was taken (use with --gripper-from-camera).
    #[arg(long, value_name = "FILE", requires = "gripper_from_camera", conflicts_with = "robot_from_camera")]
    pub robot_from_gripper: Option<PathBuf>,
    /// Eye-in-hand: the hand-eye calibration (use with --robot-from-gripper).
    #[arg(long, value_name = "FILE", requires = "robot_from_gripper", conflicts_with = "robot_from_camera")]
    pub gripper_from_camera: Option<PathBuf>,
    /// JSON array of {"u", "v", "theta", "width_px", "depth_m"}; depth_m may be left out when
    /// --depth is given.
    #[arg(long, value_name = "GRASPS.json")]
    pub input: PathBuf,
    /// Depth image aligned to the camera: float32 TIFF in metres, or uint16 PNG/TIFF with --depth-scale.
    #[arg(long, value_name = "FILE")]
    pub depth: Option<PathBuf>,
    /// Metres per depth unit (0.001 for RealSense millimetres); required for integer depth images.
    #[arg(long, value_name = "S", requires = "depth")]
    pub depth_scale: Option<f64>,
    /// Side of the window whose median valid depth is the grasp's depth.
    #[arg(long, default_value_t = 5)]
    pub depth_window_px: usize,
    /// What depth values measure: z along the optical axis, or range along the pixel's ray (Cornell d.tiff).
    #[arg(long, value_enum, default_value_t = DepthKindArg::Z)]
    pub depth_kind: DepthKindArg,
    /// Distance of the pre-grasp pose back along the approach axis.
    #[arg(long, default_value_t = 0.10)]
    pub pre_grasp_distance_m: f64,
    /// The camera's working range in metres, MIN,MAX: a grasp depth outside it is an error.
    #[arg(long, value_name = "MIN,MAX", value_delimiter = ',', num_args = 2)]
    pub depth_range_m: Option<Vec<f64>>,
    /// Print the grasps with their poses (same order as the input) as JSON, schema 1 of
    /// docs/formats.md (the layout of `grasp predict --json`), instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Also write that JSON to this file (atomically).
    #[arg(long, value_name = "FILE")]
    pub output: Option<PathBuf>,
}

pub fn run(args: Args) -> Result<()> {
    let camera = CameraIntrinsics::from_camera_info_yaml(&args.camera_info)?;
    let robot_from_camera =
        match (&args.robot_from_camera, &args.robot_from_gripper, &args.gripper_from_camera) {
            (Some(t), _, _) => load_robot_from_camera(t)?,
            (None, Some(a), Some(b)) => load_robot_from_camera_eye_in_hand(a, b)?,
            _ => {
                anyhow::bail!("give --robot-from-camera, or --robot-from-gripper with --gripper-from-camera")
            }
        };
    let grasps = read_grasps(&args.input)?;
    let depth = args.depth.as_deref().map(|p| DepthImage::load(p, args.depth_scale)).transpose()?;
    let cfg = PoseConfig {
        pre_grasp_distance_m: args.pre_grasp_distance_m,
        depth_window_px: args.depth_window_px,
        depth_kind: args.depth_kind.kind(),
        depth_range_m: args.depth_range_m.as_deref().map(|r| [r[0], r[1]]),
    };
    let poses = poses_for_grasps(&grasps, depth.as_ref(), &camera, &robot_from_camera, &cfg)
        .with_context(|| format!("{}", args.input.display()))?;
    let shown = |p: &Option<PathBuf>| p.as_ref().map(|p| p.display().to_string());
    let sources = PoseSources {
        camera_info: args.camera_info.display().to_string(),
        robot_from_camera: shown(&args.robot_from_camera),
        robot_from_gripper: shown(&args.robot_from_gripper),
        gripper_from_camera: shown(&args.gripper_from_camera),
        depth: shown(&args.depth),
    };
    let json = serde_json::to_string_pretty(&PoseReport::new(sources, &grasps, &poses))?;
    if let Some(out) = &args.output {
        grasp_core::atomic::write_bytes(out, json.as_bytes())
            .with_context(|| format!("{}: cannot write", out.display()))?;
    }
    let mut stdout = std::io::stdout().lock();
    let printed =
        if args.json { writeln!(stdout, "{json}") } else { write_table(&mut stdout, &grasps, &poses) };
    match printed.and_then(|_| stdout.flush()) {
        // `grasp pose ... | head` closes the pipe early; that is not a failure.
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => other.context("writing to stdout"),
    }
}

fn read_grasps(path: &Path) -> Result<Vec<ImageGrasp>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("{}: cannot read", path.display()))?;
    serde_json::from_str(&text).with_context(|| {
        format!(
            "{}: expected a JSON array of {{\"u\", \"v\", \"theta\", \"width_px\", \"depth_m\"}} (depth_m optional)",
            path.display()
        )
    })
}

fn write_table(out: &mut impl Write, grasps: &[ImageGrasp], poses: &[GripperPose]) -> std::io::Result<()> {
    writeln!(
        out,
        "{:>3} {:>8} {:>8} {:>7} {:>8} {:>8}  {:>27}  {:>35}",
        "#",
        "u_px",
        "v_px",
        "theta",
        "depth_m",
        "width_m",
        "center_in_robot (m)",
        "orientation_in_robot [x y z w]"
    )?;
    for (i, (g, p)) in grasps.iter().zip(poses).enumerate() {
        let [x, y, z] = p.center_in_robot;
        let [qx, qy, qz, qw] = p.orientation_in_robot;
        writeln!(
            out,
            "{i:>3} {:>8.1} {:>8.1} {:>7.3} {:>8.4} {:>8.4}  {x:>8.4} {y:>8.4} {z:>9.4}  {qx:>8.4} {qy:>8.4} {qz:>8.4} {qw:>8.4}",
            g.u, g.v, g.theta, p.depth_m, p.width_m
        )?;
    }
    Ok(())
}
