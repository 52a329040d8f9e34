//! A deadline around each blocking transport call: MPI's calls cannot time out, so a thread
//! watches the one in flight and ends the process when it outlasts its deadline. `mpirun`
//! then ends every other rank of the job: a lost rank never leaves the others hanging.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The watching thread's view: what is in flight, and until when it may take.
type InFlight = Arc<Mutex<Option<(Instant, String)>>>;

/// Watches this rank's blocking calls.
pub struct Watchdog {
    in_flight: InFlight,
    timeout: Duration,
}

impl Watchdog {
    /// Starts the watching thread for `rank`; each call may take `timeout`.
    pub fn start(rank: usize, timeout: Duration) -> Watchdog {
        let in_flight: InFlight = Arc::new(Mutex::new(None));
        let watched = in_flight.clone();
        std::thread::spawn(move || loop {
            std::thread::sleep(Duration::from_millis(100));
            let late = match watched.lock() {
                Ok(guard) => guard
                    .as_ref()
                    .filter(|(deadline, _)| Instant::now() > *deadline)
                    .map(|(_, what)| what.clone()),
                Err(_) => None,
            };
            if let Some(what) = late {
                eprintln!(
                    "voxcast: rank {rank}: {what}: no answer within {:.0} s (a rank failed or hangs); stopping the job",
                    timeout.as_secs_f64()
                );
                std::process::exit(3);
            }
        });
        Watchdog { in_flight, timeout }
    }

    /// Watches the call `what` until the guard is dropped.
    pub fn guard(&self, what: impl Into<String>) -> Guard<'_> {
        if let Ok(mut g) = self.in_flight.lock() {
            *g = Some((Instant::now() + self.timeout, what.into()));
        }
        Guard { watchdog: self }
    }
}

/// The watched call in flight; dropping it ends the watch.
pub struct Guard<'a> {
    watchdog: &'a Watchdog,
}

impl Drop for Guard<'_> {
    fn drop(&mut self) {
        if let Ok(mut g) = self.watchdog.in_flight.lock() {
            *g = None;
        }
    }
}
