//! A scale's output convolutions (quality, angle, width) as one, for inference copies. They read
//! the same features with the same kernel, so their weights stacked along the output channels
//! make one pass over the features instead of three or four: GR-ConvNet's four 2x2 heads at 225 px
//! took 4.9 ms as four convs and 1.1 ms as one with its split (PyTorch 2.11, channels-last, 2
//! threads, the AVX2 EPYC; the paper net's 1x1 heads at 224 px 1.9 and 0.6 ms).
use tch::Tensor;

use crate::blocks::AngleOut;
use crate::layers::{Conv2d, Converter};
use crate::model::ScaleOutput;

pub(crate) struct MergedMaps {
    conv: Conv2d,
    /// Output channels of each map in order: quality, the angle's (K classes, or cos and sin),
    /// width.
    sizes: Vec<i64>,
    classes: bool,
}

impl MergedMaps {
    /// From the training copy's convs (same kernel and geometry), converted by `cv`.
    pub fn new(quality: &Conv2d, angle: &AngleOut, width: &Conv2d, cv: &Converter) -> Self {
        let (convs, classes) = match angle {
            AngleOut::Classes(a) => (vec![quality, a, width], true),
            AngleOut::CosSin(c, s) => (vec![quality, c, s, width], false),
        };
        let weight = Tensor::cat(&convs.iter().map(|c| c.weight.detach()).collect::<Vec<_>>(), 0);
        let bias = convs
            .iter()
            .map(|c| match &c.bias {
                Some(b) => b.detach(),
                None => c.weight.new_zeros([c.weight.size()[0]], (c.weight.kind(), c.weight.device())),
            })
            .collect::<Vec<_>>();
        let bias = Tensor::cat(&bias, 0);
        let conv = Conv2d::converted(cv.tensor(&weight), Some(cv.tensor(&bias)), quality.geometry, cv);
        Self { conv, sizes: convs.iter().map(|c| c.weight.size()[0]).collect(), classes }
    }

    /// The maps, each NCHW-contiguous.
    pub fn forward(&self, x: &Tensor) -> ScaleOutput {
        let y = self.conv.forward(x);
        let mut maps = y.split_with_sizes(self.sizes.as_slice(), 1).into_iter().map(|t| t.contiguous());
        let mut next = || maps.next().expect("one map per size");
        let quality = next();
        let (angle, cos2, sin2) =
            if self.classes { (Some(next()), None, None) } else { (None, Some(next()), Some(next())) };
        ScaleOutput { quality, angle, cos2, sin2, width: next() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::AngleHead;
    use crate::deform::ConvGeometry;
    use crate::layers::WeightInit;
    use tch::{nn, Device, Kind};

    fn cv() -> Converter {
        Converter {
            device: Device::Cpu,
            kind: Kind::Float,
            channels_last: true,
            fold_bn: true,
            winograd: true,
            fft: true,
        }
    }

    /// The merged conv gives each map of the separate convs, for both angle heads and kernels.
    #[test]
    fn equals_the_separate_convs() {
        tch::manual_seed(4);
        for (head, kernel) in [(AngleHead::CosSin, 2), (AngleHead::Classes, 1)] {
            let vs = nn::VarStore::new(Device::Cpu);
            let p = vs.root();
            let conv = |name: &str, cout| {
                Conv2d::new(&(&p / name), 8, cout, kernel, ConvGeometry::default(), true, WeightInit::Xavier)
            };
            let (quality, width) = (conv("q", 1), conv("w", 1));
            let angle = AngleOut::new(&p, ["a", "c", "s"], 8, kernel, head, 6, WeightInit::Xavier);
            let x = Tensor::randn([2, 8, 13, 11], (Kind::Float, Device::Cpu));
            let mut want = ScaleOutput {
                quality: quality.forward(&x),
                angle: None,
                cos2: None,
                sin2: None,
                width: width.forward(&x),
            };
            angle.forward(&x, &mut want);
            let got = tch::no_grad(|| MergedMaps::new(&quality, &angle, &width, &cv()).forward(&x));
            for (g, w) in got.maps().into_iter().zip(want.maps()) {
                assert_eq!(g.is_some(), w.is_some(), "{head:?}: the same maps");
                if let (Some(g), Some(w)) = (g, w) {
                    assert_eq!(g.size(), w.size());
                    assert!(g.is_contiguous());
                    let err = f64::try_from((g - w).abs().max()).unwrap();
                    assert!(err < 1e-5, "{head:?}: {err}");
                }
            }
        }
    }
}
