use super::*;

/// `max|a - b| / max|b|`: relative to the reference's own scale, without the floor of 1 of
/// `crate::deform::fixtures::rel_error` (these convolutions' outputs are well below 1).
pub(crate) fn rel_error(a: &Tensor, b: &Tensor) -> f64 {
    f64::try_from((a - b).abs().max()).unwrap() / f64::try_from(b.abs().max()).unwrap()
}

/// A random stride-1 "same" convolution and oneDNN's output for it: the reference of the fast
/// forms' tests (here and `crate::fftconv`).
pub(crate) struct ConvCase {
    pub weight: Tensor,
    pub bias: Option<Tensor>,
    pub x: Tensor,
    pub direct: Tensor,
}

impl ConvCase {
    pub fn random(cout: i64, cin: i64, kernel: i64, batch: i64, h: i64, w: i64, bias: bool) -> Self {
        let opts = (Kind::Float, Device::Cpu);
        let weight = Tensor::randn([cout, cin, kernel, kernel], opts) / (kernel * kernel * cin) as f64;
        let bias = bias.then(|| Tensor::randn([cout], opts));
        let x = Tensor::randn([batch, cin, h, w], opts);
        let pad = (kernel - 1) / 2;
        let direct = x.conv2d(&weight, bias.as_ref(), [1, 1], [pad, pad], [1, 1], 1);
        Self { weight, bias, x, direct }
    }
}

/// The transform identity itself, in f64, for both tile sizes: 1-D F(m, 3) of random data
/// equals the direct correlation (a wrong `B^T` entry fails here, whatever the net does).
#[test]
fn transforms_compute_a_correlation() {
    for tr in [&F4, &F3] {
        let n = tr.n();
        let (at, g) = tr.at_g();
        let bt = Tensor::from_slice(tr.bt).view([n, n]);
        let d = Tensor::randn([n], (Kind::Double, Device::Cpu));
        let k = Tensor::randn([3], (Kind::Double, Device::Cpu));
        let y = at.mv(&(g.mv(&k) * bt.mv(&d)));
        let direct = Tensor::stack(
            &(0..tr.m).map(|i| (d.narrow(0, i, 3) * &k).sum(Kind::Double)).collect::<Vec<_>>(),
            0,
        );
        assert!(rel_error(&y, &direct) < 1e-12, "F({}, 3): {y} vs {direct}", tr.m);
    }
}

fn check(cout: i64, cin: i64, kernel: i64, batch: i64, h: i64, w: i64, bias: bool) {
    let opts = (Kind::Float, Device::Cpu);
    let ConvCase { weight, bias: b, x, direct } = ConvCase::random(cout, cin, kernel, batch, h, w, bias);
    let wg = Winograd::new(&weight, b.as_ref());
    if native::BUILT {
        // The fused kernels really run (forward would fall back to ops on an error).
        let geom = wg.geometry([batch, h, w]);
        let v = native::input(&x, &geom, &wg.bt).expect("the fused input transform");
        let bad = native::output(&v, &Tensor::zeros([cout + 1], opts), &geom, &wg.at);
        assert!(bad.unwrap_err().contains("do not match"), "a shape mismatch is an error");
    }
    // The libtorch-op transforms, and the fused kernels where they were built.
    for fused in [false, native::BUILT] {
        let y = wg.forward_with(&x, fused);
        assert_eq!(y.size(), direct.size());
        let err = rel_error(&y, &direct);
        assert!(err < 2e-5, "{cout}x{cin}x{kernel}x{kernel} on {batch}x{h}x{w}, fused {fused}: {err}");
    }
}

#[test]
fn matches_a_direct_3x3_convolution() {
    tch::manual_seed(0);
    check(16, 16, 3, 1, 56, 56, true);
    // Sizes that are not multiples of the tile, more than one image, no bias.
    check(24, 17, 3, 2, 13, 10, false);
    check(16, 32, 3, 3, 1, 5, true);
}

#[test]
fn matches_a_direct_9x9_convolution() {
    tch::manual_seed(1);
    check(16, 16, 9, 1, 29, 29, true);
    check(17, 20, 9, 2, 10, 14, false);
    check(16, 16, 9, 1, 3, 2, true);
}

#[test]
fn fits_only_what_it_computes() {
    let one = [1, 1];
    assert!(Winograd::fits(&[128, 128, 3, 3], one, one, one));
    assert!(Winograd::fits(&[64, 128, 3, 3], one, one, one));
    assert!(!Winograd::fits(&[64, 64, 3, 3], one, one, one), "too narrow for a 3x3");
    assert!(!Winograd::fits(&[16, 48, 3, 3], one, one, one), "too narrow for a 3x3");
    assert!(Winograd::fits(&[32, 32, 9, 9], one, [4, 4], one));
    assert!(!Winograd::fits(&[128, 128, 3, 3], [2, 2], one, one), "stride 2");
    assert!(!Winograd::fits(&[128, 128, 3, 3], one, [0, 0], one), "valid padding");
    assert!(!Winograd::fits(&[128, 128, 3, 3], one, [2, 2], [2, 2]), "dilation");
    assert!(!Winograd::fits(&[32, 4, 9, 9], [1, 1], [4, 4], [1, 1]), "4 input channels");
    assert!(!Winograd::fits(&[32, 32, 4, 4], [1, 1], [1, 1], [1, 1]), "4x4 kernel");
    assert!(!Winograd::fits(&[32, 32, 3], [1, 1], [1, 1], [1, 1]), "not a conv weight");
}
