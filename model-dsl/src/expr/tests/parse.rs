//! A test-only recursive-descent parser for the model language's expression grammar, so that
//! printing can be checked by round trips without depending on the real parser:
//!
//! ```text
//! expr    := term (('+' | '-') term)*
//! term    := unary (('*' | '/') unary)*
//! unary   := '-' unary | power
//! power   := primary ('^' unary)?          (right-associative, binds tighter than unary '-')
//! primary := number | 'pi' | ident | ident '(' expr (',' expr)* ')' | '(' expr ')'
//! ```
//!
//! Identifiers are looked up by name among the pool's symbols (the first with that name).

use crate::expr::{ExprId, ExprPool, Func};

pub(super) fn parse(pool: &mut ExprPool, text: &str) -> Result<ExprId, String> {
    let mut parser = Parser {
        pool,
        chars: text.chars().collect(),
        pos: 0,
    };
    let e = parser.expr()?;
    parser.skip_space();
    if parser.pos != parser.chars.len() {
        return Err(format!("trailing input at {} in `{text}`", parser.pos));
    }
    Ok(e)
}

struct Parser<'a> {
    pool: &'a mut ExprPool,
    chars: Vec<char>,
    pos: usize,
}

impl Parser<'_> {
    fn skip_space(&mut self) {
        while self.chars.get(self.pos).is_some_and(|c| c.is_whitespace()) {
            self.pos += 1;
        }
    }

    fn peek(&mut self) -> Option<char> {
        self.skip_space();
        self.chars.get(self.pos).copied()
    }

    fn eat(&mut self, c: char) -> bool {
        if self.peek() == Some(c) {
            self.pos += 1;
            true
        } else {
            false
        }
    }

    fn expr(&mut self) -> Result<ExprId, String> {
        let mut acc = self.term()?;
        loop {
            if self.eat('+') {
                let t = self.term()?;
                acc = self.pool.add(acc, t);
            } else if self.eat('-') {
                let t = self.term()?;
                acc = self.pool.sub(acc, t);
            } else {
                return Ok(acc);
            }
        }
    }

    fn term(&mut self) -> Result<ExprId, String> {
        let mut acc = self.unary()?;
        loop {
            if self.eat('*') {
                let t = self.unary()?;
                acc = self.pool.mul(acc, t);
            } else if self.eat('/') {
                let t = self.unary()?;
                acc = self.pool.div(acc, t);
            } else {
                return Ok(acc);
            }
        }
    }

    fn unary(&mut self) -> Result<ExprId, String> {
        if self.eat('-') {
            let e = self.unary()?;
            return Ok(self.pool.neg(e));
        }
        self.power()
    }

    fn power(&mut self) -> Result<ExprId, String> {
        let base = self.primary()?;
        if self.eat('^') {
            let exponent = self.unary()?;
            return Ok(self.pool.pow(base, exponent));
        }
        Ok(base)
    }

    fn primary(&mut self) -> Result<ExprId, String> {
        let Some(c) = self.peek() else {
            return Err("unexpected end".into());
        };
        if self.eat('(') {
            let e = self.expr()?;
            return if self.eat(')') {
                Ok(e)
            } else {
                Err(format!("expected `)` at {}", self.pos))
            };
        }
        if c.is_ascii_digit() || c == '.' {
            return self.number();
        }
        if c.is_alphabetic() || c == '_' {
            let start = self.pos;
            while self
                .chars
                .get(self.pos)
                .is_some_and(|c| c.is_alphanumeric() || *c == '_')
            {
                self.pos += 1;
            }
            let name: String = self.chars[start..self.pos].iter().collect();
            if self.eat('(') {
                let mut args = vec![self.expr()?];
                while self.eat(',') {
                    args.push(self.expr()?);
                }
                if !self.eat(')') {
                    return Err(format!("expected `)` after arguments of `{name}`"));
                }
                if name == "sqrt" && args.len() == 1 {
                    return Ok(self.pool.sqrt(args[0]));
                }
                let f = Func::from_name(&name).ok_or(format!("unknown function `{name}`"))?;
                if args.len() != f.arity() {
                    return Err(format!("`{name}` takes {} arguments", f.arity()));
                }
                return Ok(self.pool.call(f, &args));
            }
            if name == "pi" {
                return Ok(self.pool.pi());
            }
            let s = self
                .pool
                .symbols()
                .find(|&s| self.pool.symbol_name(s) == name)
                .ok_or(format!("unknown symbol `{name}`"))?;
            return Ok(self.pool.sym(s));
        }
        Err(format!("unexpected `{c}` at {}", self.pos))
    }

    fn number(&mut self) -> Result<ExprId, String> {
        let start = self.pos;
        let digits = |p: &mut Self| {
            while p.chars.get(p.pos).is_some_and(|c| c.is_ascii_digit()) {
                p.pos += 1;
            }
        };
        digits(self);
        let mut is_float = false;
        if self.chars.get(self.pos) == Some(&'.') {
            is_float = true;
            self.pos += 1;
            digits(self);
        }
        if self
            .chars
            .get(self.pos)
            .is_some_and(|&c| c == 'e' || c == 'E')
        {
            is_float = true;
            self.pos += 1;
            if self
                .chars
                .get(self.pos)
                .is_some_and(|&c| c == '+' || c == '-')
            {
                self.pos += 1;
            }
            digits(self);
        }
        let text: String = self.chars[start..self.pos].iter().collect();
        if is_float {
            let x: f64 = text
                .parse()
                .map_err(|e| format!("bad number `{text}`: {e}"))?;
            Ok(self.pool.float(x))
        } else {
            let n: i64 = text
                .parse()
                .map_err(|e| format!("bad number `{text}`: {e}"))?;
            Ok(self.pool.int(n))
        }
    }
}
