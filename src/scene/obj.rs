//! OBJ and MTL input: triangles with their material ids, and the MTL parameters turned into
//! [`Material`]s. OBJ text is parsed by our parallel parser ([`super::obj_parse`]), MTL text by
//! tobj; [`load_obj_tobj`] reads OBJ through tobj too, as the reference the tests compare with.
//!
//! tobj reports *what* is wrong but not *where*; when it fails, [`locate_obj_problem`] and
//! [`locate_mtl_problem`] re-read the text to name the first offending line, so the user gets
//! `file:line: message`.

use std::cell::RefCell;
use std::collections::HashMap;
use std::io::Cursor;
use std::path::{Path, PathBuf};

use glam::{DMat3, DVec3, Vec2, Vec3};
use rayon::prelude::*;

use super::material::{Material, MaterialKind};
use super::obj_parse::{NO_INDEX, ObjText, Statement, parse_obj, parse_obj_streamed, quote};
use super::{input, normals};
use crate::error::{Error, Result};

/// All materials of a scene, looked up by name. The first definition of a name wins.
#[derive(Clone, Debug, Default)]
pub struct MaterialTable {
    pub list: Vec<Material>,
    /// The texture files the materials name, each decoded once.
    pub textures: super::texture::TextureCache,
    by_name: HashMap<String, u32>,
    default_id: Option<u32>,
}

impl MaterialTable {
    pub fn find(&self, name: &str) -> Option<u32> {
        self.by_name.get(name).copied()
    }

    /// Adds a material unless its name is taken; returns the id the name maps to.
    pub fn insert(&mut self, m: Material) -> u32 {
        if let Some(&id) = self.by_name.get(&m.name) {
            return id;
        }
        let id = self.list.len() as u32;
        self.by_name.insert(m.name.clone(), id);
        self.list.push(m);
        id
    }

    /// The id of the default grey material, created on first use.
    pub fn default_id(&mut self) -> u32 {
        if let Some(id) = self.default_id {
            return id;
        }
        let mut m = Material::default_grey();
        while self.by_name.contains_key(&m.name) {
            m.name.push('_');
        }
        let id = self.insert(m);
        self.default_id = Some(id);
        id
    }

    pub fn get_mut(&mut self, id: u32) -> &mut Material {
        &mut self.list[id as usize]
    }
}

/// Scale, then rotate (about x, then y, then z, in degrees, counter-clockwise seen from the
/// axis' positive end), then translate; applied in f64 to every vertex of a mesh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshTransform {
    pub scale: DVec3,
    pub rotate_deg: DVec3,
    pub translate: DVec3,
}

impl Default for MeshTransform {
    fn default() -> Self {
        MeshTransform {
            scale: DVec3::ONE,
            rotate_deg: DVec3::ZERO,
            translate: DVec3::ZERO,
        }
    }
}

impl MeshTransform {
    fn matrix(&self) -> DMat3 {
        let r = self.rotate_deg;
        DMat3::from_rotation_z(r.z.to_radians())
            * DMat3::from_rotation_y(r.y.to_radians())
            * DMat3::from_rotation_x(r.x.to_radians())
            * DMat3::from_diagonal(self.scale)
    }
}

/// One OBJ after its transform, still in f64 and indexed (a vertex shared by six triangles is
/// stored once): the scene is placed (and rounded to f32) only once every mesh is known (see
/// `scene::place`). Every triangle's corners are finite and within f32's range, and the
/// triangle has a non-zero area in f64.
#[derive(Debug, Default)]
pub struct LoadedMesh {
    pub positions: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
    pub materials: Vec<u32>,
    /// Shading normals per triangle (`super::normals`), or empty when the mesh is flat.
    pub normals: Vec<[Vec3; 3]>,
    /// Texture coordinates per triangle ([`NO_UV`] for one without), or empty when the mesh
    /// has none.
    pub uvs: Vec<[Vec2; 3]>,
    /// The bounds (min, max) of the triangles' corners, when known: the loaders fold them in
    /// the pass that checks every triangle, so that `scene::place` need not gather every
    /// corner again (about 5 ms for a million triangles). `None`: not known, `place` folds
    /// them. Whoever changes `positions` or `triangles` sets it to `None` or keeps it exact.
    pub corner_bounds: Option<(DVec3, DVec3)>,
}

impl LoadedMesh {
    /// The corners of every triangle (for comparisons: the index layout may differ between
    /// two loaders of the same file).
    pub fn corners(&self) -> Vec<[DVec3; 3]> {
        self.triangles
            .iter()
            .map(|t| t.map(|i| self.positions[i as usize]))
            .collect()
    }

    /// Appends `other`, keeping the triangles in order. The larger mesh keeps its indices:
    /// when `other` is larger, this mesh's positions go after its own and this mesh's few
    /// indices move instead (so a small room and a million-triangle mesh cost a copy, not a
    /// pass that rewrites a million triangles).
    pub fn append(&mut self, other: LoadedMesh) {
        if self.positions.is_empty() && self.triangles.is_empty() {
            *self = other;
            return;
        }
        let (mine, theirs) = (self.triangles.len(), other.triangles.len());
        let normals = join_per_triangle(
            std::mem::take(&mut self.normals),
            mine,
            other.normals,
            theirs,
            normals::FLAT,
        );
        let uvs = join_per_triangle(
            std::mem::take(&mut self.uvs),
            mine,
            other.uvs,
            theirs,
            NO_UV,
        );
        if theirs > mine {
            // Into the larger mesh's arrays: its positions keep their indices (ours follow
            // them), and our few triangles are spliced in front of its own (one move of its
            // arrays in place, no new allocation to fault in).
            let small = std::mem::take(self);
            let shift = other.positions.len() as u32;
            let LoadedMesh {
                mut positions,
                mut triangles,
                mut materials,
                corner_bounds,
                ..
            } = other;
            positions.extend(small.positions);
            triangles.splice(0..0, small.triangles.iter().map(|t| t.map(|i| i + shift)));
            materials.splice(0..0, small.materials);
            *self = LoadedMesh {
                positions,
                triangles,
                materials,
                normals,
                uvs,
                corner_bounds: union_bounds(small.corner_bounds, corner_bounds),
            };
        } else {
            let base = self.positions.len() as u32;
            self.positions.extend(other.positions);
            self.triangles
                .extend(other.triangles.into_iter().map(|t| t.map(|i| i + base)));
            self.materials.extend(other.materials);
            self.normals = normals;
            self.uvs = uvs;
            self.corner_bounds = union_bounds(self.corner_bounds, other.corner_bounds);
        }
    }
}

/// The bounds of two meshes' corners, when both are known.
fn union_bounds(a: Option<(DVec3, DVec3)>, b: Option<(DVec3, DVec3)>) -> Option<(DVec3, DVec3)> {
    let ((a0, a1), (b0, b1)) = (a?, b?);
    Some((a0.min(b0), a1.max(b1)))
}

/// Texture coordinates of a triangle that has none (its material's textures are not used
/// there: the constant colours are).
pub const NO_UV: [Vec2; 3] = [Vec2::NAN; 3];

/// Per-triangle attributes of two meshes joined, `first` (of `n_first` triangles) then
/// `second`: empty when both are, else each empty one filled with `fill`; the larger array
/// is the one moved into.
fn join_per_triangle<T: Copy>(
    mut first: Vec<T>,
    n_first: usize,
    mut second: Vec<T>,
    n_second: usize,
    fill: T,
) -> Vec<T> {
    if first.is_empty() && second.is_empty() {
        return Vec::new();
    }
    if n_first >= n_second {
        first.resize(n_first, fill);
        if second.is_empty() {
            first.resize(n_first + n_second, fill);
        } else {
            first.extend(second);
        }
        first
    } else {
        second.resize(n_second, fill);
        if first.is_empty() {
            second.splice(0..0, std::iter::repeat_n(fill, n_first));
        } else {
            second.splice(0..0, first);
        }
        second
    }
}

/// Loads `path` (triangulating polygons, accepting negative indices, resolving `mtllib`
/// relative to the OBJ), adding its materials to `table`. Problems that can be worked around
/// are pushed to `warnings`; the rest are errors naming the file and line. The text is parsed
/// on every core ([`super::obj_parse`]); [`load_obj_tobj`] reads the same files through tobj,
/// the semantic reference the tests compare with.
pub fn load_obj(
    path: &Path,
    transform: &MeshTransform,
    table: &mut MaterialTable,
    warnings: &mut Vec<String>,
) -> Result<LoadedMesh> {
    let parsed = parse_obj_file(path)?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();

    // Material statements in file order, as one pass reads them: `usemtl` names a material of
    // the libraries loaded before it (a later definition of a name replaces the earlier in
    // that lookup, as in tobj; `MaterialTable` then keeps the first definition's values).
    let mut mtl_materials: Vec<tobj::Material> = Vec::new();
    let mut by_name: HashMap<String, usize> = HashMap::new();
    // The libraries read, in order, with how many materials each defined.
    let mut libraries: Vec<(MtlLines, usize)> = Vec::new();
    let mut runs: Vec<(usize, Option<usize>)> = vec![(0, None)];
    let mut used: Vec<&str> = Vec::new();
    let mut mtl_missing = false;
    for (first_triangle, statement) in &parsed.statements {
        match statement {
            Statement::MtlLib(name) => {
                let full = dir.join(name);
                match load_mtl_checked(&full)? {
                    Some((materials, lines)) => {
                        libraries.push((lines, materials.len()));
                        for m in materials {
                            by_name.insert(m.name.clone(), mtl_materials.len());
                            mtl_materials.push(m);
                        }
                    }
                    None => {
                        mtl_missing = true;
                        warnings.push(missing_library(path, &full));
                    }
                }
            }
            Statement::UseMtl(name) => {
                runs.push((*first_triangle, by_name.get(name).copied()));
                used.push(name);
            }
        }
    }
    let ids = add_materials(path, &mtl_materials, &libraries, table, warnings);
    warn_undefined(
        path,
        used.into_iter(),
        mtl_missing,
        &mtl_materials,
        warnings,
    );

    // The material of every triangle, from the runs of `usemtl` (filled on every core: the
    // zeroed array's pages are faulted in as they are written).
    let mut material_of = vec![0u32; parsed.triangles.len()];
    for (k, &(start, mtl)) in runs.iter().enumerate() {
        let end = runs.get(k + 1).map_or(parsed.triangles.len(), |r| r.0);
        if end > start {
            let id = match mtl {
                Some(i) => ids[i],
                None => table.default_id(),
            };
            material_of[start..end].par_iter_mut().for_each(|m| *m = id);
        }
    }
    let file_normals = FileAttributes {
        normals: &parsed.normals,
        normal_corners: parsed.triangle_normals,
        texcoords: &parsed.texcoords,
        texcoord_corners: parsed.triangle_texcoords,
    };
    Ok(transform_mesh(
        path,
        &parsed.positions,
        parsed.triangles,
        material_of,
        file_normals,
        transform,
        warnings,
    ))
}

/// OBJ files at least this large are parsed as they are read, a chunk at a time
/// ([`parse_obj_streamed`]); smaller ones are read whole first.
const STREAM_MIN_BYTES: u64 = 4 << 20;

/// The parsed text of the OBJ file `path`.
fn parse_obj_file(path: &Path) -> Result<ObjText> {
    let (what, max) = ("OBJ file", input::MAX_MESH_BYTES);
    let (file, len) = input::open_checked(path, what, max)?;
    #[cfg(unix)]
    if len >= STREAM_MIN_BYTES {
        use std::os::unix::fs::FileExt;
        // Positioned reads: the file's own position stays at its start for the read below.
        let read_at = |buf: &mut [u8], at: u64| file.read_exact_at(buf, at);
        let streamed =
            parse_obj_streamed(len, read_at).map_err(|e| input::read_error(path, what, e))?;
        if let Some(text) = streamed {
            return Ok(text);
        }
    }
    // Small files, and the text that needs the two-pass parse (which names the first error).
    let bytes = input::read_opened(path, &file, len, what, max)?;
    parse_obj(&bytes).map_err(|e| Error::input(path, Some(format!("line {}", e.line)), e.message))
}

/// A mesh file's vertex normals and texture coordinates, each with every triangle's corner
/// indices into it ([`NO_INDEX`] for none; empty when the file names none).
pub struct FileAttributes<'a> {
    pub normals: &'a [[f32; 3]],
    pub normal_corners: Vec<[u32; 3]>,
    pub texcoords: &'a [[f32; 2]],
    pub texcoord_corners: Vec<[u32; 3]>,
}

impl FileAttributes<'_> {
    pub const NONE: FileAttributes<'static> = FileAttributes {
        normals: &[],
        normal_corners: Vec::new(),
        texcoords: &[],
        texcoord_corners: Vec::new(),
    };
}

/// Loads a mesh file by its extension: `.ply` ([`super::ply`]; every face gets the default grey
/// material, which a `[[mesh]] material` can replace; its vertex normals shade it smooth),
/// anything else as OBJ ([`load_obj`]).
pub fn load_mesh(
    path: &Path,
    transform: &MeshTransform,
    table: &mut MaterialTable,
    warnings: &mut Vec<String>,
) -> Result<LoadedMesh> {
    let is_ply = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("ply"));
    if !is_ply {
        return load_obj(path, transform, table, warnings);
    }
    let bytes = input::read_checked(path, "PLY file", input::MAX_MESH_BYTES)?;
    let ply = super::ply::parse_ply(path, &bytes)?;
    drop(bytes);
    let material = vec![table.default_id(); ply.triangles.len()];
    // PLY normals are per vertex: a corner's normal has its vertex's index.
    let file = FileAttributes {
        normals: &ply.normals,
        normal_corners: if ply.normals.is_empty() {
            Vec::new()
        } else {
            ply.triangles.clone()
        },
        ..FileAttributes::NONE
    };
    Ok(transform_mesh(
        path,
        &ply.positions,
        ply.triangles,
        material,
        file,
        transform,
        warnings,
    ))
}

/// The materials of an MTL file, `None` if it does not exist; other problems are errors naming
/// the file and line.
fn load_mtl_checked(path: &Path) -> Result<Option<(Vec<tobj::Material>, MtlLines)>> {
    if matches!(std::fs::metadata(path), Err(e) if e.kind() == std::io::ErrorKind::NotFound) {
        return Ok(None);
    }
    let text = input::read_text_checked(path, "material library", input::MAX_TEXT_BYTES)?;
    // tobj panics on a colour of fewer than three numbers (`Kd 0`): refuse it first.
    for (i, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        if matches!(words.next(), Some("Ka" | "Kd" | "Ks" | "Ke")) && words.count() < 3 {
            return Err(Error::input(
                path,
                Some(format!("line {}", i + 1)),
                format!(
                    "bad material statement `{}`: a colour needs three numbers",
                    super::obj_parse::quote(line.trim())
                ),
            ));
        }
    }
    match tobj::load_mtl_buf(&mut Cursor::new(text.as_bytes())) {
        Ok((materials, _)) => Ok(Some((materials, MtlLines::scan(path, &text)))),
        Err(err) => {
            let (line, message) = locate_mtl_problem(&text)
                .map(|(l, m)| (Some(format!("line {l}")), m))
                .unwrap_or((None, err.to_string()));
            Err(Error::input(path, line, message))
        }
    }
}

/// The warning for a `mtllib` that does not exist.
fn missing_library(obj: &Path, mtl: &Path) -> String {
    format!(
        "{}: material library {} not found; its faces use the default grey material",
        obj.display(),
        mtl.display()
    )
}

/// Adds an OBJ's MTL materials to `table` (warning when a name comes back with other values);
/// returns the table id of each. `libraries` are the MTL files read, in order, each with how
/// many of `materials` it defined (for the lines of its warnings).
fn add_materials(
    path: &Path,
    materials: &[tobj::Material],
    libraries: &[(MtlLines, usize)],
    table: &mut MaterialTable,
    warnings: &mut Vec<String>,
) -> Vec<u32> {
    let origins = libraries
        .iter()
        .flat_map(|(lines, n)| std::iter::repeat_n(lines, *n));
    let origins: Vec<&MtlLines> = origins.collect();
    // Every texture the materials name, decoded in parallel first, in the order the loop
    // below asks for them (so the indices are the same).
    let files: Vec<PathBuf> = materials
        .iter()
        .zip(&origins)
        .flat_map(|(m, origin)| texture_files(m, origin))
        .collect();
    table.textures.preload(&files);
    let mut ids = Vec::with_capacity(materials.len());
    for (m, origin) in materials.iter().zip(origins) {
        let converted = convert_mtl(path, m, origin, &mut table.textures, warnings);
        if table
            .find(&m.name)
            .is_some_and(|id| table.list[id as usize] != converted)
        {
            warnings.push(format!(
                "{}: material {} is defined again with other values; the first definition is kept",
                path.display(),
                m.name
            ));
        }
        ids.push(table.insert(converted));
    }
    ids
}

/// One warning per `usemtl` name no library defines (none when a library is missing: that
/// has had its warning).
fn warn_undefined<'a>(
    path: &Path,
    used: impl Iterator<Item = &'a str>,
    mtl_missing: bool,
    materials: &[tobj::Material],
    warnings: &mut Vec<String>,
) {
    if mtl_missing {
        return;
    }
    for name in used {
        if !materials.iter().any(|m| m.name == name)
            && !warnings
                .iter()
                .any(|w| w.contains(&format!("material {name} ")))
        {
            warnings.push(format!(
                "{}: material {name} is not defined; its faces use the default grey material",
                path.display()
            ));
        }
    }
}

/// Applies `transform` in f64 to every vertex, and keeps the triangles whose corners are all
/// finite (within f32's range) and whose area is not zero, counting those skipped (on every
/// core).
pub(super) fn transform_mesh(
    path: &Path,
    positions: &[[f32; 3]],
    mut triangles: Vec<[u32; 3]>,
    mut materials: Vec<u32>,
    file: FileAttributes,
    transform: &MeshTransform,
    warnings: &mut Vec<String>,
) -> LoadedMesh {
    let m = transform.matrix();
    let mut normals = Vec::new();
    if !file.normal_corners.is_empty() {
        let bad;
        (normals, bad) = normals::file_normals(m, file.normals, &file.normal_corners);
        if bad > 0 {
            warnings.push(format!(
                "{}: {bad} triangle(s) have a corner without a usable vertex normal (none named, index out of range, zero length or not finite): they are shaded flat",
                path.display()
            ));
        }
        if bad == normals.len() {
            normals.clear();
        }
    }
    // Texture coordinates are not transformed; a corner without one (or out of range) leaves
    // its triangle untextured.
    let uv = |i: u32| file.texcoords.get(i as usize).map(|&t| Vec2::from(t));
    let mut uvs: Vec<[Vec2; 3]> = file
        .texcoord_corners
        .par_iter()
        .map(|c| match (uv(c[0]), uv(c[1]), uv(c[2])) {
            (Some(a), Some(b), Some(c)) if (a + b + c).is_finite() => [a, b, c],
            _ => NO_UV,
        })
        .collect();
    let positions: Vec<DVec3> = positions
        .par_iter()
        .map(|&p| m * DVec3::from(p.map(f64::from)) + transform.translate)
        .collect();
    // Beyond f32's range a coordinate cannot be rendered either.
    let usable = |v: &DVec3| v.is_finite() && v.abs().max_element() <= f32::MAX as f64;
    // 0: kept, 1: a corner not finite, 2: zero area, written in place (the rare skipped
    // triangles are removed afterwards); the same pass folds the kept triangles' corner
    // bounds, which `scene::place` needs.
    let mut fate = vec![0u8; triangles.len()];
    let empty = (DVec3::INFINITY, DVec3::NEG_INFINITY);
    let corner_bounds = fate
        .par_chunks_mut(1 << 14)
        .zip(triangles.par_chunks(1 << 14))
        .map(|(fates, tris)| {
            let (mut lo, mut hi) = empty;
            for (f, t) in fates.iter_mut().zip(tris) {
                let [a, b, c] = t.map(|i| positions[i as usize]);
                if !(usable(&a) && usable(&b) && usable(&c)) {
                    *f = 1;
                } else if (b - a).cross(c - a) == DVec3::ZERO {
                    *f = 2;
                } else {
                    lo = lo.min(a).min(b).min(c);
                    hi = hi.max(a).max(b).max(c);
                }
            }
            (lo, hi)
        })
        .reduce(|| empty, |(a, b), (c, d)| (a.min(c), b.max(d)));
    let non_finite = fate.iter().filter(|&&f| f == 1).count();
    let zero_area = fate.iter().filter(|&&f| f == 2).count();
    if non_finite + zero_area > 0 {
        super::keep_kept(&mut triangles, &fate);
        super::keep_kept(&mut materials, &fate);
        if !normals.is_empty() {
            super::keep_kept(&mut normals, &fate);
        }
        if !uvs.is_empty() {
            super::keep_kept(&mut uvs, &fate);
        }
    }
    if non_finite > 0 {
        warnings.push(format!(
            "{}: skipped {non_finite} triangle(s) with NaN or infinite vertex coordinates",
            path.display()
        ));
    }
    if zero_area > 0 {
        warnings.push(format!(
            "{}: skipped {zero_area} zero-area triangle(s)",
            path.display()
        ));
    }
    LoadedMesh {
        positions,
        triangles,
        materials,
        normals,
        uvs,
        corner_bounds: Some(corner_bounds),
    }
}

/// [`load_obj`] through tobj, one thread: the semantic reference for the parallel parser
/// (`tests/obj_loader.rs` requires the same triangles, materials and warnings from both).
pub fn load_obj_tobj(
    path: &Path,
    transform: &MeshTransform,
    table: &mut MaterialTable,
    warnings: &mut Vec<String>,
) -> Result<LoadedMesh> {
    let text = input::read_text_checked(path, "OBJ file", input::MAX_MESH_BYTES)?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let mtl_problems: RefCell<Vec<(PathBuf, tobj::LoadError)>> = RefCell::new(Vec::new());
    // Libraries read, in order, with how many materials each defined.
    let mtl_loaded: RefCell<Vec<(MtlLines, usize)>> = RefCell::new(Vec::new());
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ignore_points: true,
        ignore_lines: true,
    };
    let loaded = tobj::load_obj_buf(&mut Cursor::new(text.as_bytes()), &options, |mtl| {
        let full = dir.join(mtl);
        let result = tobj::load_mtl(&full);
        match &result {
            Err(e) => mtl_problems.borrow_mut().push((full, *e)),
            Ok((materials, _)) => {
                let text = std::fs::read_to_string(&full).unwrap_or_default();
                let lines = MtlLines::scan(&full, &text);
                mtl_loaded.borrow_mut().push((lines, materials.len()));
            }
        }
        result
    });
    let (models, materials) = match loaded {
        Ok(v) => v,
        Err(e) => {
            let (line, message) = locate_obj_problem(&text)
                .map(|(l, m)| (Some(format!("line {l}")), m))
                .unwrap_or((None, e.to_string()));
            return Err(Error::input(path, line, message));
        }
    };
    let mtl_problems = mtl_problems.into_inner();
    let mtl_missing = !mtl_problems.is_empty();
    for (mtl, err) in mtl_problems {
        if err == tobj::LoadError::OpenFileFailed {
            warnings.push(missing_library(path, &mtl));
        } else {
            let text = std::fs::read_to_string(&mtl).unwrap_or_default();
            let (line, message) = locate_mtl_problem(&text)
                .map(|(l, m)| (Some(format!("line {l}")), m))
                .unwrap_or((None, err.to_string()));
            return Err(Error::input(&mtl, line, message));
        }
    }
    let materials = materials.unwrap_or_default();
    let ids = add_materials(path, &materials, &mtl_loaded.into_inner(), table, warnings);
    // tobj drops the names of `usemtl` materials it cannot find: look for them ourselves.
    let used = text
        .lines()
        .filter_map(|l| l.trim_start().strip_prefix("usemtl"))
        .map(str::trim)
        .filter(|n| !n.is_empty());
    warn_undefined(path, used, mtl_missing, &materials, warnings);

    // tobj gives a corner without a normal (or texture coordinate) its previous corner's:
    // which corners name one is read from the text (the faces, fanned, in tobj's order).
    let [named_t, named_n] = corners_naming(&text);
    let (mut positions, mut triangles, mut material_of) = (Vec::new(), Vec::new(), Vec::new());
    let (mut normals, mut normal_corners) = (Vec::new(), Vec::new());
    let (mut texcoords, mut texcoord_corners) = (Vec::new(), Vec::new());
    // Corner c of triangle k: its index into the joined array (from `base`), NO_INDEX when the
    // corner names none, out of range when it names one the file does not have.
    let corner = |named: &[bool; 3], indices: &[u32], base: u32, k: usize, c: usize| match indices
        .get(3 * k + c)
    {
        _ if !named[c] => NO_INDEX,
        Some(&i) => base + i,
        None => NO_INDEX - 1,
    };
    for model in &models {
        let mesh = &model.mesh;
        let material = match mesh.material_id {
            Some(i) if i < ids.len() => ids[i],
            _ => table.default_id(),
        };
        let base = positions.len() as u32;
        let (normal_base, uv_base) = ((normals.len() / 3) as u32, (texcoords.len() / 2) as u32);
        positions.extend(mesh.positions.chunks_exact(3).map(|p| [p[0], p[1], p[2]]));
        normals.extend_from_slice(&mesh.normals);
        texcoords.extend_from_slice(&mesh.texcoords);
        for (k, tri) in mesh.indices.chunks_exact(3).enumerate() {
            if let Some(named) = named_n.get(triangles.len()) {
                let c = |c| corner(named, &mesh.normal_indices, normal_base, k, c);
                normal_corners.push([c(0), c(1), c(2)]);
            }
            if let Some(named) = named_t.get(triangles.len()) {
                let c = |c| corner(named, &mesh.texcoord_indices, uv_base, k, c);
                texcoord_corners.push([c(0), c(1), c(2)]);
            }
            triangles.push([tri[0] + base, tri[1] + base, tri[2] + base]);
            material_of.push(material);
        }
    }
    let normals: Vec<[f32; 3]> = normals
        .chunks_exact(3)
        .map(|n| [n[0], n[1], n[2]])
        .collect();
    let texcoords: Vec<[f32; 2]> = texcoords.chunks_exact(2).map(|t| [t[0], t[1]]).collect();
    let file = FileAttributes {
        normals: &normals,
        normal_corners,
        texcoords: &texcoords,
        texcoord_corners,
    };
    Ok(transform_mesh(
        path,
        &positions,
        triangles,
        material_of,
        file,
        transform,
        warnings,
    ))
}

/// For every triangle of the text's faces (fanned from the first corner), whether each corner
/// names a texture coordinate (`v/vt`, the first list) and a normal (`v//vn`, the second);
/// each list empty when no corner names one. One pass over the text.
fn corners_naming(text: &str) -> [Vec<[bool; 3]>; 2] {
    let mut out = [Vec::new(), Vec::new()];
    let mut any = [false; 2];
    for line in text.lines() {
        let mut words = line.split_whitespace();
        if words.next() != Some("f") {
            continue;
        }
        let corners: Vec<[bool; 2]> = words
            .map(|w| {
                let mut parts = w.split('/').skip(1);
                let mut named = || parts.next().is_some_and(|n| !n.is_empty());
                [named(), named()]
            })
            .collect();
        for (slot, list) in out.iter_mut().enumerate() {
            any[slot] |= corners.iter().any(|c| c[slot]);
            for i in 1..corners.len().saturating_sub(1) {
                list.push([corners[0][slot], corners[i][slot], corners[i + 1][slot]]);
            }
        }
    }
    for (list, any) in out.iter_mut().zip(any) {
        if !any {
            list.clear();
        }
    }
    out
}

/// Where an MTL file's statements are, to name the line of a value that is ignored: for each
/// material and key, the first statement's line number and text.
#[derive(Debug, Default)]
pub struct MtlLines {
    path: PathBuf,
    lines: HashMap<(String, String), (usize, String)>,
}

impl MtlLines {
    pub fn scan(path: &Path, text: &str) -> Self {
        let mut lines = HashMap::new();
        let mut material = String::new();
        for (i, line) in text.lines().enumerate() {
            let line = line.trim();
            let (key, rest) = line.split_once(char::is_whitespace).unwrap_or((line, ""));
            if key == "newmtl" {
                material = rest.trim().to_string();
            } else if !key.is_empty() {
                lines
                    .entry((material.clone(), key.to_string()))
                    .or_insert((i + 1, line.to_string()));
            }
        }
        MtlLines {
            path: path.to_path_buf(),
            lines,
        }
    }

    /// Where `key` of `material` is: the file, line and statement, and the material
    /// (`path: line N: material M: \`statement\``), or the file and material.
    fn at(&self, material: &str, key: &str) -> String {
        match self.lines.get(&(material.to_string(), key.to_string())) {
            Some((line, text)) => format!(
                "{}: line {line}: material {material}: `{}`",
                self.path.display(),
                super::obj_parse::quote(text)
            ),
            None => format!("{}: material {material}: {key}", self.path.display()),
        }
    }

    /// Whether `material` has a statement `key`.
    fn has(&self, material: &str, key: &str) -> bool {
        self.lines
            .contains_key(&(material.to_string(), key.to_string()))
    }

    /// The warning for an invalid `key` of `material`: file, line, the statement, the rule.
    fn invalid(&self, material: &str, key: &str, rule: &str) -> String {
        match self.lines.get(&(material.to_string(), key.to_string())) {
            Some((line, text)) => format!(
                "{}: line {line}: material {material}: `{}` {rule}; ignored (the default is used)",
                self.path.display(),
                super::obj_parse::quote(text)
            ),
            None => format!(
                "{}: material {material}: {key} {rule}; ignored (the default is used)",
                self.path.display()
            ),
        }
    }
}

/// The lancer material for an MTL entry. Missing values: Kd 0.6 grey, Ka = Kd, Ks 0, Ns 1,
/// Ni 1, Tf 1, illum 2 when Ks > 0 else 1. `d` is checked, not rendered.
fn convert_mtl(
    path: &Path,
    m: &tobj::Material,
    origin: &MtlLines,
    textures: &mut super::texture::TextureCache,
    warnings: &mut Vec<String>,
) -> Material {
    // A value a material cannot have (NaN, infinite, negative, Ni ≤ 0) is ignored with a
    // warning naming its line, as `[material]` tables in scene files refuse it.
    let mut valid_colour = |key: &str, c: Option<[f32; 3]>| {
        let c = c.map(Vec3::from)?;
        if c.is_finite() && c.min_element() >= 0.0 {
            Some(c)
        } else {
            warnings.push(origin.invalid(&m.name, key, "must be finite and non-negative"));
            None
        }
    };
    let kd = valid_colour("Kd", m.diffuse);
    let ka = valid_colour("Ka", m.ambient);
    let ks = valid_colour("Ks", m.specular);
    let ke = valid_colour("Ke", m.emissive);
    let param = |key: &str| m.unknown_param.get(key).map(|s| s.trim().to_string());
    let tf = valid_colour(
        "Tf",
        param("Tf")
            .and_then(|s| parse_color(&s))
            .map(|c| c.to_array()),
    );
    let mut valid_number = |key: &str, v: Option<f32>, positive: bool| {
        let v = v?;
        if v.is_finite() && (v > 0.0 || (!positive && v == 0.0)) {
            Some(v)
        } else {
            let rule = if positive {
                "must be finite and positive"
            } else {
                "must be finite and non-negative"
            };
            warnings.push(origin.invalid(&m.name, key, rule));
            None
        }
    };
    let shininess = valid_number("Ns", m.shininess, false);
    let optical_density = valid_number("Ni", m.optical_density, true);
    // `d` is checked so that a bad value is reported, but not rendered: only
    // glass transmits, through Tf (README, "Materials").
    valid_number("d", m.dissolve, false);
    let maps = texture_maps(m, origin, textures, warnings);
    let kd = kd.unwrap_or(Vec3::splat(0.6));
    let ks = ks.unwrap_or(Vec3::ZERO);
    let tf = tf.unwrap_or(Vec3::ONE);
    let default_illum = if ks.max_element() > 0.0 { 2 } else { 1 };
    let illum = m.illumination_model.unwrap_or(default_illum);
    let kind = MaterialKind::from_illum(illum).unwrap_or_else(|| {
        warnings.push(format!(
            "{}: material {}: illum {illum} is not a Wavefront value (0-10); shaded as illum 2",
            path.display(),
            m.name
        ));
        MaterialKind::Phong
    });
    let mut ns = shininess.unwrap_or(1.0).min(super::material::MAX_NS);
    let mut glossy = false;
    let mut bad = |key: &str, v: &str| {
        warnings.push(format!(
            "{}: material {}: `{key} {v}` is not valid (glossy takes 0 or 1, roughness a number in (0, 1]); ignored",
            path.display(),
            m.name
        ))
    };
    if let Some(v) = param("glossy") {
        match v.as_str() {
            "0" => glossy = false,
            "1" => glossy = true,
            _ => bad("glossy", &v),
        }
    }
    if let Some(v) = param("roughness") {
        match v.parse::<f32>() {
            Ok(r) if r > 0.0 && r <= 1.0 => {
                glossy = true;
                ns = roughness_to_ns(r);
            }
            _ => bad("roughness", &v),
        }
    }
    let ke = ke.unwrap_or(Vec3::ZERO);
    Material {
        name: m.name.clone(),
        ka: ka.unwrap_or(kd),
        kd,
        ks,
        ns,
        ni: optical_density.unwrap_or(1.0),
        tf,
        kind,
        glossy,
        ke,
        maps,
    }
}

/// The texture maps of an MTL material (`map_Kd`, `map_Ka`, `map_Ks`, `map_d`), files relative
/// to the MTL, decoded through `textures`. A file that cannot be used, an option other than
/// `-s` and `-o`, and a map lancer does not apply (`map_bump`, `bump`, `map_Ns`, `disp`,
/// `decal`, `refl`) are warnings naming the MTL line; the constant colour is used.
/// The map statements `texture_maps` applies, in the order it loads them (map_Kd, map_Ka,
/// map_Ks, map_d): `texture_files` lists the files in the same order.
fn map_statements(m: &tobj::Material) -> [(&'static str, &Option<String>); 4] {
    [
        ("map_Kd", &m.diffuse_texture),
        ("map_Ka", &m.ambient_texture),
        ("map_Ks", &m.specular_texture),
        ("map_d", &m.dissolve_texture),
    ]
}

/// The directory an MTL's map files are relative to.
fn map_dir(origin: &MtlLines) -> PathBuf {
    origin
        .path
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default()
}

/// The files `texture_maps` will load for `m`, in its order.
fn texture_files(m: &tobj::Material, origin: &MtlLines) -> Vec<PathBuf> {
    let dir = map_dir(origin);
    map_statements(m)
        .into_iter()
        .filter_map(|(_, v)| {
            let file = super::texture::parse_map_statement(v.as_deref()?).file;
            (!file.is_empty()).then(|| dir.join(file))
        })
        .collect()
}

fn texture_maps(
    m: &tobj::Material,
    origin: &MtlLines,
    textures: &mut super::texture::TextureCache,
    warnings: &mut Vec<String>,
) -> super::texture::MaterialMaps {
    use super::texture::{MapStatement, TextureMap, parse_map_statement};
    let dir = map_dir(origin);
    let mut map = |key: &str, value: &Option<String>| -> Option<TextureMap> {
        let MapStatement {
            file,
            scale,
            offset,
            ignored,
        } = parse_map_statement(value.as_deref()?);
        for option in ignored {
            warnings.push(format!(
                "{}: option {option} is not supported; ignored",
                origin.at(&m.name, key)
            ));
        }
        if file.is_empty() {
            warnings.push(format!(
                "{}: no file name; ignored",
                origin.at(&m.name, key)
            ));
            return None;
        }
        match textures.load(&dir.join(&file)) {
            Ok(texture) => Some(TextureMap {
                texture,
                scale,
                offset,
            }),
            Err(why) => {
                warnings.push(format!(
                    "{}: {file}: {why}; the constant colour is used",
                    origin.at(&m.name, key)
                ));
                None
            }
        }
    };
    // In statement order, one after the other: warnings and texture indices follow it.
    let mut loaded = map_statements(m)
        .into_iter()
        .map(|(key, value)| map(key, value));
    let mut next = || loaded.next().flatten();
    let maps = super::texture::MaterialMaps {
        kd: next(),
        ka: next(),
        ks: next(),
        d: next(),
    };
    let mut unsupported: Vec<&str> = Vec::new();
    if m.normal_texture.is_some() {
        unsupported.push(if origin.has(&m.name, "bump") {
            "bump"
        } else {
            "map_bump"
        });
    }
    if m.shininess_texture.is_some() {
        unsupported.push("map_Ns");
    }
    let mut others: Vec<&str> = m
        .unknown_param
        .keys()
        .map(String::as_str)
        .filter(|k| k.starts_with("map_") || ["disp", "decal", "refl"].contains(k))
        .collect();
    others.sort();
    unsupported.extend(others);
    for key in unsupported {
        warnings.push(format!(
            "{}: {key} is not supported yet; ignored",
            origin.at(&m.name, key)
        ));
    }
    maps
}

/// The Phong exponent of a roughness r: Ns = 2/r² − 2 (the exponent whose lobe matches a
/// Beckmann distribution of slope r), so r = 1 is a nearly diffuse lobe and r → 0 a mirror.
pub fn roughness_to_ns(r: f32) -> f32 {
    // r² underflows below about 1e-19: the exponent is then clamped, not infinite.
    (2.0 / (r * r) - 2.0).min(super::material::MAX_NS)
}

/// "r g b" or a single grey value.
fn parse_color(s: &str) -> Option<Vec3> {
    let v: Vec<f32> = s
        .split_whitespace()
        .map(str::parse)
        .collect::<std::result::Result<_, _>>()
        .ok()?;
    match v.as_slice() {
        [g] => Some(Vec3::splat(*g)),
        [r, g, b] => Some(Vec3::new(*r, *g, *b)),
        _ => None,
    }
}

fn floats_ok(rest: &str, min: usize, max: usize) -> bool {
    let parts: Vec<&str> = rest.split_whitespace().collect();
    parts.len() >= min && parts.len() <= max && parts.iter().all(|p| p.parse::<f32>().is_ok())
}

/// The first line of an OBJ text that tobj would reject, with what is wrong with it.
pub fn locate_obj_problem(text: &str) -> Option<(usize, String)> {
    let (mut nv, mut nvt, mut nvn) = (0i64, 0i64, 0i64);
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        let line = line.trim();
        let (key, rest) = line.split_once(char::is_whitespace).unwrap_or((line, ""));
        match key {
            "v" => {
                if !floats_ok(rest, 3, 7) {
                    return Some((
                        line_no,
                        format!("bad vertex `{}`: expected 3 numbers", quote(line)),
                    ));
                }
                nv += 1;
            }
            "vt" => {
                if !floats_ok(rest, 1, 3) {
                    return Some((line_no, format!("bad texture coordinate `{}`", quote(line))));
                }
                nvt += 1;
            }
            "vn" => {
                if !floats_ok(rest, 3, 3) {
                    return Some((
                        line_no,
                        format!("bad normal `{}`: expected 3 numbers", quote(line)),
                    ));
                }
                nvn += 1;
            }
            "f" => {
                let corners: Vec<&str> = rest.split_whitespace().collect();
                if corners.len() < 3 {
                    return Some((
                        line_no,
                        format!("face `{}` has fewer than 3 vertices", quote(line)),
                    ));
                }
                for c in corners {
                    for (slot, (part, count, what)) in c
                        .split('/')
                        .zip([
                            (nv, "vertices"),
                            (nvt, "texture coordinates"),
                            (nvn, "normals"),
                        ])
                        .map(|(p, (n, w))| (p, n, w))
                        .enumerate()
                    {
                        if part.is_empty() && slot > 0 {
                            continue;
                        }
                        let Ok(idx) = part.parse::<i64>() else {
                            return Some((
                                line_no,
                                format!("bad face index `{}` in `{}`", quote(c), quote(line)),
                            ));
                        };
                        if idx == 0 || idx > count || idx < -count {
                            return Some((
                                line_no,
                                format!(
                                    "face index {idx} is out of range: {count} {what} defined before this line"
                                ),
                            ));
                        }
                    }
                }
            }
            _ => {}
        }
    }
    None
}

/// The first line of an MTL text that tobj would reject, with what is wrong with it.
pub fn locate_mtl_problem(text: &str) -> Option<(usize, String)> {
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        let (key, rest) = line.split_once(char::is_whitespace).unwrap_or((line, ""));
        let ok = match key {
            "Ka" | "Kd" | "Ks" | "Ke" => floats_ok(rest, 3, 3),
            "Ns" | "Ni" | "d" => floats_ok(rest, 1, 1),
            "illum" => rest.trim().parse::<u8>().is_ok(),
            "newmtl" => !rest.trim().is_empty(),
            _ => true,
        };
        if !ok {
            return Some((i + 1, format!("bad material statement `{}`", quote(line))));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn locates_out_of_range_face() {
        let text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 4\n";
        let (line, msg) = locate_obj_problem(text).unwrap();
        assert_eq!(line, 5);
        assert!(msg.contains("out of range"), "{msg}");
        assert!(locate_obj_problem("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n").is_none());
    }

    #[test]
    fn append_keeps_the_triangles_in_order_whichever_mesh_is_larger() {
        let mesh = |n: u32, x: f64| LoadedMesh {
            positions: (0..n + 2).map(|i| DVec3::new(x, i as f64, 0.0)).collect(),
            triangles: (0..n).map(|i| [i, i + 1, i + 2]).collect(),
            materials: (0..n).map(|i| i + x as u32).collect(),
            // Only the second mesh is smooth, only the first textured.
            normals: if x > 150.0 {
                (0..n).map(|i| [Vec3::splat(i as f32 + 1.0); 3]).collect()
            } else {
                Vec::new()
            },
            uvs: if x > 150.0 {
                Vec::new()
            } else {
                (0..n).map(|i| [Vec2::splat(i as f32); 3]).collect()
            },
            corner_bounds: None,
        };
        for (a, b) in [(2, 9), (9, 2), (5, 5)] {
            let (first, second) = (mesh(a, 100.0), mesh(b, 200.0));
            let want_n: Vec<[Vec3; 3]> = (0..a)
                .map(|_| normals::FLAT)
                .chain((0..b).map(|i| [Vec3::splat(i as f32 + 1.0); 3]))
                .collect();
            let want_uv: Vec<[u32; 2]> = (0..a)
                .map(|i| [(i as f32).to_bits(); 2])
                .chain((0..b).map(|_| [f32::NAN.to_bits(); 2]))
                .collect();
            let want: Vec<_> = first
                .corners()
                .into_iter()
                .chain(second.corners())
                .collect();
            let want_m: Vec<u32> = first
                .materials
                .iter()
                .chain(&second.materials)
                .copied()
                .collect();
            // Known bounds are joined; unknown ones (either mesh) stay unknown.
            let known = |mut m: LoadedMesh| {
                m.corner_bounds = Some(crate::scene::corner_bounds(&m));
                m
            };
            for both_known in [false, true] {
                let mut all = LoadedMesh::default();
                all.append(known(mesh(a, 100.0)));
                all.append(if both_known {
                    known(mesh(b, 200.0))
                } else {
                    mesh(b, 200.0)
                });
                let folded = crate::scene::corner_bounds(&all);
                assert_eq!(all.corner_bounds, both_known.then_some(folded));
            }
            let mut all = LoadedMesh::default();
            all.append(first);
            all.append(second);
            assert_eq!(all.corners(), want, "{a} then {b}");
            assert_eq!(all.materials, want_m);
            assert_eq!(all.normals, want_n);
            let uv: Vec<[u32; 2]> = all
                .uvs
                .iter()
                .map(|t| t[0].to_array().map(f32::to_bits))
                .collect();
            assert_eq!(uv, want_uv);
        }
    }

    #[test]
    fn transform_order_is_scale_rotate_translate() {
        let t = MeshTransform {
            scale: DVec3::new(2.0, 1.0, 1.0),
            rotate_deg: DVec3::new(0.0, 90.0, 0.0),
            translate: DVec3::new(0.0, 0.0, 10.0),
        };
        // (1,0,0) -> scale (2,0,0) -> +90 about y (counter-clockwise from +y) -> (0,0,-2) -> +z 10.
        let p = t.matrix() * DVec3::X + t.translate;
        assert!((p - DVec3::new(0.0, 0.0, 8.0)).length() < 1e-12, "{p}");
    }
}
