//! Expressions compiled to a flat stack-machine program.
//!
//! A tree walk chases pointers and recurses; the online learner evaluates `f`, `g`, `k` at
//! every RK4 stage and every stack point, so trees are compiled once into a `Vec<Instr>`
//! evaluated by a loop over a fixed-size stack array (no heap, no recursion). Binary
//! operations whose right operand is a constant or a variable are fused into one
//! instruction, which removes most pushes (`x1^2`, `0.5*x2`, `x1 + x2` are one or two
//! instructions).
//!
//! Several expressions (all of `f`, `g`, `k`; a whole Jacobian) compile into one program
//! with common-subexpression elimination: a subtree that occurs more than once is computed
//! once, kept in a register and reloaded (`cos(2*x1) + 2` appears three times in benchmark
//! problem 3). Evaluation order inside every subtree is unchanged, so results are
//! bit-identical to evaluating the expressions one by one.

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
    /// push register `r`
    Load(u16),
    /// register `r` <- top (no pop)
    Store(u16),
    /// pop into output `j`
    Out(u32),
}

/// Most registers a program uses; further repeated subtrees are recomputed.
const MAX_REGS: usize = 64;

/// A compiled expression, or several with shared subexpressions: evaluation is
/// allocation-free and non-recursive.
#[derive(Clone, Debug, PartialEq)]
pub struct Program {
    code: Vec<Instr>,
    /// Registers (they occupy the bottom of the evaluation array).
    regs: usize,
    /// Registers plus the maximal stack depth: the evaluation array length.
    depth: usize,
    vars: usize,
    outputs: usize,
}

impl Program {
    /// Compiles a tree (after constant folding, which does not change values).
    pub fn compile(node: &Node) -> Program {
        Self::build(std::slice::from_ref(node), false)
    }

    /// Compiles several trees into one program whose output `j` is `nodes[j]`, computing
    /// repeated subtrees once. Evaluate with [`Program::eval_into`].
    pub fn compile_many(nodes: &[Node]) -> Program {
        Self::build(nodes, true)
    }

    fn build(nodes: &[Node], outputs: bool) -> Program {
        let nodes: Vec<Node> = nodes.iter().map(|n| n.clone().fold_constants()).collect();
        let mut cse = Cse::default();
        for n in &nodes {
            cse.count(n);
        }
        cse.assign();
        let mut code = Vec::new();
        for (j, n) in nodes.iter().enumerate() {
            emit(n, &mut code, &mut cse);
            if outputs {
                code.push(Instr::Out(j as u32));
            }
        }
        let mut depth = 0usize;
        let mut max = 0usize;
        for ins in &code {
            match ins {
                Instr::Const(_) | Instr::Var(_) | Instr::Load(_) => depth += 1,
                Instr::Add | Instr::Sub | Instr::Mul | Instr::Div | Instr::Pow | Instr::Out(_) => {
                    depth -= 1
                }
                _ => {}
            }
            max = max.max(depth);
        }
        debug_assert_eq!(depth, usize::from(!outputs));
        Program {
            code,
            regs: cse.used,
            depth: cse.used + max,
            vars: nodes.iter().map(Node::var_bound).max().unwrap_or(0),
            outputs: if outputs { nodes.len() } else { 1 },
        }
    }

    /// Number of outputs.
    pub fn outputs(&self) -> usize {
        self.outputs
    }

    /// Registers used for shared subexpressions.
    pub fn registers(&self) -> usize {
        self.regs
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

    /// Evaluates a single-expression program at `x`.
    ///
    /// # Panics
    /// If `x` has fewer than [`Program::vars`] entries (a caller bug: problem loading checks
    /// dimensions).
    #[inline]
    pub fn eval(&self, x: &[f64]) -> f64 {
        self.dispatch(x, &mut |_, _| {})
    }

    /// Evaluates a [`Program::compile_many`] program, handing output `j` to `out(j, value)`.
    #[inline]
    pub fn eval_into(&self, x: &[f64], out: &mut impl FnMut(usize, f64)) {
        self.dispatch(x, out);
    }

    #[inline]
    fn dispatch(&self, x: &[f64], out: &mut impl FnMut(usize, f64)) -> f64 {
        // Arrays sized by registers + depth; the parser bounds depth by MAX_DEPTH.
        if self.depth <= 8 {
            self.run::<8>(x, out)
        } else if self.depth <= 32 {
            self.run::<32>(x, out)
        } else {
            self.run::<{ super::MAX_DEPTH + 1 + MAX_REGS }>(x, out)
        }
    }

    #[inline]
    fn run<const S: usize>(&self, x: &[f64], out: &mut impl FnMut(usize, f64)) -> f64 {
        let mut st = [0.0f64; S];
        // Registers are st[..regs]; `sp` is one past the top of the stack above them.
        let mut sp = self.regs;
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
                Instr::Load(r) => {
                    st[sp] = st[r as usize];
                    sp += 1;
                }
                Instr::Store(r) => st[r as usize] = st[sp - 1],
                Instr::Out(j) => {
                    sp -= 1;
                    out(j as usize, st[sp]);
                }
            }
        }
        st[self.regs]
    }
}

/// Common-subexpression bookkeeping: subtrees keyed by their (exact) printed form.
#[derive(Default)]
struct Cse {
    counts: std::collections::HashMap<String, usize>,
    /// Register of each repeated subtree, and whether it has been computed yet.
    regs: std::collections::HashMap<String, (u16, bool)>,
    used: usize,
    order: Vec<String>,
}

impl Cse {
    /// A key for subtrees worth sharing: not leaves, and not a single fused instruction on a
    /// leaf (reloading costs as much as recomputing those).
    fn key(node: &Node) -> Option<String> {
        match node {
            Node::Const(_) | Node::Var(_) => None,
            Node::Bin(_, a, b)
                if matches!(**a, Node::Var(_) | Node::Const(_))
                    && matches!(**b, Node::Var(_) | Node::Const(_)) =>
            {
                None
            }
            // Debug prints f64 exactly (shortest round-trip form), so equal keys mean equal
            // trees.
            _ => Some(format!("{node:?}")),
        }
    }

    fn count(&mut self, node: &Node) {
        if let Some(k) = Self::key(node) {
            let c = self.counts.entry(k.clone()).or_insert(0);
            *c += 1;
            if *c == 2 {
                self.order.push(k);
            }
        }
        match node {
            Node::Const(_) | Node::Var(_) => {}
            Node::Neg(a) | Node::Call(_, a) => self.count(a),
            Node::Bin(_, a, b) => {
                self.count(a);
                self.count(b);
            }
        }
    }

    fn assign(&mut self) {
        for k in self.order.iter().take(MAX_REGS) {
            self.regs.insert(k.clone(), (self.used as u16, false));
            self.used += 1;
        }
    }
}

fn emit(node: &Node, code: &mut Vec<Instr>, cse: &mut Cse) {
    let key = if cse.regs.is_empty() {
        None
    } else {
        Cse::key(node)
    };
    if let Some((r, done)) = key.as_ref().and_then(|k| cse.regs.get(k).copied()) {
        if done {
            code.push(Instr::Load(r));
            return;
        }
        emit_node(node, code, cse);
        code.push(Instr::Store(r));
        if let Some(e) = key.as_ref().and_then(|k| cse.regs.get_mut(k)) {
            e.1 = true;
        }
        return;
    }
    emit_node(node, code, cse);
}

fn emit_node(node: &Node, code: &mut Vec<Instr>, cse: &mut Cse) {
    match node {
        Node::Const(c) => code.push(Instr::Const(*c)),
        Node::Var(i) => code.push(Instr::Var(*i as u32)),
        Node::Neg(a) => {
            emit(a, code, cse);
            code.push(Instr::Neg);
        }
        Node::Call(f, a) => {
            emit(a, code, cse);
            code.push(Instr::Call(*f));
        }
        Node::Bin(op, a, b) => {
            emit(a, code, cse);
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
                    emit(b, code, cse);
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
