//! What every grasp network returns, and the trait training and evaluation code use.
use tch::Tensor;

use crate::config::NetConfig;

/// Maps at one output scale, `[N, ., H, W]` with H = W = the scale's size. Heads are linear (no
/// sigmoid or tanh): see the crate docs.
pub struct ScaleOutput {
    /// `[N, 1, H, W]` grasp quality (labels in [0, 1]).
    pub quality: Tensor,
    /// `[N, K, H, W]` angle-class scores (paper net; labels in [0, 1]).
    pub angle: Option<Tensor>,
    /// `[N, 1, H, W]` cos(2 theta) (GR-ConvNet; labels in [-1, 1]).
    pub cos2: Option<Tensor>,
    /// `[N, 1, H, W]` sin(2 theta) (GR-ConvNet; labels in [-1, 1]).
    pub sin2: Option<Tensor>,
    /// `[N, 1, H, W]` opening width / width_max (labels in [0, 1]).
    pub width: Tensor,
}

impl ScaleOutput {
    /// The same maps with `f` applied to each (device or kind changes, detaching).
    pub fn map(&self, f: impl Fn(&Tensor) -> Tensor) -> ScaleOutput {
        ScaleOutput {
            quality: f(&self.quality),
            angle: self.angle.as_ref().map(&f),
            cos2: self.cos2.as_ref().map(&f),
            sin2: self.sin2.as_ref().map(&f),
            width: f(&self.width),
        }
    }

    /// The maps in a fixed order: quality, angle, cos2, sin2, width (absent ones `None`).
    pub fn maps(&self) -> [Option<&Tensor>; 5] {
        [Some(&self.quality), self.angle.as_ref(), self.cos2.as_ref(), self.sin2.as_ref(), Some(&self.width)]
    }

    /// Spatial size `[H, W]`.
    pub fn size(&self) -> [i64; 2] {
        let s = self.quality.size();
        [s[2], s[3]]
    }
}

/// All output scales: index 0 is the full input size S, then S/2, then S/4 (only index 0 for a
/// single-scale net and for GR-ConvNet).
pub struct NetOutput {
    pub scales: Vec<ScaleOutput>,
}

impl NetOutput {
    /// The full-size maps.
    pub fn full(&self) -> &ScaleOutput {
        &self.scales[0]
    }
}

/// A grasp network. `forward_t` takes `[N, C, S, S]` (S a multiple of 4); `train` selects batch
/// statistics for batch norm (and updates its running statistics).
pub trait GraspModel: Send {
    fn forward_t(&self, x: &Tensor, train: bool) -> NetOutput;
    fn config(&self) -> &NetConfig;
}
