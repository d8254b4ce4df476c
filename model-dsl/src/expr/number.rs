//! Exact rationals, hashable floats and their mixed arithmetic.
//!
//! This module owns the numeric leaves of the expression pool and the rules for combining them:
//! rationals stay exact until an `i64` overflows, and then (like any mix with a float) the result
//! is a float.
//! It knows nothing about expressions or the pool.

use std::cmp::Ordering;
use std::fmt;

/// An exact rational number `num/den`, always reduced, with `den > 0`.
///
/// Neither part is ever `i64::MIN`, so negation and absolute values cannot overflow.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Rational {
    num: i64,
    den: i64,
}

fn gcd(mut a: u128, mut b: u128) -> u128 {
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a
}

impl Rational {
    /// Zero.
    pub const ZERO: Rational = Rational { num: 0, den: 1 };
    /// One.
    pub const ONE: Rational = Rational { num: 1, den: 1 };

    /// `num/den` reduced; `None` when `den == 0` or a part does not fit.
    pub fn new(num: i64, den: i64) -> Option<Self> {
        Self::from_i128(i128::from(num), i128::from(den))
    }

    /// The integer `n`; `None` only for `i64::MIN`.
    pub fn integer(n: i64) -> Option<Self> {
        Self::new(n, 1)
    }

    fn from_i128(num: i128, den: i128) -> Option<Self> {
        if den == 0 {
            return None;
        }
        let g = gcd(num.unsigned_abs(), den.unsigned_abs()) as i128;
        let (mut num, mut den) = (num / g, den / g);
        if den < 0 {
            num = -num;
            den = -den;
        }
        let num = i64::try_from(num).ok().filter(|&n| n != i64::MIN)?;
        let den = i64::try_from(den).ok().filter(|&d| d != i64::MIN)?;
        Some(Rational { num, den })
    }

    /// The numerator (carries the sign).
    pub fn num(self) -> i64 {
        self.num
    }

    /// The denominator, always positive.
    pub fn den(self) -> i64 {
        self.den
    }

    /// The nearest `f64` (up to the rounding of one division).
    ///
    /// Up to 2^53 both parts convert exactly and one division rounds once. Beyond, converting
    /// them first would round three times (9999999999999999/10^16 became 1e16/1e16 = 1), so
    /// the quotient is taken in 128-bit integers, scaled by 2^k to at least 64 significant
    /// bits, and rounded once when converted; the scaling back by 2^−k is exact.
    pub fn to_f64(self) -> f64 {
        const EXACT: u64 = 1 << 53;
        let (num, den) = (self.num.unsigned_abs(), self.den.unsigned_abs());
        if num <= EXACT && den <= EXACT {
            return self.num as f64 / self.den as f64;
        }
        let num = u128::from(num);
        let shift = num.leading_zeros() - 1;
        let quotient = (num << shift) / u128::from(den);
        let magnitude = quotient as f64 * 2f64.powi(-(shift as i32));
        if self.num < 0 { -magnitude } else { magnitude }
    }

    /// Whether this is zero.
    pub fn is_zero(self) -> bool {
        self.num == 0
    }

    /// Whether this is one.
    pub fn is_one(self) -> bool {
        self.num == 1 && self.den == 1
    }

    /// Whether this is an integer.
    pub fn is_integer(self) -> bool {
        self.den == 1
    }

    /// The value as an integer, if it is one.
    pub fn to_integer(self) -> Option<i64> {
        self.is_integer().then_some(self.num)
    }

    /// Whether this is negative.
    pub fn is_negative(self) -> bool {
        self.num < 0
    }

    /// `|self|`.
    pub fn abs(self) -> Self {
        Rational {
            num: self.num.abs(),
            den: self.den,
        }
    }

    /// `self + other`, `None` on overflow.
    pub fn checked_add(self, other: Self) -> Option<Self> {
        let (a, b, c, d) = self.wide(other);
        Self::from_i128(a.checked_mul(d)?.checked_add(c.checked_mul(b)?)?, b * d)
    }

    /// `self - other`, `None` on overflow.
    pub fn checked_sub(self, other: Self) -> Option<Self> {
        self.checked_add(-other)
    }

    /// `self · other`, `None` on overflow.
    pub fn checked_mul(self, other: Self) -> Option<Self> {
        let (a, b, c, d) = self.wide(other);
        Self::from_i128(a * c, b * d)
    }

    /// `self / other`, `None` on overflow or division by zero.
    pub fn checked_div(self, other: Self) -> Option<Self> {
        let (a, b, c, d) = self.wide(other);
        Self::from_i128(a * d, b * c)
    }

    /// `1 / self`, `None` for zero.
    pub fn checked_recip(self) -> Option<Self> {
        Self::new(self.den, self.num)
    }

    /// `self^n` by repeated squaring, `None` on overflow or for `0^negative`.
    pub fn checked_powi(self, n: i64) -> Option<Self> {
        let base = if n < 0 { self.checked_recip()? } else { self };
        let mut exponent = n.unsigned_abs();
        let mut result = Rational::ONE;
        let mut square = base;
        while exponent > 0 {
            if exponent & 1 == 1 {
                result = result.checked_mul(square)?;
            }
            exponent >>= 1;
            if exponent > 0 {
                square = square.checked_mul(square)?;
            }
        }
        Some(result)
    }

    /// The exact `q`-th root of a non-negative rational when numerator and denominator are both
    /// perfect `q`-th powers (`sqrt(9/4) = 3/2`), else `None`.
    pub fn exact_root(self, q: i64) -> Option<Self> {
        if self.num < 0 || q <= 0 || q > 64 {
            return None;
        }
        let root = |n: i64| -> Option<i64> {
            let guess = (n as f64).powf(1.0 / q as f64).round() as i64;
            (guess.saturating_sub(1)..=guess.saturating_add(1)).find(|&r| {
                r >= 0
                    && Rational::integer(r).and_then(|r| r.checked_powi(q)) == Rational::integer(n)
            })
        };
        Rational::new(root(self.num)?, root(self.den)?)
    }

    fn wide(self, other: Self) -> (i128, i128, i128, i128) {
        (
            i128::from(self.num),
            i128::from(self.den),
            i128::from(other.num),
            i128::from(other.den),
        )
    }
}

impl std::ops::Neg for Rational {
    type Output = Rational;

    /// `-self` (cannot overflow, see the type's invariant).
    fn neg(self) -> Rational {
        Rational {
            num: -self.num,
            den: self.den,
        }
    }
}

impl PartialOrd for Rational {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Rational {
    fn cmp(&self, other: &Self) -> Ordering {
        let (a, b, c, d) = self.wide(*other);
        (a * d).cmp(&(c * b))
    }
}

impl fmt::Display for Rational {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.den == 1 {
            write!(f, "{}", self.num)
        } else {
            write!(f, "{}/{}", self.num, self.den)
        }
    }
}

/// The bits of an `f64` that is not known exactly, hashable and comparable by bits.
///
/// `-0.0` is stored as `0.0` and every NaN as one bit pattern, so that equal values intern to
/// one node.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct FloatBits(u64);

impl FloatBits {
    /// Wraps `x`, normalising `-0.0` and NaN.
    pub fn new(x: f64) -> Self {
        let x = if x == 0.0 {
            0.0
        } else if x.is_nan() {
            f64::NAN
        } else {
            x
        };
        FloatBits(x.to_bits())
    }

    /// The value.
    pub fn value(&self) -> f64 {
        f64::from_bits(self.0)
    }
}

impl fmt::Debug for FloatBits {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:?}", self.value())
    }
}

/// Largest magnitude below which every integer is exactly an `f64` (2⁵³).
const EXACT_INTEGER_LIMIT: f64 = 9_007_199_254_740_992.0;

/// A numeric value during constant folding: exact, or a float.
///
/// Invariant: a `Float` is never an integer of magnitude ≤ 2⁵³ (those are `Rat`), so
/// `is_one`/`is_zero` need only look at `Rat`, and a float that lands on an integer (say a
/// quadrature weight times 2) becomes exact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Num {
    Rat(Rational),
    Float(f64),
}

impl Num {
    pub(crate) const ZERO: Num = Num::Rat(Rational::ZERO);
    pub(crate) const ONE: Num = Num::Rat(Rational::ONE);

    /// The canonical numeric value of `x` (see the type's invariant).
    pub(crate) fn from_f64(x: f64) -> Num {
        if x.fract() == 0.0 && x.abs() <= EXACT_INTEGER_LIMIT {
            Num::Rat(Rational::integer(x as i64).expect("|x| ≤ 2^53 fits an i64"))
        } else {
            Num::Float(x)
        }
    }

    pub(crate) fn to_f64(self) -> f64 {
        match self {
            Num::Rat(r) => r.to_f64(),
            Num::Float(x) => x,
        }
    }

    pub(crate) fn is_zero(self) -> bool {
        matches!(self, Num::Rat(r) if r.is_zero())
    }

    pub(crate) fn is_one(self) -> bool {
        matches!(self, Num::Rat(r) if r.is_one())
    }

    pub(crate) fn is_negative(self) -> bool {
        self.to_f64() < 0.0
    }

    pub(crate) fn as_integer(self) -> Option<i64> {
        match self {
            Num::Rat(r) => r.to_integer(),
            Num::Float(_) => None,
        }
    }

    pub(crate) fn neg(self) -> Num {
        match self {
            Num::Rat(r) => Num::Rat(-r),
            Num::Float(x) => Num::Float(-x),
        }
    }

    pub(crate) fn abs(self) -> Num {
        if self.is_negative() { self.neg() } else { self }
    }

    pub(crate) fn add(self, other: Num) -> Num {
        if let (Num::Rat(a), Num::Rat(b)) = (self, other)
            && let Some(c) = a.checked_add(b)
        {
            return Num::Rat(c);
        }
        Num::from_f64(self.to_f64() + other.to_f64())
    }

    pub(crate) fn mul(self, other: Num) -> Num {
        if let (Num::Rat(a), Num::Rat(b)) = (self, other)
            && let Some(c) = a.checked_mul(b)
        {
            return Num::Rat(c);
        }
        Num::from_f64(self.to_f64() * other.to_f64())
    }

    /// `self^exponent` when it has a canonical numeric value: exact for a rational base with an
    /// integer exponent (or an exact root), a float when a float is involved, and `None` (keep
    /// the power symbolic) for irrational results of exact operands, for `0^negative` and for
    /// results that are not real.
    pub(crate) fn pow(self, exponent: Num) -> Option<Num> {
        if self.is_zero() && exponent.is_negative() {
            return None;
        }
        match (self, exponent) {
            (Num::Rat(base), Num::Rat(e)) => {
                if let Some(n) = e.to_integer() {
                    return match base.checked_powi(n) {
                        Some(r) => Some(Num::Rat(r)),
                        None => {
                            // Keep the power symbolic rather than fold an overflow to
                            // infinity or an underflow to an exact zero.
                            let x = base.to_f64().powf(n as f64);
                            (x.is_finite() && x != 0.0).then(|| Num::from_f64(x))
                        }
                    };
                }
                let root = base.exact_root(e.den())?;
                root.checked_powi(e.num()).map(Num::Rat)
            }
            _ => {
                let x = self.to_f64().powf(exponent.to_f64());
                x.is_finite().then(|| Num::from_f64(x))
            }
        }
    }

    /// Orders two numbers by value (floats compared as floats).
    pub(crate) fn cmp_value(self, other: Num) -> Ordering {
        match (self, other) {
            (Num::Rat(a), Num::Rat(b)) => a.cmp(&b),
            _ => self.to_f64().total_cmp(&other.to_f64()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Rational;

    #[test]
    fn rationals_convert_to_the_nearest_double() {
        let r = |n, d| Rational::new(n, d).expect("valid").to_f64();
        // Parts beyond 2^53 (the decimal 0.9999999999999999 read back exactly).
        assert_eq!(
            r(9_999_999_999_999_999, 10_000_000_000_000_000),
            0.999_999_999_999_999_9
        );
        assert_eq!(
            r(-9_999_999_999_999_999, 10_000_000_000_000_000),
            -0.999_999_999_999_999_9
        );
        assert_eq!(r(i64::MAX, 3), i64::MAX as f64 / 3.0);
        assert_eq!(r(1, i64::MAX), 1.0 / i64::MAX as f64);
        assert_eq!(
            r(123_456_789_012_345_678, 1_000_000_000),
            123_456_789.012_345_67
        );
        // (Python: float(Fraction(123456789012345678, 10**9)) = 123456789.01234567.)
        // Within 2^53 one division, as before.
        assert_eq!(r(1, 3), 1.0 / 3.0);
        assert_eq!(r(-7, 2), -3.5);
    }
}
