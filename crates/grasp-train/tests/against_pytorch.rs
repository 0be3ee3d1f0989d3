//! The PyTorch side of `--against-pytorch` (`python/pytorch_bench.py`, run by the provisioned
//! PyTorch): it builds the same GR-ConvNet3 as ours, answers timed passes in both layouts for
//! inference and training, and refuses what it does not know; the interleaving and the ratios.
use grasp_net::{ModelKind, NetConfig};
use grasp_train::against_pytorch::{interleave, Pass, PassKind, PytorchSide, Ratio, Spread, PYTORCH_LAYOUTS};
use std::collections::BTreeMap;

fn our_parameters(inputs: i64) -> i64 {
    let vs = tch::nn::VarStore::new(tch::Device::Cpu);
    let _net = grasp_net::build(&vs.root(), &NetConfig::for_model(ModelKind::GrConvNet, inputs));
    grasp_net::param_count(&vs)
}

#[test]
fn the_pytorch_side_times_the_same_grconvnet_in_both_layouts() {
    for (kind, inputs) in [(PassKind::Infer, 4), (PassKind::Train, 1)] {
        let mut side = PytorchSide::start(kind, 32, 2, 1, 32, inputs).unwrap();
        assert_eq!(side.info.parameters, our_parameters(inputs), "{kind:?}");
        assert_eq!(side.info.threads, 1);
        assert!(side.info.torch.starts_with("2."), "{}", side.info.torch);
        for layout in PYTORCH_LAYOUTS {
            let ms = side.pass(layout).unwrap();
            assert!(ms.is_finite() && ms > 0.0, "{kind:?} {layout}: {ms}");
        }
        let e = side.pass("nhwc").unwrap_err().to_string();
        assert!(e.contains("PyTorch side") && e.contains("unknown layout"), "{e}");
        // It still serves after a refused request.
        assert!(side.pass("nchw").unwrap() > 0.0);
    }
}

#[test]
fn interleaving_runs_every_side_once_per_round_in_turn() {
    let order = std::cell::RefCell::new(Vec::new());
    let mut sides: Vec<Pass<'_>> = ["a", "b"]
        .into_iter()
        .map(|name| -> Pass<'_> {
            let order = &order;
            (
                name.to_string(),
                Box::new(move || {
                    order.borrow_mut().push(name);
                    Ok(if name == "a" { 2.0 } else { 4.0 } * order.borrow().len() as f64)
                }),
            )
        })
        .collect();
    let ms = interleave(&mut sides, 1, 3).unwrap();
    drop(sides);
    assert_eq!(order.into_inner(), ["a", "b", "a", "b", "a", "b", "a", "b"]);
    // Warm-up round dropped; each round's ratio pairs that round's passes.
    assert_eq!(ms["a"], [6.0, 10.0, 14.0]);
    assert_eq!(ms["b"], [16.0, 24.0, 32.0]);
    let r = Ratio::new(&ms, "a", "b", 0.5, 1.0).unwrap();
    assert!((r.spread.median - 10.0 / 24.0).abs() < 1e-12 && r.met);
    assert!((r.spread.max - 14.0 / 32.0).abs() < 1e-12);
    let scaled = Ratio::new(&ms, "a", "b", 0.5, 2.0).unwrap();
    assert!(!scaled.met, "a scaled ratio of {} is above 0.5", scaled.spread.median);
    assert!(Ratio::new(&BTreeMap::new(), "a", "b", 1.0, 1.0).is_none());
}

#[test]
fn a_spread_orders_its_samples() {
    let s = Spread::of(&[5.0, 1.0, 3.0]);
    assert_eq!((s.min, s.median, s.max), (1.0, 3.0, 5.0));
    assert!(s.p10 > s.min && s.p90 < s.max);
}
