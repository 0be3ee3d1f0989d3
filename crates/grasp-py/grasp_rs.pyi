"""grasp-rs from Python: the exact grasp-rectangle metric, Gaussian-guided labels, the Cornell
and Jacquard readers and robot poses (Rust, through pyo3).

Rectangles are numpy arrays of corners ``(N, 4, 2)`` holding ``[x, y]`` (x = column, y = row,
Cornell order: corner 0 -> 1 along the opening axis) or rows ``(N, 5)`` holding
``[x, y, theta, length, jaw]`` (theta in radians, counter-clockwise in the image, opening
direction ``(cos theta, -sin theta)``). Bad arguments raise ValueError; unreadable files OSError
(FileNotFoundError when missing); malformed files ValueError naming the file and line.
"""

from os import PathLike
from typing import Any, Iterator, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str

ArrayLike = npt.ArrayLike
StrPath = Union[str, "PathLike[str]"]

def iou(a: ArrayLike, b: ArrayLike) -> float:
    """Exact IoU of two rectangles ((4, 2) corners in any order, or (5,) parameters)."""

def angle_diff(a: ArrayLike, b: ArrayLike) -> float:
    """Smallest angle (radians, [0, pi/2]) between the opening axes, modulo pi."""

def iou_batch(a: ArrayLike, b: ArrayLike) -> npt.NDArray[np.float64]:
    """IoU of each pair (a[i], b[i]); a, b (N, 4, 2) or (N, 5). Returns (N,)."""

def iou_matrix(a: ArrayLike, b: ArrayLike) -> npt.NDArray[np.float64]:
    """IoU of every rectangle of a (N) with every one of b (M). Returns (N, M)."""

def angle_diff_batch(a: ArrayLike, b: ArrayLike) -> npt.NDArray[np.float64]:
    """Angle difference (radians) of each pair. Returns (N,)."""

def rects_to_corners(rects: ArrayLike) -> npt.NDArray[np.float64]:
    """(N, 5) [x, y, theta, length, jaw] -> (N, 4, 2) corners in Cornell order."""

def corners_to_rects(corners: ArrayLike) -> npt.NDArray[np.float64]:
    """(N, 4, 2) corners -> (N, 5) rows; centre = mean of the corners, length |c1 - c0|, jaw |c2 - c1|."""

class Grasp:
    """A detected grasp: rectangle in pixels and quality (higher is better)."""

    def __init__(self, x: float, y: float, theta: float, length: float, jaw: float, quality: float = 1.0) -> None: ...
    @property
    def x(self) -> float: ...
    @property
    def y(self) -> float: ...
    @property
    def theta(self) -> float:
        """Radians, canonical in [-pi/2, pi/2)."""
    @property
    def length(self) -> float:
        """Opening width in pixels."""
    @property
    def jaw(self) -> float:
        """Jaw size across the opening axis, pixels."""
    @property
    def quality(self) -> float: ...
    def corners(self) -> npt.NDArray[np.float64]:
        """(4, 2) corners [x, y] in Cornell order."""
    def rect(self) -> npt.NDArray[np.float64]:
        """(5,) [x, y, theta, length, jaw]."""

class Evaluator:
    """Image-level success over threshold sweeps, with per-image records.

    A prediction matches a ground truth when the angle difference is strictly below
    ``default_angle_deg`` and the IoU strictly above ``default_jaccard``; an image is a success
    when one of its ``top_n`` predictions matches. The Jaccard sweep is taken at the default
    angle, the angle sweep at the default Jaccard.
    """

    def __init__(
        self,
        jaccard: Optional[Sequence[float]] = None,
        angle_deg: Optional[Sequence[float]] = None,
        default_jaccard: float = 0.25,
        default_angle_deg: float = 30.0,
        top_n: int = 1,
    ) -> None: ...
    def add_image(
        self,
        image_id: str,
        predictions: Union[Sequence[Grasp], ArrayLike],
        ground_truth: ArrayLike,
        quality: Optional[ArrayLike] = None,
        mask: Optional[ArrayLike] = None,
    ) -> dict[str, Any]:
        """Scores one image (predictions best first) and returns its record."""
    @property
    def records(self) -> list[dict[str, Any]]: ...
    def summary(self) -> dict[str, Any]:
        """success_rate, jaccard_sweep, angle_sweep, false-positive counts and means."""
    def __len__(self) -> int: ...

def encode_labels(
    rects: ArrayLike,
    size: int,
    mode: str = "ggt",
    *,
    angle_bins: int = 18,
    sigma_a: float = 1.0,
    angle_cutoff_bins: int = 3,
    width_max_px: Optional[float] = None,
    region_ratio: float = 1.0 / 3.0,
    scales: int = 3,
) -> list[dict[str, npt.NDArray[np.float32]]]:
    """Training maps of the rectangles, one dict per scale (size, size/2, ...): quality (S, S),
    angle (K, S, S), width (S, S). mode: "ggt", "binary" or "gauss2d"; width_max_px defaults to
    150 * size / 300."""

def decode(
    quality: ArrayLike,
    angle: ArrayLike,
    width: ArrayLike,
    *,
    top_n: int = 1,
    threshold: float = 0.2,
    blur_sigma_px: float = 2.0,
    min_distance_px: int = 20,
    width_max_px: Optional[float] = None,
    jaw_ratio: float = 0.5,
    fixed_jaw_px: Optional[float] = None,
) -> list[Grasp]:
    """Ranked grasps from quality (H, W), angle classes (K, H, W) and width (H, W) maps."""

def decode_cos_sin(
    quality: ArrayLike,
    cos2: ArrayLike,
    sin2: ArrayLike,
    width: ArrayLike,
    *,
    top_n: int = 1,
    threshold: float = 0.2,
    blur_sigma_px: float = 2.0,
    min_distance_px: int = 20,
    width_max_px: Optional[float] = None,
    jaw_ratio: float = 0.5,
    fixed_jaw_px: Optional[float] = None,
) -> list[Grasp]:
    """Ranked grasps from GR-ConvNet-style heads (quality, cos 2theta, sin 2theta, width)."""

class Sample:
    """One RGB-D image with its rectangles (pixels of this image)."""

    @property
    def id(self) -> str: ...
    @property
    def object_id(self) -> str: ...
    @property
    def rgb(self) -> npt.NDArray[np.uint8]:
        """(rows, cols, 3)."""
    @property
    def depth(self) -> npt.NDArray[np.float32]:
        """(rows, cols), metres, holes inpainted."""
    @property
    def mask(self) -> Optional[npt.NDArray[np.bool_]]: ...
    @property
    def positives(self) -> npt.NDArray[np.float64]:
        """(N, 5) [x, y, theta, length, jaw]."""
    @property
    def negatives(self) -> npt.NDArray[np.float64]: ...
    @property
    def positive_corners(self) -> npt.NDArray[np.float64]:
        """(N, 4, 2) corners of the positives."""

class Dataset:
    """A data set folder; samples are read on access."""

    def __len__(self) -> int: ...
    def __getitem__(self, index: int) -> Sample: ...
    def __iter__(self) -> Iterator[Sample]: ...
    @property
    def ids(self) -> list[str]: ...
    @property
    def object_ids(self) -> list[str]: ...
    def find(self, sample_id: str) -> Optional[int]: ...

def read_cornell(folder: StrPath, object_map: Optional[StrPath] = None) -> Dataset: ...
def read_jacquard(folder: StrPath, depth: str = "perfect") -> Dataset: ...

class CameraInfo:
    """Intrinsics and distortion from a ROS camera_info YAML."""

    @staticmethod
    def from_yaml(path: StrPath) -> "CameraInfo": ...
    @property
    def fx(self) -> float: ...
    @property
    def fy(self) -> float: ...
    @property
    def cx(self) -> float: ...
    @property
    def cy(self) -> float: ...
    @property
    def width_px(self) -> int: ...
    @property
    def height_px(self) -> int: ...

def robot_from_camera(path: StrPath) -> npt.NDArray[np.float64]:
    """The validated (4, 4) rigid transform of a calibration file (JSON or YAML)."""

def grasp_pose(
    u: float,
    v: float,
    theta: float,
    width_px: float,
    depth_m: float,
    camera_info: Union[CameraInfo, StrPath],
    robot_from_camera: Union[ArrayLike, StrPath, None] = None,
    *,
    depth_kind: str = "z_depth",
    pre_grasp_distance_m: float = 0.10,
) -> dict[str, Any]:
    """Gripper pose of an image grasp: centre, jaws, axes and orientation in the robot frame."""
