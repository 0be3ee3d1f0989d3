//! `TrainConfig::set_model_and_labels`, the one home of "GR-ConvNet learns from binary labels"
//! (used by `train --model`, `reproduce` and `import-grconvnet`).
use grasp_labels::LabelMode;
use grasp_net::ModelKind;
use grasp_train::{DatasetKind, TrainConfig};

#[test]
fn grconvnet_gets_binary_labels_and_the_paper_net_keeps_the_labels_set() {
    let mut c = TrainConfig::quick(DatasetKind::Synthetic);
    c.labels = LabelMode::Gauss2d;
    c.set_model_and_labels(ModelKind::Paper);
    assert_eq!((c.net.model, c.labels), (ModelKind::Paper, LabelMode::Gauss2d));
    c.set_model_and_labels(ModelKind::GrConvNet);
    assert_eq!((c.net.model, c.labels), (ModelKind::GrConvNet, LabelMode::Binary));
    // Only the labels differ from setting the model alone.
    let mut plain = TrainConfig::quick(DatasetKind::Synthetic);
    plain.set_model(ModelKind::GrConvNet);
    plain.labels = LabelMode::Binary;
    assert_eq!(serde_json::to_string(&plain).unwrap(), serde_json::to_string(&c).unwrap());
}
