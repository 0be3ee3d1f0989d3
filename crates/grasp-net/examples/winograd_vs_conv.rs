//! Winograd (and, for the 9x9s, FFT) against oneDNN's direct convolution, layer by layer, for the
//! stride-1 shapes of GR-ConvNet and the paper net at 224 px (channels-last fp32, batch 1), the
//! sides alternated pass by pass so host noise hits them alike. Prints one JSON line per shape:
//! median ms of each side, the median and range of the per-round ratio (fast / direct), and
//! whether [`Winograd::fits`] and [`FftConv::fits`] take the shape. This is the measurement behind
//! both `fits` rules; run it on a new CPU to see where their lines lie there (docs/speed.md, stops
//! 23 and 24).
//!
//! `cargo run --release -p grasp-net --example winograd_vs_conv -- [ROUNDS] [THREADS]`
use grasp_net::fftconv::FftConv;
use grasp_net::layers::to_channels_last;
use grasp_net::winograd::Winograd;
use std::time::Instant;
use tch::{Device, Kind, Tensor};

/// A fast form's forward pass, named.
type Side<'a> = (&'static str, Box<dyn Fn() -> Tensor + 'a>);
/// `Winograd::fits` or `FftConv::fits`.
type Fits = fn(&[i64], [i64; 2], [i64; 2], [i64; 2]) -> bool;

fn time_ms(f: &dyn Fn() -> Tensor) -> f64 {
    let t = Instant::now();
    let _ = f();
    t.elapsed().as_secs_f64() * 1e3
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// `"name_ms": .., "name_ratio": {"median": .., "min": .., "max": ..}` of one fast side.
fn side_json(name: &str, times: &mut [f64], ratios: &mut [f64]) -> String {
    let (lo, hi) = ratios.iter().fold((f64::MAX, 0f64), |(l, h), &v| (l.min(v), h.max(v)));
    format!(
        "\"{name}_ms\": {:.3}, \"{name}_ratio\": {{\"median\": {:.3}, \"min\": {lo:.3}, \"max\": {hi:.3}}}",
        median(times),
        median(ratios)
    )
}

fn main() {
    let arg = |i: usize| std::env::args().nth(i).and_then(|a| a.parse::<usize>().ok());
    let rounds = arg(1).unwrap_or(10).max(1);
    tch::set_num_threads(arg(2).unwrap_or(2) as i32);
    let opts = (Kind::Float, Device::Cpu);
    // (kernel, Cin, Cout, pixels): GR-ConvNet's residual 3x3s and conv6; the paper net's LFEB
    // and GFAB 3x3s at S/4, S/2 and S, and its 9x9 tail; GR-ConvNet's conv1 (4 channels in).
    let shapes = [
        (3, 128, 128, 56),
        (3, 128, 64, 56),
        (3, 256, 64, 56),
        (3, 64, 64, 112),
        (3, 96, 32, 112),
        (3, 32, 32, 224),
        (3, 32, 16, 224),
        (9, 32, 32, 225),
        (9, 32, 32, 224),
        (9, 4, 32, 224),
    ];
    for (k, cin, cout, s) in shapes {
        let x = to_channels_last(&Tensor::randn([1, cin, s, s], opts));
        let w = to_channels_last(&(Tensor::randn([cout, cin, k, k], opts) / (k * k * cin) as f64));
        let b = Tensor::randn([cout], opts);
        let pad = (k - 1) / 2;
        let wino = Winograd::new(&w, Some(&b));
        let fft = (k > 3).then(|| FftConv::new(&w, Some(&b)));
        let direct = || x.conv2d(&w, Some(&b), [1, 1], [pad, pad], [1, 1], 1);
        let mut sides: Vec<Side> = vec![("winograd", Box::new(|| wino.forward(&x)))];
        if let Some(f) = &fft {
            sides.push(("fft", Box::new(|| f.forward(&x))));
        }
        let mut d = vec![];
        let mut times = vec![(vec![], vec![]); sides.len()];
        let _ = direct();
        for _ in 0..rounds {
            let a = time_ms(&direct);
            d.push(a);
            for ((_, side), (t, r)) in sides.iter().zip(times.iter_mut()) {
                let b = time_ms(side.as_ref());
                t.push(b);
                r.push(b / a);
            }
        }
        let fast: Vec<String> =
            sides.iter().zip(times.iter_mut()).map(|((name, _), (t, r))| side_json(name, t, r)).collect();
        let fits = |f: Fits| f(&w.size(), [1, 1], [pad, pad], [1, 1]);
        println!(
            "{{\"kernel\": {k}, \"cin\": {cin}, \"cout\": {cout}, \"pixels\": {s}, \"direct_ms\": {:.3}, {}, \
             \"winograd_fits\": {}, \"fft_fits\": {}}}",
            median(&mut d),
            fast.join(", "),
            fits(Winograd::fits),
            fits(FftConv::fits)
        );
    }
}
