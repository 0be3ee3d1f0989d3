//! Where the paper net's training step goes: forward+backward of GR-ConvNet, the paper net, and
//! the paper net without each of its parts (deformable conv, GLFF, multi-scale heads), interleaved
//! pass by pass, with each variant's multiply-adds and its time per multiply-add relative to
//! GR-ConvNet's; `paper_tensor_ops` is the paper net with the deformable conv sampled by tensor
//! ops instead of the fused kernel (`deform::with_sampler`), `paper_unblocked` the paper net with
//! its narrow 3x3s on oneDNN instead of the blocked Winograd path (`winograd::without_blocked`),
//! `paper_unstrided` with its stride-2 convs' weight gradients oneDNN's (`winograd::without_strided`),
//! `paper_generic` with the Winograd transforms in their general sparse form
//! (`winograd::with_generic_transforms`), `paper_stop26` with both (stop 26's code paths).
//! Prints one JSON line per variant.
//!
//! KIND `bf16` runs every net and its input in bf16 (the weights cast, as bf16 training's
//! forward and backward run; no fp32 master copy here).
//!
//! Env `GRASP_MALLOC=default` skips `alloc::keep_freed_memory` (for racing it).
//! Env `VARIANTS=paper,grconvnet` runs only those (in the table's order; the ratio is then to the
//! first one run): for profiling one net under `perf`.
//!
//! `cargo run --release -p grasp-net --example paper_cost -- [SIZE] [BATCH] [ROUNDS] [f32|bf16]`
use grasp_net::{build, try_mult_adds, NetConfig};
use std::time::Instant;
use tch::{nn, Device, Kind, Tensor};

fn main() {
    let arg = |i: usize, d: i64| std::env::args().nth(i).and_then(|a| a.parse().ok()).unwrap_or(d);
    let (size, batch, rounds) = (arg(1, 112), arg(2, 4), arg(3, 5) as usize);
    let kind = match std::env::args().nth(4).as_deref() {
        None | Some("f32") => Kind::Float,
        Some("bf16") => Kind::BFloat16,
        Some(other) => panic!("KIND must be f32 or bf16, got {other:?}"),
    };
    // As `grasp` runs (grasp-net's alloc); `GRASP_MALLOC=default` leaves glibc's defaults.
    if std::env::var("GRASP_MALLOC").as_deref() != Ok("default") {
        assert!(grasp_net::alloc::keep_freed_memory());
    }
    tch::set_num_threads(2);
    let paper = NetConfig::paper(4);
    let variants = [
        ("grconvnet", NetConfig::grconvnet(4)),
        ("paper", paper.clone()),
        ("paper_tensor_ops", paper.clone()),
        ("paper_unblocked", paper.clone()),
        ("paper_unstrided", paper.clone()),
        ("paper_generic", paper.clone()),
        ("paper_stop26", paper.clone()),
        ("paper_no_deform", NetConfig { deformable: false, ..paper.clone() }),
        ("paper_no_glff", NetConfig { glff: false, ..paper.clone() }),
        ("paper_one_scale", NetConfig { multi_scale: false, ..paper.clone() }),
    ];
    let wanted = std::env::var("VARIANTS").ok();
    let wanted = |name: &str| wanted.as_deref().is_none_or(|w| w.split(',').any(|v| v == name));
    let variants: Vec<_> = variants.into_iter().filter(|(name, _)| wanted(name)).collect();
    assert!(!variants.is_empty(), "VARIANTS names none of the variants");
    let x = grasp_net::layers::to_channels_last(&Tensor::rand([batch, 4, size, size], (kind, Device::Cpu)));
    let nets: Vec<_> = variants
        .iter()
        .map(|(name, cfg)| {
            let mut vs = nn::VarStore::new(Device::Cpu);
            let net = build(&vs.root(), cfg);
            if kind == Kind::BFloat16 {
                vs.bfloat16();
            }
            (*name, vs, net, try_mult_adds(cfg, size).unwrap())
        })
        .collect();
    let step = |net: &dyn grasp_net::GraspModel| {
        let out = net.forward_t(&x, true);
        let mut loss = Tensor::zeros([], (Kind::Float, Device::Cpu));
        for s in &out.scales {
            loss += s.quality.mean(Kind::Float) + s.width.mean(Kind::Float);
            for t in [&s.angle, &s.cos2, &s.sin2].into_iter().flatten() {
                loss += t.mean(Kind::Float);
            }
        }
        loss.backward();
    };
    let mut ms = vec![Vec::new(); nets.len()];
    for round in 0..=rounds {
        for (i, (_, vs, net, _)) in nets.iter().enumerate() {
            let t = Instant::now();
            if nets[i].0 == "paper_tensor_ops" {
                grasp_net::deform::with_sampler(grasp_net::deform::Sampler::TensorOps, || step(net.as_ref()));
            } else if nets[i].0 == "paper_unblocked" {
                grasp_net::winograd::without_blocked(|| step(net.as_ref()));
            } else if nets[i].0 == "paper_unstrided" {
                grasp_net::winograd::without_strided(|| step(net.as_ref()));
            } else if nets[i].0 == "paper_generic" {
                grasp_net::winograd::with_generic_transforms(|| step(net.as_ref()));
            } else if nets[i].0 == "paper_stop26" {
                grasp_net::winograd::with_generic_transforms(|| {
                    grasp_net::winograd::without_strided(|| step(net.as_ref()))
                });
            } else {
                step(net.as_ref());
            }
            if round > 0 {
                ms[i].push(t.elapsed().as_secs_f64() * 1e3);
            }
            for mut t in vs.trainable_variables() {
                t.zero_grad();
            }
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let base = median(&mut ms[0].clone()) / nets[0].3 as f64;
    for (i, (name, _, _, macs)) in nets.iter().enumerate() {
        let m = median(&mut ms[i]);
        println!(
            "{{\"variant\": \"{name}\", \"size\": {size}, \"batch\": {batch}, \"fwd_bwd_ms\": {m:.1}, \"gmacs_per_sample\": {:.3}, \"time_per_mac_vs_grconvnet\": {:.2}}}",
            *macs as f64 / 1e9,
            m / *macs as f64 / base
        );
    }
}
