//! The data set parsers (Cornell rectangles, Jacquard grasps, Cornell point clouds), fed
//! arbitrary bytes and mutations of valid files, return a value or an error naming the file,
//! never a panic (issue 14). Case counts are bounded so the file runs in about a second.
use grasp_dataset::labels::{parse_cornell_rects, parse_jacquard_grasps};
use grasp_dataset::pcd::{format_pcd, parse_pcd_depth};
use proptest::prelude::*;
use std::path::Path;

const CORNELL: &str = "253 319.7\n309 324\n307 350\n251 345.7\nNaN NaN\n1 2\n3 4\n5 6\n";
const JACQUARD: &str = "470.14815;253.89551;68.2615;25.5;25.6211\n523.15;400.89;-68.22;25.5;26.06\n";

/// Arbitrary bytes, or a valid text with a few bytes replaced, cut or inserted.
fn mutated(valid: String) -> impl Strategy<Value = Vec<u8>> {
    let edits = prop::collection::vec((any::<prop::sample::Index>(), any::<u8>(), 0u8..3), 1..6);
    prop_oneof![
        prop::collection::vec(any::<u8>(), 0..256),
        edits.prop_map(move |edits| {
            let mut b = valid.as_bytes().to_vec();
            for (at, byte, kind) in edits {
                let i = at.index(b.len().max(1)).min(b.len().saturating_sub(1));
                match kind {
                    0 if !b.is_empty() => b[i] = byte,
                    1 => b.truncate(i),
                    _ => b.insert(i, byte),
                }
            }
            b
        }),
    ]
}

fn pcd_seed() -> String {
    format_pcd(&[([10.0, 20.0, 900.0], [1, 2, 3], 5), ([11.0, 21.0, 901.0], [4, 5, 6], 7)])
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn cornell_rectangles_never_panic(b in mutated(CORNELL.into())) {
        if let Err(e) = parse_cornell_rects(&b, Path::new("fuzz/pcd0100cpos.txt")) {
            prop_assert!(e.to_string().contains("pcd0100cpos.txt"), "{e}");
        }
    }

    #[test]
    fn jacquard_grasps_never_panic(b in mutated(JACQUARD.into())) {
        if let Err(e) = parse_jacquard_grasps(&b, Path::new("fuzz/0_x_grasps.txt")) {
            prop_assert!(e.to_string().contains("0_x_grasps.txt"), "{e}");
        }
    }

    #[test]
    fn point_clouds_never_panic(b in mutated(pcd_seed()), rows in 0usize..6, cols in 0usize..6) {
        if let Err(e) = parse_pcd_depth(&b, Path::new("fuzz/pcd0100.txt"), rows, cols) {
            prop_assert!(e.to_string().contains("pcd0100.txt"), "{e}");
        }
    }
}
