//! Binary PLY bodies decoded in bulk: the fast path of [`super::ply::parse_ply`].
//!
//! The general reader interprets the header for every value it reads (about 180 MB/s, slower
//! than lancer's OBJ text). Most elements have a fixed row layout: all scalars, or a face's
//! index list whose length is the same in every row. Such rows are decoded on every core at
//! fixed offsets; a face element of mixed lengths is walked row by row with its layout
//! worked out once. Anything this does not take as it stands (an error of any kind, odd
//! layouts, indices that are negative or out of range) makes it return `None`, and the
//! general reader then reads the file from the start and names the problem. For every file it
//! accepts, the result is the general reader's, value for value (the same conversions: every
//! value through f64, as there).

use rayon::prelude::*;

use super::ply::{Element, Format, PlyMesh, Property, Scalar, fan};

/// A scalar of type `t` at the start of `raw`, converted to f64 (by both readers); `None`
/// when `raw` is shorter than the type.
#[inline(always)]
pub(super) fn value(raw: &[u8], t: Scalar, big: bool) -> Option<f64> {
    let mut b = [0u8; 8];
    let n = t.size();
    b[..n].copy_from_slice(raw.get(..n)?);
    if big {
        b[..n].reverse();
    }
    Some(match t {
        Scalar::I8 => b[0] as i8 as f64,
        Scalar::U8 => b[0] as f64,
        Scalar::I16 => i16::from_le_bytes([b[0], b[1]]) as f64,
        Scalar::U16 => u16::from_le_bytes([b[0], b[1]]) as f64,
        Scalar::I32 => i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
        Scalar::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
        Scalar::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
        Scalar::F64 => f64::from_le_bytes(b),
    })
}

/// A list length or vertex index: an integer type's non-negative value.
#[inline(always)]
fn count(raw: &[u8], t: Scalar, big: bool) -> Option<u64> {
    let v = value(raw, t, big)?;
    (t.is_integer() && v >= 0.0).then_some(v as u64)
}

/// The byte offset of each property in a row of scalars only, and the row's size; `None` when
/// the element has a list.
fn fixed_layout(e: &Element) -> Option<(Vec<usize>, usize)> {
    let mut offsets = Vec::with_capacity(e.properties.len());
    let mut size = 0;
    for p in &e.properties {
        match p {
            Property::Scalar(_, t) => {
                offsets.push(size);
                size += t.size();
            }
            Property::List(..) => return None,
        }
    }
    Some((offsets, size))
}

/// `rows` rows of `size` bytes from `body[*at..]`, moving `*at` past them; `None` if the body
/// is shorter.
fn take_rows<'a>(body: &'a [u8], at: &mut usize, rows: u64, size: usize) -> Option<&'a [u8]> {
    let len = usize::try_from(rows).ok()?.checked_mul(size)?;
    let region = body.get(*at..at.checked_add(len)?)?;
    *at += len;
    Some(region)
}

/// Decodes a binary PLY body (`format` Little or Big) laid out by `elements`, or `None` for
/// the general reader.
pub(super) fn parse(format: Format, elements: &[Element], body: &[u8]) -> Option<PlyMesh> {
    let big = match format {
        Format::Little => false,
        Format::Big => true,
        Format::Ascii => return None,
    };
    let one = |name: &str| elements.iter().filter(|e| e.name == name).count() == 1;
    if !one("vertex") || !one("face") {
        return None;
    }
    let mut mesh = PlyMesh::default();
    let mut vertices = 0;
    let mut max_index: Option<u64> = None;
    let mut at = 0;
    for e in elements {
        match e.name.as_str() {
            "vertex" => {
                let (offsets, size) = fixed_layout(e)?;
                let rows = take_rows(body, &mut at, e.count, size)?;
                vertices = e.count;
                // The offset and type of the first scalar named `n`, as the general reader
                // takes the first.
                let scalar = |n: &str| {
                    e.properties
                        .iter()
                        .zip(&offsets)
                        .find_map(|(p, &o)| match p {
                            Property::Scalar(name, t) if name == n => Some((o, *t)),
                            _ => None,
                        })
                };
                // With x, y and z the row is at least 3 bytes.
                let xyz = [scalar("x")?, scalar("y")?, scalar("z")?];
                let triple = |fields: [(usize, Scalar); 3]| {
                    rows.par_chunks_exact(size)
                        .map(|row| {
                            fields.map(|(o, t)| {
                                let v = value(&row[o..], t, big);
                                v.expect("a fixed layout's fields lie within its row") as f32
                            })
                        })
                        .collect::<Vec<[f32; 3]>>()
                };
                mesh.positions = triple(xyz);
                if let (Some(x), Some(y), Some(z)) = (scalar("nx"), scalar("ny"), scalar("nz")) {
                    mesh.normals = triple([x, y, z]);
                }
            }
            "face" => {
                let (triangles, max) = faces(e, body, &mut at, big)?;
                mesh.triangles = triangles;
                max_index = max;
            }
            _ => skip(e, body, &mut at, big)?,
        }
    }
    if max_index.is_some_and(|m| m >= vertices) {
        return None;
    }
    Some(mesh)
}

/// A face element's triangles (fans of its index list) and largest index, from `body[*at..]`.
fn faces(
    e: &Element,
    body: &[u8],
    at: &mut usize,
    big: bool,
) -> Option<(Vec<[u32; 3]>, Option<u64>)> {
    // The index list, and the element otherwise one of scalars: a row is [before][count]
    // [items][after] with fixed `before` and `after`.
    let lists: Vec<usize> = (0..e.properties.len())
        .filter(|&k| matches!(e.properties[k], Property::List(..)))
        .collect();
    let [k] = lists[..] else {
        return None;
    };
    let Property::List(name, count_type, item) = &e.properties[k] else {
        unreachable!("a list")
    };
    if !(name == "vertex_indices" || name == "vertex_index") || !item.is_integer() {
        return None;
    }
    let (count_type, item) = (*count_type, *item);
    let scalars = |props: &[Property]| -> usize {
        props
            .iter()
            .map(|p| match p {
                Property::Scalar(_, t) => t.size(),
                Property::List(..) => unreachable!("one list"),
            })
            .sum()
    };
    let before = scalars(&e.properties[..k]);
    let after = scalars(&e.properties[k + 1..]);
    let rows = usize::try_from(e.count).ok()?;
    if rows == 0 {
        return Some((Vec::new(), None));
    }
    // Every row as long as the first: decoded on every core, each row's length checked.
    let first = count(body.get(*at + before..)?, count_type, big)?;
    let n = usize::try_from(first).ok()?;
    let size = n
        .checked_mul(item.size())?
        .checked_add(before + count_type.size() + after)?;
    let mut probe = *at;
    if n >= 3
        && let Some(region) = take_rows(body, &mut probe, e.count, size)
    {
        let uniform = region
            .par_chunks_exact(size)
            .all(|row| count(&row[before..], count_type, big) == Some(first));
        if uniform {
            *at += region.len();
            let corners = |row: &[u8], c: usize| {
                count(
                    &row[before + count_type.size() + c * item.size()..],
                    item,
                    big,
                )
            };
            // Blocks of rows, each filling its own slice of the triangles (allocated zeroed:
            // its pages are faulted in by the core that writes them).
            const BLOCK: usize = 4096;
            let mut triangles = vec![[0u32; 3]; rows * (n - 2)];
            let max = triangles
                .par_chunks_mut(BLOCK * (n - 2))
                .zip(region.par_chunks(BLOCK * size))
                .map(|(out, block)| {
                    let mut out = out.iter_mut();
                    let mut max = 0;
                    for row in block.chunks_exact(size) {
                        let c0 = corners(row, 0)?;
                        let mut prev = corners(row, 1)?;
                        max = max.max(c0).max(prev);
                        for c in 2..n {
                            let next = corners(row, c)?;
                            max = max.max(next);
                            *out.next().expect("n - 2 per row") =
                                [c0, prev, next].map(|i| i as u32);
                            prev = next;
                        }
                    }
                    Some(max)
                })
                .try_reduce(|| 0, |a, b| Some(a.max(b)))?;
            return Some((triangles, Some(max)));
        }
    }
    // Lengths that vary: one row at a time.
    let mut triangles = Vec::new();
    let mut max = None::<u64>;
    let mut corners = Vec::new();
    for _ in 0..rows {
        let row = body.get(*at..)?;
        let n = usize::try_from(count(row.get(before..)?, count_type, big)?).ok()?;
        let items = before + count_type.size();
        let len = items
            .checked_add(n.checked_mul(item.size())?)?
            .checked_add(after)?;
        let row = row.get(..len)?;
        if n < 3 {
            return None;
        }
        corners.clear();
        for c in 0..n {
            corners.push(count(&row[items + c * item.size()..], item, big)?);
        }
        max = corners.iter().copied().chain(max).max();
        fan(&corners, &mut triangles);
        *at += len;
    }
    Some((triangles, max))
}

/// Moves `*at` past an element that lancer does not read.
fn skip(e: &Element, body: &[u8], at: &mut usize, big: bool) -> Option<()> {
    if let Some((_, size)) = fixed_layout(e) {
        return take_rows(body, at, e.count, size).map(|_| ());
    }
    for _ in 0..e.count {
        for p in &e.properties {
            let len = match p {
                Property::Scalar(_, t) => t.size(),
                Property::List(_, c, item) => {
                    let n = count(body.get(*at..)?, *c, big)?;
                    c.size()
                        .checked_add(usize::try_from(n).ok()?.checked_mul(item.size())?)?
                }
            };
            body.get(*at..at.checked_add(len)?)?;
            *at += len;
        }
    }
    Some(())
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::super::ply::{header, parse_rows};
    use super::*;

    /// The bytes of `v` as type `t` (name, size) in the given byte order.
    fn put(out: &mut Vec<u8>, t: &str, v: f64, big: bool) {
        let mut b = match t {
            "char" => vec![v as i8 as u8],
            "uchar" => vec![v as u8],
            "short" => (v as i16).to_le_bytes().to_vec(),
            "ushort" => (v as u16).to_le_bytes().to_vec(),
            "int" => (v as i32).to_le_bytes().to_vec(),
            "uint" => (v as u32).to_le_bytes().to_vec(),
            "float" => (v as f32).to_le_bytes().to_vec(),
            _ => v.to_le_bytes().to_vec(),
        };
        if big {
            b.reverse();
        }
        out.extend(b);
    }

    /// A binary PLY of a grid's vertices (of type `coord`, with normals or not) and its faces
    /// (quads split into triangles when `uniform`, else quads and triangles mixed), each face
    /// row with a flag before and after its list (of `count` and `index` types), an extra
    /// element of lists, the faces first when `faces_first`.
    #[allow(clippy::too_many_arguments)]
    fn file(
        big: bool,
        coord: &str,
        normals: bool,
        count: &str,
        index: &str,
        uniform: bool,
        faces_first: bool,
        n: usize,
    ) -> Vec<u8> {
        let mut faces: Vec<Vec<f64>> = Vec::new();
        for y in 0..n - 1 {
            for x in 0..n - 1 {
                let [a, b, c, d] = [
                    y * n + x,
                    y * n + x + 1,
                    (y + 1) * n + x + 1,
                    (y + 1) * n + x,
                ]
                .map(|i| i as f64);
                if uniform || (x + y) % 3 == 0 {
                    faces.push(vec![a, b, c]);
                    faces.push(vec![a, c, d]);
                } else {
                    faces.push(vec![a, b, c, d]);
                }
            }
        }
        let order = if big {
            "binary_big_endian"
        } else {
            "binary_little_endian"
        };
        let vertex_head = format!(
            "element vertex {}\nproperty {coord} x\nproperty {coord} y\nproperty {coord} z\n{}property uchar red\n",
            n * n,
            if normals {
                "property float nx\nproperty float ny\nproperty float nz\n"
            } else {
                ""
            }
        );
        let face_head = format!(
            "element face {}\nproperty uchar flag\nproperty list {count} {index} vertex_indices\nproperty short tag\n",
            faces.len()
        );
        let extra_head = "element edge 2\nproperty list uchar int pair\nproperty float weight\n";
        let (first, second) = if faces_first {
            (&face_head, &vertex_head)
        } else {
            (&vertex_head, &face_head)
        };
        let mut out = format!("ply\nformat {order} 1.0\n{first}{extra_head}{second}end_header\n")
            .into_bytes();
        let mut vertex_rows = Vec::new();
        for i in 0..n * n {
            let (x, y) = ((i % n) as f64, (i / n) as f64);
            for v in [x * 0.25 - 1.0, y * 0.5, (x * y) * 0.125] {
                put(&mut vertex_rows, coord, v, big);
            }
            if normals {
                for v in [0.0, 0.6, 0.8] {
                    put(&mut vertex_rows, "float", v, big);
                }
            }
            vertex_rows.push(7);
        }
        let mut face_rows = Vec::new();
        for f in &faces {
            face_rows.push(1);
            put(&mut face_rows, count, f.len() as f64, big);
            for &i in f {
                put(&mut face_rows, index, i, big);
            }
            put(&mut face_rows, "short", -3.0, big);
        }
        let mut extra_rows = Vec::new();
        for k in 0..2 {
            extra_rows.push(k + 1);
            for i in 0..=k {
                put(&mut extra_rows, "int", i as f64, big);
            }
            put(&mut extra_rows, "float", 0.5, big);
        }
        let (first, second) = if faces_first {
            (face_rows, vertex_rows)
        } else {
            (vertex_rows, face_rows)
        };
        out.extend(first);
        out.extend(extra_rows);
        out.extend(second);
        out
    }

    /// The fast path's answer for `bytes`, and the general reader's.
    fn both(bytes: &[u8]) -> (Option<PlyMesh>, crate::error::Result<PlyMesh>) {
        let (format, elements, body) = header(bytes).expect("a header");
        let path = Path::new("t.ply");
        (
            parse(format, &elements, body),
            parse_rows(path, format, &elements, body),
        )
    }

    #[test]
    fn bulk_rows_read_as_the_general_reader_reads_them() {
        let mut taken = 0;
        for big in [false, true] {
            for coord in ["float", "double", "int", "short"] {
                for (count, index) in [
                    ("uchar", "int"),
                    ("uchar", "uint"),
                    ("ushort", "ushort"),
                    ("char", "uchar"),
                ] {
                    for uniform in [true, false] {
                        for (normals, faces_first) in [(false, false), (true, false), (false, true)]
                        {
                            let bytes =
                                file(big, coord, normals, count, index, uniform, faces_first, 9);
                            let (fast, general) = both(&bytes);
                            let general = general.expect("a valid file");
                            assert!(!general.triangles.is_empty());
                            assert_eq!(general.normals.is_empty(), !normals);
                            let fast = fast.expect("the usual layouts take the fast path");
                            assert_eq!(fast, general, "{big} {coord} {count} {index} {uniform}");
                            taken += 1;
                        }
                    }
                }
            }
        }
        assert_eq!(taken, 2 * 4 * 4 * 2 * 3);
    }

    #[test]
    fn anything_unusual_is_left_to_the_general_reader() {
        let good = file(false, "float", true, "uchar", "int", true, false, 6);
        let end = good.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
        // Every truncation, and a byte changed anywhere in the body (a list length, an index
        // out of range, a negative one): the fast path gives the general reader's mesh or
        // gives way to it.
        let mut declined = 0;
        let mut cases: Vec<Vec<u8>> = (end..good.len()).map(|k| good[..k].to_vec()).collect();
        for k in end..good.len() {
            for b in [0u8, 2, 200, 255] {
                let mut v = good.clone();
                v[k] = b;
                cases.push(v);
            }
        }
        // Bits, so that a NaN a changed byte makes compares equal to itself.
        type Bits = (Vec<[u32; 3]>, Vec<[u32; 3]>, Vec<[u32; 3]>);
        let bits = |m: PlyMesh| -> Bits {
            let b = |v: &[[f32; 3]]| v.iter().map(|p| p.map(f32::to_bits)).collect();
            (b(&m.positions), b(&m.normals), m.triangles)
        };
        for bytes in &cases {
            let (fast, general) = both(bytes);
            match fast {
                Some(mesh) => assert_eq!(Some(bits(mesh)), general.ok().map(bits)),
                None => declined += 1,
            }
        }
        assert!(declined > cases.len() / 4, "{declined} of {}", cases.len());
        // Layouts it does not take: a float index, a second list, no face element.
        let text = String::from_utf8_lossy(&good[..end]).to_string();
        for (from, to) in [
            (
                "list uchar int vertex_indices",
                "list uchar float vertex_indices",
            ),
            ("property short tag", "property list uchar uchar tag"),
            ("element face", "element facet"),
        ] {
            let mut v = text.replace(from, to).into_bytes();
            v.extend_from_slice(&good[end..]);
            assert_eq!(both(&v).0, None, "{to}");
        }
    }
}
