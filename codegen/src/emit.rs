//! Lowering pool expressions to Rust expression tokens, with common-subexpression elimination.
//!
//! This module owns the translation of one function's worth of expressions (its *roots*) into
//! `let` statements for shared subexpressions and one token stream per root. Every node that
//! is reachable from the roots, is not a leaf and is used more than once becomes one
//! `let t_<id> = …;`, computed once, in postorder (ascending id, the pool's children-first
//! order). Because the pool is hash-consed, sharing is already explicit in the node ids: a
//! term like `sin(theta)` that occurs in ten places is one node with ten uses.
//! The caller may name nodes: either values already bound outside the function (the model's
//! cached parameter-only values, never looked into, see `derived`) or values the function
//! must bind under that name (the computation of that cache).
//!
//! Number and operator spelling: integer powers are `powi`, x^(1/2) is `sqrt`, negative powers
//! become divisions, exact decimal rationals are literals (`0.5`) and others quotients
//! (`(1.0 / 3.0)`), floats are printed with round-trip precision, π is
//! `::core::f64::consts::PI`, and `sign`/`step` are inline conditionals with the semantics of
//! `model_dsl::expr::Func::apply`.
//! This module does not know what the roots mean (residuals, Jacobian entries, outputs).

use std::collections::BTreeMap;
use std::str::FromStr;

use model_dsl::expr::{ExprId, ExprPool, Func, Node, Rational, SymId};
use proc_macro2::{Ident, Literal, Span, TokenStream};
use quote::{format_ident, quote};

use crate::namer::Namer;
use crate::reroll::{Role, Rolled, Segment};

/// Operator precedence of an emitted expression, weakest first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Prec {
    /// `if c { a } else { b }`: parenthesised wherever it is an operand.
    Conditional,
    /// `a + b`, `a - b`.
    Sum,
    /// `a * b`, `a / b`.
    Product,
    /// `-a`.
    Unary,
    /// Identifiers, literals, paths, method calls, parenthesised expressions.
    Atom,
}

/// The lowered body of one function.
pub(crate) struct Lowered {
    /// The `let t_<id> = …;` statements, in evaluation order.
    pub(crate) temporaries: Vec<TokenStream>,
    /// One expression per root, in the order of the roots.
    pub(crate) roots: Vec<TokenStream>,
}

/// How a lowering treats the nodes that its caller has named.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Named {
    /// The named nodes are already bound outside (the cached parameter-only values): they
    /// are referenced by name and never looked into.
    Given,
    /// The lowering binds every named node itself, `let <name> = …;` in evaluation order,
    /// whether it is shared or not (the cache's own computation).
    Defined,
}

/// Products evaluated as (one cached value) × (their other factors): each product maps to the
/// product of some of its factors and the remaining factors, in order.
pub(crate) type Split = BTreeMap<ExprId, (ExprId, Vec<ExprId>)>;

/// The operands of `n` as the lowering evaluates them where it stands (see [`Split`]; the
/// terms of a sum that `rolled` evaluates in a loop are not among them).
fn operands(pool: &ExprPool, split: &Split, rolled: &Rolled, n: ExprId) -> Vec<ExprId> {
    match split.get(&n) {
        Some((group, rest)) => std::iter::once(*group)
            .chain(rest.iter().copied())
            .collect(),
        None if rolled.sums.contains_key(&n) => pool
            .node(n)
            .children()
            .enumerate()
            .filter(|&(k, _)| !rolled.in_loop(n, k))
            .map(|(_, c)| c)
            .collect(),
        None => pool.node(n).children().collect(),
    }
}

/// The nodes reachable from `roots`, children before parents (ascending id), without looking
/// into the nodes of `given` (which are returned themselves).
pub(crate) fn reachable(
    pool: &ExprPool,
    roots: &[ExprId],
    given: &BTreeMap<ExprId, Ident>,
    split: &Split,
    rolled: &Rolled,
) -> Vec<ExprId> {
    let mut seen = std::collections::BTreeSet::new();
    let mut stack: Vec<ExprId> = roots.to_vec();
    while let Some(n) = stack.pop() {
        if !seen.insert(n) || given.contains_key(&n) {
            continue;
        }
        stack.extend(operands(pool, split, rolled, n));
    }
    seen.into_iter().collect()
}

/// How one function evaluates its expressions beyond their nodes: the products evaluated by
/// groups, the sums evaluated partly in loops, and the names taken in its scope (the loops'
/// locals are fresh among them).
#[derive(Clone, Copy)]
pub(crate) struct Context<'a> {
    pub(crate) split: &'a Split,
    pub(crate) rolled: &'a Rolled,
    pub(crate) namer: &'a Namer,
}

/// Lowers `roots` with the symbols named by `symbols` (every free symbol of the roots must be
/// there, except inside nodes `named` as [`Named::Given`] and the states and rates of the
/// sums that `context.rolled` loops over), evaluating the products of `context.split` by
/// their groups.
pub(crate) fn lower(
    pool: &ExprPool,
    roots: &[ExprId],
    symbols: &BTreeMap<SymId, Ident>,
    named: &BTreeMap<ExprId, Ident>,
    context: Context<'_>,
    mode: Named,
) -> Lowered {
    let (emitter, temporaries) = prepare(pool, roots, symbols, named, context, mode);
    let roots = roots.iter().map(|&r| emitter.expr(r).0).collect();
    Lowered { temporaries, roots }
}

/// The emitter of `roots` with its temporaries bound (see [`lower`]).
fn prepare<'a>(
    pool: &'a ExprPool,
    roots: &[ExprId],
    symbols: &'a BTreeMap<SymId, Ident>,
    named: &'a BTreeMap<ExprId, Ident>,
    context: Context<'a>,
    mode: Named,
) -> (Emitter<'a>, Vec<TokenStream>) {
    let Context { split, rolled, .. } = context;
    let empty: BTreeMap<ExprId, Ident> = BTreeMap::new();
    let given = if mode == Named::Given { named } else { &empty };
    let order = reachable(pool, roots, given, split, rolled);
    let mut uses: BTreeMap<ExprId, usize> = BTreeMap::new();
    for &n in &order {
        if given.contains_key(&n) {
            continue;
        }
        // `sign` and `step` mention their argument more than once in their inline form, so a
        // compound argument is bound to a temporary like any shared node.
        let weight = match pool.node(n) {
            Node::Call(Func::Sign | Func::Step, _) => 2,
            _ => 1,
        };
        for c in operands(pool, split, rolled, n) {
            *uses.entry(c).or_default() += weight;
        }
    }
    for &r in roots {
        *uses.entry(r).or_default() += 1;
    }
    let mut emitter = Emitter {
        pool,
        symbols,
        context,
        // With `Named::Defined` nothing is bound outside and no sum is rolled (the cache
        // reads no state), so the loops' lowerings never see these names.
        given: named,
        temporaries: given.clone(),
    };
    let mut temporaries = Vec::new();
    for &n in &order {
        if given.contains_key(&n) {
            continue;
        }
        let name = match named.get(&n) {
            Some(name) => name.clone(),
            None if is_leaf(pool.node(n)) || uses.get(&n).copied().unwrap_or(0) < 2 => continue,
            None => format_ident!("t_{}", n.index()),
        };
        let (value, _) = emitter.node(n);
        temporaries.push(quote! { let #name = #value; });
        emitter.temporaries.insert(n, name);
    }
    (emitter, temporaries)
}

fn is_leaf(node: &Node) -> bool {
    matches!(
        node,
        Node::Rational(_) | Node::Float(_) | Node::Pi | Node::Sym(_)
    )
}

struct Emitter<'a> {
    pool: &'a ExprPool,
    symbols: &'a BTreeMap<SymId, Ident>,
    context: Context<'a>,
    /// The nodes bound outside the function (see [`Named::Given`]).
    given: &'a BTreeMap<ExprId, Ident>,
    temporaries: BTreeMap<ExprId, Ident>,
}

impl Emitter<'_> {
    /// `e` as a reference to its temporary, or inline.
    fn expr(&self, e: ExprId) -> (TokenStream, Prec) {
        match self.temporaries.get(&e) {
            Some(name) => (quote! { #name }, Prec::Atom),
            None => self.node(e),
        }
    }

    /// `e` wrapped in parentheses unless it binds at least as tightly as `prec`.
    fn at_least(&self, e: ExprId, prec: Prec) -> TokenStream {
        let (tokens, p) = self.expr(e);
        if p >= prec {
            tokens
        } else {
            quote! { (#tokens) }
        }
    }

    /// `e` as the receiver of a method call: numbers get an `_f64` suffix so that the method
    /// resolves (`2.0_f64.sqrt()`).
    fn receiver(&self, e: ExprId) -> TokenStream {
        let is_number = matches!(self.pool.node(e), Node::Rational(_) | Node::Float(_));
        if is_number && !self.temporaries.contains_key(&e) {
            let value = self.pool.const_value(e).expect("a number has a value");
            let lit = Literal::from_str(&format!("{:?}_f64", value.abs()))
                .expect("a float literal with a suffix is a literal");
            return if value < 0.0 {
                quote! { (-#lit) }
            } else {
                quote! { #lit }
            };
        }
        self.at_least(e, Prec::Atom)
    }

    /// The node of `e` itself (never its temporary).
    fn node(&self, e: ExprId) -> (TokenStream, Prec) {
        match self.pool.node(e) {
            Node::Rational(r) => rational(*r),
            Node::Float(x) => float(x.value()),
            Node::Pi => (quote! { ::core::f64::consts::PI }, Prec::Atom),
            Node::Sym(s) => {
                let name = self
                    .symbols
                    .get(s)
                    .expect("every free symbol of a lowered expression has a name");
                (quote! { #name }, Prec::Atom)
            }
            Node::Add(terms) => match self.context.rolled.sums.get(&e) {
                Some(segments) => self.rolled_sum(terms, segments),
                None => self.sum(terms),
            },
            Node::Mul(_) => {
                let (negative, magnitude, prec) = self.signed_product(e);
                if negative {
                    (quote! { -#magnitude }, prec.min(Prec::Unary))
                } else {
                    (magnitude, prec)
                }
            }
            Node::Pow(base, exponent) => self.power(*base, *exponent),
            Node::Call(f, args) => self.call(*f, args),
        }
    }

    fn sum(&self, terms: &[ExprId]) -> (TokenStream, Prec) {
        let mut out = TokenStream::new();
        for (i, &term) in terms.iter().enumerate() {
            let (negative, magnitude) = self.signed_term(term);
            match (i, negative) {
                (0, false) => out.extend(magnitude),
                (0, true) => out.extend(quote! { -#magnitude }),
                (_, false) => out.extend(quote! { + #magnitude }),
                (_, true) => out.extend(quote! { - #magnitude }),
            }
        }
        (out, Prec::Sum)
    }

    /// A sum some of whose terms are evaluated in loops: a block accumulating the terms in
    /// their order (so that it rounds as the unrolled sum), each segment's first term where
    /// it stands and its others in a loop over their anchors.
    fn rolled_sum(&self, terms: &[ExprId], segments: &[Segment]) -> (TokenStream, Prec) {
        let mut namer = self.context.namer.clone();
        let acc = format_ident!("{}", namer.fresh("sum"));
        // The terms before the first loop (the first segment's first block included).
        let first = segments[0].start + segments[0].period;
        let (init, _) = self.sum(&terms[..first]);
        let mut body = quote! { let mut #acc = #init; };
        let mut next = first;
        for segment in segments {
            let block_end = segment.start + segment.period;
            for &term in &terms[next.min(block_end)..block_end] {
                body.extend(self.accumulate(&acc, term));
            }
            let pattern = &terms[segment.start..block_end];
            body.extend(self.sum_loop(&namer, &acc, pattern, segment));
            next = segment.end();
        }
        for &term in &terms[next..] {
            body.extend(self.accumulate(&acc, term));
        }
        (quote! { { #body #acc } }, Prec::Atom)
    }

    /// `acc += term;` (or `acc -= magnitude;`).
    fn accumulate(&self, acc: &Ident, term: ExprId) -> TokenStream {
        let (negative, magnitude) = self.signed_term(term);
        if negative {
            quote! { #acc -= #magnitude; }
        } else {
            quote! { #acc += #magnitude; }
        }
    }

    /// The loop adding a segment's terms after its first, `pattern`, with its states counted
    /// from each term's anchor.
    fn sum_loop(
        &self,
        namer: &Namer,
        acc: &Ident,
        pattern: &[ExprId],
        segment: &Segment,
    ) -> TokenStream {
        let mut namer = namer.clone();
        let anchor = format_ident!("{}", namer.fresh("j"));
        let mut symbols = self.symbols.clone();
        let states = bind_relative_states(
            self.pool,
            pattern,
            &|s| self.context.rolled.role(s),
            (&anchor, segment.anchor),
            &mut namer,
            &mut symbols,
        );
        // The loop's terms are evaluated whole: a sum inside the pattern, rolled where the
        // pattern stands, is written over the pattern's own states and would not shift.
        let unrolled = Rolled::default();
        let context = Context {
            namer: &namer,
            rolled: &unrolled,
            ..self.context
        };
        let (emitter, temporaries) = prepare(
            self.pool,
            pattern,
            &symbols,
            self.given,
            context,
            Named::Given,
        );
        let add: Vec<TokenStream> = pattern
            .iter()
            .map(|&term| emitter.accumulate(acc, term))
            .collect();
        let step = segment.anchor_step;
        let head = if step == 1 {
            let (a, b) = (segment.anchor + 1, segment.anchor + segment.blocks);
            let (a, b) = (Literal::usize_unsuffixed(a), Literal::usize_unsuffixed(b));
            quote! { for #anchor in #a..#b }
        } else {
            let a = Literal::usize_unsuffixed(segment.anchor + step);
            let b = Literal::usize_unsuffixed(segment.anchor + step * segment.blocks);
            let step = Literal::usize_unsuffixed(step);
            quote! { for #anchor in (#a..#b).step_by(#step) }
        };
        quote! {
            #head {
                #states
                #(#temporaries)*
                #(#add)*
            }
        }
    }

    /// A term of a sum as (is negative, its magnitude at product precedence or tighter), so
    /// that `a + (-1)·b` prints as `a - b`.
    fn signed_term(&self, term: ExprId) -> (bool, TokenStream) {
        if !self.temporaries.contains_key(&term) {
            match self.pool.node(term) {
                Node::Mul(_) => {
                    let (negative, magnitude, _) = self.signed_product(term);
                    return (negative, magnitude);
                }
                Node::Rational(r) if r.is_negative() => return (true, rational(r.abs()).0),
                Node::Float(x) if x.value() < 0.0 => return (true, float(-x.value()).0),
                _ => {}
            }
        }
        (false, self.at_least(term, Prec::Product))
    }

    /// A product as (is negative, its magnitude, the magnitude's precedence): the numeric
    /// coefficient first, then the factors with non-negative powers, divided by those with
    /// negative powers.
    fn signed_product(&self, e: ExprId) -> (bool, TokenStream, Prec) {
        let Node::Mul(factors) = self.pool.node(e) else {
            unreachable!("signed_product is only called on products")
        };
        let factors = match self.context.split.get(&e) {
            Some((group, rest)) => std::iter::once(*group)
                .chain(rest.iter().copied())
                .collect(),
            None => factors.to_vec(),
        };
        let mut negative = false;
        let mut numerator: Vec<TokenStream> = Vec::new();
        let mut denominator: Vec<TokenStream> = Vec::new();
        for (i, f) in factors.into_iter().enumerate() {
            let coefficient = match self.pool.node(f) {
                Node::Rational(r) if i == 0 => {
                    negative = r.is_negative();
                    // A coefficient of -1 is only the sign.
                    Some((!r.abs().is_one()).then(|| rational(r.abs()).0))
                }
                Node::Float(x) if i == 0 => {
                    negative = x.value() < 0.0;
                    Some(Some(float(x.value().abs()).0))
                }
                _ => None,
            };
            if let Some(c) = coefficient {
                numerator.extend(c);
                continue;
            }
            if let Some(d) = self.reciprocal(f) {
                denominator.push(d);
            } else {
                numerator.push(self.at_least(f, Prec::Unary));
            }
        }
        let numerator = if numerator.is_empty() {
            quote! { 1.0 }
        } else {
            join_product(numerator)
        };
        let tokens = match denominator.as_slice() {
            [] => numerator,
            [d] => quote! { #numerator / #d },
            _ => {
                let ds = join_product(denominator);
                quote! { #numerator / (#ds) }
            }
        };
        (negative, tokens, Prec::Product)
    }

    /// For a factor `b^(-n)` (an inline power with a negative rational exponent), the
    /// denominator `b^n` as an expression of at least unary precedence.
    fn reciprocal(&self, f: ExprId) -> Option<TokenStream> {
        if self.temporaries.contains_key(&f) {
            return None;
        }
        let Node::Pow(base, exponent) = self.pool.node(f) else {
            return None;
        };
        let r = self.pool.as_rational(*exponent)?;
        if !r.is_negative() {
            return None;
        }
        Some(self.positive_power(*base, r.abs()))
    }

    /// `base^r` for a positive rational `r`, at atom precedence.
    fn positive_power(&self, base: ExprId, r: Rational) -> TokenStream {
        if r.is_one() {
            return self.at_least(base, Prec::Unary);
        }
        let b = self.receiver(base);
        if r.num() == 1 && r.den() == 2 {
            return quote! { #b.sqrt() };
        }
        if let Some(n) = r.to_integer().and_then(|n| i32::try_from(n).ok()) {
            let n = Literal::i32_unsuffixed(n);
            return quote! { #b.powi(#n) };
        }
        let q = match rational(r) {
            (_, Prec::Atom) if !r.is_integer() && !is_decimal(r) => {
                let (num, den) = (float_literal(r.num() as f64), float_literal(r.den() as f64));
                quote! { #num / #den }
            }
            (q, _) => q,
        };
        quote! { #b.powf(#q) }
    }

    fn power(&self, base: ExprId, exponent: ExprId) -> (TokenStream, Prec) {
        match self.pool.as_rational(exponent) {
            Some(r) if r.is_negative() => {
                let d = self.positive_power(base, r.abs());
                (quote! { 1.0 / #d }, Prec::Product)
            }
            Some(r) => (self.positive_power(base, r), Prec::Atom),
            None => {
                let b = self.receiver(base);
                let x = self.expr(exponent).0;
                (quote! { #b.powf(#x) }, Prec::Atom)
            }
        }
    }

    fn call(&self, f: Func, args: &[ExprId]) -> (TokenStream, Prec) {
        let a = self.receiver(args[0]);
        let tokens = match f {
            Func::Sin => quote! { #a.sin() },
            Func::Cos => quote! { #a.cos() },
            Func::Tan => quote! { #a.tan() },
            Func::Tanh => quote! { #a.tanh() },
            Func::Exp => quote! { #a.exp() },
            Func::Ln => quote! { #a.ln() },
            Func::Abs => quote! { #a.abs() },
            Func::Atan => quote! { #a.atan() },
            Func::Asin => quote! { #a.asin() },
            Func::Acos => quote! { #a.acos() },
            Func::Sinh => quote! { #a.sinh() },
            Func::Cosh => quote! { #a.cosh() },
            Func::Atan2 => {
                let x = self.expr(args[1]).0;
                quote! { #a.atan2(#x) }
            }
            Func::Min | Func::Max => {
                let b = self.expr(args[1]).0;
                if f == Func::Min {
                    quote! { #a.min(#b) }
                } else {
                    quote! { #a.max(#b) }
                }
            }
            // `sign(0) = 0` and NaN stays NaN (`x * 0.0`), unlike `f64::signum`.
            Func::Sign => {
                let a = self.at_least(args[0], Prec::Sum);
                let tokens = quote! {
                    if #a > 0.0 { 1.0 } else if #a < 0.0 { -1.0 } else { #a * 0.0 }
                };
                return (tokens, Prec::Conditional);
            }
            Func::Step => {
                let a = self.at_least(args[0], Prec::Sum);
                return (
                    quote! { if #a > 0.0 { 1.0 } else { 0.0 } },
                    Prec::Conditional,
                );
            }
        };
        (tokens, Prec::Atom)
    }
}

/// The `let` bindings of the states and rates that `exprs` read, counted from an anchor (the
/// local `anchor.0`, whose value for these expressions is `anchor.1`): values before rates,
/// by offset, `let y_<anchor>_plus_2 = y[<anchor> + 2];`, each name fresh in `namer` and
/// entered in `symbols`. `role` tells a state's value or rate (by index) from other symbols.
pub(crate) fn bind_relative_states(
    pool: &ExprPool,
    exprs: &[ExprId],
    role: &dyn Fn(SymId) -> Role,
    anchor: (&Ident, usize),
    namer: &mut Namer,
    symbols: &mut BTreeMap<SymId, Ident>,
) -> TokenStream {
    let (local, at) = anchor;
    let mut reads: Vec<(bool, i64, SymId)> = exprs
        .iter()
        .flat_map(|&e| pool.symbols_in(e))
        .collect::<std::collections::BTreeSet<SymId>>()
        .into_iter()
        .filter_map(|s| match role(s) {
            Role::Value(j) => Some((false, j, s)),
            Role::Rate(j) => Some((true, j, s)),
            Role::Other => None,
        })
        .map(|(rate, j, s)| (rate, j as i64 - at as i64, s))
        .collect();
    reads.sort();
    let mut bindings = TokenStream::new();
    for (rate, offset, s) in reads {
        let prefix = if rate { "yp" } else { "y" };
        let slice = format_ident!("{prefix}");
        let magnitude = Literal::u64_unsuffixed(offset.unsigned_abs());
        let (name, index) = match offset {
            0 => (format!("{prefix}_{local}"), quote! { #local }),
            d if d > 0 => (
                format!("{prefix}_{local}_plus_{d}"),
                quote! { #local + #magnitude },
            ),
            d => (
                format!("{prefix}_{local}_minus_{}", d.unsigned_abs()),
                quote! { #local - #magnitude },
            ),
        };
        let name = format_ident!("{}", namer.fresh(&name));
        bindings.extend(quote! { let #name = #slice[#index]; });
        symbols.insert(s, name);
    }
    bindings
}

/// `a * b * …` from factors that bind at least as tightly as a product.
fn join_product(factors: Vec<TokenStream>) -> TokenStream {
    let mut out = TokenStream::new();
    for (i, f) in factors.into_iter().enumerate() {
        if i > 0 {
            out.extend(quote! { * });
        }
        out.extend(f);
    }
    out
}

/// A non-negative float literal with round-trip precision (Rust's shortest representation).
fn float_literal(x: f64) -> Literal {
    debug_assert!(x >= 0.0 && x.is_finite());
    let repr = format!("{x:?}");
    Literal::from_str(&repr).expect("the Debug form of a finite f64 is a valid float literal")
}

/// A float as an expression.
fn float(x: f64) -> (TokenStream, Prec) {
    let lit = float_literal(x.abs());
    if x < 0.0 {
        (quote! { -#lit }, Prec::Unary)
    } else {
        (quote! { #lit }, Prec::Atom)
    }
}

/// Whether `r` is a finite decimal fraction (its denominator has no prime factor but 2 and 5).
fn is_decimal(r: Rational) -> bool {
    let mut den = r.den();
    while den % 2 == 0 {
        den /= 2;
    }
    while den % 5 == 0 {
        den /= 5;
    }
    den == 1
}

/// A rational as an expression: an integer or a finite decimal fraction as a literal,
/// anything else as a parenthesised quotient (the same correctly rounded division that
/// `Rational::to_f64` performs).
fn rational(r: Rational) -> (TokenStream, Prec) {
    if is_decimal(r) {
        return float(r.to_f64());
    }
    let num = float_literal((r.num() as f64).abs());
    let den = float_literal(r.den() as f64);
    if r.is_negative() {
        (quote! { -(#num / #den) }, Prec::Unary)
    } else {
        (quote! { (#num / #den) }, Prec::Atom)
    }
}

/// A finite float as an expression (a literal, negated when negative).
pub(crate) fn float_tokens(x: f64) -> TokenStream {
    float(x).0
}

/// An identifier from a name that the `Namer` has made valid.
pub(crate) fn ident(name: &str) -> Ident {
    Ident::new(name, Span::call_site())
}
