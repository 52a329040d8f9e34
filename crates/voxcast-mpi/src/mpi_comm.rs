//! The MPI transport (rsmpi): MPI_Sendrecv for radix-k's exchanges, point-to-point sends to
//! rank 0 for gathers (messages vary in size), MPI_Bcast for broadcasts. Each blocking call
//! runs under the [`Watchdog`]: one that outlasts the timeout ends the process, and `mpirun`
//! the job.

use std::time::Duration;

use mpi::point_to_point::send_receive_into;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;

use crate::comm::Comm;
use crate::error::{Error, Result};
use crate::watchdog::Watchdog;

/// The job's ranks over MPI (`MPI_COMM_WORLD`).
pub struct MpiComm {
    // Finalizes MPI when dropped, so it outlives the communicator.
    world: SimpleCommunicator,
    _universe: mpi::environment::Universe,
    watchdog: Watchdog,
}

impl MpiComm {
    /// Initializes MPI; each blocking call may then take `timeout`.
    pub fn init(timeout: Duration) -> Result<MpiComm> {
        let universe = mpi::initialize()
            .ok_or_else(|| Error::Transport("MPI was already initialized".into()))?;
        let world = universe.world();
        let watchdog = Watchdog::start(world.rank() as usize, timeout);
        Ok(MpiComm {
            world,
            _universe: universe,
            watchdog,
        })
    }
}

impl Comm for MpiComm {
    fn rank(&self) -> usize {
        self.world.rank() as usize
    }

    fn size(&self) -> usize {
        self.world.size() as usize
    }

    fn exchange(&self, to: usize, out: &[u8], from: usize) -> Result<Vec<u8>> {
        let _watch = self.watchdog.guard(format!(
            "sending to rank {to} and receiving from rank {from}"
        ));
        let (dest, source) = (
            self.world.process_at_rank(to as i32),
            self.world.process_at_rank(from as i32),
        );
        // The sizes first, so the receiving buffer fits.
        let mut theirs = 0u64;
        send_receive_into(&(out.len() as u64), &dest, &mut theirs, &source);
        let mut buf = vec![0u8; theirs as usize];
        send_receive_into(out, &dest, &mut buf[..], &source);
        Ok(buf)
    }

    fn gather(&self, data: &[u8]) -> Result<Option<Vec<Vec<u8>>>> {
        let root = self.world.process_at_rank(0);
        if self.rank() != 0 {
            let _watch = self.watchdog.guard("sending to rank 0");
            root.send(data);
            return Ok(None);
        }
        let mut all = vec![data.to_vec()];
        for r in 1..self.size() {
            let _watch = self.watchdog.guard(format!("receiving from rank {r}"));
            let (msg, _) = self.world.process_at_rank(r as i32).receive_vec::<u8>();
            all.push(msg);
        }
        Ok(Some(all))
    }

    fn broadcast(&self, data: &[u8]) -> Result<Vec<u8>> {
        let _watch = self.watchdog.guard("a broadcast from rank 0");
        let root = self.world.process_at_rank(0);
        let mut len = data.len() as u64;
        root.broadcast_into(&mut len);
        let mut buf = if self.rank() == 0 {
            data.to_vec()
        } else {
            vec![0u8; len as usize]
        };
        root.broadcast_into(&mut buf[..]);
        Ok(buf)
    }
}
