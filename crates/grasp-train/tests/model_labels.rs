//! `TrainConfig::set_model_and_labels`, the one home of "GR-ConvNet learns from binary labels"
//! (used by `train --model`, `reproduce` and `import-grconvnet`).
use grasp_labels::LabelMode;
use grasp_net::{AngleHead, ModelKind, NetConfig};
use grasp_train::{DatasetKind, TrainConfig};

#[test]
fn grconvnet_gets_binary_labels_and_the_paper_net_keeps_the_labels_set() {
    let mut c = TrainConfig::quick(DatasetKind::Synthetic);
    c.experiment.labels = LabelMode::Gauss2d;
    c.experiment.set_model_and_labels(ModelKind::Paper);
    assert_eq!((c.experiment.net.model, c.experiment.labels), (ModelKind::Paper, LabelMode::Gauss2d));
    c.experiment.set_model_and_labels(ModelKind::GrConvNet);
    assert_eq!((c.experiment.net.model, c.experiment.labels), (ModelKind::GrConvNet, LabelMode::Binary));
    // Only the labels differ from setting the model alone.
    let mut plain = TrainConfig::quick(DatasetKind::Synthetic);
    plain.experiment.set_model(ModelKind::GrConvNet);
    plain.experiment.labels = LabelMode::Binary;
    assert_eq!(serde_json::to_string(&plain).unwrap(), serde_json::to_string(&c).unwrap());
}

#[test]
fn setting_the_paper_net_keeps_its_switches_and_grconvnet_takes_none() {
    let mut c = TrainConfig::quick(DatasetKind::Synthetic);
    c.experiment.net.glff = false;
    c.experiment.net.tail = true;
    c.experiment.net.angle_head_override = Some(AngleHead::CosSin);
    let before = c.experiment.net.clone();
    c.experiment.set_model(ModelKind::GrConvNet);
    assert_eq!(
        c.experiment.net,
        NetConfig::grconvnet(4),
        "GR-ConvNet takes none of the paper net's switches"
    );
    // `--model paper` after a preset: the preset's and the flags' switches stay.
    c.experiment.net = before.clone();
    c.experiment.set_model(ModelKind::Paper);
    assert_eq!(c.experiment.net, before);
}
