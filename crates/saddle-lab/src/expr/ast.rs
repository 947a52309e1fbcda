//! The expression tree: tree-walking evaluation (the reference the compiled program is tested
//! against), printing, algebraic simplification and symbolic differentiation.

use core::fmt;

/// A binary operator.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BinOp {
    /// `a + b`
    Add,
    /// `a - b`
    Sub,
    /// `a * b`
    Mul,
    /// `a / b`
    Div,
    /// `a ^ b` (real power; integer constant exponents use `powi`)
    Pow,
}

impl BinOp {
    /// Applies the operator.
    #[inline]
    pub fn apply(self, a: f64, b: f64) -> f64 {
        match self {
            Self::Add => a + b,
            Self::Sub => a - b,
            Self::Mul => a * b,
            Self::Div => a / b,
            Self::Pow => pow(a, b),
        }
    }

    fn symbol(self) -> &'static str {
        match self {
            Self::Add => "+",
            Self::Sub => "-",
            Self::Mul => "*",
            Self::Div => "/",
            Self::Pow => "^",
        }
    }
}

/// `a^b`, with small integer exponents evaluated by repeated multiplication (`powi`): exact
/// signs for negative bases (`(-2)^3 = -8`, where `powf` would also work, but `powi` is
/// several times faster, and the learner evaluates these at every RK4 stage).
#[inline]
pub fn pow(a: f64, b: f64) -> f64 {
    if b == b.trunc() && b.abs() <= 64.0 {
        a.powi(b as i32)
    } else {
        a.powf(b)
    }
}

/// A function of one argument.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Func {
    /// sine
    Sin,
    /// cosine
    Cos,
    /// tangent
    Tan,
    /// exponential
    Exp,
    /// natural logarithm
    Ln,
    /// square root
    Sqrt,
    /// hyperbolic sine
    Sinh,
    /// hyperbolic cosine
    Cosh,
    /// hyperbolic tangent
    Tanh,
    /// absolute value
    Abs,
    /// sign (`-1`, `0`, `1`); the derivative of `abs`
    Sign,
}

impl Func {
    /// Every function, in the order error messages list them.
    pub const ALL: [Func; 11] = [
        Func::Sin,
        Func::Cos,
        Func::Tan,
        Func::Exp,
        Func::Ln,
        Func::Sqrt,
        Func::Sinh,
        Func::Cosh,
        Func::Tanh,
        Func::Abs,
        Func::Sign,
    ];

    /// The name used in expressions.
    pub fn name(self) -> &'static str {
        match self {
            Self::Sin => "sin",
            Self::Cos => "cos",
            Self::Tan => "tan",
            Self::Exp => "exp",
            Self::Ln => "ln",
            Self::Sqrt => "sqrt",
            Self::Sinh => "sinh",
            Self::Cosh => "cosh",
            Self::Tanh => "tanh",
            Self::Abs => "abs",
            Self::Sign => "sign",
        }
    }

    /// Looks a function up by name.
    pub fn from_name(name: &str) -> Option<Func> {
        Self::ALL.iter().copied().find(|f| f.name() == name)
    }

    /// Applies the function.
    #[inline]
    pub fn apply(self, x: f64) -> f64 {
        match self {
            Self::Sin => x.sin(),
            Self::Cos => x.cos(),
            Self::Tan => x.tan(),
            Self::Exp => x.exp(),
            Self::Ln => x.ln(),
            Self::Sqrt => x.sqrt(),
            Self::Sinh => x.sinh(),
            Self::Cosh => x.cosh(),
            Self::Tanh => x.tanh(),
            Self::Abs => x.abs(),
            Self::Sign => {
                if x > 0.0 {
                    1.0
                } else if x < 0.0 {
                    -1.0
                } else {
                    // 0 at 0 (and NaN stays NaN), so d|x|/dx = 0 at the kink.
                    x
                }
            }
        }
    }
}

/// An expression tree over variables indexed `0..n`.
#[derive(Clone, Debug, PartialEq)]
pub enum Node {
    /// A constant.
    Const(f64),
    /// Variable `i`.
    Var(usize),
    /// `-a`
    Neg(Box<Node>),
    /// `a op b`
    Bin(BinOp, Box<Node>, Box<Node>),
    /// `f(a)`
    Call(Func, Box<Node>),
}

use Node::{Bin, Call, Const, Neg, Var};

fn bin(op: BinOp, a: Node, b: Node) -> Node {
    Bin(op, Box::new(a), Box::new(b))
}

impl Node {
    /// Evaluates the tree at `x` (recursive; the reference for the compiled program).
    pub fn eval(&self, x: &[f64]) -> f64 {
        match self {
            Const(c) => *c,
            Var(i) => x[*i],
            Neg(a) => -a.eval(x),
            Bin(op, a, b) => op.apply(a.eval(x), b.eval(x)),
            Call(f, a) => f.apply(a.eval(x)),
        }
    }

    /// Depth of the tree (a leaf has depth 1).
    pub fn depth(&self) -> usize {
        match self {
            Const(_) | Var(_) => 1,
            Neg(a) | Call(_, a) => 1 + a.depth(),
            Bin(_, a, b) => 1 + a.depth().max(b.depth()),
        }
    }

    /// True when the tree mentions no variable.
    pub fn is_constant(&self) -> bool {
        match self {
            Const(_) => true,
            Var(_) => false,
            Neg(a) | Call(_, a) => a.is_constant(),
            Bin(_, a, b) => a.is_constant() && b.is_constant(),
        }
    }

    /// Largest variable index used plus one (0 for a constant tree).
    pub fn var_bound(&self) -> usize {
        match self {
            Const(_) => 0,
            Var(i) => i + 1,
            Neg(a) | Call(_, a) => a.var_bound(),
            Bin(_, a, b) => a.var_bound().max(b.var_bound()),
        }
    }

    /// A printer that writes the tree fully parenthesised with the given variable names, so
    /// that parsing the text gives back the same tree (the round-trip property test).
    pub fn display<'a>(&'a self, names: &'a [String]) -> Display<'a> {
        Display { node: self, names }
    }

    /// Algebraic simplification: constant folding and the identities `0 + a`, `a - 0`,
    /// `1 * a`, `0 * a`, `a / 1`, `a ^ 1`, `a ^ 0`, `--a`. Keeps derivative trees small.
    ///
    /// `0 * a -> 0` assumes `a` finite; the simplified tree can be finite where the original
    /// evaluates to NaN (for example `0 * ln(0)`), which is the intended reading for
    /// derivative terms such as `0 * ln(x)` that differentiation of `x^2` would produce.
    pub fn simplify(self) -> Node {
        match self {
            Const(_) | Var(_) => self,
            Neg(a) => match a.simplify() {
                Const(c) => Const(-c),
                Neg(inner) => *inner,
                other => Neg(Box::new(other)),
            },
            Call(f, a) => match a.simplify() {
                Const(c) => Const(f.apply(c)),
                other => Call(f, Box::new(other)),
            },
            Bin(op, a, b) => simplify_bin(op, a.simplify(), b.simplify()),
        }
    }

    /// The symbolic partial derivative `∂self/∂x_var`, simplified.
    pub fn diff(&self, var: usize) -> Node {
        self.diff_raw(var).simplify()
    }

    fn diff_raw(&self, var: usize) -> Node {
        match self {
            Const(_) => Const(0.0),
            Var(i) => Const(if *i == var { 1.0 } else { 0.0 }),
            Neg(a) => Neg(Box::new(a.diff_raw(var))),
            Bin(op, a, b) => {
                let (da, db) = (a.diff_raw(var), b.diff_raw(var));
                let (a, b) = ((**a).clone(), (**b).clone());
                match op {
                    BinOp::Add => bin(BinOp::Add, da, db),
                    BinOp::Sub => bin(BinOp::Sub, da, db),
                    BinOp::Mul => bin(
                        BinOp::Add,
                        bin(BinOp::Mul, da, b.clone()),
                        bin(BinOp::Mul, a, db),
                    ),
                    // (a/b)' = a'/b - a b' / b^2
                    BinOp::Div => bin(
                        BinOp::Sub,
                        bin(BinOp::Div, da, b.clone()),
                        bin(
                            BinOp::Div,
                            bin(BinOp::Mul, a, db),
                            bin(BinOp::Pow, b, Const(2.0)),
                        ),
                    ),
                    BinOp::Pow => {
                        if b.is_constant() {
                            // (a^c)' = c a^(c-1) a'
                            let c = b.eval(&[]);
                            bin(
                                BinOp::Mul,
                                bin(BinOp::Mul, Const(c), bin(BinOp::Pow, a, Const(c - 1.0))),
                                da,
                            )
                        } else {
                            // (a^b)' = a^b (b' ln a + b a'/a)
                            bin(
                                BinOp::Mul,
                                bin(BinOp::Pow, a.clone(), b.clone()),
                                bin(
                                    BinOp::Add,
                                    bin(BinOp::Mul, db, Call(Func::Ln, Box::new(a.clone()))),
                                    bin(BinOp::Div, bin(BinOp::Mul, b, da), a),
                                ),
                            )
                        }
                    }
                }
            }
            Call(f, a) => {
                let da = a.diff_raw(var);
                let a = (**a).clone();
                let outer = match f {
                    Func::Sin => Call(Func::Cos, Box::new(a)),
                    Func::Cos => Neg(Box::new(Call(Func::Sin, Box::new(a)))),
                    // tan' = 1 + tan^2
                    Func::Tan => bin(
                        BinOp::Add,
                        Const(1.0),
                        bin(BinOp::Pow, Call(Func::Tan, Box::new(a)), Const(2.0)),
                    ),
                    Func::Exp => Call(Func::Exp, Box::new(a)),
                    Func::Ln => bin(BinOp::Div, Const(1.0), a),
                    Func::Sqrt => bin(BinOp::Div, Const(0.5), Call(Func::Sqrt, Box::new(a))),
                    Func::Sinh => Call(Func::Cosh, Box::new(a)),
                    Func::Cosh => Call(Func::Sinh, Box::new(a)),
                    // tanh' = 1 - tanh^2
                    Func::Tanh => bin(
                        BinOp::Sub,
                        Const(1.0),
                        bin(BinOp::Pow, Call(Func::Tanh, Box::new(a)), Const(2.0)),
                    ),
                    Func::Abs => Call(Func::Sign, Box::new(a)),
                    Func::Sign => Const(0.0),
                };
                bin(BinOp::Mul, outer, da)
            }
        }
    }
}

fn is_const(n: &Node, v: f64) -> bool {
    matches!(n, Const(c) if *c == v)
}

fn simplify_bin(op: BinOp, a: Node, b: Node) -> Node {
    if let (Const(x), Const(y)) = (&a, &b) {
        return Const(op.apply(*x, *y));
    }
    match op {
        BinOp::Add if is_const(&a, 0.0) => b,
        BinOp::Add | BinOp::Sub if is_const(&b, 0.0) => a,
        BinOp::Sub if is_const(&a, 0.0) => Neg(Box::new(b)).simplify(),
        BinOp::Add => match b {
            // a + (-c) -> a - c
            Neg(inner) => bin(BinOp::Sub, a, *inner),
            b => bin(BinOp::Add, a, b),
        },
        BinOp::Mul if is_const(&a, 0.0) || is_const(&b, 0.0) => Const(0.0),
        BinOp::Mul if is_const(&a, 1.0) => b,
        BinOp::Mul | BinOp::Div if is_const(&b, 1.0) => a,
        BinOp::Mul if is_const(&a, -1.0) => Neg(Box::new(b)).simplify(),
        BinOp::Mul if is_const(&b, -1.0) => Neg(Box::new(a)).simplify(),
        BinOp::Div if is_const(&a, 0.0) => Const(0.0),
        BinOp::Pow if is_const(&b, 1.0) => a,
        BinOp::Pow if is_const(&b, 0.0) => Const(1.0),
        // (c1 * a) * c2 style chains stay as they are: good enough for derivative sizes here.
        _ => bin(op, a, b),
    }
}

/// Fully parenthesised printer returned by [`Node::display`].
pub struct Display<'a> {
    node: &'a Node,
    names: &'a [String],
}

impl fmt::Display for Display<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write_node(self.node, self.names, f)
    }
}

fn write_node(n: &Node, names: &[String], f: &mut fmt::Formatter<'_>) -> fmt::Result {
    match n {
        // Debug formatting of f64 is the shortest text that reads back to the same value.
        Const(c) if *c < 0.0 => write!(f, "(-{:?})", -c),
        Const(c) => write!(f, "{c:?}"),
        Var(i) => match names.get(*i) {
            Some(name) => f.write_str(name),
            None => write!(f, "x{}", i + 1),
        },
        Neg(a) => {
            f.write_str("(-")?;
            write_node(a, names, f)?;
            f.write_str(")")
        }
        Bin(op, a, b) => {
            f.write_str("(")?;
            write_node(a, names, f)?;
            write!(f, " {} ", op.symbol())?;
            write_node(b, names, f)?;
            f.write_str(")")
        }
        Call(func, a) => {
            write!(f, "{}(", func.name())?;
            write_node(a, names, f)?;
            f.write_str(")")
        }
    }
}

impl Node {
    /// Folds every variable-free subtree to its value and nothing else, so the result
    /// evaluates bit-for-bit like the original at every point (unlike [`Node::simplify`]).
    pub fn fold_constants(self) -> Node {
        match self {
            Const(_) | Var(_) => self,
            Neg(a) => match a.fold_constants() {
                Const(c) => Const(-c),
                other => Neg(Box::new(other)),
            },
            Call(f, a) => match a.fold_constants() {
                Const(c) => Const(f.apply(c)),
                other => Call(f, Box::new(other)),
            },
            Bin(op, a, b) => match (a.fold_constants(), b.fold_constants()) {
                (Const(x), Const(y)) => Const(op.apply(x, y)),
                (a, b) => bin(op, a, b),
            },
        }
    }
}
