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

mod parse;
pub use parse::Parser;
#[cfg(test)]
use parse::*;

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
