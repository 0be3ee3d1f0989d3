//! The multi-scale smooth-L1 loss (eq. 15-17).
use tch::{Kind, Reduction, Tensor};

use crate::model::{NetOutput, ScaleOutput};

/// Labels at one scale, the same shapes as that scale's [`ScaleOutput`]: `angle` for the paper
/// net, `cos2` and `sin2` for GR-ConvNet.
pub struct ScaleTargets {
    pub quality: Tensor,
    pub angle: Option<Tensor>,
    pub cos2: Option<Tensor>,
    pub sin2: Option<Tensor>,
    pub width: Tensor,
}

#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LossConfig {
    /// Smooth-L1 threshold: `0.5 x^2 / beta` below `beta`, `|x| - 0.5 beta` above (PyTorch's
    /// `smooth_l1_loss`; the paper's sigma is `1 / sqrt(beta)`). 0 gives plain L1.
    pub beta: f64,
    /// Weight of the pixels inside a grasp region (quality target > 0) relative to the others, in
    /// all three terms, each term then a weighted mean. 1 is the paper's plain mean. Why more:
    /// grasp regions cover a few percent of the image, so with the plain mean the angle and width
    /// terms mostly teach "zero off the object", which the decoder never reads (it reads them
    /// at the quality peaks only), and learning the regions themselves is slow.
    #[serde(default = "one")]
    pub positive_weight: f64,
    /// Factor on the angle term (1 = the paper's equal weights). The angle term is a mean over
    /// K = 18 class channels, so each channel's error counts 1/18 of a quality error; the shared
    /// layers then learn where grasps are long before they learn how to turn the gripper.
    #[serde(default = "one")]
    pub angle_weight: f64,
    /// The angle classes as a classification (the paper net): soft-target cross entropy of the
    /// K logits against the normalised Gaussian label vector, over the pixels inside grasp
    /// regions only, instead of smooth L1 on every pixel and channel. The decoder's arg-max and
    /// parabola refinement read logits as they read label values (the log of a Gaussian is a
    /// parabola), so inference is unchanged.
    #[serde(default)]
    pub angle_ce: bool,
    /// How the scales' losses are combined (multi-scale nets only). Absent from a configuration
    /// file when it is the default, so the fingerprints of runs made before it existed hold.
    #[serde(default, skip_serializing_if = "ScaleWeights::is_equal")]
    pub scale_weights: ScaleWeights,
}

/// The weight of each output scale in the total loss, normalised to sum to 1.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ScaleWeights {
    /// Every scale alike: the mean of the per-scale means (eq. 17 with each `L^s` a mean), so
    /// the full-size output, the only one decoded, gets 1/3 of the loss.
    #[default]
    Equal,
    /// Each scale by its pixel count, 16 : 4 : 1 for S, S/2, S/4: eq. 15 as the paper writes
    /// it (a sum over the pixels of the scale) averaged by eq. 17, up to a constant factor.
    Pixels,
}

impl ScaleWeights {
    fn is_equal(&self) -> bool {
        *self == Self::Equal
    }
}

/// The name [`FromStr`](std::str::FromStr) takes back: `equal`, `pixels`.
impl std::fmt::Display for ScaleWeights {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Equal => "equal",
            Self::Pixels => "pixels",
        })
    }
}

impl std::str::FromStr for ScaleWeights {
    type Err = crate::NetError;
    fn from_str(s: &str) -> Result<Self, crate::NetError> {
        match s.to_ascii_lowercase().as_str() {
            "equal" => Ok(Self::Equal),
            "pixels" => Ok(Self::Pixels),
            _ => Err(crate::NetError::UnknownName {
                what: "scale weighting",
                got: s.into(),
                expected: "equal, pixels",
            }),
        }
    }
}

fn one() -> f64 {
    1.0
}

impl Default for LossConfig {
    fn default() -> Self {
        Self {
            beta: 1.0,
            positive_weight: 1.0,
            angle_weight: 1.0,
            angle_ce: false,
            scale_weights: ScaleWeights::Equal,
        }
    }
}

/// The loss and its parts for logging, per scale in the order of [`NetOutput::scales`]
/// (0 = full size). For GR-ConvNet `angle` is the cos(2 theta) loss plus the sin(2 theta) loss.
pub struct LossParts {
    pub total: Tensor,
    pub quality: Vec<f64>,
    pub angle: Vec<f64>,
    pub width: Vec<f64>,
}

/// Smooth L1, the plain mean, or with `weight` (`[B, 1, H, W]`, broadcast over channels) the
/// weighted mean.
fn smooth_l1(
    pred: &Tensor,
    target: &Tensor,
    weight: Option<&Tensor>,
    beta: f64,
    what: &str,
    scale: usize,
) -> Tensor {
    assert_eq!(
        pred.size(),
        target.size(),
        "multi_scale_loss: {what} target at scale {scale} has the wrong shape"
    );
    let target = target.to_device(pred.device()).to_kind(pred.kind());
    match weight {
        None => pred.smooth_l1_loss(&target, Reduction::Mean, beta),
        Some(w) => {
            let per_pixel = pred.smooth_l1_loss(&target, Reduction::None, beta);
            let w = w.to_kind(per_pixel.kind()).expand_as(&per_pixel);
            (&per_pixel * &w).sum(per_pixel.kind()) / w.sum(per_pixel.kind())
        }
    }
}

/// `1` off the grasp regions, `positive_weight` on them; `None` when it is 1.
fn pixel_weights(quality_target: &Tensor, device: tch::Device, positive_weight: f64) -> Option<Tensor> {
    (positive_weight != 1.0).then(|| {
        let pos = quality_target.to_device(device).gt(0.0).to_kind(Kind::Float);
        pos * (positive_weight - 1.0) + 1.0
    })
}

fn value(t: &Tensor) -> f64 {
    t.detach().to_kind(Kind::Double).double_value(&[])
}

/// Per scale `L^s = SL1(quality) + SL1(angle) + SL1(width)`, each term a mean over its pixels and
/// channels as GR-ConvNet does, and `total` the mean of the `L^s` weighted by
/// `cfg.scale_weights` (eq. 17). Eq. 15 writes a sum over pixels: for one scale that only
/// rescales, but across scales it weighs each by its pixel count, which is
/// [`ScaleWeights::Pixels`]; [`ScaleWeights::Equal`] weighs them alike. Targets beyond the scales
/// present are ignored, so one set of three-scale labels serves every configuration.
///
/// # Panics
/// When fewer targets than output scales are given, a target's shape differs from its output, or
/// the target lacks the angle representation the output has.
pub fn multi_scale_loss(out: &NetOutput, targets: &[ScaleTargets], cfg: &LossConfig) -> LossParts {
    assert!(
        targets.len() >= out.scales.len(),
        "multi_scale_loss: {} output scales but {} targets",
        out.scales.len(),
        targets.len()
    );
    let (mut quality, mut angle, mut width) = (Vec::new(), Vec::new(), Vec::new());
    let mut per_scale = Vec::new();
    for (s, (o, t)) in out.scales.iter().zip(targets).enumerate() {
        let wt = pixel_weights(&t.quality, o.quality.device(), cfg.positive_weight);
        let q = smooth_l1(&o.quality, &t.quality, wt.as_ref(), cfg.beta, "quality", s);
        let a = match (&o.angle, &t.angle) {
            (Some(logits), Some(target)) if cfg.angle_ce => soft_cross_entropy(logits, target),
            _ => angle_loss(o, t, wt.as_ref(), cfg.beta, s),
        };
        let w = smooth_l1(&o.width, &t.width, wt.as_ref(), cfg.beta, "width", s);
        quality.push(value(&q));
        angle.push(value(&a));
        width.push(value(&w));
        per_scale.push(q + &a * cfg.angle_weight + w);
    }
    let total = combine_scales(out, per_scale, cfg.scale_weights);
    LossParts { total, quality, angle, width }
}

/// `Equal`: the plain mean, summed then divided as before `scale_weights` existed, so that runs
/// made then resume bit for bit; `Pixels`: weighted by each scale's quality-map pixel count.
fn combine_scales(out: &NetOutput, per_scale: Vec<Tensor>, how: ScaleWeights) -> Tensor {
    let n = per_scale.len();
    let mut it = per_scale.into_iter();
    let first = it.next().expect("a network output has at least one scale");
    match how {
        ScaleWeights::Equal => it.fold(first, |acc, l| acc + l) / n as f64,
        ScaleWeights::Pixels => {
            let pixels: Vec<f64> =
                out.scales.iter().map(|o| o.quality.size().iter().skip(2).product::<i64>() as f64).collect();
            let sum: f64 = pixels.iter().sum();
            let first = first * (pixels[0] / sum);
            it.zip(&pixels[1..]).fold(first, |acc, (l, &p)| acc + l * (p / sum))
        }
    }
}

/// Mean over the pixels with a label (`target` sums to more than 0 over the classes) of
/// `-sum_k p_k log softmax(logits)_k`, `p` the label vector normalised to sum 1.
fn soft_cross_entropy(logits: &Tensor, target: &Tensor) -> Tensor {
    let target = target.to_device(logits.device()).to_kind(Kind::Float);
    let logits = logits.to_kind(Kind::Float);
    let total = target.sum_dim_intlist([1i64].as_slice(), true, Kind::Float);
    let labelled = total.gt(0.0).to_kind(Kind::Float);
    let p = &target / total.clamp_min(1e-12);
    let per_pixel =
        -(p * logits.log_softmax(1, Kind::Float)).sum_dim_intlist([1i64].as_slice(), true, Kind::Float);
    (per_pixel * &labelled).sum(Kind::Float) / labelled.sum(Kind::Float).clamp_min(1.0)
}

fn angle_loss(o: &ScaleOutput, t: &ScaleTargets, wt: Option<&Tensor>, beta: f64, s: usize) -> Tensor {
    let need = |x: &Option<Tensor>, what: &str| -> Tensor {
        x.as_ref()
            .unwrap_or_else(|| {
                panic!("multi_scale_loss: the output has {what} maps but the targets at scale {s} do not")
            })
            .shallow_clone()
    };
    let mut terms = Vec::new();
    if let Some(a) = &o.angle {
        terms.push(smooth_l1(a, &need(&t.angle, "angle"), wt, beta, "angle", s));
    }
    if let Some(c) = &o.cos2 {
        terms.push(smooth_l1(c, &need(&t.cos2, "cos2"), wt, beta, "cos2", s));
    }
    if let Some(si) = &o.sin2 {
        terms.push(smooth_l1(si, &need(&t.sin2, "sin2"), wt, beta, "sin2", s));
    }
    let mut it = terms.into_iter();
    let first = it.next().expect("a network output has an angle representation");
    it.fold(first, |acc, x| acc + x)
}
