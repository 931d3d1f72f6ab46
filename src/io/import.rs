//! Reading a mesh back from any format `-o` writes (chosen by extension,
//! like the writers): `oramg stats`, `close`, `section`, `volume` and
//! `render` take a mesh from another tool as well as their own.
//!
//! PLY is read by [`crate::io::ply::read_ply`] with every property. The
//! others are read with well-kept crates (STL: `stl_io`; OBJ: `tobj`; DXF:
//! `dxf`; GLB: `gltf`) and give positions and triangles; the triangle kinds
//! come back from where the writers put them: the OBJ groups `seam` and
//! `synthetic`, the DXF layers `SEAM` and `SYNTHETIC`, the GLB material
//! `synthetic` (STL has no per-face field, so it gives neither).
//!
//! STL, OBJ (per group), DXF and GLB (per primitive) do not share one vertex
//! list across the whole mesh, so corners at the same position are joined
//! into one vertex (same `f32` bits; every writer writes a vertex's
//! position the same way each time). A file whose distinct vertices share a
//! position (a closed model with two caps whose apexes both sit at the
//! sensor) reads back with them joined; PLY keeps its vertex list as it is.

use std::collections::HashMap;
use std::fs::File;
use std::io::BufReader;
use std::path::Path;

use crate::io::export::{dxf::LAYER_SEAM, dxf::LAYER_SYNTHETIC, MeshFormat};
use crate::io::ply::{read_ply, NamedValues, PlyError, PlyMesh};

/// Why a mesh file could not be read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ImportError {
    /// The extension names no mesh format (see [`MeshFormat::from_path`]).
    #[error(transparent)]
    Format(#[from] crate::io::export::ExportError),
    /// The file could not be opened or read.
    #[error("cannot open {path}")]
    Io {
        /// The path as given.
        path: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A PLY file that is not a valid mesh.
    #[error(transparent)]
    Ply(#[from] PlyError),
    /// A file the format's reader refused, with its reason.
    #[error("not a valid {format} mesh: {reason}")]
    Invalid {
        /// The format, as its extension.
        format: &'static str,
        /// The reader's message.
        reason: String,
    },
    /// More distinct vertices than 32-bit indices can address.
    #[error("the mesh has more than 2^32 vertices")]
    TooManyVertices,
}

/// Reads the mesh at `path`, its format chosen by the extension.
pub fn read_mesh_file(path: &Path) -> Result<PlyMesh, ImportError> {
    let format = MeshFormat::from_path(path)?;
    let io = |source: std::io::Error| ImportError::Io {
        path: path.display().to_string(),
        source,
    };
    if format == MeshFormat::Ply {
        let file = File::open(path).map_err(io)?;
        return Ok(read_ply(BufReader::new(file))?);
    }
    let bytes = std::fs::read(path).map_err(io)?;
    read_mesh_bytes(format, &bytes)
}

/// Reads a mesh of `format` from `bytes`.
pub fn read_mesh_bytes(format: MeshFormat, bytes: &[u8]) -> Result<PlyMesh, ImportError> {
    let mut mesh = Welded::default();
    match format {
        MeshFormat::Ply => return Ok(crate::io::ply::read_ply_bytes(bytes)?),
        MeshFormat::Stl => {
            let stl = stl_io::read_stl(&mut std::io::Cursor::new(bytes))
                .map_err(|e| invalid("STL", e))?;
            for face in &stl.faces {
                let corner = |k: usize| -> Result<[f32; 3], ImportError> {
                    let v = stl.vertices.get(face.vertices[k]).ok_or_else(|| {
                        invalid("STL", "a triangle refers to a vertex that does not exist")
                    })?;
                    Ok([v[0], v[1], v[2]])
                };
                mesh.push([corner(0)?, corner(1)?, corner(2)?], Kind::Plain)?;
            }
        }
        MeshFormat::Obj => {
            let options = tobj::LoadOptions {
                single_index: true,
                triangulate: true,
                ..Default::default()
            };
            let (models, _) =
                tobj::load_obj_buf(&mut std::io::Cursor::new(bytes), &options, |_| {
                    Ok(Default::default())
                })
                .map_err(|e| invalid("OBJ", e))?;
            for model in &models {
                let kind = Kind::of_name(&model.name);
                let m = &model.mesh;
                for t in m.indices.chunks_exact(3) {
                    let mut corners = [[0.0f32; 3]; 3];
                    for (c, &i) in t.iter().enumerate() {
                        let i = i as usize * 3;
                        let p = m.positions.get(i..i + 3).ok_or_else(|| {
                            invalid("OBJ", "a face refers to a vertex that does not exist")
                        })?;
                        corners[c] = [p[0], p[1], p[2]];
                    }
                    mesh.push(corners, kind)?;
                }
            }
        }
        MeshFormat::Dxf => {
            let drawing = dxf::Drawing::load(&mut std::io::Cursor::new(bytes))
                .map_err(|e| invalid("DXF", e))?;
            for e in drawing.entities() {
                let dxf::entities::EntityType::Face3D(f) = &e.specific else {
                    continue;
                };
                let p = |q: &dxf::Point| [q.x as f32, q.y as f32, q.z as f32];
                let kind = Kind::of_name(&e.common.layer);
                let (a, b, c, d) = (
                    p(&f.first_corner),
                    p(&f.second_corner),
                    p(&f.third_corner),
                    p(&f.fourth_corner),
                );
                mesh.push([a, b, c], kind)?;
                // A quadrilateral 3DFACE (its fourth corner not repeating
                // the third) is two triangles.
                if d != c {
                    mesh.push([a, c, d], kind)?;
                }
            }
        }
        MeshFormat::Glb => {
            let gltf = gltf::Gltf::from_slice(bytes).map_err(|e| invalid("GLB", e))?;
            let blob = gltf.blob.as_deref();
            for m in gltf.document.meshes() {
                for primitive in m.primitives() {
                    if primitive.mode() != gltf::mesh::Mode::Triangles {
                        return Err(invalid("GLB", "a primitive that is not triangles"));
                    }
                    let kind = Kind::of_name(primitive.material().name().unwrap_or(""));
                    let reader = primitive.reader(|buffer| match buffer.source() {
                        gltf::buffer::Source::Bin => blob,
                        gltf::buffer::Source::Uri(_) => None,
                    });
                    let positions: Vec<[f32; 3]> = reader
                        .read_positions()
                        .ok_or_else(|| invalid("GLB", "a primitive without positions"))?
                        .collect();
                    let indices: Vec<u32> = match reader.read_indices() {
                        Some(i) => i.into_u32().collect(),
                        None => (0..positions.len() as u32).collect(),
                    };
                    for t in indices.chunks_exact(3) {
                        let mut corners = [[0.0f32; 3]; 3];
                        for (c, &i) in t.iter().enumerate() {
                            corners[c] = *positions.get(i as usize).ok_or_else(|| {
                                invalid("GLB", "an index past the primitive's positions")
                            })?;
                        }
                        mesh.push(corners, kind)?;
                    }
                }
            }
        }
    }
    Ok(mesh.finish(format))
}

fn invalid(format: &'static str, reason: impl std::fmt::Display) -> ImportError {
    ImportError::Invalid {
        format,
        reason: reason.to_string(),
    }
}

/// What a triangle was, as far as the file tells.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    Plain,
    Seam,
    Synthetic,
}

impl Kind {
    /// From an OBJ group, a DXF layer or a GLB material name.
    fn of_name(name: &str) -> Kind {
        if name.eq_ignore_ascii_case(LAYER_SYNTHETIC) {
            Kind::Synthetic
        } else if name.eq_ignore_ascii_case(LAYER_SEAM) {
            Kind::Seam
        } else {
            Kind::Plain
        }
    }
}

/// Triangles given by their corners, joined into an indexed mesh.
#[derive(Default)]
struct Welded {
    vertices: Vec<[f32; 3]>,
    index: HashMap<[u32; 3], u32>,
    triangles: Vec<[u32; 3]>,
    kinds: Vec<Kind>,
}

impl Welded {
    fn push(&mut self, corners: [[f32; 3]; 3], kind: Kind) -> Result<(), ImportError> {
        let mut t = [0u32; 3];
        for (c, p) in corners.iter().enumerate() {
            let key = p.map(f32::to_bits);
            t[c] = match self.index.get(&key) {
                Some(&i) => i,
                None => {
                    let i = u32::try_from(self.vertices.len())
                        .map_err(|_| ImportError::TooManyVertices)?;
                    self.vertices.push(*p);
                    self.index.insert(key, i);
                    i
                }
            };
        }
        self.triangles.push(t);
        self.kinds.push(kind);
        Ok(())
    }

    fn finish(self, format: MeshFormat) -> PlyMesh {
        // A kind the format can carry is reported even where no triangle
        // has it (a closed model with nothing added is still one that says
        // so); STL carries none.
        let (seam, synthetic) = match format {
            MeshFormat::Obj | MeshFormat::Dxf => (true, true),
            MeshFormat::Glb => (false, true),
            MeshFormat::Stl | MeshFormat::Ply => (false, false),
        };
        let flags = |k: Kind| -> Vec<bool> { self.kinds.iter().map(|&x| x == k).collect() };
        let seam = seam.then(|| flags(Kind::Seam));
        let synthetic = synthetic.then(|| flags(Kind::Synthetic));
        let mut face_scalars = Vec::new();
        for (name, f) in [("seam", &seam), ("synthetic", &synthetic)] {
            if let Some(f) = f {
                face_scalars.push(NamedValues {
                    name: name.to_string(),
                    values: f.iter().map(|&b| f64::from(u8::from(b))).collect(),
                });
            }
        }
        PlyMesh {
            vertices: self.vertices,
            triangles: self.triangles,
            seam,
            synthetic,
            vertex_scalars: Vec::new(),
            face_scalars,
        }
    }
}
