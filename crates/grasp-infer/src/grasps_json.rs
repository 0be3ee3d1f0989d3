//! The one JSON layout of grasps that `grasp predict --json`, `grasp pose --json` and `grasp
//! serve` write: schema 1, documented in `docs/formats.md` and machine-checkable with
//! `docs/grasps.schema.json` ([`JSON_SCHEMA`]). `predict` and `serve` write
//! [`crate::PredictOutput`]; `pose` writes [`PoseReport`], whose grasps carry the fields an image
//! grasp has (no quality, jaw or corners: `pose` is given none).
use robot_pose::{GripperPose, ImageGrasp};
use serde::{Deserialize, Serialize};

/// The `"schema"` field of every document. Incremented when a change would break a reader.
pub const SCHEMA_VERSION: u32 = 1;

/// `docs/grasps.schema.json` (JSON Schema 2020-12).
pub const JSON_SCHEMA: &str = include_str!("../../../docs/grasps.schema.json");

/// Where the pose inputs came from (file names as given).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseSources {
    pub camera_info: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robot_from_camera: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robot_from_gripper: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gripper_from_camera: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub depth: Option<String>,
}

/// One grasp of `grasp pose`, in the order of its input.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseGrasp {
    pub rank: usize,
    pub x: f64,
    pub y: f64,
    pub theta_rad: f64,
    pub theta_deg: f64,
    pub length_px: f64,
    pub pose: GripperPose,
}

/// The document `grasp pose --json` writes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseReport {
    pub schema: u32,
    pub command: String,
    #[serde(flatten)]
    pub sources: PoseSources,
    pub grasps: Vec<PoseGrasp>,
}

impl PoseReport {
    /// Pairs each input grasp with its pose (the two slices in the same order).
    pub fn new(sources: PoseSources, grasps: &[ImageGrasp], poses: &[GripperPose]) -> Self {
        let grasps = grasps
            .iter()
            .zip(poses)
            .enumerate()
            .map(|(i, (g, p))| PoseGrasp {
                rank: i + 1,
                x: g.u,
                y: g.v,
                theta_rad: g.theta,
                theta_deg: g.theta.to_degrees(),
                length_px: g.width_px,
                pose: *p,
            })
            .collect();
        Self { schema: SCHEMA_VERSION, command: "pose".into(), sources, grasps }
    }
}
