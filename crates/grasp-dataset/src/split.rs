//! Train/test splits (SPEC.md), reproducible from the seed. Both return sorted index lists.
use crate::Dataset;
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;

fn train_count(n: usize, train_fraction: f64) -> usize {
    ((n as f64) * train_fraction.clamp(0.0, 1.0)).round() as usize
}

/// Image-wise: the indices `0..n` shuffled with `seed`, the first `round(n * train_fraction)`
/// for training.
pub fn image_wise(n: usize, train_fraction: f64, seed: u64) -> (Vec<usize>, Vec<usize>) {
    let mut idx: Vec<usize> = (0..n).collect();
    idx.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
    let k = train_count(n, train_fraction);
    let (mut train, mut test) = (idx[..k].to_vec(), idx[k..].to_vec());
    train.sort_unstable();
    test.sort_unstable();
    (train, test)
}

/// Object-wise: no object has images on both sides. With known object ids (Jacquard, Cornell with
/// an object map) the sorted object ids are shuffled with `seed` and `round(objects *
/// train_fraction)` of them train. Without (Cornell's bare release), the test set is one
/// contiguous block of the sorted image list, which keeps the consecutive views of an object
/// together; `seed` picks where the block starts.
pub fn object_wise(ds: &dyn Dataset, train_fraction: f64, seed: u64) -> (Vec<usize>, Vec<usize>) {
    let n = ds.len();
    if !ds.object_ids_known() {
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| ds.sample_id(a).cmp(ds.sample_id(b)));
        let n_test = n - train_count(n, train_fraction);
        let start = if n_test == 0 || n_test == n {
            0
        } else {
            use rand::Rng;
            ChaCha8Rng::seed_from_u64(seed).random_range(0..=n - n_test)
        };
        let mut test = order[start..start + n_test].to_vec();
        let mut train: Vec<usize> = order[..start].iter().chain(&order[start + n_test..]).copied().collect();
        train.sort_unstable();
        test.sort_unstable();
        return (train, test);
    }
    let mut by_object: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
    for i in 0..n {
        by_object.entry(ds.object_id(i)).or_default().push(i);
    }
    let mut objects: Vec<&str> = by_object.keys().copied().collect();
    objects.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
    let k = train_count(objects.len(), train_fraction);
    let collect = |objs: &[&str]| {
        let mut v: Vec<usize> = objs.iter().flat_map(|o| by_object[o].iter().copied()).collect();
        v.sort_unstable();
        v
    };
    (collect(&objects[..k]), collect(&objects[k..]))
}
