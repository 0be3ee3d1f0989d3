//! The paper's grasp network on libtorch (`tch`): deformable convolution (its sampling a fused C++
//! kernel on the CPU, tensor ops on CUDA), GFAB and LFEB fusion blocks, multi-scale heads and
//! loss, and the GR-ConvNet baseline.
//!
//! # Using it
//! ```no_run
//! use grasp_net::{build, multi_scale_loss, InferenceModel, LossConfig, NetConfig, Precision};
//! use tch::{nn, Device, Kind, Tensor};
//!
//! let vs = nn::VarStore::new(Device::Cpu);
//! let cfg = NetConfig::paper(4);
//! let net = build(&vs.root(), &cfg);
//! let out = net.forward_t(&Tensor::zeros([2, 4, 224, 224], (Kind::Float, Device::Cpu)), true);
//! assert_eq!(out.scales.len(), 3); // 224, 112, 56
//! // ... train with multi_scale_loss(&out, &targets, &LossConfig::default()) ...
//! let fast = InferenceModel::from_trained(&vs, &cfg, Device::Cpu, Precision::Fp32).unwrap();
//! ```
//!
//! # Decisions the paper leaves open
//! - **Heads are linear** (1x1 convs, no sigmoid/tanh), for quality, angle classes, width, and
//!   GR-ConvNet's cos/sin: as GG-CNN and GR-ConvNet do. Labels are in [0, 1] (cos/sin in
//!   [-1, 1]) and the smooth-L1 loss pulls the outputs there; a decoder should clamp.
//! - **Residual blocks** are GR-ConvNet's (`x + bn(conv(relu(bn(conv(x)))))`, no ReLU after the
//!   sum); in the paper net the convs followed by BN have no bias.
//! - **Deformable conv** (`res5.conv2`): DCNv1 by default; its offset conv (and the DCNv2 mask
//!   conv) start at zero, so a fresh net samples the regular grid. With `modulated` the mask is
//!   `sigmoid(mask_conv(x))`, 0.5 everywhere at the start as in DCNv2 (the BN after it absorbs
//!   the factor).
//! - **GFAB** bottleneck C/4; **LFEB** 3 dense 3x3 layers of growth C/2 (see [`blocks`]).
//! - **Transposed convs** between stages: 4x4, stride 2, padding 1 (exactly x2), then BN + ReLU.
//! - **Ablations**: without GLFF a stage has no fusion module (the identity: the stage's input
//!   features go straight to its head);
//!   without deformable conv `res5.conv2` is a plain 3x3 conv; single scale keeps only the S head
//!   (stages 1 and 2 still run, without heads).
//! - **Angle output** ([`AngleHead`]): the paper's K class maps, or cos 2θ / sin 2θ maps as
//!   GR-ConvNet's, for either net (`NetConfig::angle_head_override`). The cos/sin maps are not
//!   the paper's; on a CPU budget they are what makes the paper net learn the angle
//!   (`docs/training.md`), so the quick preset of `grasp-train` uses them.
//! - **Tail** (`NetConfig::tail`, off by default): GR-ConvNet's full-size 9x9 conv before the
//!   paper net's full-size head; measured, it did not help (kept as an option).
//! - **Loss**: each term a mean (not a sum) over pixels; see [`multi_scale_loss`].
//! - **Multiply-adds** are counted analytically from the built layers: see [`mult_adds`].
//!
//! # Checkpoint keys
//! Every variable lives under a named `nn::Path` (`stem.conv.weight`, `res5.conv2.offset.weight`,
//! `stage1.gfab.fc1.weight`, `stage3.head.angle.bias` (`stage3.head.cos.bias` with cos/sin
//! maps), `up1.bn.running_mean`, ...); stage 1 is the coarsest (S/4). GR-ConvNet uses the
//! official PyTorch names (`conv1.weight`, `bn1.running_var`, `res1.conv1.weight`,
//! `pos_output.weight`, ...).
//!
//! # Inference
//! [`InferenceModel`] folds every BN into its conv, stores weights and activations channels-last
//! and can run in bf16; its fp32 outputs equal the training graph's in eval mode within 1e-4.

pub mod alloc;
pub mod bench;
pub mod blocks;
mod config;
pub mod deform;
mod error;
mod fastconv;
pub mod fftconv;
mod grconvnet;
mod inference;
pub mod layers;
mod loss;
mod merged;
mod model;
mod net;
mod paper;
pub mod peak;
mod precision;
pub mod profile;
mod scoped;
pub mod winograd;

pub use config::{AngleHead, ModelKind, NetConfig};
pub use error::NetError;
pub use inference::{
    check_device, device_name, parse_device, parse_device_name, InferenceModel, InferenceOptions, Layout,
    Precision,
};
pub use loss::{multi_scale_loss, LossConfig, LossParts, ScaleTargets, ScaleWeights};
pub use model::{GraspModel, NetOutput, ScaleOutput};
pub use net::{build, mult_adds, param_count, try_build, try_mult_adds};
pub use paper::RES_BLOCKS;
pub use precision::{cpu_bf16_flags, PrecisionChoice, PrecisionDecision};
