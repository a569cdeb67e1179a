//! A reader for the small subset of YAML that calibration files use: OpenCV's FileStorage
//! (`%YAML:1.0` or `%YAML 1.2` header, `!!opencv-matrix` maps of `rows`, `cols`, `dt`, `data`)
//! and ROS `camera_info` files (block maps, flow lists that may span lines, `#` comments).
//!
//! Why hand-written: `%YAML:1.0`, which OpenCV 3 and 4 write, is not valid YAML (a YAML 1.x
//! parser rejects it), OpenCV's local tag needs special handling in every general crate, and
//! these files use only block maps, flow lists and scalars. The subset, exactly: block mappings
//! nested by indentation, plain or quoted scalars, flow sequences `[...]` and flow maps `{...}`
//! (either may span lines), tags (kept on maps, dropped on scalars), comments, directives and
//! document markers. Block sequences (`- item`), anchors and multi-line scalars are refused with
//! an error naming the line.

/// One YAML value of the subset.
#[derive(Debug, Clone, PartialEq)]
pub enum Node {
    Scalar(String),
    Seq(Vec<Node>),
    Map(Mapping),
}

/// A mapping with its tag (`opencv-matrix` for `!!opencv-matrix`), keys in file order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Mapping {
    pub tag: Option<String>,
    entries: Vec<(String, Node)>,
}

/// A numeric matrix field: OpenCV's `!!opencv-matrix`, ROS's `{rows, cols, data}` map, or a flat
/// list (then `rows` is 1 and `cols` the length).
#[derive(Debug, Clone, PartialEq)]
pub struct MatrixField {
    pub rows: usize,
    pub cols: usize,
    /// Row-major values.
    pub data: Vec<f64>,
}

impl Mapping {
    pub fn get(&self, key: &str) -> Option<&Node> {
        self.entries.iter().find(|(k, _)| k == key).map(|(_, v)| v)
    }

    /// The keys, in file order.
    pub fn keys(&self) -> impl Iterator<Item = &str> {
        self.entries.iter().map(|(k, _)| k.as_str())
    }

    pub fn contains(&self, key: &str) -> bool {
        self.get(key).is_some()
    }

    fn require(&self, key: &str) -> Result<&Node, String> {
        self.get(key).ok_or_else(|| format!("field '{key}': missing"))
    }

    /// A scalar as text.
    pub fn text(&self, key: &str) -> Result<&str, String> {
        match self.require(key)? {
            Node::Scalar(s) => Ok(s),
            _ => Err(format!("field '{key}': expected a single value")),
        }
    }

    /// A finite number.
    pub fn number(&self, key: &str) -> Result<f64, String> {
        parse_number(key, self.text(key)?)
    }

    /// A non-negative whole number.
    pub fn count(&self, key: &str) -> Result<usize, String> {
        let v = self.number(key)?;
        if v >= 0.0 && v.fract() == 0.0 {
            Ok(v as usize)
        } else {
            Err(format!("field '{key}': {v} is not a non-negative integer"))
        }
    }

    /// A list of finite numbers.
    pub fn numbers(&self, key: &str) -> Result<Vec<f64>, String> {
        match self.require(key)? {
            Node::Seq(items) => items
                .iter()
                .enumerate()
                .map(|(i, n)| match n {
                    Node::Scalar(s) => parse_number(&format!("{key}[{i}]"), s),
                    _ => Err(format!("field '{key}[{i}]': expected a number")),
                })
                .collect(),
            _ => Err(format!("field '{key}': expected a list [ ... ]")),
        }
    }

    /// A matrix field; `shape`, where given, is the (rows, cols) it must have.
    pub fn matrix(&self, key: &str, shape: Option<(usize, usize)>) -> Result<MatrixField, String> {
        let m = match self.require(key)? {
            Node::Seq(_) => {
                let data = self.numbers(key)?;
                MatrixField {
                    rows: 1,
                    cols: data.len(),
                    data,
                }
            }
            Node::Map(map) => {
                let sub = |e: String| e.replacen("field '", &format!("field '{key}."), 1);
                let rows = map.count("rows").map_err(sub)?;
                let cols = map.count("cols").map_err(sub)?;
                if let Some(Node::Scalar(dt)) = map.get("dt") {
                    // OpenCV's element types: u c w s i f d (one per channel).
                    if !matches!(dt.as_str(), "u" | "c" | "w" | "s" | "i" | "f" | "d") {
                        return Err(format!("field '{key}.dt': '{dt}' is not a one-channel numeric type"));
                    }
                }
                let data = map.numbers("data").map_err(sub)?;
                // Checked: a file may give rows and cols whose product overflows (fuzz: camera_info).
                let needed = rows.checked_mul(cols);
                if needed != Some(data.len()) {
                    return Err(format!(
                        "field '{key}.data': {} numbers, but rows x cols = {rows} x {cols} needs {}",
                        data.len(),
                        needed.map_or("more than memory holds".into(), |n| n.to_string())
                    ));
                }
                MatrixField { rows, cols, data }
            }
            Node::Scalar(_) => return Err(format!("field '{key}': expected a matrix")),
        };
        // A flat list, or any vector shape of a vector, is taken row-major in the wanted shape.
        let flat = matches!(self.get(key), Some(Node::Seq(_)));
        match shape {
            Some((r, c)) if m.data.len() == r * c && (flat || (m.rows, m.cols) == (r, c) || r == 1 || c == 1) => {
                Ok(MatrixField {
                    rows: r,
                    cols: c,
                    data: m.data,
                })
            }
            Some((r, c)) => Err(format!(
                "field '{key}': expected a {r}x{c} matrix, got {}x{}",
                m.rows, m.cols
            )),
            None => Ok(m),
        }
    }

    /// A nested mapping.
    pub fn map(&self, key: &str) -> Result<&Mapping, String> {
        match self.require(key)? {
            Node::Map(m) => Ok(m),
            _ => Err(format!("field '{key}': expected a mapping")),
        }
    }
}

fn parse_number(key: &str, s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("field '{key}': '{s}' is not a number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("field '{key}': '{s}' is not finite"))
    }
}

/// One logical line: indentation, key, the rest after `key:`, and its line number (1-based).
struct Line {
    indent: usize,
    key: String,
    rest: String,
    number: usize,
}

/// Strips a `#` comment that starts the line or follows whitespace, outside quotes.
fn strip_comment(line: &str) -> &str {
    let mut quote = None;
    let mut prev_space = true;
    for (i, c) in line.char_indices() {
        match (quote, c) {
            (None, '"' | '\'') => quote = Some(c),
            (Some(q), _) if c == q => quote = None,
            (None, '#') if prev_space => return &line[..i],
            _ => {}
        }
        prev_space = c.is_whitespace();
    }
    line
}

/// Bracket depth change of a piece of a flow value, outside quotes.
fn depth_change(s: &str) -> i64 {
    let mut quote = None;
    let mut d = 0;
    for c in s.chars() {
        match (quote, c) {
            (None, '"' | '\'') => quote = Some(c),
            (Some(q), _) if c == q => quote = None,
            (None, '[' | '{') => d += 1,
            (None, ']' | '}') => d -= 1,
            _ => {}
        }
    }
    d
}

/// Splits text into logical lines, joining flow values that span lines.
fn logical_lines(text: &str) -> Result<Vec<Line>, String> {
    let mut out: Vec<Line> = Vec::new();
    let mut open = 0i64;
    for (n, raw) in text.lines().enumerate() {
        let number = n + 1;
        let line = strip_comment(raw).trim_end();
        if open > 0 {
            if let Some(last) = out.last_mut() {
                last.rest.push(' ');
                last.rest.push_str(line.trim());
                open += depth_change(line);
            }
            continue;
        }
        let trimmed = line.trim_start();
        if trimmed.is_empty()
            || trimmed.starts_with('%')
            || trimmed == "---"
            || trimmed == "..."
            || trimmed.starts_with("--- ")
        {
            continue;
        }
        if line.starts_with('\t') {
            return Err(format!("line {number}: tabs are not allowed for indentation"));
        }
        if trimmed.starts_with("- ") || trimmed == "-" {
            return Err(format!(
                "line {number}: block sequences ('- item') are not supported; write [a, b, ...]"
            ));
        }
        let indent = line.len() - trimmed.len();
        let (key, rest) =
            split_key(trimmed).ok_or_else(|| format!("line {number}: expected 'key: value', got '{trimmed}'"))?;
        open = depth_change(rest);
        out.push(Line {
            indent,
            key: unquote(key).to_string(),
            rest: rest.to_string(),
            number,
        });
    }
    if open > 0 {
        let n = out.last().map_or(0, |l| l.number);
        return Err(format!("line {n}: unclosed '[' or '{{' (the file ends inside a list)"));
    }
    Ok(out)
}

/// `key: rest` or `key:` (the colon must be followed by a space or end the line).
fn split_key(s: &str) -> Option<(&str, &str)> {
    let bytes = s.as_bytes();
    let i = (0..bytes.len()).find(|&i| bytes[i] == b':' && (i + 1 == bytes.len() || bytes[i + 1] == b' '))?;
    let key = s[..i].trim();
    (!key.is_empty()).then(|| (key, s[i + 1..].trim()))
}

fn unquote(s: &str) -> &str {
    let s = s.trim();
    for q in ['"', '\''] {
        if s.len() >= 2 && s.starts_with(q) && s.ends_with(q) {
            return &s[1..s.len() - 1];
        }
    }
    s
}

/// Splits `rest` into an optional tag and the value text.
fn split_tag(rest: &str) -> (Option<String>, &str) {
    if rest.starts_with('!') {
        let end = rest.find(' ').unwrap_or(rest.len());
        let tag = rest[..end].trim_start_matches('!').to_string();
        (Some(tag), rest[end..].trim())
    } else {
        (None, rest)
    }
}

/// Splits a flow collection's inside at top-level commas.
fn split_flow(inner: &str) -> Vec<&str> {
    let mut parts = Vec::new();
    let (mut depth, mut start, mut quote) = (0i64, 0, None);
    for (i, c) in inner.char_indices() {
        match (quote, c) {
            (None, '"' | '\'') => quote = Some(c),
            (Some(q), _) if c == q => quote = None,
            (None, '[' | '{') => depth += 1,
            (None, ']' | '}') => depth -= 1,
            (None, ',') if depth == 0 => {
                parts.push(inner[start..i].trim());
                start = i + 1;
            }
            _ => {}
        }
    }
    parts.push(inner[start..].trim());
    if parts.last() == Some(&"") {
        parts.pop(); // a trailing comma, or an empty collection
    }
    parts
}

/// The deepest nesting of maps and lists a document may have. Calibration files nest two or
/// three levels; the parser recurses once per level, so an unbounded depth would let a file
/// overflow the stack.
pub const MAX_NESTING: usize = 32;

fn check_nesting(depth: usize, number: usize) -> Result<(), String> {
    if depth > MAX_NESTING {
        return Err(format!(
            "line {number}: nested deeper than {MAX_NESTING} levels (MAX_NESTING)"
        ));
    }
    Ok(())
}

/// Parses an inline value: a flow sequence, a flow map or a scalar, `depth` levels down.
fn parse_inline(value: &str, number: usize, depth: usize) -> Result<Node, String> {
    check_nesting(depth, number)?;
    let (tag, value) = split_tag(value);
    if let Some(inner) = value.strip_prefix('[') {
        let inner = inner
            .strip_suffix(']')
            .ok_or_else(|| format!("line {number}: text after the closing ']'"))?;
        let items = split_flow(inner)
            .into_iter()
            .map(|p| parse_inline(p, number, depth + 1))
            .collect::<Result<_, _>>()?;
        return Ok(Node::Seq(items));
    }
    if let Some(inner) = value.strip_prefix('{') {
        let inner = inner
            .strip_suffix('}')
            .ok_or_else(|| format!("line {number}: text after the closing '}}'"))?;
        let mut map = Mapping {
            tag,
            entries: Vec::new(),
        };
        for part in split_flow(inner) {
            let (k, v) =
                split_key(part).ok_or_else(|| format!("line {number}: expected 'key: value' in '{{{inner}}}'"))?;
            insert(
                &mut map,
                unquote(k).to_string(),
                parse_inline(v, number, depth + 1)?,
                number,
            )?;
        }
        return Ok(Node::Map(map));
    }
    if value.starts_with('&') || value.starts_with('*') {
        return Err(format!("line {number}: anchors and aliases are not supported"));
    }
    if value.starts_with('|') || value.starts_with('>') {
        return Err(format!("line {number}: multi-line scalars are not supported"));
    }
    Ok(Node::Scalar(unquote(value).to_string()))
}

fn insert(map: &mut Mapping, key: String, node: Node, number: usize) -> Result<(), String> {
    if map.contains(&key) {
        return Err(format!("line {number}: duplicate key '{key}'"));
    }
    map.entries.push((key, node));
    Ok(())
}

/// Parses the block mapping whose keys sit at `indent`, from `lines[*pos]` on, `depth` levels down.
fn parse_block(
    lines: &[Line],
    pos: &mut usize,
    indent: usize,
    tag: Option<String>,
    depth: usize,
) -> Result<Mapping, String> {
    if let Some(line) = lines.get(*pos) {
        check_nesting(depth, line.number)?;
    }
    let mut map = Mapping {
        tag,
        entries: Vec::new(),
    };
    while let Some(line) = lines.get(*pos) {
        if line.indent < indent {
            break;
        }
        if line.indent > indent {
            return Err(format!(
                "line {}: unexpected indentation of '{}'",
                line.number, line.key
            ));
        }
        *pos += 1;
        let (tag, value) = split_tag(&line.rest);
        let node = if value.is_empty() {
            match lines.get(*pos) {
                Some(next) if next.indent > indent => Node::Map(parse_block(lines, pos, next.indent, tag, depth + 1)?),
                _ => Node::Scalar(String::new()),
            }
        } else {
            parse_inline(&line.rest, line.number, depth + 1)?
        };
        insert(&mut map, line.key.clone(), node, line.number)?;
    }
    Ok(map)
}

/// Parses a document of the subset into its top-level mapping.
pub fn parse(text: &str) -> Result<Mapping, String> {
    let lines = logical_lines(text)?;
    let mut pos = 0;
    let indent = lines.first().map_or(0, |l| l.indent);
    let map = parse_block(&lines, &mut pos, indent, None, 0)?;
    if let Some(line) = lines.get(pos) {
        return Err(format!(
            "line {}: '{}' is indented less than the first key",
            line.number, line.key
        ));
    }
    Ok(map)
}

/// Whether `text` looks like YAML (a directive, a document marker, or `key:` lines) rather than
/// one of the `key=value` or `key: numbers` text formats.
pub fn looks_like_yaml(text: &str) -> bool {
    let first = text.lines().map(|l| strip_comment(l).trim()).find(|l| !l.is_empty());
    matches!(first, Some(l) if l.starts_with("%YAML") || l == "---")
        || parse(text).is_ok_and(|m| m.entries.iter().any(|(_, v)| matches!(v, Node::Map(_) | Node::Seq(_))))
}

#[cfg(test)]
mod tests {
    use super::*;

    const OPENCV_10: &str = "%YAML:1.0
---
M1: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 536.07, 0., 342.37, 0.,
       536.01, 235.53, 0., 0., 1. ]
image_width: 640
";

    #[test]
    fn reads_an_opencv_matrix_across_lines() {
        let doc = parse(OPENCV_10).unwrap();
        let m = doc.matrix("M1", Some((3, 3))).unwrap();
        assert_eq!(m.data.len(), 9);
        assert_eq!(m.data[4], 536.01);
        assert_eq!(doc.map("M1").unwrap().tag.as_deref(), Some("opencv-matrix"));
        assert_eq!(doc.count("image_width").unwrap(), 640);
        assert!(looks_like_yaml(OPENCV_10));
    }

    #[test]
    fn ros_comments_flow_maps_and_flat_lists() {
        let doc = parse(
            "# header\nimage_width: 640 # px\ncamera_name: \"narrow_stereo/left\"\nD: [0.1, -0.2, 0, 0, 0]\nK: {rows: 3, cols: 1, data: [1, 2, 3]}\n",
        )
        .unwrap();
        assert_eq!(doc.text("camera_name").unwrap(), "narrow_stereo/left");
        assert_eq!(doc.matrix("D", Some((1, 5))).unwrap().data[1], -0.2);
        assert_eq!(doc.matrix("K", Some((3, 1))).unwrap().data, vec![1.0, 2.0, 3.0]);
    }

    #[test]
    fn errors_name_line_and_field() {
        let e = parse("a: 1\n  b: 2\n").unwrap_err();
        assert!(e.contains("line 2"), "{e}");
        let e = parse("M1: [1, 2,\n 3").unwrap_err();
        assert!(e.contains("unclosed"), "{e}");
        let e = parse("l:\n  - 1\n").unwrap_err();
        assert!(e.contains("line 2") && e.contains("block sequences"), "{e}");
        let doc = parse("M: !!opencv-matrix\n  rows: 3\n  cols: 3\n  dt: d\n  data: [1, 2]\n").unwrap();
        let e = doc.matrix("M", None).unwrap_err();
        assert!(e.contains("'M.data'") && e.contains("needs 9"), "{e}");
        let doc = parse("M: [1, x]\n").unwrap();
        let e = doc.matrix("M", None).unwrap_err();
        assert!(e.contains("M[1]") && e.contains("'x'"), "{e}");
        assert!(parse("a: 1\na: 2\n").unwrap_err().contains("duplicate"));
    }
}
