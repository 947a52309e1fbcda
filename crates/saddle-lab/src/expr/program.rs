//! Expressions compiled to a flat stack-machine program.
//!
//! A tree walk chases pointers and recurses; the online learner evaluates `f`, `g`, `k` at
//! every RK4 stage and every stack point, so trees are compiled once into a `Vec<Instr>`
//! evaluated by a loop over a fixed-size stack array (no heap, no recursion). Binary
//! operations whose right operand is a constant or a variable are fused into one
//! instruction, which removes most pushes (`x1^2`, `0.5*x2`, `x1 + x2` are one or two
//! instructions).

use super::ast::{pow, BinOp, Func, Node};

/// One instruction of the stack machine. Operators are flattened into the opcode (one
/// dispatch per instruction, no nested match on the operator).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Instr {
    /// push a constant
    Const(f64),
    /// push variable `i`
    Var(u32),
    /// top <- -top
    Neg,
    /// pop b; top <- top + b
    Add,
    /// pop b; top <- top - b
    Sub,
    /// pop b; top <- top * b
    Mul,
    /// pop b; top <- top / b
    Div,
    /// pop b; top <- top ^ b
    Pow,
    /// top <- top + c
    AddC(f64),
    /// top <- top - c
    SubC(f64),
    /// top <- top * c
    MulC(f64),
    /// top <- top / c
    DivC(f64),
    /// top <- top ^ c (non-integer c)
    PowC(f64),
    /// top <- top + x[i]
    AddV(u32),
    /// top <- top - x[i]
    SubV(u32),
    /// top <- top * x[i]
    MulV(u32),
    /// top <- top / x[i]
    DivV(u32),
    /// top <- top ^ x[i]
    PowV(u32),
    /// top <- top^2
    Square,
    /// top <- top^n (integer power)
    PowI(i32),
    /// top <- f(top)
    Call(Func),
}

/// A compiled expression: evaluation is allocation-free and non-recursive.
#[derive(Clone, Debug, PartialEq)]
pub struct Program {
    code: Vec<Instr>,
    depth: usize,
    vars: usize,
}

impl Program {
    /// Compiles a tree (after constant folding, which does not change values).
    pub fn compile(node: &Node) -> Program {
        let node = node.clone().fold_constants();
        let mut code = Vec::new();
        emit(&node, &mut code);
        let mut depth = 0usize;
        let mut max = 0usize;
        for ins in &code {
            match ins {
                Instr::Const(_) | Instr::Var(_) => depth += 1,
                Instr::Add | Instr::Sub | Instr::Mul | Instr::Div | Instr::Pow => depth -= 1,
                _ => {}
            }
            max = max.max(depth);
        }
        debug_assert_eq!(depth, 1);
        Program {
            code,
            depth: max,
            vars: node.var_bound(),
        }
    }

    /// Number of variables the program reads (`x.len()` must be at least this).
    pub fn vars(&self) -> usize {
        self.vars
    }

    /// Number of instructions.
    pub fn len(&self) -> usize {
        self.code.len()
    }

    /// Always false: a program computes a value.
    pub fn is_empty(&self) -> bool {
        self.code.is_empty()
    }

    /// Maximal stack depth the program reaches.
    pub fn stack_depth(&self) -> usize {
        self.depth
    }

    /// Evaluates at `x`.
    ///
    /// # Panics
    /// If `x` has fewer than [`Program::vars`] entries (a caller bug: problem loading checks
    /// dimensions).
    #[inline]
    pub fn eval(&self, x: &[f64]) -> f64 {
        // Stack arrays sized by the program's depth; the parser bounds depth by MAX_DEPTH.
        if self.depth <= 8 {
            self.run::<8>(x)
        } else if self.depth <= 32 {
            self.run::<32>(x)
        } else {
            self.run::<{ super::MAX_DEPTH + 1 }>(x)
        }
    }

    #[inline]
    fn run<const S: usize>(&self, x: &[f64]) -> f64 {
        let mut st = [0.0f64; S];
        // `sp` is the number of live entries; the top is st[sp - 1].
        let mut sp = 0usize;
        for ins in &self.code {
            match *ins {
                Instr::Const(c) => {
                    st[sp] = c;
                    sp += 1;
                }
                Instr::Var(i) => {
                    st[sp] = x[i as usize];
                    sp += 1;
                }
                Instr::Neg => st[sp - 1] = -st[sp - 1],
                Instr::Add => {
                    sp -= 1;
                    st[sp - 1] += st[sp];
                }
                Instr::Sub => {
                    sp -= 1;
                    st[sp - 1] -= st[sp];
                }
                Instr::Mul => {
                    sp -= 1;
                    st[sp - 1] *= st[sp];
                }
                Instr::Div => {
                    sp -= 1;
                    st[sp - 1] /= st[sp];
                }
                Instr::Pow => {
                    sp -= 1;
                    st[sp - 1] = pow(st[sp - 1], st[sp]);
                }
                Instr::AddC(c) => st[sp - 1] += c,
                Instr::SubC(c) => st[sp - 1] -= c,
                Instr::MulC(c) => st[sp - 1] *= c,
                Instr::DivC(c) => st[sp - 1] /= c,
                Instr::PowC(c) => st[sp - 1] = st[sp - 1].powf(c),
                Instr::AddV(i) => st[sp - 1] += x[i as usize],
                Instr::SubV(i) => st[sp - 1] -= x[i as usize],
                Instr::MulV(i) => st[sp - 1] *= x[i as usize],
                Instr::DivV(i) => st[sp - 1] /= x[i as usize],
                Instr::PowV(i) => st[sp - 1] = pow(st[sp - 1], x[i as usize]),
                Instr::Square => st[sp - 1] *= st[sp - 1],
                Instr::PowI(n) => st[sp - 1] = st[sp - 1].powi(n),
                Instr::Call(f) => st[sp - 1] = f.apply(st[sp - 1]),
            }
        }
        st[0]
    }
}

fn emit(node: &Node, code: &mut Vec<Instr>) {
    match node {
        Node::Const(c) => code.push(Instr::Const(*c)),
        Node::Var(i) => code.push(Instr::Var(*i as u32)),
        Node::Neg(a) => {
            emit(a, code);
            code.push(Instr::Neg);
        }
        Node::Call(f, a) => {
            emit(a, code);
            code.push(Instr::Call(*f));
        }
        Node::Bin(op, a, b) => {
            emit(a, code);
            let ins = match (op, &**b) {
                // Same rule as ast::pow, decided once here; x^2 is one multiply.
                (BinOp::Pow, Node::Const(c)) if *c == 2.0 => Instr::Square,
                (BinOp::Pow, Node::Const(c)) if *c == c.trunc() && c.abs() <= 64.0 => {
                    Instr::PowI(*c as i32)
                }
                (BinOp::Add, Node::Const(c)) => Instr::AddC(*c),
                (BinOp::Sub, Node::Const(c)) => Instr::SubC(*c),
                (BinOp::Mul, Node::Const(c)) => Instr::MulC(*c),
                (BinOp::Div, Node::Const(c)) => Instr::DivC(*c),
                (BinOp::Pow, Node::Const(c)) => Instr::PowC(*c),
                (BinOp::Add, Node::Var(i)) => Instr::AddV(*i as u32),
                (BinOp::Sub, Node::Var(i)) => Instr::SubV(*i as u32),
                (BinOp::Mul, Node::Var(i)) => Instr::MulV(*i as u32),
                (BinOp::Div, Node::Var(i)) => Instr::DivV(*i as u32),
                (BinOp::Pow, Node::Var(i)) => Instr::PowV(*i as u32),
                _ => {
                    emit(b, code);
                    match op {
                        BinOp::Add => Instr::Add,
                        BinOp::Sub => Instr::Sub,
                        BinOp::Mul => Instr::Mul,
                        BinOp::Div => Instr::Div,
                        BinOp::Pow => Instr::Pow,
                    }
                }
            };
            code.push(ins);
        }
    }
}
