//! Evaluating a function at every pixel, in parallel, in storage order.
//!
//! Storage order is the order of the files: row `r = 0` is the top of the image, which
//! holds the lecture's row `j = Y − 1`; within a row `i` runs left to right. Rows are
//! evaluated in parallel with rayon, but every result lands in its own slot, so the
//! output is the same bit for bit whatever the thread count.

use rayon::prelude::*;

/// `f(i, j)` for every pixel of an `X × Y` image, in storage order, written straight into
/// one vector (no per-row buffers). `row_done` is called once after each row finishes
/// (for progress bars); rows finish in any order.
pub fn map_pixels<P, F>(x: u32, y: u32, row_done: &(dyn Fn() + Sync), f: F) -> Vec<P>
where
    P: Send,
    F: Fn(u32, u32) -> P + Sync,
{
    let (xs, n) = (x as usize, x as usize * y as usize);
    let mut out = Vec::with_capacity(n);
    (0..n)
        .into_par_iter()
        .with_min_len(xs.max(1))
        .map(|k| {
            let (r, i) = ((k / xs) as u32, (k % xs) as u32);
            let value = f(i, y - 1 - r);
            if i + 1 == x {
                row_done();
            }
            value
        })
        .collect_into_vec(&mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn storage_order_puts_the_top_row_first() {
        let rows = std::sync::atomic::AtomicU32::new(0);
        let v = map_pixels(
            3,
            2,
            &|| _ = rows.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
            |i, j| (i, j),
        );
        assert_eq!(v, vec![(0, 1), (1, 1), (2, 1), (0, 0), (1, 0), (2, 0)]);
        assert_eq!(rows.into_inner(), 2);
    }
}
