//! Grasp datasets: the Cornell and Jacquard loaders, the synthetic table-top scene generator (the
//! built-in default data), image-wise and object-wise splits, crops, augmentation and the network
//! input tensors. Conventions: `../shared/SPEC.md`.
