//! Decoded samples kept in memory (with their object masks) up to a byte budget.
use crate::{Dataset, DatasetError, Sample};
use ndarray::Array2;
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// A decoded sample and its object mask ([`Sample::object_mask`]), computed once.
#[derive(Debug)]
pub struct CachedSample {
    pub sample: Sample,
    pub mask: Array2<bool>,
}

impl CachedSample {
    pub fn new(sample: Sample) -> Self {
        let mask = sample.object_mask();
        Self { sample, mask }
    }

    fn bytes(&self) -> usize {
        self.sample.heap_bytes() + self.mask.len()
    }
}

/// Wraps a data set and keeps decoded samples in memory while they fit in `budget_bytes`; the
/// rest are decoded on every access.
pub struct CachedDataset {
    inner: Box<dyn Dataset>,
    slots: Vec<Mutex<Option<Arc<CachedSample>>>>,
    used_bytes: AtomicUsize,
    budget_bytes: usize,
}

impl std::fmt::Debug for CachedDataset {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CachedDataset")
            .field("len", &self.inner.len())
            .field("used_bytes", &self.used_bytes.load(Ordering::Relaxed))
            .field("budget_bytes", &self.budget_bytes)
            .finish()
    }
}

/// Half of the memory available now (Linux `/proc/meminfo`), else 4 GiB.
pub fn default_cache_budget() -> usize {
    let avail_kib = std::fs::read_to_string("/proc/meminfo").ok().and_then(|s| {
        s.lines()
            .find(|l| l.starts_with("MemAvailable:"))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|v| v.parse::<usize>().ok())
    });
    avail_kib.map_or(4 << 30, |k| k.saturating_mul(1024) / 2)
}

impl CachedDataset {
    pub fn new(inner: Box<dyn Dataset>) -> Self {
        Self::with_budget(inner, default_cache_budget())
    }

    pub fn with_budget(inner: Box<dyn Dataset>, budget_bytes: usize) -> Self {
        let slots = (0..inner.len()).map(|_| Mutex::new(None)).collect();
        Self { inner, slots, used_bytes: AtomicUsize::new(0), budget_bytes }
    }

    pub fn inner(&self) -> &dyn Dataset {
        self.inner.as_ref()
    }

    pub fn cached_bytes(&self) -> usize {
        self.used_bytes.load(Ordering::Relaxed)
    }

    pub fn cached_count(&self) -> usize {
        self.slots.iter().filter(|s| s.lock().map(|g| g.is_some()).unwrap_or(false)).count()
    }

    /// The decoded sample with its mask, from memory when cached.
    pub fn get_cached(&self, index: usize) -> Result<Arc<CachedSample>, DatasetError> {
        let slot =
            self.slots.get(index).ok_or(DatasetError::IndexOutOfRange { index, len: self.slots.len() })?;
        if let Some(c) = slot.lock().unwrap_or_else(|p| p.into_inner()).as_ref() {
            return Ok(Arc::clone(c));
        }
        let c = Arc::new(CachedSample::new(self.inner.get(index)?));
        let bytes = c.bytes();
        let fits = self
            .used_bytes
            .fetch_update(Ordering::AcqRel, Ordering::Acquire, |u| {
                (u.saturating_add(bytes) <= self.budget_bytes).then_some(u + bytes)
            })
            .is_ok();
        if fits {
            let mut g = slot.lock().unwrap_or_else(|p| p.into_inner());
            if g.is_none() {
                *g = Some(Arc::clone(&c));
            } else {
                self.used_bytes.fetch_sub(bytes, Ordering::AcqRel);
            }
        }
        Ok(c)
    }

    /// Decodes every sample in parallel (rayon) so that the first epoch does not wait on disk.
    pub fn preload(&self) -> Result<(), DatasetError> {
        (0..self.len()).into_par_iter().try_for_each(|i| self.get_cached(i).map(|_| ()))
    }
}

impl Dataset for CachedDataset {
    fn len(&self) -> usize {
        self.inner.len()
    }

    fn get(&self, index: usize) -> Result<Sample, DatasetError> {
        Ok(self.get_cached(index)?.sample.clone())
    }

    fn sample_id(&self, index: usize) -> &str {
        self.inner.sample_id(index)
    }

    fn object_id(&self, index: usize) -> &str {
        self.inner.object_id(index)
    }

    fn object_ids_known(&self) -> bool {
        self.inner.object_ids_known()
    }
}
