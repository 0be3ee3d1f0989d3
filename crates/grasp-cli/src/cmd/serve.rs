//! `grasp serve`: ranked grasps with robot-frame poses over HTTP (library: `grasp_serve`).
use super::predict::DepthKindArg;
use anyhow::{Context, Result};
use grasp_infer::DeviceKind;
use grasp_net::Precision;
use grasp_serve::{GraspService, ServeConfig};
use std::io::Write;
use std::net::{IpAddr, SocketAddr};
use std::path::PathBuf;
use std::sync::Arc;

const ENDPOINTS: &str = "\
Endpoints:
  POST /grasps[?top_n=N]  multipart/form-data with files `rgb` (PNG) and `depth` (aligned to rgb:
                          float32 TIFF in metres, or 16-bit PNG / integer TIFF in millimetres,
                          as `grasp predict` reads them); answers the JSON of `grasp predict --json`
                          (schema 1, docs/formats.md) with \"command\": \"serve\"
  GET  /health            {\"status\": \"ok\", \"schema\": 1, \"checkpoint\": ...}
Example:
  curl -F rgb=@pcd0100r.png -F depth=@pcd0100d.tiff http://127.0.0.1:8080/grasps";

/// The model and calibration a server holds (shared by `serve` and `bench-serve`).
#[derive(clap::Args, Debug)]
pub struct ServiceArgs {
    /// Checkpoint: its .safetensors or .json sidecar, or a run or import folder.
    #[arg(long, value_name = "DIR")]
    pub checkpoint: PathBuf,
    /// ROS camera_info YAML of the camera the images come from.
    #[arg(long, value_name = "CAM.yaml")]
    pub camera_info: PathBuf,
    /// robot_from_camera transform (JSON or YAML, see `grasp pose`).
    #[arg(long, value_name = "T.json")]
    pub robot_from_camera: PathBuf,
    /// Grasps per answer unless a request asks with ?top_n=N.
    #[arg(long, default_value_t = 5, value_parser = super::at_least_one)]
    pub top_n: usize,
    /// What the depth values measure: z along the optical axis, or range along the ray (Cornell d.tiff).
    #[arg(long, value_enum, default_value_t = DepthKindArg::Z)]
    pub depth_kind: DepthKindArg,
    #[arg(long, default_value = "fp32")]
    pub precision: Precision,
    #[arg(long, default_value = "cpu")]
    pub device: DeviceKind,
    /// libtorch threads (default: libtorch's choice).
    #[arg(long)]
    pub threads: Option<usize>,
    #[command(flatten)]
    pub window: super::WindowArgs,
}

impl ServiceArgs {
    pub fn load(&self) -> Result<Arc<GraspService>> {
        if let Some(t) = self.threads {
            tch::set_num_threads(t.max(1) as i32);
        }
        let cfg = ServeConfig {
            // The pose settings of `grasp predict` with a calibration.
            pose: grasp_infer::predict::pose_config(self.depth_kind.kind()),
            top_n: self.top_n.max(1),
            device: self.device.device()?,
            precision: self.precision,
            window: self.window.choice(grasp_infer::WindowChoice::ForCamera)?,
            ..ServeConfig::new(
                self.checkpoint.clone(),
                self.camera_info.clone(),
                self.robot_from_camera.clone(),
            )
        };
        let service =
            GraspService::load(cfg).with_context(|| format!("loading {}", self.checkpoint.display()))?;
        Ok(Arc::new(service))
    }
}

#[derive(clap::Args, Debug)]
#[command(after_long_help = ENDPOINTS)]
pub struct Args {
    #[command(flatten)]
    pub service: ServiceArgs,
    /// Address to listen on: loopback by default; 0.0.0.0 exposes the server to the network.
    #[arg(long, default_value = "127.0.0.1")]
    pub host: IpAddr,
    /// Port (0: any free port; the line printed at start says which).
    #[arg(long, default_value_t = 8080)]
    pub port: u16,
}

pub fn run(a: Args) -> Result<()> {
    let service = a.service.load()?;
    let server = grasp_serve::start(service, SocketAddr::new(a.host, a.port), grasp_serve::MAX_UPLOAD_BYTES)?;
    // One line a script or a test can wait for; the port is the bound one (also for --port 0).
    println!("listening on http://{}", server.addr());
    std::io::stdout().flush()?;
    server.join()?;
    Ok(())
}
