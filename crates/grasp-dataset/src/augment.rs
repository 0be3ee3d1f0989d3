//! Training augmentation: one random similarity map (translation, zoom, rotation, flip) applied to
//! the images, the mask and the rectangles together.
use crate::crop::{apply_crop, clamp_axis, raw_centre, window_map, CropConfig, CroppedSample};
use crate::Sample;
use grasp_core::Point;
use ndarray::Array2;
use rand::Rng;
use std::f64::consts::{FRAC_PI_2, PI};

#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Rotation {
    None,
    /// A random multiple of pi/2 (GR-ConvNet's Cornell augmentation).
    QuarterTurns,
    /// Uniform in `[-max_rad, max_rad]`; `PI` for any angle.
    Any {
        max_rad: f64,
    },
}

#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AugmentConfig {
    pub rotation: Rotation,
    /// The window shrinks by a factor drawn uniformly from `[zoom_min, zoom_max]` (within
    /// `(0, 1]`): 0.5 shows the central half of the window magnified twice, as the anchors' zoom.
    pub zoom_min: f64,
    pub zoom_max: f64,
    /// The window centre moves by up to this fraction of the window side along each axis.
    pub translation_frac: f64,
    /// Probability of a left-right mirror.
    pub hflip_prob: f64,
}

impl Default for AugmentConfig {
    /// The paper's training augmentation (section V-A: "cropping, random flipping, and
    /// translation"): a left-right flip half of the time and shifts of up to 10 % of the window.
    fn default() -> Self {
        Self::paper()
    }
}

impl AugmentConfig {
    pub fn paper() -> Self {
        Self {
            rotation: Rotation::None,
            zoom_min: 1.0,
            zoom_max: 1.0,
            translation_frac: 0.1,
            hflip_prob: 0.5,
        }
    }

    /// GR-ConvNet's Cornell augmentation: a random multiple of pi/2 and zoom in [0.5, 1].
    pub fn anchors() -> Self {
        Self {
            rotation: Rotation::QuarterTurns,
            zoom_min: 0.5,
            zoom_max: 1.0,
            translation_frac: 0.0,
            hflip_prob: 0.0,
        }
    }

    /// Everything at once (for small data sets): any angle, zoom in [0.5, 1], shifts, flips.
    pub fn strong() -> Self {
        Self {
            rotation: Rotation::Any { max_rad: PI },
            zoom_min: 0.5,
            zoom_max: 1.0,
            translation_frac: 0.1,
            hflip_prob: 0.5,
        }
    }

    /// Any angle, flips and shifts, but the test-time scale kept within 15 %: for data sets that
    /// are large enough not to need zoom (synthetic scenes), where a 2x zoom range makes the net
    /// learn scales it never sees at test time.
    pub fn mild() -> Self {
        Self {
            rotation: Rotation::Any { max_rad: PI },
            zoom_min: 0.85,
            zoom_max: 1.0,
            translation_frac: 0.1,
            hflip_prob: 0.5,
        }
    }

    /// The named settings: `paper`, `anchors`, `strong`, `mild` or `none`.
    pub const NAMES: [&'static str; 5] = ["paper", "anchors", "strong", "mild", "none"];

    /// The settings called `name` (one of [`Self::NAMES`]).
    pub fn named(name: &str) -> Option<Self> {
        match name.to_ascii_lowercase().as_str() {
            "paper" => Some(Self::paper()),
            "anchors" => Some(Self::anchors()),
            "strong" => Some(Self::strong()),
            "mild" => Some(Self::mild()),
            "none" => Some(Self::none()),
            _ => None,
        }
    }

    pub fn none() -> Self {
        Self {
            rotation: Rotation::None,
            zoom_min: 1.0,
            zoom_max: 1.0,
            translation_frac: 0.0,
            hflip_prob: 0.0,
        }
    }
}

/// A random crop of `crop.size_px` around the centre that `crop.mode` picks.
pub fn augmented_crop(
    sample: &Sample,
    crop: &CropConfig,
    aug: &AugmentConfig,
    rng: &mut impl Rng,
) -> CroppedSample {
    let mask = sample.object_mask();
    augmented_crop_with_mask(sample, &mask, crop, aug, rng)
}

/// [`augmented_crop`] with the object mask already computed (the loader caches it).
pub fn augmented_crop_with_mask(
    sample: &Sample,
    mask: &Array2<bool>,
    crop: &CropConfig,
    aug: &AugmentConfig,
    rng: &mut impl Rng,
) -> CroppedSample {
    let (zmin, zmax) = (aug.zoom_min.clamp(1e-3, 1.0), aug.zoom_max.clamp(1e-3, 1.0));
    let zoom = if zmax > zmin { rng.random_range(zmin..=zmax) } else { zmin.min(zmax) };
    let window = crop.window() * zoom;
    let t = aug.translation_frac.max(0.0) * crop.window();
    let (dx, dy) = if t > 0.0 { (rng.random_range(-t..=t), rng.random_range(-t..=t)) } else { (0.0, 0.0) };
    let angle = match aug.rotation {
        Rotation::None => 0.0,
        Rotation::QuarterTurns => f64::from(rng.random_range(0..4u8)) * FRAC_PI_2,
        Rotation::Any { max_rad } if max_rad > 0.0 => rng.random_range(-max_rad..=max_rad),
        Rotation::Any { .. } => 0.0,
    };
    let hflip = aug.hflip_prob > 0.0 && rng.random_bool(aug.hflip_prob.min(1.0));
    let c = raw_centre(sample, crop.mode, mask);
    let centre =
        Point::new(clamp_axis(c.x + dx, window, sample.cols()), clamp_axis(c.y + dy, window, sample.rows()));
    apply_crop(sample, mask, crop.size_px, window_map(crop.size_px, window, centre, angle, hflip))
}
