//! A store that cannot be reached now: the one kind of store error that is
//! transient. It is an [`Error::Failed`] whose stage is [`UNAVAILABLE`]:
//! the database is down, restarting, refusing connections, out of pool
//! connections, or did not answer in time. Callers wait it out (a job's end
//! is retried, an event stream reads again) or answer 503
//! `store_unavailable` with `Retry-After`; every other store error is a fault
//! (a bug, a broken schema) and stays a 500.

use crate::error::Error;

/// The stage of a store error that is an outage, and the HTTP error code
/// of a request that needed the store then.
pub const UNAVAILABLE: &str = "store_unavailable";

/// The store cannot be reached now: `message` says how.
pub fn unavailable(message: impl Into<String>) -> Error {
    Error::failed(UNAVAILABLE, message)
}

/// Whether `e` is an outage of the store (transient), not a fault.
pub fn is_unavailable(e: &Error) -> bool {
    matches!(e, Error::Failed { stage, .. } if stage == UNAVAILABLE)
}
