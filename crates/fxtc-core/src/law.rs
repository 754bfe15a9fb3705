//! The law of one sample: the n-th order filtered backstepping recursion (see `docs/law.md` §0, §3, §6, §8, §9 and §15.2).
//!
//! Notation (1-based stage `i` in the text, 0-based index `k = i - 1` in arrays):
//!
//! ```text
//! z_1 = x_1 - xd                    Z_1 = [x_1, xd, xd_dot]             ydot_1 = xd_dot
//! w_i = s_i - varrho_{i-1}          s_i_dot = -w_i / tau_i
//! z_i = x_i - s_i                   Z_i = [x_1..x_i, s_i, s_i_dot]      ydot_i = s_i_dot
//! varrho_i = - c_i1 sgn(z_i)|z_i|^alpha D_i^{(1-alpha)/2}
//!            - c_i2 sgn(z_i)|z_i|^{2beta-1} D_i^{1-beta}
//!            - [i>=2] (D_i/D_{i-1}) z_{i-1}
//!            - (b Theta_hat_i/(2 a_i^2)) xi_i P_i(Z_i)
//!            - b c_i3 xi_i
//!            [+ ydot_i - [i<n] xi_i/2     "compensated" mode only]
//! u = varrho_n
//! Theta_hat_i <- Theta_hat_i + dt ((gamma_i/(2 a_i^2)) xi_i^2 P_i - 2 r_i Theta_hat_i)
//! s_i <- varrho_{i-1} + (s_i - varrho_{i-1}) exp(-dt/tau_i)
//! ```
//!
//! [`Law`] holds the validated configuration and its [`Tuning`], the constants derived from
//! it. `Tuning::update_into` is the whole computation of one sample, a pure function of the
//! state, the inputs and the RBF networks it is given: the configuration's own for a
//! [`crate::Controller`], the bank's shared ones for a [`crate::bank::LawLane`]. The owner of
//! the state commits a new one only when `update_into` succeeds.

use nalgebra::SVector;

use crate::adaptive;
use crate::barrier::{fixed_time_powers, Barrier, Exponent};
use crate::config::{Config, Discretisation, FilterInit, Mode};
use crate::error::{Cause, Input, Quantity, StepError};
use crate::filter;
use crate::math;
use crate::output::{StageTerms, StepOutput};
use crate::rbf::Rbf;
use crate::real::Real;
use crate::state::State;

pub(crate) mod implicit;
pub(crate) mod quad;

/// Constants of stage `i` derived once from the configuration.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub(crate) struct StageParams<T: Real = f64> {
    kb: T,
    c1: T,
    c2: T,
    /// `b c_i3`.
    robust_gain: T,
    /// `b / (2 a_i^2)`.
    nn_gain: T,
    /// `gamma_i / (2 a_i^2)`.
    adapt_gain: T,
    /// `2 r_i`.
    leak: T,
    /// `1 / tau_i` of the filter producing `s_i` (unused for `i = 1`).
    inv_tau: T,
}

/// The per-run part of the law: every constant a step uses except the RBF networks.
///
/// A [`Law`] holds one beside its configuration; a bank of runs that differ only in their
/// gains holds one per run and the networks once (see [`crate::bank`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Tuning<const N: usize, T: Real = f64> {
    order: usize,
    mode: Mode,
    filter_init: FilterInit,
    discretisation: Discretisation,
    alpha: T,
    params: [StageParams<T>; N],
    beta_exp: Exponent<T>,
    /// `2 beta - 1`.
    beta_e: T,
    /// `max_i 2 r_i` (0 without leakage): a step is admitted only if `dt max_leak <= 1`, so
    /// that the explicit Euler step keeps every `Theta_hat_i >= 0`.
    max_leak: T,
    /// 1-based stage of [`Tuning::max_leak`] (the first one on a tie).
    max_leak_stage: usize,
}

/// The immutable part of a controller: the validated configuration and the constants
/// derived from it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Law<const N: usize, const L: usize, const D: usize, T: Real = f64> {
    /// The validated configuration.
    pub(crate) config: Config<N, L, D, T>,
    /// The constants of the step derived from it.
    pub(crate) tuning: Tuning<N, T>,
}

impl<const N: usize, const L: usize, const D: usize, T: Real> Law<N, L, D, T> {
    /// The law of a configuration that [`Config::validate`] accepted.
    pub(crate) fn new(config: Config<N, L, D, T>) -> Self {
        Self {
            tuning: Tuning::new(&config),
            config,
        }
    }
}

impl<const N: usize, T: Real> Tuning<N, T> {
    /// The filter factors `exp(-dt/tau_i)` of stages `i = 2..n` at index `i - 1` (index 0,
    /// and indices from `n` on, hold 1), as [`filter::advance`] computes them.
    pub(crate) fn decays(&self, dt: T) -> [T; N] {
        let mut out = [T::ONE; N];
        for (f, p) in out
            .iter_mut()
            .zip(self.params.iter())
            .take(self.order)
            .skip(1)
        {
            *f = filter::decay(p.inv_tau, dt);
        }
        out
    }

    /// The constants of a configuration that [`Config::validate`] accepted.
    pub(crate) fn new<const L: usize, const D: usize>(config: &Config<N, L, D, T>) -> Self {
        let mut params = [StageParams::default(); N];
        for (k, p) in params.iter_mut().enumerate().take(config.order) {
            let get = |arr: &[T; N], j: usize| arr.get(j).copied().unwrap_or(T::ZERO);
            let a = get(&config.a, k);
            *p = StageParams {
                kb: get(&config.kb, k),
                c1: get(&config.c1, k),
                c2: get(&config.c2, k),
                robust_gain: config.b * get(&config.c3, k),
                nn_gain: config.b / (T::TWO * a * a),
                adapt_gain: get(&config.gamma, k) / (T::TWO * a * a),
                leak: T::TWO * get(&config.r, k),
                inv_tau: if k == 0 {
                    T::ZERO
                } else {
                    T::ONE / get(&config.tau, k - 1)
                },
            };
        }
        let (mut max_leak, mut max_leak_stage) = (T::ZERO, 1);
        for (k, p) in params.iter().enumerate().take(config.order) {
            if p.leak > max_leak {
                (max_leak, max_leak_stage) = (p.leak, k + 1);
            }
        }
        Self {
            order: config.order,
            mode: config.mode,
            filter_init: config.filter_init,
            discretisation: config.discretisation,
            alpha: config.alpha,
            params,
            beta_exp: Exponent::new(T::TWO * config.beta - T::ONE),
            beta_e: T::TWO * config.beta - T::ONE,
            max_leak,
            max_leak_stage,
        }
    }

    /// The order `n`.
    pub(crate) const fn order(&self) -> usize {
        self.order
    }

    /// `kb_1 .. kb_n` (0 beyond the order).
    pub(crate) fn barriers(&self) -> [T; N] {
        let mut kb = [T::ZERO; N];
        for (d, p) in kb.iter_mut().zip(self.params.iter()) {
            *d = p.kb;
        }
        kb
    }

    /// `Controller::update` writing the output into `out` and the new state into `next`,
    /// which must hold a copy of `state` on entry (only the entries of the order are
    /// written). On error both hold partial results and must be discarded.
    #[allow(clippy::too_many_arguments)]
    #[inline(never)]
    pub(crate) fn update_into<const L: usize, const D: usize>(
        &self,
        nets: &[Rbf<L, D, T>; N],
        state: &State<N, T>,
        x: &[T],
        xd: T,
        xd_dot: T,
        xd_ddot: T,
        dt: T,
        out: &mut StepOutput<N, T>,
        next: &mut State<N, T>,
    ) -> Result<(), StepError> {
        let i = Sample {
            x,
            xd,
            xd_dot,
            xd_ddot,
        };
        // Eight monomorphised copies, so that no branch on these three facts is left inside
        // the law:
        // * initialised or first call: on the (usual) initialised path `z_i = x_i - s_i`
        //   does not depend on `varrho_{i-1}`, so the barrier and power terms of every stage
        //   can overlap with the chain `P_1 -> varrho_1 -> s_2_dot -> P_2 -> ...`;
        // * `order == N` (`Controller<2, ..>` for a second-order plant, and the binding's
        //   per-order types): the loop bound is a constant and the stages are unrolled;
        // * the mode.
        let comp = self.mode == Mode::Compensated;
        // One arm per `(initialized, order == N, compensated)`, calling the law with
        // `FIRST = !initialized`.
        macro_rules! arms {
            ($($init:literal $full:literal $comp:literal),+ $(,)?) => {
                match (state.initialized, self.order == N, comp) {
                    $(($init, $full, $comp) => {
                        self.update_impl::<{ !$init }, $full, $comp, L, D>(
                            nets, state, i, dt, out, next,
                        )
                    })+
                }
            };
        }
        arms!(
            true true false, true false false, false true false, false false false,
            true true true, true false true, false true true, false false true,
        )
    }

    /// The law; `FIRST` selects the first call (`s_i` set by `filter_init`), `FULL` asserts
    /// `order == N`. Stage 1 is written out before the loop over stages `2..n`, so neither has
    /// a branch on the stage index.
    #[inline(always)]
    fn update_impl<
        const FIRST: bool,
        const FULL: bool,
        const COMP: bool,
        const L: usize,
        const D: usize,
    >(
        &self,
        nets: &[Rbf<L, D, T>; N],
        state: &State<N, T>,
        inputs: Sample<'_, T>,
        dt: T,
        out: &mut StepOutput<N, T>,
        next: &mut State<N, T>,
    ) -> Result<(), StepError> {
        let n = if FULL { N } else { self.order };
        // A slice of exactly `n` entries (callers guarantee it; with `FULL` the compiler then
        // knows every index below is in bounds).
        let Some(x) = inputs.x.get(..n) else {
            return Err(StepError::InputLength {
                expected: n,
                got: inputs.x.len(),
            });
        };
        check_inputs(x, &inputs, dt, self.max_leak, self.max_leak_stage)?;

        next.initialized = true;
        out.order = n;
        let mut zin = SVector::<T, D>::zeros();

        // Stage 1: z_1 = x_1 - xd, Z_1 = [x_1, xd, xd_dot], ydot_1 = xd_dot.
        let (Some(sp), Some(net), Some(t), Some(&th), Some(th_next), Some(&x1)) = (
            self.params.first(),
            nets.first(),
            out.terms.first_mut(),
            state.theta_hat.first(),
            next.theta_hat.first_mut(),
            x.first(),
        ) else {
            // Unreachable: a validated configuration has order >= 1.
            return Ok(());
        };
        let z = x1 - inputs.xd;
        for (dst, src) in zin.iter_mut().zip([x1, inputs.xd, inputs.xd_dot]) {
            *dst = src;
        }
        let pre = Surface {
            z,
            w: T::ZERO,
            s: T::ZERO,
            s_dot: T::ZERO,
            ydot: inputs.xd_dot,
            s_new: T::ZERO,
        };
        let (mut xi_prev, mut varrho_prev) = self.step_term::<false, COMP, L, D>(
            1,
            n,
            sp,
            net,
            &zin,
            &pre,
            T::ZERO,
            th,
            th_next,
            dt,
            t,
        )?;

        // Stages i = 2..n (k = i - 1). Indexed, so that with `FULL` and a small `N` the loop
        // is unrolled with constant indices (no bounds checks remain: `k < N`).
        for k in 1..n {
            let index = k + 1;
            let (
                Some(sp),
                Some(net),
                Some(t),
                Some(&th),
                Some(th_next),
                Some(&x_k),
                Some(&s_old),
                Some(s_next),
            ) = (
                self.params.get(k),
                nets.get(k),
                out.terms.get_mut(k),
                state.theta_hat.get(k),
                next.theta_hat.get_mut(k),
                x.get(k),
                state.s.get(k - 1),
                next.s.get_mut(k - 1),
            )
            else {
                break; // unreachable: n <= N
            };
            // At the first call, s_i(0) = varrho_{i-1}(0) or x_i(0) (`filter_init`).
            let s = if FIRST {
                match self.filter_init {
                    FilterInit::Virtual => varrho_prev,
                    FilterInit::State => x_k,
                }
            } else {
                s_old
            };
            let w = s - varrho_prev;
            let s_dot = filter::s_dot(s, varrho_prev, sp.inv_tau);
            let pre = Surface {
                z: x_k - s,
                w,
                s,
                s_dot,
                ydot: s_dot,
                s_new: filter::advance(s, varrho_prev, sp.inv_tau, dt),
            };
            let tail = [s, s_dot];
            let prefix = x.iter().take(k + 1).chain(tail.iter());
            for (dst, src) in zin.iter_mut().zip(prefix) {
                *dst = *src;
            }
            let (xi, varrho) = self.step_term::<true, COMP, L, D>(
                index, n, sp, net, &zin, &pre, xi_prev, th, th_next, dt, t,
            )?;
            *s_next = pre.s_new;
            xi_prev = xi;
            varrho_prev = varrho;
        }
        out.u = varrho_prev;
        Ok(())
    }

    /// Stage `index` of the law given its error surface and NN input: writes the terms to `t`
    /// and `Theta_hat_i(t_k + dt)` to `th_next`, and returns `(xi_i, varrho_i)`. `COUPLED` is
    /// `index >= 2` (the term `-(D_i/D_{i-1}) z_{i-1}`).
    ///
    /// Not inlined, on purpose: one copy of a stage's code serves every stage and every copy of
    /// `update_impl`. Inlined, the hot path was several times larger and ran 25-30 % slower in
    /// some binaries than in others for the same instructions (`docs/benchmarks.md`).
    #[allow(clippy::too_many_arguments)]
    #[inline(never)]
    fn step_term<const COUPLED: bool, const COMP: bool, const L: usize, const D: usize>(
        &self,
        index: usize,
        n: usize,
        sp: &StageParams<T>,
        net: &Rbf<L, D, T>,
        zin: &SVector<T, D>,
        pre: &Surface<T>,
        xi_prev: T,
        th: T,
        th_next: &mut T,
        dt: T,
        t: &mut StageTerms<T>,
    ) -> Result<(T, T), StepError> {
        let z = pre.z;
        let bar = Barrier::new_for_valid_kb(z, sp.kb).ok_or(StepError::BarrierViolation {
            index,
            z: z.to_f64(),
            kb: sp.kb.to_f64(),
        })?;
        // Every term that does not depend on P_i is computed, and stored, before the RBF sum:
        // the stores need not wait for (nor be kept alive across) its `exp` calls, and the
        // powers overlap with the chain P_1 -> varrho_1 -> s_2_dot -> P_2 (see update_into).
        // On error `t` holds partial results, which the callers discard.
        t.z = z;
        t.xi = bar.xi;
        t.d = bar.d;
        t.w = pre.w;
        t.s = pre.s;
        t.s_dot = pre.s_dot;
        t.ydot = pre.ydot;
        t.barrier_margin = sp.kb - z.abs();
        t.theta_hat = th;
        let p = net.p(zin);
        // (D_i / D_{i-1}) z_{i-1} = D_i xi_{i-1}: no division.
        let coupling = if COUPLED { -bar.d * xi_prev } else { T::ZERO };
        let half_xi = COMP && index < n;
        let (pa, pb) = fixed_time_powers(z, &bar, self.alpha, self.beta_exp);
        let mut fixed_time_alpha = -sp.c1 * pa;
        let fixed_time_beta = -sp.c2 * pb;
        let robust = -sp.robust_gain * bar.xi;
        let compensation = if COMP {
            if half_xi {
                pre.ydot - T::HALF * bar.xi
            } else {
                pre.ydot
            }
        } else {
            T::ZERO
        };
        let nn = -sp.nn_gain * th * bar.xi * p;
        if self.discretisation == Discretisation::Implicit {
            // The alpha term at the implicit point y_i (`docs/law.md` §8.1): the root of
            // y + dt c_i1 sig(y)^alpha D(y)^{(1-alpha)/2} = z_i + dt (every other term that
            // moves z_i); a prediction beyond the barrier keeps the explicit term.
            let half = if half_xi { T::HALF * bar.xi } else { T::ZERO };
            let c = z + dt * (coupling + fixed_time_beta + robust + nn - half);
            if c.abs() < sp.kb {
                let part = implicit::Part {
                    kb: sp.kb,
                    c1: sp.c1,
                    c2: T::ZERO,
                    k: T::ZERO,
                    alpha: self.alpha,
                    beta_exp: self.beta_exp,
                    e: self.beta_e,
                };
                let fail = |iterations| StepError::NonFinite {
                    quantity: Quantity::Varrho,
                    index,
                    cause: Cause::ImplicitSolve { iterations },
                };
                let y = part.solve(c, dt).map_err(fail)?;
                let bar_y =
                    Barrier::new_for_valid_kb(y, sp.kb).ok_or(fail(implicit::MAX_ITERATIONS))?;
                fixed_time_alpha =
                    -sp.c1 * fixed_time_powers(y, &bar_y, self.alpha, self.beta_exp).0;
            }
        }
        t.fixed_time_alpha = fixed_time_alpha;
        t.fixed_time_beta = fixed_time_beta;
        t.coupling = coupling;
        t.robust = robust;
        t.compensation = compensation;

        let varrho = fixed_time_alpha + fixed_time_beta + coupling + nn + robust + compensation;
        let theta_hat_dot = adaptive::theta_hat_dot(sp.adapt_gain, sp.leak, bar.xi, p, th);
        let th_new = adaptive::euler(th, theta_hat_dot, dt);
        // One test for the three results (`s_new` is 0 for stage 1); the culprit, in the
        // order varrho_i, Theta_hat_i, s_i, is found only on failure. `dt 2 r_i <= 1` (checked
        // with the inputs) keeps `Theta_hat_i >= 0`; the sign test catches the rounding at
        // `dt 2 r_i = 1` exactly.
        if !math::all_finite([varrho, th_new, pre.s_new]) | (th_new < T::ZERO) {
            return Err(diagnose(&Overflow {
                index,
                kb: sp.kb,
                z,
                xi: bar.xi,
                r: bar.r,
                p,
                adapt_gain: sp.adapt_gain,
                leak: sp.leak,
                th,
                dt,
                w: pre.w,
                terms: [
                    fixed_time_alpha,
                    fixed_time_beta,
                    coupling,
                    nn,
                    robust,
                    compensation,
                ],
                varrho,
                theta_hat_dot,
                th_new,
            }));
        }
        *th_next = th_new;
        t.p = p;
        t.nn = nn;
        t.varrho = varrho;
        t.theta_hat_dot = theta_hat_dot;
        Ok((bar.xi, varrho))
    }
}

/// What a stage had computed when one of its results came out non-finite.
struct Overflow<T: Real> {
    index: usize,
    kb: T,
    z: T,
    xi: T,
    r: T,
    p: T,
    adapt_gain: T,
    /// `2 r_i`.
    leak: T,
    th: T,
    dt: T,
    w: T,
    /// The terms of `varrho_i`, in the order of [`TERM_NAMES`].
    terms: [T; 6],
    varrho: T,
    theta_hat_dot: T,
    th_new: T,
}

/// The names of the terms of `varrho_i`, as the fields of [`StageTerms`].
const TERM_NAMES: [&str; 6] = [
    "fixed_time_alpha",
    "fixed_time_beta",
    "coupling",
    "nn",
    "robust",
    "compensation",
];

/// The first non-finite result of a stage (in the order `varrho_i`, `Theta_hat_i`, `s_i`)
/// and why it overflowed; only on failure.
#[cold]
#[inline(never)]
fn diagnose<T: Real>(o: &Overflow<T>) -> StepError {
    let barrier = Cause::Barrier {
        margin: (o.kb - o.z.abs()).to_f64(),
    };
    // In the outer half of the barrier band, D_i shrinks towards 0 and the terms in
    // xi_i = z_i/D_i grow without bound: an overflow there is the barrier's doing.
    let near_barrier = o.z.abs() > T::HALF * o.kb;
    // 1/D_i itself overflowed: every term in xi_i or r_i = |z_i|/sqrt(D_i) follows.
    let inside_out = !(o.xi.is_finite() && o.r.is_finite());
    let (quantity, cause) = if !o.varrho.is_finite() {
        let bad = o.terms.iter().position(|t| !t.is_finite());
        let term = bad.and_then(|k| TERM_NAMES.get(k)).copied();
        let cause = match term {
            _ if inside_out => barrier,
            // nn = -(b/(2 a^2)) Theta_hat xi P: the larger of Theta_hat and xi kb is to blame.
            Some("nn") if o.th.abs() > o.xi.abs() * o.kb => Cause::LargeEstimate {
                theta_hat: o.th.to_f64(),
            },
            // sqrt(D) r^{2 beta - 1} grows without bound only as z nears the barrier (r > 1).
            Some("fixed_time_beta") if o.r > T::ONE => barrier,
            Some("nn" | "robust" | "compensation") if near_barrier => barrier,
            Some(term) => Cause::LargeTerm { term },
            None => Cause::LargeTerm { term: "sum" },
        };
        (Quantity::Varrho, cause)
    } else if o.th_new < T::ZERO {
        return StepError::DtTooLarge {
            dt: o.dt.to_f64(),
            index: o.index,
            dt_max: (T::ONE / (T::TWO * o.leak)).to_f64(),
        };
    } else if !o.th_new.is_finite() {
        let learn = o.adapt_gain * o.xi * o.xi * o.p;
        let cause = if o.theta_hat_dot.is_finite() {
            if (o.dt * o.theta_hat_dot).is_finite() {
                Cause::LargeEstimate {
                    theta_hat: o.th.to_f64(),
                }
            } else {
                Cause::LargeDt { dt: o.dt.to_f64() }
            }
        } else if !learn.is_finite() {
            if near_barrier || inside_out {
                barrier
            } else {
                Cause::LargeTerm {
                    term: "theta_hat_dot",
                }
            }
        } else {
            // The leakage 2 r Theta_hat overflows.
            Cause::LargeEstimate {
                theta_hat: o.th.to_f64(),
            }
        };
        (Quantity::ThetaHat, cause)
    } else {
        (
            Quantity::FilterState,
            Cause::LargeFilterError { w: o.w.to_f64() },
        )
    };
    StepError::NonFinite {
        quantity,
        index: o.index,
        cause,
    }
}

/// The inputs of one sample inside the law: `x` has exactly `n` entries.
#[derive(Clone, Copy)]
struct Sample<'a, T: Real> {
    x: &'a [T],
    xd: T,
    xd_dot: T,
    xd_ddot: T,
}

/// Error surface and filter quantities of one stage at `t_k`.
#[derive(Clone, Copy)]
struct Surface<T: Real> {
    z: T,
    w: T,
    s: T,
    s_dot: T,
    ydot: T,
    /// `s_i(t_k + dt)` (0 for stage 1, which has no filter).
    s_new: T,
}

/// The `docs/law.md` §15.2 input checks: finite `x_1..x_n`, `xd`, `xd_dot`, `xd_ddot`; `dt` finite,
/// `> 0` and at most `1/max_leak` (`max_leak = max_i 2 r_i`, stage `leak_stage`).
/// One combined test on the usual path; the offending input is located only on failure.
#[inline(always)]
fn check_inputs<T: Real>(
    x: &[T],
    inputs: &Sample<'_, T>,
    dt: T,
    max_leak: T,
    leak_stage: usize,
) -> Result<(), StepError> {
    if inputs_ok(x, [inputs.xd, inputs.xd_dot, inputs.xd_ddot], dt, max_leak) {
        return Ok(());
    }
    locate_input_error(
        x,
        [inputs.xd, inputs.xd_dot, inputs.xd_ddot],
        dt,
        max_leak,
        leak_stage,
    )
}

/// The test of [`check_inputs`]: finite `x`, `reference = [xd, xd_dot, xd_ddot]` and `dt`,
/// `dt > 0` and `dt max_leak <= 1`, as one branch-free expression.
#[inline(always)]
pub(super) fn inputs_ok<T: Real>(x: &[T], reference: [T; 3], dt: T, max_leak: T) -> bool {
    let [xd, xd_dot, xd_ddot] = reference;
    math::all_finite_slice(x)
        & math::all_finite([xd, xd_dot, xd_ddot, dt])
        & (dt > T::ZERO)
        & (dt * max_leak <= T::ONE)
}

/// The first bad input, in the order `x_1..x_n, xd, xd_dot, xd_ddot, dt`.
#[cold]
#[inline(never)]
fn locate_input_error<T: Real>(
    x: &[T],
    reference: [T; 3],
    dt: T,
    max_leak: T,
    leak_stage: usize,
) -> Result<(), StepError> {
    for (i, &v) in x.iter().enumerate() {
        if !v.is_finite() {
            return Err(StepError::NonFiniteInput {
                input: Input::X(i),
                value: v.to_f64(),
            });
        }
    }
    for (input, v) in [Input::Xd, Input::XdDot, Input::XdDdot]
        .into_iter()
        .zip(reference)
    {
        if !v.is_finite() {
            return Err(StepError::NonFiniteInput {
                input,
                value: v.to_f64(),
            });
        }
    }
    if dt.is_finite() && dt > T::ZERO {
        return Err(StepError::DtTooLarge {
            dt: dt.to_f64(),
            index: leak_stage,
            dt_max: (T::ONE / max_leak).to_f64(),
        });
    }
    Err(StepError::InvalidDt { dt: dt.to_f64() })
}
