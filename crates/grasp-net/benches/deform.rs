//! `deform_conv2d` (the fused kernel, and the tensor-op form) against `conv2d` of the same shape,
//! forward and forward+backward, at the paper net's shapes (128 channels, 3x3): one criterion
//! group per shape and pass, so the sides appear together. The machine is shared: compare the
//! sides of one group only, and prefer `examples/deform_vs_conv.rs` (the three interleaved pass by
//! pass, as ratios) for figures.
//!
//! `cargo bench -p grasp-net --bench deform`
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use grasp_net::deform::{deform_conv2d_sampled, ConvGeometry, Sampler};
use tch::{Device, Kind, Tensor};

/// Inference at 224 (batch 1, S/4 = 56); training at 224 (batch 1 and 4) and 112 (batch 8).
const SHAPES: [(i64, i64, bool); 4] = [(1, 56, false), (1, 56, true), (8, 28, true), (4, 56, true)];

fn deform_vs_conv(c: &mut Criterion) {
    tch::set_num_threads(2);
    let opts = (Kind::Float, Device::Cpu);
    let g = ConvGeometry::square(1, 1, 1);
    for (n, s, train) in SHAPES {
        let x = grasp_net::layers::to_channels_last(&Tensor::randn([n, 128, s, s], opts))
            .set_requires_grad(train);
        let offset = (Tensor::randn([n, 18, s, s], opts) * 0.5).set_requires_grad(train);
        let w = (Tensor::randn([128, 128, 3, 3], opts) * 0.03).set_requires_grad(train);
        let b = Tensor::zeros([128], opts).set_requires_grad(train);
        // Forward only runs without grad, as inference does; forward+backward as a training step.
        let pass = |y: Tensor| {
            if train {
                y.sum(Kind::Float).backward();
            }
        };
        let guard = (!train).then(tch::no_grad_guard);
        let name = if train { "forward+backward" } else { "forward" };
        let mut group = c.benchmark_group(format!("[{n}, 128, {s}, {s}] {name}"));
        group.sample_size(10).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(3));
        // The fused kernel (the default on the CPU) and the tensor-op form it replaced.
        for (name, sampler) in
            [("deform_conv2d", Sampler::Auto), ("deform_conv2d tensor ops", Sampler::TensorOps)]
        {
            group.bench_function(name, |bench| {
                bench.iter(|| {
                    pass(deform_conv2d_sampled(&x, &offset, &w, Some(&b), None, &g, sampler).unwrap())
                })
            });
        }
        group.bench_function("conv2d", |bench| {
            bench.iter(|| pass(x.conv2d(&w, Some(&b), [1, 1], [1, 1], [1, 1], 1)))
        });
        group.finish();
        drop(guard);
    }
}

criterion_group!(benches, deform_vs_conv);
criterion_main!(benches);
