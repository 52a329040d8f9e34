//! Decoded chunks kept for the bricks that share them: a brick with its apron straddles up to
//! 27 store chunks and zarrs decodes a whole chunk to read any part of it, so without this
//! cache each chunk is decoded once per brick that overlaps it. Held to a byte capacity
//! (which the brick cache reserves from its memory budget), least recently used evicted.
//!
//! No lock is held while a chunk decodes (a decode may run rayon work of its own, and a
//! rayon thread waiting on a lock held by the thread it interrupted would deadlock): two
//! loading threads asking for the same absent chunk at the same moment both decode it, and
//! the second's copy is dropped. Bricks are loaded in a space-filling order, so this is rare.

use std::any::Any;
use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use voxcast::brick::DecodeStats;

/// A decoded chunk: `Vec<T>` of the level's voxel type, x fastest over its box.
pub(crate) type Decoded = Arc<dyn Any + Send + Sync>;

struct Entry {
    chunk: Decoded,
    bytes: u64,
    used: u64,
}

#[derive(Default)]
struct State {
    capacity: u64,
    entries: HashMap<[u64; 3], Entry>,
    bytes: u64,
    clock: u64,
    stats: DecodeStats,
}

/// Decoded chunks of one level, at most `capacity` bytes of voxels.
#[derive(Default)]
pub(crate) struct ChunkCache {
    state: Mutex<State>,
}

impl ChunkCache {
    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        // The state is only changed under the lock by code that cannot panic midway.
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Sets the capacity (evicting down to it); 0 keeps nothing.
    pub(crate) fn set_capacity(&self, bytes: u64) {
        let mut st = self.lock();
        st.capacity = bytes;
        evict(&mut st, 0);
    }

    /// What the cache has done, and holds now.
    pub(crate) fn stats(&self) -> DecodeStats {
        let st = self.lock();
        DecodeStats {
            held_bytes: st.bytes,
            ..st.stats
        }
    }

    /// Chunk `key`, decoded by `decode` (returning the chunk and its bytes) when not held.
    pub(crate) fn get_or_decode(
        &self,
        key: [u64; 3],
        decode: impl FnOnce() -> voxcast::Result<(Decoded, u64)>,
    ) -> voxcast::Result<Decoded> {
        {
            let mut st = self.lock();
            st.clock += 1;
            let clock = st.clock;
            if let Some(e) = st.entries.get_mut(&key) {
                e.used = clock;
                let chunk = e.chunk.clone();
                st.stats.hits += 1;
                return Ok(chunk);
            }
        }
        let (chunk, bytes) = decode()?;
        let mut st = self.lock();
        st.stats.decodes += 1;
        if bytes > st.capacity || st.entries.contains_key(&key) {
            return Ok(chunk);
        }
        evict(&mut st, bytes);
        let used = st.clock;
        st.bytes += bytes;
        st.entries.insert(
            key,
            Entry {
                chunk: chunk.clone(),
                bytes,
                used,
            },
        );
        Ok(chunk)
    }
}

/// Evicts least recently used chunks until `room` more bytes fit the capacity.
fn evict(st: &mut State, room: u64) {
    if st.bytes + room <= st.capacity {
        return;
    }
    let mut order: Vec<(u64, [u64; 3])> = st.entries.iter().map(|(&k, e)| (e.used, k)).collect();
    order.sort_unstable();
    for (_, k) in order {
        if st.bytes + room <= st.capacity {
            break;
        }
        if let Some(e) = st.entries.remove(&k) {
            st.bytes -= e.bytes;
            st.stats.evictions += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chunk(n: usize) -> voxcast::Result<(Decoded, u64)> {
        Ok((Arc::new(vec![0u16; n]) as Decoded, 2 * n as u64))
    }

    #[test]
    fn decodes_once_while_held_and_stays_within_capacity() {
        let cache = ChunkCache::default();
        cache.set_capacity(300);
        for _ in 0..3 {
            cache.get_or_decode([0, 0, 0], || chunk(100)).unwrap();
        }
        let s = cache.stats();
        assert_eq!((s.decodes, s.hits, s.held_bytes), (1, 2, 200));
        // A second chunk does not fit beside the first: the least recently used goes.
        cache.get_or_decode([1, 0, 0], || chunk(100)).unwrap();
        let s = cache.stats();
        assert_eq!((s.decodes, s.evictions, s.held_bytes), (2, 1, 200));
        cache.get_or_decode([0, 0, 0], || chunk(100)).unwrap();
        assert_eq!(cache.stats().decodes, 3);
        // A chunk larger than the capacity is decoded and not kept.
        cache.get_or_decode([2, 0, 0], || chunk(1000)).unwrap();
        assert!(cache.stats().held_bytes <= 300);
        cache.set_capacity(0);
        assert_eq!(cache.stats().held_bytes, 0);
    }

    #[test]
    fn a_failed_decode_is_not_kept() {
        let cache = ChunkCache::default();
        cache.set_capacity(1 << 20);
        let e = cache.get_or_decode([0, 0, 0], || Err(voxcast::Error::Unsupported("bad".into())));
        assert!(e.is_err());
        cache.get_or_decode([0, 0, 0], || chunk(10)).unwrap();
        assert_eq!(cache.stats().decodes, 1);
    }
}
