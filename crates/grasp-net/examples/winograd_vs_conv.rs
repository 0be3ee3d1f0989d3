//! Winograd against oneDNN's direct convolution, layer by layer, for the stride-1 shapes of
//! GR-ConvNet and the paper net at 224 px (channels-last fp32, batch 1), the two sides alternated
//! pass by pass so host noise hits both alike. Prints one JSON line per shape: median ms of each
//! side, the median and range of the per-round ratio (Winograd / direct), and whether
//! [`Winograd::fits`] takes the shape. This is the measurement behind `fits`' width rule; run it
//! on a new CPU to see where the rule's line lies there (docs/speed.md, stop 23).
//!
//! `cargo run --release -p grasp-net --example winograd_vs_conv -- [ROUNDS] [THREADS]`
use grasp_net::layers::to_channels_last;
use grasp_net::winograd::Winograd;
use std::time::Instant;
use tch::{Device, Kind, Tensor};

fn time_ms(f: &dyn Fn() -> Tensor) -> f64 {
    let t = Instant::now();
    let _ = f();
    t.elapsed().as_secs_f64() * 1e3
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let arg = |i: usize| std::env::args().nth(i).and_then(|a| a.parse::<usize>().ok());
    let rounds = arg(1).unwrap_or(10).max(1);
    tch::set_num_threads(arg(2).unwrap_or(2) as i32);
    let opts = (Kind::Float, Device::Cpu);
    // (kernel, Cin, Cout, pixels): GR-ConvNet's residual 3x3s and conv6; the paper net's LFEB
    // and GFAB 3x3s at S/4, S/2 and S, and its 9x9 tail.
    let shapes = [
        (3, 128, 128, 56),
        (3, 128, 64, 56),
        (3, 256, 64, 56),
        (3, 64, 64, 112),
        (3, 96, 32, 112),
        (3, 32, 32, 224),
        (3, 32, 16, 224),
        (9, 32, 32, 225),
    ];
    for (k, cin, cout, s) in shapes {
        let x = to_channels_last(&Tensor::randn([1, cin, s, s], opts));
        let w = to_channels_last(&(Tensor::randn([cout, cin, k, k], opts) / (k * k * cin) as f64));
        let b = Tensor::randn([cout], opts);
        let pad = (k - 1) / 2;
        let wino = Winograd::new(&w, Some(&b));
        let direct = || x.conv2d(&w, Some(&b), [1, 1], [pad, pad], [1, 1], 1);
        let fast = || wino.forward(&x);
        let (mut d, mut f, mut r) = (vec![], vec![], vec![]);
        let _ = (direct(), fast());
        for _ in 0..rounds {
            let (a, b) = (time_ms(&direct), time_ms(&fast));
            d.push(a);
            f.push(b);
            r.push(b / a);
        }
        let (lo, hi) = r.iter().fold((f64::MAX, 0f64), |(l, h), &v| (l.min(v), h.max(v)));
        let fits = Winograd::fits(&w.size(), [1, 1], [pad, pad], [1, 1]);
        println!(
            "{{\"kernel\": {k}, \"cin\": {cin}, \"cout\": {cout}, \"pixels\": {s}, \"direct_ms\": {:.3}, \
             \"winograd_ms\": {:.3}, \"ratio\": {{\"median\": {:.3}, \"min\": {lo:.3}, \"max\": {hi:.3}}}, \
             \"fits\": {fits}}}",
            median(&mut d),
            median(&mut f),
            median(&mut r)
        );
    }
}
