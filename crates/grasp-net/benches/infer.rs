//! Inference speed of the deformable conv and of both nets (batch 1, fastest fp32 path).
//! The machine is shared: compare runs made back to back only.
use criterion::{criterion_group, criterion_main, Criterion};
use grasp_net::deform::{deform_conv2d, ConvGeometry};
use grasp_net::{build, InferenceModel, NetConfig, Precision};
use tch::{nn, Device, Kind, Tensor};

fn deform(c: &mut Criterion) {
    let opts = (Kind::Float, Device::Cpu);
    // The paper net's deformable conv: 128 channels at S/4 = 56.
    let x = Tensor::randn([1, 128, 56, 56], opts);
    let offset = Tensor::randn([1, 18, 56, 56], opts);
    let w = Tensor::randn([128, 128, 3, 3], opts) * 0.03;
    let b = Tensor::zeros([128], opts);
    let g = ConvGeometry::square(1, 1, 1);
    c.bench_function("deform_conv2d 128x56x56 forward", |bench| {
        bench.iter(|| tch::no_grad(|| deform_conv2d(&x, &offset, &w, Some(&b), None, &g).unwrap()))
    });
    c.bench_function("conv2d 128x56x56 forward (reference)", |bench| {
        bench.iter(|| tch::no_grad(|| x.conv2d(&w, Some(&b), [1, 1], [1, 1], [1, 1], 1)))
    });
    // Forward + backward (the training step's share), every input and parameter with a gradient;
    // `examples/deform_vs_conv.rs` prints the same comparison interleaved, as ratios.
    let (x, offset, w, b) = (
        x.set_requires_grad(true),
        offset.set_requires_grad(true),
        w.set_requires_grad(true),
        b.set_requires_grad(true),
    );
    c.bench_function("deform_conv2d 128x56x56 forward+backward", |bench| {
        bench.iter(|| deform_conv2d(&x, &offset, &w, Some(&b), None, &g).unwrap().sum(Kind::Float).backward())
    });
    c.bench_function("conv2d 128x56x56 forward+backward (reference)", |bench| {
        bench.iter(|| x.conv2d(&w, Some(&b), [1, 1], [1, 1], [1, 1], 1).sum(Kind::Float).backward())
    });
}

fn nets(c: &mut Criterion) {
    let mut group = c.benchmark_group("forward 224 fp32 channels-last folded");
    group.sample_size(10);
    for cfg in [NetConfig::paper(4), NetConfig::grconvnet(4)] {
        let vs = nn::VarStore::new(Device::Cpu);
        let _net = build(&vs.root(), &cfg);
        let model = InferenceModel::from_trained(&vs, &cfg, Device::Cpu, Precision::Fp32).unwrap();
        let x = Tensor::rand([1, 4, 224, 224], (Kind::Float, Device::Cpu));
        group.bench_function(cfg.model.name(), |bench| bench.iter(|| model.forward(&x)));
    }
    group.finish();
}

criterion_group!(benches, deform, nets);
criterion_main!(benches);
