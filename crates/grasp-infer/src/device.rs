//! Where a command runs: `--device` and the `device` of saved configurations.
use crate::error::{InferError, Result};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::str::FromStr;

/// `cpu`, `cuda` (device 0) or `cuda:N`, read by [`grasp_net::parse_device_name`], the one device
/// parser of every command. Saved as that text (`cuda` for device 0, as before `cuda:N` existed).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum DeviceKind {
    Cpu,
    /// The CUDA device of this index.
    Cuda(usize),
}

impl DeviceKind {
    /// The tch device; the GPU must be present when asked for.
    pub fn device(self) -> Result<tch::Device> {
        grasp_net::check_device(self.unchecked())
            // "--device cuda:1: libtorch sees 0 CUDA device(s) (check `grasp doctor`)".
            .map_err(|e| InferError::Config(format!("--{e} (check `grasp doctor`)")))
    }

    fn unchecked(self) -> tch::Device {
        match self {
            DeviceKind::Cpu => tch::Device::Cpu,
            DeviceKind::Cuda(i) => tch::Device::Cuda(i),
        }
    }
}

impl std::fmt::Display for DeviceKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&grasp_net::device_name(self.unchecked()))
    }
}

impl FromStr for DeviceKind {
    type Err = InferError;
    fn from_str(s: &str) -> Result<Self> {
        match grasp_net::parse_device_name(s)? {
            tch::Device::Cuda(i) => Ok(DeviceKind::Cuda(i)),
            // The parser gives the CPU or a CUDA device, nothing else.
            _ => Ok(DeviceKind::Cpu),
        }
    }
}

impl Serialize for DeviceKind {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for DeviceKind {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_device_0_keeps_its_old_name() {
        for (text, kind) in
            [("cpu", DeviceKind::Cpu), ("cuda", DeviceKind::Cuda(0)), ("cuda:3", DeviceKind::Cuda(3))]
        {
            assert_eq!(text.parse::<DeviceKind>().unwrap(), kind);
            assert_eq!(kind.to_string(), text);
            let json = serde_json::to_string(&kind).unwrap();
            assert_eq!(json, format!("{text:?}"));
            assert_eq!(serde_json::from_str::<DeviceKind>(&json).unwrap(), kind);
        }
        assert_eq!("CUDA:0".parse::<DeviceKind>().unwrap(), DeviceKind::Cuda(0));
    }

    #[test]
    fn unknown_names_are_refused_with_the_choices() {
        for bad in ["gpu", "cuda:", "cuda:x", "cuda:-1", ""] {
            let e = bad.parse::<DeviceKind>().unwrap_err().to_string();
            assert!(e.contains("cpu, cuda, cuda:N"), "{bad:?}: {e}");
            assert!(serde_json::from_str::<DeviceKind>(&format!("{bad:?}")).is_err());
        }
    }

    #[test]
    fn the_cpu_is_always_there_and_a_missing_gpu_is_an_error() {
        assert_eq!(DeviceKind::Cpu.device().unwrap(), tch::Device::Cpu);
        let past = tch::Cuda::device_count() as usize;
        let e = DeviceKind::Cuda(past).device().unwrap_err().to_string();
        assert!(e.contains("CUDA device(s)") && e.contains("grasp doctor"), "{e}");
    }
}
