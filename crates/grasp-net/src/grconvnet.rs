//! GR-ConvNet3 (Kumra, Joshi, Sahin 2020), layer for layer as the official `grconvnet3.py`
//! (`GenerativeResnet`, `channel_size = 32`), with the same variable names, so an official
//! state dict maps key by key (PyTorch's `num_batches_tracked` aside).
//!
//! ```text
//! conv1 9x9 (C -> 32) + bn1 + ReLU              S
//! conv2 4x4 s2 p1 (32 -> 64) + bn2 + ReLU       S/2
//! conv3 4x4 s2 p1 (64 -> 128) + bn3 + ReLU      S/4
//! res1..res5 (128)
//! conv4 T 4x4 s2 p1 op1 (128 -> 64) + bn4 + ReLU     S/2 + 1
//! conv5 T 4x4 s2 p2 op1 (64 -> 32) + bn5 + ReLU      S + 1
//! conv6 T 9x9 s1 p4 (32 -> 32)                        S + 1
//! pos_output, cos_output, sin_output, width_output: 2x2 convs (32 -> 1)   S
//! ```
//! With [`crate::AngleHead::Classes`] (not the official net) `cos_output` and `sin_output` give way
//! to one `angle_output` of K maps. All convs have biases; weights Xavier-uniform as in the
//! official code. No dropout (the official default).
use tch::{nn, Tensor};

use crate::blocks::{AngleOut, ResBlock};
use crate::config::NetConfig;
use crate::deform::ConvGeometry;
use crate::layers::{BatchNorm2d, Conv2d, ConvBn, ConvOp, ConvTranspose2d, Converter, WeightInit};
use crate::merged::{forward_stacked, MergedMaps};
use crate::model::{GraspModel, NetOutput};

pub(crate) struct GrConvNet {
    cfg: NetConfig,
    conv1: ConvBn,
    conv2: ConvBn,
    conv3: ConvBn,
    res: Vec<ResBlock>,
    conv4: ConvBn,
    conv5: ConvBn,
    conv6: ConvTranspose2d,
    pos: Conv2d,
    angle: AngleOut,
    width: Conv2d,
    /// `pos`, `angle` and `width` as one conv, in inference copies.
    merged: Option<MergedMaps>,
}

impl GrConvNet {
    pub fn new(p: &nn::Path, cfg: &NetConfig) -> Self {
        let c = cfg.base_channels;
        let x = WeightInit::Xavier;
        let conv = |i: usize, cin, cout, k, stride, pad| {
            let g = ConvGeometry::square(stride, pad, 1);
            ConvBn::plain(&(p / format!("conv{i}")), &(p / format!("bn{i}")), cin, cout, k, g, true, x)
        };
        let up = |i: usize, cin, cout, pad| ConvBn {
            op: ConvOp::Transposed(ConvTranspose2d::new(
                &(p / format!("conv{i}")),
                cin,
                cout,
                4,
                2,
                pad,
                1,
                true,
                x,
            )),
            bn: Some(BatchNorm2d::new(&(p / format!("bn{i}")), cout)),
        };
        let head = |name: &str| Conv2d::new(&(p / name), c, 1, 2, ConvGeometry::default(), true, x);
        Self {
            cfg: cfg.clone(),
            conv1: conv(1, cfg.input_channels, c, 9, 1, 4),
            conv2: conv(2, c, 2 * c, 4, 2, 1),
            conv3: conv(3, 2 * c, 4 * c, 4, 2, 1),
            res: (1..=5).map(|i| ResBlock::new(&(p / format!("res{i}")), 4 * c, true, x, None)).collect(),
            conv4: up(4, 4 * c, 2 * c, 1),
            conv5: up(5, 2 * c, c, 2),
            conv6: ConvTranspose2d::new(&(p / "conv6"), c, c, 9, 1, 4, 0, true, x),
            pos: head("pos_output"),
            angle: AngleOut::new(
                p,
                ["angle_output", "cos_output", "sin_output"],
                c,
                2,
                cfg.angle_head(),
                cfg.angle_bins,
                x,
            ),
            width: head("width_output"),
            merged: None,
        }
    }

    pub fn macs(&self, size: i64) -> i64 {
        let mut hw = [size, size];
        let mut total = 0;
        for layer in [&self.conv1, &self.conv2, &self.conv3] {
            let (out, m) = layer.macs(hw);
            hw = out;
            total += m;
        }
        total += self.res.iter().map(|r| r.macs(hw)).sum::<i64>();
        for layer in [&self.conv4, &self.conv5] {
            let (out, m) = layer.macs(hw);
            hw = out;
            total += m;
        }
        let (out, m) = self.conv6.macs(hw);
        total + m + self.angle.macs(out) + [&self.pos, &self.width].iter().map(|h| h.macs(out).1).sum::<i64>()
    }

    pub(crate) fn convert(&self, cv: &Converter) -> Self {
        Self {
            cfg: self.cfg.clone(),
            conv1: self.conv1.convert(cv),
            conv2: self.conv2.convert(cv),
            conv3: self.conv3.convert(cv),
            res: self.res.iter().map(|r| r.convert(cv)).collect(),
            conv4: self.conv4.convert(cv),
            conv5: self.conv5.convert(cv),
            conv6: self.conv6.convert(cv),
            pos: self.pos.convert(cv),
            angle: self.angle.convert(cv),
            width: self.width.convert(cv),
            merged: Some(MergedMaps::new(&self.pos, &self.angle, &self.width, cv)),
        }
    }
}

impl GraspModel for GrConvNet {
    fn forward_t(&self, x: &Tensor, train: bool) -> NetOutput {
        let mut x = self.conv1.forward_t(x, train).relu_();
        x = self.conv2.forward_t(&x, train).relu_();
        x = self.conv3.forward_t(&x, train).relu_();
        for block in &self.res {
            x = block.forward_t(&x, train);
        }
        x = self.conv4.forward_t(&x, train).relu_();
        x = self.conv5.forward_t(&x, train).relu_();
        x = self.conv6.forward(&x);
        let scale = match &self.merged {
            Some(m) => m.forward(&x),
            None => forward_stacked(&self.pos, &self.angle, &self.width, &x),
        };
        NetOutput { scales: vec![scale] }
    }

    fn config(&self) -> &NetConfig {
        &self.cfg
    }
}
