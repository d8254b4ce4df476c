//! Physical dimensions over the SI base, their parsing from the `[...]` notation and printing.
//!
//! A [`Unit`] is a vector of small rational exponents ([`Rational`], the crate's one exact
//! number type) over kg, m, s, A, K, mol, cd (rational so that `sqrt` has a unit). Units here are dimensions only: every value is in coherent SI, so
//! there are no scale factors and `rad` is the dimensionless `1`.
//! This module knows nothing about the language's expressions or statements.

use std::fmt;

pub use crate::rational::Rational;

/// The SI base symbols, in the order of a [`Unit`]'s exponents and of printing.
const BASE: [&str; 7] = ["kg", "m", "s", "A", "K", "mol", "cd"];

/// A physical dimension: rational exponents over kg, m, s, A, K, mol, cd.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Unit {
    exps: [Rational; 7],
}

/// The named derived units, as (symbol, exponents over kg m s A K mol cd).
const NAMED: [(&str, [i32; 7]); 13] = [
    ("N", [1, 1, -2, 0, 0, 0, 0]),
    ("J", [1, 2, -2, 0, 0, 0, 0]),
    ("W", [1, 2, -3, 0, 0, 0, 0]),
    ("Pa", [1, -1, -2, 0, 0, 0, 0]),
    ("V", [1, 2, -3, -1, 0, 0, 0]),
    ("C", [0, 0, 1, 1, 0, 0, 0]),
    ("Ω", [1, 2, -3, -2, 0, 0, 0]),
    ("F", [-1, -2, 4, 2, 0, 0, 0]),
    ("H", [1, 2, -2, -2, 0, 0, 0]),
    ("Wb", [1, 2, -2, -1, 0, 0, 0]),
    ("T", [1, 0, -2, -1, 0, 0, 0]),
    ("Hz", [0, 0, -1, 0, 0, 0, 0]),
    ("rad", [0, 0, 0, 0, 0, 0, 0]),
];

/// The named units that [`Unit`]'s `Display` prefers when the dimension is exactly one of them.
/// `Hz` and `T` are left out on purpose: `1/s` is as often an angular velocity as a frequency.
const PREFERRED: [&str; 10] = ["J", "N", "V", "W", "H", "Wb", "Pa", "Ω", "C", "F"];

impl Unit {
    /// The dimensionless unit `1`.
    pub const ONE: Unit = Unit {
        exps: [Rational::ZERO; 7],
    };

    fn from_ints(exps: [i32; 7]) -> Unit {
        Unit {
            exps: exps.map(Rational::from),
        }
    }

    /// The unit of a symbol (`kg`, `N`, `Ohm`, `Ω`, `rad`, ...), or `None` when unknown.
    pub fn symbol(name: &str) -> Option<Unit> {
        if let Some(i) = BASE.iter().position(|b| *b == name) {
            let mut exps = [0; 7];
            exps[i] = 1;
            return Some(Unit::from_ints(exps));
        }
        let name = if name == "Ohm" { "Ω" } else { name };
        NAMED
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, e)| Unit::from_ints(*e))
    }

    /// Every symbol that [`Unit::symbol`] knows, for did-you-mean hints.
    pub fn symbols() -> impl Iterator<Item = &'static str> {
        BASE.iter()
            .copied()
            .chain(NAMED.iter().map(|(n, _)| *n))
            .chain(["Ohm"])
    }

    /// Whether this is the dimensionless `1`.
    pub fn is_dimensionless(&self) -> bool {
        self.exps.iter().all(|e| e.is_zero())
    }

    /// `self * other`.
    pub fn mul(&self, other: &Unit) -> Unit {
        self.combine(other, Rational::ONE)
    }

    /// `self / other`.
    pub fn div(&self, other: &Unit) -> Unit {
        self.combine(other, -Rational::ONE)
    }

    fn combine(&self, other: &Unit, sign: Rational) -> Unit {
        let mut exps = self.exps;
        for (e, o) in exps.iter_mut().zip(other.exps) {
            // Exponents stay tiny in real models; saturate at zero rather than panic on the
            // absurd inputs a fuzzer may build.
            *e = o
                .checked_mul(sign)
                .and_then(|o| e.checked_add(o))
                .unwrap_or(Rational::ZERO);
        }
        Unit { exps }
    }

    /// `self ^ power`; `None` if an exponent would overflow.
    pub fn pow(&self, power: Rational) -> Option<Unit> {
        let mut exps = self.exps;
        for e in exps.iter_mut() {
            *e = e.checked_mul(power)?;
        }
        Some(Unit { exps })
    }

    /// The exponent of each base symbol, in the order kg m s A K mol cd.
    pub fn exponents(&self) -> [Rational; 7] {
        self.exps
    }

    /// Parses the notation inside `[...]`: products and quotients of symbols with powers, e.g.
    /// `kg*m^2`, `N*m*s/rad`, `kg/(m*s^2)`, `m^-3`, `m^(1/2)`, `1`.
    /// `·` and `×` also multiply.
    pub fn parse(text: &str) -> Result<Unit, UnitError> {
        let mut parser = UnitParser {
            text,
            pos: 0,
            depth: 0,
        };
        parser.skip_space();
        if parser.pos == text.len() {
            return Err(UnitError {
                message: "empty unit".into(),
                range: (0, text.len()),
            });
        }
        let unit = parser.product()?;
        parser.skip_space();
        if parser.pos < text.len() {
            let c = parser.peek().unwrap_or(' ');
            return Err(parser.error_here(format!("unexpected `{c}` in a unit")));
        }
        Ok(unit)
    }
}

/// An error in a unit's notation, with the byte range inside the unit's text.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnitError {
    /// What is wrong (lower-case, no trailing period).
    pub message: String,
    /// The offending bytes, relative to the start of the unit's text.
    pub range: (usize, usize),
}

/// How deeply parentheses may nest in a unit; the parser recurses once per level, so without
/// a bound `[((((...kg...))))]` exhausts the stack.
const MAX_UNIT_DEPTH: usize = 32;

struct UnitParser<'a> {
    text: &'a str,
    pos: usize,
    /// The current nesting of parentheses.
    depth: usize,
}

impl UnitParser<'_> {
    fn peek(&self) -> Option<char> {
        self.text[self.pos..].chars().next()
    }

    fn skip_space(&mut self) {
        while let Some(c) = self.peek().filter(|c| c.is_whitespace()) {
            self.pos += c.len_utf8();
        }
    }

    fn error_here(&self, message: String) -> UnitError {
        let len = self.peek().map_or(0, char::len_utf8);
        UnitError {
            message,
            range: (self.pos, self.pos + len),
        }
    }

    fn product(&mut self) -> Result<Unit, UnitError> {
        let mut unit = self.power()?;
        loop {
            self.skip_space();
            match self.peek() {
                Some('*' | '·' | '×') => {
                    self.pos += self.peek().map_or(1, char::len_utf8);
                    unit = unit.mul(&self.power()?);
                }
                Some('/') => {
                    self.pos += 1;
                    unit = unit.div(&self.power()?);
                }
                _ => return Ok(unit),
            }
        }
    }

    fn power(&mut self) -> Result<Unit, UnitError> {
        let start = self.pos;
        let base = self.atom()?;
        self.skip_space();
        if self.peek() != Some('^') {
            return Ok(base);
        }
        self.pos += 1;
        self.skip_space();
        let exponent = self.exponent()?;
        base.pow(exponent).ok_or(UnitError {
            message: "unit exponent too large".into(),
            range: (start, self.pos),
        })
    }

    fn exponent(&mut self) -> Result<Rational, UnitError> {
        if self.peek() == Some('(') {
            self.pos += 1;
            self.skip_space();
            let num_start = self.pos;
            let num = self.integer()?;
            let mut value = Rational::integer(num).ok_or(UnitError {
                message: "unit exponent too large".into(),
                range: (num_start, self.pos),
            })?;
            self.skip_space();
            if self.peek() == Some('/') {
                self.pos += 1;
                self.skip_space();
                let den_start = self.pos;
                let den = self.integer()?;
                value = Rational::new(num, den).ok_or(UnitError {
                    message: "zero denominator in a unit exponent".into(),
                    range: (den_start, self.pos),
                })?;
                self.skip_space();
            }
            if self.peek() != Some(')') {
                return Err(self.error_here("expected `)` to close the unit exponent".into()));
            }
            self.pos += 1;
            Ok(value)
        } else {
            let start = self.pos;
            let n = self.integer()?;
            Rational::integer(n).ok_or(UnitError {
                message: "unit exponent too large".into(),
                range: (start, self.pos),
            })
        }
    }

    fn integer(&mut self) -> Result<i64, UnitError> {
        let start = self.pos;
        let negative = matches!(self.peek(), Some('-' | '−'));
        if negative {
            self.pos += self.peek().map_or(1, char::len_utf8);
        }
        let digits_start = self.pos;
        while self.peek().is_some_and(|c| c.is_ascii_digit()) {
            self.pos += 1;
        }
        let digits = &self.text[digits_start..self.pos];
        if digits.is_empty() {
            return Err(self.error_here("expected an integer exponent".into()));
        }
        let value: i64 = digits.parse().map_err(|_| UnitError {
            message: "unit exponent too large".into(),
            range: (start, self.pos),
        })?;
        Ok(if negative { -value } else { value })
    }

    fn atom(&mut self) -> Result<Unit, UnitError> {
        self.skip_space();
        match self.peek() {
            Some('(') => {
                if self.depth >= MAX_UNIT_DEPTH {
                    return Err(self.error_here("unit nested too deeply".into()));
                }
                self.pos += 1;
                self.depth += 1;
                let unit = self.product();
                self.depth -= 1;
                let unit = unit?;
                self.skip_space();
                if self.peek() != Some(')') {
                    return Err(self.error_here("expected `)` in a unit".into()));
                }
                self.pos += 1;
                Ok(unit)
            }
            Some('1') => {
                self.pos += 1;
                if self.peek().is_some_and(|c| c.is_ascii_digit() || c == '.') {
                    return Err(self.error_here(
                        "numbers other than `1` cannot appear in a unit: write the scale in the value"
                            .into(),
                    ));
                }
                Ok(Unit::ONE)
            }
            Some(c) if c.is_alphabetic() => {
                let start = self.pos;
                while self.peek().is_some_and(|c| c.is_alphanumeric() || c == '_') {
                    self.pos += self.peek().map_or(1, char::len_utf8);
                }
                let name = &self.text[start..self.pos];
                Unit::symbol(name).ok_or_else(|| UnitError {
                    message: format!("unknown unit `{name}`"),
                    range: (start, self.pos),
                })
            }
            Some(c) if c.is_ascii_digit() => Err(self.error_here(
                "numbers other than `1` cannot appear in a unit: write the scale in the value"
                    .into(),
            )),
            // A hidden character is named by its code point, never copied into the message.
            Some(c) => Err(self.error_here(format!(
                "expected a unit symbol, found {}",
                crate::syntax::describe_char(c)
            ))),
            None => Err(self.error_here("expected a unit symbol".into())),
        }
    }
}

impl fmt::Display for Unit {
    /// Prints a preferred named unit when the dimension is exactly one (`J`, `N`, `V`, `W`, `H`,
    /// `Wb`, `Pa`, `Ω`, `C`, `F`), `1` when dimensionless, and otherwise the ASCII notation of
    /// the source language over the base symbols, e.g. `kg*m^2/s`, `1/s`, `kg/(m*s^2)`,
    /// `m^(1/2)`: what is printed can be pasted into a `[...]`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_dimensionless() {
            return write!(f, "1");
        }
        for name in PREFERRED {
            if Unit::symbol(name).as_ref() == Some(self) {
                return write!(f, "{name}");
            }
        }
        let factor = |symbol: &str, e: Rational| {
            if e == Rational::ONE {
                symbol.to_string()
            } else if e.den() == 1 {
                format!("{symbol}^{e}")
            } else {
                format!("{symbol}^({e})")
            }
        };
        let numerator: Vec<String> = BASE
            .iter()
            .zip(self.exps)
            .filter(|(_, e)| e.num() > 0)
            .map(|(s, e)| factor(s, e))
            .collect();
        let denominator: Vec<String> = BASE
            .iter()
            .zip(self.exps)
            .filter(|(_, e)| e.num() < 0)
            .map(|(s, e)| factor(s, -e))
            .collect();
        let top = if numerator.is_empty() {
            "1".to_string()
        } else {
            numerator.join("*")
        };
        match denominator.len() {
            0 => write!(f, "{top}"),
            1 => write!(f, "{top}/{}", denominator[0]),
            _ => write!(f, "{top}/({})", denominator.join("*")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn u(text: &str) -> Unit {
        Unit::parse(text).expect("valid unit")
    }

    #[test]
    fn named_units_reduce_to_the_base() {
        assert_eq!(u("J"), u("kg*m^2/s^2"));
        assert_eq!(u("N*m"), u("J"));
        assert_eq!(u("W"), u("J/s"));
        assert_eq!(u("V"), u("W/A"));
        assert_eq!(u("Ohm"), u("V/A"));
        assert_eq!(u("Ω"), u("Ohm"));
        assert_eq!(u("C"), u("A*s"));
        assert_eq!(u("F"), u("C/V"));
        assert_eq!(u("H"), u("Wb/A"));
        assert_eq!(u("Wb"), u("V*s"));
        assert_eq!(u("T"), u("Wb/m^2"));
        assert_eq!(u("Pa"), u("N/m^2"));
        assert_eq!(u("Hz"), u("1/s"));
        assert_eq!(u("rad"), Unit::ONE);
        assert_eq!(u("1"), Unit::ONE);
        assert_eq!(u("N*m*s/rad"), u("kg*m^2/s"));
        assert_eq!(u("kg/m^3"), u("kg*m^-3"));
        assert_eq!(u("kg / (m * s^2)"), u("Pa"));
        assert_eq!(u("kg·m*s"), u("kg*m*s"));
        assert_eq!(
            Unit::parse("kg·m²").expect_err("no superscripts").message,
            "unknown unit `m²`"
        );
    }

    #[test]
    fn prints_named_units_and_ascii_products() {
        let cases = [
            ("kg*m^2/s^2", "J"),
            ("kg*m/s^2", "N"),
            ("V*A", "W"),
            ("N*m*s/rad", "kg*m^2/s"),
            ("kg*m^2", "kg*m^2"),
            ("kg/m^3", "kg/m^3"),
            ("1/s", "1/s"),
            ("Hz", "1/s"),
            ("rad/s", "1/s"),
            ("m/s^2", "m/s^2"),
            ("Pa/m", "kg/(m^2*s^2)"),
            ("V/A", "Ω"),
            ("A*s", "C"),
            ("Wb", "Wb"),
            ("1", "1"),
            ("m^(1/2)", "m^(1/2)"),
            ("m^-1", "1/m"),
        ];
        for (text, printed) in cases {
            assert_eq!(u(text).to_string(), printed, "printing `{text}`");
            // What is printed parses back to the same unit.
            assert_eq!(u(printed), u(text), "round trip of `{text}`");
        }
    }

    #[test]
    fn square_roots_halve_exponents() {
        let m2 = u("m^2/s");
        let root = m2
            .pow(Rational::new(1, 2).expect("nonzero"))
            .expect("small");
        assert_eq!(root.to_string(), "m/s^(1/2)");
        assert_eq!(root.mul(&root), m2);
    }

    #[test]
    fn reports_bad_units_with_ranges() {
        let e = Unit::parse("kg*mm").expect_err("mm is not a unit");
        assert_eq!(e.message, "unknown unit `mm`");
        assert_eq!(e.range, (3, 5));
        let e = Unit::parse("1000*m").expect_err("scale");
        assert!(
            e.message.starts_with("numbers other than `1`"),
            "{}",
            e.message
        );
        assert_eq!(Unit::parse("").expect_err("empty").message, "empty unit");
        assert_eq!(
            Unit::parse("m^").expect_err("no exponent").message,
            "expected an integer exponent"
        );
        assert_eq!(
            Unit::parse("m)").expect_err("rest").message,
            "unexpected `)` in a unit"
        );
    }

    #[test]
    fn deep_parentheses_are_an_error_not_a_crash() {
        let deep = format!("{}kg{}", "(".repeat(10_000), ")".repeat(10_000));
        let e = Unit::parse(&deep).expect_err("too deep");
        assert_eq!(e.message, "unit nested too deeply");
        assert_eq!(e.range, (32, 33));
        let fine = format!("{}kg{}", "(".repeat(32), ")".repeat(32));
        assert_eq!(Unit::parse(&fine), Ok(u("kg")));
    }
}
