//! Gaussian radial-basis-function networks (see `docs/law.md` §2, eq. (5)).
//!
//! Notation: a network has `l` nodes with centres `mu_j` in `R^d` and a common width `eta`:
//!
//! ```text
//! Phi_j(Z) = exp(-||Z - mu_j||^2 / eta^2),   j = 1..l
//! P(Z)     = Phi(Z)^T Phi(Z) = sum_j exp(-2 ||Z - mu_j||^2 / eta^2)   in (0, l]
//! ```
//!
//! The minimal-learning-parameter design uses the network only through the scalar `P`.
//! Storage is fixed at compile time: at most `L` nodes of dimension at most `D`; the run-time
//! `l <= L` and `d <= D` are set at construction. Unused coordinates are stored as zero, and
//! the NN input vector is zero-padded the same way, so the full-length distance over `D`
//! equals the distance over the first `d` coordinates exactly.
//!
//! **Uniform diagonal grids.** When the centres are `mu_j = g_j [1, ..., 1]` with
//! `g_j = g_0 + j h` (the grids of [`Rbf::diagonal`], and rows equal to one), the exponents
//! are a quadratic in `j`, so consecutive terms of `P` have ratios in geometric progression:
//!
//! ```text
//! ||Z - mu_j||^2 = S2 - 2 g_j S1 + d g_j^2            S1 = sum_k Z_k, S2 = sum_k Z_k^2
//! term_{j+1} / term_j = exp(-k h (d (2 g_j + h) - 2 S1)),   k = 2 / eta^2
//! term_{j-1} / term_j = exp(-k h (2 S1 - d (2 g_j - h)))
//! each ratio times q = exp(-2 k d h^2) gives the next one (in its direction)
//! ```
//!
//! `P` is then summed outward from the node `j*` nearest the vertex `S1/d` (the largest
//! term, computed directly), with two `exp` instead of `l` (the first ratios up and down
//! multiply to `q`). Every ratio is at most 1 away
//! from `j*`, so nothing overflows, and an underflow of the largest term means every term
//! underflows. The products round differently from the direct sum: `P` agrees with it to a
//! few ulps per node (about 1e-14 relative for 11 nodes; `docs/numerics.md`).

use nalgebra::SVector;

use crate::error::{ConfigError, Field, Problem};
use crate::math;
use crate::real::Real;

/// A Gaussian RBF network with capacity `L` nodes of dimension `D`.
///
/// ```
/// use fxtc_core::Rbf;
/// // 11 nodes on the diagonal of R^3, centres c_j [1, 1, 1], c_j evenly spaced in [-5, 5],
/// // width 2: Rbf::diagonal(dim, low, high, count, width).
/// let net: Rbf<11, 3> = Rbf::diagonal(3, -5.0, 5.0, 11, 2.0).unwrap();
/// let p = net.p(&nalgebra::SVector::<f64, 3>::zeros());
/// // The centre at the origin contributes exp(0) = 1, the others less.
/// assert!(p > 1.0 && p < 11.0);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rbf<const L: usize, const D: usize, T: Real = f64> {
    centers: [SVector<T, D>; L],
    l: usize,
    d: usize,
    width: T,
    /// `2 / eta^2`, the exponent factor of `P`.
    k: T,
    /// The progression of a uniform diagonal grid, if the centres are one.
    grid: Option<Grid<T>>,
}

/// The progression of a uniform diagonal grid `mu_j = (g_0 + j h) [1, ..., 1]`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Grid<T: Real> {
    /// `g_0`.
    low: T,
    /// `h` (non-zero).
    step: T,
    /// `exp(-2 k d h^2)`, the factor between consecutive ratios.
    q: T,
}

impl<T: Real> Grid<T> {
    /// The progression of `l >= 2` centres `lo + step j` of dimension `d`, if `step` is
    /// non-zero and the factor `q` is a normal number (a usable recurrence).
    fn new(lo: T, step: T, d: usize, k: T) -> Option<Self> {
        let q = (-T::TWO * k * T::from_usize(d) * step * step).exp();
        (step != T::ZERO && step.is_finite() && q.is_normal()).then_some(Self { low: lo, step, q })
    }
}

impl<const L: usize, const D: usize, T: Real> Rbf<L, D, T> {
    /// Builds a network from `l = centers.len() / d` centres stored row by row.
    ///
    /// # Errors
    /// [`Field::RbfCenters`] if `d` or `l` exceed the capacity, `centers.len()` is not a
    /// non-zero multiple of `d`, or a number is not finite; [`Field::RbfWidth`] if the width is
    /// not finite and `> 0` or `2/width^2` overflows. The network index is not known here:
    /// callers locate the error with [`ConfigError::at`].
    pub fn from_flat(d: usize, centers: &[T], width: T) -> Result<Self, ConfigError> {
        if d == 0 || d > D {
            return Err(ConfigError::count(
                Field::RbfCenters,
                None,
                d,
                Problem::ExceedsCapacity { capacity: D },
            ));
        }
        let l = centers.len() / d;
        if l == 0 || centers.len() % d != 0 {
            return Err(ConfigError::count(
                Field::RbfCenters,
                None,
                centers.len(),
                Problem::WrongLength {
                    expected: d * l.max(1),
                    got: centers.len(),
                },
            ));
        }
        if l > L {
            return Err(ConfigError::count(
                Field::RbfCenters,
                None,
                l,
                Problem::ExceedsCapacity { capacity: L },
            ));
        }
        if let Some((e, &v)) = centers.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(
                ConfigError::new(Field::RbfCenters, None, v.to_f64(), Problem::NotFinite)
                    .element(e),
            );
        }
        let k = Self::check_width(width)?;
        let mut out = Self {
            centers: [SVector::zeros(); L],
            l,
            d,
            width,
            k,
            grid: None,
        };
        for (c, row) in out.centers.iter_mut().zip(centers.chunks_exact(d)) {
            for (dst, src) in c.iter_mut().zip(row) {
                *dst = *src;
            }
        }
        out.grid = out.detect_grid();
        Ok(out)
    }

    /// The progression of the centres if they are the grid [`Rbf::diagonal`] builds from
    /// the first and last centre, to the last bit.
    fn detect_grid(&self) -> Option<Grid<T>> {
        let centers = self.centers();
        let (first, last) = (centers.first()?[0], centers.last()?[0]);
        let l = self.l;
        if l < 2 {
            return None;
        }
        let step = (last - first) / T::from_usize(l - 1);
        let on_grid = centers.iter().enumerate().all(|(j, c)| {
            let g = first + step * T::from_usize(j);
            c.iter().take(self.d).all(|&v| v == g)
        });
        on_grid
            .then(|| Grid::new(first, step, self.d, self.k))
            .flatten()
    }

    /// `count` centres `c_j [1, ..., 1]` in `R^dim` with `c_j` evenly spaced in
    /// `[low, high]` (`c_1 = low`, `c_count = high`; a single node sits at `low`), all of
    /// width `width`. The arguments are in the order of the Python helper
    /// `fxtc.presets.diagonal_centers(dim, low, high, count)`, plus the width; the compact
    /// form `rbf = { nodes, low, high, width }` of the configuration builds its networks
    /// with this function.
    ///
    /// ```
    /// use fxtc_core::{Field, Problem, Rbf};
    /// let net: Rbf<11, 4> = Rbf::diagonal(4, -5.0, 5.0, 11, 2.0)?;
    /// assert_eq!((net.nodes(), net.dim()), (11, 4));
    /// assert_eq!(net.centers()[1].as_slice(), &[-4.0; 4]);
    /// let err = Rbf::<11, 4>::diagonal(4, -5.0, 5.0, 12, 2.0).unwrap_err();
    /// assert_eq!(err.field, Field::RbfNodes);
    /// assert_eq!(err.at(1).to_string(), "rbf[1].nodes = 12: exceeds this controller type's capacity 11");
    /// # Ok::<(), fxtc_core::ConfigError>(())
    /// ```
    ///
    /// # Errors
    /// [`Field::RbfNodes`] if `count` is 0 or above the capacity `L`; [`Field::RbfLow`] or
    /// [`Field::RbfHigh`] if `low` or `high` is not finite or `high - low` overflows;
    /// [`Field::RbfCenters`] if `dim` is 0 or above `D`; [`Field::RbfWidth`] as in
    /// [`Rbf::from_flat`].
    pub fn diagonal(
        dim: usize,
        low: T,
        high: T,
        count: usize,
        width: T,
    ) -> Result<Self, ConfigError> {
        let (d, l, lo, hi) = (dim, count, low, high);
        if d == 0 || d > D {
            return Err(ConfigError::count(
                Field::RbfCenters,
                None,
                d,
                Problem::ExceedsCapacity { capacity: D },
            ));
        }
        if l == 0 {
            return Err(ConfigError::count(
                Field::RbfNodes,
                None,
                l,
                Problem::NotPositive,
            ));
        }
        if l > L {
            return Err(ConfigError::count(
                Field::RbfNodes,
                None,
                l,
                Problem::ExceedsCapacity { capacity: L },
            ));
        }
        for (field, v) in [(Field::RbfLow, lo), (Field::RbfHigh, hi)] {
            if !v.is_finite() {
                return Err(ConfigError::new(
                    field,
                    None,
                    v.to_f64(),
                    Problem::NotFinite,
                ));
            }
        }
        if !(hi - lo).is_finite() {
            return Err(ConfigError::new(
                Field::RbfHigh,
                None,
                hi.to_f64(),
                Problem::DerivedNotFinite {
                    derived: "high - low",
                },
            ));
        }
        let k = Self::check_width(width)?;
        let mut out = Self {
            centers: [SVector::zeros(); L],
            l,
            d,
            width,
            k,
            grid: None,
        };
        let step = if l > 1 {
            (hi - lo) / T::from_usize(l - 1)
        } else {
            T::ZERO
        };
        for (j, c) in out.centers.iter_mut().take(l).enumerate() {
            let cj = lo + step * T::from_usize(j);
            for v in c.iter_mut().take(d) {
                *v = cj;
            }
        }
        if l > 1 {
            out.grid = Grid::new(lo, step, d, k);
        }
        Ok(out)
    }

    fn check_width(width: T) -> Result<T, ConfigError> {
        if !width.is_finite() {
            return Err(ConfigError::new(
                Field::RbfWidth,
                None,
                width.to_f64(),
                Problem::NotFinite,
            ));
        }
        if width <= T::ZERO {
            return Err(ConfigError::new(
                Field::RbfWidth,
                None,
                width.to_f64(),
                Problem::NotPositive,
            ));
        }
        let k = T::TWO / (width * width);
        if !k.is_finite() {
            return Err(ConfigError::new(
                Field::RbfWidth,
                None,
                width.to_f64(),
                Problem::DerivedNotFinite {
                    derived: "2/width^2",
                },
            ));
        }
        Ok(k)
    }

    /// Number of nodes `l`.
    #[must_use]
    pub const fn nodes(&self) -> usize {
        self.l
    }

    /// Input dimension `d`.
    #[must_use]
    pub const fn dim(&self) -> usize {
        self.d
    }

    /// The width `eta`.
    #[must_use]
    pub const fn width(&self) -> T {
        self.width
    }

    /// The `l` centres (each zero-padded to length `D`).
    #[must_use]
    pub fn centers(&self) -> &[SVector<T, D>] {
        self.centers.get(..self.l).unwrap_or(&self.centers)
    }

    /// The basis function `Phi_j(Z) = exp(-||Z - mu_j||^2/eta^2)` of node `j` (0-based);
    /// `None` if `j >= l`. `z` must be zero beyond the first `d` coordinates.
    #[must_use]
    pub fn phi(&self, j: usize, z: &SVector<T, D>) -> Option<T> {
        self.centers()
            .get(j)
            .map(|c| (-T::HALF * self.k * (z - c).norm_squared()).exp())
    }

    /// `P(Z) = Phi(Z)^T Phi(Z) = sum_j exp(-2 ||Z - mu_j||^2 / eta^2)`.
    ///
    /// `z` must be zero beyond the first `d` coordinates (the controller guarantees this).
    /// One `exp` per node, or two on a uniform diagonal grid (see the module docs);
    /// non-finite coordinates give `P = 0` (every node is infinitely far).
    #[inline]
    #[must_use]
    pub fn p(&self, z: &SVector<T, D>) -> T {
        if let Some(p) = self.grid.and_then(|g| self.p_grid(&g, z)) {
            return p;
        }
        self.p_direct(z)
    }

    /// `P` as the sum of one `exp` per node.
    #[must_use]
    fn p_direct(&self, z: &SVector<T, D>) -> T {
        let mut acc = T::ZERO;
        for c in self.centers.iter().take(self.l) {
            let d2 = (z - c).norm_squared();
            acc += (-self.k * d2).exp();
        }
        acc
    }

    /// The start of the grid recurrence for `z`: the index `js` of the largest term (the
    /// node nearest the vertex `S1/d` of the concave exponent, `S1` the sum of the
    /// coordinates), and the exponents of that term and of the first upward ratio; `None` if
    /// a coordinate is not finite.
    #[inline(always)]
    fn grid_start(&self, g: &Grid<T>, z: &SVector<T, D>) -> Option<(usize, T, T)> {
        let (k, h) = (self.k, g.step);
        let dim = T::from_usize(self.d);
        let s1: T = z.iter().take(self.d).sum();
        if !s1.is_finite() {
            return None;
        }
        let pos = (s1 / dim - g.low) / h + T::HALF;
        // floor(pos) clamped to the nodes 0 ..= l - 1 (`pos` is finite or infinite, never
        // NaN); the clamp and a signed conversion have no branch.
        let last = self.l.saturating_sub(1);
        let js = usize::try_from(pos.max(T::ZERO).min(T::from_usize(last)).to_i64()).unwrap_or(0);
        let d2 = (z - self.centers.get(js)?).norm_squared();
        let gj = g.low + h * T::from_usize(js);
        // The first ratios up and down multiply to q: one `exp` and one division.
        Some((
            js,
            -k * d2,
            -k * h * (dim * (T::TWO * gj + h) - T::TWO * s1),
        ))
    }

    /// `P` on a uniform diagonal grid, summed outward from the largest term; `None` if a
    /// coordinate is not finite (the direct sum decides then).
    #[inline]
    fn p_grid(&self, g: &Grid<T>, z: &SVector<T, D>) -> Option<T> {
        let (js, peak, up) = self.grid_start(g, z)?;
        let (peak, mut up) = (peak.exp(), up.exp());
        let mut down = g.q / up;
        let mut acc = peak;
        let mut term = peak;
        for _ in js + 1..self.l {
            term *= up;
            acc += term;
            up *= g.q;
        }
        term = peak;
        for _ in 0..js {
            term *= down;
            acc += term;
            down *= g.q;
        }
        Some(acc)
    }
}

impl<const L: usize, const D: usize> Rbf<L, D> {
    /// [`Rbf::p`] of four inputs, with the same operations lane by lane (same bits), the
    /// four recurrences interleaved.
    ///
    /// `None` unless the centres are a uniform grid and every input is finite (the caller
    /// then evaluates each lane with [`Rbf::p`]).
    #[inline(always)]
    pub(crate) fn p4(&self, z: &[SVector<f64, D>; 4]) -> Option<[f64; 4]> {
        let g = self.grid?;
        let last = self.l.saturating_sub(1);
        let mut js = [0usize; 4];
        let mut peak = [0.0; 4];
        let mut up = [0.0; 4];
        for ((zj, jsj), (pj, uj)) in z
            .iter()
            .zip(js.iter_mut())
            .zip(peak.iter_mut().zip(up.iter_mut()))
        {
            (*jsj, *pj, *uj) = self.grid_start(&g, zj)?;
        }
        // The eight independent `exp` calls of the four lanes overlap.
        let peak = peak.map(math::exp);
        let up = up.map(math::exp);
        let down = up.map(|u| g.q / u);
        let mut acc = peak;
        add_terms(&mut acc, peak, up, js.map(|j| last - j), g.q);
        add_terms(&mut acc, peak, down, js, g.q);
        Some(acc)
    }
}

/// Adds to `acc[j]`, lane by lane, the `count[j]` terms after `first[j]` of a progression
/// whose ratio starts at `ratio[j]` and is multiplied by `q` from term to term (the loop of
/// `Rbf::p_grid`). The terms every lane has are added without a test (a loop the compiler
/// vectorises); past the shortest count, a lane that is done adds `+0`, which leaves a sum
/// of positive terms unchanged, and its term and ratio go on, unused.
#[inline(always)]
fn add_terms(acc: &mut [f64; 4], first: [f64; 4], ratio: [f64; 4], count: [usize; 4], q: f64) {
    let (mut term, mut ratio) = (first, ratio);
    let fewest = count.iter().copied().min().unwrap_or(0);
    let most = count.iter().copied().max().unwrap_or(0);
    for _ in 0..fewest {
        for ((t, a), r) in term.iter_mut().zip(acc.iter_mut()).zip(ratio.iter_mut()) {
            *t *= *r;
            *a += *t;
            *r *= q;
        }
    }
    for it in fewest..most {
        for (((t, a), r), &m) in term
            .iter_mut()
            .zip(acc.iter_mut())
            .zip(ratio.iter_mut())
            .zip(count.iter())
        {
            *t *= *r;
            *a += if it < m { *t } else { 0.0 };
            *r *= q;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_recurrence_matches_the_direct_sum() {
        // Example A's grids and a descending, offset, 2-node and 64-node one.
        let grids: [(usize, f64, f64, usize, f64); 6] = [
            (3, -5.0, 5.0, 11, 2.0),
            (4, -5.0, 5.0, 11, 2.0),
            (4, 3.0, -2.0, 7, 0.7),
            (2, 0.25, 0.75, 2, 0.3),
            (4, -50.0, 50.0, 64, 5.0),
            (1, -1.0, 1.0, 5, 10.0),
        ];
        let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for (d, lo, hi, l, w) in grids {
            let net: Rbf<64, 4> = Rbf::diagonal(d, lo, hi, l, w).unwrap();
            assert!(net.grid.is_some());
            for trial in 0..2000 {
                let scale = [0.1, 1.0, 5.0, 30.0, 300.0][trial % 5];
                let mut z = SVector::<f64, 4>::zeros();
                for v in z.iter_mut().take(d) {
                    *v = scale * (2.0 * next() - 1.0);
                }
                let (fast, direct) = (net.p(&z), net.p_direct(&z));
                let tol = 1e-13 * direct.max(f64::MIN_POSITIVE);
                assert!(
                    (fast - direct).abs() <= tol,
                    "{d} {lo} {hi} {l}: {z:?} {fast} {direct}"
                );
            }
            // Far away and non-finite inputs.
            let far = SVector::<f64, 4>::from_element(1e300);
            assert_eq!(net.p(&far), 0.0);
            let inf = SVector::<f64, 4>::from_element(f64::INFINITY);
            assert_eq!(net.p(&inf), net.p_direct(&inf));
        }
        // Rows equal to a diagonal grid are detected; other rows are summed directly.
        let mut rows = [0.0; 33];
        for (e, v) in rows.iter_mut().enumerate() {
            *v = -5.0 + (e / 3) as f64;
        }
        let net: Rbf<11, 3> = Rbf::from_flat(3, &rows, 2.0).unwrap();
        assert_eq!(net, Rbf::diagonal(3, -5.0, 5.0, 11, 2.0).unwrap());
        let mut off = rows;
        off[4] += 1e-9;
        assert!(Rbf::<11, 3>::from_flat(3, &off, 2.0)
            .unwrap()
            .grid
            .is_none());
    }

    #[test]
    fn p_equals_sum_of_squared_phis() {
        let net: Rbf<5, 4> = Rbf::from_flat(
            3,
            &[
                0.0, 0.0, 0.0, 1.0, -1.0, 2.0, 0.5, 0.5, 0.5, -3.0, 1.0, 0.0, 4.0, 4.0, 4.0,
            ],
            1.7,
        )
        .unwrap();
        let z = SVector::<f64, 4>::new(0.3, -0.2, 1.1, 0.0);
        let direct: f64 = (0..5).map(|j| net.phi(j, &z).unwrap().powi(2)).sum();
        assert!((net.p(&z) - direct).abs() < 1e-14);
        assert!(net.phi(5, &z).is_none());
    }

    #[test]
    fn p_is_l_at_coincident_centres_and_zero_far_away() {
        let net: Rbf<3, 3> = Rbf::from_flat(3, &[1.0; 9], 2.0).unwrap();
        let z = SVector::<f64, 3>::new(1.0, 1.0, 1.0);
        assert_eq!(net.p(&z), 3.0);
        let far = SVector::<f64, 3>::new(1e6, 0.0, 0.0);
        assert_eq!(net.p(&far), 0.0);
        let inf = SVector::<f64, 3>::new(f64::INFINITY, 0.0, 0.0);
        assert_eq!(net.p(&inf), 0.0);
    }

    #[test]
    fn diagonal_grid() {
        let net: Rbf<11, 4> = Rbf::diagonal(3, -5.0, 5.0, 11, 2.0).unwrap();
        assert_eq!(net.nodes(), 11);
        assert_eq!(net.dim(), 3);
        let c = net.centers();
        assert_eq!(c[0].as_slice(), &[-5.0, -5.0, -5.0, 0.0]);
        assert_eq!(c[10].as_slice(), &[5.0, 5.0, 5.0, 0.0]);
        assert_eq!(c[5].as_slice(), &[0.0, 0.0, 0.0, 0.0]);
    }

    #[test]
    fn diagonal_errors_name_the_compact_fields() {
        extern crate std;
        use std::string::ToString;
        let field = |r: Result<Rbf<4, 3>, ConfigError>| r.unwrap_err().field;
        assert_eq!(field(Rbf::diagonal(3, 0.0, 1.0, 0, 1.0)), Field::RbfNodes);
        assert_eq!(field(Rbf::diagonal(3, 0.0, 1.0, 5, 1.0)), Field::RbfNodes);
        assert_eq!(
            field(Rbf::diagonal(3, f64::NAN, 1.0, 2, 1.0)),
            Field::RbfLow
        );
        assert_eq!(
            field(Rbf::diagonal(3, 0.0, f64::INFINITY, 2, 1.0)),
            Field::RbfHigh
        );
        assert_eq!(
            field(Rbf::diagonal(3, -f64::MAX, f64::MAX, 2, 1.0)),
            Field::RbfHigh
        );
        assert_eq!(field(Rbf::diagonal(3, 0.0, 1.0, 2, 0.0)), Field::RbfWidth);
        assert_eq!(field(Rbf::diagonal(4, 0.0, 1.0, 2, 1.0)), Field::RbfCenters);
        let e = Rbf::<4, 3>::diagonal(3, 0.0, 1.0, 0, 1.0)
            .unwrap_err()
            .at(2);
        assert_eq!(e.to_string(), "rbf[2].nodes = 0: must be > 0");
        let e = Rbf::<4, 3>::diagonal(3, f64::NAN, 1.0, 2, 1.0)
            .unwrap_err()
            .at(0);
        assert!(e.to_string().starts_with("rbf[0].low = nan"), "{e}");
    }

    #[test]
    fn shape_and_value_errors() {
        assert_eq!(
            Rbf::<4, 3>::from_flat(4, &[0.0; 8], 1.0)
                .unwrap_err()
                .problem,
            Problem::ExceedsCapacity { capacity: 3 }
        );
        assert_eq!(
            Rbf::<2, 3>::from_flat(3, &[0.0; 9], 1.0)
                .unwrap_err()
                .problem,
            Problem::ExceedsCapacity { capacity: 2 }
        );
        assert!(matches!(
            Rbf::<4, 3>::from_flat(3, &[0.0; 7], 1.0)
                .unwrap_err()
                .problem,
            Problem::WrongLength { .. }
        ));
        let e = Rbf::<4, 3>::from_flat(3, &[0.0, 0.0, f64::NAN], 1.0).unwrap_err();
        assert_eq!((e.field, e.element), (Field::RbfCenters, Some(2)));
        for w in [0.0, -1.0, f64::NAN, f64::INFINITY, 1e-200] {
            let e = Rbf::<4, 3>::from_flat(3, &[0.0; 3], w).unwrap_err();
            assert_eq!(e.field, Field::RbfWidth, "width {w}");
        }
    }
}
