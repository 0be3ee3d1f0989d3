//! Where a training step's time goes: libtorch's Kineto profiler around a closure
//! (`csrc/profile.cpp`), every ATen op and autograd node with its self time, summed per op and
//! input shapes. `grasp bench-train --profile` prints it; a Chrome trace (Perfetto,
//! `chrome://tracing`) can be written beside it. Needs the native build (cfg
//! `grasp_native_deform`, `build/native.rs`); without it [`profile`] says so.
use serde::Serialize;
use std::path::Path;

use crate::error::NetError;

/// One op at one set of input shapes, over the whole profiled closure.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OpTime {
    /// `aten::convolution_backward`, `Conv3x3Backward`, ... as libtorch names it.
    pub name: String,
    /// The inputs' shapes, `[8,32,224,224], [32,32,3,3], []` (empty for non-tensor inputs).
    pub shapes: String,
    pub calls: u64,
    /// Its duration less that of the ops it called, summed over calls.
    pub self_ms: f64,
    pub total_ms: f64,
}

/// Sums of [`OpTime`]s by name alone (all shapes), largest self time first.
pub fn by_name(ops: &[OpTime]) -> Vec<OpTime> {
    let mut sums: std::collections::BTreeMap<&str, OpTime> = Default::default();
    for op in ops {
        let s = sums.entry(&op.name).or_insert_with(|| OpTime {
            name: op.name.clone(),
            shapes: String::new(),
            calls: 0,
            self_ms: 0.0,
            total_ms: 0.0,
        });
        s.calls += op.calls;
        s.self_ms += op.self_ms;
        s.total_ms += op.total_ms;
    }
    let mut out: Vec<OpTime> = sums.into_values().collect();
    sort_by_self(&mut out);
    out
}

fn sort_by_self(ops: &mut [OpTime]) {
    ops.sort_by(|a, b| b.self_ms.total_cmp(&a.self_ms).then_with(|| a.name.cmp(&b.name)));
}

/// Parses `grasp_profile_stop`'s summary: name, shapes, calls, self ns, total ns per line.
fn parse_summary(text: &str) -> Result<Vec<OpTime>, NetError> {
    let mut ops = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let f: Vec<&str> = line.split('\t').collect();
        let bad = || {
            NetError::Shape(format!(
                "profiler summary line {}: expected 5 tab-separated fields: {line:?}",
                i + 1
            ))
        };
        let [name, shapes, calls, self_ns, total_ns] = f[..] else { return Err(bad()) };
        let num = |s: &str| s.parse::<u64>().map_err(|_| bad());
        ops.push(OpTime {
            name: name.to_owned(),
            shapes: shapes.to_owned(),
            calls: num(calls)?,
            self_ms: num(self_ns)? as f64 * 1e-6,
            total_ms: num(total_ns)? as f64 * 1e-6,
        });
    }
    sort_by_self(&mut ops);
    Ok(ops)
}

/// Runs `f` under the profiler: its result and the ops it ran (largest self time first); the
/// Chrome trace to `trace` when given.
pub fn profile<T>(trace: Option<&Path>, f: impl FnOnce() -> T) -> Result<(T, Vec<OpTime>), NetError> {
    native::start()?;
    let out = f();
    let summary = native::stop(trace)?;
    Ok((out, parse_summary(&summary)?))
}

#[cfg(grasp_native_deform)]
#[allow(unsafe_code)] // the FFI calls and the ownership of the strings they return
mod native {
    use std::ffi::CString;
    use std::os::raw::c_char;
    use std::path::Path;

    use crate::deform::take_string;
    use crate::error::NetError;

    extern "C" {
        fn grasp_profile_start() -> *mut c_char;
        fn grasp_profile_stop(trace_path: *const c_char, summary: *mut *mut c_char) -> *mut c_char;
    }

    fn check(error: *mut c_char) -> Result<(), NetError> {
        take_string(error).map_or(Ok(()), |e| Err(NetError::Config(format!("profiler: {e}"))))
    }

    pub fn start() -> Result<(), NetError> {
        // SAFETY: no arguments; errors come back as strings.
        check(unsafe { grasp_profile_start() })
    }

    pub fn stop(trace: Option<&Path>) -> Result<String, NetError> {
        let path = trace
            .map(|p| {
                CString::new(p.to_string_lossy().as_bytes())
                    .map_err(|_| NetError::Config(format!("{}: a NUL byte in the trace path", p.display())))
            })
            .transpose()?;
        let mut summary = std::ptr::null_mut();
        // SAFETY: the path is NUL-terminated or null; `summary` receives a malloc'd string.
        let error = unsafe {
            grasp_profile_stop(path.as_ref().map_or(std::ptr::null(), |p| p.as_ptr()), &mut summary)
        };
        let text = take_string(summary);
        check(error)?;
        Ok(text.unwrap_or_default())
    }
}

#[cfg(not(grasp_native_deform))]
mod native {
    use crate::error::NetError;
    use std::path::Path;

    const WHY: &str = "the profiler needs grasp-net's native build (libtorch's C++ headers)";

    pub fn start() -> Result<(), NetError> {
        Err(NetError::Config(WHY.into()))
    }

    pub fn stop(_trace: Option<&Path>) -> Result<String, NetError> {
        Err(NetError::Config(WHY.into()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::{Kind, Tensor};

    #[test]
    fn summary_lines_parse_and_bad_ones_name_the_line() {
        let ops =
            parse_summary("aten::mm\t[2,3], [3,4]\t2\t3000000\t5000000\naten::add\t\t1\t9000000\t9000000\n")
                .unwrap();
        assert_eq!(ops[0].name, "aten::add");
        assert_eq!((ops[1].calls, ops[1].self_ms, ops[1].total_ms), (2, 3.0, 5.0));
        let e = parse_summary("aten::mm\t[2]\t1\n").unwrap_err().to_string();
        assert!(e.contains("line 1") && e.contains("5 tab-separated"), "{e}");
    }

    #[cfg(grasp_native_deform)]
    #[test]
    fn profiles_a_backward_pass_with_self_times_inside_totals() {
        let x = Tensor::randn([64, 64], (Kind::Float, tch::Device::Cpu)).set_requires_grad(true);
        let trace = std::env::temp_dir().join(format!("grasp-profile-test-{}.json", std::process::id()));
        let ((), ops) = profile(Some(&trace), || x.matmul(&x).relu().sum(Kind::Float).backward()).unwrap();
        let names = by_name(&ops);
        let mm = names.iter().find(|o| o.name == "aten::mm").expect("aten::mm profiled");
        // matmul's forward and its two backward products.
        assert!(mm.calls >= 3, "{mm:?}");
        assert!(names.iter().any(|o| o.name.contains("Backward")), "autograd nodes: {names:?}");
        assert!(ops.iter().all(|o| o.self_ms <= o.total_ms + 1e-9 && o.calls >= 1));
        assert!(ops.iter().any(|o| o.name == "aten::mm" && o.shapes.contains("[64,64]")), "{ops:?}");
        let json = std::fs::read_to_string(&trace).unwrap();
        std::fs::remove_file(&trace).ok();
        assert!(json.contains("aten::mm"), "the Chrome trace names the ops");
        // A second profile in the same process works (the profiler was released).
        assert!(profile(None, || x.relu()).unwrap().1.iter().any(|o| o.name == "aten::relu"));
    }
}
