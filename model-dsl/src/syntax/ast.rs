//! The source-faithful syntax tree: one node per written construct, a span on every node.
//!
//! Nothing here is resolved: names are strings, units are their written text, and
//! parentheses are kept ([`ExprKind::Paren`]) so that a printer can reproduce the source.
//! The tree knows nothing about units, scopes or the derivation.

use std::fmt;

use crate::diagnostics::Span;

/// A whole model file: its statements in source order.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    /// The statements, including [`StmtKind::Error`] placeholders for those that failed to parse.
    pub statements: Vec<Stmt>,
}

/// A name as written.
#[derive(Clone, Debug, PartialEq)]
pub struct Ident {
    /// The name (`π` is spelled `pi`).
    pub name: String,
    /// Where.
    pub span: Span,
}

/// A string literal (a description or a reason).
#[derive(Clone, Debug, PartialEq)]
pub struct StrLit {
    /// The text, escapes resolved.
    pub value: String,
    /// Where, including the quotes.
    pub span: Span,
}

/// A unit annotation `[...]`, kept as its text; `units` parses it.
#[derive(Clone, Debug, PartialEq)]
pub struct UnitAnn {
    /// The text between the brackets, as written.
    pub text: String,
    /// Where the text between the brackets is (the brackets excluded).
    pub span: Span,
}

/// `allow units "reason"`.
#[derive(Clone, Debug, PartialEq)]
pub struct AllowUnits {
    /// The reason.
    pub reason: StrLit,
    /// The whole clause.
    pub span: Span,
}

/// One statement.
#[derive(Clone, Debug, PartialEq)]
pub struct Stmt {
    /// What it says.
    pub kind: StmtKind,
    /// The whole statement.
    pub span: Span,
}

/// The energy-like statements.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum EnergyKind {
    /// `kinetic`, T.
    Kinetic,
    /// `potential`, V.
    Potential,
    /// `magnetic`, the magnetic co-energy W_m.
    Magnetic,
    /// `electric`, W_e.
    Electric,
    /// `dissipation`, the Rayleigh function F.
    Dissipation,
}

impl EnergyKind {
    /// The keyword.
    pub fn keyword(self) -> &'static str {
        match self {
            EnergyKind::Kinetic => "kinetic",
            EnergyKind::Potential => "potential",
            EnergyKind::Magnetic => "magnetic",
            EnergyKind::Electric => "electric",
            EnergyKind::Dissipation => "dissipation",
        }
    }
}

/// The statements of `docs/language.md`.
#[derive(Clone, Debug, PartialEq)]
pub enum StmtKind {
    /// `model NAME "description"`.
    Model {
        name: Ident,
        description: Option<StrLit>,
    },
    /// `param NAME = VALUE [UNIT] "description"`.
    Param {
        name: Ident,
        value: Expr,
        unit: Option<UnitAnn>,
        description: Option<StrLit>,
    },
    /// `let NAME [UNIT] = EXPR "description"`, or `input NAME [UNIT] = EXPR "description"`
    /// (`input` set to the keyword's span): a quantity whose value an analysis may perturb.
    Let {
        input: Option<Span>,
        name: Ident,
        unit: Option<UnitAnn>,
        expr: Expr,
        description: Option<StrLit>,
        allow: Option<AllowUnits>,
    },
    /// `coord NAME [UNIT] = INIT "description"`, or an indexed family
    /// `coord NAME[A .. B] [UNIT] = INIT "description"` (`range` is `[A .. B]`).
    Coord {
        name: Ident,
        range: Option<IndexRange>,
        unit: Option<UnitAnn>,
        init: Option<Expr>,
        description: Option<StrLit>,
    },
    /// `charge NAME [UNIT] = INIT "description"`, or an indexed family
    /// `charge NAME[A .. B] = INIT "description"`.
    Charge {
        name: Ident,
        range: Option<IndexRange>,
        unit: Option<UnitAnn>,
        init: Option<Expr>,
        description: Option<StrLit>,
    },
    /// `field NAME(VAR in A .. B) [UNIT] basis BASIS modes N "description"`.
    Field {
        name: Ident,
        var: Ident,
        lower: Expr,
        upper: Expr,
        unit: Option<UnitAnn>,
        /// `basis BASIS modes N`; `None` when the clause is missing.
        basis: Option<BasisClause>,
        description: Option<StrLit>,
    },
    /// `initial der(NAME) = EXPR`; `target` is the written `der(NAME)`.
    Initial { target: Expr, value: Expr },
    /// `when LHS < RHS: reinit TARGET = EXPR, ...` (or `>`): an event where the condition
    /// becomes true, with the states it resets.
    When {
        lhs: Expr,
        /// `>` (true), `<` (false).
        greater: bool,
        rhs: Expr,
        resets: Vec<Reinit>,
    },
    /// `kinetic = EXPR` and the other energy-like statements.
    Energy {
        kind: EnergyKind,
        keyword: Span,
        expr: Expr,
        allow: Option<AllowUnits>,
    },
    /// `force COORD = EXPR` (`force COORD[INDEX] = EXPR` for a member of a family).
    Force {
        coord: Ident,
        index: Option<Expr>,
        expr: Expr,
        allow: Option<AllowUnits>,
    },
    /// `voltage CHARGE = EXPR` (`voltage CHARGE[INDEX] = EXPR` for a member of a family).
    Voltage {
        charge: Ident,
        index: Option<Expr>,
        expr: Expr,
        allow: Option<AllowUnits>,
    },
    /// `state NAME [UNIT] = INIT "description"`.
    State {
        name: Ident,
        unit: Option<UnitAnn>,
        init: Option<Expr>,
        description: Option<StrLit>,
    },
    /// `algebraic NAME [UNIT] = GUESS "description"`.
    Algebraic {
        name: Ident,
        unit: Option<UnitAnn>,
        init: Option<Expr>,
        description: Option<StrLit>,
    },
    /// `equation [LABEL:] EXPR = EXPR`.
    Equation {
        label: Option<Ident>,
        lhs: Expr,
        rhs: Expr,
        allow: Option<AllowUnits>,
    },
    /// `output NAME = EXPR "description"`.
    Output {
        name: Ident,
        expr: Expr,
        description: Option<StrLit>,
        allow: Option<AllowUnits>,
    },
    /// `variants KEY = A .. B` (the key must be `modes`).
    Variants {
        key: Ident,
        lower: Expr,
        upper: Expr,
    },
    /// A statement that did not parse; `keyword` is its first word and `declares` the name it
    /// was about to declare, if the parser got that far (so that later uses of the name do not
    /// cascade into "unknown name" errors).
    Error {
        keyword: Option<Ident>,
        declares: Option<Ident>,
    },
}

/// The index range `[A .. B]` or `[VAR in A .. B]` of an indexed family of coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct IndexRange {
    /// The index variable that the initial value may use (`i` in `x[i in 1 .. N]`).
    pub var: Option<Ident>,
    /// The first index.
    pub lower: Expr,
    /// The last index (inclusive).
    pub upper: Expr,
    /// The whole range, brackets included.
    pub span: Span,
}

/// `basis BASIS modes N`.
#[derive(Clone, Debug, PartialEq)]
pub struct BasisClause {
    /// The basis name (`cantilever`, `polynomial`).
    pub basis: Ident,
    /// The number of modes, as written.
    pub modes: Expr,
    /// `quasi_static above K`: the mode number above which the modes carry no inertia.
    pub quasi_static_above: Option<Expr>,
    /// The whole clause.
    pub span: Span,
}

/// An expression.
#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    /// What it is.
    pub kind: ExprKind,
    /// Where.
    pub span: Span,
}

/// The binary operators.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BinOp {
    /// `+`.
    Add,
    /// `-`.
    Sub,
    /// `*`.
    Mul,
    /// `/`.
    Div,
    /// `^`.
    Pow,
}

impl BinOp {
    /// The operation on two numbers (`^` as `powf`).
    pub fn apply(self, a: f64, b: f64) -> f64 {
        match self {
            BinOp::Add => a + b,
            BinOp::Sub => a - b,
            BinOp::Mul => a * b,
            BinOp::Div => a / b,
            BinOp::Pow => a.powf(b),
        }
    }
}

impl BinOp {
    /// The ASCII symbol.
    pub fn symbol(self) -> &'static str {
        match self {
            BinOp::Add => "+",
            BinOp::Sub => "-",
            BinOp::Mul => "*",
            BinOp::Div => "/",
            BinOp::Pow => "^",
        }
    }
}

/// The expression forms.
#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    /// A number literal as written (`0.4`, `25.24e9`).
    Number(String),
    /// A name (including `t`, `pi`).
    Name(String),
    /// `-E`.
    Neg(Box<Expr>),
    /// `A op B`.
    Binary(BinOp, Box<Expr>, Box<Expr>),
    /// `(E)`, kept to be faithful to the source.
    Paren(Box<Expr>),
    /// `F(ARGS)`: a function call, `der(E)`, `dx(E, n)`, or a field at a point (`w(L)`,
    /// `der(w)(L)`).
    Call { func: Box<Expr>, args: Vec<Expr> },
    /// `integral(E, X)` or `integral(E, X = A .. B)`.
    Integral {
        integrand: Box<Expr>,
        var: Ident,
        bounds: Option<(Box<Expr>, Box<Expr>)>,
    },
    /// `NAME[INDEX]`: a member of an indexed family of coordinates.
    Index { name: Ident, index: Box<Expr> },
    /// `sum(VAR in A .. B, E)`: E summed over the whole numbers A ≤ VAR ≤ B (0 when B < A).
    Sum {
        var: Ident,
        lower: Box<Expr>,
        upper: Box<Expr>,
        body: Box<Expr>,
    },
}

impl Expr {
    /// The expression without surrounding parentheses.
    pub fn strip_parens(&self) -> &Expr {
        match &self.kind {
            ExprKind::Paren(inner) => inner.strip_parens(),
            _ => self,
        }
    }
}

/// Prints an expression in the source language with the parentheses that were written; the
/// output parses back to an equal tree (spans aside).
impl fmt::Display for Expr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.kind {
            ExprKind::Number(text) => write!(f, "{text}"),
            ExprKind::Name(name) => write!(f, "{name}"),
            ExprKind::Neg(inner) => write!(f, "-{inner}"),
            ExprKind::Binary(op, lhs, rhs) => {
                if *op == BinOp::Pow {
                    write!(f, "{lhs}^{rhs}")
                } else {
                    write!(f, "{lhs} {} {rhs}", op.symbol())
                }
            }
            ExprKind::Paren(inner) => write!(f, "({inner})"),
            ExprKind::Call { func, args } => {
                write!(f, "{func}(")?;
                for (i, arg) in args.iter().enumerate() {
                    if i > 0 {
                        write!(f, ", ")?;
                    }
                    write!(f, "{arg}")?;
                }
                write!(f, ")")
            }
            ExprKind::Integral {
                integrand,
                var,
                bounds,
            } => match bounds {
                Some((a, b)) => write!(f, "integral({integrand}, {} = {a} .. {b})", var.name),
                None => write!(f, "integral({integrand}, {})", var.name),
            },
            ExprKind::Index { name, index } => write!(f, "{}[{index}]", name.name),
            ExprKind::Sum {
                var,
                lower,
                upper,
                body,
            } => write!(f, "sum({} in {lower} .. {upper}, {body})", var.name),
        }
    }
}

/// `reinit TARGET = VALUE` in a `when` statement; `target` is as written (`x`, `der(x)`).
#[derive(Clone, Debug, PartialEq)]
pub struct Reinit {
    pub target: Expr,
    pub value: Expr,
}
