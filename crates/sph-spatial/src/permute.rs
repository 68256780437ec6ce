//! Applying a reordering permutation to per-particle arrays.

use rayon::prelude::*;

/// Gathers `dst[k] = src[order[k]]` in parallel, replacing the contents of
/// `dst` (its length becomes `order.len()`; no allocation if its capacity
/// suffices).
///
/// With `order` from [`Grid::sorting_permutation`](crate::Grid::sorting_permutation)
/// this moves a solver's arrays into cell order; apply it to every
/// per-particle array so indices stay consistent.
///
/// # Panics
/// If some `order[k] as usize >= src.len()`.
pub fn permute<T: Copy + Send + Sync>(src: &[T], order: &[u32], dst: &mut Vec<T>) {
    order
        .par_iter()
        .map(|&k| src[k as usize])
        .collect_into_vec(dst);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gathers() {
        let mut dst = vec![0u8; 1];
        permute(&[10u8, 11, 12, 13], &[3, 0, 2, 1], &mut dst);
        assert_eq!(dst, [13, 10, 12, 11]);
        permute(&[1u8], &[], &mut dst);
        assert!(dst.is_empty());
    }

    #[test]
    #[should_panic]
    fn out_of_range_index_panics() {
        let mut dst = Vec::new();
        permute(&[1u8, 2], &[2], &mut dst);
    }
}
