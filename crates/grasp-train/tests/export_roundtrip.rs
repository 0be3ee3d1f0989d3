//! The exported TorchScript module, loaded back through libtorch, gives our network's outputs.
mod common;

use grasp_infer::export::{
    export, full_scale_stack, inference_model, output_channels, run_module, sidecar_of,
};
use grasp_infer::ModelCheckpoint;
use grasp_net::{AngleHead, ModelKind};
use grasp_train::train;
use tch::{Device, Kind, Tensor};

#[test]
fn exported_module_matches_the_network() {
    let dir = tempfile::tempdir().unwrap();
    let classes = Some(AngleHead::Classes);
    for (name, model, head) in [
        ("paper", ModelKind::Paper, None),
        ("paper-classes", ModelKind::Paper, classes),
        ("gr", ModelKind::GrConvNet, None),
    ] {
        let mut cfg = common::tiny_config(&dir.path().join(name), &dir.path().join("data"), 8, 32);
        cfg.experiment.set_model(model);
        if head.is_some() {
            cfg.experiment.net.angle_head_override = head;
        }
        cfg.experiment.schedule.epochs = 1;
        cfg.experiment.schedule.max_batches_per_epoch = Some(1);
        let out = train(&cfg).unwrap();
        let module = dir.path().join(format!("{name}.pt"));
        let info = export(&out.best_checkpoint, &module).unwrap();
        assert!(sidecar_of(&module).is_file());
        let ck = ModelCheckpoint::open(&out.best_checkpoint).unwrap();
        let ours = inference_model(&ck).unwrap();
        tch::manual_seed(3);
        // Random values, unlike the zeros it was traced with (tracing fixes the shape, not values).
        let x = Tensor::randn([1, 4, 32, 32], (Kind::Float, Device::Cpu));
        let expected = full_scale_stack(&ours.forward(&x));
        assert_eq!(info.outputs, output_channels(&ours.forward(&x)));
        let got = run_module(&module, &x).unwrap();
        assert_eq!(got.size(), expected.size(), "{name}");
        // quality, width and the angle: K = 18 classes or cos and sin.
        let channels = match cfg.experiment.net.angle_head() {
            AngleHead::Classes => 20,
            AngleHead::CosSin => 4,
        };
        assert_eq!(got.size(), [1, channels, 32, 32], "{name}");
        let diff = (&got - &expected).abs().max().double_value(&[]);
        assert!(diff < 1e-5, "{name}: differs by {diff}");
    }
}
