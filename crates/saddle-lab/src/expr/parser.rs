//! Lexer and recursive-descent parser.
//!
//! Grammar (usual precedence; `^` binds tighter than unary minus and is right-associative,
//! so `-x^2 = -(x^2)` and `2^-1 = 0.5`; `**` is accepted for `^`):
//!
//! ```text
//! expr  := term (('+' | '-') term)*
//! term  := unary (('*' | '/') unary)*
//! unary := ('-' | '+') unary | power
//! power := atom ('^' unary)?
//! atom  := number | name | name '(' expr ')' | '(' expr ')'
//! ```
//!
//! Names are state variables, the constant `pi`, or functions (see [`Func::ALL`]).

use super::ast::{BinOp, Func, Node};
use super::error::{ExprError, ExprErrorKind};
use super::MAX_DEPTH;

#[derive(Clone, Debug, PartialEq)]
enum Tok {
    Num(f64),
    Name(String),
    Op(char),
    LParen,
    RParen,
}

impl Tok {
    fn text(&self) -> String {
        match self {
            Tok::Num(v) => format!("{v}"),
            Tok::Name(s) => s.clone(),
            Tok::Op(c) => c.to_string(),
            Tok::LParen => "(".into(),
            Tok::RParen => ")".into(),
        }
    }
}

fn err(pos: usize, kind: ExprErrorKind) -> ExprError {
    ExprError { pos, kind }
}

/// Splits `src` into tokens with their character positions.
fn lex(src: &str) -> Result<Vec<(usize, Tok)>, ExprError> {
    let chars: Vec<char> = src.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let start = i;
        if c.is_whitespace() {
            i += 1;
        } else if c.is_ascii_digit()
            || (c == '.' && chars.get(i + 1).is_some_and(char::is_ascii_digit))
        {
            while i < chars.len() && chars[i].is_ascii_digit() {
                i += 1;
            }
            if i < chars.len() && chars[i] == '.' {
                i += 1;
                while i < chars.len() && chars[i].is_ascii_digit() {
                    i += 1;
                }
            }
            // Exponent only when digits follow (`2e` then a name is a syntax error later).
            if i < chars.len() && (chars[i] == 'e' || chars[i] == 'E') {
                let mut j = i + 1;
                if j < chars.len() && (chars[j] == '+' || chars[j] == '-') {
                    j += 1;
                }
                if j < chars.len() && chars[j].is_ascii_digit() {
                    while j < chars.len() && chars[j].is_ascii_digit() {
                        j += 1;
                    }
                    i = j;
                }
            }
            let text: String = chars[start..i].iter().collect();
            match text.parse::<f64>() {
                Ok(v) if v.is_finite() => out.push((start, Tok::Num(v))),
                _ => return Err(err(start, ExprErrorKind::BadNumber(text))),
            }
        } else if c.is_alphabetic() || c == '_' {
            while i < chars.len() && (chars[i].is_alphanumeric() || chars[i] == '_') {
                i += 1;
            }
            out.push((start, Tok::Name(chars[start..i].iter().collect())));
        } else {
            i += 1;
            let tok = match c {
                '(' => Tok::LParen,
                ')' => Tok::RParen,
                '*' if chars.get(i) == Some(&'*') => {
                    i += 1;
                    Tok::Op('^')
                }
                '+' | '-' | '*' | '/' | '^' => Tok::Op(c),
                _ => return Err(err(start, ExprErrorKind::UnexpectedChar(c))),
            };
            out.push((start, tok));
        }
    }
    Ok(out)
}

struct Parser<'a> {
    toks: Vec<(usize, Tok)>,
    at: usize,
    end: usize,
    vars: &'a [&'a str],
}

/// Parses `src` over the variables `vars` (variable `i` is `vars[i]`).
pub fn parse(src: &str, vars: &[&str]) -> Result<Node, ExprError> {
    let toks = lex(src)?;
    let end = src.chars().count();
    if toks.is_empty() {
        return Err(err(0, ExprErrorKind::Empty));
    }
    let mut p = Parser {
        toks,
        at: 0,
        end,
        vars,
    };
    let node = p.expr(0)?;
    if let Some((pos, t)) = p.toks.get(p.at) {
        return Err(err(
            *pos,
            ExprErrorKind::UnexpectedToken {
                found: t.text(),
                expected: "an operator or the end of the expression",
            },
        ));
    }
    Ok(node)
}

impl Parser<'_> {
    fn peek(&self) -> Option<&Tok> {
        self.toks.get(self.at).map(|(_, t)| t)
    }

    fn pos(&self) -> usize {
        self.toks.get(self.at).map_or(self.end, |(p, _)| *p)
    }

    fn check_depth(&self, node: Node, pos: usize) -> Result<Node, ExprError> {
        // Depth grows by one per node; checking at every construction keeps all later
        // recursive passes (simplify, diff, compile) bounded.
        if node.depth() > MAX_DEPTH {
            return Err(err(pos, ExprErrorKind::TooDeep));
        }
        // A constant subexpression is evaluated here, before simplification can hide it
        // (`0 * (1/0)` and `0/0` fold to 0): a non-finite value means the file asks for
        // something outside the domain of an operation (1/0, ln(-1), 10^400), which no state
        // can make meaningful. Checked at its innermost node, whose operator `pos` names.
        if node.is_constant() {
            let v = node.eval(&[]);
            if !v.is_finite() {
                return Err(err(pos, ExprErrorKind::NonFiniteConstant(v)));
            }
        }
        Ok(node)
    }

    fn expr(&mut self, level: usize) -> Result<Node, ExprError> {
        if level > MAX_DEPTH {
            return Err(err(self.pos(), ExprErrorKind::TooDeep));
        }
        let mut lhs = self.term(level)?;
        while let Some(Tok::Op(c @ ('+' | '-'))) = self.peek() {
            let op = if *c == '+' { BinOp::Add } else { BinOp::Sub };
            let pos = self.pos();
            self.at += 1;
            let rhs = self.term(level)?;
            lhs = self.check_depth(Node::Bin(op, Box::new(lhs), Box::new(rhs)), pos)?;
        }
        Ok(lhs)
    }

    fn term(&mut self, level: usize) -> Result<Node, ExprError> {
        let mut lhs = self.unary(level)?;
        while let Some(Tok::Op(c @ ('*' | '/'))) = self.peek() {
            let op = if *c == '*' { BinOp::Mul } else { BinOp::Div };
            let pos = self.pos();
            self.at += 1;
            let rhs = self.unary(level)?;
            lhs = self.check_depth(Node::Bin(op, Box::new(lhs), Box::new(rhs)), pos)?;
        }
        Ok(lhs)
    }

    fn unary(&mut self, level: usize) -> Result<Node, ExprError> {
        if level > MAX_DEPTH {
            return Err(err(self.pos(), ExprErrorKind::TooDeep));
        }
        match self.peek() {
            Some(Tok::Op('-')) => {
                let pos = self.pos();
                self.at += 1;
                let a = self.unary(level + 1)?;
                self.check_depth(Node::Neg(Box::new(a)), pos)
            }
            Some(Tok::Op('+')) => {
                self.at += 1;
                self.unary(level + 1)
            }
            _ => self.power(level),
        }
    }

    fn power(&mut self, level: usize) -> Result<Node, ExprError> {
        let base = self.atom(level)?;
        if let Some(Tok::Op('^')) = self.peek() {
            let pos = self.pos();
            self.at += 1;
            let exp = self.unary(level + 1)?;
            return self.check_depth(Node::Bin(BinOp::Pow, Box::new(base), Box::new(exp)), pos);
        }
        Ok(base)
    }

    fn atom(&mut self, level: usize) -> Result<Node, ExprError> {
        const EXPECTED: &str = "a number, a variable, a function call or `(`";
        let pos = self.pos();
        let Some(tok) = self.peek().cloned() else {
            return Err(err(
                pos,
                ExprErrorKind::UnexpectedEnd { expected: EXPECTED },
            ));
        };
        self.at += 1;
        match tok {
            Tok::Num(v) => Ok(Node::Const(v)),
            Tok::LParen => {
                let inner = self.expr(level + 1)?;
                self.expect_rparen()?;
                Ok(inner)
            }
            Tok::Name(name) => {
                if let Some(i) = self.vars.iter().position(|v| *v == name) {
                    return Ok(Node::Var(i));
                }
                if name == "pi" {
                    return Ok(Node::Const(core::f64::consts::PI));
                }
                let is_call = self.peek() == Some(&Tok::LParen);
                match Func::from_name(&name) {
                    Some(f) if is_call => {
                        self.at += 1;
                        let arg = self.expr(level + 1)?;
                        self.expect_rparen()?;
                        self.check_depth(Node::Call(f, Box::new(arg)), pos)
                    }
                    Some(_) => Err(err(pos, ExprErrorKind::MissingArgument(name))),
                    None if is_call => Err(err(pos, ExprErrorKind::UnknownFunction(name))),
                    None => Err(err(
                        pos,
                        ExprErrorKind::UnknownVariable {
                            name,
                            known: self.vars.iter().map(|s| (*s).to_string()).collect(),
                        },
                    )),
                }
            }
            t => Err(err(
                pos,
                ExprErrorKind::UnexpectedToken {
                    found: t.text(),
                    expected: EXPECTED,
                },
            )),
        }
    }

    fn expect_rparen(&mut self) -> Result<(), ExprError> {
        match self.peek() {
            Some(Tok::RParen) => {
                self.at += 1;
                Ok(())
            }
            Some(t) => Err(err(
                self.pos(),
                ExprErrorKind::UnexpectedToken {
                    found: t.text(),
                    expected: "`)`",
                },
            )),
            None => Err(err(
                self.end,
                ExprErrorKind::UnexpectedEnd { expected: "`)`" },
            )),
        }
    }
}

/// True when `name` is reserved (a function or constant) and cannot name a state variable.
pub fn is_reserved(name: &str) -> bool {
    name == "pi" || Func::from_name(name).is_some()
}

/// True when `name` is a valid identifier (letter or `_`, then letters, digits, `_`).
pub fn is_identifier(name: &str) -> bool {
    let mut chars = name.chars();
    chars.next().is_some_and(|c| c.is_alphabetic() || c == '_')
        && chars.all(|c| c.is_alphanumeric() || c == '_')
}
