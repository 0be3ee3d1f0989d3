//! Our deformable convolution against torchvision's (`shared/fixtures/deform_conv`). The
//! reference values were made by `../shared/fixtures/make_deform_fixtures.py`.
use grasp_net::deform::fixtures::{check_case, default_dir, load_dir, TOLERANCE};
use tch::Device;

#[test]
fn every_fixture_matches_torchvision_forward_and_gradients() {
    let dir = default_dir();
    assert!(
        dir.is_dir(),
        "deform fixtures not found at {} (set GRASP_DEFORM_FIXTURES or GRASP_SHARED)",
        dir.display()
    );
    let cases = load_dir(&dir).unwrap_or_else(|e| panic!("loading fixtures: {e}"));
    assert!(cases.len() >= 6, "expected the 6 shared cases, found {}", cases.len());
    let mut with_mask = 0;
    for case in &cases {
        with_mask += usize::from(case.mask.is_some());
        let r = check_case(case, Device::Cpu).unwrap_or_else(|e| panic!("{}: {e}", case.name));
        assert!(r.rel_error_output <= TOLERANCE, "{}: output rel error {}", r.name, r.rel_error_output);
        for (what, e) in &r.rel_error_grads {
            assert!(*e <= TOLERANCE, "{}: grad {what} rel error {e}", r.name);
        }
        let expected_grads = if case.mask.is_some() { 5 } else { 4 };
        assert_eq!(r.rel_error_grads.len(), expected_grads, "{}", r.name);
    }
    assert!(with_mask >= 1, "the fixtures should include a modulated (DCNv2) case");
}

#[test]
fn a_broken_fixture_is_reported_with_its_path() {
    let dir = std::env::temp_dir().join(format!("grasp-net-bad-fixture-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.json");
    std::fs::write(&path, "{\"stride\": [1, 1], \"padding\": [1]}").unwrap();
    let err = load_dir(&dir).err().expect("a broken fixture must fail").to_string();
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(err.contains("bad.json"), "{err}");
}
