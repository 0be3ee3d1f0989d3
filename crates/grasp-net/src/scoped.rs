//! Thread-local switches set for the length of one call: how tests and the races in `examples/`
//! run an old and a new path pass by pass in one process (`winograd::without_blocked`,
//! `winograd::without_strided`, `deform::with_sampler`).
use std::cell::Cell;
use std::thread::LocalKey;

/// Runs `f` with `key` set to `value` on this thread, then puts back what was there, also when
/// `f` panics (a failed test must not leave the switch set for the next test on its thread).
pub(crate) fn with_set<T: Copy + 'static, R>(
    key: &'static LocalKey<Cell<T>>,
    value: T,
    f: impl FnOnce() -> R,
) -> R {
    struct Restore<T: Copy + 'static> {
        key: &'static LocalKey<Cell<T>>,
        before: T,
    }
    impl<T: Copy + 'static> Drop for Restore<T> {
        fn drop(&mut self) {
            self.key.with(|c| c.set(self.before));
        }
    }
    let _restore = Restore { key, before: key.with(|c| c.replace(value)) };
    f()
}

#[cfg(test)]
mod tests {
    use super::*;

    thread_local! {
        static FLAG: Cell<u8> = const { Cell::new(1) };
    }

    #[test]
    fn the_switch_is_set_inside_and_put_back_after_nesting_and_panics() {
        let seen = with_set(&FLAG, 2, || (FLAG.with(Cell::get), with_set(&FLAG, 3, || FLAG.with(Cell::get))));
        assert_eq!(seen, (2, 3));
        assert_eq!(FLAG.with(Cell::get), 1);
        let caught = std::panic::catch_unwind(|| with_set(&FLAG, 4, || panic!("inside")));
        assert!(caught.is_err());
        assert_eq!(FLAG.with(Cell::get), 1, "restored after the panic");
    }
}
