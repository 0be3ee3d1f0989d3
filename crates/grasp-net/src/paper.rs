//! The paper's network (section IV, as `SPEC.md` fixes it).
//!
//! ```text
//! x [C, S, S]
//! stem   3x3 conv + BN + ReLU               -> [c, S]        (c = base_channels, 32)
//! down1  3x3 stride-2 conv + BN + ReLU      -> [2c, S/2]
//! down2  3x3 stride-2 conv + BN + ReLU      -> [4c, S/4]     (128 channels)
//! res1..res5  residual blocks; res5.conv2 deformable (offset conv starts at 0)
//! stage1 GFAB + LFEB at S/4 -> head (scale 2)   up1: 4x4 stride-2 transposed conv + BN + ReLU
//! stage2 GFAB + LFEB at S/2 -> head (scale 1)   up2: the same
//! stage3 GFAB + LFEB at S   -> head (scale 0)
//! ```
//! Convs followed by BN have no bias. Without GLFF a stage passes its features on unchanged;
//! without multi-scale only stage3 has a head.
use tch::{nn, Tensor};

use crate::blocks::{Gfab, Head, Lfeb, ResBlock};
use crate::config::NetConfig;
use crate::deform::{ConvGeometry, DeformConfig};
use crate::layers::{BatchNorm2d, Conv2d, ConvBn, ConvOp, ConvTranspose2d, Converter, WeightInit};
use crate::model::{GraspModel, NetOutput, ScaleOutput};

/// Residual blocks after the two down-sampling convs.
pub const RES_BLOCKS: usize = 5;

pub(crate) enum Fusion {
    Glff(Box<(Gfab, Lfeb)>),
    /// The ablation: the module removed, features pass unchanged to the head and the next stage.
    Identity,
}

impl Fusion {
    fn forward(&self, x: &Tensor) -> Tensor {
        match self {
            Fusion::Glff(b) => b.1.forward(&b.0.forward(x)),
            Fusion::Identity => x.shallow_clone(),
        }
    }

    fn macs(&self, hw: [i64; 2]) -> i64 {
        match self {
            Fusion::Glff(b) => b.0.macs(hw) + b.1.macs(hw),
            Fusion::Identity => 0,
        }
    }

    fn convert(&self, cv: &Converter) -> Self {
        match self {
            Fusion::Glff(b) => Fusion::Glff(Box::new((b.0.convert(cv), b.1.convert(cv)))),
            Fusion::Identity => Fusion::Identity,
        }
    }
}

pub(crate) struct Stage {
    fusion: Fusion,
    /// [`NetConfig::tail`]: a 9x9 conv before the head (last stage only).
    tail: Option<Conv2d>,
    head: Option<Head>,
}

impl Stage {
    /// The stage's features, and its maps when it has a head.
    fn forward(&self, x: &Tensor) -> (Tensor, Option<ScaleOutput>) {
        let x = self.fusion.forward(x);
        let maps = self.head.as_ref().map(|head| match &self.tail {
            Some(tail) => head.forward(&tail.forward(&x)),
            None => head.forward(&x),
        });
        (x, maps)
    }

    fn macs(&self, hw: [i64; 2]) -> i64 {
        self.fusion.macs(hw)
            + self.tail.as_ref().map_or(0, |t| t.macs(hw).1)
            + self.head.as_ref().map_or(0, |h| h.macs(hw))
    }
}

pub(crate) struct PaperNet {
    cfg: NetConfig,
    stem: ConvBn,
    down1: ConvBn,
    down2: ConvBn,
    res: Vec<ResBlock>,
    /// S/4, S/2, S.
    stages: Vec<Stage>,
    /// S/4 -> S/2, S/2 -> S.
    ups: Vec<ConvBn>,
}

impl PaperNet {
    pub fn new(p: &nn::Path, cfg: &NetConfig) -> Self {
        let c = cfg.base_channels;
        let init = WeightInit::Kaiming;
        let conv_bn = |name: &str, cin, cout, stride| {
            let q = p / name;
            ConvBn::plain(
                &(&q / "conv"),
                &(&q / "bn"),
                cin,
                cout,
                3,
                ConvGeometry::square(stride, 1, 1),
                false,
                init,
            )
        };
        let stem = conv_bn("stem", cfg.input_channels, c, 1);
        let down1 = conv_bn("down1", c, 2 * c, 2);
        let down2 = conv_bn("down2", 2 * c, 4 * c, 2);
        let deform = DeformConfig { modulated: cfg.modulated, ..Default::default() };
        let res = (1..=RES_BLOCKS)
            .map(|i| {
                let d = (i == RES_BLOCKS && cfg.deformable).then_some(deform);
                ResBlock::new(&(p / format!("res{i}")), 4 * c, false, init, d)
            })
            .collect();
        let widths = [4 * c, 2 * c, c];
        let stages = widths
            .iter()
            .enumerate()
            .map(|(i, &w)| {
                let q = p / format!("stage{}", i + 1);
                // The ablation removes the module (the paper's "without GLFF"); an extra conv in
                // its place, without normalisation or skip, trained to 0% at the quick budget.
                let fusion = if cfg.glff {
                    Fusion::Glff(Box::new((Gfab::new(&(&q / "gfab"), w), Lfeb::new(&(&q / "lfeb"), w))))
                } else {
                    Fusion::Identity
                };
                let last = i == 2;
                let tail = (last && cfg.tail)
                    .then(|| Conv2d::new(&(&q / "tail"), w, w, 9, ConvGeometry::square(1, 4, 1), true, init));
                let head = (cfg.multi_scale || last)
                    .then(|| Head::new(&(&q / "head"), w, cfg.angle_head(), cfg.angle_bins));
                Stage { fusion, tail, head }
            })
            .collect();
        let ups = (0..2)
            .map(|i| {
                let q = p / format!("up{}", i + 1);
                let (cin, cout) = (widths[i], widths[i + 1]);
                ConvBn {
                    op: ConvOp::Transposed(ConvTranspose2d::new(
                        &(&q / "conv"),
                        cin,
                        cout,
                        4,
                        2,
                        1,
                        0,
                        false,
                        init,
                    )),
                    bn: Some(BatchNorm2d::new(&(&q / "bn"), cout)),
                }
            })
            .collect();
        Self { cfg: cfg.clone(), stem, down1, down2, res, stages, ups }
    }

    pub fn macs(&self, size: i64) -> i64 {
        let mut hw = [size, size];
        let mut total = 0;
        for layer in [&self.stem, &self.down1, &self.down2] {
            let (out, m) = layer.macs(hw);
            hw = out;
            total += m;
        }
        total += self.res.iter().map(|r| r.macs(hw)).sum::<i64>();
        for (i, stage) in self.stages.iter().enumerate() {
            total += stage.macs(hw);
            if let Some(up) = self.ups.get(i) {
                let (out, m) = up.macs(hw);
                hw = out;
                total += m;
            }
        }
        total
    }

    pub(crate) fn convert(&self, cv: &Converter) -> Self {
        Self {
            cfg: self.cfg.clone(),
            stem: self.stem.convert(cv),
            down1: self.down1.convert(cv),
            down2: self.down2.convert(cv),
            res: self.res.iter().map(|r| r.convert(cv)).collect(),
            stages: self
                .stages
                .iter()
                .map(|s| Stage {
                    fusion: s.fusion.convert(cv),
                    tail: s.tail.as_ref().map(|t| t.convert(cv)),
                    head: s.head.as_ref().map(|h| h.convert(cv)),
                })
                .collect(),
            ups: self.ups.iter().map(|u| u.convert(cv)).collect(),
        }
    }
}

impl GraspModel for PaperNet {
    fn forward_t(&self, x: &Tensor, train: bool) -> NetOutput {
        // In-place ReLUs (here and in `blocks`): a conv or batch norm keeps its input for the
        // backward, not its output, so the ReLU after it may overwrite the output; one full-size
        // map fewer to allocate and write per layer. Autograd refuses at backward time if not.
        let mut x = self.stem.forward_t(x, train).relu_();
        x = self.down1.forward_t(&x, train).relu_();
        x = self.down2.forward_t(&x, train).relu_();
        for block in &self.res {
            x = block.forward_t(&x, train);
        }
        let mut scales = Vec::with_capacity(3);
        for (i, stage) in self.stages.iter().enumerate() {
            let (features, maps) = stage.forward(&x);
            x = features;
            scales.extend(maps);
            if let Some(up) = self.ups.get(i) {
                x = up.forward_t(&x, train).relu_();
            }
        }
        // Built coarse to fine; callers index 0 = full size.
        scales.reverse();
        NetOutput { scales }
    }

    fn config(&self) -> &NetConfig {
        &self.cfg
    }
}
