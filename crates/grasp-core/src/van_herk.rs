//! Running minimum or maximum over a sliding window (van Herk / Gil-Werman): two passes of block
//! prefixes and suffixes and one comparison per output, so the cost does not grow with the
//! window. The one implementation of the peak finder's max filter (`grasp-labels`) and the table
//! plane's opening (`grasp-dataset`).
//!
//! ```
//! use grasp_core::van_herk::VanHerk;
//!
//! let line = [3.0, 1.0, 4.0, 1.0, 5.0, 9.0, 2.0];
//! let mut out = [0.0; 5];
//! VanHerk::default().run(&line, 1, 3, f32::max, &mut out);
//! assert_eq!(out, [4.0, 4.0, 5.0, 9.0, 9.0]);
//! ```

/// Reusable prefix and suffix buffers, so a filter over many lines allocates once.
#[derive(Debug, Default)]
pub struct VanHerk {
    prefix: Vec<f32>,
    suffix: Vec<f32>,
}

impl VanHerk {
    /// `out[x] = op(line[x], ..., line[x + window - 1])` for every `x` of `out`, where `op` is
    /// `f32::max` or `f32::min` (any operation for which order and repeats do not matter; a
    /// function item, not a pointer, lets it inline).
    ///
    /// `line` holds `n` elements of `lanes` values each (element `k`, lane `c` at
    /// `k * lanes + c`), each lane filtered on its own: `lanes = 1` for one line, or a whole image
    /// row per element to run down the columns row by row (cache friendly). `out` holds
    /// `n - window + 1` elements of `lanes` values, or fewer.
    ///
    /// # Panics
    /// If `window` or `lanes` is 0, or `line` is too short for `out`.
    pub fn run(
        &mut self,
        line: &[f32],
        lanes: usize,
        window: usize,
        op: impl Fn(f32, f32) -> f32,
        out: &mut [f32],
    ) {
        assert!(window > 0 && lanes > 0, "van Herk filter: window {window}, lanes {lanes}");
        let n = line.len() / lanes;
        assert!(
            out.len() / lanes + window - 1 <= n,
            "van Herk filter: {} outputs of window {window} need more than {n} elements",
            out.len() / lanes
        );
        self.prefix.resize(n * lanes, 0.0);
        self.suffix.resize(n * lanes, 0.0);
        let (pre, suf) = (&mut self.prefix, &mut self.suffix);
        let at = |k: usize| k * lanes..(k + 1) * lanes;
        // Blocks of `window` elements from 0: a window starting at x spans at most two of them,
        // the suffix of x's block and the prefix of (x + window - 1)'s.
        for k in 0..n {
            if k % window == 0 {
                pre[at(k)].copy_from_slice(&line[at(k)]);
            } else {
                for c in 0..lanes {
                    pre[k * lanes + c] = op(pre[(k - 1) * lanes + c], line[k * lanes + c]);
                }
            }
        }
        for k in (0..n).rev() {
            if k % window == window - 1 || k == n - 1 {
                suf[at(k)].copy_from_slice(&line[at(k)]);
            } else {
                for c in 0..lanes {
                    suf[k * lanes + c] = op(suf[(k + 1) * lanes + c], line[k * lanes + c]);
                }
            }
        }
        for (x, o) in out.chunks_mut(lanes).enumerate() {
            let (s, p) = (&suf[at(x)], &pre[at(x + window - 1)]);
            for (c, v) in o.iter_mut().enumerate() {
                *v = op(s[c], p[c]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn brute(line: &[f32], lanes: usize, window: usize, op: fn(f32, f32) -> f32, len: usize) -> Vec<f32> {
        (0..len)
            .map(|i| {
                let (x, c) = (i / lanes, i % lanes);
                (x..x + window).map(|k| line[k * lanes + c]).reduce(op).unwrap()
            })
            .collect()
    }

    proptest! {
        #[test]
        fn matches_brute_force(
            vals in proptest::collection::vec(-100i32..100, 1..120),
            lanes in 1usize..4,
            window in 1usize..9,
            max in any::<bool>(),
        ) {
            let line: Vec<f32> = vals.iter().map(|&v| v as f32).collect();
            let n = line.len() / lanes;
            prop_assume!(n >= window);
            let line = &line[..n * lanes];
            let op: fn(f32, f32) -> f32 = if max { f32::max } else { f32::min };
            let len = (n - window + 1) * lanes;
            let mut out = vec![0.0; len];
            VanHerk::default().run(line, lanes, window, op, &mut out);
            prop_assert_eq!(out, brute(line, lanes, window, op, len));
        }
    }

    #[test]
    fn buffers_are_reused_across_lengths() {
        let mut f = VanHerk::default();
        let mut out = [0.0; 6];
        f.run(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0], 1, 3, f32::min, &mut out);
        assert_eq!(out, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        let mut out = [0.0; 2];
        f.run(&[5.0, 1.0, 5.0], 1, 2, f32::max, &mut out);
        assert_eq!(out, [5.0, 5.0]);
    }
}
