//! A parallel prefetching batch loader: worker threads build batches ahead of the consumer into
//! bounded queues, in a fixed order, with per-sample random streams derived from (seed, epoch,
//! position), so an epoch's batches are the same whatever the number of workers.
use crate::cache::{CachedDataset, CachedSample};
use crate::{augmented_crop_with_mask, test_crop_with_mask, write_input};
use crate::{AugmentConfig, CropConfig, CroppedSample, DatasetError, InputMode};
use ndarray::{Array3, Array4};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{sync_channel, Receiver};
use std::sync::Arc;
use std::thread::JoinHandle;

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct LoaderConfig {
    pub batch_size: usize,
    /// Worker threads; 0 = the machine's available parallelism.
    pub workers: usize,
    /// Batches built ahead of the consumer (at least one per worker).
    pub prefetch_batches: usize,
    pub shuffle: bool,
    pub drop_last: bool,
    pub seed: u64,
}

impl Default for LoaderConfig {
    fn default() -> Self {
        Self { batch_size: 8, workers: 0, prefetch_batches: 8, shuffle: true, drop_last: false, seed: 0 }
    }
}

type MakeFn<T> = dyn Fn(&CachedSample, &mut ChaCha8Rng) -> T + Send + Sync;

pub struct Loader<T> {
    dataset: Arc<CachedDataset>,
    indices: Arc<Vec<usize>>,
    cfg: LoaderConfig,
    make: Arc<MakeFn<T>>,
}

impl<T> std::fmt::Debug for Loader<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Loader").field("samples", &self.indices.len()).field("cfg", &self.cfg).finish()
    }
}

/// SplitMix64: decorrelates the per-sample seeds.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl<T: Send + 'static> Loader<T> {
    /// `make` turns one cached sample into an item (`rng` is that sample's stream for the epoch).
    pub fn new(
        dataset: Arc<CachedDataset>,
        indices: Vec<usize>,
        cfg: LoaderConfig,
        make: impl Fn(&CachedSample, &mut ChaCha8Rng) -> T + Send + Sync + 'static,
    ) -> Self {
        let cfg = LoaderConfig { batch_size: cfg.batch_size.max(1), ..cfg };
        Self { dataset, indices: Arc::new(indices), cfg, make: Arc::new(make) }
    }

    pub fn len_samples(&self) -> usize {
        self.indices.len()
    }

    pub fn batches_per_epoch(&self) -> usize {
        let (n, b) = (self.indices.len(), self.cfg.batch_size);
        if self.cfg.drop_last {
            n / b
        } else {
            n.div_ceil(b)
        }
    }

    /// The data set order of `epoch` (shuffled with the seed and epoch when configured).
    pub fn epoch_order(&self, epoch: u64) -> Vec<usize> {
        let mut order = self.indices.as_ref().clone();
        if self.cfg.shuffle {
            order.shuffle(&mut ChaCha8Rng::seed_from_u64(mix(self.cfg.seed ^ mix(epoch))));
        }
        order
    }

    /// Starts the workers for one epoch; batches arrive in order.
    pub fn epoch(&self, epoch: u64) -> LoaderIter<T> {
        let order = Arc::new(self.epoch_order(epoch));
        let total = self.batches_per_epoch();
        let workers = match self.cfg.workers {
            0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
            w => w,
        }
        .clamp(1, total.max(1));
        let depth = self.cfg.prefetch_batches.div_ceil(workers).max(1);
        let stop = Arc::new(AtomicBool::new(false));
        let mut receivers = Vec::with_capacity(workers);
        let mut handles = Vec::with_capacity(workers);
        for w in 0..workers {
            let (tx, rx) = sync_channel::<Result<Vec<T>, DatasetError>>(depth);
            receivers.push(rx);
            let (ds, order, make, stop) =
                (Arc::clone(&self.dataset), Arc::clone(&order), Arc::clone(&self.make), Arc::clone(&stop));
            let (b, seed) = (self.cfg.batch_size, self.cfg.seed);
            handles.push(std::thread::spawn(move || {
                for batch in (w..total).step_by(workers) {
                    if stop.load(Ordering::Relaxed) {
                        return;
                    }
                    let range = batch * b..((batch + 1) * b).min(order.len());
                    let items: Result<Vec<T>, DatasetError> = range
                        .map(|pos| {
                            let cached = ds.get_cached(order[pos])?;
                            let mut rng = ChaCha8Rng::seed_from_u64(mix(seed ^ mix(epoch ^ mix(pos as u64))));
                            Ok(make(&cached, &mut rng))
                        })
                        .collect();
                    if tx.send(items).is_err() {
                        return;
                    }
                }
            }));
        }
        LoaderIter { receivers, next: 0, total, handles, stop }
    }
}

pub struct LoaderIter<T> {
    receivers: Vec<Receiver<Result<Vec<T>, DatasetError>>>,
    next: usize,
    total: usize,
    handles: Vec<JoinHandle<()>>,
    stop: Arc<AtomicBool>,
}

impl<T> std::fmt::Debug for LoaderIter<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LoaderIter").field("next", &self.next).field("total", &self.total).finish()
    }
}

impl<T> Iterator for LoaderIter<T> {
    type Item = Result<Vec<T>, DatasetError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.next >= self.total {
            return None;
        }
        let rx = &self.receivers[self.next % self.receivers.len()];
        self.next += 1;
        match rx.recv() {
            Ok(item) => Some(item),
            Err(_) => {
                Some(Err(DatasetError::InvalidArgument("a data loader worker stopped (panicked)".into())))
            }
        }
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let left = self.total - self.next;
        (left, Some(left))
    }
}

impl<T> Drop for LoaderIter<T> {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        // Dropping the receivers unblocks workers waiting to send.
        self.receivers.clear();
        for h in self.handles.drain(..) {
            let _ = h.join();
        }
    }
}

/// A network input and the crop it came from (rectangles in crop pixels, for the label renderer).
#[derive(Debug, Clone)]
pub struct TrainItem {
    /// `C x S x S`.
    pub input: Array3<f32>,
    pub sample: CroppedSample,
}

/// Augmented crops (or test crops when `aug` is `None`) and their input tensors.
pub fn training_loader(
    dataset: Arc<CachedDataset>,
    indices: Vec<usize>,
    cfg: LoaderConfig,
    crop: CropConfig,
    aug: Option<AugmentConfig>,
    mode: InputMode,
) -> Loader<TrainItem> {
    Loader::new(dataset, indices, cfg, move |c, rng| {
        let sample = match &aug {
            Some(a) => augmented_crop_with_mask(&c.sample, &c.mask, &crop, a, rng),
            None => test_crop_with_mask(&c.sample, &c.mask, &crop),
        };
        let mut input = Array3::<f32>::zeros((mode.channels(), crop.size_px, crop.size_px));
        write_input(&sample, mode, input.view_mut());
        TrainItem { input, sample }
    })
}

/// `B x C x S x S` from a batch of items of one shape.
pub fn stack_inputs(items: &[TrainItem]) -> Array4<f32> {
    let (c, h, w) = items.first().map_or((0, 0, 0), |i| i.input.dim());
    let mut out = Array4::<f32>::zeros((items.len(), c, h, w));
    for (k, item) in items.iter().enumerate() {
        out.index_axis_mut(ndarray::Axis(0), k).assign(&item.input);
    }
    out
}
