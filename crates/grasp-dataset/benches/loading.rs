//! Data pipeline speed. The anchors' loader (GR-ConvNet's CornellDataset, RGB-D, rotation and
//! zoom) gives 20.7 samples/s on one core of the project machine.
//!
//! `cargo bench -p grasp-dataset --bench loading` (needs the shared data: `GRASP_SHARED`).
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use grasp_dataset::synth::{render_scene, SynthConfig};
use grasp_dataset::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;
use std::sync::Arc;

fn cornell_root() -> PathBuf {
    let shared = std::env::var_os("GRASP_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared")));
    let root = shared.join("datasets/cornell");
    assert!(root.is_dir(), "Cornell samples not found at {} (set GRASP_SHARED)", root.display());
    root
}

fn disk(c: &mut Criterion) {
    let ds = CornellDataset::open(&cornell_root(), &CornellOptions::default()).unwrap();
    let n = ds.len();
    let mut g = c.benchmark_group("disk");
    g.throughput(Throughput::Elements(1));
    let mut i = 0;
    g.bench_function("cornell_load_sample", |b| {
        b.iter(|| {
            i = (i + 1) % n;
            ds.get(i).unwrap()
        })
    });
    // The anchors' per-sample work end to end: decode from disk, crop, augment, tensor.
    let crop = CropConfig::default();
    let aug = AugmentConfig::anchors();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    g.bench_function("cornell_disk_to_input_224_single_core", |b| {
        b.iter(|| {
            i = (i + 1) % n;
            let s = CachedSample::new(ds.get(i).unwrap());
            let c = augmented_crop_with_mask(&s.sample, &s.mask, &crop, &aug, &mut rng);
            to_input(&c, InputMode::Rgbd)
        })
    });
    g.finish();
}

fn cached(c: &mut Criterion) {
    let ds = CornellDataset::open(&cornell_root(), &CornellOptions::default()).unwrap();
    let samples: Vec<CachedSample> = (0..ds.len()).map(|i| CachedSample::new(ds.get(i).unwrap())).collect();
    let crop = CropConfig::default();
    let mut g = c.benchmark_group("cached_single_core");
    g.throughput(Throughput::Elements(1));
    for (name, aug) in [
        ("anchors_quarter_turn_zoom", AugmentConfig::anchors()),
        ("any_angle_zoom_shift_flip", AugmentConfig::strong()),
    ] {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let mut i = 0;
        let mut out = ndarray::Array3::<f32>::zeros((4, 224, 224));
        g.bench_function(format!("crop_augment_input_224/{name}"), |b| {
            b.iter(|| {
                i = (i + 1) % samples.len();
                let s = &samples[i];
                let c = augmented_crop_with_mask(&s.sample, &s.mask, &crop, &aug, &mut rng);
                write_input(&c, InputMode::Rgbd, out.view_mut());
                c.positives.len()
            })
        });
    }
    g.finish();
}

fn parallel(c: &mut Criterion) {
    let ds = open(DatasetFormat::Cornell, &cornell_root()).unwrap();
    let cached = Arc::new(CachedDataset::new(ds));
    cached.preload().unwrap();
    let n = cached.len();
    let indices: Vec<usize> = (0..8).flat_map(|_| 0..n).collect();
    let cfg = LoaderConfig { batch_size: 8, workers: 0, ..LoaderConfig::default() };
    let loader = training_loader(
        Arc::clone(&cached),
        indices.clone(),
        cfg,
        CropConfig::default(),
        Some(AugmentConfig::strong()),
        InputMode::Rgbd,
    );
    let mut g = c.benchmark_group("parallel_loader");
    g.sample_size(10);
    g.throughput(Throughput::Elements(indices.len() as u64));
    let mut epoch = 0;
    g.bench_function(
        format!(
            "epoch_{}_samples_{}_workers",
            indices.len(),
            std::thread::available_parallelism().map_or(1, |n| n.get())
        ),
        |b| {
            b.iter(|| {
                epoch += 1;
                loader.epoch(epoch).map(|batch| batch.unwrap().len()).sum::<usize>()
            })
        },
    );
    g.finish();
}

fn synth(c: &mut Criterion) {
    let cfg = SynthConfig::default();
    let mut g = c.benchmark_group("synth");
    g.sample_size(10);
    g.throughput(Throughput::Elements(1));
    let mut i = 0;
    g.bench_function("render_scene_640x480", |b| {
        b.iter(|| {
            i += 1;
            render_scene(&cfg, i).unwrap().positives.len()
        })
    });
    g.finish();
}

criterion_group!(benches, disk, cached, parallel, synth);
criterion_main!(benches);
