mod common;

use common::{cornell_root, jacquard_root, TempDir};
use grasp_dataset::split::{image_wise, k_fold, object_wise};
use grasp_dataset::{open, DatasetFormat};
use std::collections::BTreeSet;

#[test]
fn image_wise_is_reproducible_and_partitions() {
    let (a, b) = image_wise(100, 0.8, 42);
    assert_eq!((a.len(), b.len()), (80, 20));
    assert_eq!(image_wise(100, 0.8, 42), (a.clone(), b.clone()));
    assert_ne!(image_wise(100, 0.8, 43).1, b);
    let all: BTreeSet<usize> = a.iter().chain(&b).copied().collect();
    assert_eq!(all.len(), 100);
    assert_eq!(image_wise(0, 0.8, 1), (vec![], vec![]));
    assert_eq!(image_wise(5, 1.0, 1).1.len(), 0);
}

#[test]
fn object_wise_keeps_objects_on_one_side() {
    let ds = open(DatasetFormat::Jacquard, &jacquard_root()).unwrap();
    let (train, test) = object_wise(ds.as_ref(), 0.6, 7);
    assert_eq!(train.len() + test.len(), ds.len());
    let objs = |v: &[usize]| v.iter().map(|&i| ds.object_id(i).to_string()).collect::<BTreeSet<_>>();
    assert!(objs(&train).is_disjoint(&objs(&test)));
    assert_eq!(objs(&train).len(), 3);
    assert_eq!(object_wise(ds.as_ref(), 0.6, 7), (train, test));
}

/// The shared Cornell images under a temporary root without the shared `objects.json`.
fn cornell_without_map(tmp: &TempDir) -> std::path::PathBuf {
    let dir = tmp.path().join("01");
    std::fs::create_dir_all(&dir).unwrap();
    for e in std::fs::read_dir(cornell_root().join("01")).unwrap() {
        let p = e.unwrap().path();
        std::os::unix::fs::symlink(&p, dir.join(p.file_name().unwrap())).unwrap();
    }
    tmp.path().to_path_buf()
}

#[test]
fn cornell_without_object_map_tests_one_contiguous_block() {
    let tmp = TempDir::new("cornell-nomap");
    let ds = open(DatasetFormat::Cornell, &cornell_without_map(&tmp)).unwrap();
    assert!(!ds.object_ids_known());
    let (train, test) = object_wise(ds.as_ref(), 0.75, 3);
    assert_eq!(test.len(), 8);
    assert_eq!(train.len(), 24);
    // Indices follow the sorted ids, so a contiguous block is a run of indices.
    assert!(test.windows(2).all(|w| w[1] == w[0] + 1), "{test:?}");
    assert_eq!(object_wise(ds.as_ref(), 0.75, 3).1, test);
}

#[test]
fn cornell_object_map_is_used() {
    let tmp = TempDir::new("cornell-map");
    cornell_without_map(&tmp);
    // Ten objects of three or four views each (pcd0154 and pcd0165 share the last object).
    let mut map = String::new();
    for n in 100..130 {
        map.push_str(&format!("{n} obj{} description\r\n", (n - 100) / 3));
    }
    map.push_str("0154 obj9\n165 obj9\n");
    std::fs::write(tmp.path().join("z.txt"), map).unwrap();
    let ds = open(DatasetFormat::Cornell, tmp.path()).unwrap();
    assert!(ds.object_ids_known());
    assert_eq!(ds.object_id(ds.find("pcd0104").unwrap()), "obj1");
    let (train, test) = object_wise(ds.as_ref(), 0.7, 1);
    let objs = |v: &[usize]| v.iter().map(|&i| ds.object_id(i).to_string()).collect::<BTreeSet<_>>();
    assert!(objs(&train).is_disjoint(&objs(&test)));
    assert_eq!(objs(&train).len() + objs(&test).len(), 10);
    let st = grasp_dataset::stats(DatasetFormat::Cornell, tmp.path()).unwrap();
    assert_eq!(st.objects, 10);
    assert!(st.object_ids_known);
}

#[test]
fn shared_cornell_objects_json_gives_ten_objects_and_k_fold_keeps_them_apart() {
    let ds = open(DatasetFormat::Cornell, &cornell_root()).unwrap();
    assert!(ds.object_ids_known());
    assert_eq!(ds.object_id(ds.find("pcd0100").unwrap()), "stapler");
    let objs = |v: &[usize]| v.iter().map(|&i| ds.object_id(i).to_string()).collect::<BTreeSet<_>>();
    let mut tested = Vec::new();
    for f in 0..5 {
        let (train, test) = k_fold(ds.as_ref(), 5, f, true, 0);
        assert_eq!(train.len() + test.len(), 32);
        assert!(!test.is_empty());
        assert!(objs(&train).is_disjoint(&objs(&test)), "fold {f}");
        assert_eq!(k_fold(ds.as_ref(), 5, f, true, 0), (train, test.clone()));
        tested.extend(test);
    }
    tested.sort_unstable();
    assert_eq!(tested, (0..32).collect::<Vec<_>>(), "every image is tested exactly once");
    // Image-wise folds are balanced to one image.
    let sizes: Vec<usize> = (0..5).map(|f| k_fold(ds.as_ref(), 5, f, false, 3).1.len()).collect();
    assert_eq!(sizes.iter().sum::<usize>(), 32);
    assert!(sizes.iter().max().unwrap() - sizes.iter().min().unwrap() <= 1, "{sizes:?}");
}

#[test]
fn a_malformed_json_object_map_names_the_file() {
    let tmp = TempDir::new("cornell-badjson");
    let root = cornell_without_map(&tmp);
    std::fs::write(root.join("objects.json"), r#"{"objects": {"pcd0100": 3}}"#).unwrap();
    let err = open(DatasetFormat::Cornell, &root).err().expect("a number is not an object name").to_string();
    assert!(err.contains("objects.json") && err.contains("pcd0100"), "{err}");
}
