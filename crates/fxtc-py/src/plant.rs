//! The compiled plants, faults and reference of the compiled closed loop (the models of
//! `fxtc.plants` and `fxtc.faults`, read from the tuples their `_compiled()` methods build),
//! and `_libm_exp`, the C library's `exp` that those Python models share with them.

use std::cell::Cell;

use numpy::{PyArray1, PyReadonlyArray1};

use crate::errors::input_error;
use pyo3::prelude::*;

#[doc = stub_doc!("_libm_exp")]
#[pyfunction]
#[pyo3(name = "_libm_exp")]
pub(crate) fn libm_exp<'py>(
    py: Python<'py>,
    x: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let values: Vec<f64> = x.as_array().iter().map(|v| v.exp()).collect();
    Ok(PyArray1::from_vec(py, values))
}

// ------------------------------------------------------------------------ compiled plants

/// A parameter of a compiled fault: one value, or one per run of the bank.
#[derive(Clone, Debug)]
pub(crate) enum Param {
    All(f64),
    PerRun(Vec<f64>),
}

impl Param {
    #[inline]
    fn at(&self, i: usize) -> f64 {
        match self {
            Self::All(v) => *v,
            Self::PerRun(v) => v.get(i).copied().unwrap_or(f64::NAN),
        }
    }
}

/// A fault time profile.
#[derive(Clone, Debug)]
pub(crate) enum Profile {
    Abrupt { t0: Param },
    Incipient { t0: Param, nu: Param },
}

impl Profile {
    /// `kappa(t)` of run `i`, as `fxtc.faults.Abrupt` / `Incipient` compute it.
    #[inline]
    fn kappa(&self, t: f64, i: usize) -> f64 {
        match self {
            Self::Abrupt { t0 } => {
                if t < t0.at(i) {
                    0.0
                } else {
                    1.0
                }
            }
            Self::Incipient { t0, nu } => {
                let t0 = t0.at(i);
                if t < t0 {
                    0.0
                } else {
                    1.0 - (-nu.at(i) * (t - t0)).exp()
                }
            }
        }
    }
}

/// A compiled actuator fault (the models of `fxtc.faults`).
#[derive(Clone, Debug)]
pub(crate) enum Fault {
    None,
    Additive {
        profile: Profile,
        gain: Param,
        weight: Param,
        offset: Param,
    },
    Loss {
        profile: Profile,
        rho: Param,
    },
    Bias {
        profile: Profile,
        b: Param,
    },
    Stuck {
        t0: Param,
        value: Param,
    },
    /// `fxtc.faults.Saturation`: `clip(u, -limit, limit)` from `t0` on (`-inf`: always).
    Saturation {
        limit: Param,
        t0: Param,
    },
    Composite(Vec<Fault>),
}

/// Python's `math.sin`/`math.cos` raise on an infinite argument; so does the compiled plant.
#[inline]
fn checked(arg: f64) -> Result<f64, ()> {
    if arg.is_infinite() {
        Err(())
    } else {
        Ok(arg)
    }
}

/// The input held over one sampling period, and its sine once computed: `chi` takes
/// `sin(u)` of the held input at every RK4 stage, and the value is the same every time.
#[derive(Debug)]
pub(crate) struct Held {
    u: f64,
    sin: Cell<Option<f64>>,
}

impl Held {
    pub(crate) const fn new(u: f64) -> Self {
        Self {
            u,
            sin: Cell::new(None),
        }
    }

    /// `sin(u)` as Python's `math.sin` computes it (an error for infinite `u`), from the
    /// memo when `u` is the held input.
    #[inline]
    fn sin(&self, u: f64) -> Result<f64, ()> {
        if u.to_bits() != self.u.to_bits() {
            return Ok(checked(u)?.sin());
        }
        if let Some(s) = self.sin.get() {
            return Ok(s);
        }
        let s = checked(u)?.sin();
        self.sin.set(Some(s));
        Ok(s)
    }
}

impl Fault {
    /// The applied input of run `i`, with the operations of the Python `apply`; `held` is
    /// the period's held input (for the memo of its sine).
    fn apply(&self, t: f64, x: &[f64], u: f64, i: usize, held: &Held) -> Result<f64, ()> {
        Ok(match self {
            Self::None => u,
            Self::Additive {
                profile,
                gain,
                weight,
                offset,
            } => {
                let kappa = profile.kappa(t, i);
                if kappa == 0.0 {
                    u
                } else {
                    let x0 = x.first().copied().unwrap_or(0.0);
                    let x1 = x.get(1).copied().unwrap_or(0.0);
                    let chi = gain.at(i) * (x0 * x1 + weight.at(i) * held.sin(u)?) + offset.at(i);
                    u + kappa * chi
                }
            }
            Self::Loss { profile, rho } => (1.0 - rho.at(i) * profile.kappa(t, i)) * u,
            Self::Bias { profile, b } => u + profile.kappa(t, i) * b.at(i),
            Self::Stuck { t0, value } => {
                if t < t0.at(i) {
                    u
                } else {
                    value.at(i)
                }
            }
            Self::Saturation { limit, t0 } => {
                if t < t0.at(i) {
                    u
                } else {
                    let lim = limit.at(i);
                    u.max(-lim).min(lim)
                }
            }
            Self::Composite(parts) => {
                let mut v = u;
                for f in parts {
                    v = f.apply(t, x, v, i, held)?;
                }
                v
            }
        })
    }
}

/// A compiled plant (`fxtc.plants.ExampleA`, `fxtc.plants.Electromechanical`).
#[derive(Clone, Debug)]
pub(crate) enum Plant {
    ExampleA,
    Electro {
        bm: f64,
        nm: f64,
        inv_dm: f64,
        inv_l: f64,
        kb_emf: f64,
        r: f64,
        l_dm: f64,
        disturbances: bool,
        /// `(Dm', L' Dm')`: the controller's coordinates built from assumed values (measure
        /// `x3 / Dm'`, actuate `(L' Dm') u`) while the dynamics keep the true ones.
        assumed: Option<(f64, f64)>,
    },
}

impl Plant {
    pub(crate) fn dim(&self) -> usize {
        match self {
            Self::ExampleA => 2,
            Self::Electro { .. } => 3,
        }
    }

    /// `rhs(t, x, u)` of the Python plant, the same operations in the same order, with
    /// `u` the held input `held`.
    #[inline]
    pub(crate) fn rhs(
        &self,
        fault: &Fault,
        t: f64,
        x: [f64; 3],
        held: &Held,
        i: usize,
    ) -> Result<[f64; 3], ()> {
        let [x1, x2, x3] = x;
        let n = self.dim();
        let u = fault.apply(t, x.get(..n).unwrap_or(&x), held.u, i, held)?;
        Ok(match self {
            Self::ExampleA => [x2 + 0.1 * x1 * x1, 0.1 * x1 * x2 - 0.2 * x1 + u, 0.0],
            Self::Electro {
                bm,
                nm,
                inv_dm,
                inv_l,
                kb_emf,
                r,
                disturbances,
                ..
            } => {
                let mut dx1 = x2;
                let mut dx2 = (x3 - bm * x2 - nm * checked(x1)?.sin()) * inv_dm;
                let mut dx3 = (u - kb_emf * x2 - r * x3) * inv_l;
                if *disturbances {
                    dx1 += 0.5 * checked(x1 * x1)?.sin() + 0.01 * checked(0.1 * x1 * t)?.cos();
                    dx2 += 0.02 * checked(x2 * t)?.cos();
                    dx3 += 0.03 * checked(x3 * t)?.sin();
                }
                [dx1, dx2, dx3]
            }
        })
    }

    #[inline]
    pub(crate) fn measure(&self, x: [f64; 3]) -> [f64; 3] {
        match self {
            Self::ExampleA => x,
            Self::Electro {
                assumed: Some((dm, _)),
                ..
            } => [x[0], x[1], x[2] / dm],
            Self::Electro { inv_dm, .. } => [x[0], x[1], x[2] * inv_dm],
        }
    }

    #[inline]
    pub(crate) fn actuate(&self, u: f64) -> f64 {
        match self {
            Self::ExampleA => u,
            Self::Electro {
                assumed: Some((_, l_dm)),
                ..
            }
            | Self::Electro { l_dm, .. } => l_dm * u,
        }
    }
}

/// The reference `fxtc.Sine`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SineRef {
    pub(crate) amplitude: f64,
    pub(crate) omega: f64,
    pub(crate) phase: f64,
    pub(crate) offset: f64,
}

impl SineRef {
    #[inline]
    pub(crate) fn eval(&self, t: f64) -> [f64; 3] {
        let (a, w) = (self.amplitude, self.omega);
        let arg = w * t + self.phase;
        let sn = arg.sin();
        [self.offset + a * sn, a * w * arg.cos(), -a * w * w * sn]
    }

    /// [`Self::eval`], or `None` where the Python `Sine` raises (`math.sin` of an infinite
    /// argument, when `omega t` overflows).
    #[inline]
    pub(crate) fn try_eval(&self, t: f64) -> Option<[f64; 3]> {
        if (self.omega * t + self.phase).is_infinite() {
            None
        } else {
            Some(self.eval(t))
        }
    }
}

/// `x + s k`, component by component (as `a + h2 * b` in `fxtc.simulation`).
#[inline]
pub(crate) fn axpy(x: [f64; 3], s: f64, k: [f64; 3]) -> [f64; 3] {
    let ([a, b, c], [p, q, r]) = (x, k);
    [a + s * p, b + s * q, c + s * r]
}

pub(crate) fn param(obj: &Bound<'_, PyAny>, m: usize) -> PyResult<Param> {
    if let Ok(v) = obj.extract::<f64>() {
        return Ok(Param::All(v));
    }
    let arr: PyReadonlyArray1<'_, f64> = obj.extract()?;
    let v = arr.as_array().to_vec();
    if v.len() != m {
        return Err(input_error(
            obj.py(),
            &format!("fault parameter: expected shape ({m},), got ({},)", v.len()),
            "plant",
        ));
    }
    Ok(Param::PerRun(v))
}

pub(crate) fn profile(obj: &Bound<'_, PyAny>, m: usize) -> PyResult<Profile> {
    let kind: String = obj.get_item(0)?.extract()?;
    match kind.as_str() {
        "abrupt" => Ok(Profile::Abrupt {
            t0: param(&obj.get_item(1)?, m)?,
        }),
        _ => Ok(Profile::Incipient {
            t0: param(&obj.get_item(1)?, m)?,
            nu: param(&obj.get_item(2)?, m)?,
        }),
    }
}

pub(crate) fn fault_tree(obj: &Bound<'_, PyAny>, m: usize) -> PyResult<Fault> {
    let kind: String = obj.get_item(0)?.extract()?;
    let item = |j: usize| obj.get_item(j);
    Ok(match kind.as_str() {
        "none" => Fault::None,
        "additive" => Fault::Additive {
            profile: profile(&item(1)?, m)?,
            gain: param(&item(2)?, m)?,
            weight: param(&item(3)?, m)?,
            offset: param(&item(4)?, m)?,
        },
        "loss" => Fault::Loss {
            profile: profile(&item(1)?, m)?,
            rho: param(&item(2)?, m)?,
        },
        "bias" => Fault::Bias {
            profile: profile(&item(1)?, m)?,
            b: param(&item(2)?, m)?,
        },
        "stuck" => Fault::Stuck {
            t0: param(&item(1)?, m)?,
            value: param(&item(2)?, m)?,
        },
        "saturation" => Fault::Saturation {
            limit: param(&item(1)?, m)?,
            t0: param(&item(2)?, m)?,
        },
        _ => {
            let parts = item(1)?;
            let mut out = Vec::new();
            for p in parts.try_iter()? {
                out.push(fault_tree(&p?, m)?);
            }
            Fault::Composite(out)
        }
    })
}
