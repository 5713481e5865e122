//! A fast path for scene files with many point lights: `[[light]]` tables in their plain form
//! are read here, line by line, and blanked out of the text before the TOML parser sees it.
//! The TOML parser holds some 35 bytes per byte of text, about 3 KB per light; read here a
//! light costs its 24 bytes.
//!
//! Only a form whose meaning is certain is taken: a `[[light]]` header line, then `position =
//! [x, y, z]` and `color = [r, g, b]` once each (in either order), blank lines and comments,
//! numbers written as TOML decimals (`-1`, `0.5`, `2.5e-3`; no underscores, no leading zeros,
//! integers of at most 15 digits so that f64 holds them exactly). Anything else in any light
//! table, or a multi-line string anywhere, and the whole file goes to the TOML parser as it is.
//! Blanked lines keep their line breaks, so the parser's line numbers do not move.

/// A light as the scene file gives it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightEntry {
    pub position: [f32; 3],
    pub color: [f32; 3],
}

/// A light table being read: its position and colour once seen.
type Partial = (Option<[f32; 3]>, Option<[f32; 3]>);

/// The text with every `[[light]]` table blanked out, and the lights in file order; `None`
/// when some light table is not in the plain form (or there is none).
pub fn extract_lights(text: &str) -> Option<(String, Vec<LightEntry>)> {
    if text.contains("'''") || text.contains("\"\"\"") || !text.contains("[[light]]") {
        return None;
    }
    let mut out = String::with_capacity(text.len());
    let mut lights = Vec::new();
    // The light being read: its values so far.
    let mut current: Option<Partial> = None;
    let finish = |c: Option<Partial>, lights: &mut Vec<LightEntry>| {
        match c {
            None => Some(()),
            Some((Some(position), Some(color))) => {
                lights.push(LightEntry { position, color });
                Some(())
            }
            Some(_) => None, // a key missing: the TOML parser will say which
        }
    };
    for line in text.split_inclusive('\n') {
        let body = strip_comment(line.trim());
        if body.starts_with('[') {
            finish(current.take(), &mut lights)?;
            if body == "[[light]]" {
                current = Some((None, None));
                out.push_str(line_break(line));
                continue;
            }
            out.push_str(line);
            continue;
        }
        match &mut current {
            None => out.push_str(line),
            Some((position, color)) => {
                if !body.is_empty() {
                    let (key, value) = body.split_once('=')?;
                    let v = vector(value.trim())?;
                    let slot = match key.trim() {
                        "position" => position,
                        "color" => color,
                        _ => return None,
                    };
                    if slot.replace(v).is_some() {
                        return None;
                    }
                }
                out.push_str(line_break(line));
            }
        }
    }
    finish(current.take(), &mut lights)?;
    Some((out, lights))
}

/// The line's break (`\n`, `\r\n` or nothing), which a blanked line keeps.
fn line_break(line: &str) -> &str {
    if line.ends_with("\r\n") {
        "\r\n"
    } else if line.ends_with('\n') {
        "\n"
    } else {
        ""
    }
}

/// The line without a trailing comment (no strings can hold a `#` in the plain form).
fn strip_comment(line: &str) -> &str {
    line.split_once('#').map_or(line, |(a, _)| a).trim()
}

/// `[a, b, c]` of plain TOML decimals.
fn vector(s: &str) -> Option<[f32; 3]> {
    let inner = s.strip_prefix('[')?.strip_suffix(']')?;
    let mut parts = inner.split(',');
    let mut v = [0.0f32; 3];
    for c in &mut v {
        *c = decimal(parts.next()?.trim())?;
    }
    match parts.next() {
        None => Some(v),
        Some(rest) if rest.trim().is_empty() => Some(v), // a trailing comma
        Some(_) => None,
    }
}

/// A TOML integer or float in the plain form, as serde gives it to an f32 field (the f64 the
/// TOML parser reads, rounded to f32).
fn decimal(s: &str) -> Option<f32> {
    let b = s.as_bytes();
    let mut i = usize::from(matches!(b.first(), Some(b'+' | b'-')));
    let digits = |i: &mut usize| {
        let start = *i;
        while *i < b.len() && b[*i].is_ascii_digit() {
            *i += 1;
        }
        *i - start
    };
    let int_start = i;
    let int_digits = digits(&mut i);
    if int_digits == 0 || (int_digits > 1 && b[int_start] == b'0') {
        return None;
    }
    let mut float = false;
    if b.get(i) == Some(&b'.') {
        i += 1;
        if digits(&mut i) == 0 {
            return None;
        }
        float = true;
    }
    if matches!(b.get(i), Some(b'e' | b'E')) {
        i += 1;
        if matches!(b.get(i), Some(b'+' | b'-')) {
            i += 1;
        }
        if digits(&mut i) == 0 {
            return None;
        }
        float = true;
    }
    if i != b.len() || (!float && int_digits > 15) {
        return None;
    }
    Some(s.parse::<f64>().ok()? as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(serde::Deserialize)]
    struct Lights {
        #[serde(default)]
        light: Vec<Light>,
    }

    #[derive(serde::Deserialize)]
    struct Light {
        position: [f32; 3],
        color: [f32; 3],
    }

    #[test]
    fn plain_light_tables_read_as_the_toml_parser_reads_them() {
        let text = "# lights\n[[light]]\nposition = [0.0, 5.5, -1]  # above\ncolor = [0.7, 7e-1, 1.5E+0]\n\n\
[[light]]\r\ncolor=[1,2,3,]\r\nposition = [ -3.5 , +4.0 , 3.5e2 ]\r\n[other]\nx = 1\n";
        let (rest, fast) = extract_lights(text).expect("plain");
        let toml: Lights = toml::from_str(text).unwrap();
        assert_eq!(fast.len(), toml.light.len());
        for (a, b) in fast.iter().zip(&toml.light) {
            assert_eq!(a.position.map(f32::to_bits), b.position.map(f32::to_bits));
            assert_eq!(a.color.map(f32::to_bits), b.color.map(f32::to_bits));
        }
        assert_eq!(rest.lines().count(), text.lines().count());
        assert!(rest.contains("[other]") && !rest.contains("position"));
    }

    #[test]
    fn anything_else_goes_to_the_toml_parser() {
        for text in [
            "[[light]]\nposition = [0, 0, 0]\n", // a key missing
            "[[light]]\nposition = [0, 0, 0]\ncolor = [1, 1, 1]\nx = 1\n", // an unknown key
            "[[light]]\nposition = [0, 0, 0]\nposition = [0, 0, 0]\ncolor = [1, 1, 1]\n",
            "[[light]]\nposition = [1_0, 0, 0]\ncolor = [1, 1, 1]\n", // underscores
            "[[light]]\nposition = [01, 0, 0]\ncolor = [1, 1, 1]\n",  // a leading zero
            "[[light]]\nposition = [.5, 0, 0]\ncolor = [1, 1, 1]\n",
            "[[light]]\nposition = [inf, 0, 0]\ncolor = [1, 1, 1]\n",
            "[[light]]\nposition = [0, 0]\ncolor = [1, 1, 1]\n",
            "[[light]]\nposition = { x = 1 }\ncolor = [1, 1, 1]\n",
            "x = '''\n[[light]]\n'''\n",
            "[render]\nwidth = 1\n",
        ] {
            assert!(extract_lights(text).is_none(), "{text:?}");
        }
    }

    #[test]
    fn random_numbers_round_as_in_toml() {
        let mut x: u64 = 0x1234_5678_9abc_def1;
        for _ in 0..20_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let n = format!(
                "{}{}.{}e{}",
                if x & 1 == 1 { "-" } else { "" },
                (x >> 8) % 100_000,
                (x >> 24) % 1_000_000_007,
                ((x >> 48) % 60) as i64 - 30
            );
            let text = format!("[[light]]\nposition = [{n}, 1, 2]\ncolor = [{n}, 0, 0]\n");
            let Some((_, fast)) = extract_lights(&text) else {
                continue;
            };
            let toml: Lights = toml::from_str(&text).unwrap();
            assert_eq!(
                fast[0].position[0].to_bits(),
                toml.light[0].position[0].to_bits(),
                "{n}"
            );
        }
    }
}
