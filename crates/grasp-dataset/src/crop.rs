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
}

impl Default for CropConfig {
    fn default() -> Self {
        Self { size_px: 224, mode: CropMode::ImageCentre, window_px: None }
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
        if let Some(w) = self.window_px {
            let max = 16.0 * MAX_CROP_SIZE_PX as f64;
            if !(w.is_finite() && w > 0.0 && w <= max) {
                return Err(crate::DatasetError::InvalidArgument(format!(
                    "crop window {w} px is out of range: expected a number in (0, {max}]"
                )));
            }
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
        Self { size_px: size, mode: CropMode::ImageCentre, window_px }
    }

    pub fn window(&self) -> f64 {
        self.window_px.unwrap_or(self.size_px as f64)
    }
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
    let window = cfg.window();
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
        assert_eq!(cfg, CropConfig { size_px: 112, mode: CropMode::ImageCentre, window_px: Some(224.0) });
        let written = serde_json::to_string(&cfg).unwrap();
        assert!(written.contains("\"size_px\":112"), "{written}");
        assert_eq!(serde_json::from_str::<CropConfig>(&written).unwrap(), cfg);
    }
}
