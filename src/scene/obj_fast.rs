//! The one-pass OBJ parse's fast lines: `v x y z`, `vn x y z` and `f a b c ...` read straight
//! from a chunk's bytes, a cursor at the start of the line's first number or corner.
//!
//! Each function reads one line to its end (a `\n`, a `\r\n` or the end of the chunk) and
//! returns how many bytes it took, the `\n` included, or `None`: then the caller finds the
//! line's end and gives it to the general path (`obj_parse`), which reads every line these
//! accept to the same result. So a line is scanned once, not split into lines, then into words,
//! then checked to be ASCII (PERF.md, session 16). These accept only ASCII digits, signs, dots,
//! slashes and blanks, so a line they take is valid UTF-8 without a check.

use super::obj_parse::NO_INDEX;

/// A blank between the words of a fast line (the general path splits at any Unicode white
/// space: the others send the line there).
#[inline(always)]
fn blank(c: u8) -> bool {
    c == b' ' || c == b'\t'
}

/// Skips blanks from `i`; then whether the line ends there (`\n`, `\r\n`, or the end of
/// `b`), with the bytes taken to its end, the `\n` included.
#[inline(always)]
fn line_end(b: &[u8], mut i: usize) -> (usize, Option<usize>) {
    while i < b.len() && blank(b[i]) {
        i += 1;
    }
    let end = match b.get(i) {
        None => Some(i),
        Some(b'\n') => Some(i + 1),
        Some(b'\r') => match b.get(i + 1) {
            None => Some(i + 1),
            Some(b'\n') => Some(i + 2),
            Some(_) => None,
        },
        Some(_) => None,
    };
    (i, end)
}

/// Skips the blanks before word `k` of a fast line from `*i`: at least one unless it is the
/// first word.
#[inline(always)]
fn gap(b: &[u8], i: &mut usize, k: usize) -> Option<()> {
    let at = *i;
    while *i < b.len() && blank(b[*i]) {
        *i += 1;
    }
    (k == 0 || *i > at).then_some(())
}

/// Whether a word ends at `i` (a blank, the line's end, or the end of `b`).
#[inline(always)]
fn word_ends(b: &[u8], i: usize) -> bool {
    match b.get(i) {
        None => true,
        Some(&c) => blank(c) || c == b'\n' || c == b'\r',
    }
}

/// The length and value of the run of ASCII digits at `b[j..]`, read as one 8-byte word, when
/// the word is there and the run is shorter than it (`None`: the caller reads byte by byte).
/// Branch-free within the word: the exits of byte loops, one per number of a length that
/// varies, were much of the parse's time.
#[inline(always)]
fn digits8(b: &[u8], j: usize) -> Option<(usize, u64)> {
    const LO: u64 = 0x0F0F_0F0F_0F0F_0F0F;
    let word = b.get(j..j + 8)?;
    let w = u64::from_le_bytes(word.try_into().expect("8 bytes"));
    // A byte is a digit iff its high nibble is 3 and its low nibble plus 6 does not carry
    // into the high one (no carry crosses a byte: 15 + 6 < 256).
    let not_digit = ((w & !LO) ^ 0x3030_3030_3030_3030) | ((w & LO) + 0x0606_0606_0606_0606) & !LO;
    if not_digit == 0 {
        return None;
    }
    let n = (not_digit.trailing_zeros() / 8) as usize;
    if n == 0 {
        return Some((0, 0));
    }
    // The n digits moved to the word's top (the first, most significant, in its lowest byte
    // of them), zero bytes below them reading as leading zeros; then pairs, quads, the eight.
    let v = (w << (8 * (8 - n))) & LO;
    let v = (v.wrapping_mul(10 * 256 + 1) >> 8) & 0x00FF_00FF_00FF_00FF;
    let v = (v.wrapping_mul(100 * 65536 + 1) >> 16) & 0x0000_FFFF_0000_FFFF;
    Some((n, v.wrapping_mul(10000 * (1 << 32) + 1) >> 32))
}

/// The number that starts at `b[*i]`, moving `*i` past it, when it is a plain decimal (an
/// optional sign, digits with at most one dot, below 2²⁴ as an integer, at most 10 after the
/// dot) that ends a word: `m / 10^frac`, both exact in f32, one correctly rounded division,
/// so `str::parse::<f32>`'s value. The fast path of [`super::obj_parse::parse_f32`] too, which
/// the general path reads every number with.
#[inline(always)]
pub(super) fn number(b: &[u8], i: &mut usize) -> Option<f32> {
    const POW10: [f32; 11] = [1.0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10];
    let mut j = *i;
    let neg = match b.get(j) {
        Some(b'-') => {
            j += 1;
            true
        }
        Some(b'+') => {
            j += 1;
            false
        }
        _ => false,
    };
    let (m, frac, digits, end) = match decimal_words(b, j) {
        Some(d) => d,
        None => decimal_bytes(b, j)?,
    };
    if digits == 0 || m >= 1 << 24 || frac > 10 || !word_ends(b, end) {
        return None;
    }
    *i = end;
    let x = m as f32 / POW10[frac];
    Some(if neg { -x } else { x })
}

/// A decimal's digits at `b[j..]` as (m, digits after the dot, digits, end), its integer and
/// fraction runs each read by [`digits8`]; `None` when either is not.
#[inline(always)]
fn decimal_words(b: &[u8], j: usize) -> Option<(u64, usize, usize, usize)> {
    const POW10: [u64; 8] = [1, 10, 100, 1000, 10_000, 100_000, 1_000_000, 10_000_000];
    let (n, int) = digits8(b, j)?;
    let mut end = j + n;
    if b.get(end) != Some(&b'.') {
        return Some((int, 0, n, end));
    }
    let (f, fraction) = digits8(b, end + 1)?;
    end += 1 + f;
    Some((int * POW10[f] + fraction, f, n + f, end))
}

/// [`decimal_words`] a byte at a time (near the end of a chunk, or for runs of 8 digits or
/// more); `None` once `m` is too large to matter.
#[inline(never)]
fn decimal_bytes(b: &[u8], mut j: usize) -> Option<(u64, usize, usize, usize)> {
    let (mut m, mut frac, mut digits) = (0u64, 0, 0);
    let mut dot = false;
    while let Some(&c) = b.get(j) {
        let d = c.wrapping_sub(b'0');
        if d <= 9 {
            m = m * 10 + d as u64;
            digits += 1;
            frac += usize::from(dot);
            if m >= 1 << 24 || frac > 10 {
                return None;
            }
        } else if c == b'.' && !dot {
            dot = true;
        } else {
            break;
        }
        j += 1;
    }
    Some((m, frac, digits, j))
}

/// `x y z` of a `v` or `vn` line, `b` starting after its keyword and blank: three plain
/// numbers separated by blanks, then the line's end.
#[inline]
pub(super) fn vector(b: &[u8]) -> Option<([f32; 3], usize)> {
    let mut i = 0;
    let mut p = [0.0; 3];
    for (k, c) in p.iter_mut().enumerate() {
        gap(b, &mut i, k)?;
        *c = number(b, &mut i)?;
    }
    match line_end(b, i) {
        (_, Some(taken)) => Some((p, taken)),
        _ => None,
    }
}

/// A 1-based index that starts at `b[*i]` (digits only, below 2³²), moving `*i` past it; as
/// 0-based.
#[inline(always)]
fn index(b: &[u8], i: &mut usize) -> Option<u32> {
    if let Some((n, x)) = digits8(b, *i) {
        *i += n;
        return (x != 0).then(|| (x - 1) as u32); // no digits, or a 0
    }
    let start = *i;
    let mut x: u64 = 0;
    while let Some(&c) = b.get(*i) {
        let d = c.wrapping_sub(b'0');
        if d > 9 {
            break;
        }
        x = x * 10 + d as u64;
        *i += 1;
        if *i - start > 10 {
            return None;
        }
    }
    if x == 0 || x > u32::MAX as u64 {
        return None; // no digits, a 0, or too large
    }
    Some((x - 1) as u32)
}

/// The commonest face, `f a b c` with three plain 1-based indices (no `/`) separated by
/// blanks, `b` starting after its keyword and blank: the 0-based indices and the bytes
/// taken. [`face`] reads these lines too, to the same result, in more steps.
#[inline]
pub(super) fn triangle(b: &[u8]) -> Option<([u32; 3], usize)> {
    let mut i = 0;
    let mut t = [0; 3];
    for (k, c) in t.iter_mut().enumerate() {
        gap(b, &mut i, k)?;
        *c = index(b, &mut i)?;
        if !word_ends(b, i) {
            return None;
        }
    }
    match line_end(b, i) {
        (_, Some(taken)) => Some((t, taken)),
        _ => None,
    }
}

/// The corners of an `f` line, `b` starting after its keyword and blank: at least three
/// corners `v`, `v/vt`, `v//vn` or `v/vt/vn` of 1-based indices below 2³², separated by
/// blanks, into `corners` (positions) and `normals`, `uvs` (0-based, [`NO_INDEX`] where a
/// corner has none, and left empty when no corner names one); updates the largest index of
/// each kind. `None` leaves `max_index` untouched.
#[inline]
pub(super) fn face(
    b: &[u8],
    corners: &mut Vec<u32>,
    [normals, uvs]: [&mut Vec<u32>; 2],
    max_index: &mut [i64; 3],
) -> Option<usize> {
    corners.clear();
    normals.clear();
    uvs.clear();
    let mut seen = [-1i64; 3];
    let mut i = 0;
    let taken = loop {
        let (at, end) = line_end(b, i);
        if let Some(taken) = end {
            break taken;
        }
        if at == i && i > 0 {
            return None; // two corners with no blank between them
        }
        i = at;
        // One corner: digits, then optionally `/` digits-or-nothing, `/` digits.
        let mut slot = 0;
        loop {
            // An index, or nothing (allowed for a texture coordinate or normal only).
            if b.get(i).is_some_and(u8::is_ascii_digit) {
                let x = index(b, &mut i)?;
                seen[slot] = seen[slot].max(x as i64);
                // Texture and normal indices are listed from the first corner that names one
                // (the corners before it padded with NO_INDEX).
                match slot {
                    0 => corners.push(x),
                    1 => {
                        uvs.resize(corners.len() - 1, NO_INDEX);
                        uvs.push(x);
                    }
                    _ => {
                        normals.resize(corners.len() - 1, NO_INDEX);
                        normals.push(x);
                    }
                }
            } else if slot == 0 {
                return None;
            }
            if b.get(i) == Some(&b'/') {
                slot += 1;
                if slot > 2 {
                    return None;
                }
                i += 1;
                continue;
            }
            break;
        }
        if !word_ends(b, i) {
            return None;
        }
    };
    if corners.len() < 3 {
        return None;
    }
    if !normals.is_empty() {
        normals.resize(corners.len(), NO_INDEX);
    }
    if !uvs.is_empty() {
        uvs.resize(corners.len(), NO_INDEX);
    }
    for (m, s) in max_index.iter_mut().zip(seen) {
        *m = (*m).max(s);
    }
    Some(taken)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `number` over a whole word: `None` (the general path reads it) or the standard
    /// parser's value to the bit.
    #[test]
    fn numbers_are_the_standard_parsers_or_left_alone() {
        let mut words = super::super::obj_parse::decimal_cases();
        // The bytes next to the digits' ('/' before '0'; ':' to '?' after '9'), in the
        // integer and in the fraction; long runs of zeros.
        words.extend(
            [
                "1/2",
                "1:5",
                "12;",
                "3<4",
                "0.5=",
                "0.12>3",
                "7?",
                "0.0000000001",
                "12345678.5",
            ]
            .map(String::from),
        );
        let mut taken = 0;
        for w in &words {
            // Short tails leave the byte loop to read the word, long ones the 8-byte words.
            for end in [
                "",
                " ",
                "\n",
                "\r",
                " 0 0 0 0\n",
                "\r\nv 1 2 3\n",
                "1e5 6 7 8 9",
            ] {
                let b = format!("{w}{end}");
                let mut i = 0;
                if let Some(v) = number(b.as_bytes(), &mut i) {
                    assert!(!end.starts_with('1'), "{b:?}: the word does not end");
                    let want: f32 = w.parse().expect("a number the fast path took");
                    assert_eq!(v.to_bits(), want.to_bits(), "{w:?}");
                    assert_eq!(i, w.len(), "{w:?}");
                    taken += 1;
                }
            }
        }
        // The plain decimals of up to 7 digits are most of the random words.
        assert!(taken > words.len() * 3, "{taken} of {}", words.len() * 7);
    }

    #[test]
    fn common_lines_take_the_fast_path_to_their_end() {
        assert_eq!(vector(b"1 2.5\t-3\n"), Some(([1.0, 2.5, -3.0], 9)));
        assert_eq!(vector(b"1 2 3 \r\nv"), Some(([1.0, 2.0, 3.0], 8)));
        assert_eq!(vector(b"1 2 3"), Some(([1.0, 2.0, 3.0], 5)));
        assert_eq!(triangle(b"1 2 3\r\nf"), Some(([0, 1, 2], 7)));
        assert_eq!(triangle(b"10 20 4294967296\n"), None);
        let (mut c, mut n, mut uv, mut max) = (vec![], vec![], vec![], [-1i64; 3]);
        let taken = face(b"1/2 3/4 5/6 7/8\nf", &mut c, [&mut n, &mut uv], &mut max);
        assert_eq!(
            (taken, &c[..], &uv[..]),
            (Some(16), &[0, 2, 4, 6][..], &[1, 3, 5, 7][..])
        );
        assert_eq!((n.len(), max), (0, [6, 7, -1]));
        // Left to the general path: a fourth number, other white space, a lone `\r`.
        for line in [&b"1 2 3 4\n"[..], b"1 2\x0c3\n", b"1 2 3\rx\n", b"1 2 3x\n"] {
            assert_eq!(vector(line), None, "{line:?}");
        }
        for line in [
            &b"1 2\n"[..],
            b"1 2 3/\n",
            b"1 2 0\n",
            b"1 2 3\r\r\n",
            b"1  2 -3\n",
        ] {
            assert_eq!(triangle(line), None, "{line:?}");
        }
        // Indices of every length, read as 8-byte words or byte by byte, against `parse`.
        for digits in 1..=11 {
            for lead in [0, 1] {
                let x: String = (0..digits)
                    .map(|k| {
                        if k < lead {
                            '0'
                        } else {
                            char::from(b'1' + (k % 9) as u8)
                        }
                    })
                    .collect();
                let want = x.parse::<u64>().unwrap();
                let fits = want > 0 && want <= u32::MAX as u64 && digits <= 10;
                let want = fits.then(|| (want - 1) as u32);
                for tail in ["\n", " 5 6\n", " 1 2 3 4 5 6 7 8\n"] {
                    let line = format!("1 2 {x}{tail}");
                    let got = triangle(line.as_bytes()).map(|(t, _)| t[2]);
                    if tail.len() > 6 {
                        assert_eq!(got, None, "{line:?}: four or more indices");
                    } else if tail == "\n" {
                        assert_eq!(got, want, "{line:?}");
                    }
                    let mut i = 4;
                    assert_eq!(index(line.as_bytes(), &mut i), want, "{line:?}");
                }
            }
        }
    }
}
