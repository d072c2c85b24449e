//! Symmetry index: a tiny arithmetic expression in `R` and `L`.

use crate::ReportError;

/// The default symmetry index (METHODS §6.2 [IMPL default, to confirm]).
pub const DEFAULT_SI: &str = "100*(R-L)/(0.5*(R+L))";

#[derive(Clone, Debug, PartialEq)]
enum Node {
    Num(f64),
    R,
    L,
    Neg(Box<Node>),
    Bin(char, Box<Node>, Box<Node>),
    Call(String, Vec<Node>),
}

/// A parsed symmetry-index formula.
#[derive(Clone, Debug, PartialEq)]
pub struct Formula {
    pub text: String,
    root: Node,
}

struct Parser<'a> {
    s: &'a [u8],
    i: usize,
    text: &'a str,
}

impl Parser<'_> {
    fn err(&self, msg: &str) -> ReportError {
        ReportError::Config(format!("si_formula '{}': {msg} at character {}", self.text, self.i + 1))
    }
    fn ws(&mut self) {
        while self.i < self.s.len() && self.s[self.i].is_ascii_whitespace() {
            self.i += 1;
        }
    }
    fn peek(&mut self) -> Option<u8> {
        self.ws();
        self.s.get(self.i).copied()
    }
    fn expr(&mut self) -> Result<Node, ReportError> {
        let mut a = self.term()?;
        while let Some(c @ (b'+' | b'-')) = self.peek() {
            self.i += 1;
            let b = self.term()?;
            a = Node::Bin(c as char, Box::new(a), Box::new(b));
        }
        Ok(a)
    }
    fn term(&mut self) -> Result<Node, ReportError> {
        let mut a = self.factor()?;
        while let Some(c @ (b'*' | b'/')) = self.peek() {
            self.i += 1;
            let b = self.factor()?;
            a = Node::Bin(c as char, Box::new(a), Box::new(b));
        }
        Ok(a)
    }
    fn factor(&mut self) -> Result<Node, ReportError> {
        match self.peek() {
            Some(b'-') => {
                self.i += 1;
                Ok(Node::Neg(Box::new(self.factor()?)))
            }
            Some(b'(') => {
                self.i += 1;
                let e = self.expr()?;
                if self.peek() != Some(b')') {
                    return Err(self.err("expected ')'"));
                }
                self.i += 1;
                Ok(e)
            }
            Some(c) if c.is_ascii_digit() || c == b'.' => {
                let st = self.i;
                while self.i < self.s.len()
                    && (self.s[self.i].is_ascii_digit() || self.s[self.i] == b'.' || self.s[self.i] == b'e')
                {
                    self.i += 1;
                }
                let t = std::str::from_utf8(&self.s[st..self.i]).unwrap_or("");
                t.parse().map(Node::Num).map_err(|_| self.err("bad number"))
            }
            Some(c) if c.is_ascii_alphabetic() => {
                let st = self.i;
                while self.i < self.s.len() && self.s[self.i].is_ascii_alphanumeric() {
                    self.i += 1;
                }
                let name = std::str::from_utf8(&self.s[st..self.i]).unwrap_or("").to_string();
                match name.as_str() {
                    "R" => Ok(Node::R),
                    "L" => Ok(Node::L),
                    "abs" | "max" | "min" => {
                        if self.peek() != Some(b'(') {
                            return Err(self.err("expected '(' after function"));
                        }
                        self.i += 1;
                        let mut args = vec![self.expr()?];
                        while self.peek() == Some(b',') {
                            self.i += 1;
                            args.push(self.expr()?);
                        }
                        if self.peek() != Some(b')') {
                            return Err(self.err("expected ')'"));
                        }
                        self.i += 1;
                        let want = if name == "abs" { 1 } else { 2 };
                        if args.len() != want {
                            return Err(self.err(&format!("{name}() takes {want} argument(s)")));
                        }
                        Ok(Node::Call(name, args))
                    }
                    _ => Err(self.err(&format!("unknown name '{name}' (use R, L, abs, max, min)"))),
                }
            }
            _ => Err(self.err("expected a number, R, L, a function or '('")),
        }
    }
}

fn eval(n: &Node, r: f64, l: f64) -> f64 {
    match n {
        Node::Num(x) => *x,
        Node::R => r,
        Node::L => l,
        Node::Neg(a) => -eval(a, r, l),
        Node::Bin(op, a, b) => {
            let (x, y) = (eval(a, r, l), eval(b, r, l));
            match op {
                '+' => x + y,
                '-' => x - y,
                '*' => x * y,
                _ => x / y,
            }
        }
        Node::Call(f, a) => match f.as_str() {
            "abs" => eval(&a[0], r, l).abs(),
            "max" => eval(&a[0], r, l).max(eval(&a[1], r, l)),
            _ => eval(&a[0], r, l).min(eval(&a[1], r, l)),
        },
    }
}

impl Formula {
    pub fn parse(text: &str) -> Result<Self, ReportError> {
        let mut p = Parser {
            s: text.as_bytes(),
            i: 0,
            text,
        };
        let root = p.expr()?;
        if p.peek().is_some() {
            return Err(p.err("unexpected character"));
        }
        Ok(Formula {
            text: text.to_string(),
            root,
        })
    }
    pub fn default_si() -> Self {
        Formula::parse(DEFAULT_SI).expect("default formula parses")
    }
    /// SI for right value `r` and left value `l`; NaN when either is not finite or the
    /// formula divides by zero.
    pub fn eval(&self, r: f64, l: f64) -> f64 {
        if !(r.is_finite() && l.is_finite()) {
            return f64::NAN;
        }
        let v = eval(&self.root, r, l);
        if v.is_finite() {
            v
        } else {
            f64::NAN
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_and_custom_formulas() {
        let f = Formula::default_si();
        assert!((f.eval(1.1, 0.9) - 20.0).abs() < 1e-12);
        let g = Formula::parse("100 * abs(R - L) / max(R, L)").unwrap();
        assert!((g.eval(0.9, 1.2) - 25.0).abs() < 1e-12);
        assert!((Formula::parse("-R+2*L").unwrap().eval(1.0, 3.0) - 5.0).abs() < 1e-12);
        assert!(Formula::parse("100*(R-X)").is_err());
        assert!(Formula::parse("(R-L").is_err());
        assert!(f.eval(0.0, 0.0).is_nan());
    }
}
