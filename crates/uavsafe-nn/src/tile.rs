//! Tiles of whole output rows, the unit of parallel work of the inference kernels
//! ([`crate::conv_kernel`], [`crate::fire_kernel`] at batch 1), and the strided matrix product
//! through which each tile writes its columns of a shared output.
//!
//! One frame has too few samples to spread over threads, so its maps are cut into bands of rows.
//! The cut depends on the map's shape only, never on the thread count, so every output value is
//! the same sum however many threads run the tiles.

/// Rows per tile of an `h × w` map so that a tile holds about `columns` output positions, and at
/// least two tiles when the map has two rows: a frame then keeps two threads busy.
pub(crate) fn rows_per_tile(h: usize, w: usize, columns: usize) -> usize {
    (columns / w.max(1)).clamp(1, h.div_ceil(2).max(1))
}

/// A pointer to an output that tiles write in parallel, each its own disjoint elements.
#[derive(Clone, Copy)]
pub(crate) struct SharedOut(*mut f32);

// SAFETY: the kernels that share it write disjoint elements of one live allocation (each call
// site states which).
unsafe impl Send for SharedOut {}
unsafe impl Sync for SharedOut {}

impl SharedOut {
    /// The pointer (a method, so that closures capture the `Send` wrapper, not its field).
    pub(crate) fn get(self) -> *mut f32 {
        self.0
    }
}

/// A vector of `len` values that `fill` writes, given a pointer to their storage: for outputs
/// whose tiles write every element, which a zeroed allocation would clear only to overwrite (at
/// full resolution some 18 MB a frame).
///
/// # Safety
/// `fill` must write all `len` elements from the pointer before it returns; it must not read an
/// element it has not written.
pub(crate) unsafe fn filled_by(len: usize, fill: impl FnOnce(SharedOut)) -> Vec<f32> {
    let mut v = Vec::with_capacity(len);
    if cfg!(any(test, debug_assertions)) {
        // NaN where nothing was written, so that the kernels' tests see a missed element.
        v.resize(len, f32::NAN);
    }
    fill(SharedOut(v.as_mut_ptr()));
    // SAFETY: the caller guarantees that `fill` initialised all `len` elements, within the
    // capacity reserved above.
    unsafe { v.set_len(len) };
    v
}

thread_local! {
    /// A tile's column matrix, kept per thread between calls: a fresh buffer per tile would fault
    /// its pages in every time.
    static SCRATCH: std::cell::RefCell<Vec<f32>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// `f` on this thread's scratch buffer of `len` values (their contents unspecified). `f` must not
/// wait on rayon work: a tile stolen meanwhile on this thread would ask for the same buffer.
pub(crate) fn with_scratch<R>(len: usize, f: impl FnOnce(&mut [f32]) -> R) -> R {
    SCRATCH.with_borrow_mut(|buf| {
        if buf.len() < len {
            buf.resize(len, 0.0);
        }
        f(&mut buf[..len])
    })
}

/// `dst[i·dst_rs + j] = bias[i] + Σ_l a[i·a_rs + l] · b[l·b_rs + j]` for `i < m`, `j < n`, `l < k`,
/// ReLU applied if `relu`: a product with row-major operands into rows of a wider output, on one
/// thread.
///
/// # Safety
/// `dst` must be valid for writes and `a`, `b` for reads at every offset the formula names, and
/// no other thread may touch those elements of `dst` during the call.
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn bias_gemm_rows(
    dst: *mut f32,
    dst_rs: usize,
    (m, n, k): (usize, usize, usize),
    a: *const f32,
    a_rs: usize,
    b: *const f32,
    b_rs: usize,
    bias: &[f32],
    relu: bool,
) {
    debug_assert_eq!(bias.len(), m);
    // SAFETY: the caller guarantees every named element is valid and not shared.
    unsafe {
        for (i, &v) in bias.iter().enumerate() {
            std::slice::from_raw_parts_mut(dst.add(i * dst_rs), n).fill(v);
        }
        if k > 0 {
            gemm::gemm(
                m,
                n,
                k,
                dst,
                1,
                dst_rs as isize,
                true,
                a,
                1,
                a_rs as isize,
                b,
                1,
                b_rs as isize,
                1.0,
                1.0,
                false,
                false,
                false,
                gemm::Parallelism::None,
            );
        }
        if relu {
            for i in 0..m {
                for v in std::slice::from_raw_parts_mut(dst.add(i * dst_rs), n) {
                    *v = v.max(0.0);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiles_cover_the_map_in_at_least_two_bands() {
        assert_eq!(rows_per_tile(64, 86, 1024), 11);
        assert_eq!(rows_per_tile(16, 21, 1024), 8);
        assert_eq!(rows_per_tile(1, 5000, 1024), 1);
        assert_eq!(rows_per_tile(129, 172, 2048), 11);
        assert_eq!(rows_per_tile(3, 4000, 1024), 1);
    }

    #[test]
    fn a_strided_product_writes_only_its_rows_columns() {
        // 2×3 · 3×2 into columns 1..3 of a 2×4 output, bias and ReLU.
        let a = [1.0, 2.0, 3.0, -1.0, -2.0, -3.0];
        let b = [1.0, 0.0, 0.0, 1.0, 1.0, 1.0];
        let mut out = [9.0f32; 8];
        unsafe {
            bias_gemm_rows(
                out.as_mut_ptr().add(1),
                4,
                (2, 2, 3),
                a.as_ptr(),
                3,
                b.as_ptr(),
                2,
                &[0.5, 1.0],
                true,
            );
        }
        // Row 0: [1+3, 2+3] + 0.5; row 1: [−4, −5] + 1 through the ReLU.
        assert_eq!(out, [9.0, 4.5, 5.5, 9.0, 9.0, 0.0, 0.0, 9.0]);
    }
}
