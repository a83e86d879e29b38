//! Why a running job is being stopped. One flag is what the library sees (its
//! `Control` cancel flag); the reasons say what the stop means when the run
//! returns. A lost lease wins over everything (the job is no longer this
//! instance's: nothing of the run is recorded), then a client's cancel, then a
//! timeout, then shutdown, so cancel + SIGTERM never becomes a requeue.

use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};

const CANCEL: u8 = 1;
const TIMEOUT: u8 = 2;
const SHUTDOWN: u8 = 4;
const LOST: u8 = 8;

#[derive(Debug, Default)]
pub struct Stop {
    flag: AtomicBool,
    reasons: AtomicU8,
}

/// What a stop means, by precedence.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reason {
    /// On a shared store: the job's lease ran out and another instance took
    /// it back; this run writes nothing more.
    LeaseLost,
    Canceled,
    TimedOut,
    ShuttingDown,
}

impl Stop {
    fn set(&self, bit: u8) {
        self.reasons.fetch_or(bit, Ordering::SeqCst);
        self.flag.store(true, Ordering::SeqCst);
    }

    /// A client asked to cancel.
    pub fn cancel(&self) {
        self.set(CANCEL)
    }

    /// The job ran past `--max-job-seconds`.
    pub fn timeout(&self) {
        self.set(TIMEOUT)
    }

    /// The server is shutting down.
    pub fn shutdown(&self) {
        self.set(SHUTDOWN)
    }

    /// The job's lease was lost (shared store).
    pub fn lease_lost(&self) {
        self.set(LOST)
    }

    /// Stop without a reason of its own (the job failed another way, e.g. its
    /// events cannot be stored).
    pub fn halt(&self) {
        self.flag.store(true, Ordering::SeqCst);
    }

    /// The flag the library polls.
    pub fn flag(&self) -> &AtomicBool {
        &self.flag
    }

    pub fn reason(&self) -> Option<Reason> {
        let r = self.reasons.load(Ordering::SeqCst);
        if r & LOST != 0 {
            Some(Reason::LeaseLost)
        } else if r & CANCEL != 0 {
            Some(Reason::Canceled)
        } else if r & TIMEOUT != 0 {
            Some(Reason::TimedOut)
        } else if r & SHUTDOWN != 0 {
            Some(Reason::ShuttingDown)
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cancel_wins_over_timeout_and_shutdown() {
        let s = Stop::default();
        assert_eq!(s.reason(), None);
        assert!(!s.flag().load(Ordering::SeqCst));
        s.shutdown();
        assert_eq!(s.reason(), Some(Reason::ShuttingDown));
        s.timeout();
        assert_eq!(s.reason(), Some(Reason::TimedOut));
        s.cancel();
        assert_eq!(s.reason(), Some(Reason::Canceled));
        assert!(s.flag().load(Ordering::SeqCst));
    }
}
