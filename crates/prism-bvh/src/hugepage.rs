//! Large build arrays backed by transparent huge pages where the system offers them.
//!
//! A build over a million triangles writes about 110 MB of freshly allocated memory (the
//! builder's boxes, the BVH2 nodes, the wide nodes, the triangle groups). In 4 KiB pages that
//! is some 28 000 page faults, each of which zeroes its page in the kernel: about a tenth of
//! the build's CPU time. Linux maps a region advised `MADV_HUGEPAGE` (`madvise(2)`) with
//! 2 MiB pages where it can, 512 times fewer faults for the same bytes (Embree's allocator
//! advises its large blocks the same way). The advice is a hint: memory contents and validity do not change,
//! and where it is refused (or off Linux) the vector is an ordinary one.

/// The size of an x86-64 (and most aarch64) transparent huge page.
const HUGE_PAGE: usize = 2 << 20;

/// `Vec::with_capacity(capacity)`, its buffer advised for huge pages before anything is
/// written to it (where it spans at least one whole, aligned huge page).
pub(crate) fn vec_with_capacity<T>(capacity: usize) -> Vec<T> {
    let v = Vec::with_capacity(capacity);
    advise(
        v.as_ptr() as usize,
        v.capacity().saturating_mul(size_of::<T>()),
    );
    v
}

/// Advises the whole huge pages inside `[start, start + bytes)`.
#[cfg(target_os = "linux")]
fn advise(start: usize, bytes: usize) {
    let (Some(begin), Some(end)) = (
        start.checked_next_multiple_of(HUGE_PAGE),
        start.checked_add(bytes).map(|e| e / HUGE_PAGE * HUGE_PAGE),
    ) else {
        return;
    };
    if end > begin {
        // SAFETY: `[begin, end)` lies inside one live allocation of ours (the vector's
        // buffer), page aligned. `MADV_HUGEPAGE` only changes how the kernel backs the range
        // with physical pages: no byte of it changes, no mapping is added or removed, so no
        // reference anywhere is invalidated. The result is ignored: a refused hint leaves
        // ordinary pages.
        unsafe {
            libc::madvise(begin as *mut libc::c_void, end - begin, libc::MADV_HUGEPAGE);
        }
    }
}

/// Huge pages are advised on Linux only.
#[cfg(not(target_os = "linux"))]
fn advise(_start: usize, _bytes: usize) {}

#[cfg(test)]
mod tests {
    use super::*;

    /// An advised vector is an ordinary one: the capacity asked for, written across several
    /// huge pages, advised again once written (a destructive advice such as `MADV_DONTNEED`
    /// would zero it), read back unchanged, and grown past its capacity.
    #[test]
    fn advised_vectors_keep_what_is_written() {
        let value = |i: usize| (i as u32).wrapping_mul(2_654_435_761);
        let n = 3 * HUGE_PAGE / 4 + 1000;
        let mut v: Vec<u32> = vec_with_capacity(n);
        assert!(v.capacity() >= n && v.is_empty());
        v.extend((0..n).map(value));
        advise(v.as_ptr() as usize, v.len() * size_of::<u32>());
        v.push(7);
        assert!((0..n).all(|i| v[i] == value(i)));
        assert_eq!(v[n], 7);
        let small: Vec<u64> = vec_with_capacity(3);
        assert!(small.capacity() >= 3);
    }
}
