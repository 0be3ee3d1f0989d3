//! Small synthetic runs shared by the integration tests.
#![allow(dead_code)]
use grasp_train::{DatasetKind, SynthSpec, TrainConfig};
use std::path::Path;

/// A tiny, fast configuration: 320 x 240 scenes, the 160 px window resampled to `size`, one
/// loader thread, two libtorch threads.
pub fn tiny_config(out: &Path, data: &Path, count: usize, size: usize) -> TrainConfig {
    let mut c = TrainConfig::quick(DatasetKind::Synthetic);
    c.runtime.out = out.to_path_buf();
    c.experiment.data.path = Some(data.to_path_buf());
    c.experiment.data.synth =
        SynthSpec { count, seed: 7, image_width_px: 320, objects: (1, 4), backdrop: false };
    c.experiment.crop.size_px = size;
    c.experiment.crop.window_px = Some(160.0);
    c.experiment.schedule.batch = 4;
    c.runtime.workers = 1;
    c.runtime.threads = Some(2);
    c.runtime.final_eval = false;
    // The resume tests change --epochs between the parts of a run; a cosine schedule spans the
    // whole run, so it would differ. The plateau schedule does not depend on the epoch count.
    c.experiment.schedule.lr_schedule = grasp_train::LrSchedule::Plateau;
    c.experiment.schedule.select_by = grasp_train::Selection::Loss;
    c
}

/// The weights of `run`'s `last` checkpoint by name. Compare runs through this map, never by
/// zipping `Tensor::read_safetensors`'s list: that list's order changes from one read to the next
/// (it comes from a hash map), so a zip pairs different tensors.
pub fn last_weights(run: &Path) -> std::collections::BTreeMap<String, tch::Tensor> {
    let ck = grasp_train::Checkpoint::open(&run.join("checkpoints/last.json")).unwrap();
    tch::Tensor::read_safetensors(&ck.weights).unwrap().into_iter().collect()
}

/// Asserts that two runs' weights are the same tensors bit for bit, naming the first that is not.
pub fn assert_same_weights(
    expected: &std::collections::BTreeMap<String, tch::Tensor>,
    got: &std::collections::BTreeMap<String, tch::Tensor>,
    context: &str,
) {
    let names = |m: &std::collections::BTreeMap<String, tch::Tensor>| m.keys().cloned().collect::<Vec<_>>();
    assert_eq!(names(expected), names(got), "different tensor names {context}");
    for (k, a) in expected {
        assert!(a.equal(&got[k]), "{k} differs {context}");
    }
}
