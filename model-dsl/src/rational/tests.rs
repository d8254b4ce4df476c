use std::time::Instant;

use proptest::prelude::*;

use super::Rational;

fn r(num: i64, den: i64) -> Rational {
    Rational::new(num, den).expect("valid")
}

fn decimal(text: &str) -> Option<Rational> {
    Rational::from_decimal(text)
}

#[test]
fn rationals_convert_to_the_nearest_double() {
    let f = |n, d| r(n, d).to_f64();
    // Parts beyond 2^53 (the decimal 0.9999999999999999 read back exactly).
    assert_eq!(
        f(9_999_999_999_999_999, 10_000_000_000_000_000),
        0.999_999_999_999_999_9
    );
    assert_eq!(
        f(-9_999_999_999_999_999, 10_000_000_000_000_000),
        -0.999_999_999_999_999_9
    );
    assert_eq!(f(i64::MAX, 3), i64::MAX as f64 / 3.0);
    assert_eq!(f(1, i64::MAX), 1.0 / i64::MAX as f64);
    assert_eq!(
        f(123_456_789_012_345_678, 1_000_000_000),
        123_456_789.012_345_67
    );
    // (Python: float(Fraction(123456789012345678, 10**9)) = 123456789.01234567.)
    // Within 2^53 one division, as before.
    assert_eq!(f(1, 3), 1.0 / 3.0);
    assert_eq!(f(-7, 2), -3.5);
}

#[test]
fn constructors_reduce_and_refuse_what_does_not_fit() {
    assert_eq!(r(4, -6), r(-2, 3));
    assert_eq!(r(-2, 3).num(), -2);
    assert_eq!(r(-2, 3).den(), 3);
    assert_eq!(Rational::new(1, 0), None);
    assert_eq!(Rational::integer(i64::MIN), None);
    assert_eq!(Rational::new(i64::MIN, 2), Some(r(-(1 << 62), 1)));
    assert_eq!(Rational::from_u128(6, 4), Some(r(3, 2)));
    assert_eq!(Rational::from_u128(1 << 64, 1 << 2), Some(r(1 << 62, 1)));
    assert_eq!(Rational::from_u128(1 << 64, 3), None);
    assert_eq!(Rational::from_u128(0, 7), Some(Rational::ZERO));
    assert_eq!(Rational::from(-3i32), r(-3, 1));
    assert_eq!(Rational::from(u32::MAX), r(i64::from(u32::MAX), 1));
    // Arithmetic in 128 bits: intermediate products beyond i64 are fine when the result fits.
    let big = r(i64::MAX, 2);
    assert_eq!(big.checked_mul(r(2, i64::MAX)), Some(Rational::ONE));
    assert_eq!(big.checked_add(big), Some(r(i64::MAX, 1)));
    assert_eq!(r(i64::MAX, 1).checked_add(Rational::ONE), None);
    assert_eq!(r(1, 3).checked_sub(r(1, 2)), Some(r(-1, 6)));
    assert_eq!(r(1, 3).checked_div(Rational::ZERO), None);
    // Ordered by value.
    assert!(r(-1, 2) < r(1, 3) && r(1, 3) < r(1, 2) && r(2, 1) > r(3, 2));
}

#[test]
fn decimal_literals_are_exact() {
    assert_eq!(decimal("0.4"), Some(r(2, 5)));
    assert_eq!(decimal("25.24e9"), Some(r(25_240_000_000, 1)));
    assert_eq!(decimal("1e-3"), Some(r(1, 1000)));
    assert_eq!(decimal("1E-3"), Some(r(1, 1000)));
    assert_eq!(decimal("3e+2"), Some(r(300, 1)));
    assert_eq!(decimal("12"), Some(r(12, 1)));
    assert_eq!(decimal("1."), Some(Rational::ONE));
    assert_eq!(decimal("-1.25"), Some(r(-5, 4)));
    assert_eq!(decimal("+7"), Some(r(7, 1)));
    assert_eq!(decimal("1.5e16"), Some(r(15_000_000_000_000_000, 1)));
    assert_eq!(decimal("1e-7"), Some(r(1, 10_000_000)));
    // The decimal that `tidy` relies on: `1.0471975511965976` is read exactly.
    assert_eq!(
        decimal("1.0471975511965976"),
        Some(r(1_308_996_938_995_747, 1_250_000_000_000_000))
    );
    // The limits of i64.
    assert_eq!(decimal("9223372036854775807"), Some(r(i64::MAX, 1)));
    assert_eq!(decimal("-9223372036854775807"), Some(r(-i64::MAX, 1)));
    assert_eq!(decimal("9223372036854775808"), None);
    assert_eq!(decimal("1e18"), Some(r(1_000_000_000_000_000_000, 1)));
    assert_eq!(decimal("1e19"), None);
    assert_eq!(decimal("1e-18"), Some(r(1, 1_000_000_000_000_000_000)));
    assert_eq!(decimal("1e-19"), None);
}

#[test]
fn leading_and_trailing_zeros_do_not_cost_exactness() {
    // Before the one parser, the digits had to fit in an i64 as written, zeros included, so
    // these were floats.
    assert_eq!(
        decimal("1.00000000000000000000000000000000000000000000e-5"),
        Some(r(1, 100_000))
    );
    assert_eq!(
        decimal("0000000000000000000000000000000000000000000000000012.5"),
        Some(r(25, 2))
    );
    assert_eq!(
        decimal("1230000000000000000000000e-26"),
        Some(r(123, 10_000))
    );
    // 2⁻⁵⁴ written out: 10⁵⁴ does not fit in 128 bits, but the fraction reduces to 1/2⁵⁴.
    assert_eq!(
        decimal("5.5511151231257827021181583404541015625e-17"),
        Some(r(1, 1 << 54))
    );
    assert_eq!(
        decimal("0.000000000000000055511151231257827021181583404541015625"),
        Some(r(1, 1 << 54))
    );
}

#[test]
fn zero_is_zero_under_any_exponent() {
    for text in [
        "0",
        "0.0",
        "-0",
        "0e2000000000",
        "0e-2000000000",
        "0.0e999999999",
        "0e-400",
        "000.000e+99999999999999999999999999999999",
    ] {
        assert_eq!(decimal(text), Some(Rational::ZERO), "{text}");
    }
}

#[test]
fn values_without_an_exact_i64_fraction_are_none() {
    for text in [
        "1e2000000000",
        "1e-2000000000",
        "1e400",
        "1e-400",
        "1e-310",
        "1e99999999999999999999999999999",
        "1e-99999999999999999999999999999",
        // More significant digits than 128 bits hold.
        "1234567890123456789012345678901234567890",
        "1.234567890123456789012345678901234567891",
        // Fits in 128 bits but not, reduced, in i64.
        "0.1234567890123456789",
    ] {
        assert_eq!(decimal(text), None, "{text}");
    }
}

#[test]
fn text_that_is_not_a_decimal_is_none() {
    for text in [
        "", ".", "-", "+", "e5", ".e5", "1e", "1e+", "1e-", "1.2.3", "1x", "x1", "1e5x", "1 ",
        " 1", "--1", "1e--5", "inf", "NaN", "0x10", "1_000", "١",
    ] {
        assert_eq!(decimal(text), None, "{text:?}");
    }
}

#[test]
fn parsing_is_linear_in_the_length_of_the_text() {
    // Each of these would loop over its exponent, or build a power of ten digit by digit,
    // in a parser that is not linear; together they take milliseconds.
    let long_zeros = format!("0.{}1e1000000", "0".repeat(1_000_000));
    let many_digits = format!("1.{}e-5", "0".repeat(1_000_000));
    let start = Instant::now();
    assert_eq!(decimal(&long_zeros), Some(r(1, 10)));
    assert_eq!(decimal(&many_digits), Some(r(1, 100_000)));
    assert_eq!(decimal("0e2000000000"), Some(Rational::ZERO));
    assert_eq!(decimal("1e2000000000"), None);
    assert_eq!(decimal("1e-2000000000"), None);
    assert_eq!(
        decimal(&format!("0e{}", "9".repeat(100_000))),
        Some(Rational::ZERO)
    );
    assert_eq!(decimal(&format!("1e-{}", "9".repeat(100_000))), None);
    let elapsed = start.elapsed();
    assert!(elapsed.as_secs_f64() < 2.0, "took {elapsed:?}");
}

proptest! {
    /// `n·10^k` written as `{n}e{k}` (and with the exponent moved into a decimal point) reads
    /// as the exact value whenever that fits, and as `None` otherwise.
    #[test]
    fn scientific_notation_is_read_exactly(n in any::<i64>(), k in -25i32..25) {
        let exact = if k >= 0 {
            10i128
                .checked_pow(k.unsigned_abs())
                .and_then(|p| i128::from(n).checked_mul(p))
                .and_then(|v| i64::try_from(v).ok())
                .and_then(Rational::integer)
        } else {
            10i128
                .checked_pow(k.unsigned_abs())
                .and_then(|p| i64::try_from(p).ok())
                .and_then(|p| Rational::new(n, p))
                .or_else(|| {
                    // 10^|k| beyond i64: exact only if the fraction reduces enough.
                    let p = 10u128.pow(k.unsigned_abs());
                    let r = Rational::from_u128(u128::from(n.unsigned_abs()), p)?;
                    Some(if n < 0 { -r } else { r })
                })
        };
        prop_assert_eq!(decimal(&format!("{n}e{k}")), exact);
    }

    /// The shortest decimal of a double (Rust's `Debug`), read exactly, converts back to the
    /// same double.
    #[test]
    fn printed_doubles_read_back(x in -1e12f64..1e12) {
        let text = format!("{x:?}");
        if let Some(r) = decimal(&text) {
            prop_assert_eq!(r.to_f64(), x, "{}", text);
        }
    }
}
