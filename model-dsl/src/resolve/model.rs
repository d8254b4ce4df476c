//! The resolved model: the output type of `resolve`, input of the derivation.

use crate::diagnostics::Span;
use crate::units::Unit;

pub use crate::syntax::ast::{BinOp, EnergyKind};

/// An index into [`ResolvedModel::coords`].
pub type CoordId = usize;

/// A checked model: every name resolved to an index, every expression's unit inferred.
///
/// Invariants: every index in an [`RExpr`] is valid for its list; a [`LetDecl`] only refers to
/// earlier lets; [`RExprKind::Field`] and [`RExprKind::SpaceVar`] occur only inside an
/// [`RExprKind::Integral`] over that field or in the first operand of an [`RExprKind::At`];
/// integrands are polynomial in the field terms and the space variable.
#[derive(Clone, Debug, PartialEq)]
pub struct ResolvedModel {
    pub name: String,
    pub description: Option<String>,
    pub name_span: Span,
    pub params: Vec<ParamDecl>,
    /// In dependency order: a let only refers to earlier lets.
    pub lets: Vec<LetDecl>,
    /// The `input` declarations, in source order, as indices into `lets`: an input is a let
    /// whose value u₀(t, p) an analysis may perturb (u = u₀ + δu).
    pub inputs: Vec<usize>,
    pub coords: Vec<CoordDecl>,
    pub fields: Vec<FieldDecl>,
    pub states: Vec<ExtraDecl>,
    pub algebraics: Vec<ExtraDecl>,
    pub equations: Vec<EquationDecl>,
    pub energies: Vec<EnergyTerm>,
    pub forces: Vec<Generalised>,
    pub voltages: Vec<Generalised>,
    pub outputs: Vec<OutputDecl>,
    /// `when` events, in source order.
    pub events: Vec<WhenDecl>,
    /// `variants modes = A .. B`, inclusive.
    pub variants: Option<(usize, usize)>,
    /// The span of the `variants` statement.
    pub variants_span: Option<Span>,
}

/// `param NAME = VALUE [UNIT] "description"`.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamDecl {
    pub name: String,
    /// The default value, in SI.
    pub value: f64,
    pub unit: Unit,
    /// The unit as written between the brackets (`Hz`, `rad/s`), when one was: the language
    /// has no prefixes, so it names the same SI unit as `unit`, in the author's words.
    pub unit_text: Option<String>,
    pub description: Option<String>,
    /// The whole statement.
    pub span: Span,
}

/// `let NAME = EXPR`.
#[derive(Clone, Debug, PartialEq)]
pub struct LetDecl {
    pub name: String,
    pub expr: RExpr,
    /// The declared unit if one was written, else the inferred one.
    pub unit: Unit,
    pub description: Option<String>,
    pub allow_units: Option<String>,
    pub span: Span,
}

/// Mechanical coordinate or electrical charge.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum CoordKind {
    /// `coord`: Q_r from `force`.
    Mechanical,
    /// `charge`: unit C, u from `voltage`.
    Charge,
}

/// `coord` or `charge`.
#[derive(Clone, Debug, PartialEq)]
pub struct CoordDecl {
    pub name: String,
    pub kind: CoordKind,
    pub unit: Unit,
    /// The initial value (0 when not written), a constant expression.
    pub init: RExpr,
    /// The initial rate from `initial der(NAME) = ...` (0 when not written).
    pub init_rate: RExpr,
    pub description: Option<String>,
    pub span: Span,
}

/// The basis of a field's assumed-mode expansion: the `fields` module's, one type for both
/// phases.
pub use crate::fields::Basis;

/// `field NAME(VAR in LOWER .. UPPER) [UNIT] basis BASIS modes N`.
#[derive(Clone, Debug, PartialEq)]
pub struct FieldDecl {
    pub name: String,
    /// The spatial variable's name, e.g. `x`.
    pub var: String,
    /// A constant expression (numbers, `pi` and parameters).
    pub lower: RExpr,
    /// A constant expression (numbers, `pi` and parameters).
    pub upper: RExpr,
    /// The unit of the field's value.
    pub unit: Unit,
    /// The unit of the spatial variable (that of the bounds).
    pub var_unit: Unit,
    pub basis: Basis,
    pub modes: usize,
    /// `quasi_static above K`: the modes above mode K carry no inertia
    /// (`DeriveOptions::quasi_static_above`).
    pub quasi_static_above: Option<usize>,
    pub description: Option<String>,
    pub span: Span,
}

/// `state` or `algebraic`.
#[derive(Clone, Debug, PartialEq)]
pub struct ExtraDecl {
    pub name: String,
    pub unit: Unit,
    /// The initial value (state) or initial guess (algebraic); 0 when not written.
    pub init: RExpr,
    pub description: Option<String>,
    pub span: Span,
}

/// `equation [LABEL:] LHS = RHS`.
#[derive(Clone, Debug, PartialEq)]
pub struct EquationDecl {
    pub label: Option<String>,
    pub lhs: RExpr,
    pub rhs: RExpr,
    pub allow_units: Option<String>,
    pub span: Span,
}

/// One energy-like statement; repeats of a kind add up.
#[derive(Clone, Debug, PartialEq)]
pub struct EnergyTerm {
    pub kind: EnergyKind,
    pub expr: RExpr,
    pub allow_units: Option<String>,
    pub span: Span,
}

/// `force COORD = EXPR` or `voltage CHARGE = EXPR`.
#[derive(Clone, Debug, PartialEq)]
pub struct Generalised {
    pub coord: CoordId,
    pub expr: RExpr,
    /// The reason of `allow units "..."`, when the unit check was waived.
    pub allow_units: Option<String>,
    pub span: Span,
}

/// `output NAME = EXPR`.
#[derive(Clone, Debug, PartialEq)]
pub struct OutputDecl {
    pub name: String,
    pub expr: RExpr,
    pub unit: Unit,
    pub description: Option<String>,
    pub span: Span,
}

/// A resolved expression; every node carries its source span and inferred unit.
#[derive(Clone, Debug, PartialEq)]
pub struct RExpr {
    pub kind: RExprKind,
    pub span: Span,
    pub unit: Unit,
}

/// The built-in functions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Builtin {
    Sqrt,
    Exp,
    Ln,
    Sin,
    Cos,
    Tan,
    Tanh,
    Abs,
    Min,
    Max,
    /// `smooth_sign(x, w)` = tanh(x/w).
    SmoothSign,
    /// `sign(x)`: −1, 0 or 1 (what the derivative of `abs` prints as).
    Sign,
    /// `step(x)`: 1 for x > 0, else 0 (what the derivatives of `min` and `max` print as).
    Step,
    Atan,
    /// `atan2(y, x)`: the angle of the point (x, y), y and x in one unit.
    Atan2,
    Asin,
    Acos,
    Sinh,
    Cosh,
}

impl Builtin {
    /// The function's name in the language.
    pub fn name(self) -> &'static str {
        match self {
            Builtin::Sqrt => "sqrt",
            Builtin::Exp => "exp",
            Builtin::Ln => "ln",
            Builtin::Sin => "sin",
            Builtin::Cos => "cos",
            Builtin::Tan => "tan",
            Builtin::Tanh => "tanh",
            Builtin::Abs => "abs",
            Builtin::Min => "min",
            Builtin::Max => "max",
            Builtin::SmoothSign => "smooth_sign",
            Builtin::Sign => "sign",
            Builtin::Step => "step",
            Builtin::Atan => "atan",
            Builtin::Atan2 => "atan2",
            Builtin::Asin => "asin",
            Builtin::Acos => "acos",
            Builtin::Sinh => "sinh",
            Builtin::Cosh => "cosh",
        }
    }

    /// All of them.
    pub const ALL: [Builtin; 19] = [
        Builtin::Sqrt,
        Builtin::Exp,
        Builtin::Ln,
        Builtin::Sin,
        Builtin::Cos,
        Builtin::Tan,
        Builtin::Tanh,
        Builtin::Abs,
        Builtin::Min,
        Builtin::Max,
        Builtin::SmoothSign,
        Builtin::Sign,
        Builtin::Step,
        Builtin::Atan,
        Builtin::Atan2,
        Builtin::Asin,
        Builtin::Acos,
        Builtin::Sinh,
        Builtin::Cosh,
    ];

    /// The function called `name`.
    pub fn from_name(name: &str) -> Option<Builtin> {
        Builtin::ALL.into_iter().find(|b| b.name() == name)
    }

    /// The number of arguments.
    pub fn arity(self) -> usize {
        match self {
            Builtin::Min | Builtin::Max | Builtin::SmoothSign | Builtin::Atan2 => 2,
            _ => 1,
        }
    }
}

/// The resolved expression forms.
#[derive(Clone, Debug, PartialEq)]
pub enum RExprKind {
    /// A literal: its value and its text as written (for exact rational conversion).
    Num(f64, String),
    Pi,
    Time,
    Param(usize),
    Let(usize),
    Coord(usize),
    State(usize),
    Algebraic(usize),
    /// The field at the current x (inside an integral or at a point).
    Field(usize),
    /// The field's spatial variable (inside an integral over that field).
    SpaceVar(usize),
    /// The total time derivative.
    Der(Box<RExpr>),
    /// ∂ⁿ/∂xⁿ of a field term.
    Dx(Box<RExpr>, u32),
    /// A field term evaluated at the point x = second operand (a constant).
    At(Box<RExpr>, Box<RExpr>),
    /// ∫ over the field's domain.
    Integral(Box<RExpr>, usize),
    Neg(Box<RExpr>),
    Binary(BinOp, Box<RExpr>, Box<RExpr>),
    Call(Builtin, Vec<RExpr>),
}

impl RExpr {
    /// The direct children, in order.
    pub fn children(&self) -> Vec<&RExpr> {
        match &self.kind {
            RExprKind::Num(..)
            | RExprKind::Pi
            | RExprKind::Time
            | RExprKind::Param(_)
            | RExprKind::Let(_)
            | RExprKind::Coord(_)
            | RExprKind::State(_)
            | RExprKind::Algebraic(_)
            | RExprKind::Field(_)
            | RExprKind::SpaceVar(_) => Vec::new(),
            RExprKind::Der(e)
            | RExprKind::Dx(e, _)
            | RExprKind::Integral(e, _)
            | RExprKind::Neg(e) => {
                vec![e]
            }
            RExprKind::At(a, b) | RExprKind::Binary(_, a, b) => vec![a, b],
            RExprKind::Call(_, args) => args.iter().collect(),
        }
    }

    pub(crate) fn children_mut(&mut self) -> Vec<&mut RExpr> {
        match &mut self.kind {
            RExprKind::Num(..)
            | RExprKind::Pi
            | RExprKind::Time
            | RExprKind::Param(_)
            | RExprKind::Let(_)
            | RExprKind::Coord(_)
            | RExprKind::State(_)
            | RExprKind::Algebraic(_)
            | RExprKind::Field(_)
            | RExprKind::SpaceVar(_) => Vec::new(),
            RExprKind::Der(e)
            | RExprKind::Dx(e, _)
            | RExprKind::Integral(e, _)
            | RExprKind::Neg(e) => {
                vec![e]
            }
            RExprKind::At(a, b) | RExprKind::Binary(_, a, b) => vec![a, b],
            RExprKind::Call(_, args) => args.iter_mut().collect(),
        }
    }

    /// Whether this is the literal zero (possibly negated), which takes any unit.
    pub fn is_zero_literal(&self) -> bool {
        match &self.kind {
            RExprKind::Num(value, _) => *value == 0.0,
            RExprKind::Neg(inner) => inner.is_zero_literal(),
            _ => false,
        }
    }
}

/// `when LHS < RHS: reinit TARGET = VALUE, ...` (or `>`): an event at the instant the
/// condition becomes true.
#[derive(Clone, Debug, PartialEq)]
pub struct WhenDecl {
    pub lhs: RExpr,
    pub rhs: RExpr,
    /// `>` (true) or `<` (false).
    pub greater: bool,
    pub resets: Vec<ResetDecl>,
    pub span: Span,
}

/// One `reinit TARGET = VALUE` of a `when`.
#[derive(Clone, Debug, PartialEq)]
pub struct ResetDecl {
    pub target: ResetTarget,
    /// The new value, evaluated with the states just before the event.
    pub value: RExpr,
    pub span: Span,
}

/// What a `reinit` sets.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ResetTarget {
    /// A coordinate or charge itself (`model.coords[i]`).
    Coord(usize),
    /// Its rate `der(NAME)`: a velocity or current.
    Rate(usize),
    /// A user `state` (`model.states[i]`).
    State(usize),
}
