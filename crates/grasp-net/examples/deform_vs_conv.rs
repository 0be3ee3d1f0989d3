//! The deformable conv against `conv2d` of the same shape, forward and forward+backward: the
//! fused kernel (`Sampler::Auto`), the tensor-op form (`Sampler::TensorOps`) and `conv2d`,
//! interleaved pass by pass (the order rotates every round) so host noise hits every side alike.
//! Prints one JSON line per shape: median wall ms of each side, and the median and spread
//! (min..max) of the per-round ratios. THREADS (default 2) sets libtorch's intra-op threads; one
//! thread gives tighter spreads on a shared machine. KIND: f32 (default) or bf16.
//!
//! `cargo run --release -p grasp-net --example deform_vs_conv -- [ROUNDS] [THREADS] [KIND]`
use grasp_net::deform::{deform_conv2d_sampled, ConvGeometry, Sampler};
use std::time::Instant;
use tch::{Device, Kind, Tensor};

fn time_ms(f: &mut dyn FnMut()) -> f64 {
    let t = Instant::now();
    f();
    t.elapsed().as_secs_f64() * 1e3
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// `"name": {"median": .., "min": .., "max": ..}` of per-round ratios.
fn ratio_json(name: &str, mut r: Vec<f64>) -> String {
    let (lo, hi) = r.iter().fold((f64::MAX, 0f64), |(l, h), &v| (l.min(v), h.max(v)));
    format!("\"{name}\": {{\"median\": {:.3}, \"min\": {lo:.3}, \"max\": {hi:.3}}}", median(&mut r))
}

fn main() {
    let arg = |i: usize| std::env::args().nth(i);
    let rounds: usize = arg(1).and_then(|a| a.parse().ok()).unwrap_or(10);
    let threads: i32 = arg(2).and_then(|a| a.parse().ok()).unwrap_or(2);
    let kind = match arg(3).as_deref() {
        None | Some("f32") => Kind::Float,
        Some("bf16") => Kind::BFloat16,
        Some(other) => panic!("KIND must be f32 or bf16, got {other:?}"),
    };
    tch::set_num_threads(threads);
    let opts = (kind, Device::Cpu);
    // Inference at 224 (batch 1, S/4 = 56), training at 112 (batch 8, S/4 = 28) and at 224 (batch 4).
    let shapes: Vec<(i64, i64, bool)> = std::env::var("SHAPES")
        .ok()
        .map(|v| {
            v.split(";")
                .map(|t| {
                    let p: Vec<i64> = t.split(",").map(|x| x.parse().unwrap()).collect();
                    (p[0], p[1], p[2] == 1)
                })
                .collect()
        })
        .unwrap_or(vec![(1, 56, false), (1, 56, true), (8, 28, true), (4, 56, true)]);
    for (n, s, train) in shapes {
        let x = grasp_net::layers::to_channels_last(&Tensor::randn([n, 128, s, s], opts))
            .set_requires_grad(train);
        let offset = (Tensor::randn([n, 18, s, s], opts) * 0.5).set_requires_grad(train);
        let w = (Tensor::randn([128, 128, 3, 3], opts) * 0.03).set_requires_grad(train);
        let b = Tensor::zeros([128], opts).set_requires_grad(train);
        let g = ConvGeometry::square(1, 1, 1);
        let deform = |sampler: Sampler| {
            let y = deform_conv2d_sampled(&x, &offset, &w, Some(&b), None, &g, sampler).unwrap();
            if train {
                y.sum(Kind::Float).backward();
            }
        };
        let conv = || {
            let y = x.conv2d(&w, Some(&b), [1, 1], [1, 1], [1, 1], 1);
            if train {
                y.sum(Kind::Float).backward();
            }
        };
        let mut sides: [Box<dyn FnMut()>; 3] =
            [Box::new(|| deform(Sampler::Auto)), Box::new(|| deform(Sampler::TensorOps)), Box::new(conv)];
        let guard = (!train).then(tch::no_grad_guard);
        for side in &mut sides {
            side();
        }
        let mut ms = [vec![], vec![], vec![]];
        for round in 0..rounds {
            for i in 0..3 {
                let side = (round + i) % 3;
                ms[side].push(time_ms(&mut sides[side]));
            }
        }
        drop(guard);
        let per_round = |a: usize, b: usize| ms[a].iter().zip(&ms[b]).map(|(x, y)| x / y).collect::<Vec<_>>();
        let ratios = [
            ratio_json("fused_vs_conv2d", per_round(0, 2)),
            ratio_json("tensor_ops_vs_conv2d", per_round(1, 2)),
            ratio_json("fused_vs_tensor_ops", per_round(0, 1)),
        ];
        let [mut f, mut t, mut c] = ms;
        println!(
            "{{\"shape\": [{n}, 128, {s}, {s}], \"kind\": \"{kind:?}\", \"pass\": \"{}\", \"threads\": {threads}, \"rounds\": {rounds}, \"fused_ms\": {:.2}, \"tensor_ops_ms\": {:.2}, \"conv2d_ms\": {:.2}, {}}}",
            if train { "forward+backward" } else { "forward" },
            median(&mut f),
            median(&mut t),
            median(&mut c),
            ratios.join(", ")
        );
    }
}
