//! How a running job waits out an outage of the store
//! ([`is_unavailable`]): its events that could not be stored are held back
//! ([`Held`]) and stored, in order, with the next write that succeeds (at
//! the latest with its end); its end, with the result, is retried with a
//! growing wait ([`Backoff`]) until the store answers, the job's lease is
//! lost (another instance runs it then), or the bound runs out. Nothing of
//! a run is published before it is stored, so a follower never sees an
//! event twice or misses one.

use std::sync::Mutex;
use std::time::{Duration, Instant};

use crate::error::Result;
use crate::service::event::EventKind;
use crate::service::store::is_unavailable;
use crate::service::worker::Emitter;

/// The first wait before a job's end is stored again.
pub const FIRST_WAIT: Duration = Duration::from_millis(250);
/// The longest wait between two tries.
pub const MAX_WAIT: Duration = Duration::from_secs(5);
/// How long a job's end is retried in all; past it the end is given up and
/// the job, still `running` in the store, is taken back by a reaper once its
/// lease runs out, and runs again (on a shared store).
pub const GIVE_UP_AFTER: Duration = Duration::from_secs(15 * 60);

/// The waits between the tries to store a job's end: doubling from
/// [`FIRST_WAIT`] to [`MAX_WAIT`], for [`GIVE_UP_AFTER`] in all.
pub struct Backoff {
    next: Duration,
    until: Instant,
}

impl Default for Backoff {
    fn default() -> Backoff {
        Backoff::new(GIVE_UP_AFTER)
    }
}

impl Backoff {
    /// Tries for `total` from now.
    pub fn new(total: Duration) -> Backoff {
        Backoff {
            next: FIRST_WAIT,
            until: Instant::now() + total,
        }
    }

    /// The wait before the next try, or None once the bound has run out.
    pub fn wait(&mut self) -> Option<Duration> {
        let left = self.until.checked_duration_since(Instant::now())?;
        let w = self.next.min(left);
        self.next = (self.next * 2).min(MAX_WAIT);
        (!w.is_zero()).then_some(w)
    }
}

/// A run's events not yet stored, oldest first.
#[derive(Default)]
pub struct Held(Mutex<Vec<(EventKind, String)>>);

impl Held {
    /// Store the held events, then this one, in order, and publish each once
    /// stored. While the store cannot be reached the event is held (when
    /// `keep`: a scene's result; a progress report is dropped instead, the
    /// next one supersedes it) and Ok; any other error is returned.
    pub fn emit(&self, em: &Emitter, kind: EventKind, data: String, keep: bool) -> Result<()> {
        let mut held = self.0.lock().unwrap_or_else(|p| p.into_inner());
        while let Some((k, d)) = held.first() {
            match em.append(*k, d) {
                Ok(()) => {
                    held.remove(0);
                }
                Err(e) if is_unavailable(&e) => {
                    if keep {
                        held.push((kind, data));
                    }
                    return Ok(());
                }
                Err(e) => return Err(e),
            }
        }
        match em.append(kind, &data) {
            Ok(()) => Ok(()),
            Err(e) if is_unavailable(&e) => {
                if keep {
                    held.push((kind, data));
                }
                Ok(())
            }
            Err(e) => Err(e),
        }
    }

    /// The events still held, to be stored with the job's end.
    pub fn take(&self) -> Vec<(EventKind, String)> {
        std::mem::take(&mut *self.0.lock().unwrap_or_else(|p| p.into_inner()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_waits_double_to_their_cap_and_stop_at_the_bound() {
        let mut b = Backoff::new(Duration::from_secs(3600));
        let waits: Vec<u128> = (0..7).map(|_| b.wait().unwrap().as_millis()).collect();
        assert_eq!(waits, [250, 500, 1000, 2000, 4000, 5000, 5000]);
        let mut b = Backoff::new(Duration::ZERO);
        assert_eq!(b.wait(), None);
    }
}
