//! A deformable convolution layer: its weights plus the convs that predict offsets (and a mask).
use tch::{nn, Tensor};

use super::op::{deform_conv2d, ConvGeometry};
use crate::layers::{Conv2d, Converter, WeightInit};

/// Options of a [`DeformConv2d`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DeformConfig {
    pub geometry: ConvGeometry,
    pub offset_groups: i64,
    /// DCNv2: a per-sample modulation mask `sigmoid(mask_conv(x))`.
    pub modulated: bool,
    pub bias: bool,
}

impl Default for DeformConfig {
    fn default() -> Self {
        Self { geometry: ConvGeometry::square(1, 1, 1), offset_groups: 1, modulated: false, bias: true }
    }
}

/// Deformable convolution (DCNv1, or DCNv2 when modulated) whose offsets come from a plain conv
/// over the same input, with the same kernel, stride, padding and dilation (so one offset pair per
/// output pixel and kernel point).
///
/// The offset conv (and the mask conv) start at zero, as in DCNv1 and DCNv2: a fresh layer samples
/// the regular grid, i.e. is a plain convolution, and with a mask every sample is weighted
/// `sigmoid(0) = 0.5` (DCNv2's choice; a batch norm after the layer absorbs the factor).
///
/// Variables under the layer's path: `weight`, `bias`, `offset.weight`, `offset.bias`, and when
/// modulated `mask.weight`, `mask.bias`.
pub struct DeformConv2d {
    /// `[Cout, Cin, kh, kw]`
    pub weight: Tensor,
    pub bias: Option<Tensor>,
    pub offset: Conv2d,
    pub mask: Option<Conv2d>,
    pub geometry: ConvGeometry,
}

impl DeformConv2d {
    pub fn new(p: &nn::Path, cin: i64, cout: i64, kernel: i64, cfg: DeformConfig, init: WeightInit) -> Self {
        let main = Conv2d::new(p, cin, cout, kernel, cfg.geometry, cfg.bias, init);
        let points = cfg.offset_groups * kernel * kernel;
        let offset =
            Conv2d::new(&(p / "offset"), cin, 2 * points, kernel, cfg.geometry, true, WeightInit::Zeros);
        let mask = cfg
            .modulated
            .then(|| Conv2d::new(&(p / "mask"), cin, points, kernel, cfg.geometry, true, WeightInit::Zeros));
        Self { weight: main.weight, bias: main.bias, offset, mask, geometry: cfg.geometry }
    }

    /// The sampling offsets `[N, 2 * G * kh * kw, Ho, Wo]` this layer uses for `x`.
    pub fn offsets(&self, x: &Tensor) -> Tensor {
        self.offset.forward(x)
    }

    pub fn forward(&self, x: &Tensor) -> Tensor {
        let offset = self.offsets(x);
        let mask = self.mask.as_ref().map(|m| m.forward(x).sigmoid());
        deform_conv2d(x, &offset, &self.weight, self.bias.as_ref(), mask.as_ref(), &self.geometry)
            .expect("shapes of a DeformConv2d are consistent by construction")
    }

    /// Output size and multiply-adds: the offset (and mask) convs, the main matmul, and the
    /// bilinear sampling counted as 4 multiply-adds per sampled value.
    pub fn macs(&self, hw: [i64; 2]) -> ([i64; 2], i64) {
        let (out, offset_macs) = self.offset.macs(hw);
        let mask_macs = self.mask.as_ref().map_or(0, |m| m.macs(hw).1);
        let s = self.weight.size();
        let samples = s[1] * s[2] * s[3] * out[0] * out[1];
        (out, offset_macs + mask_macs + s[0] * samples + 4 * samples)
    }

    pub(crate) fn convert(&self, cv: &Converter) -> Self {
        let weight = cv.tensor(&self.weight);
        let bias = self.bias.as_ref().map(|b| cv.tensor(b));
        self.convert_with(cv, weight, bias)
    }

    /// A converted copy with the given main weight and bias (the offset and mask convs converted).
    pub(crate) fn convert_with(&self, cv: &Converter, weight: Tensor, bias: Option<Tensor>) -> Self {
        Self {
            // The op flattens the weight to [Cout, C * K]: keep it plain contiguous.
            weight: weight.contiguous(),
            bias,
            offset: self.offset.convert(cv),
            mask: self.mask.as_ref().map(|m| m.convert(cv)),
            geometry: self.geometry,
        }
    }
}
