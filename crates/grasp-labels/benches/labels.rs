//! Encoding every real Cornell sample in `../shared` (3 scales, 1 + 18 + 1 channels at 224) with
//! ours and with a straightforward polygon-fill renderer, and decoding at 224.
//!
//! `cargo bench -p grasp-labels --bench labels`. Each iteration processes all samples; divide by
//! the sample count printed first for the time per sample.
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use grasp_core::{GraspRect, Point};
use grasp_labels::angle_class::{angle_class, angle_vector};
use grasp_labels::encode::to_scale;
use grasp_labels::{decode, encode, encode_into, DecodeConfig, EncodeConfig, GraspMaps, LabelMode};
use ndarray::{Array2, Array3};
use std::path::PathBuf;

const SIZE: usize = 224;

fn shared_dir() -> PathBuf {
    std::env::var_os("GRASP_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared")))
}

/// Positive rectangles of every Cornell sample, moved into a 224 crop about the image centre.
fn cornell_samples() -> Vec<Vec<GraspRect>> {
    let dir = shared_dir().join("datasets/cornell/01");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("cannot read {} (set GRASP_SHARED): {e}", dir.display()))
        .map(|e| e.expect("dir entry").path())
        .filter(|p| p.to_string_lossy().ends_with("cpos.txt"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no cpos.txt files in {}", dir.display());
    let (dx, dy) = (320.0 - SIZE as f64 / 2.0, 240.0 - SIZE as f64 / 2.0);
    files
        .iter()
        .map(|f| {
            let text = std::fs::read_to_string(f).expect("readable cpos file");
            let pts: Vec<Point> = text
                .lines()
                .filter(|l| !l.trim().is_empty())
                .map(|l| {
                    let mut it = l.split_whitespace().map(|t| t.parse::<f64>().unwrap_or(f64::NAN));
                    Point::new(it.next().unwrap_or(f64::NAN), it.next().unwrap_or(f64::NAN))
                })
                .collect();
            pts.chunks_exact(4)
                .map(|c| GraspRect::from_corners(&[c[0], c[1], c[2], c[3]]).translated(-dx, -dy))
                .filter(GraspRect::is_finite)
                .collect()
        })
        .collect()
}

/// What one would write first: fill the region polygon (pixel centres inside, as
/// skimage.draw.polygon), then write each channel over the filled pixels; fresh maps per call.
mod naive {
    use super::*;

    pub struct Maps {
        pub quality: Vec<Array2<f32>>,
        pub angle: Vec<Array3<f32>>,
        pub width: Vec<Array2<f32>>,
    }

    fn fill_polygon(corners: &[Point; 4], side: usize) -> Vec<(usize, usize)> {
        let min_x = corners.iter().map(|p| p.x).fold(f64::INFINITY, f64::min).ceil().max(0.0) as usize;
        let max_x = corners.iter().map(|p| p.x).fold(f64::NEG_INFINITY, f64::max).floor();
        let min_y = corners.iter().map(|p| p.y).fold(f64::INFINITY, f64::min).ceil().max(0.0) as usize;
        let max_y = corners.iter().map(|p| p.y).fold(f64::NEG_INFINITY, f64::max).floor();
        if max_x < 0.0 || max_y < 0.0 {
            return Vec::new();
        }
        let (max_x, max_y) = ((max_x as usize).min(side - 1), (max_y as usize).min(side - 1));
        let mut px = Vec::new();
        for row in min_y..=max_y {
            for col in min_x..=max_x {
                let (x, y) = (col as f64, row as f64);
                let mut sign = 0.0f64;
                let inside = (0..4).all(|k| {
                    let (a, b) = (corners[k], corners[(k + 1) % 4]);
                    let cross = (b.x - a.x) * (y - a.y) - (b.y - a.y) * (x - a.x);
                    if cross.abs() < 1e-12 {
                        return true;
                    }
                    if sign == 0.0 {
                        sign = cross.signum();
                    }
                    cross.signum() == sign
                });
                if inside {
                    px.push((row, col));
                }
            }
        }
        px
    }

    pub fn encode(rects: &[GraspRect], cfg: &EncodeConfig) -> Maps {
        let k = cfg.angle_bins;
        let sizes: Vec<usize> = (0..cfg.scales).map(|s| cfg.scale_size(s)).collect();
        let mut m = Maps {
            quality: sizes.iter().map(|&n| Array2::zeros((n, n))).collect(),
            angle: sizes.iter().map(|&n| Array3::zeros((k, n, n))).collect(),
            width: sizes.iter().map(|&n| Array2::zeros((n, n))).collect(),
        };
        for rect in rects {
            let theta = angle_vector(angle_class(rect.theta, k), k, cfg.sigma_a, cfg.angle_cutoff_bins);
            let wv = (rect.length_px / cfg.width_max_px).clamp(0.0, 1.0) as f32;
            for (s, &n) in sizes.iter().enumerate() {
                let r = to_scale(rect, s);
                let region = GraspRect { length_px: r.length_px * cfg.region_ratio, ..r };
                let px = fill_polygon(&region.corners(), n);
                let u = r.opening_dir();
                let sigma = region.length_px / 2.0 / (2.0 * std::f64::consts::LN_2).sqrt();
                let q: Vec<f32> = px
                    .iter()
                    .map(|&(row, col)| {
                        let a = (col as f64 - r.x) * u.x + (row as f64 - r.y) * u.y;
                        (-a * a / (2.0 * sigma * sigma)).exp() as f32
                    })
                    .collect();
                for (&(row, col), &qv) in px.iter().zip(&q) {
                    let old = m.quality[s][[row, col]];
                    if qv > old || (qv == old && wv > m.width[s][[row, col]]) {
                        m.quality[s][[row, col]] = qv;
                        m.width[s][[row, col]] = wv;
                    }
                }
                for (c, &tv) in theta.iter().enumerate() {
                    for &(row, col) in &px {
                        let cell = &mut m.angle[s][[c, row, col]];
                        *cell = cell.max(tv);
                    }
                }
            }
        }
        m
    }
}

fn benches(c: &mut Criterion) {
    let samples = cornell_samples();
    let rects: usize = samples.iter().map(Vec::len).sum();
    eprintln!(
        "{} Cornell samples, {} positive rectangles (mean {:.2})",
        samples.len(),
        rects,
        rects as f64 / samples.len() as f64
    );
    let cfg = EncodeConfig::new(SIZE, LabelMode::Ggt);

    // The two renderers' inside tests round differently only for pixel centres on a region's
    // edge: count the quality values that differ and how far the farthest lies from an edge.
    let (mut differing, mut total, mut farthest_px) = (0usize, 0usize, 0f64);
    for r in &samples {
        let (ours, theirs) = (encode(r, &cfg), naive::encode(r, &cfg));
        for (s, m) in ours.scales.iter().enumerate() {
            for ((row, col), &q) in m.quality.indexed_iter() {
                if (q - theirs.quality[s][[row, col]]).abs() <= 1e-6 {
                    continue;
                }
                differing += 1;
                let to_edge = r
                    .iter()
                    .filter_map(|rect| {
                        grasp_labels::region::Region::new(&to_scale(rect, s), cfg.region_ratio)
                    })
                    .map(|g| {
                        let (a, b) = g.offsets(col as f64, row as f64);
                        (a.abs() - g.half_a).abs().min((b.abs() - g.half_b).abs())
                    })
                    .fold(f64::INFINITY, f64::min);
                farthest_px = farthest_px.max(to_edge);
            }
            total += m.quality.len();
        }
    }
    eprintln!("ours vs polygon fill: {differing} of {total} quality values differ, all within {farthest_px:.1e} px of an edge");

    let mut g = c.benchmark_group(format!("encode_all_{}_cornell_samples", samples.len()));
    let mut maps = GraspMaps::zeros(&cfg);
    g.bench_function("ours_encode_into", |b| {
        b.iter(|| {
            for r in &samples {
                encode_into(black_box(r), &cfg, &mut maps);
                black_box(&maps);
            }
        })
    });
    g.bench_function("ours_encode_fresh", |b| {
        b.iter(|| {
            for r in &samples {
                black_box(encode(black_box(r), &cfg));
            }
        })
    });
    g.bench_function("naive_polygon_fill", |b| {
        b.iter(|| {
            for r in &samples {
                black_box(naive::encode(black_box(r), &cfg));
            }
        })
    });
    g.finish();

    let mut g = c.benchmark_group("decode_224");
    let m = encode(&samples[0], &cfg);
    let full = &m.scales[0];
    for top_n in [1usize, 5] {
        let dc = DecodeConfig { top_n, ..DecodeConfig::for_encoding(&cfg) };
        g.bench_function(format!("ggt_top{top_n}"), |b| {
            b.iter(|| black_box(decode(full.quality.view(), full.angle.view(), full.width.view(), &dc)))
        });
    }
    // Like a network's output: no exact zeros anywhere (label + up to 0.05 of hashed noise).
    let noise = |i: usize| ((i as u64).wrapping_mul(2654435761) % 1000) as f32 / 20_000.0;
    let mut dense = full.clone();
    dense.quality.iter_mut().enumerate().for_each(|(i, v)| *v += noise(i));
    dense.angle.iter_mut().enumerate().for_each(|(i, v)| *v += noise(i + 7));
    for top_n in [1usize, 5] {
        let dc = DecodeConfig { top_n, ..DecodeConfig::for_encoding(&cfg) };
        g.bench_function(format!("dense_top{top_n}"), |b| {
            b.iter(|| black_box(decode(dense.quality.view(), dense.angle.view(), dense.width.view(), &dc)))
        });
    }
    g.bench_function("part_blur", |b| {
        b.iter(|| black_box(grasp_labels::blur::gaussian_blur(full.quality.view(), 2.0)))
    });
    let blurred = grasp_labels::blur::gaussian_blur(full.quality.view(), 2.0);
    let pc = grasp_labels::peaks::PeakConfig {
        threshold: 0.2,
        min_distance: 20,
        exclude_border: 0,
        plateau_tolerance: 0.05,
        max_peaks: 1,
    };
    g.bench_function("part_peaks_top1", |b| {
        b.iter(|| black_box(grasp_labels::peaks::find_peaks(blurred.view(), &pc)))
    });
    g.bench_function("part_blur_dense", |b| {
        b.iter(|| black_box(grasp_labels::blur::gaussian_blur(dense.quality.view(), 2.0)))
    });
    g.finish();
}

criterion_group!(labels, benches);
criterion_main!(labels);
