//! The user's cache folder of grasp-rs: `$GRASP_CACHE`, else `$XDG_CACHE_HOME/grasp-rs`, else
//! `~/.cache/grasp-rs` (empty variables count as unset). The one rule for what is kept between
//! runs outside any repository or run folder: xtask's PyTorch install and the synthetic sets
//! `grasp train` generates. Std only, because xtask (which has no dependencies, so that it builds
//! in seconds) includes this file by path instead of depending on this crate.
use std::ffi::OsString;
use std::path::PathBuf;

/// The cache folder, or `None` when neither variable nor `HOME` is set.
pub fn cache_dir() -> Option<PathBuf> {
    cache_dir_from(|name| std::env::var_os(name))
}

/// [`cache_dir`] with the environment given (testable without touching the process's own).
pub fn cache_dir_from(var: impl Fn(&str) -> Option<OsString>) -> Option<PathBuf> {
    let set = |name: &str| var(name).filter(|v| !v.is_empty()).map(PathBuf::from);
    set("GRASP_CACHE")
        .or_else(|| set("XDG_CACHE_HOME").map(|d| d.join("grasp-rs")))
        .or_else(|| set("HOME").map(|h| h.join(".cache").join("grasp-rs")))
}

#[cfg(test)]
mod tests {
    use super::cache_dir_from;
    use std::ffi::OsString;
    use std::path::PathBuf;

    fn env<'a>(pairs: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<OsString> + 'a {
        move |name| pairs.iter().find(|(k, _)| *k == name).map(|(_, v)| OsString::from(v))
    }

    #[test]
    fn grasp_cache_then_xdg_then_home() {
        let all = [("GRASP_CACHE", "/g"), ("XDG_CACHE_HOME", "/x"), ("HOME", "/h")];
        assert_eq!(cache_dir_from(env(&all)), Some(PathBuf::from("/g")));
        assert_eq!(cache_dir_from(env(&all[1..])), Some(PathBuf::from("/x/grasp-rs")));
        assert_eq!(cache_dir_from(env(&all[2..])), Some(PathBuf::from("/h/.cache/grasp-rs")));
        assert_eq!(cache_dir_from(env(&[])), None);
    }

    #[test]
    fn empty_variables_count_as_unset() {
        let e = [("GRASP_CACHE", ""), ("XDG_CACHE_HOME", ""), ("HOME", "/h")];
        assert_eq!(cache_dir_from(env(&e)), Some(PathBuf::from("/h/.cache/grasp-rs")));
        assert_eq!(cache_dir_from(env(&[("HOME", "")])), None);
    }
}
