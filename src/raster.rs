//! Evaluating a function at every pixel, in parallel, in storage order.
//!
//! Storage order is the order of the files: row `r = 0` is the top of the image, which
//! holds the lecture's row `j = Y − 1`; within a row `i` runs left to right. Rows are
//! evaluated in parallel with rayon, but every result lands in its own slot, so the
//! output is the same bit for bit whatever the thread count.

use rayon::prelude::*;

/// `f(i, j)` for every pixel of an `X × Y` image, in storage order.
pub fn map_pixels<P, F>(x: u32, y: u32, f: F) -> Vec<P>
where
    P: Send,
    F: Fn(u32, u32) -> P + Sync,
{
    map_rows(x, y, |j, row| row.extend((0..x).map(|i| f(i, j))))
}

/// Like [`map_pixels`], but `fill(j, row)` pushes the `X` results of lecture row `j`
/// itself (for loops that want per-row set-up).
pub fn map_rows<P, F>(x: u32, y: u32, fill: F) -> Vec<P>
where
    P: Send,
    F: Fn(u32, &mut Vec<P>) + Sync,
{
    let rows: Vec<Vec<P>> = (0..y)
        .into_par_iter()
        .map(|r| {
            let mut row = Vec::with_capacity(x as usize);
            fill(y - 1 - r, &mut row);
            debug_assert_eq!(row.len(), x as usize);
            row
        })
        .collect();
    rows.into_iter().flatten().collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn storage_order_puts_the_top_row_first() {
        let v = map_pixels(3, 2, |i, j| (i, j));
        assert_eq!(v, vec![(0, 1), (1, 1), (2, 1), (0, 0), (1, 0), (2, 0)]);
    }
}
