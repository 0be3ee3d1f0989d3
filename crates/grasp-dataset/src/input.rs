//! Network input tensors, normalised as the anchors (GR-ConvNet) do.
use crate::CroppedSample;
use ndarray::{s, Array3, ArrayViewMut3};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum InputMode {
    /// `[depth, r, g, b]`.
    Rgbd,
    Depth,
    Rgb,
}

impl InputMode {
    pub fn channels(self) -> usize {
        match self {
            Self::Rgbd => 4,
            Self::Depth => 1,
            Self::Rgb => 3,
        }
    }

    /// The mode that gives `channels` input channels (each count names one mode).
    pub fn from_channels(channels: usize) -> Option<Self> {
        [Self::Rgbd, Self::Depth, Self::Rgb].into_iter().find(|m| m.channels() == channels)
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Rgbd => "rgbd",
            Self::Depth => "d",
            Self::Rgb => "rgb",
        }
    }
}

impl std::fmt::Display for InputMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for InputMode {
    type Err = crate::DatasetError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "rgbd" | "rgb-d" => Ok(Self::Rgbd),
            "d" | "depth" => Ok(Self::Depth),
            "rgb" => Ok(Self::Rgb),
            _ => Err(crate::DatasetError::InvalidArgument(format!(
                "unknown input mode {s:?}: expected \"rgbd\", \"d\" or \"rgb\""
            ))),
        }
    }
}

/// `C x S x S`: depth minus its mean, clipped to [-1, 1]; RGB / 255 minus the mean of all three
/// channels; layout `[depth, r, g, b]` (D-only: `[depth]`, RGB-only: `[r, g, b]`).
pub fn to_input(c: &CroppedSample, mode: InputMode) -> Array3<f32> {
    let (rows, cols) = c.depth.dim();
    let mut out = Array3::<f32>::zeros((mode.channels(), rows, cols));
    write_input(c, mode, out.view_mut());
    out
}

/// [`to_input`] into a preallocated `C x S x S` view (a slot of a batch).
pub fn write_input(c: &CroppedSample, mode: InputMode, mut out: ArrayViewMut3<f32>) {
    let mut ch = 0;
    if matches!(mode, InputMode::Rgbd | InputMode::Depth) {
        let n = c.depth.len().max(1) as f64;
        let mean = (c.depth.iter().map(|&v| f64::from(v)).sum::<f64>() / n) as f32;
        out.slice_mut(s![0, .., ..]).zip_mut_with(&c.depth, |o, &d| *o = (d - mean).clamp(-1.0, 1.0));
        ch = 1;
    }
    if matches!(mode, InputMode::Rgbd | InputMode::Rgb) {
        let n = c.rgb.len().max(1) as f64;
        let mean = (c.rgb.iter().map(|&v| u64::from(v)).sum::<u64>() as f64 / n / 255.0) as f32;
        for k in 0..3 {
            out.slice_mut(s![ch + k, .., ..])
                .zip_mut_with(&c.rgb.slice(s![.., .., k]), |o, &v| *o = f32::from(v) / 255.0 - mean);
        }
    }
}
