//! One sample of a baseline: the input checks, the recursion over the stages, the filter and
//! integrator updates, and the diagnosis of a non-finite result.
//!
//! The operations are those of `BaselineBank.step` (Python), in its order: stage by stage
//! `z_i`, `ydot_i`, then `varrho_i` summed left to right as written in the
//! [module documentation](super); then `s_i <- varrho_{i-1} + (s_i - varrho_{i-1})
//! exp(-dt/tau_i)` and `I_i <- I_i + dt z_i`.

use super::{Baseline, Kind, Output, State};
use crate::error::{Cause, Input, Quantity, StepError};
use crate::math;

impl<const N: usize> Baseline<N> {
    /// The output of one sample and the state after it, a pure function of the state and the
    /// inputs: `x` (exactly `n` entries), `refs = [xd, xd_dot, xd_ddot]` (`xd_ddot` is
    /// checked, then unused) and the sampling period `dt`.
    ///
    /// # Errors
    /// In this order:
    /// * [`StepError::InputLength`] if `x` does not have `n` entries;
    /// * [`StepError::NonFiniteInput`] for the first non-finite input in the order
    ///   `x_1 .. x_n, xd, xd_dot, xd_ddot`, then [`StepError::InvalidDt`] unless `dt` is
    ///   finite and `> 0`;
    /// * stage by stage: [`StepError::BarrierViolation`] (BLF, `|z_i| >= kb_i`, 1-based
    ///   `index`), then [`StepError::NonFinite`] with [`Quantity::Varrho`] if `varrho_i` is
    ///   not finite (cause [`Cause::Barrier`] for a BLF stage in the outer half of its
    ///   barrier band or whose `xi_i` overflowed, else [`Cause::LargeTerm`] naming the first
    ///   non-finite term: `"proportional"`, `"integral"`, `"robust"` (`c_i xi_i`),
    ///   `"coupling"`, `"compensation"`, or `"sum"`);
    /// * [`StepError::NonFinite`] with [`Quantity::FilterState`] (cause
    ///   [`Cause::LargeFilterError`]) if a new filter state is not finite.
    ///
    /// The integrators are not checked: one that overflows makes the next `varrho_i`
    /// non-finite, and that step fails.
    pub fn update(
        &self,
        x: &[f64],
        refs: [f64; 3],
        dt: f64,
    ) -> Result<(Output<N>, State<N>), StepError> {
        let n = self.order;
        check_inputs(x, n, refs, dt)?;
        let [xd, xd_dot, _] = refs;
        let blf = self.kind == Kind::Blf;
        let init = self.state.initialized;
        let mut out = Output {
            u: 0.0,
            z: [0.0; N],
            varrho: [0.0; N],
            order: n,
        };
        // s_i at t_k (set to varrho_{i-1} on the first step), in entries 0 .. n - 2.
        let mut s_now = self.state.s;
        let (mut z_prev, mut v_prev, mut d_prev) = (0.0, 0.0, 1.0);
        for i in 0..n {
            let (Some(&xi_meas), Some(&k), Some(&kb), Some(&c), Some(&ki), Some(&integ)) = (
                x.get(i),
                self.k.get(i),
                self.kb.get(i),
                self.c.get(i),
                self.ki.get(i),
                self.state.integral.get(i),
            ) else {
                break; // unreachable: n <= N and x has n entries
            };
            let (z, ydot) = if i == 0 {
                (xi_meas - xd, xd_dot)
            } else {
                let (Some(s), Some(&tau)) = (s_now.get_mut(i - 1), self.tau.get(i - 1)) else {
                    break; // unreachable: i - 1 < n - 1 < N
                };
                if !init {
                    *s = v_prev; // s_i(0) = varrho_{i-1}(0)
                }
                (xi_meas - *s, (v_prev - *s) / tau)
            };
            let (v, terms, xi) = if blf {
                if !(z.abs() < kb) {
                    return Err(StepError::BarrierViolation {
                        index: i + 1,
                        z,
                        kb,
                    });
                }
                let d = kb * kb - z * z;
                let xi = z / d;
                let proportional = -k * z;
                let robust = c * xi;
                let mut v = proportional - robust;
                let coupling = if i > 0 { (d / d_prev) * z_prev } else { 0.0 };
                if i > 0 {
                    v -= coupling;
                }
                let half_xi = if i + 1 < n { 0.5 * xi } else { 0.0 };
                if self.feedforward {
                    v += ydot;
                    if i + 1 < n {
                        v -= half_xi;
                    }
                }
                d_prev = d;
                (v, [proportional, 0.0, robust, coupling, ydot, half_xi], xi)
            } else {
                let proportional = -k * z;
                let integral = ki * integ;
                let mut v = proportional - integral;
                if i > 0 {
                    v -= z_prev;
                }
                if self.feedforward {
                    v += ydot;
                }
                (v, [proportional, integral, 0.0, z_prev, ydot, 0.0], 0.0)
            };
            if !v.is_finite() {
                return Err(StepError::NonFinite {
                    quantity: Quantity::Varrho,
                    index: i + 1,
                    cause: varrho_cause(blf, self.feedforward, z, kb, xi, terms),
                });
            }
            if let (Some(zo), Some(vo)) = (out.z.get_mut(i), out.varrho.get_mut(i)) {
                *zo = z;
                *vo = v;
            }
            z_prev = z;
            v_prev = v;
        }
        out.u = v_prev;

        let mut next = self.state;
        next.initialized = true;
        let filters = next
            .s
            .iter_mut()
            .zip(s_now)
            .zip(out.varrho)
            .zip(self.tau)
            .take(n - 1);
        for (j, (((s_new, s), v), tau)) in filters.enumerate() {
            *s_new = v + (s - v) * math::exp(-dt / tau);
            if !s_new.is_finite() {
                return Err(StepError::NonFinite {
                    quantity: Quantity::FilterState,
                    index: j + 2,
                    cause: Cause::LargeFilterError { w: s - v },
                });
            }
        }
        if self.kind == Kind::Integral {
            for (integ, z) in next.integral.iter_mut().zip(out.z).take(n) {
                *integ += dt * z;
            }
        }
        Ok((out, next))
    }
}

/// The names of the terms of `varrho_i` passed to [`varrho_cause`], in its order.
const TERM_NAMES: [&str; 6] = [
    "proportional",
    "integral",
    "robust",
    "coupling",
    "compensation",
    "compensation",
];

/// Why `varrho_i` came out non-finite, given its terms `[-k z, ki I, c xi, coupling, ydot,
/// xi/2]` (a term that does not enter the sum is 0); only on failure.
#[cold]
#[inline(never)]
fn varrho_cause(blf: bool, ff: bool, z: f64, kb: f64, xi: f64, terms: [f64; 6]) -> Cause {
    // In the outer half of the barrier band D_i shrinks towards 0 and the terms in xi_i grow
    // without bound: an overflow there is the barrier's doing.
    if blf && (!xi.is_finite() || z.abs() > 0.5 * kb) {
        return Cause::Barrier {
            margin: kb - z.abs(),
        };
    }
    let bad = terms
        .iter()
        .zip(TERM_NAMES)
        .enumerate()
        .find(|&(j, (t, _))| (ff || j < 4) && !t.is_finite());
    Cause::LargeTerm {
        term: bad.map_or("sum", |(_, (_, name))| name),
    }
}

/// The input checks of the law: `x` of `n` entries, finite `x_1 .. x_n`, `xd`, `xd_dot`,
/// `xd_ddot`, and `dt` finite and `> 0`. One combined test on the usual path; the offending
/// input is located only on failure.
#[inline(always)]
fn check_inputs(x: &[f64], n: usize, refs: [f64; 3], dt: f64) -> Result<(), StepError> {
    if x.len() != n {
        return Err(StepError::InputLength {
            expected: n,
            got: x.len(),
        });
    }
    let [xd, xd_dot, xd_ddot] = refs;
    if math::all_finite_slice(x) & math::all_finite([xd, xd_dot, xd_ddot, dt]) & (dt > 0.0) {
        return Ok(());
    }
    locate_input_error(x, refs, dt)
}

/// The first bad input, in the order `x_1 .. x_n, xd, xd_dot, xd_ddot, dt`.
#[cold]
#[inline(never)]
fn locate_input_error(x: &[f64], refs: [f64; 3], dt: f64) -> Result<(), StepError> {
    for (i, &value) in x.iter().enumerate() {
        if !value.is_finite() {
            return Err(StepError::NonFiniteInput {
                input: Input::X(i),
                value,
            });
        }
    }
    for (input, value) in [Input::Xd, Input::XdDot, Input::XdDdot]
        .into_iter()
        .zip(refs)
    {
        if !value.is_finite() {
            return Err(StepError::NonFiniteInput { input, value });
        }
    }
    Err(StepError::InvalidDt { dt })
}
