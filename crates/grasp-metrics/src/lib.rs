//! The rectangle metric, exact: polygon IoU of grasp rectangles, angle differences modulo pi,
//! image-level success over threshold sweeps in one pass, and false-positive checks.
