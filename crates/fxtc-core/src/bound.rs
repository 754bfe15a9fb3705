//! The fixed-time bound of `docs/law.md` §7 (the paper's Lemma 2, (7)-(9), (70)-(73)).
//!
//! With `p = (1 + alpha)/2` and `K = 3n - 1` Lyapunov components (n barrier, n estimate and
//! n - 1 filter terms), the closed loop satisfies
//!
//! ```text
//! V_dot <= -lambda_1 V^p - lambda_2 K^{1-beta} V^beta + Delta
//! lambda_1 = min_{i,j} { 2^p c_i1,  r_i,  mu_j }
//! lambda_2 = min_{i,j} { 2^beta c_i2,  r_i Vbar^{1-beta},  mu_j Vbar^{1-beta} }
//! mu_j     = 1/tau_j - 1/2 - Nbar_j^2/(2 varsigma)                  (j = 2..n)
//! T_max    = 1/(theta lambda_1 (1-p)) + K^{beta-1}/(theta lambda_2 (beta-1))       (73)
//! ```
//!
//! and `V` reaches `V_inf` (71) by `T_max` for every initial state of the compact set on which
//! `Vbar` and `Nbar_j` hold: a semi-global statement, not one for every state inside the
//! barriers (`docs/law.md` §7).
//!
//! **Conservatism.** The bound needs analysis constants that do not enter the law: `theta`
//! in (0, 1) of Lemma 2, the Young constant `varsigma` of (41), the bound `Vbar` on each
//! estimate/filter component (the `beta` part holds only semi-globally, `docs/law.md` §7), and
//! trajectory bounds `Nbar_j >= sup |varrho_{j-1}_dot|` that only a simulation or an a-priori
//! analysis can give. Since `lambda_1, lambda_2 <= min_i r_i` and the leakage must be small for
//! the estimates to be useful, `T_max` is dominated by `1/r_i`: about 2000 s for the paper's
//! Example A with `r_i = 0.01`, against settling times of 0.1 to 0.7 s observed in simulation.
//! Even where its assumptions hold it is a loose bound, not a prediction. For `alpha < 1` no
//! finite `Nbar_j` exists (`varrho_{j-1}` contains `sig(z)^alpha`, whose derivative is
//! unbounded at `z = 0`; `docs/law.md` §3 and §12), so the bound is a computation for an
//! assumed `Nbar_j`, not an established guarantee. `V_inf` also contains the unknown
//! `Theta_i` and NN error bounds `eps_i`, so the residual set is computable only for assumed
//! values of those ([`FixedTimeBound::delta`]).
//!
//! The paper prints (73) with `2^{beta-1}` in place of `K^{beta-1}`; that form is reported as
//! [`FixedTimeBound::t_max_paper`] for comparison.

use crate::config::Config;
use crate::error::BoundError;
use crate::math;

/// The analysis constants of the bound (they do not enter the control law).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnalysisConstants<const N: usize> {
    /// `theta` in (0, 1) of Lemma 2.
    pub theta: f64,
    /// Young constant `varsigma > 0` of (41).
    pub varsigma: f64,
    /// Bound `Vbar > 0` of each estimate and filter component on the operating set.
    pub vbar: f64,
    /// `Nbar_j >= sup |varrho_{j-1}_dot|` for `j = 2..n` (index `j - 2`; last entry unused).
    pub nbar: [f64; N],
}

impl<const N: usize> AnalysisConstants<N> {
    /// The practical recipe of `docs/law.md` §7: `theta = 0.5`, `Vbar = 1` and
    /// `varsigma = max_j Nbar_j^2 tau_j` (so that `mu_j >= 1/(2 tau_j) - 1/2`), with the
    /// trajectory bounds `nbar` taken from simulation.
    #[must_use]
    pub fn recipe<const L: usize, const D: usize>(
        config: &Config<N, L, D>,
        nbar: [f64; N],
    ) -> Self {
        let filters = config.order.saturating_sub(1);
        let varsigma = nbar
            .iter()
            .zip(config.tau.iter())
            .take(filters)
            .map(|(nb, tau)| nb * nb * tau)
            .fold(f64::MIN_POSITIVE, f64::max);
        Self {
            theta: 0.5,
            varsigma,
            vbar: 1.0,
            nbar,
        }
    }
}

/// The fixed-time bound and the constants it is made of.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FixedTimeBound<const N: usize> {
    /// `p = (1 + alpha)/2`.
    pub p: f64,
    /// Number of Lyapunov components `K = 3n - 1`.
    pub k: usize,
    /// `mu_j` for `j = 2..n` (index `j - 2`).
    pub mu: [f64; N],
    /// `lambda_1`.
    pub lambda1: f64,
    /// `lambda_2`.
    pub lambda2: f64,
    /// `T_max` of (73) with the factor `K^{beta-1}` of Lemma 3.
    pub t_max: f64,
    /// The paper's printed (73), with `2^{beta-1}` in place of `K^{beta-1}`.
    pub t_max_paper: f64,
    /// `theta` used.
    pub theta: f64,
    /// `alpha`, `beta`, `b` of the configuration.
    pub alpha: f64,
    /// `beta`.
    pub beta: f64,
}

impl<const N: usize> FixedTimeBound<N> {
    /// Computes the bound for a configuration and analysis constants.
    ///
    /// ```
    /// use fxtc_core::{presets, AnalysisConstants, FixedTimeBound, Mode};
    /// let cfg = presets::example_a_config(Mode::Paper)?;
    /// let consts = AnalysisConstants::recipe(&cfg, [30.0, 0.0]);
    /// let bound = FixedTimeBound::new(&cfg, &consts)?;
    /// // lambda_1 = lambda_2 = r = 0.01: T_max = 1000 + 5/0.005 = 2000 s.
    /// assert!((bound.t_max - 2000.0).abs() < 1e-6);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    ///
    /// # Errors
    /// [`BoundError`] if a constant is out of range, a leakage `r_i` is zero, or a filter is
    /// too slow (`mu_j <= 0`).
    pub fn new<const L: usize, const D: usize>(
        config: &Config<N, L, D>,
        consts: &AnalysisConstants<N>,
    ) -> Result<Self, BoundError> {
        let n = config.order;
        let filters = n.saturating_sub(1);
        let check = |name: &'static str, index: Option<usize>, value: f64, ok: bool| {
            if value.is_finite() && ok {
                Ok(())
            } else {
                Err(BoundError::InvalidConstant { name, index, value })
            }
        };
        check(
            "theta",
            None,
            consts.theta,
            consts.theta > 0.0 && consts.theta < 1.0,
        )?;
        // The trajectory bounds before varsigma: the recipe derives varsigma from them, so a
        // bad `nbar` entry is the one to report.
        for (j, &nb) in consts.nbar.iter().take(filters).enumerate() {
            check("nbar", Some(j), nb, nb >= 0.0)?;
        }
        check("varsigma", None, consts.varsigma, consts.varsigma > 0.0)?;
        check("vbar", None, consts.vbar, consts.vbar > 0.0)?;
        let (alpha, beta) = (config.alpha, config.beta);
        let p = 0.5 * (1.0 + alpha);
        let vbar_pow = math::powf(consts.vbar, 1.0 - beta);
        let mut lambda1 = f64::INFINITY;
        let mut lambda2 = f64::INFINITY;
        for (i, ((&c1, &c2), &r)) in config
            .c1
            .iter()
            .zip(config.c2.iter())
            .zip(config.r.iter())
            .take(n)
            .enumerate()
        {
            if !(r > 0.0) {
                return Err(BoundError::NoLeakage { index: i + 1 });
            }
            lambda1 = lambda1.min(math::powf(2.0, p) * c1).min(r);
            lambda2 = lambda2.min(math::powf(2.0, beta) * c2).min(r * vbar_pow);
        }
        let mut mu = [0.0; N];
        for (j, ((m, &tau), &nb)) in mu
            .iter_mut()
            .zip(config.tau.iter())
            .zip(consts.nbar.iter())
            .take(filters)
            .enumerate()
        {
            *m = 1.0 / tau - 0.5 - nb * nb / (2.0 * consts.varsigma);
            if !(*m > 0.0) {
                return Err(BoundError::FilterTooSlow {
                    index: j + 2,
                    mu: *m,
                });
            }
            lambda1 = lambda1.min(*m);
            lambda2 = lambda2.min(*m * vbar_pow);
        }
        let k = 3 * n - 1;
        let theta = consts.theta;
        let k_pow = math::powf(k as f64, beta - 1.0);
        let t_max = 1.0 / (theta * lambda1 * (1.0 - p)) + k_pow / (theta * lambda2 * (beta - 1.0));
        let t_max_paper = 2.0 / (lambda1 * theta * (1.0 - alpha))
            + math::powf(2.0, beta - 1.0) / (lambda2 * theta * (beta - 1.0));
        Ok(Self {
            p,
            k,
            mu,
            lambda1,
            lambda2,
            t_max,
            t_max_paper,
            theta,
            alpha,
            beta,
        })
    }

    /// `Delta` of (70) for assumed NN error bounds `eps_i` and ideal parameters `Theta_i`:
    /// `sum_i [a_i^2/2 + eps_i^2/(4 b c_i3) + (b r_i/gamma_i) Theta_i^2] + (n-1) varsigma/2
    /// + (2n-1) lambda_1 (1-p) p^{p/(1-p)}`.
    ///
    /// The last term converts the `2n - 1` estimate and filter components from `-lambda_1 V`
    /// to `-lambda_1 V^p` (every rate `r_i`, `mu_j` is at least `lambda_1`, `docs/law.md` §7).
    ///
    /// ```
    /// use fxtc_core::{presets, AnalysisConstants, FixedTimeBound, Mode};
    /// let cfg = presets::example_a_config(Mode::Paper)?;
    /// let consts = AnalysisConstants::recipe(&cfg, [30.0, 0.0]);
    /// let bound = FixedTimeBound::new(&cfg, &consts)?;
    /// let delta = bound.delta(&cfg, &consts, &[0.0, 0.0], &[0.0, 0.0]);
    /// // sum a_i^2/2 = 1, varsigma/2 = 4.5, conversion 3 * 0.01 * 0.2 * 0.8^4 = 0.0024576.
    /// assert!((delta - 5.5024576).abs() < 1e-9);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    #[must_use]
    pub fn delta<const L: usize, const D: usize>(
        &self,
        config: &Config<N, L, D>,
        consts: &AnalysisConstants<N>,
        eps: &[f64; N],
        theta_ideal: &[f64; N],
    ) -> f64 {
        let n = config.order;
        let b = config.b;
        let mut delta0 = 0.0;
        for (((((&a, &c3), &r), &g), &e), &th) in config
            .a
            .iter()
            .zip(config.c3.iter())
            .zip(config.r.iter())
            .zip(config.gamma.iter())
            .zip(eps.iter())
            .zip(theta_ideal.iter())
            .take(n)
        {
            delta0 += 0.5 * a * a + e * e / (4.0 * b * c3) + b * r / g * th * th;
        }
        let filters = n.saturating_sub(1);
        delta0 += filters as f64 * consts.varsigma / 2.0;
        let p = self.p;
        let converted = (n + filters) as f64;
        delta0 + converted * self.lambda1 * (1.0 - p) * math::powf(p, p / (1.0 - p))
    }

    /// `V_inf` of (71) for a given `Delta`.
    #[must_use]
    pub fn v_inf(&self, delta: f64) -> f64 {
        let one_minus = 1.0 - self.theta;
        let a = math::powf(delta / (one_minus * self.lambda1), 2.0 / (1.0 + self.alpha));
        let kpow = math::powf(self.k as f64, self.beta - 1.0);
        let b = math::powf(kpow * delta / (one_minus * self.lambda2), 1.0 / self.beta);
        a.min(b)
    }

    /// The tracking bound (72) after `T_max`: `|z_1| <= kb_1 sqrt(1 - exp(-2 V_inf))`.
    #[must_use]
    pub fn z1_bound(kb1: f64, v_inf: f64) -> f64 {
        kb1 * math::sqrt(1.0 - math::exp(-2.0 * v_inf))
    }
}
