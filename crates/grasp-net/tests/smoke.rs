//! The libtorch link works: a tiny conv runs forward and backward through tch.
use tch::{Device, Kind, Tensor};

#[test]
fn conv_forward_and_backward_through_tch() {
    let x = Tensor::ones([1, 2, 5, 5], (Kind::Float, Device::Cpu));
    let w = Tensor::ones([3, 2, 3, 3], (Kind::Float, Device::Cpu)).set_requires_grad(true);
    let y = x.conv2d(&w, None::<&Tensor>, [1, 1], [1, 1], [1, 1], 1);
    assert_eq!(y.size(), [1, 3, 5, 5]);
    // Centre pixel: 2 channels x 9 taps of 1 * 1.
    assert_eq!(y.double_value(&[0, 0, 2, 2]), 18.0);
    y.sum(Kind::Float).backward();
    // d(sum y)/dw[o, c, 1, 1] counts the output pixels (all 25 see the centre tap).
    let g = w.grad();
    assert_eq!(g.size(), [3, 2, 3, 3]);
    assert_eq!(g.double_value(&[0, 0, 1, 1]), 25.0);
    // A corner tap sees a 4 x 4 block of the padded input.
    assert_eq!(g.double_value(&[2, 1, 0, 0]), 16.0);
}
