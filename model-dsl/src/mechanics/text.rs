//! Expressions written as text against a derived system's names.
//!
//! Tests transcribe equations from papers by hand, and tools ask for derived quantities by
//! formula; both need a model-language expression turned into a pool expression whose names
//! are the system's parameters, states and time. `der(x)` is the state named `der(x)` when
//! there is one (a velocity or current), and otherwise the rate y′ of the state `x`.

use crate::expr::{ExprId, ExprPool, Func};
use crate::mechanics::system::System;
use crate::rational::Rational;
use crate::syntax::ast::{BinOp, Expr, ExprKind};

/// Parses `text` and lowers it against the names of `system` (parameters, states, `t`, `pi`).
pub fn expr_from_text(system: &mut System, text: &str) -> Result<ExprId, String> {
    expr_from_text_with(system, text, &[])
}

/// [`expr_from_text`] with extra names standing for numeric constants (they take precedence
/// over the system's names), e.g. modal integrals in a hand transcription.
pub fn expr_from_text_with(
    system: &mut System,
    text: &str,
    constants: &[(&str, f64)],
) -> Result<ExprId, String> {
    let ast = crate::syntax::parse_expr(text).map_err(|d| {
        d.first()
            .map(|d| d.message.clone())
            .unwrap_or_else(|| "syntax error".to_string())
    })?;
    let System {
        pool,
        params,
        states,
        time,
        ..
    } = system;
    let mut lookup = |name: &str, pool: &mut ExprPool| -> Option<ExprId> {
        if name == "t" {
            return Some(pool.sym(*time));
        }
        if let Some(&(_, v)) = constants.iter().find(|(n, _)| *n == name) {
            return Some(pool.float(v));
        }
        if let Some(p) = params.iter().find(|p| p.name == name) {
            return Some(pool.sym(p.sym));
        }
        if let Some(s) = states.iter().find(|s| s.name == name) {
            return Some(pool.sym(s.y));
        }
        let inner = name.strip_prefix("der(")?.strip_suffix(')')?;
        let s = states.iter().find(|s| s.name == inner)?;
        Some(pool.sym(s.yp))
    };
    lower_ast(pool, &ast, &mut lookup)
}

/// Lowers a parsed expression; `lookup` resolves names, and `der(...)` by its printed text.
pub fn lower_ast(
    pool: &mut ExprPool,
    e: &Expr,
    lookup: &mut dyn FnMut(&str, &mut ExprPool) -> Option<ExprId>,
) -> Result<ExprId, String> {
    match &e.kind {
        ExprKind::Number(text) => match Rational::from_decimal(text) {
            Some(r) => Ok(pool.rational(r.num(), r.den())),
            None => {
                // As the checks of a model file: no infinity, and no zero for a literal that is
                // not zero (`1e-400`; `0e-400` is exact above).
                let value: f64 = text.parse().map_err(|_| format!("bad number `{text}`"))?;
                if !value.is_finite() {
                    Err(format!("number `{text}` is out of range"))
                } else if value == 0.0 {
                    Err(format!(
                        "number `{text}` is too small: it would be read as 0"
                    ))
                } else {
                    Ok(pool.float(value))
                }
            }
        },
        ExprKind::Name(name) if name == "pi" || name == "π" => Ok(pool.pi()),
        ExprKind::Name(name) => lookup(name, pool).ok_or_else(|| format!("unknown name `{name}`")),
        ExprKind::Neg(inner) => {
            let inner = lower_ast(pool, inner, lookup)?;
            Ok(pool.neg(inner))
        }
        ExprKind::Paren(inner) => lower_ast(pool, inner, lookup),
        ExprKind::Binary(op, a, b) => {
            let a = lower_ast(pool, a, lookup)?;
            let b = lower_ast(pool, b, lookup)?;
            Ok(match op {
                BinOp::Add => pool.add(a, b),
                BinOp::Sub => pool.sub(a, b),
                BinOp::Mul => pool.mul(a, b),
                BinOp::Div => pool.div(a, b),
                BinOp::Pow => pool.pow(a, b),
            })
        }
        ExprKind::Call { func, args } => {
            let name = match &func.kind {
                ExprKind::Name(n) => n.as_str(),
                _ => return Err(format!("`{func}` is not a function")),
            };
            if name == "der" {
                return lookup(&e.to_string(), pool).ok_or_else(|| format!("unknown rate `{e}`"));
            }
            let args = args
                .iter()
                .map(|a| lower_ast(pool, a, lookup))
                .collect::<Result<Vec<_>, _>>()?;
            match name {
                "sqrt" if args.len() == 1 => Ok(pool.sqrt(args[0])),
                "smooth_sign" if args.len() == 2 => {
                    let r = pool.div(args[0], args[1]);
                    Ok(pool.tanh(r))
                }
                _ => match Func::from_name(name) {
                    Some(f) if f.arity() == args.len() => Ok(pool.call(f, &args)),
                    _ => Err(format!(
                        "unknown function `{name}` of {} arguments",
                        args.len()
                    )),
                },
            }
        }
        ExprKind::Integral { .. } => Err("integrals are not allowed here".to_string()),
        ExprKind::Index { .. } => Err(format!("an indexed name `{e}` is not allowed here")),
        ExprKind::Sum { .. } => Err("sums are not allowed here".to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::lower_ast;
    use crate::expr::{ExprId, ExprPool};

    fn lower(pool: &mut ExprPool, text: &str) -> Result<ExprId, String> {
        let ast = crate::syntax::parse_expr(text).expect("an expression");
        lower_ast(pool, &ast, &mut |_, _| None)
    }

    #[test]
    fn literals_are_exact_floats_or_refused() {
        let mut pool = ExprPool::new();
        let zero = pool.zero();
        for text in ["0", "0e2000000000", "0.0e999999999", "0e-400"] {
            assert_eq!(lower(&mut pool, text), Ok(zero), "{text}");
        }
        let two_fifths = pool.rational(2, 5);
        assert_eq!(lower(&mut pool, "0.4"), Ok(two_fifths));
        assert_eq!(lower(&mut pool, "4e-1"), Ok(two_fifths));
        // Not exact in i64: the nearest float (a subnormal one too).
        let big = pool.float(1e19);
        assert_eq!(lower(&mut pool, "1e19"), Ok(big));
        let tiny = pool.float(1e-310);
        assert_eq!(lower(&mut pool, "1e-310"), Ok(tiny));
        assert_ne!(tiny, zero);
        // What no float represents is an error, not infinity or a silent zero.
        assert_eq!(
            lower(&mut pool, "1e400"),
            Err("number `1e400` is out of range".to_string())
        );
        assert_eq!(
            lower(&mut pool, "1e2000000000"),
            Err("number `1e2000000000` is out of range".to_string())
        );
        assert_eq!(
            lower(&mut pool, "1e-400"),
            Err("number `1e-400` is too small: it would be read as 0".to_string())
        );
    }
}
