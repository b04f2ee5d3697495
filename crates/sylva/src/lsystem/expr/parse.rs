//! The parser of the textbook dialect's expressions: recursive descent over
//! one expression in a line, typed (numbers and truth values), constant
//! folded, then compiled into [`Num`] and [`Cond`].

use super::*;

/// The recursive-descent parser of one expression in a line.
pub struct Parser<'a, 'n> {
    line: &'a str,
    pos: usize,
    end: usize,
    depth: usize,
    names: &'n dyn Fn(&str) -> Option<Name>,
}

type Parsed = Result<(Ast, Ty), ExprError>;

impl<'a, 'n> Parser<'a, 'n> {
    /// A parser of `line[start..end]`, resolving names with `names`.
    pub fn new(
        line: &'a str,
        start: usize,
        end: usize,
        names: &'n dyn Fn(&str) -> Option<Name>,
    ) -> Self {
        Parser {
            line,
            pos: start,
            end,
            depth: 0,
            names,
        }
    }

    fn column(&self, byte: usize) -> usize {
        self.line[..byte.min(self.line.len())].chars().count() + 1
    }

    fn err<T>(&self, byte: usize, message: impl Into<String>) -> Result<T, ExprError> {
        Err(ExprError {
            column: self.column(byte),
            message: message.into(),
        })
    }

    fn skip_ws(&mut self) {
        while self.pos < self.end && self.line.as_bytes()[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
    }

    fn peek(&mut self) -> Option<u8> {
        self.skip_ws();
        (self.pos < self.end).then(|| self.line.as_bytes()[self.pos])
    }

    fn eat(&mut self, s: &str) -> bool {
        self.skip_ws();
        if self.line[self.pos..self.end].starts_with(s) {
            self.pos += s.len();
            true
        } else {
            false
        }
    }

    fn rest_excerpt(&self) -> String {
        let end = self.line[self.pos..self.end]
            .char_indices()
            .nth(1)
            .map_or(self.end, |(k, _)| self.pos + k);
        excerpt(&self.line[self.pos..end])
    }

    /// Parses the whole range as a number expression.
    pub fn number(mut self) -> Result<Num, ExprError> {
        let start = self.pos;
        let (ast, ty) = self.whole()?;
        if ty != Ty::Num {
            return self.err(start, "expected a number, found a condition (true/false)");
        }
        Ok(compile_num(ast))
    }

    /// Parses the whole range as a condition.
    pub fn condition(mut self) -> Result<Cond, ExprError> {
        self.skip_ws();
        let start = self.pos;
        let (ast, ty) = self.whole()?;
        if ty != Ty::Bool {
            return self.err(
                start,
                "a condition must be a comparison or logic (`l > 1`, `a && b`), not a number",
            );
        }
        Ok(compile_cond(ast))
    }

    /// Parses the whole range as a constant number (defines, numbers, functions).
    pub fn constant(self) -> Result<f64, ExprError> {
        let start = self.pos;
        let line = self.line;
        match self.number()? {
            Num::Const(c) => Ok(c),
            _ => Err(ExprError {
                column: line[..start].chars().count() + 1,
                message: "expected a constant (numbers and defines only, no rand())".into(),
            }),
        }
    }

    fn whole(&mut self) -> Parsed {
        self.skip_ws();
        if self.pos >= self.end {
            return self.err(self.pos, "expected an expression, found nothing");
        }
        let r = self.or()?;
        self.skip_ws();
        if self.pos < self.end {
            let found = self.rest_excerpt();
            return self.err(self.pos, format!("unexpected `{found}` in the expression"));
        }
        Ok(r)
    }

    fn nest(&mut self) -> Result<(), ExprError> {
        self.depth += 1;
        if self.depth > MAX_NESTING {
            return self.err(
                self.pos,
                format!("the expression nests deeper than {MAX_NESTING} levels"),
            );
        }
        Ok(())
    }

    pub(super) fn or(&mut self) -> Parsed {
        self.nest()?;
        let mut l = self.and()?;
        loop {
            let at = {
                self.skip_ws();
                self.pos
            };
            if !self.eat("||") {
                break;
            }
            let r = self.and()?;
            l = self.logic(Op::Or, l, r, at)?;
        }
        self.depth -= 1;
        Ok(l)
    }

    fn and(&mut self) -> Parsed {
        let mut l = self.cmp()?;
        loop {
            let at = {
                self.skip_ws();
                self.pos
            };
            if !self.eat("&&") {
                break;
            }
            let r = self.cmp()?;
            l = self.logic(Op::And, l, r, at)?;
        }
        Ok(l)
    }

    fn logic(&self, op: Op, l: (Ast, Ty), r: (Ast, Ty), at: usize) -> Parsed {
        if l.1 != Ty::Bool || r.1 != Ty::Bool {
            let name = if op == Op::And { "&&" } else { "||" };
            return self.err(at, format!("`{name}` needs conditions on both sides"));
        }
        Ok((fold_bin(op, l.0, r.0), Ty::Bool))
    }

    fn cmp(&mut self) -> Parsed {
        let l = self.sum()?;
        self.skip_ws();
        let at = self.pos;
        let op = if self.eat("<=") {
            CmpOp::Le
        } else if self.eat(">=") {
            CmpOp::Ge
        } else if self.eat("==") {
            CmpOp::Eq
        } else if self.eat("!=") {
            CmpOp::Ne
        } else if self.eat("<") {
            CmpOp::Lt
        } else if self.eat(">") {
            CmpOp::Gt
        } else {
            return Ok(l);
        };
        let r = self.sum()?;
        if l.1 != Ty::Num || r.1 != Ty::Num {
            return self.err(at, "a comparison needs numbers on both sides");
        }
        let column = self.column(at) as u32;
        Ok((fold_bin(Op::Cmp { op, column }, l.0, r.0), Ty::Bool))
    }

    fn sum(&mut self) -> Parsed {
        let mut l = self.product()?;
        loop {
            let at = self.pos;
            let op = match self.peek() {
                Some(b'+') => Op::Add,
                Some(b'-') => Op::Sub,
                _ => break,
            };
            self.pos += 1;
            let r = self.product()?;
            l = (self.arith(op, l, r, at)?, Ty::Num);
        }
        Ok(l)
    }

    fn product(&mut self) -> Parsed {
        let mut l = self.unary()?;
        loop {
            self.skip_ws();
            let at = self.pos;
            let op = match self.peek() {
                Some(b'*') => Op::Mul,
                Some(b'/') => Op::Div {
                    column: self.column(at) as u32,
                },
                _ => break,
            };
            self.pos += 1;
            let r = self.unary()?;
            if matches!(op, Op::Div { .. }) && r.0.konst() == Some(0.0) {
                return self.err(at, "division by zero");
            }
            l = (self.arith(op, l, r, at)?, Ty::Num);
        }
        Ok(l)
    }

    fn arith(&self, op: Op, l: (Ast, Ty), r: (Ast, Ty), at: usize) -> Result<Ast, ExprError> {
        if l.1 != Ty::Num || r.1 != Ty::Num {
            return self.err(at, "arithmetic needs numbers, not conditions");
        }
        let folded = fold_bin(op, l.0, r.0);
        if let Some(c) = folded.konst() {
            if !c.is_finite() {
                return self.err(at, "the constant expression is not a finite number");
            }
        }
        Ok(folded)
    }

    fn unary(&mut self) -> Parsed {
        self.nest()?;
        self.skip_ws();
        let at = self.pos;
        let r = if self.eat("-") {
            let (a, t) = self.unary()?;
            if t != Ty::Num {
                return self.err(at, "`-` needs a number");
            }
            (fold_un(Op::Neg, a), Ty::Num)
        } else if self.peek() == Some(b'!') && !self.line[self.pos..].starts_with("!=") {
            self.pos += 1;
            let (a, t) = self.unary()?;
            if t != Ty::Bool {
                return self.err(at, "`!` needs a condition");
            }
            (fold_un(Op::Not, a), Ty::Bool)
        } else if self.eat("+") {
            let (a, t) = self.unary()?;
            if t != Ty::Num {
                return self.err(at, "`+` needs a number");
            }
            (a, t)
        } else {
            self.power()?
        };
        self.depth -= 1;
        Ok(r)
    }

    fn power(&mut self) -> Parsed {
        let base = self.primary()?;
        self.skip_ws();
        let at = self.pos;
        if self.eat("^") {
            let exp = self.unary()?;
            return Ok((self.arith(Op::Pow, base, exp, at)?, Ty::Num));
        }
        Ok(base)
    }

    fn primary(&mut self) -> Parsed {
        self.skip_ws();
        let at = self.pos;
        let Some(c) = self.peek() else {
            return self.err(at, "expected a number, a name or `(`, found the end");
        };
        if c == b'(' {
            self.pos += 1;
            let inner = self.or()?;
            if !self.eat(")") {
                return self.err(self.pos, "expected `)`");
            }
            return Ok(inner);
        }
        if c.is_ascii_digit() || c == b'.' {
            return self.literal();
        }
        if c.is_ascii_alphabetic() || c == b'_' {
            let start = self.pos;
            while self.pos < self.end
                && (self.line.as_bytes()[self.pos].is_ascii_alphanumeric()
                    || self.line.as_bytes()[self.pos] == b'_')
            {
                self.pos += 1;
            }
            let name = &self.line[start..self.pos];
            if self.peek() == Some(b'(') {
                return self.call(name, start);
            }
            return match (self.names)(name) {
                Some(Name::Param(p)) => Ok((Ast::Param(p), Ty::Num)),
                Some(Name::Const(v)) => Ok((Ast::Const(v), Ty::Num)),
                None if function(name).is_some() => self.err(
                    start,
                    format!("`{name}` is a function: call it as `{name}(...)`"),
                ),
                None => self.err(
                    start,
                    format!(
                        "undefined name `{}` (not a parameter of the rule nor a define)",
                        excerpt(name)
                    ),
                ),
            };
        }
        let found = self.rest_excerpt();
        self.err(
            at,
            format!("expected a number, a name or `(`, found `{found}`"),
        )
    }

    fn literal(&mut self) -> Parsed {
        let start = self.pos;
        let b = self.line.as_bytes();
        while self.pos < self.end && (b[self.pos].is_ascii_digit() || b[self.pos] == b'.') {
            self.pos += 1;
        }
        if self.pos < self.end && (b[self.pos] == b'e' || b[self.pos] == b'E') {
            let mut k = self.pos + 1;
            if k < self.end && (b[k] == b'+' || b[k] == b'-') {
                k += 1;
            }
            if k < self.end && b[k].is_ascii_digit() {
                while k < self.end && b[k].is_ascii_digit() {
                    k += 1;
                }
                self.pos = k;
            }
        }
        let text = &self.line[start..self.pos];
        match text.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok((Ast::Const(v), Ty::Num)),
            Ok(_) => self.err(
                start,
                format!("`{}` is too large for a number", excerpt(text)),
            ),
            Err(_) => self.err(start, format!("`{}` is not a number", excerpt(text))),
        }
    }

    fn call(&mut self, name: &str, at: usize) -> Parsed {
        let Some(f) = function(name) else {
            return self.err(at, format!("unknown function `{}`", excerpt(name)));
        };
        self.nest()?;
        self.eat("(");
        let mut args = Vec::new();
        if !self.eat(")") {
            loop {
                let arg_at = {
                    self.skip_ws();
                    self.pos
                };
                let (a, t) = self.or()?;
                if t != Ty::Num {
                    return self.err(arg_at, format!("`{name}` takes numbers, not conditions"));
                }
                args.push(a);
                if self.eat(")") {
                    break;
                }
                if !self.eat(",") {
                    return self.err(self.pos, "expected `,` or `)` in the arguments");
                }
            }
        }
        self.depth -= 1;
        let (want, op): (&[usize], Op) = match f {
            Func::One(g) => (&[1], Op::F1(g)),
            Func::Two(g) => (&[2], Op::F2(g)),
            Func::Rand => (
                &[0, 2],
                if args.is_empty() {
                    Op::Rand
                } else {
                    Op::RandIn
                },
            ),
        };
        if !want.contains(&args.len()) {
            let want = match want {
                [1] => "1 argument".to_string(),
                [2] => "2 arguments".to_string(),
                _ => "0 or 2 arguments".to_string(),
            };
            return self.err(at, format!("`{name}` takes {want}, given {}", args.len()));
        }
        if op != Op::Rand && op != Op::RandIn && args.iter().all(|a| a.konst().is_some()) {
            let v: Vec<f64> = args.iter().filter_map(Ast::konst).collect();
            let c = match op {
                Op::F1(g) => g.apply(v[0]),
                Op::F2(g) => g.apply(v[0], v[1]),
                _ => unreachable!("rand is never folded"),
            };
            if !c.is_finite() {
                return self.err(
                    at,
                    format!("`{name}` of these constants is not a finite number"),
                );
            }
            return Ok((Ast::Const(c), Ty::Num));
        }
        Ok((Ast::Call(op, args), Ty::Num))
    }
}

pub(super) fn fold_un(op: Op, a: Ast) -> Ast {
    match (op, a.konst()) {
        (Op::Neg, Some(c)) => Ast::Const(-c),
        (Op::Not, Some(c)) => Ast::Const((c == 0.0) as u8 as f64),
        _ => Ast::Un(op, Box::new(a)),
    }
}

pub(super) fn fold_bin(op: Op, a: Ast, b: Ast) -> Ast {
    if let (Some(x), Some(y)) = (a.konst(), b.konst()) {
        let v = match op {
            Op::Add => x + y,
            Op::Sub => x - y,
            Op::Mul => x * y,
            Op::Div { .. } => x / y,
            Op::Pow => x.powf(y),
            Op::Cmp { op, .. } => op.apply(x, y) as u8 as f64,
            Op::And => (x != 0.0 && y != 0.0) as u8 as f64,
            Op::Or => (x != 0.0 || y != 0.0) as u8 as f64,
            _ => unreachable!("only binary operators are folded here"),
        };
        return Ast::Const(v);
    }
    Ast::Bin(op, Box::new(a), Box::new(b))
}

/// Recognises `p * a + b` shapes: a parameter under constant scaling and offsets.
pub(super) fn affine(ast: &Ast) -> Option<(u8, f64, f64)> {
    match ast {
        Ast::Param(p) => Some((*p, 1.0, 0.0)),
        Ast::Un(Op::Neg, a) => affine(a).map(|(p, m, c)| (p, -m, -c)),
        Ast::Bin(op, a, b) => {
            let (ka, kb) = (a.konst(), b.konst());
            match (op, ka, kb) {
                (Op::Mul, None, Some(k)) => affine(a).map(|(p, m, c)| (p, m * k, c * k)),
                (Op::Mul, Some(k), None) => affine(b).map(|(p, m, c)| (p, m * k, c * k)),
                (Op::Add, None, Some(k)) => affine(a).map(|(p, m, c)| (p, m, c + k)),
                (Op::Add, Some(k), None) => affine(b).map(|(p, m, c)| (p, m, c + k)),
                (Op::Sub, None, Some(k)) => affine(a).map(|(p, m, c)| (p, m, c - k)),
                (Op::Sub, Some(k), None) => affine(b).map(|(p, m, c)| (p, -m, k - c)),
                // Division by a constant is kept exact (x / k, not x * (1 / k)).
                (Op::Div { .. }, None, Some(1.0)) => affine(a),
                _ => None,
            }
        }
        _ => None,
    }
}

pub(super) fn compile_num(ast: Ast) -> Num {
    match ast {
        Ast::Const(c) => Num::Const(c),
        Ast::Param(p) => Num::Param(p),
        other => match affine(&other) {
            // Exact shapes only: `p * m` is `p * m + 0`, and `p + c` is `p * 1 + c`.
            Some((p, m, c)) if exact_affine(&other) => Num::Affine { p, mul: m, add: c },
            _ => Num::Code(code(other)),
        },
    }
}

/// True when evaluating the affine form gives exactly what the expression
/// gives: one multiplication and one addition in the expression's own order.
pub(super) fn exact_affine(ast: &Ast) -> bool {
    fn scaled(a: &Ast) -> bool {
        match a {
            Ast::Param(_) => true,
            Ast::Bin(Op::Mul, x, y) => {
                matches!(
                    (&**x, &**y),
                    (Ast::Param(_), Ast::Const(_)) | (Ast::Const(_), Ast::Param(_))
                )
            }
            _ => false,
        }
    }
    match ast {
        Ast::Bin(Op::Add, x, y) => match (&**x, &**y) {
            (s, Ast::Const(_)) | (Ast::Const(_), s) => scaled(s),
            _ => false,
        },
        // `p - c` is `p + (-c)` exactly.
        Ast::Bin(Op::Sub, x, y) => matches!(&**y, Ast::Const(_)) && scaled(x),
        other => scaled(other),
    }
}

pub(super) fn compile_cond(ast: Ast) -> Cond {
    if let Ast::Bin(Op::Cmp { op, .. }, a, b) = &ast {
        if let (Ast::Param(p), Ast::Const(c)) = (&**a, &**b) {
            return Cond::ParamCmp {
                p: *p,
                op: *op,
                c: *c,
            };
        }
    }
    if let Ast::Const(c) = ast {
        return Cond::Code(Code {
            ops: Box::new([Op::Const(c)]),
        });
    }
    Cond::Code(code(ast))
}

pub(super) fn code(ast: Ast) -> Code {
    fn emit(a: Ast, out: &mut Vec<Op>) {
        match a {
            Ast::Const(c) => out.push(Op::Const(c)),
            Ast::Param(p) => out.push(Op::Param(p)),
            Ast::Un(op, x) => {
                emit(*x, out);
                out.push(op);
            }
            Ast::Bin(op, x, y) => {
                emit(*x, out);
                emit(*y, out);
                out.push(op);
            }
            Ast::Call(op, args) => {
                for x in args {
                    emit(x, out);
                }
                out.push(op);
            }
        }
    }
    let mut ops = Vec::new();
    emit(ast, &mut ops);
    Code { ops: ops.into() }
}
