//! Numbers in messages, printed as Python's `repr(float)` prints them.
//!
//! Every error message of the crate shows its numbers through [`PyFloat`], so that a message
//! reads the same in Rust and in Python and a value can be pasted back into either language:
//! the shortest digits that round-trip (as Rust's `{:e}` finds them), in fixed notation when
//! the decimal exponent `e` satisfies `-4 <= e < 16` and in scientific notation otherwise,
//! with a signed exponent of at least two digits.
//!
//! ```
//! use fxtc_core::repr::PyFloat;
//! assert_eq!(PyFloat(0.5).to_string(), "0.5");
//! assert_eq!(PyFloat(-1.0).to_string(), "-1.0");
//! assert_eq!(PyFloat(1e-320).to_string(), "1e-320");
//! assert_eq!(PyFloat(1e308).to_string(), "1e+308");
//! assert_eq!(PyFloat(1e-5).to_string(), "1e-05");
//! assert_eq!(PyFloat(1e16).to_string(), "1e+16");
//! assert_eq!(PyFloat(123456789012345.6).to_string(), "123456789012345.6");
//! assert_eq!(PyFloat(f64::NAN).to_string(), "nan");
//! ```

use core::fmt::{self, Write};

/// Displays an `f64` exactly as Python's `repr(float)` does (`inf`, `-inf`, `nan`, `-0.0`,
/// `0.0001`, `1e-05`, `1e+16`, `1234.5`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PyFloat(pub f64);

/// The shortest round-trip digits of a finite, non-zero `|v|`: `digits` (no leading zero)
/// and the decimal exponent of the first digit, so that `|v| = d.ddd * 10^exp`.
struct Digits {
    buf: [u8; 20],
    len: usize,
    exp: i32,
}

/// A `fmt::Write` sink into a fixed buffer (the `{:e}` form of an `f64` is at most 24 bytes).
struct Buf {
    bytes: [u8; 32],
    len: usize,
}

impl Write for Buf {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        let end = self.len.checked_add(s.len()).ok_or(fmt::Error)?;
        let dst = self.bytes.get_mut(self.len..end).ok_or(fmt::Error)?;
        dst.copy_from_slice(s.as_bytes());
        self.len = end;
        Ok(())
    }
}

impl Digits {
    /// Parses Rust's shortest `{:e}` form `d[.ddd]e[-]x` of a positive finite number.
    fn of(v: f64) -> Result<Self, fmt::Error> {
        let mut sci = Buf {
            bytes: [0; 32],
            len: 0,
        };
        write!(sci, "{v:e}")?;
        let text = sci.bytes.get(..sci.len).ok_or(fmt::Error)?;
        let mut out = Self {
            buf: [0; 20],
            len: 0,
            exp: 0,
        };
        let mut rest = text.iter();
        for &c in rest.by_ref() {
            match c {
                b'0'..=b'9' => {
                    let slot = out.buf.get_mut(out.len).ok_or(fmt::Error)?;
                    *slot = c;
                    out.len += 1;
                }
                b'.' => {}
                b'e' => break,
                _ => return Err(fmt::Error),
            }
        }
        let (mut exp, mut negative) = (0_i32, false);
        for &c in rest {
            match c {
                b'-' => negative = true,
                b'0'..=b'9' => exp = exp * 10 + i32::from(c - b'0'),
                _ => return Err(fmt::Error),
            }
        }
        out.exp = if negative { -exp } else { exp };
        Ok(out)
    }

    fn digits(&self) -> &[u8] {
        self.buf.get(..self.len).unwrap_or(&[])
    }
}

fn put(f: &mut fmt::Formatter<'_>, bytes: &[u8]) -> fmt::Result {
    for &b in bytes {
        f.write_char(char::from(b))?;
    }
    Ok(())
}

fn zeros(f: &mut fmt::Formatter<'_>, count: usize) -> fmt::Result {
    for _ in 0..count {
        f.write_char('0')?;
    }
    Ok(())
}

impl fmt::Display for PyFloat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = self.0;
        if v.is_nan() {
            return f.write_str("nan");
        }
        if v.is_infinite() {
            return f.write_str(if v > 0.0 { "inf" } else { "-inf" });
        }
        if v.is_sign_negative() {
            f.write_char('-')?;
        }
        if v == 0.0 {
            return f.write_str("0.0");
        }
        let d = Digits::of(v.abs())?;
        let digits = d.digits();
        let (first, tail) = digits.split_first().ok_or(fmt::Error)?;
        if (-4..16).contains(&d.exp) {
            if d.exp < 0 {
                // 0.000ddd
                f.write_str("0.")?;
                zeros(f, d.exp.unsigned_abs() as usize - 1)?;
                put(f, digits)
            } else {
                // The integer part holds exp + 1 digits, padded with zeros.
                let int_len = d.exp as usize + 1;
                let (int, frac) = digits.split_at(int_len.min(digits.len()));
                put(f, int)?;
                zeros(f, int_len - int.len())?;
                f.write_char('.')?;
                if frac.is_empty() {
                    f.write_char('0')
                } else {
                    put(f, frac)
                }
            }
        } else {
            f.write_char(char::from(*first))?;
            if !tail.is_empty() {
                f.write_char('.')?;
                put(f, tail)?;
            }
            let sign = if d.exp < 0 { '-' } else { '+' };
            write!(f, "e{sign}{:02}", d.exp.unsigned_abs())
        }
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::PyFloat;
    use std::string::ToString;

    /// `(value, repr(value))`, the right column printed by CPython 3.12.
    const TABLE: &[(f64, &str)] = &[
        (0.0, "0.0"),
        (-0.0, "-0.0"),
        (1.0, "1.0"),
        (-1.0, "-1.0"),
        (0.5, "0.5"),
        (0.1, "0.1"),
        (1.5, "1.5"),
        (100.0, "100.0"),
        (123.456, "123.456"),
        (0.0001, "0.0001"),
        (0.00012345, "0.00012345"),
        (0.00001, "1e-05"),
        (1.2345e-5, "1.2345e-05"),
        (1e-320, "1e-320"),
        (5e-324, "5e-324"),
        (2.2250738585072014e-308, "2.2250738585072014e-308"),
        (1e308, "1e+308"),
        (f64::MAX, "1.7976931348623157e+308"),
        (1e15, "1000000000000000.0"),
        (1e16, "1e+16"),
        (1.5e16, "1.5e+16"),
        (9999999999999998.0, "9999999999999998.0"),
        (123456789012345680.0, "1.2345678901234568e+17"),
        (0.1 + 0.2, "0.30000000000000004"),
        (1.0 / 3.0, "0.3333333333333333"),
        (-23.29451550453554, "-23.29451550453554"),
        (1e22, "1e+22"),
        (1e100, "1e+100"),
        (-1e-200, "-1e-200"),
        (12345.0, "12345.0"),
        (0.6, "0.6"),
        (f64::INFINITY, "inf"),
        (f64::NEG_INFINITY, "-inf"),
        (f64::NAN, "nan"),
    ];

    #[test]
    fn matches_python_repr() {
        for &(v, want) in TABLE {
            assert_eq!(PyFloat(v).to_string(), want, "{v:e}");
        }
    }

    #[test]
    fn round_trips() {
        let mut x: f64 = 1.234_567_890_123_456_7e-300;
        while x < 1e300 {
            let s = PyFloat(x).to_string();
            assert_eq!(s.parse::<f64>().unwrap().to_bits(), x.to_bits(), "{s}");
            let s = PyFloat(-x * 0.987).to_string();
            assert_eq!(
                s.parse::<f64>().unwrap().to_bits(),
                (-x * 0.987).to_bits(),
                "{s}"
            );
            x *= 7.3;
        }
    }
}
