//! Image grasp -> gripper pose in the robot's frame (the paper's eq. 4, `g = t_rc(t_ci(g_image))`).
use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::{CameraIntrinsics, DepthImage, PoseError};

/// A grasp in the image (SPEC.md): centre `(u, v)` = (column, row) in pixels, `theta` the
/// opening direction `(cos theta, -sin theta)` in `(x, y)` pixels, opening width in pixels, and
/// the depth at the centre when known (meaning set by [`PoseConfig::depth_kind`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ImageGrasp {
    pub u: f64,
    pub v: f64,
    pub theta: f64,
    pub width_px: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub depth_m: Option<f64>,
}

impl ImageGrasp {
    /// The grasp of a detected rectangle (its length is the opening width), depth unknown.
    pub fn from_rect(rect: &grasp_core::GraspRect) -> Self {
        ImageGrasp { u: rect.x, v: rect.y, theta: rect.theta, width_px: rect.length_px, depth_m: None }
    }
}

/// What a depth value measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DepthKind {
    /// Distance along the optical axis (the point's z): RealSense, Kinect, Jacquard, the fixture.
    #[default]
    ZDepth,
    /// Euclidean distance from the optical centre along the pixel's ray: Cornell's `d.tiff`
    /// made from the point cloud (SPEC.md).
    Range,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseConfig {
    /// How far the pre-grasp pose sits back from the centre along the approach axis.
    pub pre_grasp_distance_m: f64,
    /// Side of the square depth window around the centre (median of its valid pixels).
    pub depth_window_px: usize,
    pub depth_kind: DepthKind,
    /// The camera's working range `[min, max]` in metres (as measured, z or range): a grasp depth
    /// outside it is refused. `None`: any positive depth.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub depth_range_m: Option<[f64; 2]>,
}

impl Default for PoseConfig {
    fn default() -> Self {
        PoseConfig {
            pre_grasp_distance_m: 0.10,
            depth_window_px: 5,
            depth_kind: DepthKind::ZDepth,
            depth_range_m: None,
        }
    }
}

/// A parallel-jaw gripper pose. The gripper frame: x = closing axis (jaw a -> jaw b), z =
/// approach (along the camera ray through the centre, away from the camera), y = z x x.
/// `rotation_in_robot` is row-major (its columns are the gripper's x, y, z axes in the robot
/// frame); `orientation_in_robot` is the same rotation as a quaternion `[x, y, z, w]`, w >= 0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GripperPose {
    pub center_in_camera: [f64; 3],
    pub center_in_robot: [f64; 3],
    pub jaw_a_in_camera: [f64; 3],
    pub jaw_b_in_camera: [f64; 3],
    pub jaw_a_in_robot: [f64; 3],
    pub jaw_b_in_robot: [f64; 3],
    /// Distance between the two deprojected jaw points.
    pub width_m: f64,
    pub closing_axis_in_camera: [f64; 3],
    pub closing_axis_in_robot: [f64; 3],
    pub approach_axis_in_robot: [f64; 3],
    pub orientation_in_robot: [f64; 4],
    pub rotation_in_robot: [[f64; 3]; 3],
    pub pre_grasp_in_robot: [f64; 3],
    /// Homogeneous 4x4 (row-major) of the gripper frame at the grasp: `p_in_robot =
    /// robot_from_grasp * p_in_grasp`.
    pub robot_from_grasp: [[f64; 4]; 4],
    /// z (along the optical axis) of the centre, whatever `depth_kind` the input had.
    pub depth_m: f64,
}

impl GripperPose {
    pub fn robot_from_grasp_isometry(&self) -> Isometry3<f64> {
        let [x, y, z, w] = self.orientation_in_robot;
        let q = UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(w, x, y, z));
        Isometry3::from_parts(Vector3::from(self.center_in_robot).into(), q)
    }
}

/// The gripper pose of a grasp whose depth is known (`grasp.depth_m`). The jaw ends are the
/// pixels `centre -/+ (width_px / 2)(cos theta, -sin theta)`, undistorted and deprojected at the
/// centre's z: the jaws close on a plane facing the camera, as in the fixture (OpenCV + numpy).
pub fn grasp_pose(
    grasp: &ImageGrasp,
    camera: &CameraIntrinsics,
    robot_from_camera: &Isometry3<f64>,
    cfg: &PoseConfig,
) -> Result<GripperPose, PoseError> {
    let depth = grasp.depth_m.ok_or_else(|| {
        PoseError::InvalidGrasp("no depth_m: give it with the grasp or pass a depth image".into())
    })?;
    check_grasp(grasp, depth, camera, cfg)?;
    let z_m = match cfg.depth_kind {
        DepthKind::ZDepth => depth,
        DepthKind::Range => depth * camera.ray_through_pixel(grasp.u, grasp.v).z,
    };
    let center = camera.deproject(grasp.u, grasp.v, z_m);
    let (half_du, half_dv) =
        (0.5 * grasp.width_px * grasp.theta.cos(), -0.5 * grasp.width_px * grasp.theta.sin());
    let jaw_a = camera.deproject(grasp.u - half_du, grasp.v - half_dv, z_m);
    let jaw_b = camera.deproject(grasp.u + half_du, grasp.v + half_dv, z_m);
    let closing = jaw_b - jaw_a;
    let width_m = closing.norm();
    if !(width_m.is_finite() && width_m > 0.0) {
        return Err(PoseError::InvalidGrasp(format!("the jaws deproject to a width of {width_m} m")));
    }
    let closing_in_camera = closing / width_m;
    let approach_in_camera = center.coords.normalize();
    // Both jaws share the centre's z, so the closing axis is never along the approach ray.
    let x_axis =
        (closing_in_camera - approach_in_camera * closing_in_camera.dot(&approach_in_camera)).normalize();
    let y_axis = approach_in_camera.cross(&x_axis);
    let camera_from_grasp_rot = Matrix3::from_columns(&[x_axis, y_axis, approach_in_camera]);
    let rotation_in_robot = robot_from_camera.rotation.to_rotation_matrix().matrix() * camera_from_grasp_rot;
    let rotation = Rotation3::from_matrix_unchecked(rotation_in_robot);
    let mut q = UnitQuaternion::from_rotation_matrix(&rotation);
    if q.w < 0.0 {
        q = UnitQuaternion::new_unchecked(-q.into_inner());
    }
    let to_robot = |p: &Point3<f64>| robot_from_camera * p;
    let center_in_robot = to_robot(&center);
    let approach_in_robot = rotation_in_robot.column(2).into_owned();
    let pre_grasp = center_in_robot - approach_in_robot * cfg.pre_grasp_distance_m;
    let mut robot_from_grasp = [[0.0; 4]; 4];
    for (i, row) in robot_from_grasp.iter_mut().enumerate().take(3) {
        for (j, value) in row.iter_mut().enumerate().take(3) {
            *value = rotation_in_robot[(i, j)];
        }
        row[3] = center_in_robot[i];
    }
    robot_from_grasp[3][3] = 1.0;
    Ok(GripperPose {
        center_in_camera: arr(&center.coords),
        center_in_robot: arr(&center_in_robot.coords),
        jaw_a_in_camera: arr(&jaw_a.coords),
        jaw_b_in_camera: arr(&jaw_b.coords),
        jaw_a_in_robot: arr(&to_robot(&jaw_a).coords),
        jaw_b_in_robot: arr(&to_robot(&jaw_b).coords),
        width_m,
        closing_axis_in_camera: arr(&closing_in_camera),
        closing_axis_in_robot: arr(&(robot_from_camera.rotation * closing_in_camera)),
        approach_axis_in_robot: arr(&approach_in_robot),
        orientation_in_robot: [q.i, q.j, q.k, q.w],
        rotation_in_robot: std::array::from_fn(|i| std::array::from_fn(|j| rotation_in_robot[(i, j)])),
        pre_grasp_in_robot: arr(&pre_grasp.coords),
        robot_from_grasp,
        depth_m: z_m,
    })
}

/// Poses for a list of grasps (e.g. what `grasp predict` detected): each grasp's own `depth_m`
/// when set, else the depth image's median around its centre. The first failure is returned,
/// naming the grasp's index; [`try_poses_for_grasps`] keeps going.
pub fn poses_for_grasps(
    grasps: &[ImageGrasp],
    depth: Option<&DepthImage>,
    camera: &CameraIntrinsics,
    robot_from_camera: &Isometry3<f64>,
    cfg: &PoseConfig,
) -> Result<Vec<GripperPose>, PoseError> {
    try_poses_for_grasps(grasps, depth, camera, robot_from_camera, cfg)?.into_iter().collect()
}

/// One result per grasp, in order, so that a hole in the depth under one grasp does not drop
/// the others. The outer error is for problems common to all grasps (a depth image whose size
/// is not the camera's).
pub fn try_poses_for_grasps(
    grasps: &[ImageGrasp],
    depth: Option<&DepthImage>,
    camera: &CameraIntrinsics,
    robot_from_camera: &Isometry3<f64>,
    cfg: &PoseConfig,
) -> Result<Vec<Result<GripperPose, PoseError>>, PoseError> {
    if let Some(d) = depth {
        if (d.width_px(), d.height_px()) != (camera.width_px, camera.height_px) {
            return Err(PoseError::DepthImage {
                origin: "depth".into(),
                message: format!(
                    "the depth image is {}x{} but the camera is {}x{}: align depth to the colour camera \
                     (RealSense: align_depth) or give that camera's camera_info",
                    d.width_px(),
                    d.height_px(),
                    camera.width_px,
                    camera.height_px
                ),
            });
        }
    }
    Ok(grasps
        .iter()
        .enumerate()
        .map(|(index, g)| {
            let with_depth = match (g.depth_m, depth) {
                (Some(_), _) => Ok(*g),
                (None, Some(d)) => {
                    d.depth_at(g.u, g.v, cfg.depth_window_px).map(|z| ImageGrasp { depth_m: Some(z), ..*g })
                }
                (None, None) => {
                    Err(PoseError::InvalidGrasp("no depth_m and no depth image to read it from".into()))
                }
            };
            with_depth
                .and_then(|g| grasp_pose(&g, camera, robot_from_camera, cfg))
                .map_err(|e| PoseError::Grasp { index, source: Box::new(e) })
        })
        .collect())
}

fn check_grasp(
    g: &ImageGrasp,
    depth: f64,
    camera: &CameraIntrinsics,
    cfg: &PoseConfig,
) -> Result<(), PoseError> {
    if ![g.u, g.v, g.theta, g.width_px].iter().all(|v| v.is_finite()) {
        return Err(PoseError::InvalidGrasp(format!("non-finite value in {g:?}")));
    }
    // Pixel centres are 0..width-1; a centre beyond the outer pixel edges is not in the image
    // (u = 1e9 deprojected to a point a million metres away).
    let (w, h) = (f64::from(camera.width_px), f64::from(camera.height_px));
    if !(g.u >= -0.5 && g.u < w - 0.5 && g.v >= -0.5 && g.v < h - 0.5) {
        return Err(PoseError::OutsideImage {
            u: g.u,
            v: g.v,
            width_px: camera.width_px,
            height_px: camera.height_px,
        });
    }
    if !(cfg.pre_grasp_distance_m.is_finite() && cfg.pre_grasp_distance_m >= 0.0) {
        return Err(PoseError::InvalidGrasp(format!(
            "the pre-grasp distance must be a non-negative number of metres, found {}",
            cfg.pre_grasp_distance_m
        )));
    }
    if let Some([lo, hi]) = cfg.depth_range_m {
        if !(depth >= lo && depth <= hi) {
            return Err(PoseError::InvalidGrasp(format!(
                "depth {depth} m is outside the camera's range [{lo}, {hi}] m"
            )));
        }
    }
    if g.width_px <= 0.0 {
        return Err(PoseError::InvalidGrasp(format!("width_px must be positive, found {}", g.width_px)));
    }
    if !(depth.is_finite() && depth > 0.0) {
        return Err(PoseError::InvalidGrasp(format!("depth_m must be a positive number, found {depth}")));
    }
    Ok(())
}

fn arr(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}
