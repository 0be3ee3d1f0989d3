//! The paper net's stride-2 training convs (its 3x3 downsamplers and 4x4 transposed upsamplers,
//! batch 8 at 224 px) forward + backward, with the phase-split Winograd weight gradient
//! (`winograd::conv_down_train` / `conv_up_train`) against libtorch's oneDNN one
//! (`winograd::without_strided`), alternated pass by pass so host noise hits both sides alike.
//! Prints one JSON line per layer: median ms of each side and the median and spread (min..max)
//! of the per-round ratios.
//!
//! `cargo run --release -p grasp-net --example strided_cost -- [ROUNDS] [BATCH]`
use grasp_net::deform::ConvGeometry;
use grasp_net::layers::{to_channels_last, Conv2d, ConvTranspose2d, WeightInit};
use std::time::Instant;
use tch::{nn, Device, Kind, Tensor};

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let arg = |i: usize, d: i64| std::env::args().nth(i).and_then(|a| a.parse().ok()).unwrap_or(d);
    let (rounds, n) = (arg(1, 8) as usize, arg(2, 8));
    assert!(grasp_net::alloc::keep_freed_memory());
    tch::set_num_threads(2);
    let vs = nn::VarStore::new(Device::Cpu);
    let p = vs.root();
    let k = WeightInit::Kaiming;
    let g = ConvGeometry::square(2, 1, 1);
    let up2 = ConvTranspose2d::new(&(&p / "up2"), 64, 32, 4, 2, 1, 0, true, k);
    let up1 = ConvTranspose2d::new(&(&p / "up1"), 128, 64, 4, 2, 1, 0, true, k);
    let down1 = Conv2d::new(&(&p / "down1"), 32, 64, 3, g, true, k);
    let down2 = Conv2d::new(&(&p / "down2"), 64, 128, 3, g, true, k);
    let input = |c: i64, hw: i64| {
        to_channels_last(&Tensor::randn([n, c, hw, hw], (Kind::Float, Device::Cpu))).set_requires_grad(true)
    };
    let (x56, x112, x224) = (input(128, 56), input(64, 112), input(32, 224));
    let layers: [(&str, &dyn Fn() -> Tensor); 4] = [
        ("up2 64->32, 112->224 px", &|| up2.forward(&x112)),
        ("up1 128->64, 56->112 px", &|| up1.forward(&x56)),
        ("down1 32->64, 224->112 px", &|| down1.forward(&x224)),
        ("down2 64->128, 112->56 px", &|| down2.forward(&x112)),
    ];
    for (name, forward) in layers {
        let mut ms = [Vec::new(), Vec::new()];
        for round in 0..=rounds {
            for (side, times) in ms.iter_mut().enumerate() {
                let step = || forward().sum(Kind::Float).backward();
                let t = Instant::now();
                if side == 0 {
                    step()
                } else {
                    grasp_net::winograd::without_strided(step)
                }
                if round > 0 {
                    times.push(t.elapsed().as_secs_f64() * 1e3);
                }
                for mut v in vs.trainable_variables().into_iter().chain([
                    x56.shallow_clone(),
                    x112.shallow_clone(),
                    x224.shallow_clone(),
                ]) {
                    v.zero_grad();
                }
            }
        }
        let mut ratios: Vec<f64> = ms[0].iter().zip(&ms[1]).map(|(a, b)| a / b).collect();
        let (lo, hi) = ratios.iter().fold((f64::MAX, f64::MIN), |(l, h), &r| (l.min(r), h.max(r)));
        let ratio = median(&mut ratios);
        let (ours, onednn) = (median(&mut ms[0]), median(&mut ms[1]));
        println!(
            "{{\"layer\": \"{name}\", \"batch\": {n}, \"ours_ms\": {ours:.1}, \"onednn_ms\": {onednn:.1}, \"ratio\": {ratio:.3}, \"ratio_min\": {lo:.3}, \"ratio_max\": {hi:.3}}}"
        );
    }
}
