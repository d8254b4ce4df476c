//! The recursive-descent parser: tokens → [`ast::Model`], never failing.
//!
//! Each statement is parsed on its own; on an error the parser reports it, skips to the end of
//! the statement and goes on, so one run reports every syntax error of a file.
//! It knows the statement grammar of `docs/language.md` but nothing about what names mean.

use super::ast::{
    AllowUnits, BasisClause, BinOp, EnergyKind, Expr, ExprKind, Ident, IndexRange, Model, Reinit,
    Stmt, StmtKind, StrLit, UnitAnn,
};
use super::lexer::{Token, TokenKind};
use super::{STATEMENT_KEYWORDS, is_keyword};
use crate::diagnostics::{Diagnostic, Span};
use crate::resolve::suggest;

/// How deeply expressions may nest (parentheses, function arguments, unary minus, exponents)
/// before the parser gives up: a guard against stack exhaustion in the recursive passes after
/// parsing, far above anything a model writes. Those passes run on a thread with a large
/// stack (`stack::with_large_stack`), sized for this depth.
pub const MAX_DEPTH: usize = 2500;

/// How many operators one statement may have: a bound on the work and memory of one
/// statement, far above anything a model writes (real energies have a few dozen). Long chains
/// of `+ -` or `* /` are built as balanced trees (see `balanced` in this module), so their
/// length does not add to the depth of the tree.
pub const MAX_OPERATIONS: usize = 1_000_000;

/// From how many operands a chain of `+ -` or `* /` is built as a balanced tree instead of
/// the usual left-leaning one. Shorter chains (every real model's) keep the tree of the
/// left-associative grammar exactly, so that printing and spans stay as written.
const BALANCE_FROM: usize = 32;

pub(crate) struct Parser<'a> {
    source: &'a str,
    tokens: Vec<Token>,
    pos: usize,
    depth: usize,
    /// The operators in the current statement, bounded by [`MAX_OPERATIONS`].
    operations: usize,
    /// The name the current statement declares, once parsed (for [`StmtKind::Error`]).
    declares: Option<Ident>,
    /// Whether `NAME[...]` is read as an index: not in a parameter's value, where a bracket
    /// after the value is its unit (`param phi = pi [rad]`).
    indexing: bool,
    pub(crate) diagnostics: Vec<Diagnostic>,
}

/// A parse step's result. The error is a full `Diagnostic` (not boxed, despite its size): it
/// is built at most once per statement, on the cold path, and boxing would only add noise.
#[allow(clippy::result_large_err)]
type PResult<T> = Result<T, Diagnostic>;

#[allow(clippy::result_large_err)]
impl<'a> Parser<'a> {
    pub(crate) fn new(source: &'a str, tokens: Vec<Token>) -> Parser<'a> {
        Parser {
            source,
            tokens,
            pos: 0,
            depth: 0,
            operations: 0,
            declares: None,
            indexing: true,
            diagnostics: Vec::new(),
        }
    }

    fn peek(&self) -> &TokenKind {
        &self.tokens[self.pos.min(self.tokens.len() - 1)].kind
    }

    fn peek_at(&self, offset: usize) -> &TokenKind {
        &self.tokens[(self.pos + offset).min(self.tokens.len() - 1)].kind
    }

    fn span(&self) -> Span {
        self.tokens[self.pos.min(self.tokens.len() - 1)].span
    }

    /// The end of the previous token (where a statement or expression ends).
    fn prev_end(&self) -> usize {
        if self.pos == 0 {
            0
        } else {
            self.tokens[self.pos - 1].span.end
        }
    }

    fn bump(&mut self) -> Token {
        let token = self.tokens[self.pos.min(self.tokens.len() - 1)].clone();
        if self.pos < self.tokens.len() - 1 {
            self.pos += 1;
        }
        token
    }

    fn at(&self, kind: &TokenKind) -> bool {
        self.peek() == kind
    }

    fn at_word(&self, word: &str) -> bool {
        matches!(self.peek(), TokenKind::Ident(name) if name == word)
    }

    fn unexpected(&self, expected: &str) -> Diagnostic {
        let found = self.peek().describe();
        Diagnostic::error(
            format!("expected {expected}, found {found}"),
            self.span(),
            format!("expected {expected}"),
        )
    }

    fn expect(&mut self, kind: &TokenKind, expected: &str) -> PResult<Span> {
        if self.at(kind) {
            Ok(self.bump().span)
        } else {
            Err(self.unexpected(expected))
        }
    }

    /// A name being declared or referred to by a statement: keywords are refused.
    fn name(&mut self, what: &str) -> PResult<Ident> {
        match self.peek().clone() {
            TokenKind::Ident(name) if is_keyword(name.as_str()) => Err(Diagnostic::error(
                format!("`{name}` is a keyword and cannot be used as a name"),
                self.span(),
                format!("expected {what}"),
            )),
            TokenKind::Ident(name) => {
                let span = self.bump().span;
                Ok(Ident { name, span })
            }
            _ => Err(self.unexpected(what)),
        }
    }

    fn declared_name(&mut self, what: &str) -> PResult<Ident> {
        let name = self.name(what)?;
        self.declares = Some(name.clone());
        Ok(name)
    }

    pub(crate) fn model(&mut self) -> Model {
        let mut statements = Vec::new();
        while !self.at(&TokenKind::Eof) {
            if self.at(&TokenKind::Newline) {
                self.bump();
                continue;
            }
            let start = self.span().start;
            let keyword = match self.peek() {
                TokenKind::Ident(name) => Some(Ident {
                    name: name.clone(),
                    span: self.span(),
                }),
                _ => None,
            };
            self.declares = None;
            self.operations = 0;
            let kind = match self.statement() {
                Ok(kind) => match self.peek() {
                    TokenKind::Newline | TokenKind::Eof => kind,
                    next => {
                        let mut diagnostic = self.unexpected("the end of the statement");
                        match next {
                            TokenKind::Ident(_) | TokenKind::Number(_) | TokenKind::LParen => {
                                diagnostic = diagnostic.with_help(
                                    "is an operator missing? a product is written `a*b`",
                                );
                            }
                            TokenKind::LBracket => {
                                let initial = matches!(
                                    kind,
                                    StmtKind::Coord { .. }
                                        | StmtKind::Charge { .. }
                                        | StmtKind::State { .. }
                                        | StmtKind::Algebraic { .. }
                                        | StmtKind::Initial { .. }
                                );
                                diagnostic = diagnostic.with_help(if initial {
                                    "an initial value that is a bare number is in the declared \
                                     unit: leave out the brackets"
                                } else {
                                    "units in brackets belong to declarations: name the \
                                     quantity with `param NAME = VALUE [UNIT]`"
                                });
                            }
                            _ => {}
                        }
                        self.diagnostics.push(diagnostic);
                        self.skip_statement();
                        // The statement is dropped, not kept truncated: its meaning is unknown
                        // and checking the truncated form would only add misleading errors.
                        let declares = match &kind {
                            StmtKind::Param { name, .. }
                            | StmtKind::Let { name, .. }
                            | StmtKind::Coord { name, .. }
                            | StmtKind::Charge { name, .. }
                            | StmtKind::Field { name, .. }
                            | StmtKind::State { name, .. }
                            | StmtKind::Algebraic { name, .. } => Some(name.clone()),
                            _ => None,
                        };
                        StmtKind::Error { keyword, declares }
                    }
                },
                Err(diagnostic) => {
                    self.diagnostics.push(diagnostic);
                    self.skip_statement();
                    StmtKind::Error {
                        keyword,
                        declares: self.declares.take(),
                    }
                }
            };
            let end = self.prev_end().max(start);
            statements.push(Stmt {
                kind,
                span: Span::new(start, end),
            });
            if self.at(&TokenKind::Newline) {
                self.bump();
            }
        }
        Model { statements }
    }

    /// Skips to the end of the statement, after a reported error.
    fn skip_statement(&mut self) {
        while !matches!(self.peek(), TokenKind::Newline | TokenKind::Eof) {
            self.bump();
        }
    }

    fn statement(&mut self) -> PResult<StmtKind> {
        let TokenKind::Ident(word) = self.peek().clone() else {
            return Err(self.unexpected("a statement"));
        };
        let keyword_span = self.span();
        let energy = |kind| Some(kind);
        let energy_kind = match word.as_str() {
            "kinetic" => energy(EnergyKind::Kinetic),
            "potential" => energy(EnergyKind::Potential),
            "magnetic" => energy(EnergyKind::Magnetic),
            "electric" => energy(EnergyKind::Electric),
            "dissipation" => energy(EnergyKind::Dissipation),
            _ => None,
        };
        if let Some(kind) = energy_kind {
            self.bump();
            self.expect(&TokenKind::Eq, &format!("`=` after `{word}`"))?;
            let expr = self.expr()?;
            let allow = self.allow_units()?;
            return Ok(StmtKind::Energy {
                kind,
                keyword: keyword_span,
                expr,
                allow,
            });
        }
        match word.as_str() {
            "model" => {
                self.bump();
                let name = self.name("the model's name")?;
                let description = self.description();
                Ok(StmtKind::Model { name, description })
            }
            "param" => {
                self.bump();
                let name = self.declared_name("a parameter name")?;
                self.expect(&TokenKind::Eq, "`=` and the parameter's value")?;
                self.indexing = false;
                let value = self.expr();
                self.indexing = true;
                let value = value?;
                let unit = self.unit()?;
                let description = self.description();
                Ok(StmtKind::Param {
                    name,
                    value,
                    unit,
                    description,
                })
            }
            "let" | "input" => {
                let input = (word == "input").then_some(keyword_span);
                self.bump();
                let name = self.declared_name(if input.is_some() {
                    "an input name"
                } else {
                    "a name"
                })?;
                let unit = self.unit()?;
                self.expect(&TokenKind::Eq, "`=`")?;
                let expr = self.expr()?;
                let (description, allow) = self.description_and_allow()?;
                Ok(StmtKind::Let {
                    input,
                    name,
                    unit,
                    expr,
                    description,
                    allow,
                })
            }
            "coord" | "charge" | "state" | "algebraic" => {
                self.bump();
                let what = match word.as_str() {
                    "coord" => "a coordinate name",
                    "charge" => "a charge name",
                    "state" => "a state name",
                    _ => "a variable name",
                };
                let name = self.declared_name(what)?;
                let range = if self.at_index_range() {
                    if matches!(word.as_str(), "state" | "algebraic") {
                        return Err(self.unexpected("a unit or `=`").with_help(
                            "only `coord` and `charge` declare indexed families (`coord x[1 .. N]`)",
                        ));
                    }
                    Some(self.index_range()?)
                } else {
                    None
                };
                let unit = self.unit()?;
                let init = if self.at(&TokenKind::Eq) {
                    self.bump();
                    Some(self.expr()?)
                } else {
                    None
                };
                let description = self.description();
                Ok(match word.as_str() {
                    "coord" => StmtKind::Coord {
                        name,
                        range,
                        unit,
                        init,
                        description,
                    },
                    "charge" => StmtKind::Charge {
                        name,
                        range,
                        unit,
                        init,
                        description,
                    },
                    "state" => StmtKind::State {
                        name,
                        unit,
                        init,
                        description,
                    },
                    _ => StmtKind::Algebraic {
                        name,
                        unit,
                        init,
                        description,
                    },
                })
            }
            "field" => {
                self.bump();
                self.field()
            }
            "initial" => {
                self.bump();
                let target = self.expr()?;
                self.expect(&TokenKind::Eq, "`=` and the initial value")?;
                let value = self.expr()?;
                Ok(StmtKind::Initial { target, value })
            }
            "when" => {
                self.bump();
                let lhs = self.expr()?;
                let greater = match self.peek() {
                    TokenKind::Less => false,
                    TokenKind::Greater => true,
                    _ => {
                        return Err(self
                            .unexpected("`<` or `>` in the condition")
                            .with_help("a `when` condition compares two expressions: `when x > x_max: reinit der(x) = -e*der(x)`"));
                    }
                };
                self.bump();
                let rhs = self.expr()?;
                self.expect(&TokenKind::Colon, "`:` and what the event does")?;
                let mut resets = Vec::new();
                loop {
                    match self.peek() {
                        TokenKind::Ident(word) if word == "reinit" => {
                            self.bump();
                        }
                        _ => {
                            return Err(self
                                .unexpected("`reinit`")
                                .with_help("an event resets states: `reinit der(x) = -e*der(x)`, several separated by commas"));
                        }
                    }
                    let target = self.expr()?;
                    self.expect(&TokenKind::Eq, "`=` and the state's new value")?;
                    let value = self.expr()?;
                    resets.push(Reinit { target, value });
                    if self.at(&TokenKind::Comma) {
                        self.bump();
                    } else {
                        break;
                    }
                }
                Ok(StmtKind::When {
                    lhs,
                    greater,
                    rhs,
                    resets,
                })
            }
            "force" | "voltage" => {
                self.bump();
                let what = if word == "force" {
                    "a coordinate name"
                } else {
                    "a charge name"
                };
                let target = self.name(what)?;
                let index = if self.at(&TokenKind::LBracket) {
                    let open = self.bump().span;
                    let index = self.expr()?;
                    self.close_bracket(open)?;
                    Some(index)
                } else {
                    None
                };
                self.expect(&TokenKind::Eq, "`=`")?;
                let expr = self.expr()?;
                let allow = self.allow_units()?;
                Ok(if word == "force" {
                    StmtKind::Force {
                        coord: target,
                        index,
                        expr,
                        allow,
                    }
                } else {
                    StmtKind::Voltage {
                        charge: target,
                        index,
                        expr,
                        allow,
                    }
                })
            }
            "equation" => {
                self.bump();
                let label = if matches!(self.peek(), TokenKind::Ident(_))
                    && self.peek_at(1) == &TokenKind::Colon
                {
                    let label = self.name("a label")?;
                    self.bump();
                    Some(label)
                } else {
                    None
                };
                let lhs = self.expr()?;
                self.expect(&TokenKind::Eq, "`=` between the two sides of the equation")?;
                let rhs = self.expr()?;
                let allow = self.allow_units()?;
                Ok(StmtKind::Equation {
                    label,
                    lhs,
                    rhs,
                    allow,
                })
            }
            "output" => {
                self.bump();
                let name = self.name("an output name")?;
                self.expect(&TokenKind::Eq, "`=`")?;
                let expr = self.expr()?;
                let (description, allow) = self.description_and_allow()?;
                Ok(StmtKind::Output {
                    name,
                    expr,
                    description,
                    allow,
                })
            }
            "variants" => {
                self.bump();
                let key = self.name("`modes`")?;
                self.expect(&TokenKind::Eq, "`=`")?;
                let lower = self.expr()?;
                self.expect(
                    &TokenKind::DotDot,
                    "`..` between the lowest and highest mode count",
                )?;
                let upper = self.expr()?;
                Ok(StmtKind::Variants { key, lower, upper })
            }
            _ => {
                let mut diagnostic = self.unexpected("a statement");
                diagnostic.primary.message = "a statement starts with a keyword".into();
                if let Some(keyword) = suggest(&word, STATEMENT_KEYWORDS.iter().copied()) {
                    diagnostic = diagnostic.with_help(format!("did you mean `{keyword}`?"));
                    // `parm m = 1`: the misspelt statement still declares `m`, so that its uses
                    // do not cascade into "unknown name" errors.
                    let declaring = [
                        "param",
                        "let",
                        "input",
                        "coord",
                        "charge",
                        "field",
                        "state",
                        "algebraic",
                    ];
                    if let (true, TokenKind::Ident(name)) = (
                        declaring.contains(&keyword.as_str()),
                        self.peek_at(1).clone(),
                    ) {
                        let span = self.tokens[(self.pos + 1).min(self.tokens.len() - 1)].span;
                        self.declares = Some(Ident { name, span });
                    }
                } else if self.peek_at(1) == &TokenKind::Eq {
                    diagnostic = diagnostic.with_help(format!(
                        "to define a quantity, write `let {word} = ...` or `param {word} = ...`"
                    ));
                }
                Err(diagnostic)
            }
        }
    }

    /// Whether the bracket at the current token holds an index range (a `..` inside it),
    /// rather than a unit: `coord x[1 .. N] [m]`.
    fn at_index_range(&self) -> bool {
        if !self.at(&TokenKind::LBracket) {
            return false;
        }
        let mut depth = 0usize;
        for token in &self.tokens[self.pos..] {
            match token.kind {
                TokenKind::LBracket | TokenKind::LParen => depth += 1,
                TokenKind::RBracket | TokenKind::RParen => {
                    depth = depth.saturating_sub(1);
                    if depth == 0 {
                        return false;
                    }
                }
                TokenKind::DotDot if depth == 1 => return true,
                TokenKind::Newline | TokenKind::Eof => return false,
                _ => {}
            }
        }
        false
    }

    /// `[A .. B]` or `[VAR in A .. B]` after the name of an indexed family.
    fn index_range(&mut self) -> PResult<IndexRange> {
        let open = self.expect(&TokenKind::LBracket, "`[`")?;
        let var = if matches!(self.peek(), TokenKind::Ident(_))
            && matches!(self.peek_at(1), TokenKind::Ident(word) if word == "in")
        {
            let var = self.name("the index variable")?;
            self.bump();
            Some(var)
        } else {
            None
        };
        let lower = self.expr()?;
        self.expect(
            &TokenKind::DotDot,
            "`..` between the first and the last index",
        )?;
        let upper = self.expr()?;
        let close = self.close_bracket(open)?;
        Ok(IndexRange {
            var,
            lower,
            upper,
            span: open.to(close),
        })
    }

    /// The `]` that closes the bracket opened at `open`.
    fn close_bracket(&mut self, open: Span) -> PResult<Span> {
        if self.at(&TokenKind::RBracket) {
            return Ok(self.bump().span);
        }
        let diagnostic = if matches!(self.peek(), TokenKind::Newline | TokenKind::Eof) {
            Diagnostic::error("unclosed `[`", open, "this `[` is not closed")
                .with_secondary(self.span(), "expected `]` here")
        } else {
            self.unexpected("`]`")
                .with_secondary(open, "to close this `[`")
        };
        Err(diagnostic)
    }

    fn field(&mut self) -> PResult<StmtKind> {
        let name = self.declared_name("a field name")?;
        self.expect(
            &TokenKind::LParen,
            "`(` and the field's domain, as in `w(x in 0 .. L)`",
        )?;
        let var = self.name("the field's spatial variable")?;
        if !self.at_word("in") {
            return Err(self.unexpected("`in`, as in `w(x in 0 .. L)`"));
        }
        self.bump();
        let lower = self.expr()?;
        self.expect(&TokenKind::DotDot, "`..` between the domain's bounds")?;
        let upper = self.expr()?;
        self.expect(&TokenKind::RParen, "`)` after the field's domain")?;
        let unit = self.unit()?;
        let basis = if self.at_word("basis") {
            let start = self.bump().span;
            let basis = self.name("a basis name (`cantilever` or `polynomial`)")?;
            if !self.at_word("modes") {
                return Err(self.unexpected("`modes` and the number of modes"));
            }
            self.bump();
            let modes = self.expr()?;
            let mut end = modes.span;
            let quasi_static_above = if self.at_word("quasi_static") {
                self.bump();
                if !self.at_word("above") {
                    return Err(self.unexpected(
                        "`above` and a mode number, as in `modes 32 quasi_static above 4`",
                    ));
                }
                self.bump();
                let above = self.expr()?;
                end = above.span;
                Some(above)
            } else {
                None
            };
            Some(BasisClause {
                basis,
                span: start.to(end),
                modes,
                quasi_static_above,
            })
        } else {
            None
        };
        let description = self.description();
        Ok(StmtKind::Field {
            name,
            var,
            lower,
            upper,
            unit,
            basis,
            description,
        })
    }

    fn description(&mut self) -> Option<StrLit> {
        match self.peek().clone() {
            TokenKind::Str(value) => Some(StrLit {
                value,
                span: self.bump().span,
            }),
            _ => None,
        }
    }

    /// A description and an `allow units` clause, in either order.
    fn description_and_allow(&mut self) -> PResult<(Option<StrLit>, Option<AllowUnits>)> {
        let mut description = self.description();
        let allow = self.allow_units()?;
        if description.is_none() {
            description = self.description();
        }
        Ok((description, allow))
    }

    fn allow_units(&mut self) -> PResult<Option<AllowUnits>> {
        if !self.at_word("allow") {
            return Ok(None);
        }
        let start = self.bump().span;
        if !self.at_word("units") {
            return Err(self.unexpected("`units` after `allow`"));
        }
        self.bump();
        let Some(reason) = self.description() else {
            return Err(self
                .unexpected("the reason as a string")
                .with_help("say why the units may disagree: `allow units \"reason\"`"));
        };
        Ok(Some(AllowUnits {
            span: start.to(reason.span),
            reason,
        }))
    }

    fn unit(&mut self) -> PResult<Option<UnitAnn>> {
        if !self.at(&TokenKind::LBracket) {
            return Ok(None);
        }
        let open = self.bump().span;
        while !matches!(
            self.peek(),
            TokenKind::RBracket | TokenKind::Newline | TokenKind::Eof
        ) {
            self.bump();
        }
        if !self.at(&TokenKind::RBracket) {
            return Err(Diagnostic::error(
                "unclosed unit: expected `]`",
                open.to(Span::new(self.prev_end(), self.prev_end())),
                "this `[` is not closed",
            ));
        }
        let close = self.bump().span;
        let span = Span::new(open.end, close.start);
        let text = self.source[span.start..span.end].to_string();
        Ok(Some(UnitAnn { text, span }))
    }

    pub(crate) fn expr(&mut self) -> PResult<Expr> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            self.depth -= 1;
            return Err(too_deep(self.span()));
        }
        let result = self.additive();
        self.depth -= 1;
        result
    }

    fn binary(&mut self, op: BinOp, lhs: Expr, rhs: Expr) -> PResult<Expr> {
        self.count_operation(lhs.span.to(rhs.span))?;
        Ok(binary_node(op, lhs, rhs))
    }

    fn additive(&mut self) -> PResult<Expr> {
        self.chain(
            |p| match p.peek() {
                TokenKind::Plus => Some(BinOp::Add),
                TokenKind::Minus => Some(BinOp::Sub),
                _ => None,
            },
            Self::multiplicative,
        )
    }

    fn multiplicative(&mut self) -> PResult<Expr> {
        self.chain(
            |p| match p.peek() {
                TokenKind::Star => Some(BinOp::Mul),
                TokenKind::Slash => Some(BinOp::Div),
                _ => None,
            },
            Self::unary,
        )
    }

    /// A left-associative chain `a op b op c ...` of operands parsed by `operand` and
    /// operators recognised by `operator`, read iteratively (no recursion per operand).
    fn chain(
        &mut self,
        operator: impl Fn(&Self) -> Option<BinOp>,
        operand: impl Fn(&mut Self) -> PResult<Expr>,
    ) -> PResult<Expr> {
        let first = operand(self)?;
        let mut rest: Vec<(BinOp, Expr)> = Vec::new();
        while let Some(op) = operator(self) {
            self.bump();
            let rhs = operand(self)?;
            self.count_operation(first.span.to(rhs.span))?;
            rest.push((op, rhs));
        }
        if rest.len() + 1 < BALANCE_FROM {
            let mut lhs = first;
            for (op, rhs) in rest {
                lhs = binary_node(op, lhs, rhs);
            }
            return Ok(lhs);
        }
        Ok(balanced(first, rest))
    }

    /// Counts one operator of the statement against [`MAX_OPERATIONS`].
    fn count_operation(&mut self, span: Span) -> PResult<()> {
        self.operations += 1;
        if self.operations > MAX_OPERATIONS {
            return Err(Diagnostic::error(
                format!("expression too long: more than {MAX_OPERATIONS} operators"),
                span,
                "in this statement",
            )
            .with_help("split it into named parts with `let`, or into repeated statements (repeats of an energy add up)"));
        }
        Ok(())
    }

    fn unary(&mut self) -> PResult<Expr> {
        if self.at(&TokenKind::Minus) {
            let start = self.bump().span;
            self.depth += 1;
            if self.depth > MAX_DEPTH {
                self.depth -= 1;
                return Err(too_deep(start));
            }
            let inner = self.unary();
            self.depth -= 1;
            let inner = inner?;
            let span = start.to(inner.span);
            return Ok(Expr {
                kind: ExprKind::Neg(Box::new(inner)),
                span,
            });
        }
        self.power()
    }

    fn power(&mut self) -> PResult<Expr> {
        let base = self.postfix()?;
        if !self.at(&TokenKind::Caret) {
            return Ok(base);
        }
        self.bump();
        // The exponent is a unary expression, so `a^-b` works and `a^b^c` is `a^(b^c)`.
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            self.depth -= 1;
            return Err(too_deep(self.span()));
        }
        let exponent = self.unary();
        self.depth -= 1;
        self.binary(BinOp::Pow, base, exponent?)
    }

    fn postfix(&mut self) -> PResult<Expr> {
        let mut expr = self.primary()?;
        if self.indexing
            && self.at(&TokenKind::LBracket)
            && let ExprKind::Name(name) = &expr.kind
        {
            let name = Ident {
                name: name.clone(),
                span: expr.span,
            };
            let open = self.bump().span;
            let index = self.expr()?;
            let close = self.close_bracket(open)?;
            expr = Expr {
                kind: ExprKind::Index {
                    name,
                    index: Box::new(index),
                },
                span: expr.span.to(close),
            };
        }
        while self.at(&TokenKind::LParen) {
            let open = self.bump().span;
            let mut args = Vec::new();
            if !self.at(&TokenKind::RParen) {
                loop {
                    args.push(self.expr()?);
                    if self.at(&TokenKind::Comma) {
                        self.bump();
                    } else {
                        break;
                    }
                }
            }
            let close = self.close_paren(open)?;
            let span = expr.span.to(close);
            expr = Expr {
                kind: ExprKind::Call {
                    func: Box::new(expr),
                    args,
                },
                span,
            };
        }
        Ok(expr)
    }

    fn close_paren(&mut self, open: Span) -> PResult<Span> {
        if self.at(&TokenKind::RParen) {
            return Ok(self.bump().span);
        }
        let mut diagnostic = self.unexpected("`)`");
        if matches!(self.peek(), TokenKind::Newline | TokenKind::Eof) {
            diagnostic = Diagnostic::error("unclosed `(`", open, "this `(` is not closed")
                .with_secondary(self.span(), "expected `)` here");
        } else {
            diagnostic = diagnostic.with_secondary(open, "to close this `(`");
        }
        Err(diagnostic)
    }

    fn primary(&mut self) -> PResult<Expr> {
        let span = self.span();
        match self.peek().clone() {
            TokenKind::Number(text) => {
                self.bump();
                Ok(Expr {
                    kind: ExprKind::Number(text),
                    span,
                })
            }
            TokenKind::Ident(name)
                if name == "integral" && self.peek_at(1) == &TokenKind::LParen =>
            {
                self.bump();
                self.integral(span)
            }
            TokenKind::Ident(name) if name == "sum" && self.peek_at(1) == &TokenKind::LParen => {
                self.bump();
                self.sum(span)
            }
            TokenKind::Ident(name) if is_keyword(name.as_str()) => Err(Diagnostic::error(
                format!("expected an expression, found keyword `{name}`"),
                span,
                "a keyword cannot be used in an expression",
            )),
            TokenKind::Ident(name) => {
                self.bump();
                Ok(Expr {
                    kind: ExprKind::Name(name),
                    span,
                })
            }
            TokenKind::LParen => {
                self.bump();
                let inner = self.expr()?;
                let close = self.close_paren(span)?;
                Ok(Expr {
                    kind: ExprKind::Paren(Box::new(inner)),
                    span: span.to(close),
                })
            }
            TokenKind::Plus => Err(self
                .unexpected("an expression")
                .with_help("there is no unary `+`: leave it out")),
            _ => Err(self.unexpected("an expression")),
        }
    }

    fn integral(&mut self, start: Span) -> PResult<Expr> {
        let open = self.bump().span;
        let integrand = self.expr()?;
        self.expect(&TokenKind::Comma, "`,` and the integration variable")?;
        let var = self.name("the integration variable")?;
        let bounds = if self.at(&TokenKind::Eq) {
            self.bump();
            let lower = self.expr()?;
            self.expect(&TokenKind::DotDot, "`..` between the bounds")?;
            let upper = self.expr()?;
            Some((Box::new(lower), Box::new(upper)))
        } else {
            None
        };
        let close = self.close_paren(open)?;
        Ok(Expr {
            kind: ExprKind::Integral {
                integrand: Box::new(integrand),
                var,
                bounds,
            },
            span: start.to(close),
        })
    }

    /// `sum(VAR in A .. B, E)`, after `sum`.
    fn sum(&mut self, start: Span) -> PResult<Expr> {
        let open = self.bump().span;
        let form =
            "a sum is written `sum(i in A .. B, E)`: E summed over the whole numbers i from A to B";
        let var = self
            .name("the index variable")
            .map_err(|d| d.with_help(form))?;
        if !self.at_word("in") {
            return Err(self.unexpected("`in`").with_help(form));
        }
        self.bump();
        let lower = self.expr()?;
        self.expect(
            &TokenKind::DotDot,
            "`..` between the first and the last index",
        )
        .map_err(|d| d.with_help(form))?;
        let upper = self.expr()?;
        self.expect(&TokenKind::Comma, "`,` and the summand")
            .map_err(|d| d.with_help(form))?;
        let body = self.expr()?;
        let close = self.close_paren(open)?;
        Ok(Expr {
            kind: ExprKind::Sum {
                var,
                lower: Box::new(lower),
                upper: Box::new(upper),
                body: Box::new(body),
            },
            span: start.to(close),
        })
    }

    /// After a lone expression: anything but the end is an error.
    pub(crate) fn finish_expr(&mut self) -> PResult<()> {
        while self.at(&TokenKind::Newline) {
            self.bump();
        }
        if self.at(&TokenKind::Eof) {
            Ok(())
        } else {
            Err(self.unexpected("the end of the expression"))
        }
    }
}

/// The error for nesting beyond [`MAX_DEPTH`], at `span`.
fn too_deep(span: Span) -> Diagnostic {
    Diagnostic::error(
        "expression nested too deeply",
        span,
        format!("more than {MAX_DEPTH} levels of nesting here"),
    )
    .with_help("name inner parts with `let`, or remove redundant parentheses")
}

/// The node `lhs op rhs`, spanning both.
fn binary_node(op: BinOp, lhs: Expr, rhs: Expr) -> Expr {
    let span = lhs.span.to(rhs.span);
    Expr {
        kind: ExprKind::Binary(op, Box::new(lhs), Box::new(rhs)),
        span,
    }
}

/// The chain `first op₁ t₁ op₂ t₂ …` (left-associative, operators of one precedence level) as
/// a balanced tree of the same value, of depth about log₂ of its length, so that a sum of
/// 100 000 terms does not become a tree 100 000 deep.
///
/// The chain is split in the middle: `L opₖ R`, where `L` is the chain before the k-th
/// operator and `R` the chain after it. Because `a − (b − c) = a − b + c` and
/// `a / (b / c) = a / b * c`, the operators inside `R` are flipped (`+` ↔ `−`, `*` ↔ `/`)
/// when `opₖ` is `−` or `/`. Recursion depth is the tree's depth (logarithmic).
fn balanced(first: Expr, rest: Vec<(BinOp, Expr)>) -> Expr {
    /// The chain `first rest…` with every operator of `rest` flipped when `flip`.
    fn build(first: Expr, mut rest: Vec<(BinOp, Expr)>, flip: bool) -> Expr {
        let op_of = |op: BinOp| if flip { flipped(op) } else { op };
        match rest.len() {
            0 => first,
            1 => {
                let (op, rhs) = rest.pop().expect("one operand");
                binary_node(op_of(op), first, rhs)
            }
            n => {
                let right = rest.split_off(n / 2);
                let left = build(first, rest, flip);
                let mut right = right.into_iter();
                let (op, head) = right.next().expect("the right half is not empty");
                let op = op_of(op);
                let inverse = matches!(op, BinOp::Sub | BinOp::Div);
                // Inside the right operand of `−` or `/`, the operators read the other way
                // round; a flip inside a flip cancels.
                let right = build(head, right.collect(), flip != inverse);
                binary_node(op, left, right)
            }
        }
    }
    build(first, rest, false)
}

/// The operator of the same level that undoes `op`: `+` ↔ `−`, `*` ↔ `/`.
fn flipped(op: BinOp) -> BinOp {
    match op {
        BinOp::Add => BinOp::Sub,
        BinOp::Sub => BinOp::Add,
        BinOp::Mul => BinOp::Div,
        BinOp::Div => BinOp::Mul,
        BinOp::Pow => BinOp::Pow,
    }
}
