use std::f64::consts::{FRAC_PI_2, PI};

/// `theta` taken into the canonical range `[-pi/2, pi/2)` (a grasp is symmetric under pi).
pub fn canonical_angle(theta: f64) -> f64 {
    let t = (theta + FRAC_PI_2).rem_euclid(PI) - FRAC_PI_2;
    // rem_euclid can return exactly PI for tiny negative inputs through rounding.
    if t >= FRAC_PI_2 {
        t - PI
    } else {
        t
    }
}

/// Smallest angle between two grasp axes modulo pi, in `[0, pi/2]`.
pub fn angle_diff_mod_pi(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(PI);
    d.min(PI - d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    #[test]
    fn canonical_range_edges() {
        assert_relative_eq!(canonical_angle(FRAC_PI_2), -FRAC_PI_2);
        assert_relative_eq!(canonical_angle(-FRAC_PI_2), -FRAC_PI_2);
        assert_relative_eq!(canonical_angle(PI), 0.0, epsilon = 1e-15);
        assert_relative_eq!(canonical_angle(0.3 + 5.0 * PI), 0.3, epsilon = 1e-12);
    }

    #[test]
    fn diff_wraps_at_pi() {
        assert_relative_eq!(angle_diff_mod_pi(0.05, PI - 0.05), 0.1, epsilon = 1e-12);
        assert_relative_eq!(angle_diff_mod_pi(0.0, FRAC_PI_2), FRAC_PI_2, epsilon = 1e-12);
    }

    proptest! {
        #[test]
        fn canonical_is_in_range_and_equivalent(t in -100.0f64..100.0) {
            let c = canonical_angle(t);
            prop_assert!((-FRAC_PI_2..FRAC_PI_2).contains(&c));
            prop_assert!(angle_diff_mod_pi(c, t) < 1e-9);
        }

        #[test]
        fn diff_is_symmetric_and_bounded(a in -10.0f64..10.0, b in -10.0f64..10.0) {
            let d = angle_diff_mod_pi(a, b);
            prop_assert!((0.0..=FRAC_PI_2 + 1e-12).contains(&d));
            prop_assert!((d - angle_diff_mod_pi(b, a)).abs() < 1e-12);
            prop_assert!(angle_diff_mod_pi(a + PI, b) - d < 1e-9);
        }
    }
}
