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

/// Fold `fold` of `folds` for cross-validation: `(train, test)`, every image in exactly one
/// test fold over all `folds`. With `by_object` and known object ids, whole objects are dealt to
/// the folds (objects shuffled with `seed`, then dealt in turn, largest first, to the fold with
/// the fewest images so far), so a model is never tested on an object it has seen; otherwise
/// images are shuffled with `seed` and dealt in turn.
pub fn k_fold(
    ds: &dyn Dataset,
    folds: usize,
    fold: usize,
    by_object: bool,
    seed: u64,
) -> (Vec<usize>, Vec<usize>) {
    let folds = folds.max(1);
    let n = ds.len();
    let mut groups: Vec<Vec<usize>> = if by_object && ds.object_ids_known() {
        let mut by: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
        for i in 0..n {
            by.entry(ds.object_id(i)).or_default().push(i);
        }
        by.into_values().collect()
    } else {
        (0..n).map(|i| vec![i]).collect()
    };
    groups.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
    // Stable: among equal sizes the shuffled order decides.
    groups.sort_by_key(|g| std::cmp::Reverse(g.len()));
    let mut sizes = vec![0usize; folds];
    let mut test = Vec::new();
    let mut train = Vec::new();
    for g in groups {
        let k = (0..folds).min_by_key(|&k| (sizes[k], k)).unwrap_or(0);
        sizes[k] += g.len();
        if k == fold {
            test.extend(g)
        } else {
            train.extend(g)
        }
    }
    train.sort_unstable();
    test.sort_unstable();
    (train, test)
}
