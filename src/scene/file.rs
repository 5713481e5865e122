//! The TOML scene format (documented in README.md, "Scene files"): parsing with unknown keys
//! rejected, validation with errors that name the key, and assembly of a [`Scene`].
//!
//! Paths inside a scene file are relative to the scene file.

use std::collections::BTreeMap;
use std::path::Path;

use glam::{DVec3, Vec3};
use serde::Deserialize;

use super::obj::{self, MeshTransform};
use super::{
    Camera, LoadOptions, MaterialKind, PointLight, QuadLight, RenderSettings, Scene, frame_mesh,
    normals,
};
use crate::error::{Error, Result};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneFile {
    camera: CameraTable,
    #[serde(default)]
    render: RenderSettings,
    #[serde(default)]
    light: Vec<LightTable>,
    #[serde(default)]
    area_light: Vec<AreaLightTable>,
    #[serde(default)]
    mesh: Vec<MeshTable>,
    #[serde(default)]
    material: BTreeMap<String, MaterialToml>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraTable {
    eye: [f64; 3],
    look_at: [f64; 3],
    #[serde(default = "default_up")]
    up: [f64; 3],
    vfov: f64,
}

fn default_up() -> [f64; 3] {
    [0.0, 1.0, 0.0]
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct AreaLightTable {
    corner: [f32; 3],
    edge_a: [f32; 3],
    edge_b: [f32; 3],
    /// Exactly one of the two: radiance, or total power (radiance = power / (π · area)).
    radiance: Option<[f32; 3]>,
    power: Option<[f32; 3]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LightTable {
    position: [f32; 3],
    color: [f32; 3],
}

#[derive(Deserialize)]
#[serde(untagged)]
enum Scale {
    Uniform(f64),
    PerAxis([f64; 3]),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MeshTable {
    file: String,
    scale: Option<Scale>,
    rotate: Option<[f64; 3]>,
    translate: Option<[f64; 3]>,
    material: Option<String>,
    /// Smoothing angle in degrees (`scene::normals::smooth_normals`); 0 is flat.
    smooth: Option<f64>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
struct MaterialToml {
    Ka: Option<[f32; 3]>,
    Kd: Option<[f32; 3]>,
    Ks: Option<[f32; 3]>,
    Ns: Option<f32>,
    Ni: Option<f32>,
    Tf: Option<[f32; 3]>,
    d: Option<f32>,
    illum: Option<u8>,
    Ke: Option<[f32; 3]>,
    glossy: Option<bool>,
    roughness: Option<f32>,
}

/// 1-based line and column of byte offset `at` in `text`.
fn line_col(text: &str, at: usize) -> (usize, usize) {
    let before = &text[..at.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before
        .rfind('\n')
        .map_or(before.len(), |n| before.len() - n - 1)
        + 1;
    (line, col)
}

/// The scene file's TOML, errors located at their line and column.
fn parse_toml(path: &Path, text: &str) -> Result<SceneFile> {
    toml::from_str(text).map_err(|e| {
        let (location, quoted) = match e.span() {
            Some(span) => {
                let (l, c) = line_col(text, span.start);
                let line_text =
                    super::obj_parse::quote(text.lines().nth(l - 1).unwrap_or("").trim());
                (
                    Some(format!("line {l}, column {c}")),
                    format!(" (in `{line_text}`)"),
                )
            }
            None => (None, String::new()),
        };
        Error::input(path, location, format!("{}{quoted}", e.message().trim()))
    })
}

pub(super) fn load_scene_file(path: &Path, options: &LoadOptions) -> Result<Scene> {
    let text = super::input::read_text_checked(path, "scene file", super::input::MAX_TEXT_BYTES)?;
    // Counted before parsing: the TOML parser holds a tree of the whole file (some 35 bytes
    // per byte of text), so a file of a million lights is refused before it is built.
    for (header, limit) in [
        ("light", super::MAX_POINT_LIGHTS),
        ("area_light", super::MAX_AREA_LIGHTS),
    ] {
        let count = text
            .lines()
            .filter(|l| {
                l.trim()
                    .strip_prefix("[[")
                    .and_then(|r| r.split_once("]]"))
                    .is_some_and(|(name, _)| name.trim() == header)
            })
            .count();
        if count > limit {
            return Err(Error::input(
                path,
                Some(format!("[[{header}]]")),
                format!("{count} tables: at most {limit} are supported"),
            ));
        }
    }
    // Many plain [[light]] tables are read apart (`light_tables`): the TOML parser's tree would
    // cost some 3 KB per light.
    let parsed = match super::light_tables::extract_lights(&text) {
        Some((rest, lights)) => match parse_toml(path, &rest) {
            Ok(mut p) if p.light.is_empty() => {
                p.light = lights
                    .into_iter()
                    .map(|l| LightTable {
                        position: l.position,
                        color: l.color,
                    })
                    .collect();
                p
            }
            // Lights written both ways, or an error: the whole text, as it is, decides.
            _ => parse_toml(path, &text)?,
        },
        None => parse_toml(path, &text)?,
    };
    let dir = path.parent().unwrap_or(Path::new(""));

    let c = &parsed.camera;
    // Checked here so that camera errors are reported before meshes are loaded; rebuilt below
    // once the scene's placement is known.
    Camera::new(c.eye.into(), c.look_at.into(), c.up.into(), c.vfov)
        .map_err(|e| e.in_file(path, "[camera]"))?;

    let settings = parsed.render;
    settings
        .validate()
        .map_err(|e| e.in_file(path, "[render]"))?;

    for (i, l) in parsed.light.iter().enumerate() {
        let (position, color) = (Vec3::from(l.position), Vec3::from(l.color));
        if !position.is_finite() || !color.is_finite() || color.min_element() < 0.0 {
            return Err(Error::input(
                path,
                Some(format!("light[{i}]")),
                "position must be finite and color finite and non-negative",
            ));
        }
    }

    let mut area_lights = Vec::new();
    for (i, l) in parsed.area_light.iter().enumerate() {
        let err = |k: &str, m: &str| Error::input(path, Some(format!("area_light[{i}].{k}")), m);
        let (corner, edge_a, edge_b) = (
            Vec3::from(l.corner),
            Vec3::from(l.edge_a),
            Vec3::from(l.edge_b),
        );
        if !(corner.is_finite() && edge_a.is_finite() && edge_b.is_finite()) {
            return Err(err("corner", "corner and edges must be finite"));
        }
        let area = edge_a.cross(edge_b).length();
        if !(area > 0.0 && area.is_finite()) {
            return Err(err(
                "edge_b",
                "the edges must span a parallelogram of non-zero area",
            ));
        }
        let radiance = match (l.radiance, l.power) {
            (Some(r), None) => Vec3::from(r),
            (None, Some(p)) => Vec3::from(p) / (std::f32::consts::PI * area),
            _ => return Err(err("radiance", "give exactly one of radiance and power")),
        };
        if !radiance.is_finite() || radiance.min_element() < 0.0 {
            return Err(err("radiance", "must be finite and non-negative"));
        }
        area_lights.push((corner, edge_a, edge_b, radiance));
    }

    let mut table = obj::MaterialTable::default();
    let mut warnings = Vec::new();
    let mut all = obj::LoadedMesh::default();
    let mut overrides = Vec::new();
    if parsed.mesh.is_empty() {
        return Err(Error::input(path, None, "the scene has no [[mesh]]"));
    }
    for (i, m) in parsed.mesh.iter().enumerate() {
        let key = |k: &str| Some(format!("mesh[{i}].{k}"));
        let file = dir.join(&m.file);
        if let Err(Error::Input { message, .. }) =
            super::input::check_regular(&file, "mesh file", super::input::MAX_MESH_BYTES)
        {
            return Err(Error::input(
                path,
                key("file"),
                format!("{}: {message}", file.display()),
            ));
        }
        let transform = MeshTransform {
            scale: match m.scale {
                None => DVec3::ONE,
                Some(Scale::Uniform(s)) => DVec3::splat(s),
                Some(Scale::PerAxis(s)) => s.into(),
            },
            rotate_deg: m.rotate.map(DVec3::from).unwrap_or(DVec3::ZERO),
            translate: m.translate.map(DVec3::from).unwrap_or(DVec3::ZERO),
        };
        let finite = transform.scale.is_finite()
            && transform.rotate_deg.is_finite()
            && transform.translate.is_finite();
        if !finite || transform.scale.abs().min_element() == 0.0 {
            return Err(Error::input(
                path,
                key("scale"),
                "scale, rotate and translate must be finite, and scale non-zero",
            ));
        }
        let mut mesh = obj::load_mesh(&file, &transform, &mut table, &mut warnings)?;
        if let Some(angle) = options.smooth.or(m.smooth) {
            let key = if options.smooth.is_some() {
                None
            } else {
                key("smooth")
            };
            apply_smoothing(path, key, &mut mesh, angle)?;
        }
        let start = all.triangles.len();
        all.append(mesh);
        if let Some(name) = &m.material {
            overrides.push((i, start..all.triangles.len(), name.clone()));
        }
    }

    for (name, t) in &parsed.material {
        apply_material_table(path, &mut table, name, t)?;
    }
    for (i, range, name) in overrides {
        let id = table.find(&name).ok_or_else(|| {
            Error::input(
                path,
                Some(format!("mesh[{i}].material")),
                format!("no material named {name} in the mesh's MTL or a [material.{name}] table"),
            )
        })?;
        all.materials[range].fill(id);
    }

    let (offset, rounded) = place_and_round(path, all, &mut warnings)?;
    let super::Rounded {
        triangles,
        materials: triangle_material,
        normals,
        uvs,
        ..
    } = rounded;
    if triangles.is_empty() {
        // As for a bare OBJ: nothing to render is an error, not a background image.
        return Err(Error::input(
            path,
            None,
            "the scene has no usable triangles (its meshes' triangles were all skipped: see the warnings)",
        ));
    }
    let shift = |p: [f64; 3]| DVec3::from(p) - offset;
    let camera = Camera::new(shift(c.eye), shift(c.look_at), c.up.into(), c.vfov)
        .map_err(|e| e.in_file(path, "[camera]"))?;
    let lights = parsed
        .light
        .iter()
        .map(|l| PointLight {
            position: (DVec3::from(l.position.map(f64::from)) - offset).as_vec3(),
            color: Vec3::from(l.color),
        })
        .collect();
    let area_lights = area_lights
        .into_iter()
        .map(|(corner, edge_a, edge_b, radiance)| QuadLight {
            corner: (corner.as_dvec3() - offset).as_vec3(),
            edge_a,
            edge_b,
            radiance,
        })
        .collect();
    let textures = std::mem::take(&mut table.textures.list);
    let mut materials = table.list;
    if settings.physical {
        for m in &mut materials {
            if let Some((scaled, message)) = m.energy_conserving() {
                warnings.push(format!("{}: {message}", path.display()));
                *m = scaled;
            }
        }
    }
    let scene = Scene {
        triangles,
        triangle_material,
        normals,
        uvs,
        materials,
        textures,
        lights,
        area_lights,
        camera,
        settings,
        warnings,
        world_offset: offset,
        framed: false,
    };
    scene
        .check_branching()
        .map_err(|e| e.in_file(path, "[render]"))?;
    Ok(scene)
}

fn apply_material_table(
    path: &Path,
    table: &mut obj::MaterialTable,
    name: &str,
    t: &MaterialToml,
) -> Result<()> {
    let key = |k: &str| Some(format!("[material.{name}] {k}"));
    let id = match table.find(name) {
        Some(id) => id,
        None => {
            let mut m = super::Material::default_grey();
            m.name = name.to_string();
            table.insert(m)
        }
    };
    let m = table.get_mut(id);
    let colour = |k: &str, c: Option<[f32; 3]>, dst: &mut Vec3| -> Result<()> {
        if let Some(c) = c {
            let c = Vec3::from(c);
            if !c.is_finite() || c.min_element() < 0.0 {
                return Err(Error::input(
                    path,
                    key(k),
                    "must be finite and non-negative",
                ));
            }
            *dst = c;
        }
        Ok(())
    };
    colour("Kd", t.Kd, &mut m.kd)?;
    if t.Ka.is_none() && t.Kd.is_some() {
        m.ka = m.kd;
    }
    colour("Ka", t.Ka, &mut m.ka)?;
    colour("Ks", t.Ks, &mut m.ks)?;
    colour("Tf", t.Tf, &mut m.tf)?;
    colour("Ke", t.Ke, &mut m.ke)?;
    if let Some(g) = t.glossy {
        m.glossy = g;
    }
    for (k, v, dst) in [("Ns", t.Ns, &mut m.ns), ("Ni", t.Ni, &mut m.ni)] {
        if let Some(v) = v {
            if !v.is_finite() || v < 0.0 {
                return Err(Error::input(
                    path,
                    key(k),
                    "must be finite and non-negative",
                ));
            }
            *dst = v;
        }
    }
    // `d` is checked like the MTL's but not rendered: only glass transmits, through Tf.
    if t.d.is_some_and(|d| !d.is_finite() || d < 0.0) {
        return Err(Error::input(
            path,
            key("d"),
            "must be finite and non-negative",
        ));
    }
    m.ns = m.ns.min(super::material::MAX_NS);
    if m.ni <= 0.0 {
        return Err(Error::input(path, key("Ni"), "must be positive"));
    }
    if let Some(r) = t.roughness {
        if !(r > 0.0 && r <= 1.0) {
            return Err(Error::input(path, key("roughness"), "must be in (0, 1]"));
        }
        m.glossy = true;
        m.ns = obj::roughness_to_ns(r);
    }
    if let Some(illum) = t.illum {
        m.kind = MaterialKind::from_illum(illum).ok_or_else(|| {
            Error::input(path, key("illum"), format!("must be 0 to 10, got {illum}"))
        })?;
    }
    Ok(())
}

/// The vertical field of view of a bare mesh's first view, in degrees.
pub const BARE_MESH_VFOV: f64 = 40.0;

/// A bare mesh (OBJ or PLY): default settings, a camera framing its bounds, one white light at
/// the eye.
pub(super) fn load_bare_mesh(path: &Path, options: &LoadOptions) -> Result<Scene> {
    let mut table = obj::MaterialTable::default();
    let mut warnings = Vec::new();
    let mut mesh = obj::load_mesh(path, &MeshTransform::default(), &mut table, &mut warnings)?;
    if let Some(angle) = options.smooth {
        apply_smoothing(path, None, &mut mesh, angle)?;
    }
    let (offset, rounded) = place_and_round(path, mesh, &mut warnings)?;
    let (lo, hi) = rounded
        .bounds
        .ok_or_else(|| Error::input(path, None, "the mesh has no usable triangles"))?;
    let super::Rounded {
        triangles,
        materials: triangle_material,
        normals,
        uvs,
        ..
    } = rounded;
    let probe = Scene {
        triangles,
        triangle_material,
        normals,
        uvs,
        textures: Vec::new(),
        world_offset: offset,
        materials: Vec::new(),
        lights: Vec::new(),
        area_lights: Vec::new(),
        camera: frame_mesh(&[], Vec3::ZERO, Vec3::ONE, BARE_MESH_VFOV, 1.0),
        framed: true,
        settings: RenderSettings::default(),
        warnings,
    };
    let s = RenderSettings::default();
    let aspect = s.width as f64 / s.height as f64;
    let camera = frame_mesh(&probe.triangles, lo, hi, BARE_MESH_VFOV, aspect);
    Ok(Scene {
        camera,
        lights: vec![PointLight {
            position: camera.eye.as_vec3(),
            color: Vec3::splat(0.9),
        }],
        textures: std::mem::take(&mut table.textures.list),
        materials: table.list,
        ..probe
    })
}

/// Replaces `mesh`'s normals by smoothing at `angle` degrees (0: flat); an angle outside
/// 0..=180 is an error naming `key` (the `[[mesh]]` key, or none for `--smooth`).
fn apply_smoothing(
    path: &Path,
    key: Option<String>,
    mesh: &mut obj::LoadedMesh,
    angle: f64,
) -> Result<()> {
    if !(0.0..=normals::MAX_SMOOTH_ANGLE).contains(&angle) {
        let message = format!(
            "the smoothing angle must be between 0 and {} degrees, got {angle}",
            normals::MAX_SMOOTH_ANGLE
        );
        return Err(match key {
            Some(_) => Error::input(path, key, message),
            None => Error::setting("smooth", message),
        });
    }
    mesh.normals = normals::smooth_normals(&mesh.positions, &mesh.triangles, angle);
    Ok(())
}

/// The loaded meshes placed ([`super::place`]) and rounded, with the warnings for what the
/// rounding dropped, and the scene's extent checked from the bounds the rounding folded.
fn place_and_round(
    path: &Path,
    mesh: obj::LoadedMesh,
    warnings: &mut Vec<String>,
) -> Result<(DVec3, super::Rounded)> {
    let placement = super::place(&mesh);
    let offset = placement.offset;
    let rounded = super::round_triangles(mesh, &placement);
    warn_dropped(path, rounded.dropped, rounded.too_far, warnings);
    if let Some(message) = super::extent_problem(rounded.bounds) {
        return Err(Error::input(path, None, message));
    }
    Ok((offset, rounded))
}

/// The warnings for triangles [`super::round_triangles`] dropped.
fn warn_dropped(path: &Path, dropped: usize, too_far: usize, warnings: &mut Vec<String>) {
    if dropped > 0 {
        warnings.push(format!(
            "{}: skipped {dropped} triangle(s) that became zero-area in single precision",
            path.display()
        ));
    }
    if too_far > 0 {
        warnings.push(format!(
            "{}: skipped {too_far} triangle(s) of its meshes with a coordinate beyond ±{:e} (after centring the scene), which single-precision intersection cannot handle",
            path.display(),
            super::MAX_COORDINATE
        ));
    }
}
