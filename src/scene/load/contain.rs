//! The safety net of `load_bytes`: a panic while loading becomes an error.

use super::LoadError;
use std::path::Path;

thread_local! {
    /// Set while `contained` runs: its panics are caught and reported as
    /// errors, so the panic hook stays quiet.
    static CONTAINED: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Runs `f`, turning a panic into [`LoadError::Internal`] without printing
/// it. Installs (once) a panic hook that is silent on a thread inside
/// `contained` and defers to the previous hook everywhere else.
pub(super) fn contained<T>(
    path: &Path,
    f: impl FnOnce() -> Result<T, LoadError>,
) -> Result<T, LoadError> {
    static HOOK: std::sync::Once = std::sync::Once::new();
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !CONTAINED.with(std::cell::Cell::get) {
                previous(info);
            }
        }));
    });
    let outer = CONTAINED.with(|c| c.replace(true));
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    CONTAINED.with(|c| c.set(outer));
    result.unwrap_or_else(|p| {
        let message = p
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| p.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into());
        Err(LoadError::Internal {
            path: path.to_owned(),
            message,
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_while_loading_becomes_an_error() {
        let path = Path::new("x.gltf");
        let r: Result<(), _> = contained(path, || panic!("index out of bounds"));
        match r {
            Err(LoadError::Internal { path, message }) => {
                assert_eq!(path, Path::new("x.gltf"));
                assert_eq!(message, "index out of bounds");
            }
            other => panic!("{other:?}"),
        }
        // Errors and values pass through.
        assert!(matches!(
            contained(path, || Err::<(), _>(LoadError::NotFound("y".into()))),
            Err(LoadError::NotFound(_))
        ));
        assert_eq!(contained(path, || Ok(3)).unwrap(), 3);
    }
}
