//! Deformable conv against `conv2d` of the same shape, forward and forward+backward, the two
//! sides interleaved pass by pass (ABBA: the order flips every round) so host noise hits both
//! alike. Prints one JSON line per shape: median wall ms of each side, and the median and spread
//! (min..max) of the per-pass ratio. THREADS (default 2) sets libtorch's intra-op threads; one
//! thread gives tighter spreads on a shared machine.
//!
//! `cargo run --release -p grasp-net --example deform_vs_conv -- [ROUNDS] [THREADS]`
use grasp_net::deform::{deform_conv2d, ConvGeometry};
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

fn main() {
    let rounds: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(10);
    let threads: i32 = std::env::args().nth(2).and_then(|a| a.parse().ok()).unwrap_or(2);
    tch::set_num_threads(threads);
    let opts = (Kind::Float, Device::Cpu);
    // Inference at 224 (batch 1, S/4 = 56), training at 112 (batch 8, S/4 = 28) and at 224 (batch 4).
    for (n, s, train) in [(1, 56, false), (1, 56, true), (8, 28, true), (4, 56, true)] {
        let x = grasp_net::layers::to_channels_last(&Tensor::randn([n, 128, s, s], opts))
            .set_requires_grad(train);
        let offset = (Tensor::randn([n, 18, s, s], opts) * 0.5).set_requires_grad(train);
        let w = (Tensor::randn([128, 128, 3, 3], opts) * 0.03).set_requires_grad(train);
        let b = Tensor::zeros([128], opts).set_requires_grad(train);
        let g = ConvGeometry::square(1, 1, 1);
        let mut deform = || {
            let y = deform_conv2d(&x, &offset, &w, Some(&b), None, &g).unwrap();
            if train {
                y.sum(Kind::Float).backward();
            }
        };
        let mut conv = || {
            let y = x.conv2d(&w, Some(&b), [1, 1], [1, 1], [1, 1], 1);
            if train {
                y.sum(Kind::Float).backward();
            }
        };
        let guard = (!train).then(tch::no_grad_guard);
        deform();
        conv();
        let (mut a, mut c, mut r) = (vec![], vec![], vec![]);
        for round in 0..rounds {
            let (da, dc) = if round % 2 == 0 {
                let da = time_ms(&mut deform);
                (da, time_ms(&mut conv))
            } else {
                let dc = time_ms(&mut conv);
                (time_ms(&mut deform), dc)
            };
            a.push(da);
            c.push(dc);
            r.push(da / dc);
        }
        drop(guard);
        let (lo, hi) = r.iter().fold((f64::MAX, 0f64), |(l, h), &v| (l.min(v), h.max(v)));
        println!(
            "{{\"shape\": [{n}, 128, {s}, {s}], \"pass\": \"{}\", \"deform_ms\": {:.2}, \"conv2d_ms\": {:.2}, \"ratio\": {:.2}, \"ratio_min\": {lo:.2}, \"ratio_max\": {hi:.2}}}",
            if train { "forward+backward" } else { "forward" },
            median(&mut a),
            median(&mut c),
            median(&mut r)
        );
    }
}
