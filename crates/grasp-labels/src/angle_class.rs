//! Angle classes (eq. 8-9, `SPEC.md`): `K` bins over `[0, pi)`, a Gaussian over the circular bin
//! distance around the labelled class, cut beyond `th`.
use std::f64::consts::PI;

/// The labelled class `k = round(theta / pi * K) mod K` with `theta` taken into `[0, pi)`.
/// Rounding is half away from zero (`f64::round`).
pub fn angle_class(theta: f64, bins: usize) -> usize {
    let t = theta.rem_euclid(PI);
    let k = (t / PI * bins as f64).round() as usize;
    k % bins
}

/// Circular distance between bins `i` and `k` out of `bins`: `min(|i - k|, K - |i - k|)`.
pub fn bin_distance(i: usize, k: usize, bins: usize) -> usize {
    let d = i.abs_diff(k) % bins;
    d.min(bins - d)
}

/// `Theta_i` of eq. 9 for every bin `i`: `exp(-D(i, k)^2 / (2 sigma_a^2))`, 0 when `D > th`.
pub fn angle_vector(k: usize, bins: usize, sigma_a: f64, cutoff_bins: usize) -> Vec<f32> {
    (0..bins)
        .map(|i| {
            let d = bin_distance(i, k, bins);
            if d == 0 {
                1.0
            } else if d > cutoff_bins || sigma_a <= 0.0 {
                // sigma_a <= 0: the Gaussian's limit, a one-hot vector.
                0.0
            } else {
                (-((d * d) as f64) / (2.0 * sigma_a * sigma_a)).exp() as f32
            }
        })
        .collect()
}

/// The angle bin `i` stands for, `i * pi / K`, as a grasp angle in `[-pi/2, pi/2)`.
pub fn bin_angle(position: f64, bins: usize) -> f64 {
    grasp_core::canonical_angle(position * PI / bins as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    #[test]
    fn classes_wrap_at_pi() {
        assert_eq!(angle_class(0.0, 18), 0);
        assert_eq!(angle_class(PI - 1e-6, 18), 0);
        assert_eq!(angle_class(-PI / 18.0, 18), 17);
        assert_eq!(angle_class(80f64.to_radians(), 18), 8);
        // -pi/2 is the same grasp as pi/2: class 9.
        assert_eq!(angle_class(-PI / 2.0, 18), 9);
    }

    #[test]
    fn zero_sigma_is_one_hot() {
        let v = angle_vector(4, 18, 0.0, 3);
        assert_eq!(v.iter().filter(|&&x| x != 0.0).count(), 1);
        assert_eq!(v[4], 1.0);
    }

    #[test]
    fn paper_figure_five() {
        // theta = 80 degrees: k = 8, Theta peaks there, nonzero on 5..=11 only.
        let v = angle_vector(angle_class(80f64.to_radians(), 18), 18, 1.0, 3);
        assert_eq!(v[8], 1.0);
        assert_relative_eq!(v[7], (-0.5f64).exp() as f32);
        assert_relative_eq!(v[11], (-4.5f64).exp() as f32);
        assert!(v[..5].iter().chain(&v[12..]).all(|&x| x == 0.0));
    }

    proptest! {
        #[test]
        fn vector_peaks_at_class_and_is_zero_beyond_cutoff(
            theta in -10.0f64..10.0, sigma in 0.3f64..3.0, th in 0usize..9,
        ) {
            let k = angle_class(theta, 18);
            let v = angle_vector(k, 18, sigma, th);
            prop_assert_eq!(v[k], 1.0);
            for (i, &x) in v.iter().enumerate() {
                let d = bin_distance(i, k, 18);
                prop_assert!(x.is_finite() && (0.0..=1.0).contains(&x));
                if d > th { prop_assert_eq!(x, 0.0); }
                if i != k { prop_assert!(x < 1.0); }
                // Symmetric around k, across the wrap at pi.
                prop_assert_eq!(x, v[(2 * k + 18 - i) % 18]);
            }
            // The labelled class is the one nearest to theta modulo pi.
            let err = grasp_core::angle_diff_mod_pi(bin_angle(k as f64, 18), theta);
            prop_assert!(err <= PI / 36.0 + 1e-9);
        }
    }
}
