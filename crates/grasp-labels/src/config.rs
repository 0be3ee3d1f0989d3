//! Encoding and decoding settings, with the defaults fixed by `SPEC.md` and the paper's section
//! III-B.
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// Which grasp-quality target to render inside each grasp region.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LabelMode {
    /// This paper (eq. 6-7): a 1-D Gaussian of the distance to the central axis, 1 on the axis
    /// and 0.5 at the region's edge.
    Ggt,
    /// GG-CNN (Morrison et al.): 1 everywhere inside the region.
    Binary,
    /// Cao et al.: a 2-D Gaussian at the centre, sigma = each region side / 6, 1 at the centre.
    Gauss2d,
}

impl LabelMode {
    pub const ALL: [LabelMode; 3] = [LabelMode::Ggt, LabelMode::Binary, LabelMode::Gauss2d];

    pub fn as_str(self) -> &'static str {
        match self {
            LabelMode::Ggt => "ggt",
            LabelMode::Binary => "binary",
            LabelMode::Gauss2d => "gauss2d",
        }
    }
}

impl fmt::Display for LabelMode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown label mode {0:?}: expected one of ggt, binary, gauss2d")]
pub struct ParseLabelModeError(pub String);

impl FromStr for LabelMode {
    type Err = ParseLabelModeError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "ggt" => Ok(LabelMode::Ggt),
            "binary" => Ok(LabelMode::Binary),
            "gauss2d" => Ok(LabelMode::Gauss2d),
            _ => Err(ParseLabelModeError(s.to_string())),
        }
    }
}

/// `width_max` for an input of `size` pixels: 150 px at 300 px (GG-CNN, GR-ConvNet), scaled
/// linearly with the input size (112 px at 224).
pub fn default_width_max(size: usize) -> f64 {
    150.0 * size as f64 / 300.0
}

/// How rectangles become maps.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EncodeConfig {
    /// Side `S` of the full-scale (network input) map, pixels.
    pub size: usize,
    pub mode: LabelMode,
    /// `K` of eq. 8: angle classes over `[0, pi)`, bin `i` stands for `i * pi / K`. Default 18.
    pub angle_bins: usize,
    /// `sigma_a` of eq. 9, in bins. The paper gives none; default 1.0.
    pub sigma_a: f64,
    /// `th` of eq. 9, in bins: classes farther than this (circularly) from the labelled class are
    /// 0. Default 3 (30 degrees at K = 18).
    pub angle_cutoff_bins: usize,
    /// Length that maps to width 1, in full-scale pixels (`SPEC.md`, "Width").
    pub width_max_px: f64,
    /// Width of the grasp region along the opening axis as a fraction of the rectangle's length:
    /// the "middle 1/3" of section III-B. The region spans the full jaw.
    pub region_ratio: f64,
    /// Number of output scales: S, S/2, S/4, ... (factor 2^s for scale s). Default 3 (eq. 17).
    pub scales: usize,
}

impl EncodeConfig {
    pub fn new(size: usize, mode: LabelMode) -> Self {
        Self {
            size,
            mode,
            angle_bins: 18,
            sigma_a: 1.0,
            angle_cutoff_bins: 3,
            width_max_px: default_width_max(size),
            region_ratio: 1.0 / 3.0,
            scales: 3,
        }
    }

    /// Side of the map at scale `s` (0 = full): `ceil(size / 2^s)`, the output size of `s`
    /// stride-2 convolutions with padding 1.
    pub fn scale_size(&self, s: usize) -> usize {
        self.size.div_ceil(1 << s)
    }
}

/// How maps become grasps.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DecodeConfig {
    /// Sigma of the Gaussian blur applied to the quality map before peak finding (pixels,
    /// truncated at 4 sigma, edges replicated as skimage's `mode='nearest'`). 0 = no blur.
    pub blur_sigma_px: f64,
    /// A peak's blurred quality must be strictly greater than this. Default 0.2 (GR-ConvNet).
    /// Small gauss2d regions blur below it: a 15 x 3 px rectangle peaks near 0.1.
    pub threshold: f32,
    /// Peaks must be more than this many pixels apart (Chebyshev distance), and a peak must be the
    /// maximum of the `(2 d + 1)^2` window around it.
    pub min_distance_px: usize,
    /// At most this many grasps are returned.
    pub top_n: usize,
    /// Jaw size as a fraction of the decoded length (`SPEC.md`: length / 2).
    pub jaw_ratio: f64,
    /// A fixed jaw size in pixels, overriding `jaw_ratio`.
    pub fixed_jaw_px: Option<f64>,
    /// Length that width 1 stands for, in pixels of the decoded map.
    pub width_max_px: f64,
    /// Peaks closer than this to the image border are dropped. 0 = keep all (the default; the
    /// anchors drop `min_distance` pixels silently).
    pub exclude_border_px: usize,
    /// Number of angle classes the maps were made with.
    pub angle_bins: usize,
    /// Pixels 8-connected to a peak whose blurred quality is within this fraction of the peak's
    /// form its top; the grasp centre is the top's centroid ([`crate::peaks`]). This makes flat
    /// tops (binary labels, the constant-quality central axis of ggt) decode to their middle
    /// instead of a pixel picked by rounding noise. Default 0.05; 0 = only exactly equal values.
    pub plateau_tolerance: f32,
    /// Angles reported per peak: besides the arg-max bin, further circular local maxima of the
    /// angle vector (best first) whose value is at least `secondary_angle_ratio` of the best one.
    /// Max-combined labels can hold several good angles at one pixel. Default 1.
    pub angles_per_peak: usize,
    pub secondary_angle_ratio: f32,
}

impl DecodeConfig {
    /// Defaults for maps of an input `size` pixels wide.
    pub fn new(size: usize) -> Self {
        Self {
            blur_sigma_px: 2.0,
            threshold: 0.2,
            min_distance_px: 20,
            top_n: 1,
            jaw_ratio: 0.5,
            fixed_jaw_px: None,
            width_max_px: default_width_max(size),
            exclude_border_px: 0,
            angle_bins: 18,
            plateau_tolerance: 0.05,
            angles_per_peak: 1,
            secondary_angle_ratio: 0.5,
        }
    }

    /// Defaults matching the maps `cfg` makes at full scale (same `width_max`, `K`).
    pub fn for_encoding(cfg: &EncodeConfig) -> Self {
        Self { width_max_px: cfg.width_max_px, angle_bins: cfg.angle_bins, ..Self::new(cfg.size) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mode_parses_and_prints() {
        for m in LabelMode::ALL {
            assert_eq!(m.as_str().parse::<LabelMode>(), Ok(m));
            assert_eq!(m.to_string().to_uppercase().parse::<LabelMode>(), Ok(m));
        }
        let err = "gauss".parse::<LabelMode>().unwrap_err();
        assert!(err.to_string().contains("ggt, binary, gauss2d"));
    }

    #[test]
    fn width_max_scales_with_size() {
        assert_eq!(default_width_max(300), 150.0);
        assert_eq!(default_width_max(224), 112.0);
        assert_eq!(EncodeConfig::new(224, LabelMode::Ggt).width_max_px, 112.0);
    }

    #[test]
    fn scale_sizes_follow_strided_convs() {
        let c = EncodeConfig::new(224, LabelMode::Ggt);
        assert_eq!((c.scale_size(0), c.scale_size(1), c.scale_size(2)), (224, 112, 56));
        let odd = EncodeConfig::new(225, LabelMode::Ggt);
        assert_eq!((odd.scale_size(1), odd.scale_size(2)), (113, 57));
    }
}
