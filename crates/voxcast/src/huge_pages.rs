//! Asks for large voxel buffers to be backed by 2 MiB pages where the operating system offers
//! them (Linux's transparent huge pages; numpy does the same for its arrays).
//!
//! Why, for rendering: a sample's reconstruction reads neighbouring z-planes, which in an
//! x-fastest grid lie `dims[0]·dims[1]` voxels apart, each on its own 4 KiB page. A 256³ float
//! volume spans 16384 such pages, far more than the TLB holds, so a ray packet's gathers pay
//! page walks; in 2 MiB pages the same volume is 32 pages. Why, for reading: filling 150 MB of
//! 4 KiB pages spends about half its time in page faults.
//!
//! With transparent huge pages in `madvise` mode (the common default) memory gets them only
//! when asked, and only pages not yet touched are cheap to give them, so buffers are advised
//! right after allocation, before they are filled. This is advice: contents never change,
//! and where the system declines (huge pages set to `never`, none free, not Linux) the buffer
//! is backed as it would have been. `VOXCAST_HUGE_PAGES=0` turns it off (to measure what it
//! is worth).

/// Buffers smaller than this are left alone (the TLB reaches them anyway).
const THRESHOLD: usize = 4 << 20;

/// Advises that `buffer` (freshly allocated, ideally not yet written) be backed by huge
/// pages. Only the whole 2 MiB pages inside it can be.
pub fn advise_huge_pages<T>(buffer: &mut [T]) {
    let bytes = std::mem::size_of_val(buffer);
    if bytes < THRESHOLD || std::env::var_os("VOXCAST_HUGE_PAGES").is_some_and(|v| v == "0") {
        return;
    }
    #[cfg(target_os = "linux")]
    {
        // madvise wants a page-aligned start; the allocator's header may precede the data.
        const PAGE: usize = 4096;
        let start = (buffer.as_mut_ptr() as usize).next_multiple_of(PAGE);
        let end = buffer.as_mut_ptr() as usize + bytes;
        if start < end {
            // SAFETY: [start, end) lies inside `buffer`, which the caller holds exclusively;
            // MADV_HUGEPAGE changes how the memory is backed, never what it holds. A refusal
            // (its return value) leaves everything as it was.
            unsafe {
                libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE);
            }
        }
    }
}

/// An empty vector with room for `n` elements, advised onto huge pages before anything is
/// written to it (fill it with `extend` or `push`).
pub fn vec_with_capacity<T>(n: usize) -> Vec<T> {
    let mut v = Vec::with_capacity(n);
    advise_huge_pages(v.spare_capacity_mut());
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn advice_marks_the_mapping_and_keeps_every_value() {
        let n = 3 * (8 << 20) / 4 + 123;
        let mut data: Vec<u32> = (0..n as u32)
            .map(|i| i.wrapping_mul(2_654_435_761))
            .collect();
        advise_huge_pages(&mut data);
        assert!(data
            .iter()
            .enumerate()
            .all(|(i, &v)| v == (i as u32).wrapping_mul(2_654_435_761)));
        #[cfg(target_os = "linux")]
        assert_advised(data.as_ptr() as usize);
        let mut v = vec_with_capacity(n);
        assert!(v.capacity() >= n && v.is_empty());
        v.extend((0..n).map(|i| i as u16));
        assert!(v.iter().enumerate().all(|(i, &x)| x == i as u16));
        #[cfg(target_os = "linux")]
        assert_advised(v.as_ptr() as usize);
    }

    /// The mapping holding `address` carries the huge-page advice (`hg` among its VmFlags in
    /// /proc/self/smaps) — wherever the kernel has transparent huge pages at all.
    #[cfg(target_os = "linux")]
    fn assert_advised(address: usize) {
        let thp = std::path::Path::new("/sys/kernel/mm/transparent_hugepage/enabled");
        if !thp.exists() || std::env::var_os("VOXCAST_HUGE_PAGES").is_some_and(|v| v == "0") {
            eprintln!("no transparent huge pages here (or turned off): advice not checked");
            return;
        }
        let smaps = std::fs::read_to_string("/proc/self/smaps").expect("/proc/self/smaps");
        let mut inside = false;
        for line in smaps.lines() {
            let range = line
                .split_whitespace()
                .next()
                .and_then(|r| r.split_once('-'));
            // A mapping's header line starts with its address range (`lo-hi`, hexadecimal).
            if let Some((lo, hi)) = range {
                if let (Ok(lo), Ok(hi)) =
                    (usize::from_str_radix(lo, 16), usize::from_str_radix(hi, 16))
                {
                    // The advised range starts at the first page boundary past `address`.
                    let page = address.next_multiple_of(4096);
                    inside = lo <= page && page < hi;
                    continue;
                }
            }
            if inside && line.starts_with("VmFlags:") {
                assert!(
                    line.split_whitespace().any(|f| f == "hg"),
                    "buffer at {address:#x} not advised: {line}"
                );
                return;
            }
        }
        panic!("no mapping holds {address:#x}");
    }
}
