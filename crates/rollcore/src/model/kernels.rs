//! The 6×6 matrix product the zero-order hold's series runs on: one portable loop and, on x86-64
//! with AVX (detected at run time), its VEX-encoded kernel with the same products in the same
//! order (the same bits).

/// A 6×6 matrix, column-major: A, and [B | d] (five input columns and the offset).
pub(super) type M6 = [f64; 36];

/// out = x·y for column-major 6×6 matrices: one small loop every product of `zoh` shares
/// (nalgebra's operators gave each product its own copy of the code and its own temporary).
/// On x86-64 with AVX (every x86-64 CPU since 2011 but a few low-power ones; detected at run
/// time, as the wheel is built for the x86-64 baseline) the VEX-encoded kernel: the same products
/// and sums in the same order, so the same bits, in 350 instructions a call instead of 450.
#[inline(never)]
pub(super) fn mul6(x: &M6, y: &M6, out: &mut M6) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU has AVX, checked just now
        return unsafe { mul6_avx(x, y, out) };
    }
    mul6_portable(x, y, out)
}

/// `mul6` for any target: column j of the product is Σ_k x_k·y_kj, summed from k = 0 up
/// (the order the AVX kernel keeps). Out of line: the dispatcher stays a test and a jump.
#[inline(never)]
pub(super) fn mul6_portable(x: &M6, y: &M6, out: &mut M6) {
    for j in 0..6 {
        let mut col = [0.0; 6];
        for k in 0..6 {
            let ykj = y[6 * j + k];
            let xk = &x[6 * k..6 * k + 6];
            for i in 0..6 {
                col[i] += xk[i] * ykj;
            }
        }
        out[6 * j..6 * j + 6].copy_from_slice(&col);
    }
}

/// `mul6` with AVX's encoding in 128-bit registers: each column of the product is three
/// accumulators of two rows, six broadcasts of y_kj, multiplies (x read from memory, unaligned,
/// which only the VEX encoding allows as an operand) and adds. (The baseline code LLVM makes of
/// `mul6_portable` pairs columns, not rows, and spills: 450 instructions a call, this 350.)
/// Separate multiply and add, no FMA: a fused multiply-add rounds once and would change the
/// bits, and with them the bit-for-bit replay of a run on a CPU without FMA. Not 256-bit: that
/// kernel took ~240 instructions, but the calls after other work had the slower tail in four of
/// five interleaved A/B runs (`tools/ab/run.sh`; a 256-bit multiply is a "heavy" instruction for
/// which a core may change its power license first).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
pub(super) unsafe fn mul6_avx(x: &M6, y: &M6, out: &mut M6) {
    use std::arch::x86_64::*;
    let (xp, op) = (x.as_ptr(), out.as_mut_ptr());
    for j in 0..6 {
        let mut acc = [_mm_setzero_pd(); 3];
        for k in 0..6 {
            let b = _mm_set1_pd(y[6 * j + k]);
            for (r, a) in acc.iter_mut().enumerate() {
                // SAFETY: 6k + 2r + 1 ≤ 35, inside x's 36 entries; unaligned load
                *a = _mm_add_pd(*a, _mm_mul_pd(unsafe { _mm_loadu_pd(xp.add(6 * k + 2 * r)) }, b));
            }
        }
        for (r, a) in acc.iter().enumerate() {
            // SAFETY: 6j + 2r + 1 ≤ 35, inside out's 36 entries; out is borrowed mutably, so it
            // overlaps neither x nor y
            unsafe { _mm_storeu_pd(op.add(6 * j + 2 * r), *a) };
        }
    }
}
