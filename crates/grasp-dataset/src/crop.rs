//! Square crops of a sample (images, mask and rectangles carried by one map, so they agree).
use crate::affine::Affine;
use crate::{warp, Sample};
use grasp_core::{GraspRect, Point};
use ndarray::{Array2, Array3};

/// Where the crop window sits.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum CropMode {
    /// The centre of the image; never looks at labels. The test-time default.
    #[default]
    ImageCentre,
    /// Centred on the object: the data set's mask if it has one, else the pixels above the table
    /// surface (a robust quadric of inverse depth, opened; [`crate::object_mask_from_depth`]).
    /// Never looks at labels.
    ObjectFromDepth,
    /// The anchors' crop (GR-ConvNet, GG-CNN): centred on the mean of the ground-truth corners.
    /// It looks at the labels, so test scores with it are optimistic.
    LabelCentred,
}

impl std::str::FromStr for CropMode {
    type Err = crate::DatasetError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().replace('_', "-").as_str() {
            "image-centre" | "image-center" | "centre" | "center" => Ok(Self::ImageCentre),
            "object" | "object-from-depth" | "depth" => Ok(Self::ObjectFromDepth),
            "label" | "label-centred" | "label-centered" => Ok(Self::LabelCentred),
            _ => Err(crate::DatasetError::InvalidArgument(format!(
                "unknown crop mode {s:?}: expected image-centre, object-from-depth or label-centred"
            ))),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CropConfig {
    /// Output side S in pixels (`size` in sidecars written before stop 14).
    #[serde(alias = "size")]
    pub size_px: usize,
    pub mode: CropMode,
    /// Side of the square window in original pixels, resampled to `size_px`. `None`: `size_px` (1:1,
    /// the Cornell anchors). Jacquard's anchors resize the whole 1024 px image: see
    /// [`CropConfig::for_format`].
    pub window_px: Option<f64>,
    /// The same window's side in metres on the table, where the training camera is known (the
    /// synthetic scenes: `window_px` x table distance / focal length). Checkpoints record it, so a
    /// net can be used at its training scale through another camera ([`CropConfig::focal_px`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub window_m: Option<f64>,
    /// Test time, with `window_m`: the camera's focal length in pixels. Each image's window is
    /// then `window_m * focal_px / depth_m` ([`CropConfig::window_for`]) instead of `window_px`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub focal_px: Option<f64>,
}

impl Default for CropConfig {
    fn default() -> Self {
        Self { size_px: 224, mode: CropMode::ImageCentre, window_px: None, window_m: None, focal_px: None }
    }
}

/// Largest crop side accepted (pixels): twice a whole Jacquard image, far above any real use; a typo
/// such as `--crop-size 100000` would otherwise ask for tens of gigabytes.
pub const MAX_CROP_SIZE_PX: usize = 2048;

impl CropConfig {
    /// Refuses sizes that cannot be meant: a side of 0 or above [`MAX_CROP_SIZE_PX`], a window
    /// that is not a positive number of pixels (at most 16 times the largest crop).
    pub fn validate(&self) -> Result<(), crate::DatasetError> {
        if self.size_px == 0 || self.size_px > MAX_CROP_SIZE_PX {
            return Err(crate::DatasetError::InvalidArgument(format!(
                "crop size {} px is out of range: expected 1 to {MAX_CROP_SIZE_PX}",
                self.size_px
            )));
        }
        let max = 16.0 * MAX_CROP_SIZE_PX as f64;
        for (value, what, unit, max) in [
            (self.window_px, "crop window", "px", max),
            (self.window_m, "crop window", "m", MAX_WINDOW_M),
            (self.focal_px, "focal length", "px", MAX_FOCAL_PX),
        ] {
            if let Some(v) = value.filter(|v| !(v.is_finite() && *v > 0.0 && *v <= max)) {
                return Err(crate::DatasetError::InvalidArgument(format!(
                    "{what} {v} {unit} is out of range: expected a number in (0, {max}]"
                )));
            }
        }
        if self.focal_px.is_some() && self.window_m.is_none() {
            return Err(crate::DatasetError::InvalidArgument(
                "a window from the focal length needs the window's side in metres (window_m)".into(),
            ));
        }
        Ok(())
    }

    /// The anchors' window for each data set at output size `size`: Cornell 1:1, Jacquard the
    /// whole 1024 px image.
    pub fn for_format(format: crate::DatasetFormat, size: usize) -> Self {
        let window_px = match format {
            crate::DatasetFormat::Cornell => None,
            crate::DatasetFormat::Jacquard => Some(1024.0),
        };
        Self { size_px: size, window_px, ..Self::default() }
    }

    pub fn window(&self) -> f64 {
        self.window_px.unwrap_or(self.size_px as f64)
    }

    /// The window of an image with `depth` (metres): with `focal_px` and `window_m`,
    /// `window_m * focal_px / d` where `d` is the median valid depth of the image's central square
    /// (half the shorter side; mostly the table the objects stand on), kept between 8 px and twice
    /// the image's longer side; otherwise (or with no valid depth there) [`CropConfig::window`].
    pub fn window_for(&self, depth: &Array2<f32>) -> f64 {
        let (Some(f), Some(m)) = (self.focal_px, self.window_m) else {
            return self.window();
        };
        match centre_depth_m(depth) {
            Some(d) => (m * f / d).clamp(8.0, 2.0 * depth.nrows().max(depth.ncols()) as f64),
            None => self.window(),
        }
    }
}

/// Widest metric window accepted (metres): far above a table top; catches millimetres typed as
/// metres.
pub const MAX_WINDOW_M: f64 = 100.0;
/// Longest focal length accepted (pixels).
pub const MAX_FOCAL_PX: f64 = 1e6;

/// Median of the finite, positive depths in the central square of `depth` whose side is half
/// the shorter image side; `None` when there are none.
pub fn centre_depth_m(depth: &Array2<f32>) -> Option<f64> {
    let (rows, cols) = depth.dim();
    let side = (rows.min(cols) / 2).max(1);
    let (r0, c0) = ((rows - side.min(rows)) / 2, (cols - side.min(cols)) / 2);
    let mut v: Vec<f32> = depth
        .slice(ndarray::s![r0..(r0 + side).min(rows), c0..(c0 + side).min(cols)])
        .iter()
        .copied()
        .filter(|d| d.is_finite() && *d > 0.0)
        .collect();
    if v.is_empty() {
        return None;
    }
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, f32::total_cmp);
    Some(f64::from(*m))
}

/// The map between crop pixels and original pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CropTransform {
    pub size: usize,
    /// Crop pixel -> original pixel.
    pub orig_from_crop: Affine,
    /// Original pixel -> crop pixel.
    pub crop_from_orig: Affine,
}

impl CropTransform {
    pub fn new(size: usize, orig_from_crop: Affine) -> Self {
        Self { size, orig_from_crop, crop_from_orig: orig_from_crop.inverse() }
    }

    pub fn to_original(&self, p: Point) -> Point {
        self.orig_from_crop.apply(p)
    }

    pub fn to_crop(&self, p: Point) -> Point {
        self.crop_from_orig.apply(p)
    }

    pub fn rect_to_original(&self, r: &GraspRect) -> GraspRect {
        self.orig_from_crop.apply_rect(r)
    }

    pub fn rect_to_crop(&self, r: &GraspRect) -> GraspRect {
        self.crop_from_orig.apply_rect(r)
    }

    /// Original pixels per crop pixel.
    pub fn scale(&self) -> f64 {
        self.orig_from_crop.scale_factor()
    }

    pub fn contains(&self, crop_point: Point) -> bool {
        let lim = self.size as f64 - 0.5;
        (-0.5..lim).contains(&crop_point.x) && (-0.5..lim).contains(&crop_point.y)
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct CroppedSample {
    /// `(S, S, 3)`.
    pub rgb: Array3<u8>,
    /// `(S, S)`, metres.
    pub depth: Array2<f32>,
    /// `(S, S)` object mask (the sample's [`Sample::object_mask`] carried along).
    pub mask: Array2<bool>,
    /// Rectangles in crop pixels whose centre lies inside the crop.
    pub positives: Vec<GraspRect>,
    pub negatives: Vec<GraspRect>,
    pub transform: CropTransform,
    pub id: String,
}

/// Window centre for `mode` (original pixels), before clamping.
pub(crate) fn raw_centre(sample: &Sample, mode: CropMode, mask: &Array2<bool>) -> Point {
    let image_centre = Point::new((sample.cols() as f64 - 1.0) / 2.0, (sample.rows() as f64 - 1.0) / 2.0);
    match mode {
        CropMode::ImageCentre => image_centre,
        CropMode::ObjectFromDepth => crate::mask::object_centre(mask).unwrap_or(image_centre),
        CropMode::LabelCentred => {
            let pts: Vec<Point> = sample.positives.iter().flat_map(|r| r.corners()).collect();
            if pts.is_empty() {
                image_centre
            } else {
                let n = pts.len() as f64;
                Point::new(pts.iter().map(|p| p.x).sum::<f64>() / n, pts.iter().map(|p| p.y).sum::<f64>() / n)
            }
        }
    }
}

/// Keeps a window of side `window` around `c` inside an image of `len` pixels along one axis
/// when it fits (as the anchors do), else centres it on the image.
pub(crate) fn clamp_axis(c: f64, window: f64, len: usize) -> f64 {
    let (lo, hi) = (window / 2.0 - 0.5, len as f64 - 0.5 - window / 2.0);
    if lo <= hi {
        c.clamp(lo, hi)
    } else {
        (len as f64 - 1.0) / 2.0
    }
}

/// The crop->original map for a window of side `window` centred at `centre`, turned by `angle`,
/// optionally mirrored left-right in the crop.
pub(crate) fn window_map(size: usize, window: f64, centre: Point, angle: f64, hflip: bool) -> Affine {
    let half = (size as f64 - 1.0) / 2.0;
    let s = window / size as f64;
    let flip = Affine::scale(if hflip { -1.0 } else { 1.0 }, 1.0);
    Affine::translation(centre.x, centre.y)
        .then_after(&Affine::rotation(-angle))
        .then_after(&Affine::scale(s, s))
        .then_after(&flip)
        .then_after(&Affine::translation(-half, -half))
}

/// Builds the cropped sample for a given crop->original map.
pub(crate) fn apply_crop(
    sample: &Sample,
    mask: &Array2<bool>,
    size: usize,
    orig_from_crop: Affine,
) -> CroppedSample {
    let transform = CropTransform::new(size, orig_from_crop);
    let (rgb, depth, mask) = warp::warp(sample, mask, &orig_from_crop, size);
    let carry = |rects: &[GraspRect]| -> Vec<GraspRect> {
        rects.iter().map(|r| transform.rect_to_crop(r)).filter(|r| transform.contains(r.center())).collect()
    };
    CroppedSample {
        rgb,
        depth,
        mask,
        positives: carry(&sample.positives),
        negatives: carry(&sample.negatives),
        transform,
        id: sample.id.clone(),
    }
}

/// The test-time crop: a square window (no rotation, no flip) placed by `cfg.mode`, resampled to
/// `cfg.size`. Only [`CropMode::LabelCentred`] looks at the labels. At 1:1 the window starts on
/// a whole pixel, so the crop copies pixels exactly.
pub fn test_crop(sample: &Sample, cfg: &CropConfig) -> CroppedSample {
    test_crop_with_mask(sample, &sample.object_mask(), cfg)
}

/// [`test_crop`] with the object mask already computed (the loader caches it).
pub fn test_crop_with_mask(sample: &Sample, mask: &Array2<bool>, cfg: &CropConfig) -> CroppedSample {
    let window = cfg.window_for(&sample.depth);
    let c = raw_centre(sample, cfg.mode, mask);
    let mut cx = clamp_axis(c.x, window, sample.cols());
    let mut cy = clamp_axis(c.y, window, sample.rows());
    if (window - cfg.size_px as f64).abs() < 1e-9 {
        let half = (cfg.size_px as f64 - 1.0) / 2.0;
        cx = (cx - half).round() + half;
        cy = (cy - half).round() + half;
    }
    apply_crop(sample, mask, cfg.size_px, window_map(cfg.size_px, window, Point::new(cx, cy), 0.0, false))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sidecars_of_either_name_for_the_side_read_the_same() {
        let old = r#"{"size":112,"mode":"ImageCentre","window_px":224.0}"#;
        let cfg: CropConfig = serde_json::from_str(old).unwrap();
        assert_eq!(cfg, CropConfig { size_px: 112, window_px: Some(224.0), ..CropConfig::default() });
        let written = serde_json::to_string(&cfg).unwrap();
        assert!(written.contains("\"size_px\":112"), "{written}");
        assert_eq!(serde_json::from_str::<CropConfig>(&written).unwrap(), cfg);
    }

    /// A camera twice as far sees the table at half the scale, so the metric window is half as
    /// many pixels; holes are ignored, the window is bounded, and without a focal length (or
    /// with no valid depth) the pixel window stands.
    #[test]
    fn the_metric_window_follows_the_depth_at_the_image_centre() {
        let cfg = CropConfig {
            size_px: 112,
            window_px: Some(224.0),
            window_m: Some(0.45),
            ..CropConfig::default()
        };
        let mut near = Array2::<f32>::from_elem((480, 640), 0.6);
        assert_eq!(cfg.window_for(&near), 224.0, "no focal length: the pixel window");
        let metric = CropConfig { focal_px: Some(560.0), ..cfg };
        assert!((metric.window_for(&near) - 420.0).abs() < 1e-3, "{}", metric.window_for(&near));
        near.slice_mut(ndarray::s![200..260, 300..340]).fill(0.0);
        near[(240, 320)] = f32::NAN;
        assert!((metric.window_for(&near) - 420.0).abs() < 1e-3, "holes are not depths");
        let far = Array2::<f32>::from_elem((480, 640), 1.2);
        assert!((metric.window_for(&far) - 210.0).abs() < 1e-3);
        assert_eq!(metric.window_for(&Array2::<f32>::from_elem((480, 640), 1e-4)), 1280.0);
        assert_eq!(metric.window_for(&Array2::<f32>::zeros((480, 640))), 224.0);
        assert_eq!(centre_depth_m(&Array2::<f32>::from_elem((1, 1), 0.7)), Some(f64::from(0.7f32)));
    }

    #[test]
    fn metric_settings_that_cannot_be_meant_are_refused() {
        let ok = CropConfig { window_m: Some(0.45), focal_px: Some(585.0), ..CropConfig::default() };
        ok.validate().unwrap();
        for (cfg, want) in [
            (CropConfig { window_m: Some(-0.4), ..ok }, "crop window -0.4 m"),
            (CropConfig { window_m: Some(450.0), ..ok }, "crop window 450 m"),
            (CropConfig { focal_px: Some(f64::NAN), ..ok }, "focal length NaN px"),
            (CropConfig { window_m: None, ..ok }, "needs the window's side in metres"),
        ] {
            let e = cfg.validate().expect_err(want).to_string();
            assert!(e.contains(want), "{e}");
        }
        let json = serde_json::to_string(&CropConfig::default()).unwrap();
        assert!(!json.contains("window_m") && !json.contains("focal_px"), "older sidecars' bytes: {json}");
    }
}
