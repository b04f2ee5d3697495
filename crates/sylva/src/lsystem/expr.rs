//! Expressions of the textbook dialect (`turtle: abop`): numbers, parameters
//! and defines, arithmetic, comparisons, logic, functions and `rand()`,
//! parsed once and compiled into a compact form that is evaluated per module
//! without strings, allocation or tree walks.
//!
//! Text -> [`Parser`] (recursive descent, typed: numbers and booleans) ->
//! constant folding -> [`Num`] (a constant, one parameter, `p * a + b`, or a
//! postfix [`Code`] on a small fixed stack) or [`Cond`] for conditions.
//! Trigonometric functions take and give degrees, as cpfg's do.

use super::modules::MAX_PARAMS;

/// The deepest nesting of parentheses, calls and operators an expression may have.
pub const MAX_NESTING: usize = 48;
/// Stack slots of the evaluator: enough for any expression within [`MAX_NESTING`].
const STACK: usize = MAX_NESTING + 8;

/// A one-argument function.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fn1 {
    /// Sine of degrees.
    Sin,
    /// Cosine of degrees.
    Cos,
    /// Tangent of degrees.
    Tan,
    /// Arc sine, in degrees.
    Asin,
    /// Arc cosine, in degrees.
    Acos,
    /// Arc tangent, in degrees.
    Atan,
    /// Square root.
    Sqrt,
    /// e to the power.
    Exp,
    /// Natural logarithm.
    Ln,
    /// Base-10 logarithm.
    Log10,
    /// Absolute value.
    Abs,
    /// Round down.
    Floor,
    /// Round up.
    Ceil,
}

/// A two-argument function.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fn2 {
    /// `atan2(y, x)` in degrees.
    Atan2,
    /// The smaller.
    Min,
    /// The larger.
    Max,
}

impl Fn1 {
    #[inline]
    fn apply(self, x: f64) -> f64 {
        match self {
            Fn1::Sin => x.to_radians().sin(),
            Fn1::Cos => x.to_radians().cos(),
            Fn1::Tan => x.to_radians().tan(),
            Fn1::Asin => x.asin().to_degrees(),
            Fn1::Acos => x.acos().to_degrees(),
            Fn1::Atan => x.atan().to_degrees(),
            Fn1::Sqrt => x.sqrt(),
            Fn1::Exp => x.exp(),
            Fn1::Ln => x.ln(),
            Fn1::Log10 => x.log10(),
            Fn1::Abs => x.abs(),
            Fn1::Floor => x.floor(),
            Fn1::Ceil => x.ceil(),
        }
    }
}

impl Fn2 {
    #[inline]
    fn apply(self, a: f64, b: f64) -> f64 {
        match self {
            Fn2::Atan2 => a.atan2(b).to_degrees(),
            Fn2::Min => a.min(b),
            Fn2::Max => a.max(b),
        }
    }
}

/// The functions by name: one argument, two, or `rand` (0 or 2).
fn function(name: &str) -> Option<Func> {
    Some(match name {
        "sin" => Func::One(Fn1::Sin),
        "cos" => Func::One(Fn1::Cos),
        "tan" => Func::One(Fn1::Tan),
        "asin" => Func::One(Fn1::Asin),
        "acos" => Func::One(Fn1::Acos),
        "atan" => Func::One(Fn1::Atan),
        "sqrt" => Func::One(Fn1::Sqrt),
        "exp" => Func::One(Fn1::Exp),
        "ln" => Func::One(Fn1::Ln),
        "log10" => Func::One(Fn1::Log10),
        "abs" => Func::One(Fn1::Abs),
        "floor" => Func::One(Fn1::Floor),
        "ceil" => Func::One(Fn1::Ceil),
        "atan2" => Func::Two(Fn2::Atan2),
        "min" => Func::Two(Fn2::Min),
        "max" => Func::Two(Fn2::Max),
        "rand" => Func::Rand,
        _ => return None,
    })
}

/// Is `name` one of the functions (`sin`, `rand`, ...)?
pub fn is_function(name: &str) -> bool {
    function(name).is_some()
}

#[derive(Clone, Copy)]
enum Func {
    One(Fn1),
    Two(Fn2),
    Rand,
}

/// Comparison operators.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CmpOp {
    /// `<`
    Lt,
    /// `<=`
    Le,
    /// `>`
    Gt,
    /// `>=`
    Ge,
    /// `==`
    Eq,
    /// `!=`
    Ne,
}

impl CmpOp {
    #[inline]
    fn apply(self, a: f64, b: f64) -> bool {
        match self {
            CmpOp::Lt => a < b,
            CmpOp::Le => a <= b,
            CmpOp::Gt => a > b,
            CmpOp::Ge => a >= b,
            CmpOp::Eq => a == b,
            CmpOp::Ne => a != b,
        }
    }
}

/// One instruction of a postfix program; booleans are 0.0 and 1.0 on the stack.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Op {
    /// Push a constant.
    Const(f64),
    /// Push a bound parameter.
    Param(u8),
    /// Negate the top.
    Neg,
    /// Logical not of the top.
    Not,
    /// `a + b`.
    Add,
    /// `a - b`.
    Sub,
    /// `a * b`.
    Mul,
    /// `a / b`; `column` (1-based, characters) of the `/` for a division by zero.
    Div {
        /// Where the `/` is.
        column: u32,
    },
    /// `a ^ b`.
    Pow,
    /// Comparison; `column` of the operator, for a non-finite operand.
    Cmp {
        /// Which comparison.
        op: CmpOp,
        /// Where the operator is.
        column: u32,
    },
    /// Logical and.
    And,
    /// Logical or.
    Or,
    /// A one-argument function of the top.
    F1(Fn1),
    /// A two-argument function.
    F2(Fn2),
    /// `rand()`: uniform in [0, 1).
    Rand,
    /// `rand(a, b)`: uniform in [a, b).
    RandIn,
}

/// A postfix program and where its expression starts.
#[derive(Clone, Debug, PartialEq)]
pub struct Code {
    ops: Box<[Op]>,
}

/// A compiled numeric expression: the common shapes inline, the rest as code.
#[derive(Clone, Debug, PartialEq)]
pub enum Num {
    /// A constant.
    Const(f64),
    /// A bound parameter as it is.
    Param(u8),
    /// `param * mul + add` (covers `l*r`, `l+1`, `-l`, `t/2`).
    Affine {
        /// The parameter.
        p: u8,
        /// Its factor.
        mul: f64,
        /// The offset.
        add: f64,
    },
    /// Anything else.
    Code(Code),
}

/// A compiled condition.
#[derive(Clone, Debug, PartialEq)]
pub enum Cond {
    /// `param OP constant`.
    ParamCmp {
        /// The parameter.
        p: u8,
        /// The comparison.
        op: CmpOp,
        /// The constant.
        c: f64,
    },
    /// Anything else (a boolean program).
    Code(Code),
}

/// Why evaluating an expression failed at rewrite time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EvalError {
    /// A division by zero; the column of its `/`.
    DivisionByZero {
        /// Column of the `/`.
        column: u32,
    },
    /// A comparison of a non-finite value; the column of its operator.
    NonFiniteComparison {
        /// Column of the operator.
        column: u32,
    },
    /// The value is infinite or NaN.
    NonFinite,
}

impl std::fmt::Display for EvalError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            EvalError::DivisionByZero { .. } => write!(f, "division by zero"),
            EvalError::NonFiniteComparison { .. } => {
                write!(f, "a comparison of a value that is not finite")
            }
            EvalError::NonFinite => write!(f, "the value is not a finite number"),
        }
    }
}

/// The random draws of one module: `rand()` calls in its rule, numbered.
pub trait Draw {
    /// The next uniform number in [0, 1).
    fn next(&mut self) -> f64;
}

/// Draws of deterministic rewriting: every `rand()` is its mean.
pub struct Mean;

impl Draw for Mean {
    #[inline]
    fn next(&mut self) -> f64 {
        0.5
    }
}

impl Code {
    /// Runs the program on the bound parameters; the value on top at the end.
    #[inline]
    fn run(&self, bound: &[f64], draw: &mut dyn Draw) -> Result<f64, EvalError> {
        let mut stack = [0.0f64; STACK];
        let mut sp = 0usize;
        macro_rules! bin {
            ($f:expr) => {{
                sp -= 1;
                let (a, b) = (stack[sp - 1], stack[sp]);
                stack[sp - 1] = $f(a, b);
            }};
        }
        for op in self.ops.iter() {
            match *op {
                Op::Const(c) => {
                    stack[sp] = c;
                    sp += 1;
                }
                Op::Param(p) => {
                    stack[sp] = bound[p as usize];
                    sp += 1;
                }
                Op::Neg => stack[sp - 1] = -stack[sp - 1],
                Op::Not => stack[sp - 1] = (stack[sp - 1] == 0.0) as u8 as f64,
                Op::Add => bin!(|a, b| a + b),
                Op::Sub => bin!(|a, b| a - b),
                Op::Mul => bin!(|a: f64, b| a * b),
                Op::Div { column } => {
                    if stack[sp - 1] == 0.0 {
                        return Err(EvalError::DivisionByZero { column });
                    }
                    bin!(|a, b| a / b)
                }
                Op::Pow => bin!(f64::powf),
                Op::Cmp { op, column } => {
                    let (a, b) = (stack[sp - 2], stack[sp - 1]);
                    if !(a.is_finite() && b.is_finite()) {
                        return Err(EvalError::NonFiniteComparison { column });
                    }
                    bin!(|a, b| op.apply(a, b) as u8 as f64)
                }
                Op::And => bin!(|a, b| (a != 0.0 && b != 0.0) as u8 as f64),
                Op::Or => bin!(|a, b| (a != 0.0 || b != 0.0) as u8 as f64),
                Op::F1(f) => stack[sp - 1] = f.apply(stack[sp - 1]),
                Op::F2(f) => bin!(|a, b| f.apply(a, b)),
                Op::Rand => {
                    stack[sp] = draw.next();
                    sp += 1;
                }
                Op::RandIn => {
                    let u = draw.next();
                    bin!(|a, b| a + (b - a) * u)
                }
            }
        }
        Ok(stack[0])
    }

    /// Does the program call `rand`?
    fn draws(&self) -> bool {
        self.ops.iter().any(|o| matches!(o, Op::Rand | Op::RandIn))
    }
}

impl Num {
    /// The value for these bound parameters; an error when it is not finite.
    #[inline]
    pub fn eval(&self, bound: &[f64], draw: &mut dyn Draw) -> Result<f64, EvalError> {
        let v = match self {
            Num::Const(c) => return Ok(*c),
            Num::Param(p) => bound[*p as usize],
            Num::Affine { p, mul, add } => bound[*p as usize] * mul + add,
            Num::Code(code) => code.run(bound, draw)?,
        };
        if v.is_finite() {
            Ok(v)
        } else {
            Err(EvalError::NonFinite)
        }
    }

    /// Does evaluating it call `rand`?
    pub fn draws(&self) -> bool {
        matches!(self, Num::Code(c) if c.draws())
    }
}

impl Cond {
    /// Whether the condition holds for these bound parameters.
    #[inline]
    pub fn eval(&self, bound: &[f64], draw: &mut dyn Draw) -> Result<bool, EvalError> {
        match self {
            Cond::ParamCmp { p, op, c } => {
                let v = bound[*p as usize];
                if !v.is_finite() {
                    return Err(EvalError::NonFiniteComparison { column: 0 });
                }
                Ok(op.apply(v, *c))
            }
            Cond::Code(code) => Ok(code.run(bound, draw)? != 0.0),
        }
    }

    /// Does evaluating it call `rand`?
    pub fn draws(&self) -> bool {
        matches!(self, Cond::Code(c) if c.draws())
    }
}

/// What a name stands for while compiling.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Name {
    /// The `i`-th bound parameter of the rule.
    Param(u8),
    /// A define's value.
    Const(f64),
}

/// A compile error: what, and the column (1-based, characters) in the line.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ExprError {
    /// 1-based column in the line, in characters.
    pub column: usize,
    /// What is wrong.
    pub message: String,
}

/// Whether an expression is a number or a truth value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Ty {
    Num,
    Bool,
}

/// The parsed, typed, constant-folded expression before compilation.
#[derive(Clone, Debug)]
enum Ast {
    Const(f64),
    Param(u8),
    Un(Op, Box<Ast>),
    Bin(Op, Box<Ast>, Box<Ast>),
    Call(Op, Vec<Ast>),
}

impl Ast {
    fn konst(&self) -> Option<f64> {
        match self {
            Ast::Const(c) => Some(*c),
            _ => None,
        }
    }
}

/// A short quote of `s` for messages: at most 24 characters.
pub fn excerpt(s: &str) -> String {
    const MAX: usize = 24;
    let mut out: String = s.chars().take(MAX).collect();
    if s.chars().nth(MAX).is_some() {
        out.push('…');
    }
    out
}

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

    fn or(&mut self) -> Parsed {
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

fn fold_un(op: Op, a: Ast) -> Ast {
    match (op, a.konst()) {
        (Op::Neg, Some(c)) => Ast::Const(-c),
        (Op::Not, Some(c)) => Ast::Const((c == 0.0) as u8 as f64),
        _ => Ast::Un(op, Box::new(a)),
    }
}

fn fold_bin(op: Op, a: Ast, b: Ast) -> Ast {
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
fn affine(ast: &Ast) -> Option<(u8, f64, f64)> {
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

fn compile_num(ast: Ast) -> Num {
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
fn exact_affine(ast: &Ast) -> bool {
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

fn compile_cond(ast: Ast) -> Cond {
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

fn code(ast: Ast) -> Code {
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

/// The largest parameter index a rule may bind: its predecessor's and its
/// contexts' parameters together.
pub const MAX_BOUND: usize = 4 * MAX_PARAMS;

#[cfg(test)]
mod tests {
    use super::*;

    fn names(n: &str) -> Option<Name> {
        match n {
            "l" => Some(Name::Param(0)),
            "w" => Some(Name::Param(1)),
            "r" => Some(Name::Const(0.5)),
            _ => None,
        }
    }

    fn num(s: &str) -> Result<Num, ExprError> {
        Parser::new(s, 0, s.len(), &names).number()
    }
    fn cond(s: &str) -> Result<Cond, ExprError> {
        Parser::new(s, 0, s.len(), &names).condition()
    }
    fn val(s: &str, bound: &[f64]) -> f64 {
        num(s).unwrap().eval(bound, &mut Mean).unwrap()
    }

    #[test]
    fn arithmetic_precedence_and_functions() {
        assert_eq!(val("1 + 2 * 3", &[]), 7.0);
        assert_eq!(val("(1 + 2) * 3", &[]), 9.0);
        assert_eq!(val("-2 ^ 2", &[]), -4.0);
        assert_eq!(val("2 ^ 3 ^ 2", &[]), 512.0);
        assert_eq!(val("10 - 4 - 3", &[]), 3.0);
        assert_eq!(val("12 / 3 / 2", &[]), 2.0);
        assert!((val("sin(30)", &[]) - 0.5).abs() < 1e-15);
        assert!((val("atan2(1, 1)", &[]) - 45.0).abs() < 1e-12);
        assert!((val("acos(0)", &[]) - 90.0).abs() < 1e-12);
        assert_eq!(val("min(l, w) + max(l, w)", &[2.0, 3.0]), 5.0);
        assert_eq!(val("floor(2.7) + ceil(0.2) + abs(-1)", &[]), 4.0);
        assert_eq!(val("sqrt(16) + ln(1) + log10(100) + exp(0)", &[]), 7.0);
        assert_eq!(val("1e2 + .5", &[]), 100.5);
    }

    #[test]
    fn common_shapes_compile_to_inline_forms() {
        assert_eq!(num("r * 4").unwrap(), Num::Const(2.0));
        assert_eq!(num("w").unwrap(), Num::Param(1));
        assert_eq!(
            num("l * r").unwrap(),
            Num::Affine {
                p: 0,
                mul: 0.5,
                add: 0.0
            }
        );
        assert_eq!(
            num("l + 1").unwrap(),
            Num::Affine {
                p: 0,
                mul: 1.0,
                add: 1.0
            }
        );
        assert!(matches!(num("l * w").unwrap(), Num::Code(_)));
        assert!(matches!(
            cond("l > 1").unwrap(),
            Cond::ParamCmp {
                p: 0,
                op: CmpOp::Gt,
                c: 1.0
            }
        ));
        // Inline forms give exactly what the program gives.
        for (e, b) in [
            ("l * r", 0.9),
            ("l + 1", 0.1),
            ("l * 3 - 0.7", 1.3),
            ("0.2 + l * 7", 3.1),
        ] {
            let inline = num(e).unwrap().eval(&[b], &mut Mean).unwrap();
            let mut ops = Vec::new();
            let text = e;
            let ast = Parser::new(text, 0, text.len(), &names).or().unwrap().0;
            ops.push(ast);
            let prog = code(ops.pop().unwrap());
            assert_eq!(inline, prog.run(&[b], &mut Mean).unwrap(), "{e}");
        }
    }

    #[test]
    fn conditions_and_logic() {
        let c = cond("l > 0.1 && w < 5 || !(l == 3)").unwrap();
        assert!(c.eval(&[0.2, 4.0], &mut Mean).unwrap());
        assert!(!c.eval(&[3.0, 6.0], &mut Mean).unwrap());
        assert!(c.eval(&[2.0, 6.0], &mut Mean).unwrap());
        assert!(cond("l != w")
            .unwrap()
            .eval(&[1.0, 2.0], &mut Mean)
            .unwrap());
    }

    #[test]
    fn errors_say_what_and_where() {
        let e = cond("l + 1").unwrap_err();
        assert!(e.message.contains("must be a comparison"), "{e:?}");
        assert_eq!(e.column, 1);
        let e = num("l > 1").unwrap_err();
        assert!(e.message.contains("expected a number"), "{e:?}");
        let e = num("l * q").unwrap_err();
        assert_eq!(e.column, 5);
        assert!(e.message.contains("undefined name `q`"), "{e:?}");
        let e = num("sin(1, 2)").unwrap_err();
        assert!(e.message.contains("takes 1 argument, given 2"), "{e:?}");
        let e = num("rand(1)").unwrap_err();
        assert!(e.message.contains("0 or 2 arguments"), "{e:?}");
        let e = num("l / (r - 0.5)").unwrap_err();
        assert_eq!((e.column, e.message.as_str()), (3, "division by zero"));
        assert!(num("1e999").unwrap_err().message.contains("too large"));
        assert!(num("(l").unwrap_err().message.contains("expected `)`"));
        assert!(num("l l").unwrap_err().message.contains("unexpected `l`"));
        assert!(num("l > 1 && 2").is_err());
        let deep = "(".repeat(200) + "1" + &")".repeat(200);
        assert!(num(&deep).unwrap_err().message.contains("nests deeper"));
        let long = "x".repeat(10_000);
        assert!(num(&long).unwrap_err().message.len() < 120);
    }

    #[test]
    fn rewrite_time_failures_name_their_cause() {
        let n = num("l / w").unwrap();
        assert_eq!(
            n.eval(&[1.0, 0.0], &mut Mean),
            Err(EvalError::DivisionByZero { column: 3 })
        );
        assert_eq!(
            num("l * 1e300").unwrap().eval(&[1e300], &mut Mean),
            Err(EvalError::NonFinite)
        );
        assert_eq!(
            num("sqrt(l)").unwrap().eval(&[-1.0], &mut Mean),
            Err(EvalError::NonFinite)
        );
        assert!(matches!(
            cond("ln(l) < 1").unwrap().eval(&[0.0], &mut Mean),
            Err(EvalError::NonFiniteComparison { .. })
        ));
    }

    #[test]
    fn rand_draws_and_is_never_folded() {
        struct Seq(f64);
        impl Draw for Seq {
            fn next(&mut self) -> f64 {
                self.0 += 0.25;
                self.0
            }
        }
        let n = num("rand() + rand(10, 20)").unwrap();
        assert!(n.draws());
        assert_eq!(n.eval(&[], &mut Seq(0.0)).unwrap(), 0.25 + 15.0);
        assert_eq!(n.eval(&[], &mut Mean).unwrap(), 0.5 + 15.0);
        assert!(!num("l * 2").unwrap().draws());
    }
}
