//! PLY input (Stanford polygon files, as large scanned meshes ship): ASCII, binary little
//! endian and binary big endian, with any elements and properties.
//!
//! The header is read line by line; then every element in order, row by row. What lancer
//! takes: the `x`, `y`, `z` of each `vertex` (any numeric type, rounded to f32 like OBJ
//! positions), its `nx`, `ny`, `nz` when the vertex element has all three (shading normals,
//! per vertex), and the `vertex_indices` (or `vertex_index`) list of each `face`,
//! fan-triangulated; other properties (colours, texture coordinates: no PLY material could
//! use them) and other elements are read past. Every count comes from the file, so none is trusted: a row count
//! larger than the bytes left could hold is an error before anything is allocated for it.
//! Errors name the header line, or the element and row (and for ASCII, the line).

use std::path::Path;

use crate::error::{Error, Result};

/// A parsed PLY: positions, per-vertex normals (empty when the file has none), and
/// triangles as vertex indices (checked to be in range).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlyMesh {
    pub positions: Vec<[f32; 3]>,
    pub normals: Vec<[f32; 3]>,
    pub triangles: Vec<[u32; 3]>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Format {
    Ascii,
    Little,
    Big,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &str) -> Option<Scalar> {
        Some(match name {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    pub(super) fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    pub(super) fn is_integer(self) -> bool {
        !matches!(self, Scalar::F32 | Scalar::F64)
    }
}

#[derive(Clone, Debug)]
pub(super) enum Property {
    Scalar(String, Scalar),
    /// A list: its name, the type of its count, the type of its items.
    List(String, Scalar, Scalar),
}

#[derive(Clone, Debug)]
pub(super) struct Element {
    pub(super) name: String,
    pub(super) count: u64,
    pub(super) properties: Vec<Property>,
}

/// Reads `bytes`, the contents of the PLY file `path` (named in errors).
pub fn parse_ply(path: &Path, bytes: &[u8]) -> Result<PlyMesh> {
    let err = |location: String, message: String| Error::input(path, Some(location), message);
    let (format, elements, body) =
        header(bytes).map_err(|(line, m)| err(format!("line {line}"), m))?;
    // Binary rows of the usual layouts in bulk; anything else (and every error) here.
    if let Some(mesh) = super::ply_binary::parse(format, &elements, body) {
        return Ok(mesh);
    }
    parse_rows(path, format, &elements, body)
}

/// The general reader: every element of `body`, row by row, value by value.
pub(super) fn parse_rows(
    path: &Path,
    format: Format,
    elements: &[Element],
    body: &[u8],
) -> Result<PlyMesh> {
    let err = |location: String, message: String| Error::input(path, Some(location), message);
    let mut reader = Reader {
        bytes: body,
        at: 0,
        format,
        line: 0,
    };
    let mut mesh = PlyMesh::default();
    let mut vertex_count: Option<u64> = None;
    // Faces may come before vertices in a file: indices are checked at the end.
    let mut max_index: Option<(u64, u64, u64)> = None; // (index, element row, ascii line)
    for e in elements {
        let is_vertex = e.name == "vertex";
        let is_face = e.name == "face";
        let scalar = |n: &str| {
            e.properties
                .iter()
                .position(|p| matches!(p, Property::Scalar(name, _) if name == n))
        };
        let xyz: Vec<Option<usize>> = ["x", "y", "z"].map(scalar).to_vec();
        let nxyz: Vec<Option<usize>> = ["nx", "ny", "nz"].map(scalar).to_vec();
        let with_normals = is_vertex && nxyz.iter().all(Option::is_some);
        let indices = e.properties.iter().position(
            |p| matches!(p, Property::List(name, _, _) if name == "vertex_indices" || name == "vertex_index"),
        );
        if is_vertex {
            if xyz.iter().any(Option::is_none) {
                return Err(err(
                    "element vertex".into(),
                    "the vertex element needs x, y and z properties".into(),
                ));
            }
            vertex_count = Some(e.count);
            mesh.positions.reserve(reader.rows_that_fit(e) as usize);
            if with_normals {
                mesh.normals.reserve(reader.rows_that_fit(e) as usize);
            }
        }
        if is_face && indices.is_none() {
            return Err(err(
                "element face".into(),
                "the face element needs a vertex_indices list".into(),
            ));
        }
        let mut corners: Vec<u64> = Vec::new();
        for row in 0..e.count {
            let at = |r: &Reader| format!("element {} row {row}{}", e.name, r.where_());
            reader.start_row();
            let (mut p, mut n) = ([0.0f32; 3], [0.0f32; 3]);
            corners.clear();
            for (k, prop) in e.properties.iter().enumerate() {
                match prop {
                    Property::Scalar(_, t) => {
                        let v = reader.value(*t).map_err(|m| err(at(&reader), m))?;
                        if is_vertex && let Some(c) = xyz.iter().position(|&i| i == Some(k)) {
                            p[c] = v as f32;
                        }
                        if with_normals && let Some(c) = nxyz.iter().position(|&i| i == Some(k)) {
                            n[c] = v as f32;
                        }
                    }
                    Property::List(_, count_type, item) => {
                        let n = reader.value(*count_type).map_err(|m| err(at(&reader), m))?;
                        if !(n >= 0.0 && n.fract() == 0.0) {
                            return Err(err(at(&reader), format!("bad list length {n}")));
                        }
                        let take = is_face && Some(k) == indices;
                        for _ in 0..n as u64 {
                            let v = reader.value(*item).map_err(|m| err(at(&reader), m))?;
                            if take {
                                if !(item.is_integer() || v.fract() == 0.0) || v < 0.0 {
                                    return Err(err(at(&reader), format!("bad vertex index {v}")));
                                }
                                corners.push(v as u64);
                            }
                        }
                    }
                }
            }
            reader.end_row().map_err(|m| err(at(&reader), m))?;
            if is_vertex {
                mesh.positions.push(p);
            }
            if with_normals {
                mesh.normals.push(n);
            }
            if is_face {
                if corners.len() < 3 {
                    return Err(err(
                        at(&reader),
                        format!(
                            "a face of {} vertices (at least 3 are needed)",
                            corners.len()
                        ),
                    ));
                }
                let line = reader.line as u64;
                for &c in &corners {
                    if max_index.is_none_or(|m| c > m.0) {
                        max_index = Some((c, row, line));
                    }
                }
                fan(&corners, &mut mesh.triangles);
            }
        }
    }
    let Some(vertices) = vertex_count else {
        return Err(err("header".into(), "no vertex element".into()));
    };
    if let Some((index, row, line)) = max_index
        && index >= vertices
    {
        let place = if format == Format::Ascii {
            format!("element face row {row} (line {line})")
        } else {
            format!("element face row {row}")
        };
        return Err(err(
            place,
            format!("vertex index {index} is out of range: the file has {vertices} vertices"),
        ));
    }
    Ok(mesh)
}

/// The triangles of a face's corners (at least 3) as a fan from the first, into `out`: both
/// readers' triangulation.
pub(super) fn fan(corners: &[u64], out: &mut Vec<[u32; 3]>) {
    for i in 1..corners.len() - 1 {
        out.push([corners[0], corners[i], corners[i + 1]].map(|c| c as u32));
    }
}

pub(super) type HeaderResult<'a> =
    std::result::Result<(Format, Vec<Element>, &'a [u8]), (usize, String)>;

/// The format, the elements and the body after `end_header`.
pub(super) fn header(bytes: &[u8]) -> HeaderResult<'_> {
    let mut at = 0;
    let mut line_no = 0;
    let mut next_line = |at: &mut usize| -> Option<(usize, String)> {
        let rest = &bytes[*at..];
        let end = rest.iter().position(|&b| b == b'\n')?;
        *at += end + 1;
        line_no += 1;
        let line = String::from_utf8_lossy(&rest[..end]);
        Some((line_no, line.trim_end_matches('\r').to_string()))
    };
    match next_line(&mut at) {
        Some((_, l)) if l.trim() == "ply" => {}
        _ => return Err((1, "not a PLY file (the first line must be `ply`)".into())),
    }
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        let Some((n, line)) = next_line(&mut at) else {
            return Err((line_no + 1, "the header has no `end_header` line".into()));
        };
        let words: Vec<&str> = line.split_whitespace().collect();
        let bad = |what: &str| {
            Err((
                n,
                format!("{what}: `{}`", super::obj_parse::quote(line.trim())),
            ))
        };
        match words.as_slice() {
            ["format", f, "1.0"] => {
                format = Some(match *f {
                    "ascii" => Format::Ascii,
                    "binary_little_endian" => Format::Little,
                    "binary_big_endian" => Format::Big,
                    _ => return bad("unknown format"),
                })
            }
            ["comment", ..] | ["obj_info", ..] | [] => {}
            ["element", name, count] => match count.parse::<u64>() {
                Ok(count) => elements.push(Element {
                    name: name.to_string(),
                    count,
                    properties: Vec::new(),
                }),
                Err(_) => return bad("bad element count"),
            },
            ["property", "list", c, i, name] => {
                let (Some(c), Some(i)) = (Scalar::parse(c), Scalar::parse(i)) else {
                    return bad("unknown property type");
                };
                let Some(e) = elements.last_mut() else {
                    return bad("a property before any element");
                };
                e.properties.push(Property::List(name.to_string(), c, i));
            }
            ["property", t, name] => {
                let Some(t) = Scalar::parse(t) else {
                    return bad("unknown property type");
                };
                let Some(e) = elements.last_mut() else {
                    return bad("a property before any element");
                };
                e.properties.push(Property::Scalar(name.to_string(), t));
            }
            ["end_header"] => break,
            _ => return bad("unknown header line"),
        }
    }
    let Some(format) = format else {
        return Err((line_no, "the header has no `format` line".into()));
    };
    Ok((format, elements, &bytes[at..]))
}

/// The body, read value by value.
struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
    format: Format,
    /// ASCII: the line of the row being read (from the end of the header).
    line: usize,
}

impl Reader<'_> {
    /// At most how many rows of `e` the bytes left can hold (each takes at least one byte in
    /// ASCII, its fixed part in binary), so a count in the header cannot make us allocate
    /// more than the file could fill.
    fn rows_that_fit(&self, e: &Element) -> u64 {
        let left = (self.bytes.len() - self.at) as u64;
        let min_row: u64 = match self.format {
            Format::Ascii => 2,
            _ => e
                .properties
                .iter()
                .map(|p| match p {
                    Property::Scalar(_, t) => t.size() as u64,
                    Property::List(_, c, _) => c.size() as u64,
                })
                .sum::<u64>()
                .max(1),
        };
        e.count.min(left / min_row)
    }

    /// ASCII: skips blank lines before a row; `line` becomes the row's line in the body.
    fn start_row(&mut self) {
        if self.format != Format::Ascii {
            return;
        }
        if self.line == 0 {
            self.line = 1;
        }
        while let Some(&b) = self.bytes.get(self.at) {
            if b == b'\n' {
                self.line += 1;
            } else if !b.is_ascii_whitespace() {
                break;
            }
            self.at += 1;
        }
    }

    /// ASCII: a row must end at its line's end.
    fn end_row(&mut self) -> std::result::Result<(), String> {
        if self.format != Format::Ascii {
            return Ok(());
        }
        while self.at < self.bytes.len() && matches!(self.bytes[self.at], b' ' | b'\t' | b'\r') {
            self.at += 1;
        }
        match self.bytes.get(self.at) {
            None => Ok(()),
            Some(b'\n') => {
                self.at += 1;
                self.line += 1;
                Ok(())
            }
            Some(_) => Err("more values on the line than the header declares".into()),
        }
    }

    fn where_(&self) -> String {
        if self.format == Format::Ascii {
            format!(" (body line {})", self.line)
        } else {
            String::new()
        }
    }

    fn value(&mut self, t: Scalar) -> std::result::Result<f64, String> {
        match self.format {
            Format::Ascii => {
                while self.at < self.bytes.len()
                    && matches!(self.bytes[self.at], b' ' | b'\t' | b'\r')
                {
                    self.at += 1;
                }
                let start = self.at;
                while self.at < self.bytes.len() && !self.bytes[self.at].is_ascii_whitespace() {
                    self.at += 1;
                }
                if start == self.at {
                    return Err("the row ends before the values the header declares".into());
                }
                let raw = &self.bytes[start..self.at];
                if let Some(v) = plain_number(raw, t.is_integer()) {
                    return Ok(v);
                }
                let word = std::str::from_utf8(raw).unwrap_or("");
                let v: f64 = if t.is_integer() {
                    word.parse::<i64>().map(|v| v as f64).map_err(|_| ())
                } else {
                    word.parse::<f64>().map_err(|_| ())
                }
                .map_err(|()| format!("bad number `{}`", super::obj_parse::quote(word)))?;
                Ok(v)
            }
            f => {
                let raw = &self.bytes[self.at..];
                let Some(v) = super::ply_binary::value(raw, t, f == Format::Big) else {
                    return Err("the file ends inside this row (truncated)".into());
                };
                self.at += t.size();
                Ok(v)
            }
        }
    }
}

/// An ASCII value in its plainest form, as the standard parsers read it (`i64` for an
/// integer type, then to f64; `f64` for the others), or `None` for them to read: an optional
/// sign and at most 18 digits for an integer; for a float, digits with at most one dot, at
/// most 15 in all and 22 after the dot, so that the digits as an integer and the power of ten
/// are both exact in f64 and one correctly rounded division gives the correctly rounded value
/// (Clinger's fast path, which `str::parse::<f64>` also takes).
#[inline]
fn plain_number(raw: &[u8], integer: bool) -> Option<f64> {
    let (neg, digits) = match raw.first()? {
        b'-' => (true, &raw[1..]),
        b'+' => (false, &raw[1..]),
        _ => (false, raw),
    };
    let (mut m, mut n, mut frac, mut dot) = (0u64, 0, 0, false);
    for &c in digits {
        match c {
            b'0'..=b'9' => {
                m = m * 10 + (c - b'0') as u64;
                n += 1;
                frac += usize::from(dot);
            }
            b'.' if !dot && !integer => dot = true,
            _ => return None,
        }
        if n > if integer { 18 } else { 15 } {
            return None;
        }
    }
    if n == 0 || frac > 22 {
        return None;
    }
    const POW10: [f64; 23] = [
        1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
        1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
    ];
    Some(if integer {
        // The sign on the integer: `-0` is 0 as an i64.
        (if neg { -(m as i64) } else { m as i64 }) as f64
    } else {
        let x = m as f64 / POW10[frac];
        if neg { -x } else { x }
    })
}

/// A PLY text for `mesh` in `format` ("ascii", "binary_little_endian", "binary_big_endian"),
/// with a colour per vertex and an extra element, as scanners write them: for tests and
/// benchmarks.
pub fn write_ply(positions: &[[f32; 3]], faces: &[Vec<u32>], format: &str) -> Vec<u8> {
    write_ply_with_normals(positions, None, faces, format)
}

/// [`write_ply`] with a normal per vertex (`nx`, `ny`, `nz` before the colour).
pub fn write_ply_with_normals(
    positions: &[[f32; 3]],
    normals: Option<&[[f32; 3]]>,
    faces: &[Vec<u32>],
    format: &str,
) -> Vec<u8> {
    let normal_properties = if normals.is_some() {
        "property float nx\nproperty float ny\nproperty float nz\n"
    } else {
        ""
    };
    let mut out = format!(
        "ply\nformat {format} 1.0\ncomment written by lancer\nelement vertex {}\nproperty float x\n\
property float y\nproperty float z\n{normal_properties}\
property uchar red\nproperty uchar green\nproperty uchar blue\nelement face {}\n\
property list uchar int vertex_indices\nelement edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n",
        positions.len(),
        faces.len()
    )
    .into_bytes();
    let big = format == "binary_big_endian";
    let put = |out: &mut Vec<u8>, bytes: &[u8]| {
        if big {
            out.extend(bytes.iter().rev());
        } else {
            out.extend_from_slice(bytes);
        }
    };
    for (i, p) in positions.iter().enumerate() {
        let n: &[f32] = normals.map_or(&[], |n| &n[i][..]);
        if format == "ascii" {
            let values: Vec<String> = p.iter().chain(n).map(f32::to_string).collect();
            out.extend(format!("{} 255 128 0\n", values.join(" ")).into_bytes());
        } else {
            for c in p.iter().chain(n) {
                put(&mut out, &c.to_le_bytes());
            }
            out.extend([255, 128, 0]);
        }
    }
    for f in faces {
        if format == "ascii" {
            let ids: Vec<String> = f.iter().map(u32::to_string).collect();
            out.extend(format!("{} {}\n", f.len(), ids.join(" ")).into_bytes());
        } else {
            out.push(f.len() as u8);
            for &i in f {
                put(&mut out, &(i as i32).to_le_bytes());
            }
        }
    }
    if format == "ascii" {
        out.extend(b"0 1\n");
    } else {
        put(&mut out, &0i32.to_le_bytes());
        put(&mut out, &1i32.to_le_bytes());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> (Vec<[f32; 3]>, Vec<Vec<u32>>) {
        let positions = vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.5],
            [0.0, 1.0, -0.25],
            [0.5, 2.0, 1e-7],
        ];
        let faces = vec![vec![0, 1, 2], vec![0, 2, 3, 4], vec![4, 3, 1]];
        (positions, faces)
    }

    #[test]
    fn plain_numbers_read_as_the_standard_parsers_read_them() {
        let mut words = crate::scene::obj_parse::decimal_cases();
        words.extend(
            [
                "-0",
                "+0",
                "007",
                "123456789012345678",
                "1234567890123456789",
                "999999999999999",
                "0.0000000000000000000001",
                "0.00000000000000000000001",
                "-3",
                "+",
                "1.2",
                "1e5",
            ]
            .map(String::from),
        );
        let mut taken = [0, 0];
        for w in &words {
            for integer in [false, true] {
                let want = if integer {
                    w.parse::<i64>().ok().map(|v| v as f64)
                } else {
                    w.parse::<f64>().ok()
                };
                if let Some(v) = plain_number(w.as_bytes(), integer) {
                    assert_eq!(Some(v.to_bits()), want.map(f64::to_bits), "{w:?} {integer}");
                    taken[usize::from(integer)] += 1;
                }
            }
        }
        // Most random decimals are plain floats; their integers are the words without a dot.
        assert!(
            taken[0] > words.len() * 9 / 10 && taken[1] > words.len() / 20,
            "{taken:?}"
        );
    }

    #[test]
    fn the_three_formats_read_alike() {
        let (positions, faces) = sample();
        let mut results = Vec::new();
        for format in ["ascii", "binary_little_endian", "binary_big_endian"] {
            let bytes = write_ply(&positions, &faces, format);
            results.push(parse_ply(Path::new("t.ply"), &bytes).unwrap());
        }
        assert_eq!(results[0].positions, positions);
        assert_eq!(
            results[0].triangles,
            vec![[0, 1, 2], [0, 2, 3], [0, 3, 4], [4, 3, 1]]
        );
        assert_eq!(results[0], results[1]);
        assert_eq!(results[1], results[2]);
    }

    #[test]
    fn bad_files_are_errors_naming_where() {
        let (positions, faces) = sample();
        let ascii = String::from_utf8(write_ply(&positions, &faces, "ascii")).unwrap();
        let binary = write_ply(&positions, &faces, "binary_little_endian");
        let cases: Vec<(Vec<u8>, &str)> = vec![
            (b"plx\n".to_vec(), "line 1"),
            (
                ascii.replace("end_header\n", "").into_bytes(),
                "header line",
            ),
            (
                ascii.replace("format ascii", "format utf8").into_bytes(),
                "line 2",
            ),
            (
                ascii.replace("3 4 3 1", "3 4 3 9").into_bytes(),
                "out of range",
            ),
            (ascii.replace("3 4 3 1", "2 4 3").into_bytes(), "at least 3"),
            (
                ascii.replace("3 4 3 1", "3 4 x 1").into_bytes(),
                "bad number",
            ),
            (
                ascii
                    .replace("element vertex 5", "element vertex 4000000000")
                    .into_bytes(),
                "row",
            ),
            (binary[..binary.len() - 5].to_vec(), "truncated"),
            (
                {
                    let end = binary
                        .windows(11)
                        .position(|w| w == b"end_header\n")
                        .unwrap();
                    let head = String::from_utf8(binary[..end].to_vec()).unwrap();
                    let mut v = head
                        .replace("element face 3", "element face 3000000000")
                        .into_bytes();
                    v.extend_from_slice(&binary[end..]);
                    v
                },
                "element face",
            ),
        ];
        for (bytes, want) in cases {
            let e = parse_ply(Path::new("bad.ply"), &bytes)
                .unwrap_err()
                .to_string();
            assert!(e.contains("bad.ply") && e.contains(want), "{want}: {e}");
        }
    }
}
