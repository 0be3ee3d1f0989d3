//! GR-ConvNet3 files in the official layout (random weights, written by the official classes
//! with the provisioned PyTorch: `python/official_grconvnet.py`) import into checkpoints
//! that give PyTorch's outputs; wrong keys and shapes are named.
use grasp_dataset::InputMode;
use grasp_infer::Predictor;
use grasp_net::Precision;
use grasp_train::grconvnet_import::{
    import_grconvnet, python_command, read_torch_file, torch_python_path, ImportRequest,
};
use grasp_train::Checkpoint;
use std::path::Path;
use tch::{Device, Tensor};

/// Runs python3 with the provisioned torch; never skips: without it the test fails and says why.
fn python(args: &[&std::ffi::OsStr]) {
    let mut cmd = python_command();
    cmd.args(args);
    let out = cmd.output().unwrap_or_else(|e| {
        panic!(
            "cannot run {:?} ({e}): these tests need Python 3 and the PyTorch of `cargo xtask libtorch`",
            cmd.get_program()
        )
    });
    assert!(
        out.status.success(),
        "python3 failed (torch looked for on PYTHONPATH={:?}; `cargo xtask test` provisions it, or set LIBTORCH): {}",
        torch_python_path(),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn write_official(dir: &Path, channel_size: i64, inputs: i64, size: i64) {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("python/official_grconvnet.py");
    let [c, i, s] = [channel_size, inputs, size].map(|v| v.to_string());
    python(&[script.as_os_str(), dir.as_os_str(), c.as_ref(), i.as_ref(), s.as_ref()]);
}

fn max_diff(a: &Tensor, b: &Tensor) -> f64 {
    assert_eq!(a.size(), b.size());
    (a - b).abs().max().double_value(&[])
}

#[test]
fn pickled_model_and_state_dict_import_and_give_pytorchs_outputs() {
    let dir = tempfile::tempdir().unwrap();
    write_official(dir.path(), 16, 4, 32);
    let (io, _) = read_torch_file(&dir.path().join("io.pt"), dir.path()).unwrap();
    let x = &io["x"];
    for (file, read) in [
        ("model", "pickled model (inference.models.grconvnet3.GenerativeResnet)"),
        ("state.pth", "state dict"),
    ] {
        let out = dir.path().join(format!("ckpt-{file}"));
        let req = ImportRequest { weights: dir.path().join(file), out: out.clone(), input: None };
        let done = import_grconvnet(&req).unwrap();
        assert_eq!((done.read.as_str(), done.channel_size, done.input), (read, 16, InputMode::Rgbd));
        let ck = Checkpoint::open(&out).unwrap();
        assert_eq!(ck.meta.net.model, grasp_net::ModelKind::GrConvNet);
        assert_eq!(ck.meta.decode.width_max_px, 112.0, "decodes with the training scale S/2");
        // The training graph in eval mode, and the inference path eval/predict use (folded BN).
        let (_vs, net) = ck.load_model(Device::Cpu).unwrap();
        let fast = Predictor::from_checkpoint(&ck.model, Device::Cpu, Precision::Fp32).unwrap();
        for got in [net.forward_t(x, false), fast.forward(x)] {
            let s = got.full();
            let pairs = [
                (&s.quality, "pos"),
                (s.cos2.as_ref().unwrap(), "cos"),
                (s.sin2.as_ref().unwrap(), "sin"),
                (&s.width, "width"),
            ];
            for (ours, key) in pairs {
                let d = max_diff(ours, &io[key]);
                assert!(d < 1e-4, "{file}: {key} differs from PyTorch by {d}");
            }
        }
        // A second import into the same folder is refused rather than overwriting.
        let e = import_grconvnet(&req).unwrap_err().to_string();
        assert!(e.contains("already holds a checkpoint"), "{e}");
    }
}

#[test]
fn a_depth_only_model_is_recognised_and_a_wrong_input_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    write_official(dir.path(), 8, 1, 16);
    let weights = dir.path().join("state.pth");
    let req =
        ImportRequest { weights: weights.clone(), out: dir.path().join("d"), input: Some(InputMode::Depth) };
    let done = import_grconvnet(&req).unwrap();
    assert_eq!((done.channel_size, done.input), (8, InputMode::Depth));
    let bad = ImportRequest { out: dir.path().join("rgbd"), input: Some(InputMode::Rgbd), ..req };
    let e = import_grconvnet(&bad).unwrap_err().to_string();
    assert!(e.contains("state.pth") && e.contains("conv1.weight") && e.contains("--input"), "{e}");
}

#[test]
fn a_wrong_key_or_shape_is_named_with_the_file() {
    let dir = tempfile::tempdir().unwrap();
    write_official(dir.path(), 8, 4, 16);
    let d = dir.path();
    let edit = "import sys, torch\n\
        sd = torch.load(sys.argv[1])\n\
        sd['res3.conv2.kernel'] = sd.pop('res3.conv2.weight')\n\
        torch.save(sd, sys.argv[2])\n\
        sd = torch.load(sys.argv[1])\n\
        sd['pos_output.weight'] = torch.zeros(1, 8, 3, 3)\n\
        torch.save(sd, sys.argv[3])\n";
    let (src, renamed, reshaped) = (d.join("state.pth"), d.join("renamed.pth"), d.join("reshaped.pth"));
    python(&["-c".as_ref(), edit.as_ref(), src.as_os_str(), renamed.as_os_str(), reshaped.as_os_str()]);
    let import = |file: &Path, out: &str| {
        let req = ImportRequest { weights: file.to_path_buf(), out: d.join(out), input: None };
        import_grconvnet(&req).unwrap_err().to_string()
    };
    let e = import(&renamed, "a");
    assert!(
        e.contains("renamed.pth") && e.contains("key res3.conv2.weight is missing") && e.contains("1 more"),
        "{e}"
    );
    let e = import(&reshaped, "b");
    assert!(e.contains("reshaped.pth") && e.contains("key pos_output.weight has shape [1, 8, 3, 3]"), "{e}");
    assert!(
        !d.join("a/best.json").exists() && !d.join("b/best.json").exists(),
        "wrote a checkpoint after an error"
    );
    // Not a PyTorch file at all.
    std::fs::write(d.join("junk.pt"), b"not a pickle").unwrap();
    let e = import(&d.join("junk.pt"), "c");
    assert!(e.contains("junk.pt") && e.contains("PyTorch reader failed"), "{e}");
}
