//! `path.to.key=value` overrides of a scene (`floc run --set`).
//!
//! The scene is turned into a JSON tree (serde's externally tagged form), the value — written
//! in RON — is converted to the same form by the small reader below, placed at the path, and
//! the tree is deserialised back into a [`Scene`], so every rule of the file format applies.

use serde_json::{Map, Number, Value};

use crate::error::SceneError;
use crate::scene::Scene;

/// Applies one override. See [`Scene::with_override`].
pub fn apply(scene: &Scene, assignment: &str) -> Result<Scene, SceneError> {
    let bad = |m: String| SceneError::Parse(format!("override `{assignment}`: {m}"));
    let (path, text) = assignment
        .split_once('=')
        .ok_or_else(|| bad("not of the form path.to.key=value".into()))?;
    let path = path.trim();
    let value = RonReader::new(text.trim())
        .read_all()
        .map_err(|m| bad(format!("value is not RON: {m}")))?;
    let mut tree = serde_json::to_value(scene).map_err(|e| bad(e.to_string()))?;
    let mut node = &mut tree;
    for key in path.split('.') {
        node = match node {
            Value::Object(map) => map.get_mut(key),
            _ => None,
        }
        .ok_or_else(|| {
            bad(format!(
                "there is no key `{key}` (or its section is None; set the whole section)"
            ))
        })?;
    }
    *node = value;
    serde_json::from_value(tree).map_err(|e| bad(e.to_string()))
}

/// Reads a RON value into serde's JSON form: `Name` → "Name", `Name(v)` → {"Name": v},
/// `Name(a, b)` → {"Name": [a, b]}, `Name(k: v)` / `(k: v)` → objects, `(a, b)` / `[a, b]` →
/// arrays, `Some(v)` → v, `None` → null.
struct RonReader<'a> {
    s: &'a [u8],
    pos: usize,
    /// Values open around the one being read.
    depth: usize,
}

/// How deeply values may nest in an override (a scene nests five deep): deeper input is
/// refused instead of exhausting the stack.
const MAX_DEPTH: usize = 32;

impl<'a> RonReader<'a> {
    fn new(s: &'a str) -> Self {
        Self {
            s: s.as_bytes(),
            pos: 0,
            depth: 0,
        }
    }

    fn read_all(&mut self) -> Result<Value, String> {
        let v = self.value()?;
        self.ws();
        if self.pos != self.s.len() {
            return Err(format!("unexpected `{}` at {}", self.rest(), self.pos));
        }
        Ok(v)
    }

    fn rest(&self) -> String {
        String::from_utf8_lossy(&self.s[self.pos..]).into_owned()
    }

    fn ws(&mut self) {
        while self.pos < self.s.len() && self.s[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
    }

    fn peek(&mut self) -> Option<u8> {
        self.ws();
        self.s.get(self.pos).copied()
    }

    fn eat(&mut self, c: u8) -> bool {
        if self.peek() == Some(c) {
            self.pos += 1;
            true
        } else {
            false
        }
    }

    fn ident(&mut self) -> String {
        self.ws();
        let start = self.pos;
        while self.pos < self.s.len()
            && (self.s[self.pos].is_ascii_alphanumeric() || self.s[self.pos] == b'_')
        {
            self.pos += 1;
        }
        String::from_utf8_lossy(&self.s[start..self.pos]).into_owned()
    }

    fn value(&mut self) -> Result<Value, String> {
        self.depth += 1;
        let v = if self.depth > MAX_DEPTH {
            Err(format!("values nest deeper than {MAX_DEPTH}"))
        } else {
            self.value_within()
        };
        self.depth -= 1;
        v
    }

    fn value_within(&mut self) -> Result<Value, String> {
        match self.peek() {
            None => Err("empty value".into()),
            Some(b'"') => self.string(),
            Some(b'[') => {
                self.pos += 1;
                Ok(Value::Array(self.items(b']')?))
            }
            Some(b'(') => {
                self.pos += 1;
                self.group()
            }
            Some(c) if c == b'-' || c == b'+' || c == b'.' || c.is_ascii_digit() => self.number(),
            Some(c) if c.is_ascii_alphabetic() || c == b'_' => {
                let name = self.ident();
                match name.as_str() {
                    "true" => return Ok(Value::Bool(true)),
                    "false" => return Ok(Value::Bool(false)),
                    "None" => return Ok(Value::Null),
                    _ => {}
                }
                if !self.eat(b'(') {
                    return Ok(Value::String(name));
                }
                let inner = self.group()?;
                if name == "Some" {
                    return Ok(match inner {
                        Value::Array(mut a) if a.len() == 1 => a.remove(0),
                        other => other,
                    });
                }
                let inner = match inner {
                    Value::Array(mut a) if a.len() == 1 => a.remove(0),
                    other => other,
                };
                let mut m = Map::new();
                m.insert(name, inner);
                Ok(Value::Object(m))
            }
            Some(c) => Err(format!("unexpected `{}`", c as char)),
        }
    }

    /// After `(`: either `k: v, ...)` (object) or `v, ...)` (array).
    fn group(&mut self) -> Result<Value, String> {
        let save = self.pos;
        let key = self.ident();
        if !key.is_empty() && self.eat(b':') {
            let mut m = Map::new();
            let v = self.value()?;
            m.insert(key, v);
            loop {
                if self.eat(b')') {
                    return Ok(Value::Object(m));
                }
                if !self.eat(b',') {
                    return Err(format!("expected `,` or `)` at `{}`", self.rest()));
                }
                if self.eat(b')') {
                    return Ok(Value::Object(m));
                }
                let k = self.ident();
                if k.is_empty() || !self.eat(b':') {
                    return Err(format!("expected `key:` at `{}`", self.rest()));
                }
                let v = self.value()?;
                m.insert(k, v);
            }
        }
        self.pos = save;
        Ok(Value::Array(self.items(b')')?))
    }

    fn items(&mut self, close: u8) -> Result<Vec<Value>, String> {
        let mut out = Vec::new();
        loop {
            if self.eat(close) {
                return Ok(out);
            }
            out.push(self.value()?);
            if self.eat(close) {
                return Ok(out);
            }
            if !self.eat(b',') {
                return Err(format!(
                    "expected `,` or `{}` at `{}`",
                    close as char,
                    self.rest()
                ));
            }
        }
    }

    /// A string in double quotes, with RON's escapes: `\"`, `\\`, `\n`, `\r`, `\t`, `\0`,
    /// `\'` and `\u{…}` (a Unicode scalar value in hex).
    fn string(&mut self) -> Result<Value, String> {
        self.pos += 1;
        let mut bytes = Vec::new();
        loop {
            let Some(&c) = self.s.get(self.pos) else {
                return Err("unterminated string".into());
            };
            self.pos += 1;
            match c {
                b'"' => break,
                b'\\' => {
                    let Some(&e) = self.s.get(self.pos) else {
                        return Err("unterminated string".into());
                    };
                    self.pos += 1;
                    let ch = match e {
                        b'"' => '"',
                        b'\\' => '\\',
                        b'\'' => '\'',
                        b'n' => '\n',
                        b'r' => '\r',
                        b't' => '\t',
                        b'0' => '\0',
                        b'u' => self.unicode_escape()?,
                        other => {
                            return Err(format!(
                                "unknown escape `\\{}` in a string (\\\", \\\\, \\n, \\r, \\t, \\0, \\', \\u{{…}})",
                                String::from_utf8_lossy(&[other])
                            ))
                        }
                    };
                    let mut buf = [0; 4];
                    bytes.extend_from_slice(ch.encode_utf8(&mut buf).as_bytes());
                }
                _ => bytes.push(c),
            }
        }
        String::from_utf8(bytes)
            .map(Value::String)
            .map_err(|_| "the string is not UTF-8".into())
    }

    /// After `\u`: `{hex}`, the character it names.
    fn unicode_escape(&mut self) -> Result<char, String> {
        let bad =
            || "`\\u` must be followed by `{hex}` naming a Unicode character, e.g. `\\u{e9}`".to_string();
        if self.s.get(self.pos) != Some(&b'{') {
            return Err(bad());
        }
        let start = self.pos + 1;
        let len = self.s[start..]
            .iter()
            .take(7)
            .position(|&b| b == b'}')
            .ok_or_else(bad)?;
        let hex = std::str::from_utf8(&self.s[start..start + len]).map_err(|_| bad())?;
        let ch = u32::from_str_radix(hex, 16)
            .ok()
            .and_then(char::from_u32)
            .ok_or_else(bad)?;
        self.pos = start + len + 1;
        Ok(ch)
    }

    fn number(&mut self) -> Result<Value, String> {
        self.ws();
        let start = self.pos;
        while self.pos < self.s.len()
            && matches!(
                self.s[self.pos],
                b'0'..=b'9' | b'.' | b'e' | b'E' | b'+' | b'-' | b'_'
            )
        {
            self.pos += 1;
        }
        let t: String = String::from_utf8_lossy(&self.s[start..self.pos]).replace('_', "");
        if !t.contains(['.', 'e', 'E']) {
            if let Ok(u) = t.parse::<u64>() {
                return Ok(Value::Number(u.into()));
            }
            if let Ok(i) = t.parse::<i64>() {
                return Ok(Value::Number(i.into()));
            }
        }
        let f: f64 = t.parse().map_err(|_| format!("`{t}` is not a number"))?;
        Number::from_f64(f)
            .map(Value::Number)
            .ok_or_else(|| format!("`{t}` is not finite"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Amount, TopWall};

    #[test]
    fn overrides_reach_nested_keys_and_enums() {
        let s = Scene::default();
        let s = s.with_override("walls.top=Reynolds(50.0)").unwrap();
        assert_eq!(s.walls.as_ref().unwrap().top, TopWall::Reynolds(50.0));
        let s = s.with_override("solids.amount=Count(47)").unwrap();
        assert_eq!(s.solids.as_ref().unwrap().amount, Amount::Count(47));
        let s = s.with_override("domain.size=(1e-4, 2e-4, 1e-4)").unwrap();
        assert_eq!(s.domain.size, [1e-4, 2e-4, 1e-4]);
        let s = s.with_override("solids.young_modulus=1e6").unwrap();
        assert_eq!(s.solids.as_ref().unwrap().young_modulus, 1e6);
        let s = s.with_override("output.snapshot_interval=Some(0.01)").unwrap();
        assert_eq!(s.output.snapshot_interval, Some(0.01));
        let s = s.with_override("fluid=None").unwrap();
        assert!(s.fluid.is_none());
    }

    #[test]
    fn strings_read_their_escapes() {
        let s = Scene::default();
        let name = |v: &str| s.with_override(&format!("name={v}")).map(|s| s.name);
        assert_eq!(name(r#""a \"quoted\" name""#).unwrap(), r#"a "quoted" name"#);
        assert_eq!(
            name(r#""back\\slash, tab\t, é\u{e9}""#).unwrap(),
            "back\\slash, tab\t, éé"
        );
        assert_eq!(name(r#""line\nbreak""#).unwrap(), "line\nbreak");
        let e = name(r#""bad \q""#).unwrap_err().to_string();
        assert!(e.contains("unknown escape `\\q`"), "{e}");
        let e = name(r#""\u{110000}""#).unwrap_err().to_string();
        assert!(e.contains("`\\u` must be followed by `{hex}`"), "{e}");
        assert!(name(r#""ends in a backslash\"#)
            .unwrap_err()
            .to_string()
            .contains("unterminated string"));
        // What the scene file reads, the override reads.
        let text = "(name: \"a \\\"quoted\\\" \\u{e9}\")";
        assert_eq!(
            Scene::from_ron(text).unwrap().name,
            name(r#""a \"quoted\" \u{e9}""#).unwrap()
        );
    }

    #[test]
    fn deep_nesting_is_refused_not_a_stack_overflow() {
        let deep = format!("domain.size={}1.0{}", "(".repeat(100_000), ")".repeat(100_000));
        let e = Scene::default().with_override(&deep).unwrap_err().to_string();
        assert!(e.contains("nest deeper than 32"), "{e}");
    }

    #[test]
    fn bad_overrides_name_the_key() {
        let s = Scene::default();
        let e = s.with_override("solids.diamter=1e-6").unwrap_err().to_string();
        assert!(e.contains("diamter"), "{e}");
        let e = s.with_override("solids.adhesion=Sticky").unwrap_err().to_string();
        assert!(e.contains("Sticky") && e.contains("solids.adhesion"), "{e}");
        assert!(s.with_override("solids.diameter").is_err());
    }
}
