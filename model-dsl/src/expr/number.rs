//! Hashable floats and the mixed arithmetic of the pool's numeric leaves.
//!
//! This module owns the rules for combining numbers during constant folding: rationals (the
//! crate's one exact type, [`Rational`]) stay exact until an `i64` overflows, and then (like any
//! mix with a float) the result is a float.
//! It knows nothing about expressions or the pool.

use std::cmp::Ordering;
use std::fmt;

pub use crate::rational::Rational;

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
