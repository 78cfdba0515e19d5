//! Which SIMD build of a kernel to run: the one decision behind the crate's `unsafe`, in two
//! places (the HJ Hamiltonian kernel in `hj::kernel`, the facet supports in `zonotope::depth`).
//!
//! Each kernel is one `#[inline(always)]` function compiled three times: portable, and inside
//! `#[target_feature(enable = "avx2")]` / `"avx512f"` wrappers, which are `unsafe fn` because
//! calling them on a CPU without the feature is undefined behaviour. [`level`] is the only place
//! that decides which CPU features exist: at run time with the `std` feature (the CPUID check of
//! `is_x86_feature_detected!`), at compile time from the target features without it. Rust never
//! contracts a * b + c into an FMA, so every build performs the same IEEE operations and gives
//! the same bits (tested in `hj` and `zonotope`).

/// A SIMD build.
// Without `std` on a target without AVX, only `Portable` is ever made.
#[allow(dead_code)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Level {
    /// AVX-512F (x86_64).
    Avx512,
    /// AVX2 (x86_64).
    Avx2,
    /// The portable build.
    Portable,
}

/// The widest build this CPU runs.
#[inline]
pub(crate) fn level() -> Level {
    #[cfg(all(feature = "std", target_arch = "x86_64"))]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            return Level::Avx512;
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            return Level::Avx2;
        }
    }
    #[cfg(all(
        not(feature = "std"),
        target_arch = "x86_64",
        target_feature = "avx512f"
    ))]
    {
        return Level::Avx512;
    }
    #[cfg(all(
        not(feature = "std"),
        target_arch = "x86_64",
        target_feature = "avx2",
        not(target_feature = "avx512f")
    ))]
    {
        return Level::Avx2;
    }
    #[allow(unreachable_code)]
    Level::Portable
}
