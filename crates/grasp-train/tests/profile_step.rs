//! `grasp bench-train --profile` (library: `bench_profile::profile_train`): a profiled training
//! step names the ops that ran, with self times that add up inside the step, and writes a trace.
use grasp_net::ModelKind;
use grasp_train::bench_profile::profile_train;
use grasp_train::BenchTrainConfig;

#[test]
fn a_profiled_step_names_its_ops_and_writes_a_trace() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = BenchTrainConfig {
        models: vec![ModelKind::Paper],
        precisions: vec![grasp_net::Precision::Fp32],
        size: 32,
        batch: 2,
        iters: 2,
        warmup: 1,
        synth_images: 2,
        ..Default::default()
    };
    let profiles = match profile_train(&cfg, Some(dir.path())) {
        Ok(p) => p,
        // Without the native build there is no profiler, and it must say so.
        Err(e) if !grasp_net::deform::fused_kernel_built() => {
            assert!(e.to_string().contains("native build"), "{e}");
            return;
        }
        Err(e) => panic!("{e}"),
    };
    assert_eq!(profiles.len(), 1);
    let p = &profiles[0];
    assert_eq!((p.model.as_str(), p.precision.as_str(), p.steps), ("paper", "fp32", 2));
    let names: Vec<&str> = p.by_name.iter().map(|o| o.name.as_str()).collect();
    for op in
        ["grasp::conv3x3", "grasp::deform_columns", "aten::convolution_backward", "aten::native_batch_norm"]
    {
        assert!(names.contains(&op), "{op} not among {names:?}");
    }
    // Self times are disjoint slices of the profiled steps.
    let self_ms: f64 = p.by_name.iter().map(|o| o.self_ms).sum();
    assert!(
        self_ms > 0.0 && self_ms <= p.step_ms * 1.02,
        "{self_ms} ms of self time in {} ms steps",
        p.step_ms
    );
    assert!(p.by_name.windows(2).all(|w| w[0].self_ms >= w[1].self_ms), "largest first");
    let by_shape: f64 = p.by_shape.iter().map(|o| o.self_ms).sum();
    assert!((by_shape - self_ms).abs() < 1e-6 * self_ms.max(1.0), "{by_shape} against {self_ms}");
    let trace = std::fs::read_to_string(p.trace.as_ref().expect("a trace was asked for")).unwrap();
    let json: serde_json::Value = serde_json::from_str(&trace).expect("the trace is JSON");
    assert!(json["traceEvents"].as_array().is_some_and(|e| !e.is_empty()), "Chrome trace events");
}
