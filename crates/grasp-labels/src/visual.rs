//! Maps as 8-bit pictures for people to look at (`grasp encode-labels`).
use ndarray::{Array2, Array3, ArrayView2, ArrayView3, Axis};

/// A `[0, 1]` map as grey levels (0 black, 1 white; values outside clipped, NaN black).
pub fn gray(map: ArrayView2<f32>) -> Array2<u8> {
    map.mapv(to_byte)
}

/// The angle-class maps as an `H x W x 3` RGB picture: hue = the arg-max bin (bin `i` at
/// `360 i / K` degrees, so the hue wheel is the half turn of grasp angles), brightness = its
/// value, full saturation. Black where no class is lit.
pub fn angle_rgb(angle: ArrayView3<f32>) -> Array3<u8> {
    let (bins, h, w) = angle.dim();
    let mut out = Array3::zeros((h, w, 3));
    if bins == 0 {
        return out;
    }
    for ((row, col), lane) in angle.lanes(Axis(0)).into_iter().enumerate().map(|(i, l)| ((i / w, i % w), l)) {
        let (best, value) =
            lane.iter().enumerate().fold(
                (0, f32::NEG_INFINITY),
                |(bi, bv), (i, &v)| {
                    if v > bv {
                        (i, v)
                    } else {
                        (bi, bv)
                    }
                },
            );
        let rgb = hsv_to_rgb(best as f32 / bins as f32, value.clamp(0.0, 1.0));
        for (c, &v) in rgb.iter().enumerate() {
            out[[row, col, c]] = to_byte(v);
        }
    }
    out
}

fn to_byte(v: f32) -> u8 {
    if v.is_nan() {
        0
    } else {
        (v.clamp(0.0, 1.0) * 255.0).round() as u8
    }
}

/// Fully saturated colour of hue `h` in `[0, 1)` turns and value `v`.
fn hsv_to_rgb(h: f32, v: f32) -> [f32; 3] {
    let sector = h * 6.0;
    let i = sector.floor() as i32 % 6;
    let f = sector - sector.floor();
    let (p, q, t) = (0.0, v * (1.0 - f), v * f);
    match i {
        0 => [v, t, p],
        1 => [q, v, p],
        2 => [p, v, t],
        3 => [p, q, v],
        4 => [t, p, v],
        _ => [v, p, q],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hue_follows_the_arg_max_bin_and_brightness_its_value() {
        let mut a = Array3::<f32>::zeros((18, 2, 3));
        a[[0, 0, 0]] = 1.0; // red
        a[[6, 0, 1]] = 0.5; // a third of the wheel: green, half bright
        a[[12, 1, 2]] = 1.0; // two thirds: blue
        a[[11, 1, 2]] = 0.6;
        let img = angle_rgb(a.view());
        assert_eq!(img.slice(ndarray::s![0, 0, ..]).to_vec(), vec![255, 0, 0]);
        assert_eq!(img.slice(ndarray::s![0, 1, ..]).to_vec(), vec![0, 128, 0]);
        assert_eq!(img.slice(ndarray::s![1, 2, ..]).to_vec(), vec![0, 0, 255]);
        assert_eq!(img.slice(ndarray::s![1, 0, ..]).to_vec(), vec![0, 0, 0]);
    }

    #[test]
    fn gray_clips() {
        let m = ndarray::arr2(&[[0.0f32, 0.5, 1.0, 2.0, -1.0, f32::NAN]]);
        assert_eq!(gray(m.view()).into_raw_vec_and_offset().0, vec![0, 128, 255, 255, 0, 0]);
    }
}
