//! The fused CPU kernel of the deformable conv's sampling (`csrc/deform_columns.cpp`): the same
//! columns as [`super::sample::columns`], with a hand-written backward, as one libtorch autograd
//! function. Built by `build/native.rs` where libtorch's headers are found (cfg
//! `grasp_native_deform`); without it, or on CUDA, the tensor-op form runs.
use tch::{Device, Kind, Tensor};

use super::op::{ConvGeometry, Sampler};
use super::sample::Dims;
use crate::error::NetError;

#[cfg(grasp_native_deform)]
#[allow(unsafe_code)]
mod ffi {
    use std::os::raw::c_char;
    use torch_sys::C_tensor;

    extern "C" {
        pub fn grasp_deform_columns(
            input: *const C_tensor,
            offset: *const C_tensor,
            mask: *const C_tensor,
            geom: *const i64,
            bf16_cols: bool,
            out: *mut *mut C_tensor,
        ) -> *mut c_char;
        pub fn grasp_native_free_error(message: *mut c_char);
        pub fn grasp_deform_tracing() -> bool;
    }
}

/// Set to `tensor-ops` to run the tensor-op form everywhere ([`Sampler::Auto`] then means
/// [`Sampler::TensorOps`]): for racing whole training steps with and without the kernel in one
/// binary (docs/speed.md), and as a way around the kernel should it ever misbehave.
pub const SAMPLER_ENV: &str = "GRASP_DEFORM_SAMPLER";

/// Whether [`SAMPLER_ENV`] leaves the fused kernel on (read once per process). Any value other
/// than `auto` or `tensor-ops` is reported once on stderr and treated as `auto`.
fn enabled() -> bool {
    static ENABLED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *ENABLED.get_or_init(|| env_switch(SAMPLER_ENV, "auto", "tensor-ops"))
}

/// Whether the environment variable `var`, which turns a native kernel off, leaves it on: unset,
/// empty or `on` is on, `off` is off, anything else is reported on stderr and taken as `on`
/// ([`SAMPLER_ENV`], `crate::winograd::CONV_GRAD_ENV`; each caller reads it once per process).
pub(crate) fn env_switch(var: &str, on: &str, off: &str) -> bool {
    match std::env::var(var).as_deref() {
        Err(_) | Ok("") => true,
        Ok(v) if v == on => true,
        Ok(v) if v == off => false,
        Ok(other) => {
            eprintln!("warning: {var}={other:?} is neither {on} nor {off}; using {on}");
            true
        }
    }
}

std::thread_local! {
    static FORCED: std::cell::Cell<Option<Sampler>> = const { std::cell::Cell::new(None) };
}

/// Runs `f` with every [`Sampler::Auto`] call on this thread sampled by `sampler` instead: for
/// racing whole networks with and without the kernel pass by pass in one process
/// (`examples/paper_cost.rs`). A backward pass runs what its forward recorded.
pub fn with_sampler<R>(sampler: Sampler, f: impl FnOnce() -> R) -> R {
    crate::scoped::with_set(&FORCED, Some(sampler), f)
}

/// What [`Sampler::Auto`] means on this thread just now ([`with_sampler`]).
fn resolve(sampler: Sampler) -> Sampler {
    match sampler {
        Sampler::Auto => FORCED.with(|c| c.get()).unwrap_or(Sampler::Auto),
        other => other,
    }
}

/// Whether this build has the fused kernel (`build/native.rs` found libtorch's headers).
pub fn fused_kernel_built() -> bool {
    cfg!(grasp_native_deform)
}

/// How the deformable conv samples on the CPU in this process, in words (`grasp doctor`).
pub fn cpu_sampler() -> &'static str {
    match (fused_kernel_built(), enabled()) {
        (true, true) => "fused kernel (csrc/deform_columns.cpp)",
        (true, false) => "tensor ops (GRASP_DEFORM_SAMPLER=tensor-ops)",
        (false, _) => "tensor ops (built without the fused kernel: no libtorch headers)",
    }
}

/// Whether a call asking for `sampler` on `device`, sampling in `kind`, runs the fused kernel: the
/// one place that decides. It needs [`Sampler::Auto`] (after [`with_sampler`]), the kernel built
/// and enabled ([`SAMPLER_ENV`]), the CPU, f32 or f64 positions, and no JIT tracer recording.
pub(crate) fn use_kernel(sampler: Sampler, device: Device, kind: Kind) -> bool {
    resolve(sampler) == Sampler::Auto
        && fused_kernel_built()
        && enabled()
        && device == Device::Cpu
        && matches!(kind, Kind::Float | Kind::Double)
        && !tracing()
}

/// Whether the JIT tracer records on this thread (`CModule::create_by_tracing`, `grasp export`):
/// the kernel's loops are opaque to it (the traced module would replay the example's columns as
/// constants), while the tensor-op form is recorded op by op.
#[cfg(grasp_native_deform)]
#[allow(unsafe_code)]
pub(crate) fn tracing() -> bool {
    // SAFETY: a C function of no arguments that reads the tracer's thread-local state.
    unsafe { ffi::grasp_deform_tracing() }
}

#[cfg(not(grasp_native_deform))]
pub(crate) fn tracing() -> bool {
    false
}

/// The im2col columns `[n * Ho * Wo, K * C]` of `input` sampled at `offset` (weighted by `mask`),
/// tracked by autograd, in the inputs' kind or, with `bf16_cols` (f32 inputs), in bf16 for a bf16
/// matmul. `input`, `offset` and `mask` must share a kind (f32 or f64) and lie on the CPU
/// ([`use_kernel`]); the shapes are those `op::check_shapes` accepted.
#[cfg(grasp_native_deform)]
#[allow(unsafe_code)] // the FFI call into the kernel and the ownership of its result
pub(crate) fn columns(
    input: &Tensor,
    offset: &Tensor,
    mask: Option<&Tensor>,
    d: &Dims,
    g: &ConvGeometry,
    bf16_cols: bool,
) -> Result<Tensor, NetError> {
    let geom =
        [d.kh, d.kw, g.stride[0], g.stride[1], g.padding[0], g.padding[1], g.dilation[0], g.dilation[1]];
    let mask_ptr = mask.map_or(std::ptr::null(), |m| m.as_ptr());
    let mut out: *mut torch_sys::C_tensor = std::ptr::null_mut();
    // SAFETY: the pointers are live tch tensors (at::Tensor objects) for the whole call, `geom`
    // holds the 8 values the kernel reads, and on success `out` is a new at::Tensor that the
    // returned `Tensor` owns (tch frees it with `at_free`, i.e. `delete`).
    let error = unsafe {
        ffi::grasp_deform_columns(
            input.as_ptr(),
            offset.as_ptr(),
            mask_ptr,
            geom.as_ptr(),
            bf16_cols,
            &mut out,
        )
    };
    kernel_result(error, out).map_err(NetError::Shape)
}

/// What a native kernel's entry point (`csrc/*.cpp`, `GRASP_TRY_RETURN_ERROR`) handed back: the
/// tensor it made when `error` is null, else its message (freed here). The one place that takes
/// ownership of either, for this kernel and Winograd's transforms (`crate::winograd`).
#[cfg(grasp_native_deform)]
#[allow(unsafe_code)]
pub(crate) fn kernel_result(
    error: *mut std::os::raw::c_char,
    out: *mut torch_sys::C_tensor,
) -> Result<Tensor, String> {
    if error.is_null() {
        // SAFETY: a null error means the kernel set `out` to a new at::Tensor, which the returned
        // `Tensor` now owns (tch frees it with `at_free`, i.e. `delete`).
        return Ok(unsafe { Tensor::from_ptr(out) });
    }
    Err(take_string(error).unwrap_or_default())
}

/// The text of a string a native entry point malloc'd for us (an error message, the profiler's
/// summary), freed here; `None` for null. The one owner of such strings.
#[cfg(grasp_native_deform)]
#[allow(unsafe_code)]
pub(crate) fn take_string(s: *mut std::os::raw::c_char) -> Option<String> {
    if s.is_null() {
        return None;
    }
    // SAFETY: non-null strings from csrc/ are NUL-terminated and malloc'd for us to free.
    let text = unsafe { std::ffi::CStr::from_ptr(s) }.to_string_lossy().into_owned();
    unsafe { ffi::grasp_native_free_error(s) };
    Some(text)
}

#[cfg(not(grasp_native_deform))]
pub(crate) fn columns(
    _input: &Tensor,
    _offset: &Tensor,
    _mask: Option<&Tensor>,
    _d: &Dims,
    _g: &ConvGeometry,
    _bf16_cols: bool,
) -> Result<Tensor, NetError> {
    Err(NetError::Config("this build has no fused deformable-conv kernel (no libtorch headers)".into()))
}
