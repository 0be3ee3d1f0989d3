//! Building a configured network, and counting its size and cost.
use tch::{nn, Device, Tensor};

use crate::config::{ModelKind, NetConfig};
use crate::error::NetError;
use crate::grconvnet::GrConvNet;
use crate::layers::Converter;
use crate::model::{GraspModel, NetOutput};
use crate::paper::PaperNet;

/// Either network, concrete (the inference path rebuilds it with converted weights).
pub(crate) enum Net {
    Paper(Box<PaperNet>),
    Gr(Box<GrConvNet>),
}

impl Net {
    pub fn new(p: &nn::Path, cfg: &NetConfig) -> Result<Self, NetError> {
        cfg.validate()?;
        Ok(match cfg.model {
            ModelKind::Paper => Net::Paper(Box::new(PaperNet::new(p, cfg))),
            ModelKind::GrConvNet => Net::Gr(Box::new(GrConvNet::new(p, cfg))),
        })
    }

    pub fn model(&self) -> &dyn GraspModel {
        match self {
            Net::Paper(n) => n.as_ref(),
            Net::Gr(n) => n.as_ref(),
        }
    }

    pub fn forward_t(&self, x: &Tensor, train: bool) -> NetOutput {
        self.model().forward_t(x, train)
    }

    pub fn macs(&self, size: i64) -> i64 {
        match self {
            Net::Paper(n) => n.macs(size),
            Net::Gr(n) => n.macs(size),
        }
    }

    pub fn convert(&self, cv: &Converter) -> Self {
        match self {
            Net::Paper(n) => Net::Paper(Box::new(n.convert(cv))),
            Net::Gr(n) => Net::Gr(Box::new(n.convert(cv))),
        }
    }
}

/// Builds the configured network with its variables under `p` (use `vs.root()` if the weights
/// are later to be turned into an [`crate::InferenceModel`]).
pub fn try_build(p: &nn::Path, cfg: &NetConfig) -> Result<Box<dyn GraspModel>, NetError> {
    Ok(match Net::new(p, cfg)? {
        Net::Paper(n) => n,
        Net::Gr(n) => n,
    })
}

/// [`try_build`] for a configuration known to be valid.
///
/// # Panics
/// When `cfg.validate()` fails.
pub fn build(p: &nn::Path, cfg: &NetConfig) -> Box<dyn GraspModel> {
    try_build(p, cfg).unwrap_or_else(|e| panic!("grasp_net::build: {e}"))
}

/// Number of trainable parameters (batch-norm running statistics are not parameters).
pub fn param_count(vs: &nn::VarStore) -> i64 {
    vs.trainable_variables().iter().map(Tensor::numel).sum::<usize>() as i64
}

/// Multiply-adds of one forward pass of a `size x size` image, counted analytically layer by
/// layer from the layers' own shapes: convs `Cout * Cin * kh * kw * Ho * Wo`, transposed convs
/// `Cin * Cout * kh * kw * Hin * Win`, fully connected `in * out`, the deformable conv's
/// bilinear sampling 4 per sampled value. Batch norm, activations, pooling, additions and
/// concatenations are not counted (BN folds into the conv for inference). FLOPs = 2 x this.
///
/// Builds the net on the CPU to read its shapes; errors for an invalid configuration.
pub fn try_mult_adds(cfg: &NetConfig, size: i64) -> Result<i64, NetError> {
    cfg.check_input_size(size)?;
    let vs = nn::VarStore::new(Device::Cpu);
    let net = tch::no_grad(|| Net::new(&vs.root(), cfg))?;
    Ok(net.macs(size))
}

/// [`try_mult_adds`] for a valid configuration and size.
///
/// # Panics
/// When the configuration or the size is invalid.
pub fn mult_adds(cfg: &NetConfig, size: i64) -> i64 {
    try_mult_adds(cfg, size).unwrap_or_else(|e| panic!("grasp_net::mult_adds: {e}"))
}
