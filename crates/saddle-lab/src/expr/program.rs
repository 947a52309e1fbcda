//! Expressions compiled to a flat stack-machine program.
//!
//! A tree walk chases pointers and recurses; the online learner evaluates `f`, `g`, `k` at
//! every RK4 stage and every stack point, so trees are compiled once into a `Vec<Instr>`
//! evaluated by a loop over a fixed-size stack array (no heap, no recursion). Binary
//! operations whose right operand is a constant or a variable are fused into one
//! instruction, which removes most pushes (`x1^2`, `0.5*x2`, `x1 + x2` are one or two
//! instructions).

use super::ast::{BinOp, Func, Node};

/// One instruction of the stack machine.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Instr {
    /// push a constant
    Const(f64),
    /// push variable `i`
    Var(u32),
    /// top <- -top
    Neg,
    /// pop b; top <- top op b
    Bin(BinOp),
    /// top <- top op c
    BinC(BinOp, f64),
    /// top <- top op x[i]
    BinV(BinOp, u32),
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
                Instr::Bin(_) => depth -= 1,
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
                Instr::Bin(op) => {
                    sp -= 1;
                    st[sp - 1] = op.apply(st[sp - 1], st[sp]);
                }
                Instr::BinC(op, c) => st[sp - 1] = op.apply(st[sp - 1], c),
                Instr::BinV(op, i) => st[sp - 1] = op.apply(st[sp - 1], x[i as usize]),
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
            match (op, &**b) {
                // Same rule as ast::pow, decided once here.
                (BinOp::Pow, Node::Const(c)) if *c == c.trunc() && c.abs() <= 64.0 => {
                    code.push(Instr::PowI(*c as i32));
                }
                (_, Node::Const(c)) => code.push(Instr::BinC(*op, *c)),
                (_, Node::Var(i)) => code.push(Instr::BinV(*op, *i as u32)),
                _ => {
                    emit(b, code);
                    code.push(Instr::Bin(*op));
                }
            }
        }
    }
}
