//! libtorch errors as values: tch turns a failed libtorch call into a panic whose message holds
//! the C++ stack. Inference runs under [`catch_torch`], which returns the first line of that
//! message instead and keeps the stack off the screen.
use std::cell::Cell;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Once;

thread_local! {
    static QUIET: Cell<bool> = const { Cell::new(false) };
}

/// Installs (once) a panic hook that stays silent for panics caught by [`catch_torch`] on the
/// panicking thread and hands every other panic to the hook that was there before.
fn install_quiet_hook() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !QUIET.with(Cell::get) {
                previous(info);
            }
        }));
    });
}

/// Runs `f`; a panic inside it (a libtorch error) becomes `Err(first line of its message)`.
pub fn catch_torch<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    install_quiet_hook();
    let was = QUIET.with(|q| q.replace(true));
    let result = catch_unwind(AssertUnwindSafe(f));
    QUIET.with(|q| q.set(was));
    result.map_err(|p| panic_message(&p))
}

/// The text of a caught panic, first line only (libtorch appends its C++ stack).
pub fn panic_message(payload: &Box<dyn std::any::Any + Send>) -> String {
    let text = payload
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_else(|| "unknown error".into());
    text.lines().next().unwrap_or("").to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_libtorch_error_becomes_its_first_line() {
        let a = tch::Tensor::zeros([2, 3], (tch::Kind::Float, tch::Device::Cpu));
        let b = tch::Tensor::zeros([4, 5], (tch::Kind::Float, tch::Device::Cpu));
        let e = catch_torch(|| a.matmul(&b)).unwrap_err();
        assert!(e.contains("mat1 and mat2 shapes cannot be multiplied"), "{e}");
        assert!(!e.contains('\n'));
        assert_eq!(catch_torch(|| 7).unwrap(), 7);
    }
}
