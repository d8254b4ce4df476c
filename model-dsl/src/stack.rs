//! Running the recursive passes of the front end on a thread with a large stack.
//!
//! Parsing, resolution, lowering and the derivation recurse over expression trees; their depth
//! is bounded by the parser ([`crate::syntax::MAX_DEPTH`] levels of nesting; long chains of
//! `+ -` and `* /` are balanced trees), but a few thousand levels of a debug build's frames do
//! not fit the 2 MiB stack of a test thread or a spawned thread. [`with_large_stack`] runs a
//! pass on a helper thread whose stack is sized for the deepest tree the parser accepts, so
//! that the public entry points are safe on any caller's stack. A pass already on such a
//! thread (`compile` calls `check`, which parses) runs in place.

use std::cell::Cell;
use std::sync::Mutex;

/// The stack of the helper thread. It is reserved address space, not memory: pages are only
/// committed as the recursion touches them, so ordinary models use a few hundred KiB of it.
pub(crate) const STACK_BYTES: usize = 1 << 30;

thread_local! {
    /// Whether this thread is a helper thread of [`with_large_stack`].
    static ON_LARGE_STACK: Cell<bool> = const { Cell::new(false) };
}

/// Runs `f` on a thread with a stack of [`STACK_BYTES`] and returns its result; a panic in `f`
/// resumes on the caller's thread. When this thread already is such a helper, or no thread can
/// be started, `f` runs here.
pub(crate) fn with_large_stack<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    if ON_LARGE_STACK.get() {
        return f();
    }
    // The closure is handed over through a mutex so that it is still here when the thread
    // cannot be spawned (the builder consumes what it is given).
    let work = Mutex::new(Some(f));
    let take = || work.lock().ok().and_then(|mut w| w.take());
    let outcome = std::thread::scope(|scope| {
        let spawned = std::thread::Builder::new()
            .name("model-dsl".into())
            .stack_size(STACK_BYTES)
            .spawn_scoped(scope, || {
                ON_LARGE_STACK.set(true);
                take().map(|f| f())
            });
        spawned.ok().map(|handle| handle.join())
    });
    match outcome {
        Some(Ok(Some(value))) => value,
        Some(Err(panic)) => std::panic::resume_unwind(panic),
        // Not spawned (or the work was already taken, which cannot happen): run here.
        Some(Ok(None)) | None => match take() {
            Some(f) => f(),
            None => unreachable!("the work of `with_large_stack` ran nowhere"),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_once_and_nests_in_place() {
        let outer = with_large_stack(|| {
            assert!(ON_LARGE_STACK.get(), "on the helper thread");
            let id = std::thread::current().id();
            with_large_stack(move || std::thread::current().id() == id)
        });
        assert!(outer, "a nested call runs on the same helper thread");
        assert!(!ON_LARGE_STACK.get(), "the caller's thread is not marked");
    }

    #[test]
    fn panics_reach_the_caller() {
        let result = std::panic::catch_unwind(|| with_large_stack(|| panic!("inside")));
        let payload = result.expect_err("the panic propagates");
        assert_eq!(payload.downcast_ref::<&str>(), Some(&"inside"));
    }
}
