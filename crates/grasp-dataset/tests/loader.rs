use grasp_dataset::synth::{SynthConfig, SynthDataset};
use grasp_dataset::*;
use std::sync::Arc;

fn dataset(budget: usize) -> Arc<CachedDataset> {
    let ds = SynthDataset::new(SynthConfig { count: 10, size_px: 160, ..SynthConfig::default() }).unwrap();
    Arc::new(CachedDataset::with_budget(Box::new(ds), budget))
}

fn loader(ds: Arc<CachedDataset>, workers: usize, drop_last: bool) -> Loader<TrainItem> {
    let cfg = LoaderConfig { batch_size: 3, workers, prefetch_batches: 2, shuffle: true, drop_last, seed: 5 };
    training_loader(
        ds,
        (0..10).collect(),
        cfg,
        CropConfig { size_px: 64, ..Default::default() },
        Some(AugmentConfig::strong()),
        InputMode::Rgbd,
    )
}

#[test]
fn batches_do_not_depend_on_the_number_of_workers() {
    let ds = dataset(usize::MAX);
    let one: Vec<Vec<TrainItem>> = loader(Arc::clone(&ds), 1, false).epoch(2).map(Result::unwrap).collect();
    let many: Vec<Vec<TrainItem>> = loader(Arc::clone(&ds), 3, false).epoch(2).map(Result::unwrap).collect();
    assert_eq!(one.len(), 4);
    assert_eq!(one.iter().map(Vec::len).collect::<Vec<_>>(), vec![3, 3, 3, 1]);
    for (a, b) in one.iter().flatten().zip(many.iter().flatten()) {
        assert_eq!(a.sample.id, b.sample.id);
        assert_eq!(a.input, b.input);
        assert_eq!(a.sample.positives, b.sample.positives);
    }
    let ids: std::collections::BTreeSet<String> = one.iter().flatten().map(|i| i.sample.id.clone()).collect();
    assert_eq!(ids.len(), 10, "each sample once per epoch");
    let other: Vec<String> =
        loader(Arc::clone(&ds), 2, false).epoch(3).flat_map(Result::unwrap).map(|i| i.sample.id).collect();
    let first: Vec<String> = one.iter().flatten().map(|i| i.sample.id.clone()).collect();
    assert_ne!(other, first, "epochs are shuffled differently");
    assert_eq!(ds.cached_count(), 10);
    let stacked = stack_inputs(&one[0]);
    assert_eq!(stacked.dim(), (3, 4, 64, 64));
}

#[test]
fn drop_last_and_uncached() {
    let ds = dataset(0);
    let l = loader(Arc::clone(&ds), 2, true);
    assert_eq!(l.batches_per_epoch(), 3);
    assert_eq!(l.epoch(0).map(|b| b.unwrap().len()).collect::<Vec<_>>(), vec![3, 3, 3]);
    assert_eq!(ds.cached_count(), 0);
    // Stopping early does not hang.
    let mut it = l.epoch(1);
    assert!(it.next().is_some());
    drop(it);
}
