//! The elementwise pass over a component's row that the GMM's update and its derived score
//! weights share: one SGD step of μ and σ where asked, then [μσ² | −½σ²], Σ log σ and
//! Σ μ²σ², in a fixed order of operations so the same inputs give the same bits.

/// Smallest σ_kd kept after a step (so log σ stays finite).
pub(super) const PREC_FLOOR: f32 = 1e-3;

/// One SGD update of a component's row: c = Σ_b ds_bj, the row's moments a1 = Σ_b ds_bj·x,
/// a2 = Σ_b ds_bj·x², and the step sizes of μ and σ (σ clipped to [PREC_FLOOR, cap]).
#[derive(Clone, Copy)]
pub(super) struct RowUpdate<'a> {
    pub(super) c: f32,
    pub(super) a1: &'a [f32],
    pub(super) a2: &'a [f32],
    pub(super) mu_lr: f32,
    pub(super) prec_lr: f32,
    pub(super) cap: f32,
}

/// Values per block of a log-determinant product, 64 per lane: 64 factors σ ∈ [1e-3, √20]
/// stay within 1e-192 ..= 1e42, inside f64's normal range (1e-308 ..= 1e308).
pub(super) const LN_BLOCK: usize = 16 * 64;

/// Derives a component's row [μσ² | −½σ²] into `mp`, `half_p2` and returns (Σ log σ,
/// Σ μ²σ²), after applying `update` to μ and σ when given: one pass over the row. Sums run
/// in 16 lanes (ordered, so the same inputs give the same bits); Σ log σ is the log of f64
/// products of 64 values per lane, one log per 64 values instead of one per value.
#[inline(always)]
pub(super) fn update_and_derive(mu: &mut [f32], prec: &mut [f32], mp: &mut [f32], half_p2: &mut [f32], update: Option<RowUpdate<'_>>) -> (f32, f32) {
    let d = mu.len();
    // Equal lengths up front let the compiler drop the per-element bounds checks.
    assert!(prec.len() == d && mp.len() == d && half_p2.len() == d, "update_and_derive: rows of unequal length");
    if let Some(u) = update {
        assert!(u.a1.len() == d && u.a2.len() == d, "update_and_derive: moments of another length");
    }
    let (mut logdet, mut quad, mut prod) = (0.0f64, [0.0f32; 16], [1.0f64; 16]);
    // Full chunks of 16 as fixed-size arrays (which the compiler keeps in vector
    // registers), then the remainder; both through the same per-element functions.
    let full = d / 16 * 16;
    let chunks = mu[..full].chunks_exact_mut(16).zip(prec[..full].chunks_exact_mut(16)).zip(mp[..full].chunks_exact_mut(16)).zip(half_p2[..full].chunks_exact_mut(16));
    for (c, (((m, p), o1), o2)) in chunks.enumerate() {
        let (m, p): (&mut [f32; 16], &mut [f32; 16]) = (m.try_into().unwrap(), p.try_into().unwrap());
        let (o1, o2): (&mut [f32; 16], &mut [f32; 16]) = (o1.try_into().unwrap(), o2.try_into().unwrap());
        if let Some(u) = update {
            let (a1, a2): (&[f32; 16], &[f32; 16]) = (u.a1[c * 16..c * 16 + 16].try_into().unwrap(), u.a2[c * 16..c * 16 + 16].try_into().unwrap());
            for l in 0..16 {
                (m[l], p[l]) = step_one(m[l], p[l], a1[l], a2[l], &u);
            }
        }
        for l in 0..16 {
            (o1[l], o2[l]) = derive_one(m[l], p[l]);
            quad[l] += m[l] * o1[l];
            prod[l] *= p[l] as f64;
        }
        if (c + 1) % (LN_BLOCK / 16) == 0 {
            logdet += prod.iter().map(|p| p.ln()).sum::<f64>();
            prod = [1.0; 16];
        }
    }
    for (l, i) in (full..d).enumerate() {
        if let Some(u) = update {
            (mu[i], prec[i]) = step_one(mu[i], prec[i], u.a1[i], u.a2[i], &u);
        }
        (mp[i], half_p2[i]) = derive_one(mu[i], prec[i]);
        quad[l] += mu[i] * mp[i];
        prod[l] *= prec[i] as f64;
    }
    logdet += prod.iter().map(|p| p.ln()).sum::<f64>();
    (logdet as f32, quad.iter().sum())
}

/// One parameter's SGD step: (μ, σ) after it. A mean that falls below f32's normal range is
/// flushed to zero: on an input dimension that is always 0 (an empty colour channel) μ decays
/// geometrically towards 0, and once subnormal, every product that reads it takes the CPU's
/// slow path (an as-run LF train stage ran 3× slower with 2008 such means). The threshold is
/// the edge of the normal range, so a run whose means stay normal keeps every byte.
#[inline(always)]
fn step_one(m: f32, sg: f32, a1: f32, a2: f32, u: &RowUpdate<'_>) -> (f32, f32) {
    let (gm, gs) = grad_one(m, sg, u.c, a1, a2);
    (flush_subnormal(m - u.mu_lr * gm), (sg - u.prec_lr * gs).clamp(PREC_FLOOR, u.cap))
}

/// One parameter's derived pair (μσ², −½σ²); μσ² flushed as in [`step_one`] (a normal μ
/// times σ² ≥ 1e-6 can still fall below the normal range).
#[inline(always)]
pub(super) fn derive_one(m: f32, sg: f32) -> (f32, f32) {
    let p2 = sg * sg;
    (flush_subnormal(m * p2), -0.5 * p2)
}

/// `v`, or 0 where `v` is subnormal.
#[inline(always)]
pub(super) fn flush_subnormal(v: f32) -> f32 {
    if v.abs() < f32::MIN_POSITIVE { 0.0 } else { v }
}

/// The gradient of the loss in (μ, σ) of one parameter, from c = Σ_b ds_bj, a1 = Σ_b ds_bj·x
/// and a2 = Σ_b ds_bj·x² (see [`Gmm::loss_from_scores`](super::Gmm::loss_from_scores)).
#[inline(always)]
pub(super) fn grad_one(m: f32, sg: f32, c: f32, a1: f32, a2: f32) -> (f32, f32) {
    (sg * sg * (a1 - m * c), c / sg - sg * (a2 - 2.0 * m * a1 + m * m * c))
}
