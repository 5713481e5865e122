//! The parallel OBJ parser against tobj, the semantic reference: every OBJ that ships with the
//! project (and, when present, the models in `../shared/models`), plus small texts that
//! exercise each statement, must give the same triangles (bit for bit), materials and warnings
//! both ways.

use std::path::{Path, PathBuf};

use glam::Vec3;
use lancer::scene::obj::{MaterialTable, MeshTransform, load_obj, load_obj_tobj};

fn both_ways(path: &Path) {
    let transform = MeshTransform::default();
    let (mut t1, mut w1) = (MaterialTable::default(), Vec::new());
    let (mut t2, mut w2) = (MaterialTable::default(), Vec::new());
    let fast = load_obj(path, &transform, &mut t1, &mut w1);
    let slow = load_obj_tobj(path, &transform, &mut t2, &mut w2);
    let (fast, slow) = match (fast, slow) {
        (Ok(a), Ok(b)) => (a, b),
        (a, b) => panic!(
            "{}: {:?} against tobj's {:?}",
            path.display(),
            a.err(),
            b.err()
        ),
    };
    assert_eq!(
        fast.triangles.len(),
        slow.triangles.len(),
        "{}",
        path.display()
    );
    assert!(
        fast.corners() == slow.corners(),
        "{}: the triangles differ",
        path.display()
    );
    assert_eq!(fast.materials, slow.materials, "{}", path.display());
    assert!(
        fast.normals == slow.normals,
        "{}: the vertex normals differ",
        path.display()
    );
    // Bits: a triangle without texture coordinates has NaN ones.
    let bits = |uvs: &[[glam::Vec2; 3]]| -> Vec<[u32; 6]> {
        uvs.iter()
            .map(|t| {
                let f = [t[0].x, t[0].y, t[1].x, t[1].y, t[2].x, t[2].y];
                f.map(f32::to_bits)
            })
            .collect()
    };
    assert!(
        bits(&fast.uvs) == bits(&slow.uvs),
        "{}: the texture coordinates differ",
        path.display()
    );
    assert_eq!(t1.list, t2.list, "{}", path.display());
    assert_eq!(w1, w2, "{}", path.display());
    // The corner bounds the loaders fold while checking every triangle are those of the
    // triangles they keep (the skipped-triangles case has a zero-area one beyond them).
    for mesh in [&fast, &slow] {
        let folded = lancer::scene::corner_bounds(mesh);
        assert_eq!(mesh.corner_bounds, Some(folded), "{}", path.display());
    }
}

/// The error loading `path` gives (`case` names the file if it loads instead).
fn load_error(path: &Path, case: &str) -> String {
    load_obj(
        path,
        &MeshTransform::default(),
        &mut MaterialTable::default(),
        &mut Vec::new(),
    )
    .expect_err(case)
    .to_string()
}

fn obj_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            obj_files(&p, out);
        } else if p.extension().is_some_and(|x| x.eq_ignore_ascii_case("obj")) {
            out.push(p);
        }
    }
}

#[test]
fn shipped_and_shared_models_load_as_with_tobj() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    for dir in ["scenes", "tests", "benches", "../shared/models"] {
        obj_files(&root.join(dir), &mut files);
    }
    assert!(files.len() >= 4, "{files:?}");
    for f in &files {
        both_ways(f);
    }
    println!("{} OBJ files compared", files.len());
}

#[test]
fn every_statement_loads_as_with_tobj() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("m.mtl"),
        "newmtl red\nKd 1 0 0\nnewmtl blue\nKd 0 0 1\nKs 0.5 0.5 0.5\nillum 3\n",
    )
    .unwrap();
    std::fs::write(dir.path().join("other.mtl"), "newmtl red\nKd 0 1 0\n").unwrap();
    let cases = [
        // plain, quads, polygons, relative and forward indices
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 2 3 4\nf -4 -3 -2 -1\n",
        "f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n",
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 2 0\nf 1 2 3 5 4\n",
        // w, colours, CRLF, comments, tabs, groups, lines and points
        "v 0 0 0 2\r\nv 2 0 0 2\r\nv 0 2 0 0.5\r\n# c\r\nf\t1 2 3\r\n",
        "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\ng a\nf 1 2 3\no b\nl 1 2\np 1\nf 3 2 1\n",
        // texture coordinates and normals in corners
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvn 0 0 1\nf 1/1/1 2/2/1 3/1/1\nf 1//1 2//1 3//1\nf 1/2 2/1 3/2\n",
        // normals: relative, some corners without, one zero-length, a file naming normals it
        // does not have, a quad fanned
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvn 0 0 1\nvn 0 0.6 0.8\nvn 0 0 0\nf 1//-2 2//-1 3//1\nf 1 2 3\nf 2//1 4 3//2\nf 1//3 2//1 3//1\nf 1//1 2//2 4//1 3//2\n",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1//1 2//1 3//1\n",
        // materials: switching, unknown, before the library, a missing library, two libraries
        "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nusemtl red\nf 1 2 3\nusemtl blue\nf 1 3 2\nusemtl nope\nf 2 1 3\nusemtl red\nf 3 1 2\n",
        "usemtl red\nmtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nusemtl red\nf 1 2 3\n",
        "mtllib missing.mtl\nusemtl red\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
        "mtllib m.mtl\nmtllib other.mtl\nusemtl red\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
        // skipped triangles: zero area, non-finite
        "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nv inf 0 0\nf 1 2 3\nf 1 2 4\nf 5 2 4\n",
    ];
    for (i, text) in cases.iter().enumerate() {
        let path = dir.path().join(format!("case{i}.obj"));
        std::fs::write(&path, text).unwrap();
        both_ways(&path);
    }
    // The normals case, read: a zero-length normal (the first and fourth faces), no normal
    // (the second), a corner without (the third) shade flat; the quad keeps its normals.
    let path = dir.path().join("case6.obj");
    let mut warnings = Vec::new();
    let mesh = load_obj(
        &path,
        &MeshTransform::default(),
        &mut MaterialTable::default(),
        &mut warnings,
    )
    .unwrap();
    let (z, tilted) = (Vec3::Z, Vec3::new(0.0, 0.6, 0.8));
    let flat = [Vec3::ZERO; 3];
    assert_eq!(
        mesh.normals,
        vec![flat, flat, flat, flat, [z, tilted, z], [z, z, tilted]]
    );
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(warnings[0].contains("4 triangle(s)"), "{warnings:?}");
}

/// A grid of `n` x `n` vertices in quads, with material switches and some corners naming a
/// normal and a texture coordinate: a few MB of text for `n` of some hundreds.
fn grid_obj(n: usize) -> String {
    use std::fmt::Write;
    let mut s = String::from("mtllib m.mtl\nvn 0 0 1\nvt 0.5 0.5\n");
    for y in 0..n {
        for x in 0..n {
            writeln!(
                s,
                "v {} {} {}",
                x as f32 * 0.1,
                y as f32 * 0.1,
                (x * y % 7) as f32 * 0.01
            )
            .unwrap();
        }
    }
    for y in 0..n - 1 {
        if y % 50 == 0 {
            s.push_str(if y % 100 == 0 {
                "usemtl red\n"
            } else {
                "usemtl blue\n"
            });
        }
        for x in 0..n - 1 {
            let i = y * n + x + 1;
            if x % 9 == 0 {
                writeln!(s, "f {i}/1/1 {}/1/1 {}//1 {}", i + 1, i + n + 1, i + n).unwrap();
            } else {
                writeln!(s, "f {i} {} {} {}", i + 1, i + n + 1, i + n).unwrap();
            }
        }
    }
    s
}

#[test]
fn large_files_parsed_as_read_load_as_with_tobj() {
    // Files of several MB are parsed a chunk at a time as they are read; the rest, and the
    // files that need the two-pass parse, whole. Both must agree with tobj, and errors must
    // name the line.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("m.mtl"),
        "newmtl red\nKd 1 0 0\nnewmtl blue\nKd 0 0 1\n",
    )
    .unwrap();
    let text = grid_obj(360);
    assert!(text.len() > 5 << 20, "{}", text.len());
    let path = dir.path().join("grid.obj");
    std::fs::write(&path, &text).unwrap();
    both_ways(&path);
    // A relative index late in the file: the two-pass parse.
    let relative = format!("{text}f -1 -2 -3\n");
    std::fs::write(&path, &relative).unwrap();
    both_ways(&path);
    // An index out of range on the last line.
    let bad = format!("{text}f 1 2 {}\n", 360 * 360 + 1);
    std::fs::write(&path, &bad).unwrap();
    let err = load_error(
        &path,
        "the grid with an index out of range on its last line",
    );
    let line = bad.lines().count();
    assert!(
        err.contains(&format!("line {line}")) && err.contains("out of range"),
        "{err}"
    );
}

#[test]
fn parser_errors_name_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n",
            "line 4",
            "out of range",
        ),
        ("v 0 0 0\nv 1 0 0\nf 1 2\n", "line 3", "fewer than 3"),
        ("v 0 0 0\nf 1 1 1\nv 1 x 0\n", "line 3", "bad vertex"),
        ("v 0 0 0 1 2 3 4\n", "line 1", "bad vertex"),
        (
            "v 0 0 0\nv 0 0 0\nv 0 0 0\nf 1 2 0\n",
            "line 4",
            "out of range",
        ),
        (
            "v 0 0 0\nv 0 0 0\nv 0 0 0\nf 1 2 -4\n",
            "line 4",
            "out of range",
        ),
        ("v 0 0 0\nvt 0\n", "line 2", "texture coordinate"),
        ("usemtl\n", "line 1", "material name"),
    ];
    for (text, line, what) in cases {
        let path = dir.path().join("bad.obj");
        std::fs::write(&path, text).unwrap();
        let err = load_error(&path, text);
        assert!(err.contains(line) && err.contains(what), "{text:?}: {err}");
    }
}

#[test]
fn invalid_mtl_values_are_ignored_with_a_warning_naming_the_line() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("bad.mtl"),
        "newmtl a\nKd nan 0 0\nKs 1e39 0 0\nNs -1\nNi 0\nTf -5 1 1\nnewmtl b\nKa -1 0 0\nNi -1.5\nNs nan\nKe 1 1 inf\n",
    )
    .unwrap();
    let obj = dir.path().join("m.obj");
    std::fs::write(
        &obj,
        "mtllib bad.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\nusemtl b\nf 1 3 2\n",
    )
    .unwrap();
    both_ways(&obj);
    let (mut table, mut warnings) = (MaterialTable::default(), Vec::new());
    load_obj(&obj, &MeshTransform::default(), &mut table, &mut warnings).unwrap();
    for (line, text) in [
        (2, "Kd nan 0 0"),
        (3, "Ks 1e39 0 0"),
        (4, "Ns -1"),
        (5, "Ni 0"),
        (6, "Tf -5 1 1"),
        (8, "Ka -1 0 0"),
        (9, "Ni -1.5"),
        (10, "Ns nan"),
        (11, "Ke 1 1 inf"),
    ] {
        assert!(
            warnings.iter().any(|w| w.contains("bad.mtl")
                && w.contains(&format!("line {line}:"))
                && w.contains(text)),
            "no warning for line {line} `{text}` in {warnings:#?}"
        );
    }
    // The defaults stand in: every value finite, non-negative, Ni positive.
    for m in &table.list {
        for c in [m.ka, m.kd, m.ks, m.ke, m.tf] {
            assert!(c.is_finite() && c.min_element() >= 0.0, "{m:?}");
        }
        assert!(m.ns.is_finite() && m.ns >= 0.0 && m.ni > 0.0, "{m:?}");
    }
}
