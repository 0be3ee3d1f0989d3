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

/// A scale's convs in map order (quality, the angle's, width), and whether the angle is classes.
fn parts<'a>(quality: &'a Conv2d, angle: &'a AngleOut, width: &'a Conv2d) -> (Vec<&'a Conv2d>, bool) {
    match angle {
        AngleOut::Classes(a) => (vec![quality, a, width], true),
        AngleOut::CosSin(c, s) => (vec![quality, c, s, width], false),
    }
}

/// The convs' weights stacked along the output channels, and their biases (zeros where one has
/// none), as `take` hands each tensor over.
fn stacked(convs: &[&Conv2d], take: impl Fn(&Tensor) -> Tensor) -> (Tensor, Tensor) {
    let weight = Tensor::cat(&convs.iter().map(|c| take(&c.weight)).collect::<Vec<_>>(), 0);
    let bias = convs
        .iter()
        .map(|c| match &c.bias {
            Some(b) => take(b),
            None => c.weight.new_zeros([c.weight.size()[0]], (c.weight.kind(), c.weight.device())),
        })
        .collect::<Vec<_>>();
    (weight, Tensor::cat(&bias, 0))
}

/// The maps of one merged conv's output `y`, each NCHW-contiguous.
fn split(y: &Tensor, sizes: &[i64], classes: bool) -> ScaleOutput {
    let mut maps = y.split_with_sizes(sizes, 1).into_iter().map(|t| t.contiguous());
    let mut next = || maps.next().expect("one map per size");
    let quality = next();
    let (angle, cos2, sin2) =
        if classes { (Some(next()), None, None) } else { (None, Some(next()), Some(next())) };
    ScaleOutput { quality, angle, cos2, sin2, width: next() }
}

impl MergedMaps {
    /// From the training copy's convs (same kernel and geometry), converted by `cv`.
    pub fn new(quality: &Conv2d, angle: &AngleOut, width: &Conv2d, cv: &Converter) -> Self {
        let (convs, classes) = parts(quality, angle, width);
        let (weight, bias) = stacked(&convs, Tensor::detach);
        let conv = Conv2d::converted(cv.tensor(&weight), Some(cv.tensor(&bias)), quality.geometry, cv);
        Self { conv, sizes: convs.iter().map(|c| c.weight.size()[0]).collect(), classes }
    }

    /// The maps, each NCHW-contiguous.
    pub fn forward(&self, x: &Tensor) -> ScaleOutput {
        split(&self.conv.forward(x), &self.sizes, self.classes)
    }
}

/// The training graph's form of the same merge: the convs' own weights stacked on every forward
/// (autograd takes each one's gradient back through the cat), one conv over the features, the
/// maps split. Each output channel is its own dot product, so the maps are the separate convs';
/// in a training step the paper net's three heads at 224 px cost one pass over the features and
/// its gradient instead of three (`grasp bench-train --profile`: docs/speed.md).
pub(crate) fn forward_stacked(quality: &Conv2d, angle: &AngleOut, width: &Conv2d, x: &Tensor) -> ScaleOutput {
    let (convs, classes) = parts(quality, angle, width);
    let (weight, bias) = stacked(&convs, Tensor::shallow_clone);
    let g = &quality.geometry;
    let y = x.conv2d(&weight, Some(&bias), g.stride, g.padding, g.dilation, 1);
    split(&y, &convs.iter().map(|c| c.weight.size()[0]).collect::<Vec<_>>(), classes)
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

    /// The maps of the three (or four) convs run one by one: what both merged forms must equal.
    fn separate(quality: &Conv2d, angle: &AngleOut, width: &Conv2d, x: &Tensor) -> ScaleOutput {
        let mut out = ScaleOutput {
            quality: quality.forward(x),
            angle: None,
            cos2: None,
            sin2: None,
            width: width.forward(x),
        };
        angle.forward(x, &mut out);
        out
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
            let want = separate(&quality, &angle, &width, &x);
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

    /// The training form gives the separate convs' maps and the same gradients for every weight
    /// and bias, both angle heads.
    #[test]
    fn stacked_training_form_has_the_separate_gradients() {
        tch::manual_seed(5);
        for head in [AngleHead::CosSin, AngleHead::Classes] {
            let vs = nn::VarStore::new(Device::Cpu);
            let p = vs.root();
            let conv = |name: &str| {
                Conv2d::new(&(&p / name), 6, 1, 2, ConvGeometry::default(), true, WeightInit::Xavier)
            };
            let (quality, width) = (conv("q"), conv("w"));
            let angle = AngleOut::new(&p, ["a", "c", "s"], 6, 2, head, 5, WeightInit::Xavier);
            let x = Tensor::randn([2, 6, 9, 10], (Kind::Float, Device::Cpu));
            let loss = |o: &ScaleOutput| {
                let maps: Vec<&Tensor> = o.maps().into_iter().flatten().collect();
                maps.iter()
                    .enumerate()
                    .map(|(i, m)| m.square().sum(Kind::Float) * (i + 1) as f64)
                    .sum::<Tensor>()
            };
            let grads = |o: &ScaleOutput| -> Vec<Tensor> {
                let vars = vs.trainable_variables();
                Tensor::run_backward(&[loss(o)], &vars, false, false)
            };
            let want = separate(&quality, &angle, &width, &x);
            let got = forward_stacked(&quality, &angle, &width, &x);
            for (g, w) in got.maps().into_iter().zip(want.maps()) {
                assert_eq!(g.is_some(), w.is_some(), "{head:?}: the same maps");
                if let (Some(g), Some(w)) = (g, w) {
                    assert!(f64::try_from((g - w).abs().max()).unwrap() < 1e-5, "{head:?}: maps");
                }
            }
            let (gg, gw) = (grads(&got), grads(&want));
            assert_eq!(gg.len(), if head == AngleHead::CosSin { 8 } else { 6 });
            for (a, b) in gg.iter().zip(&gw) {
                assert_eq!(a.size(), b.size());
                let err = f64::try_from((a - b).abs().max()).unwrap();
                assert!(err < 1e-4, "{head:?}: gradient off by {err}");
            }
        }
    }
}
