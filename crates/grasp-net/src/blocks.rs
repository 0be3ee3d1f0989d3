//! Residual block, the paper's GFAB and LFEB, and the output head.
use tch::{nn, nn::Module, Tensor};

use crate::config::AngleHead;
use crate::deform::{ConvGeometry, DeformConfig, DeformConv2d};
use crate::layers::{convert_linear, linear, BatchNorm2d, Conv2d, ConvBn, ConvOp, Converter, WeightInit};
use crate::merged::{forward_stacked, MergedMaps};
use crate::model::ScaleOutput;

/// GR-ConvNet's residual block: `x + bn2(conv2(relu(bn1(conv1(x)))))`, 3x3 convs, no ReLU after
/// the sum (the official `grconvnet3.py`). Variables `conv1`, `bn1`, `conv2`, `bn2`; when
/// `deform` is given, `conv2` is a deformable conv with that configuration.
pub struct ResBlock {
    pub conv1: ConvBn,
    pub conv2: ConvBn,
}

impl ResBlock {
    pub fn new(p: &nn::Path, c: i64, bias: bool, init: WeightInit, deform: Option<DeformConfig>) -> Self {
        let same = ConvGeometry::square(1, 1, 1);
        let conv1 = ConvBn::plain(&(p / "conv1"), &(p / "bn1"), c, c, 3, same, bias, init);
        let conv2 = match deform {
            Some(cfg) => ConvBn {
                op: ConvOp::Deform(DeformConv2d::new(
                    &(p / "conv2"),
                    c,
                    c,
                    3,
                    DeformConfig { bias, ..cfg },
                    init,
                )),
                bn: Some(BatchNorm2d::new(&(p / "bn2"), c)),
            },
            None => ConvBn::plain(&(p / "conv2"), &(p / "bn2"), c, c, 3, same, bias, init),
        };
        Self { conv1, conv2 }
    }

    pub fn forward_t(&self, x: &Tensor, train: bool) -> Tensor {
        let y = self.conv1.forward_t(x, train).relu_();
        self.conv2.forward_t(&y, train) + x
    }

    pub fn macs(&self, hw: [i64; 2]) -> i64 {
        let (mid, a) = self.conv1.macs(hw);
        a + self.conv2.macs(mid).1
    }

    pub(crate) fn convert(&self, cv: &Converter) -> Self {
        Self { conv1: self.conv1.convert(cv), conv2: self.conv2.convert(cv) }
    }
}

/// Global feature aggregation block (eq. 13). Branch A: 3x3 conv, ReLU, global average pool,
/// FC (C -> C/4), ReLU, FC (C/4 -> C), sigmoid: channel weights alpha. Branch B: 1x1 conv, ReLU:
/// F_local. Output: 1x1 conv + ReLU of `alpha * F_local`. The C/4 bottleneck is our choice (the
/// paper gives none; squeeze-excitation nets use 4 to 16). Variables `attn`, `fc1`, `fc2`,
/// `local`, `out`.
pub struct Gfab {
    pub attn: Conv2d,
    pub fc1: nn::Linear,
    pub fc2: nn::Linear,
    pub local: Conv2d,
    pub out: Conv2d,
}

impl Gfab {
    pub fn new(p: &nn::Path, c: i64) -> Self {
        let k = WeightInit::Kaiming;
        Self {
            attn: Conv2d::new(&(p / "attn"), c, c, 3, ConvGeometry::square(1, 1, 1), true, k),
            fc1: linear(&(p / "fc1"), c, c / 4),
            fc2: linear(&(p / "fc2"), c / 4, c),
            local: Conv2d::new(&(p / "local"), c, c, 1, ConvGeometry::default(), true, k),
            out: Conv2d::new(&(p / "out"), c, c, 1, ConvGeometry::default(), true, k),
        }
    }

    pub fn forward(&self, x: &Tensor) -> Tensor {
        let size = x.size();
        let pooled = self.attn.forward(x).relu_().mean_dim([2i64, 3].as_slice(), false, None);
        let alpha =
            self.fc2.forward(&self.fc1.forward(&pooled).relu_()).sigmoid().view([size[0], size[1], 1, 1]);
        let local = self.local.forward(x).relu_();
        self.out.forward(&(local * alpha)).relu_()
    }

    pub fn macs(&self, hw: [i64; 2]) -> i64 {
        let fc = |l: &nn::Linear| l.ws.size().iter().product::<i64>();
        self.attn.macs(hw).1 + fc(&self.fc1) + fc(&self.fc2) + self.local.macs(hw).1 + self.out.macs(hw).1
    }

    pub(crate) fn convert(&self, cv: &Converter) -> Self {
        Self {
            attn: self.attn.convert(cv),
            fc1: convert_linear(&self.fc1, cv),
            fc2: convert_linear(&self.fc2, cv),
            local: self.local.convert(cv),
            out: self.out.convert(cv),
        }
    }
}

/// Dense layers in a [`Lfeb`].
pub const LFEB_LAYERS: i64 = 3;

/// Local feature enhancement block (eq. 14): a dense block of [`LFEB_LAYERS`] 3x3 conv + ReLU
/// layers with growth C/2, each seeing the concatenation of the block input and all earlier
/// outputs, then a 1x1 conv + ReLU from `C + 3 * C/2` back to C channels (the paper gives neither
/// depth nor growth: these are our choices). Variables `dense1..dense3`, `fuse`.
pub struct Lfeb {
    pub dense: Vec<Conv2d>,
    pub fuse: Conv2d,
}

impl Lfeb {
    pub fn new(p: &nn::Path, c: i64) -> Self {
        let growth = c / 2;
        let k = WeightInit::Kaiming;
        let dense = (0..LFEB_LAYERS)
            .map(|i| {
                let cin = c + i * growth;
                Conv2d::new(
                    &(p / format!("dense{}", i + 1)),
                    cin,
                    growth,
                    3,
                    ConvGeometry::square(1, 1, 1),
                    true,
                    k,
                )
            })
            .collect();
        let fuse =
            Conv2d::new(&(p / "fuse"), c + LFEB_LAYERS * growth, c, 1, ConvGeometry::default(), true, k);
        Self { dense, fuse }
    }

    pub fn forward(&self, x: &Tensor) -> Tensor {
        let mut features = vec![x.shallow_clone()];
        for conv in &self.dense {
            // cat copies even a single tensor: the first layer reads the block input itself.
            let input = if features.len() == 1 { x.shallow_clone() } else { Tensor::cat(&features, 1) };
            features.push(conv.forward(&input).relu_());
        }
        self.fuse.forward(&Tensor::cat(&features, 1)).relu_()
    }

    pub fn macs(&self, hw: [i64; 2]) -> i64 {
        self.dense.iter().map(|c| c.macs(hw).1).sum::<i64>() + self.fuse.macs(hw).1
    }

    pub(crate) fn convert(&self, cv: &Converter) -> Self {
        Self { dense: self.dense.iter().map(|c| c.convert(cv)).collect(), fuse: self.fuse.convert(cv) }
    }
}

/// The angle output of a head: K class maps, or a cos(2 theta) and a sin(2 theta) map.
pub enum AngleOut {
    Classes(Conv2d),
    CosSin(Conv2d, Conv2d),
}

impl AngleOut {
    /// Convs of `kernel` x `kernel` from `c` channels; variables `angle` (K maps) or `cos`, `sin`
    /// under `names`.
    pub fn new(
        p: &nn::Path,
        names: [&str; 3],
        c: i64,
        kernel: i64,
        head: AngleHead,
        bins: i64,
        init: WeightInit,
    ) -> Self {
        let conv =
            |name: &str, cout| Conv2d::new(&(p / name), c, cout, kernel, ConvGeometry::default(), true, init);
        match head {
            AngleHead::Classes => AngleOut::Classes(conv(names[0], bins)),
            AngleHead::CosSin => AngleOut::CosSin(conv(names[1], 1), conv(names[2], 1)),
        }
    }

    /// Fills the angle fields of `out`.
    pub fn forward(&self, x: &Tensor, out: &mut ScaleOutput) {
        match self {
            AngleOut::Classes(a) => out.angle = Some(a.forward(x)),
            AngleOut::CosSin(c, s) => {
                out.cos2 = Some(c.forward(x));
                out.sin2 = Some(s.forward(x));
            }
        }
    }

    pub fn macs(&self, hw: [i64; 2]) -> i64 {
        match self {
            AngleOut::Classes(a) => a.macs(hw).1,
            AngleOut::CosSin(c, s) => c.macs(hw).1 + s.macs(hw).1,
        }
    }

    pub(crate) fn convert(&self, cv: &Converter) -> Self {
        match self {
            AngleOut::Classes(a) => AngleOut::Classes(a.convert(cv)),
            AngleOut::CosSin(c, s) => AngleOut::CosSin(c.convert(cv), s.convert(cv)),
        }
    }
}

/// Output head of the paper net: 1x1 convs, `quality` (1), the angle ([`AngleOut`]: `angle` (K)
/// or `cos`, `sin`), `width` (1).
pub struct Head {
    pub quality: Conv2d,
    pub angle: AngleOut,
    pub width: Conv2d,
    /// The three as one conv, in inference copies.
    merged: Option<MergedMaps>,
}

impl Head {
    pub fn new(p: &nn::Path, c: i64, angle: AngleHead, angle_bins: i64) -> Self {
        let k = WeightInit::Kaiming;
        let one = |name: &str, cout| Conv2d::new(&(p / name), c, cout, 1, ConvGeometry::default(), true, k);
        Self {
            quality: one("quality", 1),
            angle: AngleOut::new(p, ["angle", "cos", "sin"], c, 1, angle, angle_bins, k),
            width: one("width", 1),
            merged: None,
        }
    }

    pub fn forward(&self, x: &Tensor) -> ScaleOutput {
        match &self.merged {
            Some(m) => m.forward(x),
            None => forward_stacked(&self.quality, &self.angle, &self.width, x),
        }
    }

    pub fn macs(&self, hw: [i64; 2]) -> i64 {
        self.quality.macs(hw).1 + self.angle.macs(hw) + self.width.macs(hw).1
    }

    pub(crate) fn convert(&self, cv: &Converter) -> Self {
        Self {
            quality: self.quality.convert(cv),
            angle: self.angle.convert(cv),
            width: self.width.convert(cv),
            merged: Some(MergedMaps::new(&self.quality, &self.angle, &self.width, cv)),
        }
    }
}
