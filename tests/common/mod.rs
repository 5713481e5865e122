//! Helpers shared by the integration tests: scenes built in code, so each test states its
//! whole setup.
#![allow(dead_code)]

use glam::{DVec3, Vec3};
use lancer::scene::{Camera, Material, MaterialKind, PointLight, RenderSettings, Scene};

/// A material of `kind` with the given colours; Ka = Kd, Ns 1, Ni 1, Tf 1.
pub fn material(name: &str, kind: MaterialKind, kd: Vec3, ks: Vec3, ns: f32) -> Material {
    Material {
        name: name.into(),
        ka: kd,
        kd,
        ks,
        ns,
        ni: 1.0,
        tf: Vec3::ONE,
        glossy: false,
        ke: Vec3::ZERO,
        maps: Default::default(),
        kind,
    }
}

/// Two triangles covering the parallelogram `o`, `o + a`, `o + a + b`, `o + b`; the normal is
/// `a × b`.
pub fn quad(o: Vec3, a: Vec3, b: Vec3) -> [[Vec3; 3]; 2] {
    [[o, o + a, o + a + b], [o, o + a + b, o + b]]
}

/// An axis-aligned box from `lo` to `hi`, 12 triangles with outward normals.
pub fn cuboid(lo: Vec3, hi: Vec3) -> Vec<[Vec3; 3]> {
    let d = hi - lo;
    let (x, y, z) = (Vec3::X * d.x, Vec3::Y * d.y, Vec3::Z * d.z);
    let mut t = Vec::new();
    t.extend(quad(lo, x, z)); // x × z = -y: bottom
    t.extend(quad(lo + y, z, x)); // z × x = +y: top
    t.extend(quad(lo, y, x)); // y × x = -z: back
    t.extend(quad(lo + z, x, y)); // x × y = +z: front
    t.extend(quad(lo, z, y)); // z × y = -x: left
    t.extend(quad(lo + x, y, z)); // y × z = +x: right
    t
}

/// A scene from parts: `objects` pairs triangles with an index into `materials`.
pub fn scene(
    objects: Vec<(Vec<[Vec3; 3]>, u32)>,
    materials: Vec<Material>,
    lights: Vec<PointLight>,
    camera: Camera,
    settings: RenderSettings,
) -> Scene {
    let mut triangles = Vec::new();
    let mut triangle_material = Vec::new();
    for (tris, m) in objects {
        triangle_material.extend(std::iter::repeat_n(m, tris.len()));
        triangles.extend(tris);
    }
    Scene {
        triangles,
        triangle_material,
        normals: Vec::new(),
        uvs: Vec::new(),
        textures: Vec::new(),
        materials,
        lights,
        area_lights: Vec::new(),
        camera,
        settings,
        warnings: Vec::new(),
        world_offset: glam::DVec3::ZERO,
        framed: false,
    }
}

pub fn camera(eye: [f64; 3], look_at: [f64; 3], vfov: f64) -> Camera {
    Camera::new(DVec3::from(eye), DVec3::from(look_at), DVec3::Y, vfov).unwrap()
}

pub fn settings(width: u32, height: u32, max_depth: u32) -> RenderSettings {
    RenderSettings {
        width,
        height,
        max_depth,
        spp: 1,
        seed: 0,
        background: Vec3::new(1.0, 0.0, 1.0),
        ambient: Vec3::ZERO,
        ..RenderSettings::default()
    }
}

pub fn render_reference(scene: &Scene) -> lancer::RenderOutput {
    lancer::render(scene, lancer::Engine::Reference, &|_| {}).unwrap()
}

/// The mesh of a repository OBJ as PLY input: its positions in f32 and its triangles as
/// faces (for `lancer::scene::ply::write_ply`).
pub fn ply_input(obj: &str) -> (Vec<[f32; 3]>, Vec<Vec<u32>>) {
    use lancer::scene::obj::{MaterialTable, MeshTransform, load_mesh};
    let (mut table, mut warnings) = (MaterialTable::default(), Vec::new());
    let mesh = load_mesh(
        &repo(obj),
        &MeshTransform::default(),
        &mut table,
        &mut warnings,
    )
    .expect("a repository mesh loads");
    let positions = mesh
        .positions
        .iter()
        .map(|p| p.as_vec3().to_array())
        .collect();
    let faces = mesh.triangles.iter().map(|t| t.to_vec()).collect();
    (positions, faces)
}

/// Path of a file in the repository.
pub fn repo(path: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

/// A glass sheet of index 1.5 in y = 0 (normal up), seen from below (so the one camera ray
/// leaves glass into air) at `theta` radians from the normal, with constant-colour planes
/// below (`below`) and above (`above`); 1 x 1 pixel, depth `depth`.
pub fn glass_sheet_from_inside(theta: f64, below: Vec3, above: Vec3, depth: u32) -> Scene {
    let mut glass = material("glass", MaterialKind::Glass, Vec3::ZERO, Vec3::ZERO, 1.0);
    glass.ni = 1.5;
    let sheet = quad(
        Vec3::new(-50.0, 0.0, -50.0),
        Vec3::Z * 100.0,
        Vec3::X * 100.0,
    )
    .to_vec();
    let floor = quad(
        Vec3::new(-500.0, -5.0, -500.0),
        Vec3::Z * 1000.0,
        Vec3::X * 1000.0,
    )
    .to_vec();
    let ceiling = quad(
        Vec3::new(-500.0, 5.0, -500.0),
        Vec3::X * 1000.0,
        Vec3::Z * 1000.0,
    )
    .to_vec();
    let eye = DVec3::new(0.0, -1.0, 0.0);
    let dir = DVec3::new(theta.sin(), theta.cos(), 0.0);
    scene(
        vec![(sheet, 0), (floor, 1), (ceiling, 2)],
        vec![
            glass,
            material("below", MaterialKind::Constant, below, Vec3::ZERO, 1.0),
            material("above", MaterialKind::Constant, above, Vec3::ZERO, 1.0),
        ],
        vec![],
        Camera::new(eye, eye + dir, DVec3::Z, 10.0).unwrap(),
        settings(1, 1, depth),
    )
}
