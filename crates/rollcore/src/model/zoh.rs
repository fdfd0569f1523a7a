//! The zero-order hold of the prediction model (eq. B.6): scaling and squaring of a balanced,
//! truncated Taylor series on the 6×6 and 6×5 blocks (`zoh_in_place`).

use nalgebra::{Matrix6, Matrix6x5, Vector6};

use super::kernels::{mul6, M6};

/// Degree of the truncated Taylor series of the zero-order-hold blocks.
const ZOH_DEGREE: usize = 16;
/// 1-norm of the balanced, scaled augmented matrix below which the series is used: the
/// truncation error is below θ^(q+1)/(q+1)! ≈ 9.6e-17 relative for θ = 0.82, q = 16. The
/// step's models have a 1-norm of 4.6–5.4 at T_s = 20 ms, but a spectral radius of 0.18–0.85:
/// their entries span 2⁸ (rad/s against m/s and rad). Balanced (`balance`) the norm is 0.3–1.2
/// over 4–40 m/s, so nearly every step needs no squaring: 8 products of 6×6 matrices, against
/// 13 with degree 20, θ = 3/2 and two squarings unbalanced.
const ZOH_THETA: f64 = 0.82;
/// `balance`'s exponent for a row or column with no off-diagonal entries: the variable feeds
/// nothing (or nothing feeds it), so scaling its row down (or its column) only lowers the
/// other columns' norms; 2⁸ took the step's models as far as an unbounded search did.
const BALANCE_DECOUPLED_EXP: i32 = 8;
/// `balance`'s largest exponent either way: entries stay far from the subnormal range, where a
/// scaling by a power of two would round.
const BALANCE_MAX_EXP: i32 = 16;
/// 1/k! for k = 0..=ZOH_DEGREE.
const INV_FACT: [f64; ZOH_DEGREE + 1] = {
    let mut f = [1.0f64; ZOH_DEGREE + 1];
    let mut k = 1;
    while k <= ZOH_DEGREE {
        f[k] = f[k - 1] / k as f64;
        k += 1;
    }
    f
};

/// (Φ, Γ) = the top blocks of exp([[A, B], [0, 0]]) for A = A_c·T_s, B = B_c·T_s (eq. B.6).
///
/// Scaling and squaring on the 6×6 and 6×5 blocks instead of the 11×11 exponential: the bottom
/// rows of the augmented matrix are zero, so its k-th power is [[Aᵏ, Aᵏ⁻¹B], [0, 0]] and
/// exp = [[I + A·Ψ, Ψ·B], [0, I]] with Ψ = Σₖ Aᵏ/(k+1)!. With h = 2⁻ˢ, the blocks double by
/// Φ(2h) = Φ(h)², Γ(2h) = (Φ(h) + I)·Γ(h). A test keeps it equal to nalgebra's Padé `exp` of the
/// 11×11 matrix to 1e-14.
/// The constant input d = d_c·T_s is one more column of B: its block e comes out the same way.
pub fn zoh(a: &Matrix6<f64>, b: &Matrix6x5<f64>, d: &Vector6<f64>) -> (Matrix6<f64>, Matrix6x5<f64>, Vector6<f64>) {
    let (mut phi, mut gam, mut off) = (*a, *b, *d);
    zoh_in_place(1.0, &mut phi, &mut gam, &mut off);
    (phi, gam, off)
}

/// f = 2ᵏ for an exponent |k| ≤ 1022, built from its bits (`powi` is a call into compiler-rt).
#[inline(always)]
fn pow2(k: i32) -> f64 {
    f64::from_bits(((1023 + k) as u64) << 52)
}

/// The diagonal F = diag(f) of powers of two that balances a column-major 6×6 A, one
/// Gauss–Seidel sweep of Osborne's iteration (Parlett and Reinsch, 1969): each f_i about
/// equalises the off-diagonal 1-norms of row i and column i of F⁻¹AF (from the exponents of the
/// two sums), f and 1/f into `f`, `finv`. A scaling by a power of two does not round (entries
/// away from the subnormal range, `BALANCE_MAX_EXP`), and every sum in a product of such
/// matrices has all its terms scaled by the same power, so the series of F⁻¹AF is F⁻¹·(the
/// series of A)·F bit for bit: balancing changes only the norm, and with it how many squarings
/// `zoh` needs.
#[inline(never)]
fn balance(a: &M6, f: &mut [f64; 6], finv: &mut [f64; 6]) {
    let exponent = |x: f64| ((x.to_bits() >> 52) & 0x7ff) as i32;
    *f = [1.0; 6];
    *finv = [1.0; 6];
    for i in 0..6 {
        // off-diagonal sums of F⁻¹AF's column i and row i, Σ_j |a_ji|/f_j and Σ_j |a_ij|·f_j
        // (f_i is not set yet: 0 for now, so the diagonal, which the similarity leaves, drops)
        (f[i], finv[i]) = (0.0, 0.0);
        let (mut c, mut r) = (0.0f64, 0.0f64);
        for j in 0..6 {
            c += a[6 * i + j].abs() * finv[j];
            r += a[6 * j + i].abs() * f[j];
        }
        let k = if !(c > 0.0) && !(r > 0.0) {
            0
        } else if !(c > 0.0) {
            BALANCE_DECOUPLED_EXP
        } else if !(r > 0.0) {
            -BALANCE_DECOUPLED_EXP
        } else {
            // f_i ≈ √(r/c): half the exponents' difference, rounded
            ((exponent(r) - exponent(c) + 1) >> 1).clamp(-BALANCE_MAX_EXP, BALANCE_MAX_EXP)
        };
        (f[i], finv[i]) = (pow2(k), pow2(-k));
    }
}

/// m_ij ← m_ij·(r_i·c_j) for a column-major 6×6 m: the ZOH's passes into and out of the
/// balanced coordinates, one copy of the loop for all four.
#[inline(never)]
fn scale6(m: &mut M6, r: &[f64; 6], c: &[f64; 6]) {
    for (col, cj) in m.chunks_exact_mut(6).zip(c) {
        for (x, ri) in col.iter_mut().zip(r) {
            *x *= ri * cj;
        }
    }
}

/// `zoh` of (A·t, B·t, d·t) in place: A becomes Φ, B Γ and d the offset's block. The
/// constant input d is one more column of B, so [B | d] is 6×6 and every product one `mul6`.
/// The series runs on the balanced A' = F⁻¹AF and [B' | d'] = F⁻¹[B | d] (`balance`), and
/// Φ = F·Φ'·F⁻¹, [Γ | e] = F·[Γ' | e'] (exact: F is powers of two).
pub fn zoh_in_place(t: f64, a: &mut Matrix6<f64>, b: &mut Matrix6x5<f64>, d: &mut Vector6<f64>) {
    // A balanced and scaled where it is (its lines are the output's: no seventh buffer)
    let ah: &mut M6 = a
        .as_mut_slice()
        .try_into()
        .expect("a 6×6 matrix has 36 entries");
    let (mut f, mut finv) = ([1.0; 6], [1.0; 6]);
    balance(ah, &mut f, &mut finv);
    let mut bd: M6 = [0.0; 36];
    bd[..30].copy_from_slice(b.as_slice());
    bd[30..].copy_from_slice(d.as_slice());
    // 1-norm (largest column sum) of the balanced augmented matrix [[A', B'], [0, 0]]·t:
    // column j of A' is f_j·Σ_i |a_ij|/f_i, of [B' | d'] Σ_i |bd_ij|/f_i
    let mut norm = 0.0f64;
    for (j, (ca, cb)) in ah.chunks_exact(6).zip(bd.chunks_exact(6)).enumerate() {
        let (mut sa, mut sb) = (0.0, 0.0);
        for ((x, y), g) in ca.iter().zip(cb).zip(&finv) {
            sa += x.abs() * g;
            sb += y.abs() * g;
        }
        norm = norm.max(sa * f[j]).max(sb);
    }
    let norm = norm * t;
    // h = 2⁻ˢ by halving (exact)
    let (mut squarings, mut h) = (0u32, 1.0f64);
    while norm * h > ZOH_THETA && squarings < 64 {
        squarings += 1;
        h *= 0.5;
    }
    // A' and [B' | d'] times t/2ˢ: scale·2⁻ᵏ is exact, so this rounds as scaling by t/2ˢ alone
    let scale = t * h;
    let rows = finv.map(|g| g * scale);
    scale6(ah, &rows, &f);
    scale6(&mut bd, &rows, &[1.0; 6]);
    // Ψ = Σ_{k=0}^{q−1} c_k·Aᵏ, c_k = 1/(k+1)!, by Paterson–Stockmeyer in A⁴: with the blocks
    // P_i = c_{4i}·I + c_{4i+1}·A + c_{4i+2}·A² + c_{4i+3}·A³,
    // Ψ = P₀ + A⁴(P₁ + A⁴(P₂ + A⁴·P₃)) — six 6×6 products (A², A³, A⁴ and three in the nest)
    // instead of Horner's fifteen. The buffers change roles by swapping references, not by
    // copying (each copy was a call of memcpy).
    const _: () = assert!(ZOH_DEGREE == 16);
    let (mut a2, mut a3, mut a4, mut b1, mut b2): (M6, M6, M6, M6, M6) = ([0.0; 36], [0.0; 36], [0.0; 36], [0.0; 36], [0.0; 36]);
    mul6(ah, ah, &mut a2);
    mul6(&a2, ah, &mut a3);
    mul6(&a2, &a2, &mut a4);
    let (mut psi, mut tmp) = (&mut b1, &mut b2);
    // tmp is zero: P₃ itself
    ps_block(3, ah, &a2, &a3, tmp);
    mul6(tmp, &a4, psi);
    ps_block(2, ah, &a2, &a3, psi);
    for i in [1, 0] {
        mul6(&a4, psi, tmp);
        ps_block(i, ah, &a2, &a3, tmp);
        std::mem::swap(&mut psi, &mut tmp);
    }
    // Φ = I + A·Ψ, [Γ | e] = Ψ·[B | d]; then Φ(2h) = Φ(h)², Γ(2h) = (Φ(h) + I)·Γ(h). A², A³, A⁴
    // are done with: Φ starts in a2, [Γ | e] in a3, Φ + I in ah
    let (mut phi, mut gd, pe, mut spare) = (&mut a2, &mut a3, ah, tmp);
    mul6(pe, psi, phi);
    for k in 0..6 {
        phi[7 * k] += 1.0;
    }
    mul6(psi, &bd, gd);
    for _ in 0..squarings {
        for (p, f) in pe.iter_mut().zip(phi.iter()) {
            *p = *f;
        }
        for k in 0..6 {
            pe[7 * k] += 1.0;
        }
        mul6(pe, gd, spare);
        std::mem::swap(&mut gd, &mut spare);
        mul6(phi, phi, spare);
        std::mem::swap(&mut phi, &mut spare);
    }
    // back from the balanced coordinates: Φ_ij·f_i/f_j, row i of [Γ | e] by f_i
    scale6(phi, &f, &finv);
    scale6(gd, &f, &[1.0; 6]);
    pe.copy_from_slice(&phi[..]);
    b.as_mut_slice().copy_from_slice(&gd[..30]);
    d.as_mut_slice().copy_from_slice(&gd[30..]);
}

/// out += P_i = c_{4i}·I + c_{4i+1}·A + c_{4i+2}·A² + c_{4i+3}·A³ (c_k = 1/(k+1)!), the
/// blocks of `zoh`'s Paterson–Stockmeyer nest: one copy of the loop for its four uses.
#[inline(never)]
fn ps_block(i: usize, a: &M6, a2: &M6, a3: &M6, out: &mut M6) {
    let c = |k: usize| INV_FACT[k + 1];
    let (c0, c1, c2, c3) = (c(4 * i), c(4 * i + 1), c(4 * i + 2), c(4 * i + 3));
    for (((o, x), x2), x3) in out.iter_mut().zip(a.iter()).zip(a2).zip(a3) {
        *o = *o + c1 * x + c2 * x2 + c3 * x3;
    }
    for k in 0..6 {
        out[7 * k] += c0;
    }
}

#[cfg(test)]
mod tests {
    use super::super::kernels::{mul6_portable, mul6};
    #[cfg(target_arch = "x86_64")]
    use super::super::kernels::mul6_avx;
    use super::*;
    use crate::model::continuous_model;
    use crate::params::VehicleParams;

    #[test]
    fn zoh_matches_the_augmented_matrix_exponential() {
        let p = VehicleParams::paper_equinox();
        let mut worst: f64 = 0.0;
        for &u0 in &[0.3, 1.0, 2.0, 5.0, 12.0, 22.0, 35.0, 60.0] {
            for &(v0, r0, steer) in &[(0.0, 0.0, 0.0), (0.4, 0.3, 0.05), (-1.5, -0.6, -0.2)] {
                for &ts in &[0.001, 0.02, 0.05] {
                    let (ac, bc) = continuous_model(&p, u0, v0, r0, steer).unwrap().explicit().unwrap();
                    let mut m = nalgebra::SMatrix::<f64, 11, 11>::zeros();
                    m.fixed_view_mut::<6, 6>(0, 0).copy_from(&(ac * ts));
                    m.fixed_view_mut::<6, 5>(0, 6).copy_from(&(bc * ts));
                    let em = m.exp();
                    let (phi, gam, _) = zoh(&(ac * ts), &(bc * ts), &Vector6::zeros());
                    let ea = (phi - em.fixed_view::<6, 6>(0, 0)).abs().max() / em.fixed_view::<6, 6>(0, 0).abs().max();
                    let eb = (gam - em.fixed_view::<6, 5>(0, 6)).abs().max() / em.fixed_view::<6, 5>(0, 6).abs().max();
                    worst = worst.max(ea).max(eb);
                }
            }
        }
        // 2.2e-15 balanced, degree 16, no squaring at T_s = 20 ms (2.1e-15 unbalanced with
        // degree 20 and two squarings; 2.1e-14 with degree 12 and five)
        assert!(worst < 1e-14, "largest relative difference {worst:e}");
    }

    /// The tests' xorshift generator: each call the new state and a uniform number in [−½, ½).
    fn xorshift(mut seed: u64) -> impl FnMut() -> (u64, f64) {
        move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed, (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
        }
    }

    /// `balance` is an exact similarity (F⁻¹AF times f_i/f_j gives A's bits back, zeros and
    /// both signs among the entries, decoupled rows and columns too), and it does what the ZOH
    /// needs of it: the step's models, 1-norm 4.6–5.4 at T_s = 20 ms, come out at most 1.25.
    #[test]
    fn balance_is_exact_and_shrinks_the_norm() {
        let mut rng = xorshift(0x2545_f491_4f6c_dd1d);
        let mut next = || {
            let (seed, m) = rng();
            if seed % 5 == 0 { 0.0 } else { m * 10f64.powi((seed % 13) as i32 - 6) }
        };
        for _ in 0..300 {
            let a: M6 = std::array::from_fn(|_| next());
            let (mut f, mut finv) = ([0.0; 6], [0.0; 6]);
            balance(&a, &mut f, &mut finv);
            let mut b = a;
            scale6(&mut b, &finv, &f);
            let mut back = b;
            scale6(&mut back, &f, &finv);
            for (e, ((x, y), z)) in a.iter().zip(&b).zip(&back).enumerate() {
                let (i, j) = (e % 6, e / 6);
                assert_eq!(x.to_bits(), (y * (f[i] / f[j])).to_bits(), "({i}, {j})");
                assert_eq!(x.to_bits(), z.to_bits(), "({i}, {j})");
            }
            assert!(f.iter().zip(&finv).all(|(x, g)| x.log2().fract() == 0.0 && x.log2().abs() <= BALANCE_MAX_EXP as f64 && x * g == 1.0));
        }
        let p = VehicleParams::paper_equinox();
        let norm = |m: &M6| m.chunks_exact(6).map(|c| c.iter().map(|v| v.abs()).sum::<f64>()).fold(0.0f64, f64::max);
        for &u0 in &[4.0, 8.0, 12.0, 22.0, 35.0] {
            for &(v0, r0, steer) in &[(0.0, 0.0, 0.0), (0.4, 0.3, 0.05), (-1.5, -0.6, -0.2)] {
                let (ac, _) = continuous_model(&p, u0, v0, r0, steer).unwrap().explicit().unwrap();
                let mut a: M6 = (ac * 0.02).as_slice().try_into().unwrap();
                let before = norm(&a);
                let (mut f, mut finv) = ([0.0; 6], [0.0; 6]);
                balance(&a, &mut f, &mut finv);
                scale6(&mut a, &finv, &f);
                let after = norm(&a);
                assert!(before > 4.5 && after <= 1.25, "u = {u0}: 1-norm {before} → {after}");
            }
        }
    }

    /// The AVX kernel gives the portable loop's bits (same products, same order of sums), on
    /// entries spanning 40 decades and both signs, zeros and subnormals among them; and both
    /// are the product (a sum of six terms differs from nalgebra's by a few ulps at most).
    #[test]
    fn mul6_kernels_agree_bit_for_bit() {
        let mut rng = xorshift(0x9e37_79b9_7f4a_7c15);
        let mut next = || {
            let (seed, m) = rng();
            match seed % 11 {
                0 => 0.0,
                1 => f64::MIN_POSITIVE * m,
                _ => m * 10f64.powi((seed % 41) as i32 - 20),
            }
        };
        let mut checked_avx = false;
        for _ in 0..500 {
            let (x, y): (M6, M6) = (std::array::from_fn(|_| next()), std::array::from_fn(|_| next()));
            let mut portable = [0.0; 36];
            mul6_portable(&x, &y, &mut portable);
            let mut dispatched = [0.0; 36];
            mul6(&x, &y, &mut dispatched);
            assert_eq!(portable.map(f64::to_bits), dispatched.map(f64::to_bits));
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx") {
                let mut avx = [0.0; 36];
                // SAFETY: AVX detected
                unsafe { mul6_avx(&x, &y, &mut avx) };
                assert_eq!(portable.map(f64::to_bits), avx.map(f64::to_bits));
                checked_avx = true;
            }
            // against nalgebra's product: two dot products of six terms, each within
            // γ₆·Σ|x_ik·y_kj| of the exact one (γ₆ = 6ε/(1 − 6ε) ≤ 7ε)
            let want = nalgebra::Matrix6::from_column_slice(&x) * nalgebra::Matrix6::from_column_slice(&y);
            for (e, (g, w)) in portable.iter().zip(want.as_slice()).enumerate() {
                let (i, j) = (e % 6, e / 6);
                let mag: f64 = (0..6).map(|k| (x[6 * k + i] * y[6 * j + k]).abs()).sum();
                assert!((g - w).abs() <= 14.0 * f64::EPSILON * mag, "({i}, {j}): {g} vs {w}");
            }
        }
        #[cfg(target_arch = "x86_64")]
        assert_eq!(checked_avx, std::arch::is_x86_feature_detected!("avx"));
        let _ = checked_avx;
    }
}
