//! Whether this process is ending: once an interrupted run starts releasing what it holds
//! ([`Store::release_own`](super::Store::release_own)), it creates no temp dir and takes no
//! lease any more ([`unless_ending`]). Below the store and the leases, which both ask.

/// Set once this process releases what it holds before it exits ([`Store::release_own`](super::Store::release_own), an
/// interrupted run). A temp dir or lease is created only under the read side, the release
/// takes the write side: whatever a worker thread was about to create either exists before
/// the release (and is removed with the rest) or is refused after it, so nothing of this
/// process appears in the cache once the release is done.
static ENDING: std::sync::RwLock<bool> = std::sync::RwLock::new(false);

/// Runs `create` (making a temp dir or a lease file) unless this process is ending; see
/// [`ENDING`]. Refused with `ErrorKind::Interrupted`.
pub(crate) fn unless_ending<T>(create: impl FnOnce() -> std::io::Result<T>) -> std::io::Result<T> {
    let ending = ENDING.read().unwrap_or_else(|p| p.into_inner());
    if *ending {
        return Err(std::io::Error::new(std::io::ErrorKind::Interrupted, "the run was interrupted and is releasing its temp folders and leases"));
    }
    create()
}

/// Marks this process as ending; returns once no `create` of [`unless_ending`] is running, and
/// every later one is refused.
pub(crate) fn begin() {
    let mut ending = ENDING.write().unwrap_or_else(|p| p.into_inner());
    *ending = true;
}
