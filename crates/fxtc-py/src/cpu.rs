//! Run-time CPU dispatch for the hot loops of the bank and the compiled closed loop.
//!
//! [`wide`] runs its closure in a copy compiled by `multiversion` twice, for the baseline
//! x86-64 and for AVX2 with FMA; the second runs on CPUs that have them, unless
//! [`set_baseline_only`] asks for the baseline copy (so that tests run both copies on one
//! machine). Only code inlined into a copy is compiled for its CPU, so the closure given to
//! it is `#[inline(always)]`, and so is the core's four-lane path that the closure calls
//! (`bank::step_block` down to `Rbf::p4`); code that is not inlined runs as baseline code in
//! every copy. The copies do the same IEEE operations (Rust never contracts a product and a
//! sum into an FMA), so the CPU changes no bit.

use core::sync::atomic::{AtomicBool, Ordering};

/// Whether [`wide`] runs the baseline copy whatever the CPU has.
static BASELINE_ONLY: AtomicBool = AtomicBool::new(false);

/// Makes [`wide`] run the baseline copy (`true`) or the best copy the CPU has (`false`);
/// returns the previous setting.
pub(crate) fn set_baseline_only(on: bool) -> bool {
    BASELINE_ONLY.swap(on, Ordering::Relaxed)
}

/// Calls `f`, compiled for the best of the baseline and AVX2 + FMA that the CPU has (the
/// baseline if [`set_baseline_only`] says so).
#[inline(always)]
pub(crate) fn wide<R>(f: impl FnOnce() -> R) -> R {
    if BASELINE_ONLY.load(Ordering::Relaxed) {
        baseline(f)
    } else {
        dispatched(f)
    }
}

/// `f()`, compiled for the baseline x86-64 only.
#[inline(never)]
fn baseline<R>(f: impl FnOnce() -> R) -> R {
    f()
}

/// `f()`, in the copy for the CPU.
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
#[inline]
fn dispatched<R>(f: impl FnOnce() -> R) -> R {
    f()
}
