//! The paper's grasp network on libtorch (`tch`): deformable convolution built from tensor ops,
//! GFAB and LFEB fusion blocks, multi-scale heads and loss, and the GR-ConvNet baseline.
