//! Arithmetic expressions of a position, for the initial velocity and
//! displacement fields of a custom scene's fluid blocks
//! (`velocity = ["-cos(2*pi*x)*sin(2*pi*y)", "0"]`).
//!
//! The grammar: numbers (`1`, `2.5e-3`), the variables `x` and `y` (m), the
//! constants `pi`, `tau` and `e`, `+ - * / ^` (`^` binds tightest and to the
//! right), unary minus, parentheses and the functions `sin cos tan asin acos
//! atan sinh cosh tanh exp ln sqrt abs`. Evaluated in f64.

use std::fmt;

/// A parsed expression.
#[derive(Clone, Debug, PartialEq)]
pub enum Expr {
    /// A number.
    Number(f64),
    /// `x`.
    X,
    /// `y`.
    Y,
    /// `-a`.
    Negate(Box<Expr>),
    /// `a op b`.
    Binary(Op, Box<Expr>, Box<Expr>),
    /// `f(a)`.
    Call(Function, Box<Expr>),
}

/// A binary operator.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Op {
    /// `+`.
    Add,
    /// `-`.
    Subtract,
    /// `*`.
    Multiply,
    /// `/`.
    Divide,
    /// `^`.
    Power,
}

/// A function of one argument.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Function {
    /// sin.
    Sin,
    /// cos.
    Cos,
    /// tan.
    Tan,
    /// asin.
    Asin,
    /// acos.
    Acos,
    /// atan.
    Atan,
    /// sinh.
    Sinh,
    /// cosh.
    Cosh,
    /// tanh.
    Tanh,
    /// exp.
    Exp,
    /// Natural logarithm.
    Ln,
    /// Square root.
    Sqrt,
    /// Absolute value.
    Abs,
}

const FUNCTIONS: &[(&str, Function)] = &[
    ("sin", Function::Sin),
    ("cos", Function::Cos),
    ("tan", Function::Tan),
    ("asin", Function::Asin),
    ("acos", Function::Acos),
    ("atan", Function::Atan),
    ("sinh", Function::Sinh),
    ("cosh", Function::Cosh),
    ("tanh", Function::Tanh),
    ("exp", Function::Exp),
    ("ln", Function::Ln),
    ("sqrt", Function::Sqrt),
    ("abs", Function::Abs),
];

/// Why an expression did not parse: the message and the character offset.
#[derive(Clone, Debug, PartialEq)]
pub struct ParseError {
    /// What is wrong.
    pub message: String,
    /// Where (0-based character offset).
    pub at: usize,
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} at character {}", self.message, self.at + 1)
    }
}

impl std::error::Error for ParseError {}

impl Expr {
    /// Parses `text`.
    pub fn parse(text: &str) -> Result<Self, ParseError> {
        let mut parser = Parser {
            chars: text.chars().collect(),
            at: 0,
            depth: 0,
        };
        let expr = parser.sum()?;
        parser.skip_space();
        if parser.at < parser.chars.len() {
            return Err(parser.error(format!("unexpected `{}`", parser.chars[parser.at])));
        }
        Ok(expr)
    }

    /// The value at position (`x`, `y`).
    pub fn eval(&self, x: f64, y: f64) -> f64 {
        match self {
            Self::Number(v) => *v,
            Self::X => x,
            Self::Y => y,
            Self::Negate(a) => -a.eval(x, y),
            Self::Binary(op, a, b) => {
                let (a, b) = (a.eval(x, y), b.eval(x, y));
                match op {
                    Op::Add => a + b,
                    Op::Subtract => a - b,
                    Op::Multiply => a * b,
                    Op::Divide => a / b,
                    Op::Power => a.powf(b),
                }
            }
            Self::Call(f, a) => {
                let a = a.eval(x, y);
                match f {
                    Function::Sin => a.sin(),
                    Function::Cos => a.cos(),
                    Function::Tan => a.tan(),
                    Function::Asin => a.asin(),
                    Function::Acos => a.acos(),
                    Function::Atan => a.atan(),
                    Function::Sinh => a.sinh(),
                    Function::Cosh => a.cosh(),
                    Function::Tanh => a.tanh(),
                    Function::Exp => a.exp(),
                    Function::Ln => a.ln(),
                    Function::Sqrt => a.sqrt(),
                    Function::Abs => a.abs(),
                }
            }
        }
    }
}

struct Parser {
    chars: Vec<char>,
    at: usize,
    /// Nesting depth (parentheses, calls, signs), bounded by [`MAX_DEPTH`].
    depth: usize,
}

/// The deepest nesting an expression may have.
const MAX_DEPTH: usize = 64;

impl Parser {
    fn error(&self, message: String) -> ParseError {
        ParseError {
            message,
            at: self.at,
        }
    }

    fn skip_space(&mut self) {
        while self.chars.get(self.at).is_some_and(|c| c.is_whitespace()) {
            self.at += 1;
        }
    }

    fn peek(&mut self) -> Option<char> {
        self.skip_space();
        self.chars.get(self.at).copied()
    }

    /// sum := product (('+' | '-') product)*
    fn sum(&mut self) -> Result<Expr, ParseError> {
        let mut left = self.product()?;
        while let Some(c @ ('+' | '-')) = self.peek() {
            self.at += 1;
            let right = self.product()?;
            let op = if c == '+' { Op::Add } else { Op::Subtract };
            left = Expr::Binary(op, Box::new(left), Box::new(right));
        }
        Ok(left)
    }

    /// product := unary (('*' | '/') unary)*
    fn product(&mut self) -> Result<Expr, ParseError> {
        let mut left = self.unary()?;
        while let Some(c @ ('*' | '/')) = self.peek() {
            self.at += 1;
            let right = self.unary()?;
            let op = if c == '*' { Op::Multiply } else { Op::Divide };
            left = Expr::Binary(op, Box::new(left), Box::new(right));
        }
        Ok(left)
    }

    /// unary := '-' unary | '+' unary | power
    fn unary(&mut self) -> Result<Expr, ParseError> {
        self.depth += 1;
        let result = self.unary_inner();
        self.depth -= 1;
        result
    }

    fn unary_inner(&mut self) -> Result<Expr, ParseError> {
        if self.depth > MAX_DEPTH {
            return Err(self.error(format!("nested deeper than {MAX_DEPTH} levels")));
        }
        match self.peek() {
            Some('-') => {
                self.at += 1;
                Ok(Expr::Negate(Box::new(self.unary()?)))
            }
            Some('+') => {
                self.at += 1;
                self.unary()
            }
            _ => self.power(),
        }
    }

    /// power := atom ('^' unary)?
    fn power(&mut self) -> Result<Expr, ParseError> {
        let base = self.atom()?;
        if self.peek() == Some('^') {
            self.at += 1;
            let exponent = self.unary()?;
            return Ok(Expr::Binary(Op::Power, Box::new(base), Box::new(exponent)));
        }
        Ok(base)
    }

    fn atom(&mut self) -> Result<Expr, ParseError> {
        match self.peek() {
            None => Err(self.error("the expression ends where a value is expected".into())),
            Some('(') => {
                self.at += 1;
                let inner = self.sum()?;
                if self.peek() != Some(')') {
                    return Err(self.error("expected `)`".into()));
                }
                self.at += 1;
                Ok(inner)
            }
            Some(c) if c.is_ascii_digit() || c == '.' => self.number(),
            Some(c) if c.is_ascii_alphabetic() => {
                let start = self.at;
                while self
                    .chars
                    .get(self.at)
                    .is_some_and(|c| c.is_ascii_alphanumeric() || *c == '_')
                {
                    self.at += 1;
                }
                let name: String = self.chars[start..self.at].iter().collect();
                match name.as_str() {
                    "x" => return Ok(Expr::X),
                    "y" => return Ok(Expr::Y),
                    "pi" => return Ok(Expr::Number(std::f64::consts::PI)),
                    "tau" => return Ok(Expr::Number(std::f64::consts::TAU)),
                    "e" => return Ok(Expr::Number(std::f64::consts::E)),
                    _ => {}
                }
                let Some((_, function)) = FUNCTIONS.iter().find(|(n, _)| *n == name) else {
                    self.at = start;
                    return Err(self.error(format!(
                        "unknown name `{name}`: allowed x, y, pi, tau, e and the functions {}",
                        FUNCTIONS
                            .iter()
                            .map(|(n, _)| *n)
                            .collect::<Vec<_>>()
                            .join(", ")
                    )));
                };
                if self.peek() != Some('(') {
                    return Err(self.error(format!("expected `(` after `{name}`")));
                }
                self.at += 1;
                let argument = self.sum()?;
                if self.peek() != Some(')') {
                    return Err(self.error("expected `)`".into()));
                }
                self.at += 1;
                Ok(Expr::Call(*function, Box::new(argument)))
            }
            Some(c) => Err(self.error(format!("unexpected `{c}`"))),
        }
    }

    fn number(&mut self) -> Result<Expr, ParseError> {
        let start = self.at;
        let digits = |p: &mut Self| {
            while p
                .chars
                .get(p.at)
                .is_some_and(|c| c.is_ascii_digit() || *c == '.')
            {
                p.at += 1;
            }
        };
        digits(self);
        if self
            .chars
            .get(self.at)
            .is_some_and(|c| *c == 'e' || *c == 'E')
            && self.chars.get(self.at + 1).is_some_and(|c| {
                c.is_ascii_digit()
                    || ((*c == '-' || *c == '+')
                        && self
                            .chars
                            .get(self.at + 2)
                            .is_some_and(char::is_ascii_digit))
            })
        {
            self.at += 2;
            digits(self);
        }
        let text: String = self.chars[start..self.at].iter().collect();
        text.parse().map(Expr::Number).map_err(|_| ParseError {
            message: format!("`{text}` is not a number"),
            at: start,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn value(text: &str, x: f64, y: f64) -> f64 {
        Expr::parse(text).expect(text).eval(x, y)
    }

    #[test]
    fn precedence_and_functions() {
        assert_eq!(value("1 + 2 * 3", 0.0, 0.0), 7.0);
        assert_eq!(value("-2^2", 0.0, 0.0), -4.0);
        assert_eq!(value("2^3^2", 0.0, 0.0), 512.0);
        assert_eq!(value("(1 + 2) * x - y / 4", 2.0, 4.0), 5.0);
        assert_eq!(value("2.5e-1 * 4", 0.0, 0.0), 1.0);
        assert!((value("-cos(2*pi*x)*sin(2*pi*y)", 0.0, 0.25) + 1.0).abs() < 1e-12);
        assert!((value("sqrt(abs(-16)) + ln(e)", 0.0, 0.0) - 5.0).abs() < 1e-12);
    }

    #[test]
    fn errors_say_what_and_where() {
        let e = Expr::parse("2 * z").unwrap_err().to_string();
        assert!(
            e.contains("unknown name `z`") && e.contains("character 5"),
            "{e}"
        );
        assert!(Expr::parse("sin(x").is_err());
        assert!(Expr::parse("1 +").is_err());
        assert!(Expr::parse("1 2").is_err());
        assert!(Expr::parse("").is_err());
        let deep = format!("{}x{}", "(".repeat(10_000), ")".repeat(10_000));
        let e = Expr::parse(&deep).unwrap_err().to_string();
        assert!(e.contains("nested deeper"), "{e}");
        assert!(Expr::parse(&"-".repeat(100_000)).is_err());
        assert!(Expr::parse(&format!("{}1", "2^".repeat(100_000))).is_err());
    }
}
