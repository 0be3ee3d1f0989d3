//! Keeping freed tensor memory in the process: glibc `malloc` tuned for libtorch's allocation
//! pattern.
//!
//! Why: libtorch's CPU allocator is plain `malloc`/`free`. By default glibc serves large blocks
//! with fresh `mmap`s (its threshold starts at 128 KiB and only creeps up) and trims the top of
//! its heap on `free`, so a training step faults in, zeroes and hands back the same activations
//! every time: in a perf profile of the paper net's bf16 step (112 px, batch 8) page clearing and
//! faults took about 7 % of the samples, more than most of its convolutions. Served from the heap
//! and kept there, they are reused: 340k page faults fell to 155k and the step's median went from
//! 283 to 253 ms (a 32 MiB threshold, above every block at that size; 5 interleaved runs;
//! GR-ConvNet's step unchanged, 145 against 144 ms; the figures and command in docs/speed.md).
//! The cost is that the process keeps its peak heap.

/// Blocks up to this size come from the heap: 1 GiB, above the largest activation of a 224 px
/// batch of 8 (at 32 MiB those still came mapped: the paper net's fp32 step there took 0.95x the
/// defaults' time, at 1 GiB 0.83x; docs/speed.md).
pub const MMAP_THRESHOLD_BYTES: i32 = 1 << 30;

/// Free memory at the top of the heap is never handed back to the OS: -1 disables trimming
/// (mallopt(3)), where any threshold would hand back a large step's activations once they exceed
/// it.
pub const TRIM_THRESHOLD_BYTES: i32 = -1;

/// Sets glibc's mmap and trim thresholds (above) for this process; call it once, first thing in
/// `main`, before tensors are allocated. Returns whether both settings were accepted (always
/// `false` off glibc, where nothing is changed).
pub fn keep_freed_memory() -> bool {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    #[allow(unsafe_code)]
    // SAFETY: `mallopt` only records the two parameters in malloc's state (it takes malloc's own
    // lock), and the values are in the ranges glibc documents.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES) == 1
            && libc::mallopt(libc::M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES) == 1
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    false
}

#[cfg(test)]
mod tests {
    /// glibc accepts both values, and tensors allocate and free as before afterwards.
    #[test]
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    fn glibc_accepts_both_thresholds() {
        assert!(super::keep_freed_memory());
        for _ in 0..3 {
            let t = tch::Tensor::ones([64 << 20], (tch::Kind::Uint8, tch::Device::Cpu));
            assert_eq!(t.sum(tch::Kind::Int64).int64_value(&[]), 64 << 20);
        }
    }
}
