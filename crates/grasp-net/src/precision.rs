//! `--precision auto`: bf16 mixed precision only where it is faster than fp32: on CUDA, and on a
//! CPU with AMX-BF16 (training 2.5x faster than fp32 on an AMX Xeon, docs/training.md). fp32
//! elsewhere: libtorch emulates bf16 on CPUs without bf16 instructions at about 2.5x the cost of
//! fp32 (a Skylake-class Xeon, issue 13) and 9-34x on an AVX2-only AMD EPYC (docs/speed.md), and
//! AVX-512-BF16 alone does not pay either: on a Xeon with avx512_bf16 but no AMX, the paper net's
//! training step ran at 0.52-0.77x of fp32 (docs/training.md, "Precision"). A forced
//! `--precision bf16` there is kept, with a warning in its reason.
use std::str::FromStr;

use crate::error::NetError;
use crate::inference::Precision;

/// What the user asked for: a fixed precision, or the machine's best.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PrecisionChoice {
    #[default]
    Auto,
    Fp32,
    Bf16,
}

impl FromStr for PrecisionChoice {
    type Err = NetError;
    fn from_str(s: &str) -> Result<Self, NetError> {
        match s.to_ascii_lowercase().as_str() {
            "auto" => Ok(Self::Auto),
            "fp32" => Ok(Self::Fp32),
            "bf16" => Ok(Self::Bf16),
            _ => {
                Err(NetError::UnknownName { what: "precision", got: s.into(), expected: "auto, fp32, bf16" })
            }
        }
    }
}

/// The precision chosen and the reason, for `doctor` and the run's log.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct PrecisionDecision {
    pub precision: Precision,
    pub reason: String,
}

/// The bf16 flags of a `/proc/cpuinfo` text (first `flags` line), e.g. `["amx_bf16", "avx512_bf16"]`.
pub fn cpu_bf16_flags(cpuinfo: &str) -> Vec<String> {
    let flags = cpuinfo
        .lines()
        .find(|l| l.starts_with("flags"))
        .and_then(|l| l.split_once(':'))
        .map_or("", |(_, v)| v);
    let mut found: Vec<String> = flags
        .split_whitespace()
        .filter(|f| matches!(*f, "avx512_bf16" | "amx_bf16"))
        .map(str::to_string)
        .collect();
    found.sort();
    found.dedup();
    found
}

impl PrecisionChoice {
    /// Resolves `auto` for `device` from the CPU flags in `cpuinfo` (the text of `/proc/cpuinfo`).
    pub fn resolve_with(self, device: tch::Device, cpuinfo: &str) -> PrecisionDecision {
        let decision = |precision: Precision, reason: String| PrecisionDecision { precision, reason };
        let fixed = |p: Precision| decision(p, format!("--precision {}", p.name()));
        let flags = cpu_bf16_flags(cpuinfo);
        // The one test of "bf16 would be slower than fp32", for `auto` and a forced bf16 alike.
        let slow = !device.is_cuda() && !flags.iter().any(|f| f == "amx_bf16");
        let why_slow = if flags.is_empty() {
            "this CPU has neither avx512_bf16 nor amx_bf16 (bf16 would be emulated)".to_string()
        } else {
            format!("this CPU has {} but no amx_bf16 (bf16 measured slower there)", flags.join(", "))
        };
        match self {
            Self::Fp32 => fixed(Precision::Fp32),
            // Honoured, but said: on an AVX2-only AMD EPYC emulated bf16 ran inference 12-34x
            // and training 9x slower than fp32 (docs/speed.md), so a user should know.
            Self::Bf16 if slow => decision(
                Precision::Bf16,
                format!(
                    "--precision bf16; warning: {why_slow}: slower than fp32, \
                     --precision auto would pick fp32"
                ),
            ),
            Self::Bf16 => fixed(Precision::Bf16),
            Self::Auto if device.is_cuda() => {
                decision(Precision::Bf16, "auto: CUDA computes bf16 natively".into())
            }
            Self::Auto if slow => decision(Precision::Fp32, format!("auto: {why_slow}, so fp32")),
            Self::Auto => decision(
                Precision::Bf16,
                format!("auto: this CPU computes bf16 with AMX ({})", flags.join(", ")),
            ),
        }
    }

    /// Resolves `auto` on this machine.
    pub fn resolve(self, device: tch::Device) -> PrecisionDecision {
        let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
        self.resolve_with(device, &info)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::Device;

    const SKYLAKE: &str = "processor\t: 0\nflags\t\t: fpu sse avx2 avx512f avx512bw avx512vl\n";
    const SAPPHIRE: &str = "flags\t\t: avx512f avx512_bf16 amx_bf16 amx_tile amx_int8\n";
    /// The flags of stop 29's Xeon (bf16 instructions, AMX hidden): bf16 trained slower there.
    const NO_AMX: &str = "flags\t\t: avx512f avx512_bf16 avx512_fp16 avx512_vnni avx_vnni\n";

    #[test]
    fn auto_is_fp32_without_native_bf16_and_bf16_with_it() {
        let d = PrecisionChoice::Auto.resolve_with(Device::Cpu, SKYLAKE);
        assert_eq!(d.precision, Precision::Fp32);
        assert!(d.reason.contains("neither"), "{}", d.reason);
        let d = PrecisionChoice::Auto.resolve_with(Device::Cpu, SAPPHIRE);
        assert_eq!(d.precision, Precision::Bf16);
        assert!(d.reason.contains("amx_bf16, avx512_bf16"), "{}", d.reason);
        let d = PrecisionChoice::Auto.resolve_with(Device::Cpu, NO_AMX);
        assert_eq!(d.precision, Precision::Fp32);
        assert!(d.reason.contains("avx512_bf16 but no amx_bf16"), "{}", d.reason);
        assert_eq!(PrecisionChoice::Auto.resolve_with(Device::Cuda(0), SKYLAKE).precision, Precision::Bf16);
    }

    #[test]
    fn fixed_choices_are_kept_and_names_parse() {
        assert_eq!(PrecisionChoice::Fp32.resolve_with(Device::Cpu, SAPPHIRE).precision, Precision::Fp32);
        let forced = PrecisionChoice::Bf16.resolve_with(Device::Cpu, SKYLAKE);
        assert_eq!(forced.precision, Precision::Bf16);
        assert!(forced.reason.contains("warning") && forced.reason.contains("emulated"), "{}", forced.reason);
        let forced = PrecisionChoice::Bf16.resolve_with(Device::Cpu, NO_AMX);
        assert_eq!(forced.precision, Precision::Bf16);
        assert!(
            forced.reason.contains("warning") && forced.reason.contains("no amx_bf16"),
            "{}",
            forced.reason
        );
        for (device, info) in [(Device::Cpu, SAPPHIRE), (Device::Cuda(0), SKYLAKE)] {
            let native = PrecisionChoice::Bf16.resolve_with(device, info);
            assert_eq!(native.reason, "--precision bf16", "{device:?}");
        }
        assert_eq!("AUTO".parse::<PrecisionChoice>().unwrap(), PrecisionChoice::Auto);
        assert!("fp16".parse::<PrecisionChoice>().is_err());
        assert!(cpu_bf16_flags("flags : avx512_bf16x").is_empty());
    }
}
