//! Training and evaluation loops: data pipeline to tensors, optimiser and schedule, atomic
//! checkpoints with resume, evaluation with the sweeps of `grasp-metrics`, reports and plots.
