//! The machine's fp32 peak, measured: a small FMA probe that `bench-infer` prints beside the
//! achieved GFLOP/s (a figure, not a test). Each thread runs independent chains of fused
//! multiply-adds on the widest vectors the CPU has (AVX-512, else AVX2+FMA), enough chains to
//! hide the FMA latency, so the rate is the cores' FMA throughput.
//!
//! Hand-written because no maintained crate measures it; `unsafe` only to call the
//! `#[target_feature]` kernels after the features were detected at run time.
use std::time::Instant;

/// Independent accumulators per thread: covers a 4-cycle FMA latency on two FMA ports.
const CHAINS: usize = 12;
/// FMAs per chain per timed repetition.
const STEPS: usize = 1 << 21;

/// fp32 GFLOP/s (an FMA counts 2) of `threads` threads running FMAs, or `None` on a CPU without
/// FMA vectors (or not x86-64).
pub fn fma_peak_gflops(threads: usize) -> Option<f64> {
    let lanes = vector_lanes()?;
    let threads = threads.max(1);
    // Best of a few repetitions: the probe is short, so a busy moment shows as a slow one.
    let mut best = f64::MAX;
    for _ in 0..3 {
        let t = Instant::now();
        std::thread::scope(|s| {
            for i in 0..threads {
                s.spawn(move || std::hint::black_box(run_chains(i as f32 * 1e-3)));
            }
        });
        best = best.min(t.elapsed().as_secs_f64());
    }
    let flops = 2.0 * (threads * CHAINS * STEPS * lanes) as f64;
    Some(flops / best / 1e9)
}

/// fp32 lanes of the widest FMA vector this CPU runs.
fn vector_lanes() -> Option<usize> {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            return Some(16);
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
            return Some(8);
        }
    }
    None
}

fn run_chains(seed: f32) -> f32 {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512F (checked on the line above).
            #[allow(unsafe_code)]
            return unsafe { x86::chains_avx512(seed) };
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU has AVX2 and FMA (checked on the line above).
            #[allow(unsafe_code)]
            return unsafe { x86::chains_avx2(seed) };
        }
    }
    seed
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{CHAINS, STEPS};
    use std::arch::x86_64::*;

    #[target_feature(enable = "avx512f")]
    pub(super) fn chains_avx512(seed: f32) -> f32 {
        // x * a + b with a just under 1 and b small: the values stay finite for 2^21 steps.
        let (a, b) = (_mm512_set1_ps(0.999_999), _mm512_set1_ps(1e-7));
        let mut acc = [_mm512_set1_ps(seed); CHAINS];
        for _ in 0..STEPS {
            for v in acc.iter_mut() {
                *v = _mm512_fmadd_ps(*v, a, b);
            }
        }
        acc.iter().map(|v| _mm512_reduce_add_ps(*v)).sum()
    }

    #[target_feature(enable = "avx2,fma")]
    pub(super) fn chains_avx2(seed: f32) -> f32 {
        let (a, b) = (_mm256_set1_ps(0.999_999), _mm256_set1_ps(1e-7));
        let mut acc = [_mm256_set1_ps(seed); CHAINS];
        for _ in 0..STEPS {
            for v in acc.iter_mut() {
                *v = _mm256_fmadd_ps(*v, a, b);
            }
        }
        let mut lanes = [0f32; 8];
        let mut sum = 0.0;
        for v in acc {
            // SAFETY: `lanes` holds 8 floats, one unaligned 256-bit store.
            #[allow(unsafe_code)]
            unsafe {
                _mm256_storeu_ps(lanes.as_mut_ptr(), v)
            };
            sum += lanes.iter().sum::<f32>();
        }
        sum
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_probe_gives_a_positive_finite_rate_where_the_cpu_has_fma_vectors() {
        match super::fma_peak_gflops(1) {
            Some(g) => assert!(g.is_finite() && g > 0.1, "{g}"),
            None => assert!(super::vector_lanes().is_none()),
        }
    }
}
