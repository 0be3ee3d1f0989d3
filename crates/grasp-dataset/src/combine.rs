//! Data sets made of others: one after another ([`ConcatDataset`]) and the first samples of one
//! ([`TruncatedDataset`]).
use crate::{Dataset, DatasetError, Sample};

/// Two data sets one after the other (training adds extra synthetic scenes after the primary
/// set). Sample and object ids of the second get a prefix so they cannot clash with the first's.
pub struct ConcatDataset {
    first: Box<dyn Dataset>,
    second: Box<dyn Dataset>,
    second_ids: Vec<String>,
    second_objects: Vec<String>,
}

impl ConcatDataset {
    /// `second_prefix` goes before each id of `second` (`"synthetic/"` for the extra scenes).
    pub fn new(first: Box<dyn Dataset>, second: Box<dyn Dataset>, second_prefix: &str) -> Self {
        let prefixed = |id: &str| format!("{second_prefix}{id}");
        let second_ids = (0..second.len()).map(|i| prefixed(second.sample_id(i))).collect();
        let second_objects = (0..second.len()).map(|i| prefixed(second.object_id(i))).collect();
        Self { first, second, second_ids, second_objects }
    }
}

impl Dataset for ConcatDataset {
    fn len(&self) -> usize {
        self.first.len() + self.second.len()
    }
    fn get(&self, index: usize) -> Result<Sample, DatasetError> {
        let n = self.first.len();
        if index < n {
            return self.first.get(index);
        }
        // `second.get` checks the range (its index error names its own length).
        let mut s = self.second.get(index - n)?;
        s.id = self.second_ids[index - n].clone();
        s.object_id = self.second_objects[index - n].clone();
        Ok(s)
    }
    fn sample_id(&self, index: usize) -> &str {
        let n = self.first.len();
        if index < n {
            self.first.sample_id(index)
        } else {
            &self.second_ids[index - n]
        }
    }
    fn object_id(&self, index: usize) -> &str {
        let n = self.first.len();
        if index < n {
            self.first.object_id(index)
        } else {
            &self.second_objects[index - n]
        }
    }
    fn object_ids_known(&self) -> bool {
        self.first.object_ids_known()
    }
}

/// The first `len` samples of a data set (`--max-images`).
pub struct TruncatedDataset {
    inner: Box<dyn Dataset>,
    len: usize,
}

impl TruncatedDataset {
    /// The first `max` samples of `inner`, all of them if it has fewer.
    pub fn new(inner: Box<dyn Dataset>, max: usize) -> Self {
        let len = max.min(inner.len());
        Self { inner, len }
    }
}

impl Dataset for TruncatedDataset {
    fn len(&self) -> usize {
        self.len
    }
    fn get(&self, index: usize) -> Result<Sample, DatasetError> {
        if index >= self.len {
            return Err(DatasetError::IndexOutOfRange { index, len: self.len });
        }
        self.inner.get(index)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::{SynthConfig, SynthDataset};

    fn synth(count: usize, seed: u64) -> Box<dyn Dataset> {
        let cfg = SynthConfig { count, seed, size_px: 64, ..SynthConfig::default() };
        Box::new(SynthDataset::new(cfg).expect("a valid synthetic configuration"))
    }

    #[test]
    fn the_second_set_follows_the_first_under_its_prefix() {
        let (a, b) = (synth(2, 0), synth(3, 1));
        let b_sample = b.get(1).expect("scene 1");
        let both = ConcatDataset::new(a, b, "synthetic/");
        assert_eq!(both.len(), 5);
        assert_eq!(both.sample_id(1), synth(2, 0).sample_id(1), "the first set's ids stay");
        assert_eq!(both.sample_id(3), format!("synthetic/{}", b_sample.id));
        assert!(both.object_id(4).starts_with("synthetic/"));
        let s = both.get(3).expect("the second set's scene 1");
        assert_eq!((s.id.as_str(), s.object_id.as_str()), (both.sample_id(3), both.object_id(3)));
        assert_eq!(s.positives, b_sample.positives, "the second set's sample itself");
        assert!(matches!(both.get(5), Err(DatasetError::IndexOutOfRange { .. })));
    }

    #[test]
    fn a_truncated_set_serves_its_first_samples_only() {
        let short = TruncatedDataset::new(synth(4, 0), 2);
        assert_eq!(short.len(), 2);
        assert_eq!(short.sample_id(1), synth(4, 0).sample_id(1));
        assert!(short.get(1).is_ok());
        assert!(matches!(short.get(2), Err(DatasetError::IndexOutOfRange { index: 2, len: 2 })));
        assert_eq!(TruncatedDataset::new(synth(3, 0), 10).len(), 3, "a cap above the size keeps all");
    }
}
