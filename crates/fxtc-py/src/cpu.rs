//! Run-time CPU dispatch for the hot loops of the bank and the compiled closed loop.
//!
//! [`wide`] is compiled twice by `multiversion`: for the baseline x86-64 and for AVX2 with
//! FMA; the second runs on CPUs that have them. Only code inlined into a copy is compiled
//! for its CPU, so the closure given to it is `#[inline(always)]`, and so is the core's
//! four-lane path that the closure calls (`bank::step_block` down to `Rbf::p4`); code that
//! is not inlined runs as baseline code in both copies. Both copies do the same IEEE
//! operations (Rust never contracts a product and a sum into an FMA), so the CPU changes no
//! bit.

/// Calls `f`, compiled for the best of the baseline and AVX2 + FMA that the CPU has.
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
#[inline]
pub(crate) fn wide<R>(f: impl FnOnce() -> R) -> R {
    f()
}
