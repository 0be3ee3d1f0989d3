//! Deformable convolution (DCNv1 / DCNv2) from tensor ops, its layer, and the torchvision check.
pub mod fixtures;
mod layer;
mod op;
mod sample;

pub use layer::{DeformConfig, DeformConv2d};
pub use op::{deform_conv2d, ConvGeometry};
