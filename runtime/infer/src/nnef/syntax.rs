//! The text of an NNEF `graph.nnef`, as `awda-run convert` writes it: a header, optional
//! fragments (skipped: the manifest lies beside the archive), and one graph body of
//! `name = expression;` assignments.

use std::fmt;

/// An expression on the right of an assignment or in an argument.
#[derive(Clone, Debug, PartialEq)]
pub enum Expr {
    /// A name bound earlier in the graph.
    Ident(String),
    /// A number as written (`3`, `-0.5`, `1e-5`): integer or float is decided on use.
    Number(String),
    /// A quoted string.
    Str(String),
    /// `true` or `false`.
    Bool(bool),
    /// `[a, b, ...]`.
    Array(Vec<Expr>),
    /// `(a, b, ...)`.
    Tuple(Vec<Expr>),
    /// `op(args)` or `op<type>(args)`.
    Call(Call),
}

/// An operator invocation.
#[derive(Clone, Debug, PartialEq)]
pub struct Call {
    /// Operator name.
    pub op: String,
    /// Arguments in order; named ones carry their name.
    pub args: Vec<(Option<String>, Expr)>,
}

/// One `name = expression;` statement.
#[derive(Clone, Debug, PartialEq)]
pub struct Assignment {
    /// The bound name.
    pub name: String,
    /// What it is bound to.
    pub value: Expr,
}

/// A parsed graph: its declared inputs and outputs, and its body in order.
#[derive(Clone, Debug, PartialEq)]
pub struct Graph {
    /// `extension` lines, as written after the keyword.
    pub extensions: Vec<String>,
    /// Names in `graph network(inputs...)`.
    pub inputs: Vec<String>,
    /// Names in `-> (outputs...)`.
    pub outputs: Vec<String>,
    /// The body.
    pub body: Vec<Assignment>,
}

/// Where and why the text could not be read.
#[derive(Clone, Debug, PartialEq)]
pub struct SyntaxError {
    /// 1-based line.
    pub line: usize,
    /// What was expected.
    pub what: String,
}

impl fmt::Display for SyntaxError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "graph.nnef line {}: {}", self.line, self.what)
    }
}

/// Parses the text of a `graph.nnef`.
pub fn parse(text: &str) -> Result<Graph, SyntaxError> {
    Parser { text, pos: 0 }.graph()
}

struct Parser<'a> {
    text: &'a str,
    pos: usize,
}

type Res<T> = Result<T, SyntaxError>;

impl<'a> Parser<'a> {
    fn err<T>(&self, what: impl Into<String>) -> Res<T> {
        let line = self.text[..self.pos].matches('\n').count() + 1;
        Err(SyntaxError {
            line,
            what: what.into(),
        })
    }

    fn rest(&self) -> &'a str {
        &self.text[self.pos..]
    }

    /// Skips white space and `#` comments.
    fn skip(&mut self) {
        loop {
            let rest = self.rest();
            let trimmed = rest.trim_start();
            self.pos += rest.len() - trimmed.len();
            if trimmed.starts_with('#') {
                self.pos += trimmed.find('\n').unwrap_or(trimmed.len());
            } else {
                return;
            }
        }
    }

    fn eat(&mut self, token: &str) -> bool {
        self.skip();
        if self.rest().starts_with(token) {
            self.pos += token.len();
            true
        } else {
            false
        }
    }

    fn expect(&mut self, token: &str) -> Res<()> {
        if self.eat(token) {
            Ok(())
        } else {
            let got: String = self.rest().chars().take(20).collect();
            self.err(format!("expected `{token}`, found `{got}`"))
        }
    }

    fn ident(&mut self) -> Res<String> {
        self.skip();
        let rest = self.rest();
        let len = rest
            .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
            .unwrap_or(rest.len());
        if len == 0 || rest.starts_with(|c: char| c.is_ascii_digit()) {
            return self.err("expected a name");
        }
        self.pos += len;
        Ok(rest[..len].to_string())
    }

    fn graph(mut self) -> Res<Graph> {
        self.expect("version")?;
        self.until(';')?;
        let mut extensions = Vec::new();
        loop {
            if self.eat("extension") {
                extensions.push(self.until(';')?.trim().to_string());
            } else if self.eat("fragment") {
                self.skip_fragment()?;
            } else {
                break;
            }
        }
        self.expect("graph")?;
        self.ident()?;
        let inputs = self.names()?;
        self.expect("->")?;
        let outputs = self.names()?;
        self.expect("{")?;
        let mut body = Vec::new();
        while !self.eat("}") {
            let name = self.ident()?;
            self.expect("=")?;
            let value = self.expr()?;
            self.expect(";")?;
            body.push(Assignment { name, value });
        }
        self.skip();
        if !self.rest().is_empty() {
            return self.err("text after the graph body");
        }
        Ok(Graph {
            extensions,
            inputs,
            outputs,
            body,
        })
    }

    /// Text up to (and consuming) `end`.
    fn until(&mut self, end: char) -> Res<&'a str> {
        let start = self.pos;
        match self.rest().find(end) {
            Some(i) => {
                self.pos += i + 1;
                Ok(&self.text[start..start + i])
            }
            None => self.err(format!("missing `{end}`")),
        }
    }

    /// A fragment's declaration and body, skipped with string literals respected.
    fn skip_fragment(&mut self) -> Res<()> {
        let mut depth = 0usize;
        while let Some(c) = self.rest().chars().next() {
            self.pos += c.len_utf8();
            match c {
                '"' => {
                    self.string_tail()?;
                }
                '{' => depth += 1,
                '}' if depth == 1 => return Ok(()),
                '}' => depth = depth.saturating_sub(1),
                ';' if depth == 0 => return Ok(()),
                _ => {}
            }
        }
        self.err("unterminated fragment")
    }

    /// `(a, b, ...)` of names.
    fn names(&mut self) -> Res<Vec<String>> {
        self.expect("(")?;
        let mut names = Vec::new();
        if self.eat(")") {
            return Ok(names);
        }
        loop {
            names.push(self.ident()?);
            if self.eat(")") {
                return Ok(names);
            }
            self.expect(",")?;
        }
    }

    fn expr(&mut self) -> Res<Expr> {
        self.skip();
        let Some(c) = self.rest().chars().next() else {
            return self.err("unexpected end of text");
        };
        match c {
            '[' => {
                self.pos += 1;
                Ok(Expr::Array(self.list(']')?))
            }
            '(' => {
                self.pos += 1;
                Ok(Expr::Tuple(self.list(')')?))
            }
            '"' => {
                self.pos += 1;
                Ok(Expr::Str(self.string_tail()?))
            }
            '-' | '0'..='9' => Ok(Expr::Number(self.number())),
            _ => {
                let name = self.ident()?;
                match name.as_str() {
                    "true" => return Ok(Expr::Bool(true)),
                    "false" => return Ok(Expr::Bool(false)),
                    _ => {}
                }
                if self.eat("<") {
                    self.until('>')?;
                }
                if self.eat("(") {
                    Ok(Expr::Call(Call {
                        op: name,
                        args: self.args()?,
                    }))
                } else {
                    Ok(Expr::Ident(name))
                }
            }
        }
    }

    fn number(&mut self) -> String {
        let rest = self.rest();
        let len = rest
            .char_indices()
            .find(|&(i, c)| {
                !(c.is_ascii_digit()
                    || c == '.'
                    || c == 'e'
                    || c == 'E'
                    || ((c == '-' || c == '+')
                        && (i == 0 || matches!(rest.as_bytes()[i - 1], b'e' | b'E'))))
            })
            .map_or(rest.len(), |(i, _)| i);
        self.pos += len;
        rest[..len].to_string()
    }

    /// The rest of a string literal after its opening quote, escapes resolved.
    fn string_tail(&mut self) -> Res<String> {
        let mut out = String::new();
        let mut chars = self.rest().char_indices();
        while let Some((i, c)) = chars.next() {
            match c {
                '"' => {
                    self.pos += i + 1;
                    return Ok(out);
                }
                '\\' => match chars.next() {
                    Some((_, 'n')) => out.push('\n'),
                    Some((_, 't')) => out.push('\t'),
                    Some((_, e)) => out.push(e),
                    None => break,
                },
                c => out.push(c),
            }
        }
        self.err("unterminated string")
    }

    fn list(&mut self, end: char) -> Res<Vec<Expr>> {
        let close = end.to_string();
        let mut items = Vec::new();
        if self.eat(&close) {
            return Ok(items);
        }
        loop {
            items.push(self.expr()?);
            if self.eat(&close) {
                return Ok(items);
            }
            self.expect(",")?;
        }
    }

    /// Arguments after `(`: positional, then `name = value`.
    fn args(&mut self) -> Res<Vec<(Option<String>, Expr)>> {
        let mut args = Vec::new();
        if self.eat(")") {
            return Ok(args);
        }
        loop {
            let start = self.pos;
            let named = match self.ident() {
                Ok(name) if self.eat("=") => Some(name),
                _ => {
                    self.pos = start;
                    None
                }
            };
            args.push((named, self.expr()?));
            if self.eat(")") {
                return Ok(args);
            }
            self.expect(",")?;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = r#"version 1.0;

extension tract_registry tract_core;

fragment tract_core_properties(
) -> (properties: (string, tensor<scalar>)[])
{
  properties = [("a", "{\"b\": [1, 2]}\n")];
}

graph network(x) -> (y) {
  x = tract_core_external(shape = [1, 3], datum_type = "U8");
  w = variable<scalar>(label = "w.0", shape = [3]);
  c = [[-0.5, 1e-5]];
  y = conv(x, w, c, padding = [(1, 1), (0, 2)], border = "constant", flag = true);
}
"#;

    #[test]
    fn reads_header_fragments_and_body() {
        let g = parse(TEXT).unwrap();
        assert_eq!(g.extensions, ["tract_registry tract_core"]);
        assert_eq!((g.inputs, g.outputs), (vec!["x".into()], vec!["y".into()]));
        assert_eq!(g.body.len(), 4);
        let Expr::Call(conv) = &g.body[3].value else {
            panic!("not a call")
        };
        assert_eq!(conv.op, "conv");
        assert_eq!(conv.args[0], (None, Expr::Ident("x".into())));
        let tuple =
            |a: &str, b: &str| Expr::Tuple(vec![Expr::Number(a.into()), Expr::Number(b.into())]);
        assert_eq!(
            conv.args[3],
            (
                Some("padding".into()),
                Expr::Array(vec![tuple("1", "1"), tuple("0", "2")])
            )
        );
        assert_eq!(conv.args[5], (Some("flag".into()), Expr::Bool(true)));
        let c = Expr::Array(vec![Expr::Array(vec![
            Expr::Number("-0.5".into()),
            Expr::Number("1e-5".into()),
        ])]);
        assert_eq!(g.body[2].value, c);
        let Expr::Call(var) = &g.body[1].value else {
            panic!("not a call")
        };
        assert_eq!(var.args[0], (Some("label".into()), Expr::Str("w.0".into())));
    }

    #[test]
    fn a_cut_text_says_where() {
        let cut = &TEXT[..TEXT.len() - 40];
        let e = parse(cut).unwrap_err();
        assert!(e.line >= 14, "{e}");
        assert!(parse("version 1.0; graph g(x) -> (y) { y = add(x, ; }").is_err());
        assert!(parse("").is_err());
    }
}
