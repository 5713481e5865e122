//! PLY read with the ply-rs-bw crate through its typed (fast) API: the reference lancer's own
//! reader is checked against (`tests/ply_loader.rs`) and timed against (`benches/load.rs`).

use ply_rs_bw::parser::Parser;
use ply_rs_bw::ply::{DefaultElement, Property, PropertyAccess, PropertyAccessResult};

/// x, y, z, nx, ny, nz, and whether the file gave the normal.
#[derive(Default)]
pub struct Vertex([f32; 6], bool);

impl PropertyAccess for Vertex {
    fn new() -> Self {
        Vertex::default()
    }
    fn set_property(&mut self, name: &str, p: Property) -> PropertyAccessResult {
        let k = match name {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            "nx" => 3,
            "ny" => 4,
            "nz" => 5,
            _ => return PropertyAccessResult::Ignored,
        };
        self.1 |= k >= 3;
        self.0[k] = match p {
            Property::Float(v) => v,
            Property::Double(v) => v as f32,
            Property::Int(v) => v as f32,
            Property::UInt(v) => v as f32,
            Property::Short(v) => v as f32,
            Property::UShort(v) => v as f32,
            Property::Char(v) => v as f32,
            Property::UChar(v) => v as f32,
            _ => return PropertyAccessResult::Ignored,
        };
        PropertyAccessResult::Set
    }
}

#[derive(Default)]
pub struct Face(Vec<u32>);

impl PropertyAccess for Face {
    fn new() -> Self {
        Face::default()
    }
    fn set_property(&mut self, name: &str, p: Property) -> PropertyAccessResult {
        if name != "vertex_indices" && name != "vertex_index" {
            return PropertyAccessResult::Ignored;
        }
        self.0 = match p {
            Property::ListInt(v) => v.into_iter().map(|i| i as u32).collect(),
            Property::ListUInt(v) => v,
            Property::ListUChar(v) => v.into_iter().map(u32::from).collect(),
            Property::ListUShort(v) => v.into_iter().map(u32::from).collect(),
            Property::ListShort(v) => v.into_iter().map(|i| i as u32).collect(),
            _ => return PropertyAccessResult::Ignored,
        };
        PropertyAccessResult::Set
    }
}

/// Positions and fan-triangulated faces, as lancer's reader gives them.
#[allow(dead_code)] // each includer uses one of the two readers
pub fn read_with_ply_rs(bytes: &[u8]) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let (positions, _, triangles) = read_mesh_with_ply_rs(bytes);
    (positions, triangles)
}

/// Positions, per-vertex normals and triangles.
pub type PlyRsMesh = (Vec<[f32; 3]>, Vec<[f32; 3]>, Vec<[u32; 3]>);

/// Positions, per-vertex normals (empty when the vertices have none) and fan-triangulated
/// faces, as lancer's reader gives them.
#[allow(dead_code)]
pub fn read_mesh_with_ply_rs(bytes: &[u8]) -> PlyRsMesh {
    let mut reader = ply_rs_bw::parser::Reader::new(std::io::BufReader::new(bytes));
    let vertex_parser = Parser::<Vertex>::new();
    let face_parser = Parser::<Face>::new();
    let other_parser = Parser::<DefaultElement>::new();
    let header = vertex_parser.read_header(&mut reader).expect("header");
    let (mut positions, mut normals, mut triangles) = (Vec::new(), Vec::new(), Vec::new());
    for element in header.elements.values() {
        match element.name.as_str() {
            "vertex" => {
                let v = vertex_parser
                    .read_payload_for_element(&mut reader, element, &header)
                    .expect("vertices");
                if v.iter().all(|v| v.1) {
                    normals.extend(v.iter().map(|v| [v.0[3], v.0[4], v.0[5]]));
                }
                positions.extend(v.into_iter().map(|v| [v.0[0], v.0[1], v.0[2]]));
            }
            "face" => {
                let f = face_parser
                    .read_payload_for_element(&mut reader, element, &header)
                    .expect("faces");
                for face in f {
                    for i in 1..face.0.len().saturating_sub(1) {
                        triangles.push([face.0[0], face.0[i], face.0[i + 1]]);
                    }
                }
            }
            _ => {
                other_parser
                    .read_payload_for_element(&mut reader, element, &header)
                    .expect("other element");
            }
        }
    }
    (positions, normals, triangles)
}
