//! Training labels: Gaussian-guided (the paper's section III-B), binary (GG-CNN) and 2-D Gaussian
//! encodings of grasp rectangles into quality, angle-class and width maps at three scales, and the
//! decoding of such maps back into ranked grasps.
