//! The few message patterns compositing needs, over MPI (`mpi_comm`, feature `mpi`) or over
//! threads of one process ([`LocalComm`], what the tests run N ranks on).

use std::sync::mpsc::{channel, Receiver, RecvTimeoutError, Sender};
use std::sync::Mutex;
use std::time::Duration;

use crate::error::{Error, Result};

/// A group of ranks that exchange byte messages. Every rank calls the same operations in the
/// same order; a wait that outlasts the transport's timeout is an error (never a hang).
pub trait Comm {
    /// This rank, `0..size`.
    fn rank(&self) -> usize;
    /// How many ranks there are.
    fn size(&self) -> usize;
    /// Sends `out` to `to` while receiving the message `from` sends to this rank (both may
    /// be this rank's own partners in a ring: MPI_Sendrecv).
    fn exchange(&self, to: usize, out: &[u8], from: usize) -> Result<Vec<u8>>;
    /// Every rank's `data`, in rank order, at rank 0 (`None` elsewhere).
    fn gather(&self, data: &[u8]) -> Result<Option<Vec<Vec<u8>>>>;
    /// Rank 0's `data` (ignored elsewhere), on every rank.
    fn broadcast(&self, data: &[u8]) -> Result<Vec<u8>>;
}

/// Every rank's `data` on every rank: a gather, then a broadcast of the lot.
pub fn all_gather(comm: &dyn Comm, data: &[u8]) -> Result<Vec<Vec<u8>>> {
    let gathered = comm.gather(data)?;
    let packed = gathered.map(|parts| pack(&parts)).unwrap_or_default();
    unpack(&comm.broadcast(&packed)?)
}

/// Length-prefixed concatenation of `parts`.
pub fn pack(parts: &[Vec<u8>]) -> Vec<u8> {
    let mut out = Vec::new();
    for p in parts {
        out.extend_from_slice(&(p.len() as u64).to_le_bytes());
        out.extend_from_slice(p);
    }
    out
}

/// The parts of [`pack`]'s output.
pub fn unpack(mut bytes: &[u8]) -> Result<Vec<Vec<u8>>> {
    let mut parts = Vec::new();
    while !bytes.is_empty() {
        let bad = || Error::Transport("a packed message is truncated".into());
        let len = bytes.get(..8).ok_or_else(bad)?;
        let len = u64::from_le_bytes(len.try_into().map_err(|_| bad())?) as usize;
        let part = bytes.get(8..8 + len).ok_or_else(bad)?;
        parts.push(part.to_vec());
        bytes = &bytes[8 + len..];
    }
    Ok(parts)
}

/// N ranks as threads of one process: rank i's messages from rank j arrive in order on their
/// own channel, so the ranks pair up exactly as over MPI.
pub struct LocalComm {
    rank: usize,
    size: usize,
    /// `to[j]`: sends to rank j.
    to: Vec<Sender<Vec<u8>>>,
    /// `from[j]`: receives from rank j.
    from: Vec<Mutex<Receiver<Vec<u8>>>>,
    timeout: Duration,
}

impl LocalComm {
    /// `size` connected ranks, each waiting at most `timeout` for a message.
    pub fn group(size: usize, timeout: Duration) -> Vec<LocalComm> {
        // senders[i][j] and receivers[j][i]: the channel from rank i to rank j.
        let mut senders: Vec<Vec<Sender<Vec<u8>>>> = (0..size).map(|_| Vec::new()).collect();
        let mut receivers: Vec<Vec<Option<Receiver<Vec<u8>>>>> = (0..size)
            .map(|_| (0..size).map(|_| None).collect())
            .collect();
        for (i, row) in senders.iter_mut().enumerate() {
            for receiving in receivers.iter_mut() {
                let (s, r) = channel();
                row.push(s);
                receiving[i] = Some(r);
            }
        }
        senders
            .into_iter()
            .zip(receivers)
            .enumerate()
            .map(|(rank, (to, from))| LocalComm {
                rank,
                size,
                to,
                from: from.into_iter().flatten().map(Mutex::new).collect(),
                timeout,
            })
            .collect()
    }

    fn send(&self, to: usize, data: &[u8]) -> Result<()> {
        self.to[to]
            .send(data.to_vec())
            .map_err(|_| Error::Transport(format!("rank {to} has gone")))
    }

    fn receive(&self, from: usize) -> Result<Vec<u8>> {
        let channel = self.from[from]
            .lock()
            .map_err(|_| Error::Transport("a receiving thread panicked".into()))?;
        channel.recv_timeout(self.timeout).map_err(|e| match e {
            RecvTimeoutError::Timeout => Error::Transport(format!(
                "rank {}: no message from rank {from} within {:.0} s",
                self.rank,
                self.timeout.as_secs_f64()
            )),
            RecvTimeoutError::Disconnected => Error::Transport(format!("rank {from} has gone")),
        })
    }
}

impl Comm for LocalComm {
    fn rank(&self) -> usize {
        self.rank
    }

    fn size(&self) -> usize {
        self.size
    }

    fn exchange(&self, to: usize, out: &[u8], from: usize) -> Result<Vec<u8>> {
        self.send(to, out)?;
        self.receive(from)
    }

    fn gather(&self, data: &[u8]) -> Result<Option<Vec<Vec<u8>>>> {
        if self.rank != 0 {
            self.send(0, data)?;
            return Ok(None);
        }
        let mut all = vec![data.to_vec()];
        for r in 1..self.size {
            all.push(self.receive(r)?);
        }
        Ok(Some(all))
    }

    fn broadcast(&self, data: &[u8]) -> Result<Vec<u8>> {
        if self.rank == 0 {
            for r in 1..self.size {
                self.send(r, data)?;
            }
            return Ok(data.to_vec());
        }
        self.receive(0)
    }
}
