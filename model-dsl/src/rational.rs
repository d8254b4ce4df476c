//! The crate's one exact number type, [`Rational`], and its one decimal parser,
//! [`Rational::from_decimal`].
//!
//! Every exact constant of the crate is a `Rational`: the numeric leaves of the expression pool
//! (re-exported as `expr::Rational`), the exponents of physical dimensions (`units::Rational`),
//! the literals of the model language read exactly, and the exact integrals of polynomial
//! modes. Arithmetic is checked: an operation whose reduced result does not fit in `i64`
//! returns `None`, and each caller decides what that means (the pool falls back to a float, a
//! unit reports an exponent too large).
//!
//! This module knows nothing about expressions, units or the model language.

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

/// The largest power of ten in a `u128` (10³⁸ < 2¹²⁸ < 10³⁹).
const MAX_POWER_OF_TEN_U128: u32 = 38;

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

    /// The non-negative fraction `num/den` reduced; `None` when `den == 0` or a reduced part
    /// does not fit in `i64`.
    pub fn from_u128(num: u128, den: u128) -> Option<Self> {
        if den == 0 {
            return None;
        }
        let g = gcd(num, den);
        let num = i64::try_from(num / g).ok()?;
        let den = i64::try_from(den / g).ok()?;
        // `i64::try_from` of a u128 is at most i64::MAX, so neither part is i64::MIN.
        Some(Rational { num, den })
    }

    fn from_i128(num: i128, den: i128) -> Option<Self> {
        let r = Self::from_u128(num.unsigned_abs(), den.unsigned_abs())?;
        Some(if (num < 0) != (den < 0) { -r } else { r })
    }

    /// The exact value of a decimal number written as the model language writes literals
    /// (`12`, `0.4`, `25.24e9`, `1e-3`, `3E+2`) or as Rust prints an `f64` (`-1.25`, `1.5e16`):
    /// an optional sign, digits with at most one decimal point, and an optional exponent
    /// (`e` or `E`, an optional sign, digits).
    ///
    /// `None` when the text is not such a number, or when its value has no exact `Rational`:
    /// when its significant digits (without leading and trailing zeros) do not fit in 128 bits,
    /// or the reduced fraction does not fit in `i64` (`1e19`, `1e-400`, `1e2000000000`); the
    /// caller then falls back to the nearest float or reports the literal.
    ///
    /// The cost is linear in the length of the text whatever the exponent says: a zero
    /// significand is zero under any exponent (`0e2000000000`, even an exponent too long for
    /// any integer type), and a power of ten is computed only when it can fit, so an exponent
    /// beyond that is overflow at once.
    pub fn from_decimal(text: &str) -> Option<Rational> {
        let bytes = text.as_bytes();
        let mut i = 0;
        let negative = match bytes.first() {
            Some(b'-') => {
                i += 1;
                true
            }
            Some(b'+') => {
                i += 1;
                false
            }
            _ => false,
        };
        // The significant digits: leading zeros are skipped, and zeros after the last non-zero
        // digit are only counted (`pending_zeros`) until another non-zero digit needs them.
        let mut significand: u128 = 0;
        let mut pending_zeros: u64 = 0;
        let mut fits = true;
        let mut mantissa_digits: u64 = 0;
        let mut fraction_digits: u64 = 0;
        let mut seen_point = false;
        while let Some(&b) = bytes.get(i) {
            match b {
                b'0'..=b'9' => {
                    mantissa_digits += 1;
                    if seen_point {
                        fraction_digits += 1;
                    }
                    let digit = u128::from(b - b'0');
                    if digit == 0 {
                        if significand != 0 {
                            pending_zeros += 1;
                        }
                    } else {
                        if fits {
                            let shifted = u32::try_from(pending_zeros + 1)
                                .ok()
                                .and_then(|k| 10u128.checked_pow(k))
                                .and_then(|p| significand.checked_mul(p))
                                .and_then(|s| s.checked_add(digit));
                            match shifted {
                                Some(s) => significand = s,
                                None => fits = false,
                            }
                        }
                        pending_zeros = 0;
                    }
                }
                b'.' if !seen_point => seen_point = true,
                _ => break,
            }
            i += 1;
        }
        if mantissa_digits == 0 {
            return None;
        }
        // The exponent, saturating: a value that large only ever means overflow (or zero).
        let mut exponent: i128 = 0;
        if matches!(bytes.get(i), Some(b'e' | b'E')) {
            i += 1;
            let exponent_negative = match bytes.get(i) {
                Some(b'-') => {
                    i += 1;
                    true
                }
                Some(b'+') => {
                    i += 1;
                    false
                }
                _ => false,
            };
            let start = i;
            let mut magnitude: u64 = 0;
            while let Some(&b) = bytes.get(i).filter(|b| b.is_ascii_digit()) {
                magnitude = magnitude
                    .saturating_mul(10)
                    .saturating_add(u64::from(b - b'0'));
                i += 1;
            }
            if i == start {
                return None;
            }
            exponent = i128::from(magnitude);
            if exponent_negative {
                exponent = -exponent;
            }
        }
        if i != bytes.len() {
            return None;
        }
        if !fits {
            return None;
        }
        if significand == 0 {
            return Some(Rational::ZERO);
        }
        // value = significand · 10^scale (the digits' trailing zeros moved into the scale).
        let scale = exponent + i128::from(pending_zeros) - i128::from(fraction_digits);
        let magnitude = if scale >= 0 {
            let k = u32::try_from(scale)
                .ok()
                .filter(|&k| k <= MAX_POWER_OF_TEN_U128)?;
            Rational::from_u128(significand.checked_mul(10u128.pow(k))?, 1)?
        } else {
            // significand / 10^k, reduced by the factors 2 and 5 of the significand before the
            // power of ten is formed, so that 2⁻⁵⁴ written out
            // (`5.5511151231257827021181583404541015625e-17`) is found exact although 10⁵⁴
            // does not fit in 128 bits.
            let k = u32::try_from(-scale).ok()?;
            let (mut num, mut twos, mut fives) = (significand, 0u32, 0u32);
            while twos < k && num % 2 == 0 {
                num /= 2;
                twos += 1;
            }
            while fives < k && num % 5 == 0 {
                num /= 5;
                fives += 1;
            }
            let den = 2u128
                .checked_pow(k - twos)?
                .checked_mul(5u128.checked_pow(k - fives)?)?;
            Rational::from_u128(num, den)?
        };
        Some(if negative { -magnitude } else { magnitude })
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

impl From<i32> for Rational {
    fn from(n: i32) -> Rational {
        Rational {
            num: i64::from(n),
            den: 1,
        }
    }
}

impl From<u32> for Rational {
    fn from(n: u32) -> Rational {
        Rational {
            num: i64::from(n),
            den: 1,
        }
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
    /// By value.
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

#[cfg(test)]
mod tests;
