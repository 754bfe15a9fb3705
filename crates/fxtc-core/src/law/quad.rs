//! The law of one sample for four runs at once (a bank's interleaved path).
//!
//! [`update4`] performs, for four runs that share their RBF networks, the operations of
//! `Tuning::update_into` lane by lane in the same order, so each lane's result has the same
//! bits as that run's own step. Every operation is done for the four lanes before the next:
//! the four chains `P_1 -> varrho_1 -> s_2_dot -> P_2 -> ...` overlap instead of running one
//! after the other, the elementwise arithmetic is vectorised, and the lanes' `exp` and `ln`
//! calls are independent of each other.
//!
//! It covers the usual path only: every lane initialised, of order `N`, with valid inputs,
//! and every stage succeeding. Otherwise it returns `None` before writing anything the caller
//! keeps, and the caller steps the lanes one by one (which reports the error, if any).
//!
//! Notation: `V` holds one value per lane; `V::zip` applies a scalar operation lane by lane.

use core::ops::{Add, Mul, Neg, Sub};

use nalgebra::SVector;

use super::{inputs_ok, StageParams, Tuning};
use crate::barrier::Exponent;
use crate::config::{Discretisation, Mode};
use crate::filter;
use crate::math;
use crate::rbf::Rbf;
use crate::state::State;

/// One value per lane.
#[derive(Clone, Copy, Debug, PartialEq)]
struct V([f64; 4]);

impl V {
    const fn splat(v: f64) -> Self {
        Self([v; 4])
    }

    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        Self(self.0.map(f))
    }

    fn zip(self, other: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        let mut out = self.0;
        for (a, b) in out.iter_mut().zip(other.0) {
            *a = f(*a, b);
        }
        Self(out)
    }

    fn all(self, f: impl Fn(f64) -> bool) -> bool {
        self.0.iter().all(|&v| f(v))
    }
}

impl Add for V {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        self.zip(o, |a, b| a + b)
    }
}

impl Sub for V {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        self.zip(o, |a, b| a - b)
    }
}

impl Mul for V {
    type Output = Self;
    fn mul(self, o: Self) -> Self {
        self.zip(o, |a, b| a * b)
    }
}

impl Neg for V {
    type Output = Self;
    fn neg(self) -> Self {
        self.map(|a| -a)
    }
}

/// Stage `k`'s constants of the four lanes (`None` beyond the order).
fn params<const N: usize>(t: [&Tuning<N>; 4], k: usize) -> Option<[&StageParams; 4]> {
    let [a, b, c, d] = t;
    Some([
        a.params.get(k)?,
        b.params.get(k)?,
        c.params.get(k)?,
        d.params.get(k)?,
    ])
}

fn field(p: [&StageParams; 4], f: impl Fn(&StageParams) -> f64) -> V {
    V(p.map(f))
}

/// The pre-computed surface of one stage for the four lanes (see `Surface`).
struct Pre {
    z: V,
    ydot: V,
    s_new: V,
}

/// What stage `index` returns for the four lanes: `(xi_i, varrho_i, Theta_hat_i(t + dt))`, or
/// `None` if a lane's stage fails.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn stage<const COUPLED: bool, const L: usize, const D: usize>(
    sp: [&StageParams; 4],
    last: bool,
    comp: [bool; 4],
    alpha: V,
    beta_exp: [Exponent; 4],
    cubes: bool,
    net: &Rbf<L, D>,
    zin: &[SVector<f64, D>; 4],
    pre: &Pre,
    xi_prev: V,
    th: V,
    dt: f64,
) -> Option<(V, V, V)> {
    let z = pre.z;
    let kb = field(sp, |p| p.kb);
    // Barrier::new_for_valid_kb, lane by lane.
    let az = z.map(f64::abs);
    let d = (kb - az) * (kb + az);
    if !d.all(|v| v > 0.0) {
        return None;
    }
    let sqrt_d = d.map(math::sqrt);
    let inv_d = d.map(|v| 1.0 / v);
    let xi = z * inv_d;
    let r = az * sqrt_d * inv_d;
    let p = match net.p4(zin) {
        Some(p) => V(p),
        None => {
            let [a, b, c, e] = zin;
            V([net.p(a), net.p(b), net.p(c), net.p(e)])
        }
    };
    // fixed_time_powers, lane by lane.
    let ln_r = r.map(math::ln);
    let s = sqrt_d.zip(z, libm::copysign);
    let ra = (alpha * ln_r).map(math::exp);
    let rb = if cubes {
        // `Exponent::eval` of `Whole(3)`, lane by lane.
        r * (r * r)
    } else {
        let mut rb = r;
        for ((out, &e), lr) in rb.0.iter_mut().zip(beta_exp.iter()).zip(ln_r.0) {
            *out = e.eval(*out, lr);
        }
        rb
    };
    let (pa, pb) = (s * ra, s * rb);
    let fixed_time_alpha = -field(sp, |p| p.c1) * pa;
    let fixed_time_beta = -field(sp, |p| p.c2) * pb;
    let coupling = if COUPLED { -d * xi_prev } else { V::splat(0.0) };
    let robust = -field(sp, |p| p.robust_gain) * xi;
    let mut compensation = V::splat(0.0);
    for (((c, &on), y), x) in compensation
        .0
        .iter_mut()
        .zip(comp.iter())
        .zip(pre.ydot.0)
        .zip(xi.0)
    {
        if on {
            *c = if last { y } else { y - 0.5 * x };
        }
    }
    let nn = -field(sp, |p| p.nn_gain) * th * xi * p;
    let varrho = fixed_time_alpha + fixed_time_beta + coupling + nn + robust + compensation;
    // adaptive::theta_hat_dot and adaptive::euler.
    let theta_hat_dot = field(sp, |p| p.adapt_gain) * xi * xi * p - field(sp, |p| p.leak) * th;
    let th_new = th + V::splat(dt) * theta_hat_dot;
    // Tested without branches: every value finite, and no `Theta_hat` below zero.
    let ok = math::all_finite_slice(&varrho.0)
        & math::all_finite_slice(&th_new.0)
        & math::all_finite_slice(&pre.s_new.0)
        & th_new.0.iter().fold(true, |ok, &v| ok & !(v < 0.0));
    ok.then_some((xi, varrho, th_new))
}

/// One sample of four runs sharing `nets`: lane `j` has the constants `tunings[j]`, the
/// state `states[j]`, the measured state `x[j]` and the reference `refs[j]`, and
/// `decays[j]` holds its filter factors `tunings[j].decays(dt)`.
///
/// On success it returns the four controls, writes the four new states into `next` and the
/// error surfaces `z_1 .. z_N` into `z`; the results are those of four `update_into` calls.
/// `None` if a lane is not on the usual path (first call, order below `N`, bad input, a
/// failing stage): `next` and `z` are then to be discarded.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn update4<const N: usize, const L: usize, const D: usize>(
    nets: &[Rbf<L, D>; N],
    tunings: [&Tuning<N>; 4],
    decays: [&[f64; N]; 4],
    states: [&State<N>; 4],
    x: [&[f64]; 4],
    refs: [[f64; 3]; 4],
    dt: f64,
    next: &mut [State<N>; 4],
    z: &mut [[f64; N]; 4],
) -> Option<[f64; 4]> {
    // The usual path of `update_into`, with its input checks.
    let mut xs = [[0.0; N]; 4];
    for (((t, st), (row, r)), dst) in tunings
        .iter()
        .zip(states.iter())
        .zip(x.iter().zip(refs.iter()))
        .zip(xs.iter_mut())
    {
        let row = row.get(..N)?;
        // The implicit law (`docs/law.md` §8.1) has an iteration per stage: its lanes are
        // stepped one by one.
        if !(st.initialized
            && t.order == N
            && t.discretisation == Discretisation::Explicit
            && inputs_ok(row, *r, dt, t.max_leak))
        {
            return None;
        }
        dst.copy_from_slice(row);
    }
    let comp = tunings.map(|t| t.mode == Mode::Compensated);
    let alpha = V(tunings.map(|t| t.alpha));
    let beta_exp = tunings.map(|t| t.beta_exp);
    // The paper's beta = 2 in every lane: `r^(2 beta - 1)` is one vector product.
    let cubes = beta_exp.iter().all(|&e| e == Exponent::Whole(3));
    let xk = |k: usize| V(xs.map(|row| row.get(k).copied().unwrap_or(0.0)));

    // Stage 1: z_1 = x_1 - xd, Z_1 = [x_1, xd, xd_dot], ydot_1 = xd_dot.
    let mut zin = [SVector::<f64, D>::zeros(); 4];
    for ((zi, row), r) in zin.iter_mut().zip(xs.iter()).zip(refs.iter()) {
        let x1 = row.first().copied().unwrap_or(0.0);
        for (dst, src) in zi.iter_mut().zip([x1, r[0], r[1]]) {
            *dst = src;
        }
    }
    let xd = V(refs.map(|r| r[0]));
    let pre = Pre {
        z: xk(0) - xd,
        ydot: V(refs.map(|r| r[1])),
        s_new: V::splat(0.0),
    };
    let th = |k: usize| V(states.map(|s| s.theta_hat.get(k).copied().unwrap_or(0.0)));
    let (mut xi_prev, mut varrho_prev, th_new) = stage::<false, L, D>(
        params(tunings, 0)?,
        N == 1,
        comp,
        alpha,
        beta_exp,
        cubes,
        nets.first()?,
        &zin,
        &pre,
        V::splat(0.0),
        th(0),
        dt,
    )?;
    let mut zs = [pre.z; N];
    let mut ths = [th_new; N];
    let mut s_news = [V::splat(0.0); N];

    // Stages i = 2..n (k = i - 1).
    for k in 1..N {
        let sp = params(tunings, k)?;
        let inv_tau = field(sp, |p| p.inv_tau);
        let decay = V(decays.map(|f| f.get(k).copied().unwrap_or(1.0)));
        let s = V(states.map(|st| st.s.get(k - 1).copied().unwrap_or(0.0)));
        let (mut s_dot, mut s_new) = (s, s);
        for ((((sd, sn), vp), it), f) in s_dot
            .0
            .iter_mut()
            .zip(s_new.0.iter_mut())
            .zip(varrho_prev.0)
            .zip(inv_tau.0)
            .zip(decay.0)
        {
            (*sd, *sn) = (filter::s_dot(*sd, vp, it), filter::advance_by(*sn, vp, f));
        }
        let pre = Pre {
            z: xk(k) - s,
            ydot: s_dot,
            s_new,
        };
        for (((zi, row), &sj), &sdj) in zin
            .iter_mut()
            .zip(xs.iter())
            .zip(s.0.iter())
            .zip(s_dot.0.iter())
        {
            let tail = [sj, sdj];
            let prefix = row.iter().take(k + 1).chain(tail.iter());
            for (dst, src) in zi.iter_mut().zip(prefix) {
                *dst = *src;
            }
        }
        let (xi, varrho, th_new) = stage::<true, L, D>(
            sp,
            k + 1 == N,
            comp,
            alpha,
            beta_exp,
            cubes,
            nets.get(k)?,
            &zin,
            &pre,
            xi_prev,
            th(k),
            dt,
        )?;
        if let (Some(zd), Some(td), Some(sd)) =
            (zs.get_mut(k), ths.get_mut(k), s_news.get_mut(k - 1))
        {
            (*zd, *td, *sd) = (pre.z, th_new, s_new);
        }
        xi_prev = xi;
        varrho_prev = varrho;
    }
    for (j, ((st, zr), old)) in next.iter_mut().zip(z.iter_mut()).zip(states).enumerate() {
        *st = *old;
        st.initialized = true;
        for (k, ((zd, td), sd)) in zr
            .iter_mut()
            .zip(st.theta_hat.iter_mut())
            .zip(st.s.iter_mut())
            .enumerate()
        {
            let pick = |v: &[V; N], k: usize| v.get(k).and_then(|v| v.0.get(j)).copied();
            *zd = pick(&zs, k).unwrap_or(0.0);
            *td = pick(&ths, k).unwrap_or(0.0);
            if k + 1 < N {
                *sd = pick(&s_news, k).unwrap_or(0.0);
            }
        }
    }
    Some(varrho_prev.0)
}
