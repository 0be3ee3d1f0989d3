//! Checks [`deform_conv2d`] against torchvision reference cases (`shared/fixtures/deform_conv`).
//!
//! A case holds the inputs, torchvision's output, and the gradients of
//! `loss = sum(output * grad_output)` with respect to input, offset, weight, bias and mask. We run
//! the same forward and backward in f64 and compare with the relative error
//! `max|ours - ref| / max(1, max|ref|)`.
use std::path::{Path, PathBuf};

use serde_json::Value;
use tch::{Device, Kind, Tensor};

use super::op::{deform_conv2d, ConvGeometry};
use crate::error::NetError;

/// Largest accepted relative error, for the output and for every gradient.
pub const TOLERANCE: f64 = 1e-4;

/// The fixture folder: `$GRASP_DEFORM_FIXTURES`, else `$GRASP_SHARED/fixtures/deform_conv`, else
/// the repository's sibling `shared/` folder.
pub fn default_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("GRASP_DEFORM_FIXTURES") {
        return PathBuf::from(dir);
    }
    let shared = std::env::var_os("GRASP_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared")));
    shared.join("fixtures").join("deform_conv")
}

/// One reference case, all tensors f64 on the CPU.
pub struct FixtureCase {
    pub name: String,
    pub path: PathBuf,
    pub geometry: ConvGeometry,
    pub offset_groups: i64,
    pub input: Tensor,
    pub offset: Tensor,
    pub weight: Tensor,
    pub bias: Tensor,
    pub mask: Option<Tensor>,
    pub output: Tensor,
    pub grad_output: Tensor,
    pub grad_input: Tensor,
    pub grad_offset: Tensor,
    pub grad_weight: Tensor,
    pub grad_bias: Tensor,
    pub grad_mask: Option<Tensor>,
}

struct Reader<'a> {
    path: &'a Path,
    doc: Value,
}

impl Reader<'_> {
    fn err(&self, message: String) -> NetError {
        NetError::Fixture { path: self.path.to_path_buf(), message }
    }

    fn get(&self, key: &str) -> Result<&Value, NetError> {
        self.doc.get(key).ok_or_else(|| self.err(format!("missing key {key:?}")))
    }

    fn pair(&self, key: &str) -> Result<[i64; 2], NetError> {
        let v = self.get(key)?;
        let ints: Option<Vec<i64>> = v.as_array().map(|a| a.iter().filter_map(Value::as_i64).collect());
        match ints.as_deref() {
            Some(&[a, b]) if v.as_array().is_some_and(|a| a.len() == 2) => Ok([a, b]),
            _ => Err(self.err(format!("key {key:?}: expected a pair of integers, got {v}"))),
        }
    }

    fn tensor_opt(&self, key: &str) -> Result<Option<Tensor>, NetError> {
        let v = self.get(key)?;
        if v.is_null() {
            return Ok(None);
        }
        let shape: Option<Vec<i64>> =
            v.get("shape").and_then(Value::as_array).map(|a| a.iter().filter_map(Value::as_i64).collect());
        let data: Option<Vec<f64>> =
            v.get("data").and_then(Value::as_array).map(|a| a.iter().filter_map(Value::as_f64).collect());
        let (Some(shape), Some(data)) = (shape, data) else {
            return Err(self.err(format!("key {key:?}: expected {{\"shape\": [ints], \"data\": [numbers]}}")));
        };
        let expected: i64 = shape.iter().product();
        let listed = v["data"].as_array().map_or(0, Vec::len);
        if data.len() != listed || expected != data.len() as i64 {
            return Err(self.err(format!(
                "key {key:?}: shape {shape:?} needs {expected} numbers, data has {listed} entries ({} numeric)",
                data.len()
            )));
        }
        Ok(Some(Tensor::from_slice(&data).view(shape.as_slice())))
    }

    fn tensor(&self, key: &str) -> Result<Tensor, NetError> {
        self.tensor_opt(key)?.ok_or_else(|| self.err(format!("key {key:?} is null, expected a tensor")))
    }
}

/// Reads one case file.
pub fn load_case(path: &Path) -> Result<FixtureCase, NetError> {
    let text =
        std::fs::read_to_string(path).map_err(|source| NetError::Io { path: path.to_path_buf(), source })?;
    let doc: Value = serde_json::from_str(&text)
        .map_err(|e| NetError::Fixture { path: path.to_path_buf(), message: format!("invalid JSON: {e}") })?;
    let r = Reader { path, doc };
    let name = r.get("name").ok().and_then(Value::as_str).map_or_else(
        || path.file_stem().map_or_else(String::new, |s| s.to_string_lossy().into_owned()),
        str::to_owned,
    );
    let offset_groups = r
        .get("offset_groups")?
        .as_i64()
        .filter(|&g| g >= 1)
        .ok_or_else(|| r.err("key \"offset_groups\": expected a positive integer".into()))?;
    let case = FixtureCase {
        name,
        path: path.to_path_buf(),
        geometry: ConvGeometry {
            stride: r.pair("stride")?,
            padding: r.pair("padding")?,
            dilation: r.pair("dilation")?,
        },
        offset_groups,
        input: r.tensor("input")?,
        offset: r.tensor("offset")?,
        weight: r.tensor("weight")?,
        bias: r.tensor("bias")?,
        mask: r.tensor_opt("mask")?,
        output: r.tensor("output")?,
        grad_output: r.tensor("grad_output")?,
        grad_input: r.tensor("grad_input")?,
        grad_offset: r.tensor("grad_offset")?,
        grad_weight: r.tensor("grad_weight")?,
        grad_bias: r.tensor("grad_bias")?,
        grad_mask: r.tensor_opt("grad_mask")?,
    };
    if case.mask.is_some() != case.grad_mask.is_some() {
        return Err(r.err("\"mask\" and \"grad_mask\" must both be tensors or both be null".into()));
    }
    let w = case.weight.size();
    let expected_offset_channels = 2 * offset_groups * w.get(2).unwrap_or(&0) * w.get(3).unwrap_or(&0);
    if case.offset.size().get(1) != Some(&expected_offset_channels) {
        return Err(r.err(format!(
            "offset has shape {:?}, expected {expected_offset_channels} channels for {offset_groups} offset groups",
            case.offset.size()
        )));
    }
    Ok(case)
}

/// All `*.json` cases in `dir`, sorted by file name. An empty folder is an error.
pub fn load_dir(dir: &Path) -> Result<Vec<FixtureCase>, NetError> {
    let entries =
        std::fs::read_dir(dir).map_err(|source| NetError::Io { path: dir.to_path_buf(), source })?;
    let mut paths = Vec::new();
    for entry in entries {
        let path = entry.map_err(|source| NetError::Io { path: dir.to_path_buf(), source })?.path();
        if path.extension().is_some_and(|e| e == "json") {
            paths.push(path);
        }
    }
    paths.sort();
    if paths.is_empty() {
        return Err(NetError::Fixture { path: dir.to_path_buf(), message: "no *.json fixture files".into() });
    }
    paths.iter().map(|p| load_case(p)).collect()
}

/// `max|ours - reference| / max(1, max|reference|)`; infinite when the shapes differ.
pub fn rel_error(ours: &Tensor, reference: &Tensor) -> f64 {
    if ours.size() != reference.size() {
        return f64::INFINITY;
    }
    let ours = ours.to_device(Device::Cpu).to_kind(Kind::Double);
    let reference = reference.to_device(Device::Cpu).to_kind(Kind::Double);
    if reference.numel() == 0 {
        return 0.0;
    }
    let diff = (ours - &reference).abs().max().double_value(&[]);
    let scale = reference.abs().max().double_value(&[]).max(1.0);
    if diff.is_nan() {
        f64::INFINITY
    } else {
        diff / scale
    }
}

/// Errors of one case: the output, and each gradient by name.
#[derive(Clone, Debug, serde::Serialize)]
pub struct CaseResult {
    pub name: String,
    pub rel_error_output: f64,
    /// `(tensor name, relative error)` for input, offset, weight, bias and (if any) mask.
    pub rel_error_grads: Vec<(String, f64)>,
}

impl CaseResult {
    pub fn max_grad_error(&self) -> f64 {
        self.rel_error_grads.iter().map(|(_, e)| *e).fold(0.0, f64::max)
    }
}

/// Runs one case on `device` in f64: forward, then backward of `sum(output * grad_output)`.
pub fn check_case(case: &FixtureCase, device: Device) -> Result<CaseResult, NetError> {
    let leaf = |t: &Tensor| t.to_device(device).detach().set_requires_grad(true);
    let input = leaf(&case.input);
    let offset = leaf(&case.offset);
    let weight = leaf(&case.weight);
    let bias = leaf(&case.bias);
    let mask = case.mask.as_ref().map(leaf);
    let output = deform_conv2d(&input, &offset, &weight, Some(&bias), mask.as_ref(), &case.geometry)
        .map_err(|e| NetError::Fixture { path: case.path.clone(), message: e.to_string() })?;
    let loss = (&output * case.grad_output.to_device(device)).sum(Kind::Double);
    loss.backward();
    let mut grads = vec![
        ("input".to_string(), rel_error(&input.grad(), &case.grad_input)),
        ("offset".to_string(), rel_error(&offset.grad(), &case.grad_offset)),
        ("weight".to_string(), rel_error(&weight.grad(), &case.grad_weight)),
        ("bias".to_string(), rel_error(&bias.grad(), &case.grad_bias)),
    ];
    if let (Some(m), Some(reference)) = (&mask, &case.grad_mask) {
        grads.push(("mask".to_string(), rel_error(&m.grad(), reference)));
    }
    Ok(CaseResult {
        name: case.name.clone(),
        rel_error_output: rel_error(&output, &case.output),
        rel_error_grads: grads,
    })
}

/// Summary over a folder of cases.
#[derive(Clone, Debug, serde::Serialize)]
pub struct CheckSummary {
    pub cases: usize,
    pub max_rel_error_output: f64,
    pub max_rel_error_grad: f64,
    pub results: Vec<CaseResult>,
}

impl CheckSummary {
    /// Every output and every gradient within [`TOLERANCE`].
    pub fn passed(&self) -> bool {
        self.max_rel_error_output <= TOLERANCE && self.max_rel_error_grad <= TOLERANCE
    }
}

/// Loads and checks every case in `dir`.
pub fn check_dir(dir: &Path, device: Device) -> Result<CheckSummary, NetError> {
    let cases = load_dir(dir)?;
    let results = cases.iter().map(|c| check_case(c, device)).collect::<Result<Vec<_>, _>>()?;
    Ok(CheckSummary {
        cases: results.len(),
        max_rel_error_output: results.iter().map(|r| r.rel_error_output).fold(0.0, f64::max),
        max_rel_error_grad: results.iter().map(CaseResult::max_grad_error).fold(0.0, f64::max),
        results,
    })
}
