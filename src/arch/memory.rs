//! Large buffers and the kernel's pages.
//!
//! A fresh buffer costs a page fault per page on first touch: on this project's 2-core
//! machine, filling 100 MB took 42 ms with 4 KB pages and 13 ms with 2 MB ("huge")
//! pages. Linux gives an anonymous mapping huge pages when transparent huge pages are
//! `always`, or when they are `madvise` (the common default) and the program asks with
//! `madvise(MADV_HUGEPAGE)` — which is all this module does. Elsewhere it does nothing.

/// Ask the kernel to back `buffer` — a vector's untouched spare capacity — with huge pages,
/// before it is first written.
///
/// Advice only: the contents are unchanged, and if the kernel says no (no transparent
/// huge pages, an old kernel, not Linux) nothing happens. Buffers below 4 MB are left
/// alone: at least one whole 2 MB page must fit inside.
pub fn advise_huge_pages<T>(buffer: &mut [std::mem::MaybeUninit<T>]) {
    #[cfg(target_os = "linux")]
    {
        const HUGE: usize = 2 << 20;
        let bytes = std::mem::size_of_val(buffer);
        if bytes < 2 * HUGE {
            return;
        }
        let start = buffer.as_mut_ptr() as usize;
        // madvise wants a page-aligned start; round in to whole 4 KB pages.
        const PAGE: usize = 4096;
        let first = start.div_ceil(PAGE) * PAGE;
        let last = (start + bytes) / PAGE * PAGE;
        if last <= first {
            return;
        }
        // SAFETY: [first, last) lies inside `buffer`, which we borrow mutably, so the
        // range is mapped memory of this process. MADV_HUGEPAGE changes neither the
        // contents nor the validity of the pages, only how later faults are served; the
        // return value (an error if unsupported) is deliberately ignored.
        unsafe {
            libc::madvise(
                first as *mut libc::c_void,
                last - first,
                libc::MADV_HUGEPAGE,
            );
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = buffer;
}

/// Give the memory the allocator keeps free back to the kernel: between the diagnostic
/// stages of a run, so that the run's peak is its largest stage's rather than that plus
/// what the earlier ones freed. glibc keeps freed blocks below its mmap threshold (up to
/// 32 MB) in its per-thread arenas, and the stages' buffers of a few MB to a few tens
/// land there; `malloc_trim(0)` returns the free pages of every arena (measured, `--stage
/// all` at 2048 × 1536: the stages alone peak at 213–232 MB, together at 406 MB without
/// it). Elsewhere (another C library, another system) it does nothing.
pub fn release_free_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: malloc_trim only returns free memory of the allocator to the kernel; it
    // touches no allocated block, and its result (whether any was returned) is not needed.
    unsafe {
        libc::malloc_trim(0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn advice_keeps_the_contents() {
        let mut v: Vec<u32> = Vec::with_capacity(3_000_000);
        advise_huge_pages(v.spare_capacity_mut());
        v.extend(0..3_000_000);
        assert!(v.iter().enumerate().all(|(k, &x)| x == k as u32));
        let mut small: Vec<u8> = Vec::with_capacity(10);
        advise_huge_pages(small.spare_capacity_mut());
        small.extend([1u8; 10]);
        assert_eq!(small, vec![1u8; 10]);
    }
}
