//! The OBJ text parser: positions and triangles of a whole file, parsed on every core.
//!
//! The text is cut into chunks at line ends. A first parallel pass checks each chunk's UTF-8
//! and counts its lines and its `v`, `vt` and `vn` statements, so that every chunk knows how
//! many of each come before it: line numbers for errors and relative (negative) indices then
//! resolve exactly as in one pass. A second parallel pass parses the chunks; joining them in
//! order keeps positions, triangles and the `mtllib` / `usemtl` statements in file order.
//! A large file is not read whole first ([`parse_obj_streamed`]): the chunks are byte ranges
//! of the file, each taking the lines that start in it, and a worker reads its chunks into one
//! buffer it reuses; a text that needs the two passes is then read whole.
//!
//! The meaning of every statement follows tobj (the semantic reference, checked against it by
//! `tests/obj_loader.rs`): `v x y z [w]` (divided by w) or `v x y z r g b` (colour ignored),
//! `vt` with at least 2 numbers, `vn` with 3, faces fan-triangulated from their first corner,
//! `v/vt/vn` corners with 1-based or negative (relative) indices, which may refer to vertices
//! defined later in the file; lines, points, groups and unknown statements are ignored. Unlike
//! tobj, a face of one or two corners is an error, not silently dropped.

use rayon::prelude::*;

/// A statement that changes how the triangles after it are read.
#[derive(Clone, Debug, PartialEq)]
pub enum Statement {
    /// `mtllib`: the rest of the line, as tobj takes it (one path, spaces included).
    MtlLib(String),
    /// `usemtl NAME`.
    UseMtl(String),
}

/// A parsed OBJ: positions, triangles as position indices (checked to be in range), the
/// vertex normals and which of them each triangle's corners name, and the material statements
/// with the number of triangles read before each.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ObjText {
    pub positions: Vec<[f32; 3]>,
    pub triangles: Vec<[u32; 3]>,
    /// The `vn` statements, in order.
    pub normals: Vec<[f32; 3]>,
    /// The `vt` statements' (u, v), in order.
    pub texcoords: Vec<[f32; 2]>,
    /// Per triangle, the `normals` index of each corner ([`NO_INDEX`] for a corner without
    /// one); empty when no face of the file names a normal (most large meshes), so that such
    /// files cost nothing for it.
    pub triangle_normals: Vec<[u32; 3]>,
    /// The same for texture coordinates (`texcoords` indices).
    pub triangle_texcoords: Vec<[u32; 3]>,
    pub statements: Vec<(usize, Statement)>,
}

/// A face corner that names no normal (or texture coordinate), in
/// [`ObjText::triangle_normals`] (and [`ObjText::triangle_texcoords`]).
pub const NO_INDEX: u32 = u32::MAX;

impl ObjText {
    /// Appends the fan of a face's corners (positions `corners`, normals `normals` and
    /// texture coordinates `uvs`, one per corner), keeping `triangle_normals` and
    /// `triangle_texcoords` empty until some corner names one.
    #[inline(always)]
    fn push_face(&mut self, corners: &[u32], normals: &[u32], uvs: &[u32]) {
        let before = self.triangles.len();
        for i in 1..corners.len() - 1 {
            self.triangles
                .push([corners[0], corners[i], corners[i + 1]]);
        }
        // The common case, a plain face of a plain file, in one test.
        let plain = normals.is_empty()
            && uvs.is_empty()
            && self.triangle_normals.is_empty()
            && self.triangle_texcoords.is_empty();
        if !plain {
            let after = self.triangles.len();
            fan(&mut self.triangle_normals, before, after, normals);
            fan(&mut self.triangle_texcoords, before, after, uvs);
        }
    }
}

/// The fan of per-corner `indices` (empty or all [`NO_INDEX`]: the face names none) over the
/// triangles `before..after`, into `out`, which stays empty while no corner has named any (so
/// files without normals or texture coordinates pay one test a face for them).
#[inline]
fn fan(out: &mut Vec<[u32; 3]>, before: usize, after: usize, indices: &[u32]) {
    if indices.iter().all(|&n| n == NO_INDEX) {
        if !out.is_empty() {
            out.resize(after, [NO_INDEX; 3]);
        }
        return;
    }
    out.resize(before, [NO_INDEX; 3]);
    for i in 1..indices.len() - 1 {
        out.push([indices[0], indices[i], indices[i + 1]]);
    }
}

/// A problem with the text: the 1-based line and what is wrong.
#[derive(Clone, Debug, PartialEq)]
pub struct ParseError {
    pub line: usize,
    pub message: String,
}

/// Target chunk size: big enough to amortise a task, small enough to spread over the cores.
const CHUNK_BYTES: usize = 1 << 19;

/// How many lines and `v`, `vt`, `vn` statements a chunk has (or come before it).
#[derive(Clone, Copy, Debug, Default)]
struct Counts {
    lines: usize,
    v: usize,
    vt: usize,
    vn: usize,
}

impl std::ops::AddAssign for Counts {
    fn add_assign(&mut self, o: Counts) {
        self.lines += o.lines;
        self.v += o.v;
        self.vt += o.vt;
        self.vn += o.vn;
    }
}

/// Parses a whole OBJ text.
pub fn parse_obj(bytes: &[u8]) -> Result<ObjText, ParseError> {
    parse_obj_in_chunks(bytes, CHUNK_BYTES)
}

/// One parsed chunk: its part of the result, its counts, and the largest 0-based `v`, `vt`
/// and `vn` index its faces use (−1 for none).
struct Chunk {
    text: ObjText,
    counts: Counts,
    max_index: [i64; 3],
}

/// Why a chunk could not be parsed on its own.
enum ChunkFail {
    /// An error at a line of the chunk (1-based, counted from the chunk's start).
    At(ParseError),
    /// A relative or out-of-range index: the chunk needs to know what comes before it.
    NeedsCounts,
}

/// Most files are parsed in one parallel pass, every chunk on its own (1-based indices need
/// nothing from the chunks before). A file with relative (negative) indices, an index out of
/// range or any other error is parsed again in two passes, counts first, then every chunk
/// knowing what comes before it: that names the first error in the file, with its line.
fn parse_obj_in_chunks(bytes: &[u8], chunk_bytes: usize) -> Result<ObjText, ParseError> {
    let chunks = split_at_lines(bytes, chunk_bytes);
    let parsed: Vec<Result<Chunk, ChunkFail>> =
        chunks.par_iter().map(|c| parse_chunk_bytes(c)).collect();
    match join_checked(parsed) {
        Some(text) => Ok(text),
        None => parse_with_counts(&chunks),
    }
}

/// The one-pass chunks joined, or `None` when the two-pass parse is needed: a chunk failed
/// (the two-pass parse names the first error in the file: one pass may meet a later syntax
/// error before an earlier index is known to be out of range) or an index is out of range.
fn join_checked(parsed: Vec<Result<Chunk, ChunkFail>>) -> Option<ObjText> {
    let mut total = Counts::default();
    let mut max_index = [-1i64; 3];
    let mut parts = Vec::with_capacity(parsed.len());
    for p in parsed {
        let c = p.ok()?;
        total += c.counts;
        for (m, c) in max_index.iter_mut().zip(c.max_index) {
            *m = (*m).max(c);
        }
        parts.push(c.text);
    }
    // tobj checks texture and normal indices only when the file has some.
    let in_range = max_index[0] < total.v as i64
        && (total.vt == 0 || max_index[1] < total.vt as i64)
        && (total.vn == 0 || max_index[2] < total.vn as i64);
    in_range.then(|| join(parts))
}

/// Parses the OBJ text of `len` bytes that `read_at(buf, offset)` reads (filling `buf`
/// exactly), as [`parse_obj`] would, but without holding the whole text: each worker reads
/// its chunks into one buffer that it reuses. A fresh buffer for the whole text costs a page
/// fault per 4 KiB, and here those faults cost more than the copy (PERF.md). `Ok(None)` when
/// the text needs the two-pass parse (relative indices, an index out of range, any error):
/// the caller then reads it whole and calls [`parse_obj`].
pub fn parse_obj_streamed<R>(len: u64, read_at: R) -> std::io::Result<Option<ObjText>>
where
    R: Fn(&mut [u8], u64) -> std::io::Result<()> + Sync,
{
    parse_streamed_in_chunks(len, &read_at, CHUNK_BYTES as u64)
}

fn parse_streamed_in_chunks<R>(
    len: u64,
    read_at: &R,
    chunk_bytes: u64,
) -> std::io::Result<Option<ObjText>>
where
    R: Fn(&mut [u8], u64) -> std::io::Result<()> + Sync,
{
    let chunks = len.div_ceil(chunk_bytes);
    // A few runs of consecutive chunks per thread: one buffer each, and work to balance.
    let runs = chunks.min(4 * rayon::current_num_threads() as u64).max(1);
    let parsed: Vec<Vec<Result<Chunk, ChunkFail>>> = (0..runs)
        .into_par_iter()
        .map(|r| {
            let mut buf = Vec::new();
            (r * chunks / runs..(r + 1) * chunks / runs)
                .map(|k| {
                    let lines = read_chunk(len, k, chunk_bytes, read_at, &mut buf)?;
                    Ok(parse_chunk_bytes(&buf[lines]))
                })
                .collect()
        })
        .collect::<std::io::Result<_>>()?;
    Ok(join_checked(parsed.into_iter().flatten().collect()))
}

/// Reads into `buf` the lines of chunk `k`: those that start at an offset in
/// `[k * size, (k + 1) * size)` (a line starts at 0 or after a `\n`), each with its `\n`.
/// Returns where they are in `buf` (empty when no line starts in the chunk).
fn read_chunk<R>(
    len: u64,
    k: u64,
    size: u64,
    read_at: &R,
    buf: &mut Vec<u8>,
) -> std::io::Result<std::ops::Range<usize>>
where
    R: Fn(&mut [u8], u64) -> std::io::Result<()> + Sync,
{
    // From the byte before the chunk (whether its first offset starts a line) to its end.
    let from = (k * size).saturating_sub(1);
    let to = ((k + 1) * size).min(len);
    buf.resize((to - from) as usize, 0);
    read_at(buf, from)?;
    let start = if k == 0 {
        0
    } else {
        match buf.iter().position(|&b| b == b'\n') {
            Some(i) => i + 1,
            None => return Ok(0..0),
        }
    };
    // (When the first line start is the next chunk's, it is `buf.len()`, after a `\n`: the
    // range is empty.) The last line runs on to its `\n` (or the end of the text), read in
    // steps.
    let mut end = buf.len();
    let mut at = to;
    while at < len && buf[end - 1] != b'\n' {
        let step = (len - at).min(1 << 16) as usize;
        buf.resize(end + step, 0);
        read_at(&mut buf[end..], at)?;
        match buf[end..].iter().position(|&b| b == b'\n') {
            Some(i) => {
                end += i + 1;
                break;
            }
            None => {
                end += step;
                at += step as u64;
            }
        }
    }
    Ok(start..end)
}

/// The two-pass parse: counts of every chunk, then each chunk with what comes before it.
fn parse_with_counts(chunks: &[&[u8]]) -> Result<ObjText, ParseError> {
    let counted: Vec<Result<(&str, Counts), ParseError>> =
        chunks.par_iter().map(|c| count(c)).collect();
    let mut bases = Vec::with_capacity(chunks.len());
    let mut texts = Vec::with_capacity(chunks.len());
    let mut total = Counts::default();
    for c in counted {
        match c {
            Ok((text, n)) => {
                bases.push(total);
                texts.push(text);
                total += n;
            }
            Err(e) => {
                return Err(ParseError {
                    line: total.lines + e.line,
                    message: e.message,
                });
            }
        }
    }
    let parsed: Vec<Result<Chunk, ChunkFail>> = texts
        .par_iter()
        .zip(&bases)
        .map(|(text, base)| parse_chunk(text, Some((*base, total))))
        .collect();
    let mut parts = Vec::with_capacity(parsed.len());
    for (p, base) in parsed.into_iter().zip(&bases) {
        match p {
            Ok(c) => parts.push(c.text),
            Err(ChunkFail::At(e)) => {
                return Err(ParseError {
                    line: base.lines + e.line,
                    message: e.message,
                });
            }
            Err(ChunkFail::NeedsCounts) => unreachable!("a chunk with counts needs nothing else"),
        }
    }
    Ok(join(parts))
}

/// The chunks' results in order, triangle numbers in statements moved by what comes before.
fn join(parts: Vec<ObjText>) -> ObjText {
    let named = parts.iter().any(|p| !p.triangle_normals.is_empty());
    let textured = parts.iter().any(|p| !p.triangle_texcoords.is_empty());
    let counts: Vec<usize> = parts.iter().map(|p| p.triangles.len()).collect();
    let mut out = ObjText {
        positions: concat(parts.iter().map(|p| &p.positions[..]), None),
        triangles: concat(parts.iter().map(|p| &p.triangles[..]), None),
        normals: concat(parts.iter().map(|p| &p.normals[..]), None),
        texcoords: concat(parts.iter().map(|p| &p.texcoords[..]), None),
        ..ObjText::default()
    };
    // A chunk's corner indices are empty or cover all its triangles: an empty one is padded
    // when another chunk has some.
    let padded = |corners: fn(&ObjText) -> &[[u32; 3]]| {
        concat(
            parts.iter().map(corners),
            Some((&counts[..], [NO_INDEX; 3])),
        )
    };
    if named {
        out.triangle_normals = padded(|p| &p.triangle_normals);
    }
    if textured {
        out.triangle_texcoords = padded(|p| &p.triangle_texcoords);
    }
    let mut before = 0;
    for (p, count) in parts.into_iter().zip(counts) {
        out.statements
            .extend(p.statements.into_iter().map(|(t, s)| (before + t, s)));
        before += count;
    }
    out
}

/// The slices `parts` end to end, copied on every core into an array allocated zeroed (its
/// pages, tens of MB for a large mesh, are then first touched by both cores; the faults cost
/// more than the copy, PERF.md). With `pad = Some((lens, fill))`, an empty part stands for
/// `lens[i]` items `fill`.
fn concat<'a, T: Copy + Default + Send + Sync + 'a>(
    parts: impl Iterator<Item = &'a [T]>,
    pad: Option<(&[usize], T)>,
) -> Vec<T> {
    let parts: Vec<&[T]> = parts.collect();
    let len_of = |i: usize, p: &[T]| match pad {
        Some((lens, _)) if p.is_empty() => lens[i],
        _ => p.len(),
    };
    let total = parts.iter().enumerate().map(|(i, p)| len_of(i, p)).sum();
    let mut out = vec![T::default(); total];
    let mut pieces = Vec::with_capacity(parts.len());
    let mut rest = &mut out[..];
    for (i, p) in parts.iter().enumerate() {
        let (piece, tail) = rest.split_at_mut(len_of(i, p));
        pieces.push(piece);
        rest = tail;
    }
    pieces
        .into_par_iter()
        .zip(parts)
        .for_each(|(piece, part)| match pad {
            Some((_, fill)) if part.is_empty() => piece.fill(fill),
            _ => piece.copy_from_slice(part),
        });
    out
}

/// Cuts `bytes` into pieces of about `size` bytes, each ending just after a `\n` (the last
/// one at the end of the text).
fn split_at_lines(bytes: &[u8], size: usize) -> Vec<&[u8]> {
    let mut chunks = Vec::with_capacity(bytes.len() / size + 1);
    let mut rest = bytes;
    while rest.len() > size {
        let end = match rest[size..].iter().position(|&b| b == b'\n') {
            Some(i) => size + i + 1,
            None => rest.len(),
        };
        let (chunk, tail) = rest.split_at(end);
        chunks.push(chunk);
        rest = tail;
    }
    if !rest.is_empty() || chunks.is_empty() {
        chunks.push(rest);
    }
    chunks
}

/// The lines of a chunk as tobj reads them: split at `\n`, a trailing `\r` removed, and no
/// empty line after a final `\n`.
fn lines(text: &str) -> impl Iterator<Item = &str> {
    let text = text.strip_suffix('\n').unwrap_or(text);
    text.split('\n')
        .filter(move |_| !text.is_empty())
        .map(|l| l.strip_suffix('\r').unwrap_or(l))
}

/// The first pass over a chunk: its UTF-8 (the error names the chunk-relative line) and its
/// counts.
fn count(bytes: &[u8]) -> Result<(&str, Counts), ParseError> {
    let text = utf8(bytes).map_err(|f| match f {
        ChunkFail::At(e) => e,
        ChunkFail::NeedsCounts => unreachable!(),
    })?;
    let mut n = Counts::default();
    for line in lines(text) {
        n.lines += 1;
        match words(line).next() {
            Some("v") => n.v += 1,
            Some("vt") => n.vt += 1,
            Some("vn") => n.vn += 1,
            _ => {}
        }
    }
    Ok((text, n))
}

/// The words of a line, split at white space exactly as `str::split_whitespace` splits them
/// (Unicode white space), with a fast path for ASCII bytes.
fn words(line: &str) -> Words<'_> {
    Words { s: line, at: 0 }
}

struct Words<'a> {
    s: &'a str,
    at: usize,
}

impl Words<'_> {
    /// Whether a white-space character starts at byte `i`, and its length.
    #[inline(always)]
    fn space_at(&self, i: usize) -> Option<usize> {
        let b = self.s.as_bytes()[i];
        if b < 0x80 {
            // The ASCII characters with Unicode's White_Space property.
            matches!(b, b' ' | b'\t' | b'\n' | 0x0b | 0x0c | b'\r').then_some(1)
        } else {
            let c = self.s[i..].chars().next().expect("i is a char boundary");
            c.is_whitespace().then_some(c.len_utf8())
        }
    }
}

impl<'a> Iterator for Words<'a> {
    type Item = &'a str;

    #[inline]
    fn next(&mut self) -> Option<&'a str> {
        let len = self.s.len();
        while self.at < len {
            match self.space_at(self.at) {
                Some(n) => self.at += n,
                None => break,
            }
        }
        if self.at >= len {
            return None;
        }
        let start = self.at;
        while self.at < len && self.space_at(self.at).is_none() {
            // Step over a whole character (a non-ASCII byte starts a multi-byte one).
            let b = self.s.as_bytes()[self.at];
            self.at += if b < 0x80 {
                1
            } else {
                self.s[self.at..].chars().next().map_or(1, char::len_utf8)
            };
        }
        Some(&self.s[start..self.at])
    }
}

/// A decimal number as `str::parse::<f32>` reads it, bit for bit. Plain decimals of at most
/// 7 significant digits and 10 fractional digits (what OBJ exporters write) take the fast
/// lines' reader (`obj_fast::number`, Clinger's fast path: the digits as an integer
/// below 2²⁴ and the power of ten are both exact in f32, so one correctly rounded division
/// gives the correctly rounded value). Anything else (exponents, long mantissas, `inf`, bad
/// text) goes to the standard parser.
#[inline]
pub fn parse_f32(s: &str) -> Option<f32> {
    let mut end = 0;
    match super::obj_fast::number(s.as_bytes(), &mut end) {
        Some(x) if end == s.len() => Some(x),
        _ => s.parse().ok(),
    }
}

/// A chunk as text; the error names the chunk-relative line where it stops being UTF-8.
fn utf8(bytes: &[u8]) -> Result<&str, ChunkFail> {
    std::str::from_utf8(bytes).map_err(|e| {
        ChunkFail::At(ParseError {
            line: 1 + bytes[..e.valid_up_to()]
                .iter()
                .filter(|&&b| b == b'\n')
                .count(),
            message: NOT_UTF8.to_string(),
        })
    })
}

/// The message for a chunk, or a line, that is not UTF-8.
const NOT_UTF8: &str = "the text is not valid UTF-8";

/// At most this many characters of a line are quoted in an error.
const QUOTE_MAX: usize = 120;

/// A line for an error message: at most `QUOTE_MAX` characters, control characters escaped.
pub fn quote(line: &str) -> String {
    let mut q: String = line
        .chars()
        .take(QUOTE_MAX)
        .flat_map(|c| {
            if c.is_control() {
                c.escape_default().collect::<Vec<_>>()
            } else {
                vec![c]
            }
        })
        .collect();
    if line.chars().nth(QUOTE_MAX).is_some() {
        q.push('…');
    }
    q
}

/// One chunk's statements. With `known` (what comes before the chunk, and the file's totals)
/// every index is resolved and checked here; without, the chunk is parsed on its own and
/// gives up on the first relative or invalid index ([`ChunkFail::NeedsCounts`]), leaving the
/// range check of the others to the caller. Error lines count from the chunk's start. Every
/// line takes the general path: this is the two-pass parse ([`parse_chunk_bytes`] is the
/// one-pass parse's).
fn parse_chunk(text: &str, known: Option<(Counts, Counts)>) -> Result<Chunk, ChunkFail> {
    let mut p = ChunkParser::new(known);
    for (k, line) in lines(text).enumerate() {
        p.line(k, line)?;
    }
    Ok(p.finish())
}

/// A chunk parsed on its own (the one-pass parse), from its bytes: the common lines (`v x y
/// z`, `vn x y z`, `f a b c` with 1-based indices) are read where they stand by
/// [`super::obj_fast`]; any other line, or anything unusual in one, is found to its end,
/// checked to be UTF-8 and read by the general path. A chunk that is not UTF-8 fails at its
/// first line that is not (the fast lines are ASCII).
fn parse_chunk_bytes(bytes: &[u8]) -> Result<Chunk, ChunkFail> {
    let mut p = ChunkParser::new(None);
    let (mut at, mut k) = (0, 0);
    while at < bytes.len() {
        let b = &bytes[at..];
        let fast = match b {
            [b'v', b' ', rest @ ..] => super::obj_fast::vector(rest).map(|(v, n)| {
                p.out.positions.push(v);
                p.v += 1;
                n + 2
            }),
            [b'f', b' ', rest @ ..] => match super::obj_fast::triangle(rest) {
                Some((t, n)) => {
                    p.out.push_face(&t, &[], &[]);
                    p.max_index[0] = p.max_index[0].max(t.into_iter().max().unwrap_or(0) as i64);
                    Some(n + 2)
                }
                None => {
                    let ChunkParser {
                        out,
                        corners,
                        normals,
                        uvs,
                        max_index,
                        ..
                    } = &mut p;
                    super::obj_fast::face(rest, corners, [normals, uvs], max_index).map(|n| {
                        out.push_face(corners, normals, uvs);
                        n + 2
                    })
                }
            },
            [b'v', b'n', b' ', rest @ ..] => super::obj_fast::vector(rest).map(|(n, taken)| {
                p.out.normals.push(n);
                p.vn += 1;
                taken + 3
            }),
            _ => None,
        };
        let taken = match fast {
            Some(taken) => taken,
            None => {
                let end = b.iter().position(|&c| c == b'\n');
                let line = &b[..end.unwrap_or(b.len())];
                let line = line.strip_suffix(b"\r").unwrap_or(line);
                let line = std::str::from_utf8(line).map_err(|_| {
                    ChunkFail::At(ParseError {
                        line: k + 1,
                        message: NOT_UTF8.to_string(),
                    })
                })?;
                p.line(k, line)?;
                end.map_or(b.len(), |e| e + 1)
            }
        };
        at += taken;
        k += 1;
    }
    Ok(p.finish())
}

/// A chunk's parse in progress: what it has read, and the scratch lists of a face's corners.
struct ChunkParser {
    out: ObjText,
    known: Option<(Counts, Counts)>,
    base: Counts,
    /// The `v`, `vt`, `vn` statements read so far, those before the chunk included.
    v: usize,
    vt: usize,
    vn: usize,
    max_index: [i64; 3],
    corners: Vec<u32>,
    normals: Vec<u32>,
    uvs: Vec<u32>,
}

impl ChunkParser {
    fn new(known: Option<(Counts, Counts)>) -> Self {
        let base = known.map_or(Counts::default(), |k| k.0);
        ChunkParser {
            out: ObjText::default(),
            known,
            base,
            v: base.v,
            vt: base.vt,
            vn: base.vn,
            max_index: [-1; 3],
            corners: Vec::new(),
            normals: Vec::new(),
            uvs: Vec::new(),
        }
    }

    /// The general path: line `k` (0-based, from the chunk's start) of any kind.
    fn line(&mut self, k: usize, line: &str) -> Result<(), ChunkFail> {
        let known = self.known;
        let (v, vt, vn) = (&mut self.v, &mut self.vt, &mut self.vn);
        let max_index = &mut self.max_index;
        let (corners, normals, uvs) = (&mut self.corners, &mut self.normals, &mut self.uvs);
        let fail = |message: String| {
            ChunkFail::At(ParseError {
                line: k + 1,
                message,
            })
        };
        let mut words = words(line);
        match words.next() {
            Some("v") => {
                let mut p = [0.0f32; 3];
                for c in &mut p {
                    *c = match words.next().map(parse_f32) {
                        Some(Some(x)) => x,
                        _ => {
                            return Err(fail(format!(
                                "bad vertex `{}`: expected 3 numbers",
                                quote(line)
                            )));
                        }
                    };
                }
                let extra = [words.next(), words.next(), words.next(), words.next()];
                match extra {
                    [None, ..] | [Some(_), Some(_), Some(_), None] => {} // no w, or a colour
                    [Some(w), None, ..] => match parse_f32(w) {
                        Some(w) if w != 0.0 => p = p.map(|c| c / w),
                        _ => {
                            return Err(fail(format!(
                                "bad vertex `{}`: the 4th number (w) must be a non-zero number",
                                quote(line)
                            )));
                        }
                    },
                    _ => {
                        return Err(fail(format!(
                            "bad vertex `{}`: expected 3 numbers, 4 (x y z w) or 6 (x y z r g b)",
                            quote(line)
                        )));
                    }
                }
                self.out.positions.push(p);
                *v += 1;
            }
            Some(key @ ("vt" | "vn")) => {
                let need = if key == "vt" { 2 } else { 3 };
                let mut values = [0.0f32; 3];
                let mut ok = 0;
                for (value, w) in values.iter_mut().zip(words.take(need)) {
                    if let Some(x) = parse_f32(w) {
                        *value = x;
                        ok += 1;
                    }
                }
                if ok != need {
                    let what = if key == "vt" {
                        "texture coordinate"
                    } else {
                        "normal"
                    };
                    return Err(fail(format!(
                        "bad {what} `{}`: expected {need} numbers",
                        quote(line)
                    )));
                }
                if key == "vt" {
                    self.out.texcoords.push([values[0], values[1]]);
                    *vt += 1;
                } else {
                    self.out.normals.push(values);
                    *vn += 1;
                }
            }
            Some("f") => {
                corners.clear();
                normals.clear();
                uvs.clear();
                for word in words {
                    let mut parts = word.split('/');
                    let mut index = |slot: usize, seen: usize| -> Result<Option<u32>, ChunkFail> {
                        let Some(part) = parts.next() else {
                            return Ok(None);
                        };
                        if part.is_empty() && slot > 0 {
                            return Ok(None);
                        }
                        let Ok(x) = part.parse::<i64>() else {
                            return Err(fail(format!(
                                "bad face index `{}` in `{}`",
                                quote(word),
                                quote(line)
                            )));
                        };
                        let Some((_, total)) = known else {
                            if x <= 0 || x > u32::MAX as i64 {
                                return Err(ChunkFail::NeedsCounts);
                            }
                            max_index[slot] = max_index[slot].max(x - 1);
                            return Ok(Some((x - 1) as u32));
                        };
                        let count = [total.v, total.vt, total.vn][slot];
                        let what = ["vertices", "texture coordinates", "normals"][slot];
                        let i = if x < 0 { seen as i64 + x } else { x - 1 };
                        // tobj checks texture and normal indices only when the file has some.
                        if (i < 0 || i >= count as i64) && (slot == 0 || count > 0) {
                            return Err(fail(format!(
                                "face index {x} is out of range: the file defines {count} {what}{}",
                                if x < 0 {
                                    format!(" ({seen} before this line)")
                                } else {
                                    String::new()
                                }
                            )));
                        }
                        Ok(Some(i as u32))
                    };
                    let Some(p) = index(0, *v)? else {
                        unreachable!("split yields at least one part")
                    };
                    let uv = index(1, *vt)?;
                    let normal = index(2, *vn)?;
                    if parts.next().is_some() {
                        return Err(fail(format!(
                            "bad face corner `{}` in `{}`: at most v/vt/vn",
                            quote(word),
                            quote(line)
                        )));
                    }
                    corners.push(p);
                    normals.push(normal.unwrap_or(NO_INDEX));
                    uvs.push(uv.unwrap_or(NO_INDEX));
                }
                if corners.len() < 3 {
                    return Err(fail(format!(
                        "face `{}` has fewer than 3 vertices",
                        quote(line)
                    )));
                }
                self.out.push_face(corners, normals, uvs);
            }
            Some("mtllib") => {
                let rest = line.split_once(' ').unwrap_or_default().1.trim();
                self.out.statements.push((
                    self.out.triangles.len(),
                    Statement::MtlLib(rest.to_string()),
                ));
            }
            Some("usemtl") => {
                let name = line.split_once(' ').unwrap_or_default().1.trim();
                if name.is_empty() {
                    return Err(fail("`usemtl` needs a material name".to_string()));
                }
                self.out.statements.push((
                    self.out.triangles.len(),
                    Statement::UseMtl(name.to_string()),
                ));
            }
            _ => {}
        }
        Ok(())
    }

    fn finish(self) -> Chunk {
        let base = self.base;
        Chunk {
            text: self.out,
            // Lines are counted by the first of the two passes (`count`), never from here.
            counts: Counts {
                lines: 0,
                v: self.v - base.v,
                vt: self.vt - base.vt,
                vn: self.vn - base.vn,
            },
            max_index: self.max_index,
        }
    }
}

/// Words for the fast number paths' tests: edge cases, then 200,000 random decimals
/// (xorshift, fixed seed) of 1 to 12 digits, a dot anywhere or none, some negative: the shapes
/// the fast paths take, and just past them.
#[cfg(test)]
pub(super) fn decimal_cases() -> Vec<String> {
    let edges = [
        "0",
        "-0",
        "+1",
        "1.",
        ".5",
        "-.5",
        "0.0062831",
        "-0.0000395",
        "16777215",
        "16777216",
        "1234567.8",
        "0.1234567891",
        "0.12345678901",
        "1e3",
        "1.5E-3",
        "inf",
        "-nan",
        "",
        "-",
        ".",
        "1..2",
        "1.2.3",
        "0x10",
        "12a",
        "00000000000000000001.5",
    ];
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    let random = (0..200_000).map(|_| {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        let digits = (x % 12) as usize + 1;
        let dot = (x >> 8) as usize % (digits + 1);
        let mut t = String::new();
        if x >> 20 & 1 == 1 {
            t.push('-');
        }
        for k in 0..digits {
            if k == dot {
                t.push('.');
            }
            t.push((b'0' + (x >> (24 + 3 * k) & 7) as u8 + (x >> 60 & 1) as u8 * 2) as char);
        }
        t
    });
    edges.iter().map(|s| s.to_string()).chain(random).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunks_end_at_lines_and_cover_the_text() {
        let text = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
        for size in 1..text.len() + 2 {
            let chunks = split_at_lines(text, size);
            assert_eq!(chunks.concat(), text.to_vec());
            for c in &chunks[..chunks.len() - 1] {
                assert_eq!(c.last(), Some(&b'\n'));
            }
        }
    }

    /// `parse_streamed_in_chunks` over `text` in memory, chunks of `size` bytes.
    fn streamed(text: &[u8], size: u64) -> Option<ObjText> {
        let read_at = |buf: &mut [u8], at: u64| {
            let at = at as usize;
            buf.copy_from_slice(&text[at..at + buf.len()]);
            Ok(())
        };
        parse_streamed_in_chunks(text.len() as u64, &read_at, size).unwrap()
    }

    #[test]
    fn streamed_chunks_read_every_line_once_at_every_size() {
        // Lines longer than a chunk, chunk ends on and just after a `\n`, CRLF, a last line
        // without its `\n`, comments, materials, normals and texture coordinates.
        let long = format!("# {}\n", "x".repeat(40));
        let texts = [
            format!(
                "v 0 0 0\nv 1 0 0\r\n{long}v 0 1 0\nvn 0 0 1\nvt 0 0\nusemtl a\n\
                 f 1/1/1 2/1/1 3/1/1\n\nf 1 2 3 1\ng x\nf 3 2 1"
            ),
            format!("{long}{long}v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n{long}"),
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n".to_string(),
            String::new(),
        ];
        for text in &texts {
            let whole = parse_obj(text.as_bytes()).unwrap();
            for size in 1..text.len() as u64 + 3 {
                assert_eq!(
                    streamed(text.as_bytes(), size),
                    Some(whole.clone()),
                    "{size}"
                );
            }
        }
    }

    #[test]
    fn streamed_parse_leaves_two_pass_texts_to_the_whole_parse() {
        // Relative and out-of-range indices, a syntax error and text that is not UTF-8: the
        // whole-text parse then names the first problem (or resolves the indices).
        let texts: [&[u8]; 4] = [
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n",
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n",
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n",
            b"v 0 0 0\nv 1 0 0\nv 0 1 \xff\nf 1 2 3\n",
        ];
        for text in texts {
            for size in 1..text.len() as u64 + 3 {
                assert_eq!(streamed(text, size), None, "{size}");
            }
        }
    }

    #[test]
    fn relative_and_forward_indices_resolve_across_chunks() {
        let text = "v 0 0 0\nv 1 0 0\nf -2 -1 3\nv 0 1 0\nf 1/1 2/1 -1\nvt 0 0\n";
        let whole = parse_obj(text.as_bytes()).unwrap();
        assert_eq!(whole.triangles, vec![[0, 1, 2], [0, 1, 2]]);
        // Every chunk size gives the same result, errors included.
        for size in 1..text.len() {
            assert_eq!(parse_obj_in_chunks(text.as_bytes(), size).unwrap(), whole);
        }
        let bad = "v 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\nf -4 1 2\n";
        for size in 1..bad.len() {
            let e = parse_obj_in_chunks(bad.as_bytes(), size).unwrap_err();
            assert_eq!(e.line, 6, "{size}: {e:?}");
        }
        // One-pass files (no relative index) too, an out-of-range index included.
        let plain = "v 0 0 0\nf 1 2 3\nv 1 0 0\nusemtl b\nv 0 1 0\nf 3 2 1\nf 1 2 3 2\n";
        let whole = parse_obj(plain.as_bytes()).unwrap();
        assert_eq!(whole.triangles.len(), 4);
        let far = format!("{plain}f 1 2 4\n");
        for size in 1..far.len() {
            assert_eq!(parse_obj_in_chunks(plain.as_bytes(), size).unwrap(), whole);
            let e = parse_obj_in_chunks(far.as_bytes(), size).unwrap_err();
            assert_eq!(e.line, 8, "{size}: {e:?}");
        }
        let ok = parse_obj(&bad.as_bytes()[..bad.len() - 9]).unwrap();
        assert_eq!(ok.statements, vec![(0, Statement::UseMtl("a".into()))]);
    }

    #[test]
    fn normal_and_texture_indices_resolve_and_pad_across_chunks() {
        let text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nvn 0 0 1\nvn 0 1 0\n\
                    f 1//1 2//-1 3//2 4//1\nf 1 2 3\nf 2/1/2 3 4\nvt 0 0\n";
        let whole = parse_obj(text.as_bytes()).unwrap();
        assert_eq!(whole.normals, vec![[0.0, 0.0, 1.0], [0.0, 1.0, 0.0]]);
        let none = NO_INDEX;
        assert_eq!(
            whole.triangle_normals,
            vec![[none; 3], [0, 1, 1], [0, 1, 0], [none; 3], [1, none, none]]
        );
        assert_eq!(whole.texcoords, vec![[0.0, 0.0]]);
        assert_eq!(
            whole.triangle_texcoords,
            vec![[none; 3], [none; 3], [none; 3], [none; 3], [0, none, none]]
        );
        for size in 1..text.len() {
            assert_eq!(parse_obj_in_chunks(text.as_bytes(), size).unwrap(), whole);
        }
        // No face names a normal: nothing is stored for them.
        let plain = parse_obj(b"vn 0 0 1\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
        assert!(plain.triangle_normals.is_empty());
    }

    #[test]
    fn errors_name_the_line() {
        let e = parse_obj(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 4\n").unwrap_err();
        assert_eq!(e.line, 5);
        assert!(e.message.contains("out of range"), "{}", e.message);
        let e = parse_obj(b"v 0 0 0\nv 1 0 0\nf 1 2\n").unwrap_err();
        assert_eq!(e.line, 3);
        let e = parse_obj(b"v 0 0 0 1 2 3 4\n").unwrap_err();
        assert_eq!(e.line, 1);
        let e = parse_obj(b"# x\nv 0 0 \xff\n").unwrap_err();
        assert_eq!((e.line, e.message.contains("UTF-8")), (2, true));
    }

    #[test]
    fn fast_floats_equal_the_standard_parser() {
        let cases = decimal_cases();
        for c in &cases {
            let want: Option<f32> = c.parse().ok();
            assert_eq!(
                parse_f32(c).map(f32::to_bits),
                want.map(f32::to_bits),
                "{c:?}"
            );
        }
    }

    #[test]
    fn fast_lines_parse_as_the_general_path() {
        // The two-pass parse never takes the fast paths: on random texts both must agree,
        // errors included.
        let corners = [
            "1",
            "2",
            "3",
            "4",
            "10",
            "0",
            "-1",
            "1/1",
            "2/1/1",
            "3//1",
            "4/",
            "1//",
            "1/2/",
            "/1",
            "1/2/3/4",
            "99999999999",
            "4294967296",
            "1x",
            "+2",
            "2\t",
            "\u{a0}3",
        ];
        let numbers = [
            "0",
            "1",
            "-0.5",
            "1e3",
            "0.0062831",
            "nan",
            "x",
            "1.",
            ".5",
            "16777217",
        ];
        let gaps = [" ", "  ", "\t", " \t", "\u{c}", "\u{b}"];
        let mut x: u64 = 0x2545_f491_4f6c_dd1d;
        let mut next = |n: usize| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x % n as u64) as usize
        };
        // Line ends as the fast paths meet them: a `\r` before the `\n` is dropped, but not
        // a lone one or a second one; blanks may trail.
        let ends = ["\n", "\r\n", " \n", "\t\r\n", "\r", "\r\r\n", " \r \n"];
        for _ in 0..5000 {
            let mut text = String::new();
            for _ in 0..1 + next(5) {
                text.push_str(["v ", "vn ", "v  ", "v\t"][next(4)]);
                for k in 0..3 + next(2) {
                    if k > 0 {
                        text.push_str(gaps[next(gaps.len())]);
                    }
                    text.push_str(numbers[next(numbers.len())]);
                }
                text.push_str(ends[next(ends.len())]);
            }
            for _ in 0..1 + next(4) {
                text.push_str(if next(8) == 0 { "f\t" } else { "f " });
                for k in 0..2 + next(4) {
                    if k > 0 {
                        text.push_str(gaps[next(gaps.len())]);
                    }
                    text.push_str(corners[next(corners.len())]);
                }
                text.push_str(ends[next(ends.len())]);
            }
            text.push_str("vt 0 0\nvn 0 0 1\n");
            if next(2) == 0 {
                text.push_str("vn 0 1 0\nvn 1 0 0\n");
            }
            // The text's last line without its `\n` (or with a lone `\r`).
            match next(3) {
                0 => text.push_str("f 1 2 3"),
                1 => text.push_str("f 1 2 3\r"),
                _ => {}
            }
            let chunks = split_at_lines(text.as_bytes(), CHUNK_BYTES);
            // Bits, so that NaN coordinates compare equal.
            let bits = |r: Result<ObjText, ParseError>| {
                r.map(|t| {
                    let p: Vec<[u32; 3]> =
                        t.positions.iter().map(|p| p.map(f32::to_bits)).collect();
                    let n: Vec<[u32; 3]> = t.normals.iter().map(|p| p.map(f32::to_bits)).collect();
                    let uv: Vec<[u32; 2]> =
                        t.texcoords.iter().map(|p| p.map(f32::to_bits)).collect();
                    let corners = (t.triangle_normals, t.triangle_texcoords);
                    (p, t.triangles, n, uv, corners, t.statements)
                })
            };
            assert_eq!(
                bits(parse_obj(text.as_bytes())),
                bits(parse_with_counts(&chunks)),
                "{text:?}"
            );
        }
    }

    #[test]
    fn words_split_like_split_whitespace() {
        for line in [
            "v 1 2 3",
            "  v\t1\x0b2\x0c3\r",
            "f 1/2/3  4//5",
            "v 1\u{a0}2\u{2003}3",
            "usemtl caf\u{e9} x",
            "",
            "   ",
        ] {
            let a: Vec<&str> = words(line).collect();
            let b: Vec<&str> = line.split_whitespace().collect();
            assert_eq!(a, b, "{line:?}");
        }
    }

    #[test]
    fn quotes_are_short_and_escaped() {
        let q = quote(&format!("\x1b[31m{}", "x".repeat(1000)));
        assert!(q.chars().count() <= QUOTE_MAX + 8, "{q}");
        assert!(!q.contains('\x1b'));
    }
}
