//! Elementwise passes compiled for the widest registers the CPU has, with the bits of any
//! width ([`wide`]).

/// Runs `f` compiled for AVX-512 where the CPU has it, else for AVX2 and FMA (elementwise
/// passes over large parameter arrays: the crate is built for baseline x86-64, whose 2-lane
/// SSE made such a pass a fifth of an ARL step). Without fused multiply-add contraction
/// (Rust never contracts), IEEE arithmetic gives the same bits in any register width, so
/// results do not depend on the machine; sums stay in their written order, and an explicit
/// `mul_add` is one fused operation either way.
#[inline(always)]
pub(crate) fn wide<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        #[target_feature(enable = "avx512f")]
        fn avx512<R>(f: impl FnOnce() -> R) -> R {
            f()
        }
        #[target_feature(enable = "avx2,fma")]
        fn avx2<R>(f: impl FnOnce() -> R) -> R {
            f()
        }
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has the feature the function is compiled for.
            return unsafe { avx512(f) };
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU has the features the function is compiled for.
            return unsafe { avx2(f) };
        }
    }
    f()
}

/// [`wide`] for code outside the learners (the bandwidth pass of `arlpipe calibrate`, which
/// must stream as fast as the learners' own elementwise passes).
pub fn wide_pass<R>(f: impl FnOnce() -> R) -> R {
    wide(f)
}
