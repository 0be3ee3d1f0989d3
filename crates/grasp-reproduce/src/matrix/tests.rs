//! The matrix: variants, budgets, splits and schedules.
use super::*;

#[test]
fn every_variant_differs_from_the_paper_net_in_one_respect() {
    let p = Path::new("/data");
    let base = base_config(Budget::Quick, DatasetKind::Synthetic, p, p, p);
    for v in Variant::ALL.into_iter().skip(1) {
        let mut c = base.clone();
        v.apply(&mut c);
        assert_ne!(fingerprint(&c), fingerprint(&base), "{} changes nothing", v.name());
    }
}

#[test]
fn seeds_share_data_split_and_schedule() {
    let p = Path::new("/data");
    let runs = runs(Budget::Quick, 3, p, p, p);
    assert_eq!(runs.len(), 3 * 7 * 3);
    for r in &runs {
        let first = runs.iter().find(|s| s.dataset == r.dataset).unwrap();
        assert_eq!(r.config.experiment.data.split_seed, first.config.experiment.data.split_seed);
        assert_eq!(r.config.experiment.data.path, first.config.experiment.data.path);
        assert_eq!(r.config.experiment.schedule.epochs, first.config.experiment.schedule.epochs);
        assert_eq!(r.config.experiment.crop.size_px, first.config.experiment.crop.size_px);
    }
}

#[test]
fn synthetic_runs_test_on_200_held_apart_scenes() {
    let p = Path::new("/data");
    for budget in Budget::ALL {
        let c = base_config(budget, DatasetKind::Synthetic, p, p, p);
        let (train, test) = grasp_dataset::split::image_wise(
            c.experiment.data.synth.count,
            c.experiment.data.train_fraction,
            c.experiment.data.split_seed,
        );
        assert_eq!(test.len(), SYNTH_TEST_SCENES, "{budget:?}");
        let scenes = if budget == Budget::Quick { QUICK_SYNTH_TRAIN } else { 800 };
        assert_eq!(train.len(), scenes, "{budget:?}");
    }
}

#[test]
fn real_runs_are_the_folds_of_one_cross_validation() {
    let p = Path::new("/data");
    for r in runs(Budget::Quick, 3, p, p, p) {
        let fold = r.config.experiment.data.fold;
        if r.dataset == DatasetKind::Synthetic {
            assert_eq!(fold, None);
        } else {
            assert_eq!(fold, Some(Fold { index: r.seed as usize, count: 3 }), "{:?}", r.dataset);
        }
    }
    // One seed is no cross-validation: the fraction split stays.
    assert!(runs(Budget::Quick, 1, p, p, p).iter().all(|r| r.config.experiment.data.fold.is_none()));
}

#[test]
fn quick_runs_learn_the_angle_as_cos_sin_and_synthetic_ones_end_by_convergence() {
    let p = Path::new("/data");
    for r in runs(Budget::Quick, 1, p, p, p) {
        assert_eq!(
            r.config.experiment.net.angle_head(),
            grasp_net::AngleHead::CosSin,
            "{}",
            r.variant.name()
        );
        let patience = (r.dataset == DatasetKind::Synthetic).then_some(QUICK_STOP_PATIENCE);
        assert_eq!(r.config.experiment.schedule.stop_patience, patience, "{}", r.dataset);
    }
}

#[test]
fn quick_runs_are_112_px_and_the_synthetic_ones_on_960_scenes() {
    let p = Path::new("/data");
    for r in runs(Budget::Quick, 1, p, p, p) {
        let e = &r.config.experiment;
        assert_eq!(e.crop.size_px, 112, "{}", r.dataset);
        if r.dataset == DatasetKind::Synthetic {
            assert_eq!(e.data.synth.count, QUICK_SYNTH_TRAIN + SYNTH_TEST_SCENES);
            assert_eq!(QUICK_SYNTH_TRAIN, 960);
            assert_eq!(e.schedule.stop_min_epochs, Some(QUICK_STOP_MIN_EPOCHS));
            // Patience from three quarters of the cap, where the cosine is down to 15 %.
            assert_eq!(
                (e.schedule.epochs, 4 * QUICK_STOP_MIN_EPOCHS),
                (QUICK_SYNTH_EPOCHS, 3 * QUICK_SYNTH_EPOCHS)
            );
        } else {
            assert_eq!(e.schedule.stop_min_epochs, None, "{}", r.dataset);
        }
    }
}
