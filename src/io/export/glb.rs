//! glTF 2.0 binary (GLB): the JSON document built with the `gltf-json`
//! crate (the glTF project's own schema types; its `gltf` sibling only
//! reads, so the 12-byte GLB header and the two chunks around the JSON are
//! written here, as the glTF 2.0 specification lays them out).
//!
//! One mesh of one triangle primitive: `POSITION` (`f32` VEC3, with the
//! bounds glTF requires), `COLOR_0` where colours are given (normalised
//! unsigned-byte VEC4, 4-byte aligned as vertex attributes must be) and
//! `u32` indices; a double-sided matte material `scan` (a scan is an open
//! surface seen from both sides). A closed model's synthetic triangles
//! (hole fills and caps) are a second primitive over the same vertices,
//! material `synthetic` (orange), so a viewer shows what was not scanned. The node rotates the mesh's Z up into glTF's
//! Y up; the vertex data are the mesh's own coordinates.

use std::collections::BTreeMap;
use std::io::{self, Write};

use gltf_json as json;
use json::validation::{Checked, USize64};

use super::ExportMesh;

const GLB_MAGIC: &[u8; 4] = b"glTF";
const GLB_VERSION: u32 = 2;
const CHUNK_JSON: u32 = 0x4E4F_534A;
const CHUNK_BIN: u32 = 0x004E_4942;

fn too_large() -> io::Error {
    io::Error::new(
        io::ErrorKind::InvalidInput,
        "the mesh is too large for one GLB file (4 GiB)",
    )
}

fn view(
    root: &mut json::Root,
    offset: usize,
    length: usize,
    target: json::buffer::Target,
) -> json::Index<json::buffer::View> {
    root.push(json::buffer::View {
        buffer: json::Index::new(0),
        byte_length: USize64::from(length),
        byte_offset: Some(USize64::from(offset)),
        byte_stride: None,
        name: None,
        target: Some(Checked::Valid(target)),
        extensions: Default::default(),
        extras: Default::default(),
    })
}

fn accessor(
    view: json::Index<json::buffer::View>,
    count: usize,
    component: json::accessor::ComponentType,
    type_: json::accessor::Type,
    normalized: bool,
    bounds: Option<([f32; 3], [f32; 3])>,
) -> json::Accessor {
    json::Accessor {
        buffer_view: Some(view),
        byte_offset: Some(USize64(0)),
        count: USize64::from(count),
        component_type: Checked::Valid(json::accessor::GenericComponentType(component)),
        extensions: Default::default(),
        extras: Default::default(),
        type_: Checked::Valid(type_),
        min: bounds.map(|(lo, _)| json::Value::from(lo.to_vec())),
        max: bounds.map(|(_, hi)| json::Value::from(hi.to_vec())),
        name: None,
        normalized,
        sparse: None,
    }
}

/// Writes `mesh` as a GLB file.
pub fn write_glb<W: Write>(mut out: W, mesh: &ExportMesh<'_>) -> io::Result<()> {
    let n = mesh.vertices.len();
    let mut root = json::Root {
        asset: json::Asset {
            generator: Some(format!("oramg {}", env!("CARGO_PKG_VERSION"))),
            ..Default::default()
        },
        ..Default::default()
    };
    let mut bin: Vec<u8> = Vec::new();
    let mut nodes = Vec::new();
    // glTF accessors hold at least one element: an empty mesh has none.
    if n > 0 && !mesh.triangles.is_empty() {
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for v in mesh.vertices {
            for a in 0..3 {
                lo[a] = lo[a].min(v[a]);
                hi[a] = hi[a].max(v[a]);
            }
        }
        let mut attributes = BTreeMap::new();
        let positions_at = bin.len();
        for v in mesh.vertices {
            for c in v {
                bin.extend_from_slice(&c.to_le_bytes());
            }
        }
        let positions = view(
            &mut root,
            positions_at,
            bin.len() - positions_at,
            json::buffer::Target::ArrayBuffer,
        );
        let positions = root.push(accessor(
            positions,
            n,
            json::accessor::ComponentType::F32,
            json::accessor::Type::Vec3,
            false,
            Some((lo, hi)),
        ));
        attributes.insert(Checked::Valid(json::mesh::Semantic::Positions), positions);
        if let Some(colors) = mesh.vertex_colors {
            let at = bin.len();
            for c in colors {
                bin.extend_from_slice(&[c[0], c[1], c[2], 255]);
            }
            let v = view(
                &mut root,
                at,
                bin.len() - at,
                json::buffer::Target::ArrayBuffer,
            );
            let colors = root.push(accessor(
                v,
                n,
                json::accessor::ComponentType::U8,
                json::accessor::Type::Vec4,
                true,
                None,
            ));
            attributes.insert(Checked::Valid(json::mesh::Semantic::Colors(0)), colors);
        }
        // The scanned triangles, then (where hole closing added some) the
        // synthetic ones: one primitive each over the same vertices, the
        // synthetic one with its own material, so a viewer tells them
        // apart.
        let split = mesh.first_synthetic.min(mesh.triangles.len());
        let end = mesh.first_gallery_end.clamp(split, mesh.triangles.len());
        let parts = [
            (&mesh.triangles[..split], "scan", [1.0, 1.0, 1.0, 1.0]),
            (
                &mesh.triangles[split..end],
                "synthetic",
                [0.9, 0.45, 0.1, 1.0],
            ),
            (
                &mesh.triangles[end..],
                super::GROUP_GALLERY_END,
                [0.5, 0.5, 0.5, 1.0],
            ),
        ];
        let mut primitives = Vec::with_capacity(3);
        for (triangles, name, color) in parts {
            if triangles.is_empty() {
                continue;
            }
            let at = bin.len();
            for t in triangles {
                for i in t {
                    bin.extend_from_slice(&i.to_le_bytes());
                }
            }
            let v = view(
                &mut root,
                at,
                bin.len() - at,
                json::buffer::Target::ElementArrayBuffer,
            );
            let indices = root.push(accessor(
                v,
                triangles.len() * 3,
                json::accessor::ComponentType::U32,
                json::accessor::Type::Scalar,
                false,
                None,
            ));
            let material = root.push(json::Material {
                name: Some(name.into()),
                double_sided: true,
                pbr_metallic_roughness: json::material::PbrMetallicRoughness {
                    base_color_factor: json::material::PbrBaseColorFactor(color),
                    metallic_factor: json::material::StrengthFactor(0.0),
                    roughness_factor: json::material::StrengthFactor(1.0),
                    ..Default::default()
                },
                ..Default::default()
            });
            primitives.push(json::mesh::Primitive {
                attributes: attributes.clone(),
                extensions: Default::default(),
                extras: Default::default(),
                indices: Some(indices),
                material: Some(material),
                mode: Checked::Valid(json::mesh::Mode::Triangles),
                targets: None,
            });
        }
        let mesh_index = root.push(json::Mesh {
            extensions: Default::default(),
            extras: Default::default(),
            name: Some("oramg".into()),
            primitives,
            weights: None,
        });
        root.push(json::Buffer {
            byte_length: USize64::from(bin.len()),
            name: None,
            uri: None,
            extensions: Default::default(),
            extras: Default::default(),
        });
        // Z up → Y up: −90° about X, (x, y, z) ↦ (x, z, −y).
        let half = std::f32::consts::FRAC_1_SQRT_2;
        nodes.push(root.push(json::Node {
            mesh: Some(mesh_index),
            name: Some("oramg (Z up)".into()),
            rotation: Some(json::scene::UnitQuaternion([-half, 0.0, 0.0, half])),
            ..Default::default()
        }));
    }
    // glTF's schema wants a scene's node list non-empty: an empty mesh is
    // a file without a scene.
    if !nodes.is_empty() {
        let scene = root.push(json::Scene {
            extensions: Default::default(),
            extras: Default::default(),
            name: None,
            nodes,
        });
        root.scene = Some(scene);
    }

    let mut text = root
        .to_vec()
        .map_err(|e| io::Error::new(io::ErrorKind::InvalidData, e))?;
    // Chunks are 4-byte aligned: JSON padded with spaces, BIN with zeros.
    while text.len() % 4 != 0 {
        text.push(b' ');
    }
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    let bin_chunk = if bin.is_empty() { 0 } else { 8 + bin.len() };
    let total = 12 + 8 + text.len() + bin_chunk;
    let total = u32::try_from(total).map_err(|_| too_large())?;
    out.write_all(GLB_MAGIC)?;
    out.write_all(&GLB_VERSION.to_le_bytes())?;
    out.write_all(&total.to_le_bytes())?;
    out.write_all(&(text.len() as u32).to_le_bytes())?;
    out.write_all(&CHUNK_JSON.to_le_bytes())?;
    out.write_all(&text)?;
    if !bin.is_empty() {
        out.write_all(&(bin.len() as u32).to_le_bytes())?;
        out.write_all(&CHUNK_BIN.to_le_bytes())?;
        out.write_all(&bin)?;
    }
    out.flush()
}
