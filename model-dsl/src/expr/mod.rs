//! The symbolic expression engine: a hash-consed pool of expressions with canonicalising
//! constructors, structural differentiation, substitution, polynomial expansion, evaluation and
//! printing.
//!
//! This module owns [`ExprPool`] and everything that reads or builds its nodes.
//! It must not know about the model language's AST, units, fields or mechanics: symbols are
//! plain [`SymId`]s with a display name, and what a symbol stands for (a parameter, a
//! coordinate, its velocity, time) is the business of the modules that create them.
//!
//! # The pool and its invariants
//!
//! Every expression is an [`ExprId`] into one [`ExprPool`], a value owned by the caller (there is
//! no global interner, so two models can be compiled in one process and tests cannot see each
//! other's expressions).
//! Nodes are hash-consed: interning a node equal to an existing one returns the existing id, so
//! *structural equality is id equality* and common subexpressions are shared.
//! Children are always interned before their parents, so a child's id is smaller than its
//! parent's (checked with `debug_assert!` on insertion); ascending id order is therefore a
//! valid children-before-parents order, which [`ExprPool::postorder`] and the passes use.
//!
//! # Canonical form
//!
//! Nodes are only built through the canonicalising constructors ([`ExprPool::sum`],
//! [`ExprPool::product`], [`ExprPool::pow`], [`ExprPool::call`] and the shorthands), which
//! maintain the following form; rebuilding a canonical node from its children returns the same
//! id ([`ExprPool::rebuild`] checks this).
//!
//! - **Numbers** are exact [`Rational`]s or, for values not known exactly (quadrature results),
//!   [`FloatBits`].
//!   A float equal to an integer of magnitude at most 2⁵³ is stored as that integer, so a Float
//!   node never holds an integer that a Rational could hold exactly.
//!   Rational arithmetic that overflows `i64` falls back to floats.
//!   `π` is a symbolic constant ([`Node::Pi`]), never folded into a number, so that equations
//!   print as `2*pi/3`.
//! - **Add**: nested sums (and numbers times sums, see Mul) are flattened; all numbers are folded into one constant term (exactly
//!   for rationals, in float arithmetic as soon as a float takes part); like terms are collected,
//!   a term being a numeric coefficient times a *rest* (`c·X + d·X = (c + d)·X`); zero terms
//!   vanish; one remaining term is returned as itself.
//!   Terms are sorted by the id of their rest, terms free of symbols (like `2*pi/3`) after the
//!   others, and the numeric constant last; the order is deterministic for a deterministic
//!   construction sequence and never depends on hash-map iteration.
//! - **Mul**: nested products are flattened; numbers are folded into one coefficient, placed
//!   first and omitted when it is one; a zero coefficient gives 0; powers of the same base are
//!   collected (`X^a·X^b = X^(a + b)`, the exponents added with [`ExprPool::add`]); factors are
//!   sorted by the id of their base, `π` first; one remaining factor is returned as itself.
//!   Products are *not* distributed over sums (that is [`ExprPool::expand`]'s job), so
//!   `-(x + 1)` and `2·(x + y)` are products; but as a *term of a sum*, a number times a sum is
//!   flattened like a sum (`y - (x + 1) = y - x - 1`), so that `(x + 1) - (1 + x)` cancels to 0.
//!   (Distributing in `product` instead would make it non-associative:
//!   `(2·(x + 1))·y^(-1)` and `2·((x + 1)·y^(-1))` would differ.)
//!   A sum as a factor is *primitive*: its content — the gcd of its terms' rational
//!   coefficients over the lcm of their denominators, with the sign of its first term — moves
//!   into the coefficient, as for a primitive polynomial in computer algebra, so that
//!   `k·(2x − 2x₀)/2 = k·(x − x₀)`, `−k·(−x − y) = k·(x + y)` and `k·(x − y) + k·(y − x) = 0`;
//!   with a float coefficient in the sum only the sign moves.
//! - **Pow**: `x^0 = 1` (also for `x = 0`), `x^1 = x`, `0^c = 0` for a positive number `c`,
//!   `1^y = 1`; a number to a numeric power is folded when the result is exact (rational base,
//!   integer exponent, or an exact root such as `4^(1/2) = 2`) or when a float takes part;
//!   `(x^a)^n = x^(a·n)` only for an integer `n` (`(x^2)^(1/2)` is `|x|`, not `x`);
//!   `(a·b)^n = a^n·b^n` for an integer `n`, so that quotients such as `x/(2*y)` become
//!   one flat product `1/2·x·y^(-1)` and cancel (`x/x = 1`); likewise a sum to an integer
//!   power is `c^n·S^n` with `S` primitive (`(2x + 2y)^(-1) = 1/2·(x + y)^(-1)`).
//! - **Call**: folded only at exact special values (`sin(0) = 0`, `cos(0) = 1`, `tan(0) = 0`,
//!   `tanh(0) = 0`, `exp(0) = 1`, `ln(1) = 0`, `atan(0) = asin(0) = sinh(0) = 0`,
//!   `acos(1) = 0`, `cosh(0) = 1`, `atan2(0, c) = 0` for a positive rational `c`), for `abs`,
//!   `sign`, `step`, `min`, `max` of numbers, `min(a, a) = max(a, a) = a`, and to a float for
//!   any function of numeric arguments, one of them a float, with a finite result.
//!   Arguments are never rewritten: `cos(theta - 2*pi/3)` stays as written, and an inverse
//!   function does not cancel its function (`asin(sin(x))` is `x` only for |x| ≤ π/2,
//!   `atan2(sin(x), cos(x))` only for |x| < π).
//! - `neg(a) = (-1)·a`, `sub(a, b) = a + (-1)·b`, `div(a, b) = a·b^(-1)`.
//!
//! # What the canonical form assumes
//!
//! Values are `f64` reals with the meaning of [`ExprPool::eval`]: `x^y` is `powi` for an
//! integer `y` and `powf` otherwise, so a negative number to a non-integer power is NaN (also
//! `(-8)^(1/3)`: there is no real odd root), `0^0 = 1` and `0^(-1)` is infinite.
//! Every rewrite of the constructors is an identity *wherever the expression as written is
//! defined* (evaluates to a finite number): it never changes a defined value, beyond the
//! rounding of floats. Some extend the domain, giving a value where the expression as written
//! is NaN or infinite:
//!
//! - like terms cancel and a zero coefficient absorbs its factors: `x - x = 0`,
//!   `ln(x) - ln(x) = 0` and `0·ln(x) = 0`, also for `x ≤ 0`;
//! - powers of one base merge, `X^a·X^b = X^(a + b)`: `x/x = 1`, also at 0;
//!   `sqrt(x)·sqrt(x) = x` and `sqrt(x)/sqrt(x) = 1`, also for `x < 0`;
//! - an integer power of a power multiplies the exponents, `(X^a)^n = X^(a·n)`:
//!   `sqrt(x)^2 = x`, also for `x < 0`.
//!
//! So an expression is treated as if it were defined wherever its canonical form is; nothing
//! checks that a value stays inside the domain of what was written.
//! The rewrites that would change a defined value are not made: `(X^a)^b = X^(a·b)` and
//! `(X·Y)^b = X^b·Y^b` for a non-integer `b` (`(x^2)^(1/2)` is `|x|`, `sqrt(x*y)` is defined
//! for `x, y < 0`), the content of a sum leaves integer powers only, and calls are never
//! rewritten (see **Call**: an inverse does not cancel its function, `ln(x^2)` is not
//! `2·ln(x)`). [`ExprPool::diff`] states what its rules assume where a derivative does not
//! exist. `model-dsl/src/expr/tests/soundness.rs` tests each of these statements, and by a
//! property test that the canonical form of random unguarded expressions has the value of
//! the expression as written wherever that is finite.
//!
//! # Example
//!
//! ```
//! use model_dsl::expr::ExprPool;
//!
//! let mut pool = ExprPool::new();
//! let theta = pool.new_symbol("theta");
//! let t = pool.sym(theta);
//! let two_thirds_pi = {
//!     let pi = pool.pi();
//!     let c = pool.rational(2, 3);
//!     pool.mul(c, pi)
//! };
//! let shifted = pool.sub(t, two_thirds_pi);
//! let e = pool.sin(shifted);
//! assert_eq!(pool.display(e).to_string(), "sin(theta - 2*pi/3)");
//! let d = pool.diff(e, theta);
//! assert_eq!(pool.display(d).to_string(), "cos(theta - 2*pi/3)");
//! assert!((pool.eval(d, &[0.0]) - (-0.5)).abs() < 1e-15);
//! ```
//!
//! Function semantics (in [`ExprPool::eval`], [`Tape`] and differentiation): `sign(x)` is
//! `-1`, `0` or `1`; `step(x)` is the Heaviside function with `step(0) = 0`; `min` and `max`
//! are binary; `atan2(y, x)` is `f64::atan2` (the angle of the point (x, y), with
//! `atan2(0, 0) = 0`); `asin` and `acos` are NaN outside [−1, 1].

mod calculus;
mod canon;
mod eval;
mod number;
mod poly;
mod pool;
mod print;
#[cfg(test)]
mod tests;
mod tidy;
mod wrap;

use std::fmt;

pub use calculus::Tangent;
pub use eval::Tape;
pub use number::{FloatBits, Rational};
pub use poly::{ExpansionError, LazyTerm, NotPolynomial};
pub use pool::ExprPool;
pub use tidy::MAX_EXPANDED_TERMS;
pub use wrap::{rendered_width, wrap_latex, wrap_text};

/// An expression: an index into an [`ExprPool`].
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ExprId(u32);

impl ExprId {
    /// The position of the node in its pool.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

impl fmt::Debug for ExprId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "e{}", self.0)
    }
}

/// A symbol (a parameter, a coordinate, a velocity, time ...): an index into the pool's symbol
/// table.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct SymId(u32);

impl SymId {
    /// The position of the symbol in its pool's symbol table; values passed to
    /// [`ExprPool::eval`] and [`Tape::eval`] are indexed by it.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

impl fmt::Debug for SymId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "s{}", self.0)
    }
}

/// The elementary functions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Func {
    Sin,
    Cos,
    Tan,
    Tanh,
    Exp,
    Ln,
    Abs,
    /// `-1`, `0` or `1`.
    Sign,
    /// Heaviside: `1` if the argument is positive, else `0`.
    Step,
    /// Binary minimum.
    Min,
    /// Binary maximum.
    Max,
    /// The inverse tangent, in (−π/2, π/2).
    Atan,
    /// `atan2(y, x)`: the angle of the point (x, y), in (−π, π] (`f64::atan2`).
    Atan2,
    /// The inverse sine, in [−π/2, π/2]; NaN outside [−1, 1].
    Asin,
    /// The inverse cosine, in [0, π]; NaN outside [−1, 1].
    Acos,
    Sinh,
    Cosh,
}

impl Func {
    /// The function's name in the model language.
    pub fn name(self) -> &'static str {
        match self {
            Func::Sin => "sin",
            Func::Cos => "cos",
            Func::Tan => "tan",
            Func::Tanh => "tanh",
            Func::Exp => "exp",
            Func::Ln => "ln",
            Func::Abs => "abs",
            Func::Sign => "sign",
            Func::Step => "step",
            Func::Min => "min",
            Func::Max => "max",
            Func::Atan => "atan",
            Func::Atan2 => "atan2",
            Func::Asin => "asin",
            Func::Acos => "acos",
            Func::Sinh => "sinh",
            Func::Cosh => "cosh",
        }
    }

    /// The function of that name, if any.
    pub fn from_name(name: &str) -> Option<Func> {
        Func::ALL.into_iter().find(|f| f.name() == name)
    }

    /// Every function, in declaration order.
    pub const ALL: [Func; 17] = [
        Func::Sin,
        Func::Cos,
        Func::Tan,
        Func::Tanh,
        Func::Exp,
        Func::Ln,
        Func::Abs,
        Func::Sign,
        Func::Step,
        Func::Min,
        Func::Max,
        Func::Atan,
        Func::Atan2,
        Func::Asin,
        Func::Acos,
        Func::Sinh,
        Func::Cosh,
    ];

    /// The number of arguments.
    pub fn arity(self) -> usize {
        match self {
            Func::Min | Func::Max | Func::Atan2 => 2,
            _ => 1,
        }
    }

    /// The function's value in `f64` arithmetic (`args.len() == self.arity()`).
    pub fn apply(self, args: &[f64]) -> f64 {
        let x = args[0];
        match self {
            Func::Sin => x.sin(),
            Func::Cos => x.cos(),
            Func::Tan => x.tan(),
            Func::Tanh => x.tanh(),
            Func::Exp => x.exp(),
            Func::Ln => x.ln(),
            Func::Abs => x.abs(),
            Func::Sign => sign(x),
            Func::Step => step(x),
            Func::Min => x.min(args[1]),
            Func::Max => x.max(args[1]),
            Func::Atan => x.atan(),
            Func::Atan2 => x.atan2(args[1]),
            Func::Asin => x.asin(),
            Func::Acos => x.acos(),
            Func::Sinh => x.sinh(),
            Func::Cosh => x.cosh(),
        }
    }
}

/// `-1`, `0` or `1` (NaN for NaN), unlike `f64::signum`, which gives `1` for `0`.
pub(crate) fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        x * 0.0
    }
}

/// Heaviside step with `step(0) = 0`.
pub(crate) fn step(x: f64) -> f64 {
    if x > 0.0 { 1.0 } else { 0.0 }
}

/// One node of the pool; see the module doc for the canonical form each variant satisfies.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Node {
    Rational(Rational),
    /// A finite `f64` not known exactly (from quadrature).
    Float(FloatBits),
    /// The constant π, kept symbolic.
    Pi,
    Sym(SymId),
    /// At least two terms, flattened, in canonical order.
    Add(Box<[ExprId]>),
    /// At least two factors, flattened, in canonical order, a numeric coefficient first.
    Mul(Box<[ExprId]>),
    /// Base and exponent.
    Pow(ExprId, ExprId),
    Call(Func, Box<[ExprId]>),
}

impl Node {
    /// The node's children, in order (for `Pow`: base, then exponent).
    pub fn children(&self) -> impl Iterator<Item = ExprId> + '_ {
        let (slice, pair): (&[ExprId], Option<[ExprId; 2]>) = match self {
            Node::Add(c) | Node::Mul(c) | Node::Call(_, c) => (c, None),
            Node::Pow(base, exponent) => (&[], Some([*base, *exponent])),
            Node::Rational(_) | Node::Float(_) | Node::Pi | Node::Sym(_) => (&[], None),
        };
        slice.iter().copied().chain(pair.into_iter().flatten())
    }
}
