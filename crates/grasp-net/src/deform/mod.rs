//! Deformable convolution (DCNv1 / DCNv2): the op (a fused CPU kernel for its sampling, tensor ops
//! elsewhere), its layer, and the torchvision check.
pub mod fixtures;
mod layer;
mod native;
mod op;
mod sample;

pub use layer::{DeformConfig, DeformConv2d};
pub(crate) use native::env_switch;
pub(crate) use native::tracing;
pub use native::{cpu_sampler, fused_kernel_built, with_sampler, SAMPLER_ENV};
#[cfg(grasp_native_deform)]
pub(crate) use native::{kernel_result, take_string};
pub use op::{deform_conv2d, deform_conv2d_sampled, ConvGeometry, Sampler};
