//! A readable text summary of a resolved model (for snapshots, `check` output and debugging).

use std::fmt::Write;

use super::model::*;

impl ResolvedModel {
    /// Prints `e` in the source language, with the model's names.
    pub fn expr_to_string(&self, e: &RExpr) -> String {
        let mut out = String::new();
        self.write_expr(&mut out, e, 0);
        out
    }

    fn write_expr(&self, out: &mut String, e: &RExpr, parent: u8) {
        // Precedences: 1 sum, 2 product, 3 unary minus, 4 power, 5 atoms.
        let prec = match &e.kind {
            RExprKind::Binary(BinOp::Add | BinOp::Sub, ..) => 1,
            RExprKind::Binary(BinOp::Mul | BinOp::Div, ..) => 2,
            RExprKind::Neg(_) => 3,
            RExprKind::Binary(BinOp::Pow, ..) => 4,
            _ => 5,
        };
        let bracket = prec < parent;
        if bracket {
            out.push('(');
        }
        match &e.kind {
            RExprKind::Num(_, text) => out.push_str(text),
            RExprKind::Pi => out.push_str("pi"),
            RExprKind::Time => out.push('t'),
            RExprKind::Param(i) => out.push_str(&self.params[*i].name),
            RExprKind::Let(i) => out.push_str(&self.lets[*i].name),
            RExprKind::Coord(i) => out.push_str(&self.coords[*i].name),
            RExprKind::State(i) => out.push_str(&self.states[*i].name),
            RExprKind::Algebraic(i) => out.push_str(&self.algebraics[*i].name),
            RExprKind::Field(f) => out.push_str(&self.fields[*f].name),
            RExprKind::SpaceVar(f) => out.push_str(&self.fields[*f].var),
            RExprKind::Der(inner) => {
                out.push_str("der(");
                self.write_expr(out, inner, 0);
                out.push(')');
            }
            RExprKind::Dx(inner, n) => {
                out.push_str("dx(");
                self.write_expr(out, inner, 0);
                if *n != 1 {
                    let _ = write!(out, ", {n}");
                }
                out.push(')');
            }
            RExprKind::At(term, point) => {
                self.write_expr(out, term, 5);
                out.push('(');
                self.write_expr(out, point, 0);
                out.push(')');
            }
            RExprKind::Integral(inner, f) => {
                out.push_str("integral(");
                self.write_expr(out, inner, 0);
                let _ = write!(out, ", {})", self.fields[*f].var);
            }
            RExprKind::Neg(inner) => {
                out.push('-');
                self.write_expr(out, inner, 3);
            }
            RExprKind::Binary(op, a, b) => {
                let (left, right) = match op {
                    // Left associative: the right operand of `-` and `/` needs brackets at
                    // equal precedence.
                    BinOp::Add | BinOp::Mul => (prec, prec),
                    BinOp::Sub | BinOp::Div => (prec, prec + 1),
                    // Right associative, tighter than unary minus on the left.
                    BinOp::Pow => (5, 3),
                };
                self.write_expr(out, a, left);
                match op {
                    BinOp::Pow => out.push('^'),
                    _ => {
                        let _ = write!(out, " {} ", op.symbol());
                    }
                }
                self.write_expr(out, b, right);
            }
            RExprKind::Call(builtin, args) => {
                out.push_str(builtin.name());
                out.push('(');
                for (i, arg) in args.iter().enumerate() {
                    if i > 0 {
                        out.push_str(", ");
                    }
                    self.write_expr(out, arg, 0);
                }
                out.push(')');
            }
        }
        if bracket {
            out.push(')');
        }
    }

    /// `e` printed as by [`expr_to_string`](Self::expr_to_string), broken before the `+`/`-`
    /// of its outermost sums into lines of at most 100 columns (it begins at column `start`;
    /// continuation lines are indented by four spaces, as a model file would be written).
    fn wrapped(&self, start: usize, e: &RExpr) -> String {
        crate::expr::wrap_text(&self.expr_to_string(e), start, 4, 100)
    }

    /// A compact, readable summary: every declaration with its unit, every energy with its
    /// inferred unit, in the model's order.
    pub fn summary(&self) -> String {
        let mut out = String::new();
        let desc =
            |d: &Option<String>| d.as_ref().map(|d| format!("  \"{d}\"")).unwrap_or_default();
        let _ = writeln!(out, "model {}{}", self.name, desc(&self.description));
        if !self.params.is_empty() {
            let _ = writeln!(out, "params:");
            for p in &self.params {
                let _ = writeln!(
                    out,
                    "  {} = {} [{}]{}",
                    p.name,
                    p.value,
                    p.unit,
                    desc(&p.description)
                );
            }
        }
        if !self.lets.is_empty() {
            let _ = writeln!(out, "lets (dependency order):");
            for (i, l) in self.lets.iter().enumerate() {
                let input = if self.inputs.contains(&i) {
                    "input "
                } else {
                    ""
                };
                let allow = l
                    .allow_units
                    .as_ref()
                    .map(|r| format!("  allow units \"{r}\""))
                    .unwrap_or_default();
                let prefix = format!("  {input}{} [{}] = ", l.name, l.unit);
                let text = self.wrapped(prefix.chars().count(), &l.expr);
                let _ = writeln!(out, "{prefix}{text}{allow}");
            }
        }
        if !self.coords.is_empty() {
            let _ = writeln!(out, "coordinates:");
            for c in &self.coords {
                let kind = match c.kind {
                    CoordKind::Mechanical => "coord",
                    CoordKind::Charge => "charge",
                };
                let _ = writeln!(
                    out,
                    "  {kind} {} [{}] = {}, der = {}{}",
                    c.name,
                    c.unit,
                    self.expr_to_string(&c.init),
                    self.expr_to_string(&c.init_rate),
                    desc(&c.description)
                );
            }
        }
        for f in &self.fields {
            let basis = f.basis.name();
            let quasi_static = f
                .quasi_static_above
                .map(|k| format!(" quasi_static above {k}"))
                .unwrap_or_default();
            let _ = writeln!(
                out,
                "field {}({} in {} .. {} [{}]) [{}] basis {basis} modes {}{quasi_static}{}",
                f.name,
                f.var,
                self.expr_to_string(&f.lower),
                self.expr_to_string(&f.upper),
                f.var_unit,
                f.unit,
                f.modes,
                desc(&f.description)
            );
        }
        for (word, list) in [("state", &self.states), ("algebraic", &self.algebraics)] {
            for e in list {
                let _ = writeln!(
                    out,
                    "{word} {} [{}] = {}{}",
                    e.name,
                    e.unit,
                    self.expr_to_string(&e.init),
                    desc(&e.description)
                );
            }
        }
        for e in &self.energies {
            let allow = e
                .allow_units
                .as_ref()
                .map(|r| format!("  allow units \"{r}\""))
                .unwrap_or_default();
            let prefix = format!("{} [{}] = ", e.kind.keyword(), e.expr.unit);
            let text = self.wrapped(prefix.chars().count(), &e.expr);
            let _ = writeln!(out, "{prefix}{text}{allow}");
        }
        for (word, list) in [("force", &self.forces), ("voltage", &self.voltages)] {
            for g in list {
                let allow = g
                    .allow_units
                    .as_ref()
                    .map(|r| format!("  allow units \"{r}\""))
                    .unwrap_or_default();
                let prefix = format!("{word} {} [{}] = ", self.coords[g.coord].name, g.expr.unit);
                let text = self.wrapped(prefix.chars().count(), &g.expr);
                let _ = writeln!(out, "{prefix}{text}{allow}");
            }
        }
        for e in &self.equations {
            let label = e
                .label
                .as_ref()
                .map(|l| format!("{l}: "))
                .unwrap_or_default();
            let allow = e
                .allow_units
                .as_ref()
                .map(|r| format!("  allow units \"{r}\""))
                .unwrap_or_default();
            let _ = writeln!(
                out,
                "equation {label}[{}] {} = {}{allow}",
                e.lhs.unit,
                self.expr_to_string(&e.lhs),
                self.expr_to_string(&e.rhs)
            );
        }
        for o in &self.outputs {
            let _ = writeln!(
                out,
                "output {} [{}] = {}{}",
                o.name,
                o.unit,
                self.expr_to_string(&o.expr),
                desc(&o.description)
            );
        }
        for w in &self.events {
            let resets: Vec<String> = w
                .resets
                .iter()
                .map(|r| {
                    let target = match r.target {
                        ResetTarget::Coord(i) => self.coords[i].name.clone(),
                        ResetTarget::Rate(i) => format!("der({})", self.coords[i].name),
                        ResetTarget::State(i) => self.states[i].name.clone(),
                    };
                    format!("reinit {target} = {}", self.expr_to_string(&r.value))
                })
                .collect();
            let _ = writeln!(
                out,
                "when [{}] {} {} {}: {}",
                w.lhs.unit,
                self.expr_to_string(&w.lhs),
                if w.greater { ">" } else { "<" },
                self.expr_to_string(&w.rhs),
                resets.join(", ")
            );
        }
        if let Some((lo, hi)) = self.variants {
            let _ = writeln!(out, "variants modes = {lo} .. {hi}");
        }
        out
    }
}
