//! Numerical evaluation: a direct interpreter for one-off use and [`Tape`], a compiled
//! straight-line program for evaluating many roots many times without allocation.
//!
//! This module owns the `f64` meaning of every node (see `Func::apply`); it does not build
//! expressions.

use std::collections::BTreeMap;

use super::pool::{FxHashMap, FxHashSet};
use super::{ExprId, ExprPool, Func, Node};

impl ExprPool {
    /// The value of `e` with `values[s.index()]` for each symbol `s` (for tests and one-off
    /// use; compile a [`Tape`] to evaluate repeatedly).
    pub fn eval(&self, e: ExprId, values: &[f64]) -> f64 {
        let mut memo: FxHashMap<ExprId, f64> = FxHashMap::default();
        for n in self.postorder(&[e]) {
            let v = |c: ExprId| memo[&c];
            let value = match self.node(n) {
                Node::Rational(r) => r.to_f64(),
                Node::Float(x) => x.value(),
                Node::Pi => std::f64::consts::PI,
                Node::Sym(s) => values[s.index()],
                Node::Add(terms) => terms.iter().map(|&t| v(t)).sum(),
                Node::Mul(factors) => factors.iter().map(|&f| v(f)).product(),
                Node::Pow(base, exponent) => match self.as_rational(*exponent) {
                    Some(r) if r.is_integer() && r.num().abs() <= i64::from(i32::MAX) => {
                        v(*base).powi(r.num() as i32)
                    }
                    _ => v(*base).powf(v(*exponent)),
                },
                Node::Call(f, args) => {
                    let args: Vec<f64> = args.iter().map(|&a| v(a)).collect();
                    f.apply(&args)
                }
            };
            memo.insert(n, value);
        }
        memo[&e]
    }

    /// The value of an expression free of symbols (numbers, π and functions of them), else
    /// `None`.
    pub fn const_value(&self, e: ExprId) -> Option<f64> {
        self.is_constant(e).then(|| self.eval(e, &[]))
    }
}

/// One tape instruction; operands are slot indices (`u32`) and the result goes to the
/// instruction's own slot.
#[derive(Clone, Debug, PartialEq)]
enum Instr {
    Const(f64),
    Sym(u32),
    /// `Σ operands[start..end]`.
    Add {
        start: u32,
        end: u32,
    },
    /// `Π operands[start..end]`.
    Mul {
        start: u32,
        end: u32,
    },
    Powi(u32, i32),
    Sqrt(u32),
    /// `1/sqrt(x)`.
    RecipSqrt(u32),
    Powf(u32, u32),
    Call1(Func, u32),
    Call2(Func, u32, u32),
}

/// A compiled straight-line evaluation of several roots: one slot per node reachable from the
/// roots, in children-before-parents order, so that shared subexpressions are computed once.
///
/// Integer powers use `powi`, exponent ½ uses `sqrt` (and −½ its reciprocal), other powers
/// `powf`. A tape may also read some nodes as inputs and evaluate some products by another
/// grouping of their factors ([`Tape::with_inputs`]).
#[derive(Clone, Debug)]
pub struct Tape {
    instrs: Vec<Instr>,
    operands: Vec<u32>,
    roots: Vec<u32>,
}

impl Tape {
    /// Compiles the evaluation of `roots` (which may repeat or share subexpressions).
    pub fn new(pool: &ExprPool, roots: &[ExprId]) -> Tape {
        Tape::with_inputs(pool, roots, &BTreeMap::new(), &BTreeMap::new())
    }

    /// Compiles the evaluation of `roots` with some nodes given and some products regrouped.
    ///
    /// A node of `inputs` is read from `sym_values[index]` (an index past the symbols, for
    /// values computed elsewhere, such as a cache) and never looked into. A product of
    /// `regrouped` is evaluated as the product of the listed operands, in order, instead of
    /// its own factors: the caller vouches that they multiply to it (typically a group of
    /// its factors, itself an input, and the other factors), and the result differs from the
    /// product's by rounding only.
    pub fn with_inputs(
        pool: &ExprPool,
        roots: &[ExprId],
        inputs: &BTreeMap<ExprId, usize>,
        regrouped: &BTreeMap<ExprId, Vec<ExprId>>,
    ) -> Tape {
        let operands_of = |n: ExprId| -> Vec<ExprId> {
            match regrouped.get(&n) {
                Some(operands) => operands.clone(),
                None => pool.node(n).children().collect(),
            }
        };
        let order = postorder(roots, |n| {
            if inputs.contains_key(&n) {
                Vec::new()
            } else {
                operands_of(n)
            }
        });
        let mut slot: FxHashMap<ExprId, u32> = FxHashMap::default();
        let mut instrs = Vec::with_capacity(order.len());
        let mut operands = Vec::new();
        for (i, &n) in order.iter().enumerate() {
            let s = |c: &ExprId| slot[c];
            let mut range = |children: &[ExprId]| {
                let start = operands.len() as u32;
                operands.extend(children.iter().map(s));
                (start, operands.len() as u32)
            };
            if let Some(&index) = inputs.get(&n) {
                instrs.push(Instr::Sym(index as u32));
                slot.insert(n, i as u32);
                continue;
            }
            if let Some(factors) = regrouped.get(&n) {
                let (start, end) = range(factors);
                instrs.push(Instr::Mul { start, end });
                slot.insert(n, i as u32);
                continue;
            }
            let instr = match pool.node(n) {
                Node::Rational(r) => Instr::Const(r.to_f64()),
                Node::Float(x) => Instr::Const(x.value()),
                Node::Pi => Instr::Const(std::f64::consts::PI),
                Node::Sym(sym) => Instr::Sym(sym.index() as u32),
                Node::Add(terms) => {
                    let (start, end) = range(terms);
                    Instr::Add { start, end }
                }
                Node::Mul(factors) => {
                    let (start, end) = range(factors);
                    Instr::Mul { start, end }
                }
                Node::Pow(base, exponent) => {
                    let b = slot[base];
                    match pool.as_rational(*exponent) {
                        Some(r) if r.num() == 1 && r.den() == 2 => Instr::Sqrt(b),
                        Some(r) if r.num() == -1 && r.den() == 2 => Instr::RecipSqrt(b),
                        Some(r) if r.is_integer() && i32::try_from(r.num()).is_ok() => {
                            Instr::Powi(b, r.num() as i32)
                        }
                        _ => Instr::Powf(b, slot[exponent]),
                    }
                }
                Node::Call(f, args) => match **args {
                    [a] => Instr::Call1(*f, slot[&a]),
                    [a, b] => Instr::Call2(*f, slot[&a], slot[&b]),
                    _ => unreachable!("functions take one or two arguments"),
                },
            };
            instrs.push(instr);
            slot.insert(n, i as u32);
        }
        let roots = roots.iter().map(|r| slot[r]).collect();
        Tape {
            instrs,
            operands,
            roots,
        }
    }

    /// The number of slots `eval` needs.
    pub fn n_slots(&self) -> usize {
        self.instrs.len()
    }

    /// The number of roots.
    pub fn n_roots(&self) -> usize {
        self.roots.len()
    }

    /// Evaluates all roots into `out` (`out.len() == n_roots()`), with `sym_values` indexed by
    /// `SymId::index()` and `slots.len() == n_slots()` as scratch; allocates nothing.
    pub fn eval(&self, sym_values: &[f64], slots: &mut [f64], out: &mut [f64]) {
        debug_assert_eq!(slots.len(), self.instrs.len());
        debug_assert_eq!(out.len(), self.roots.len());
        for (i, instr) in self.instrs.iter().enumerate() {
            let operands = |start: u32, end: u32| &self.operands[start as usize..end as usize];
            let value = match *instr {
                Instr::Const(c) => c,
                Instr::Sym(s) => sym_values[s as usize],
                Instr::Add { start, end } => operands(start, end)
                    .iter()
                    .map(|&o| slots[o as usize])
                    .sum(),
                Instr::Mul { start, end } => operands(start, end)
                    .iter()
                    .map(|&o| slots[o as usize])
                    .product(),
                Instr::Powi(b, n) => slots[b as usize].powi(n),
                Instr::Sqrt(b) => slots[b as usize].sqrt(),
                Instr::RecipSqrt(b) => 1.0 / slots[b as usize].sqrt(),
                Instr::Powf(b, e) => slots[b as usize].powf(slots[e as usize]),
                Instr::Call1(f, a) => f.apply(&[slots[a as usize]]),
                Instr::Call2(f, a, b) => f.apply(&[slots[a as usize], slots[b as usize]]),
            };
            slots[i] = value;
        }
        for (o, &r) in out.iter_mut().zip(&self.roots) {
            *o = slots[r as usize];
        }
    }
}

/// The nodes reachable from `roots` through `operands`, every node after its operands
/// (depth first, iteratively, so that deep expressions do not exhaust the stack).
fn postorder(roots: &[ExprId], operands: impl Fn(ExprId) -> Vec<ExprId>) -> Vec<ExprId> {
    let mut seen = FxHashSet::default();
    let mut out = Vec::new();
    let mut stack: Vec<(ExprId, bool)> = roots.iter().rev().map(|&r| (r, false)).collect();
    while let Some((n, expanded)) = stack.pop() {
        if expanded {
            out.push(n);
            continue;
        }
        if !seen.insert(n) {
            continue;
        }
        stack.push((n, true));
        stack.extend(
            operands(n)
                .into_iter()
                .rev()
                .filter(|c| !seen.contains(c))
                .map(|c| (c, false)),
        );
    }
    out
}
