//! Reading a mesh back from any format `-o` writes (chosen by extension,
//! like the writers): `oramg stats`, `close`, `section`, `volume` and
//! `render` take a mesh from another tool as well as their own.
//!
//! PLY is read by [`crate::io::ply::read_ply`] with every property. The
//! others are read with well-kept crates (STL: `stl_io`; OBJ: `tobj`; DXF:
//! `dxf`; GLB: `gltf`) and give positions and triangles; the triangle kinds
//! come back from where the writers put them: the OBJ groups `seam` and
//! `synthetic` (and `gallery_end`), the DXF layers `SEAM` and `SYNTHETIC`
//! (and `GALLERY_END`), the GLB materials `synthetic` and `gallery_end`
//! (STL has no per-face field, so it gives none).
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

use crate::io::export::{dxf::LAYER_SEAM, dxf::LAYER_SYNTHETIC, MeshFormat, GROUP_GALLERY_END};
use crate::io::ply::SYNTHETIC_GALLERY_END;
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
    /// More triangles than [`MAX_IMPORTED_TRIANGLES`].
    #[error(
        "the {format} file holds {triangles} triangles or more, more than the {limit} an imported \
         mesh may have (MAX_IMPORTED_TRIANGLES; the largest scan meshes to about 6.3 million); \
         PLY files have no such limit"
    )]
    TooManyTriangles {
        /// The format, as its extension.
        format: &'static str,
        /// The triangles counted (or at least that many).
        triangles: u64,
        /// The limit.
        limit: usize,
    },
}

/// The most triangles an STL, OBJ, DXF or GLB file may give: these
/// formats' readers hold several times the file in memory (an 80 MB OBJ
/// of 10^7 faces took 1.2 GB), so the count is bounded, before the
/// reader runs where the file says it (OBJ faces, binary STL's count) and
/// as triangles come otherwise. An OS1-128 at 4096 columns meshes to about
/// 6.3 million triangles; PLY, the tool's own format, is bounded by the
/// file's size only.
pub const MAX_IMPORTED_TRIANGLES: usize = 1 << 24;

/// The triangles an OBJ's faces make once fanned (a face of `n` corners
/// gives `n − 2`), counted from the bytes without parsing them, stopping
/// once past `limit`.
fn obj_triangles(bytes: &[u8], limit: u64) -> u64 {
    let mut n = 0u64;
    for line in bytes.split(|&b| b == b'\n') {
        let line = line.trim_ascii_start();
        if line.len() > 1 && line[0] == b'f' && line[1].is_ascii_whitespace() {
            let corners = line[1..]
                .split(|b| b.is_ascii_whitespace())
                .filter(|t| !t.is_empty())
                .count() as u64;
            n += corners.saturating_sub(2);
            if n > limit {
                break;
            }
        }
    }
    n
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
    let bytes = crate::io::read_bounded(path, crate::io::MAX_MESH_FILE_BYTES).map_err(io)?;
    read_mesh_bytes(format, &bytes)
}

/// Reads a mesh of `format` from `bytes`.
pub fn read_mesh_bytes(format: MeshFormat, bytes: &[u8]) -> Result<PlyMesh, ImportError> {
    let mut mesh = Welded {
        format: format.name(),
        ..Welded::default()
    };
    match format {
        MeshFormat::Ply => return Ok(crate::io::ply::read_ply_bytes(bytes)?),
        MeshFormat::Stl => {
            // A binary STL says how many triangles it holds (50 bytes each
            // after an 84-byte header).
            if let Some(count) = bytes.get(80..84) {
                let count = u64::from(u32::from_le_bytes([count[0], count[1], count[2], count[3]]));
                if 84 + 50 * count == bytes.len() as u64 && count > MAX_IMPORTED_TRIANGLES as u64 {
                    return Err(ImportError::TooManyTriangles {
                        format: "STL",
                        triangles: count,
                        limit: MAX_IMPORTED_TRIANGLES,
                    });
                }
            }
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
            let limit = MAX_IMPORTED_TRIANGLES as u64;
            let triangles = obj_triangles(bytes, limit);
            if triangles > limit {
                return Err(ImportError::TooManyTriangles {
                    format: "OBJ",
                    triangles,
                    limit: MAX_IMPORTED_TRIANGLES,
                });
            }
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
                // DXF holds f64: a coordinate past the f32 range would
                // silently become infinite.
                let p = |q: &dxf::Point| -> Result<[f32; 3], ImportError> {
                    let c = [q.x, q.y, q.z];
                    match c
                        .iter()
                        .find(|x| !x.is_finite() || x.abs() > f64::from(f32::MAX))
                    {
                        Some(bad) => Err(invalid(
                            "DXF",
                            format!(
                                "a 3DFACE corner coordinate ({bad:e}) is not a finite number \
                                 within the 32-bit range (±3.4e38)"
                            ),
                        )),
                        None => Ok(c.map(|x| x as f32)),
                    }
                };
                let kind = Kind::of_name(&e.common.layer);
                let (a, b, c, d) = (
                    p(&f.first_corner)?,
                    p(&f.second_corner)?,
                    p(&f.third_corner)?,
                    p(&f.fourth_corner)?,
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
            glb::check_container(bytes)?;
            glb::check_references(bytes)?;
            // The glTF crates assert and index where they assume a
            // validated file; what the checks above and in `read_glb` do
            // not rule out still becomes a typed error, not an abort of
            // the caller.
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                glb::read_glb(bytes, &mut mesh)
            }))
            .map_err(|_| invalid("GLB", "the glTF reader failed on this file"))??;
        }
    }
    Ok(mesh.finish(format))
}

/// GLB: the references checked before the `gltf` crate follows them, and
/// the mesh read with it.
mod glb {
    use super::{invalid, ImportError, Kind, Welded};
    use serde_json::Value;

    /// At most this many elements per accessor for each byte of the file:
    /// a real accessor's elements are stored in the file (12 bytes per
    /// position), so this bounds what a small file can make the reader
    /// allocate (a sparse accessor with no data and a count of 2^32 − 1
    /// asked for 51 GB).
    const ELEMENTS_PER_FILE_BYTE: u64 = 1;

    fn bad(reason: impl std::fmt::Display) -> ImportError {
        invalid("GLB", reason)
    }

    /// The GLB container's lengths, checked before the `gltf` crate reads
    /// it: the crate subtracts the header's size from the header's length
    /// field and the JSON chunk's from what follows, which overflows (a
    /// panic where overflow checks are on) for lengths shorter than a
    /// header; here they are typed errors. Input that is not a GLB
    /// container (no `glTF` magic) is left to the crate to report.
    pub(super) fn check_container(bytes: &[u8]) -> Result<(), ImportError> {
        let word = |at: usize| {
            bytes
                .get(at..at + 4)
                .map(|w| u32::from_le_bytes([w[0], w[1], w[2], w[3]]) as u64)
        };
        if bytes.get(..4) != Some(b"glTF".as_slice()) {
            return Ok(());
        }
        let Some(length) = word(8) else {
            return Err(bad("the file ends inside the 12-byte GLB header"));
        };
        if length < 12 {
            return Err(bad(format!(
                "the GLB header's length {length} is shorter than the 12-byte header"
            )));
        }
        if length > bytes.len() as u64 {
            return Err(bad(format!(
                "the GLB header says {length} bytes, the file holds {}",
                bytes.len()
            )));
        }
        if let Some(chunk) = word(12) {
            if 20 + chunk > length {
                return Err(bad(format!(
                    "the JSON chunk's length {chunk} runs past the container's {length} bytes"
                )));
            }
        }
        Ok(())
    }

    /// The JSON chunk of a GLB container (the `gltf` crate reports a
    /// malformed container itself, in `read_glb`).
    fn json_chunk(bytes: &[u8]) -> Option<Value> {
        let glb = gltf::Glb::from_slice(bytes).ok()?;
        serde_json::from_slice(&glb.json).ok()
    }

    /// The array `name` of the glTF root (empty if absent).
    fn list_of<'a>(root: &'a Value, name: &str) -> &'a [Value] {
        root.get(name)
            .and_then(Value::as_array)
            .map_or(&[][..], Vec::as_slice)
    }

    /// Every index a primitive, an accessor or a buffer view holds is
    /// within the list it indexes (the crate's validation indexes before
    /// it checks), and no accessor claims more elements than the file
    /// could hold.
    pub(super) fn check_references(bytes: &[u8]) -> Result<(), ImportError> {
        let Some(root) = json_chunk(bytes) else {
            return Ok(());
        };
        let list = |name: &str| list_of(&root, name);
        let (accessors, views, buffers, materials) = (
            list("accessors").len(),
            list("bufferViews").len(),
            list("buffers").len(),
            list("materials").len(),
        );
        let within = |v: Option<&Value>, len: usize, what: &str| -> Result<(), ImportError> {
            match v {
                None => Ok(()),
                Some(v) => match v.as_u64().map(usize::try_from) {
                    Some(Ok(i)) if i < len => Ok(()),
                    _ => Err(bad(format!("{what} {v} refers past the {len} that exist"))),
                },
            }
        };
        for mesh in list("meshes") {
            let primitives = mesh.get("primitives").and_then(Value::as_array);
            for p in primitives.into_iter().flatten() {
                if let Some(attributes) = p.get("attributes").and_then(Value::as_object) {
                    for (name, a) in attributes {
                        within(Some(a), accessors, &format!("the {name} accessor"))?;
                    }
                }
                within(p.get("indices"), accessors, "the indices accessor")?;
                within(p.get("material"), materials, "the material")?;
            }
        }
        let limit = (bytes.len() as u64).saturating_mul(ELEMENTS_PER_FILE_BYTE);
        for (k, a) in list("accessors").iter().enumerate() {
            within(
                a.get("bufferView"),
                views,
                &format!("accessor {k}'s buffer view"),
            )?;
            let n = a.get("count").and_then(Value::as_u64).unwrap_or(0);
            if n > limit {
                return Err(bad(format!(
                    "accessor {k} claims {n} elements, more than a file of {} bytes can hold",
                    bytes.len()
                )));
            }
            if let Some(sparse) = a.get("sparse") {
                for part in ["indices", "values"] {
                    let view = sparse.get(part).and_then(|x| x.get("bufferView"));
                    within(
                        view,
                        views,
                        &format!("accessor {k}'s sparse {part} buffer view"),
                    )?;
                }
                let n = sparse.get("count").and_then(Value::as_u64).unwrap_or(0);
                if n > limit {
                    return Err(bad(format!(
                        "accessor {k}'s sparse part claims {n} elements"
                    )));
                }
            }
        }
        for (k, v) in list("bufferViews").iter().enumerate() {
            within(
                v.get("buffer"),
                buffers,
                &format!("buffer view {k}'s buffer"),
            )?;
        }
        Ok(())
    }

    /// What the accessor reader asserts: positions are three floats, indices
    /// unsigned integers, and a strided view's stride holds one element.
    fn check_accessor(
        a: &gltf::Accessor<'_>,
        what: &str,
        allowed: &[gltf::accessor::DataType],
        dimensions: gltf::accessor::Dimensions,
    ) -> Result<(), ImportError> {
        if !allowed.contains(&a.data_type()) || a.dimensions() != dimensions {
            return Err(bad(format!(
                "the {what} accessor holds {:?} {:?}, not {dimensions:?} of {allowed:?}",
                a.dimensions(),
                a.data_type()
            )));
        }
        let element = a.size();
        if let Some(stride) = a.view().and_then(|v| v.stride()) {
            if stride < element {
                return Err(bad(format!(
                    "the {what} accessor's view has a stride of {stride} bytes, less than \
                     one element ({element} bytes)"
                )));
            }
        }
        Ok(())
    }

    pub(super) fn read_glb(bytes: &[u8], mesh: &mut Welded) -> Result<(), ImportError> {
        use gltf::accessor::{DataType, Dimensions};
        let gltf = gltf::Gltf::from_slice(bytes).map_err(bad)?;
        let blob = gltf.blob.as_deref();
        for m in gltf.document.meshes() {
            for primitive in m.primitives() {
                if primitive.mode() != gltf::mesh::Mode::Triangles {
                    return Err(bad("a primitive that is not triangles"));
                }
                let kind = Kind::of_name(primitive.material().name().unwrap_or(""));
                let positions = primitive
                    .get(&gltf::Semantic::Positions)
                    .ok_or_else(|| bad("a primitive without positions"))?;
                check_accessor(&positions, "POSITION", &[DataType::F32], Dimensions::Vec3)?;
                let indices = primitive.indices();
                if let Some(i) = &indices {
                    let unsigned = [DataType::U8, DataType::U16, DataType::U32];
                    check_accessor(i, "indices", &unsigned, Dimensions::Scalar)?;
                }
                let reader = primitive.reader(|buffer| match buffer.source() {
                    gltf::buffer::Source::Bin => blob,
                    gltf::buffer::Source::Uri(_) => None,
                });
                let positions: Vec<[f32; 3]> = reader
                    .read_positions()
                    .ok_or_else(|| bad("the positions' data is not in the file"))?
                    .collect();
                // No indices accessor means "every three positions"; one the
                // reader cannot read is an error, not that.
                let indices: Vec<u32> = match (indices.is_some(), reader.read_indices()) {
                    (_, Some(i)) => i.into_u32().collect(),
                    (false, None) => (0..positions.len() as u32).collect(),
                    (true, None) => return Err(bad("the indices' data is not in the file")),
                };
                for t in indices.chunks_exact(3) {
                    let mut corners = [[0.0f32; 3]; 3];
                    for (c, &i) in t.iter().enumerate() {
                        corners[c] = *positions
                            .get(i as usize)
                            .ok_or_else(|| bad("an index past the primitive's positions"))?;
                    }
                    mesh.push(corners, kind)?;
                }
            }
        }
        Ok(())
    }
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
    /// Synthetic, spanning a gallery end.
    GalleryEnd,
}

impl Kind {
    /// From an OBJ group, a DXF layer or a GLB material name.
    /// A traverse's station groups (`station_K_synthetic`, …) carry the
    /// kind after the station.
    fn of_name(name: &str) -> Kind {
        let lower = name.to_ascii_lowercase();
        let kind = |k: &str| {
            lower == k || lower.ends_with(&format!("_{k}")) && lower.starts_with("station_")
        };
        if name.eq_ignore_ascii_case(LAYER_SYNTHETIC) || kind("synthetic") {
            Kind::Synthetic
        } else if name.eq_ignore_ascii_case(GROUP_GALLERY_END) || kind(GROUP_GALLERY_END) {
            Kind::GalleryEnd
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
    /// The format, as the errors name it.
    format: &'static str,
    vertices: Vec<[f32; 3]>,
    index: HashMap<[u32; 3], u32>,
    triangles: Vec<[u32; 3]>,
    kinds: Vec<Kind>,
}

impl Welded {
    fn push(&mut self, corners: [[f32; 3]; 3], kind: Kind) -> Result<(), ImportError> {
        // Only the PLY reader checked this before: a NaN corner made areas
        // and volumes NaN and `close` wrote a model `stats` then refused.
        if let Some(bad) = corners.iter().flatten().find(|x| !x.is_finite()) {
            return Err(invalid(
                self.format,
                format!(
                    "triangle {} has a vertex coordinate that is not a finite number ({bad})",
                    self.triangles.len()
                ),
            ));
        }
        if self.triangles.len() >= MAX_IMPORTED_TRIANGLES {
            return Err(ImportError::TooManyTriangles {
                format: self.format,
                triangles: self.triangles.len() as u64 + 1,
                limit: MAX_IMPORTED_TRIANGLES,
            });
        }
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
        let gallery_end = synthetic.then(|| flags(Kind::GalleryEnd));
        let synthetic = synthetic.then(|| {
            self.kinds
                .iter()
                .map(|&x| matches!(x, Kind::Synthetic | Kind::GalleryEnd))
                .collect::<Vec<bool>>()
        });
        let mut face_scalars = Vec::new();
        if let Some(f) = &seam {
            face_scalars.push(NamedValues {
                name: "seam".to_string(),
                values: f.iter().map(|&b| f64::from(u8::from(b))).collect(),
            });
        }
        if synthetic.is_some() {
            // As PLY writes it: 1 added, 2 added across a gallery end.
            face_scalars.push(NamedValues {
                name: "synthetic".to_string(),
                values: self
                    .kinds
                    .iter()
                    .map(|k| match k {
                        Kind::Synthetic => 1.0,
                        Kind::GalleryEnd => f64::from(SYNTHETIC_GALLERY_END),
                        _ => 0.0,
                    })
                    .collect(),
            });
        }
        PlyMesh {
            vertices: self.vertices,
            triangles: self.triangles,
            seam,
            synthetic,
            gallery_end,
            vertex_scalars: Vec::new(),
            face_scalars,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn obj_faces_are_counted_before_the_reader_runs() {
        let obj =
            b"v 0 0 0\nf 1 2 3\nf 1 2 3 4\n  f\t1/1 2/2 3/3 4/4 5/5\nvt 0 0\n# f 1 2 3\nff 1 2 3\n";
        assert_eq!(obj_triangles(obj, u64::MAX), 6);
        // One face of more corners than the limit's triangles: refused
        // from the count, naming the limit.
        let mut big = b"v 0 0 0\nf".to_vec();
        big.extend(b" 1".repeat(MAX_IMPORTED_TRIANGLES + 3));
        big.push(b'\n');
        match read_mesh_bytes(MeshFormat::Obj, &big) {
            Err(e @ ImportError::TooManyTriangles { .. }) => {
                let m = e.to_string();
                assert!(
                    m.contains("MAX_IMPORTED_TRIANGLES") && m.contains("OBJ"),
                    "{m}"
                );
            }
            other => panic!("{other:?}"),
        }
        // A binary STL's count is read from its header.
        let n = MAX_IMPORTED_TRIANGLES as u32 + 1;
        // (Zeroed pages, untouched: the reader refuses before reading.)
        let mut stl = vec![0u8; 84 + 50 * n as usize];
        stl[80..84].copy_from_slice(&n.to_le_bytes());
        assert!(matches!(
            read_mesh_bytes(MeshFormat::Stl, &stl),
            Err(ImportError::TooManyTriangles { triangles, .. }) if triangles == u64::from(n)
        ));
    }

    /// A GLB container of `json` and a binary chunk of `bin`.
    fn glb(json: &str, bin: &[u8]) -> Vec<u8> {
        let pad = |mut b: Vec<u8>, with: u8| {
            while b.len() % 4 != 0 {
                b.push(with);
            }
            b
        };
        let (json, bin) = (pad(json.as_bytes().to_vec(), b' '), pad(bin.to_vec(), 0));
        let total = 12 + 8 + json.len() + 8 + bin.len();
        let mut out = Vec::new();
        out.extend_from_slice(b"glTF");
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&(total as u32).to_le_bytes());
        out.extend_from_slice(&(json.len() as u32).to_le_bytes());
        out.extend_from_slice(b"JSON");
        out.extend_from_slice(&json);
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&bin);
        out
    }

    /// One triangle: three positions (36 bytes) and three u16 indices.
    fn triangle_bin(x: f32) -> Vec<u8> {
        let mut b = Vec::new();
        for p in [[x, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] {
            for c in p {
                b.extend_from_slice(&f32::to_le_bytes(c));
            }
        }
        for i in [0u16, 1, 2] {
            b.extend_from_slice(&i.to_le_bytes());
        }
        b
    }

    /// The glTF JSON of one triangle, with the parts a case changes.
    fn triangle_json(position: &str, indices: &str, stride: &str) -> String {
        format!(
            r#"{{"asset":{{"version":"2.0"}},"buffers":[{{"byteLength":42}}],
            "bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":36{stride}}},
                           {{"buffer":0,"byteOffset":36,"byteLength":6}}],
            "accessors":[{position},{indices}],
            "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1}}]}}]}}"#
        )
    }

    const POSITIONS: &str = r#"{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3",
        "min":[0,0,0],"max":[1,1,0]}"#;
    const INDICES: &str = r#"{"bufferView":1,"componentType":5123,"count":3,"type":"SCALAR"}"#;

    fn read(bytes: &[u8]) -> Result<PlyMesh, ImportError> {
        read_mesh_bytes(MeshFormat::Glb, bytes)
    }

    fn reason(e: ImportError) -> String {
        match e {
            ImportError::Invalid {
                format: "GLB",
                reason,
            } => reason,
            other => panic!("not a GLB error: {other:?}"),
        }
    }

    #[test]
    fn a_hand_made_glb_reads() {
        let m = read(&glb(
            &triangle_json(POSITIONS, INDICES, ""),
            &triangle_bin(0.0),
        ))
        .unwrap();
        assert_eq!((m.vertices.len(), m.triangles.len()), (3, 1));
    }

    #[test]
    fn hostile_glb_files_are_typed_errors() {
        let bin = triangle_bin(0.0);
        let cases = [
            // The POSITION accessor index past the accessor list.
            (
                triangle_json(POSITIONS, INDICES, "").replace(r#""POSITION":0"#, r#""POSITION":7"#),
                "POSITION accessor",
            ),
            // Float indices.
            (
                triangle_json(POSITIONS, &INDICES.replace("5123", "5126"), ""),
                "indices accessor holds",
            ),
            // A positions view whose stride is shorter than a position.
            (
                triangle_json(POSITIONS, INDICES, r#","byteStride":4"#),
                "stride of 4",
            ),
            // A sparse accessor with no data and 2^32 − 1 elements.
            (
                triangle_json(
                    r#"{"componentType":5126,"count":4294967295,"type":"VEC3",
                       "sparse":{"count":1,"indices":{"bufferView":1,"componentType":5123},
                                 "values":{"bufferView":0}}}"#,
                    INDICES,
                    "",
                ),
                "claims 4294967295 elements",
            ),
            // Indices whose data lies in a buffer that is not in the file.
            (
                triangle_json(POSITIONS, INDICES, "")
                    .replace(
                        r#""buffers":[{"byteLength":42}]"#,
                        r#""buffers":[{"byteLength":42},{"byteLength":6,"uri":"x.bin"}]"#,
                    )
                    .replace(
                        r#"{"buffer":0,"byteOffset":36,"byteLength":6}"#,
                        r#"{"buffer":1,"byteOffset":0,"byteLength":6}"#,
                    ),
                "indices' data is not in the file",
            ),
            // A buffer view of a buffer that does not exist.
            (
                triangle_json(POSITIONS, INDICES, "").replace(
                    r#"{"buffer":0,"byteOffset":36"#,
                    r#"{"buffer":3,"byteOffset":36"#,
                ),
                "buffer view 1's buffer",
            ),
        ];
        for (json, expected) in cases {
            let reason = reason(read(&glb(&json, &bin)).expect_err(expected));
            assert!(reason.contains(expected), "{expected}: {reason}");
        }
        // Container lengths the glTF crate would subtract past zero (found
        // by the mesh_import fuzz target: a header length below 12).
        let good = glb(&triangle_json(POSITIONS, INDICES, ""), &bin);
        let with = |at: usize, v: u32| {
            let mut b = good.clone();
            b[at..at + 4].copy_from_slice(&v.to_le_bytes());
            b
        };
        for (bytes, expected) in [
            (with(8, 5), "shorter than the 12-byte header"),
            (with(8, 0), "shorter than the 12-byte header"),
            (with(8, u32::MAX), "the GLB header says 4294967295 bytes"),
            (with(12, u32::MAX - 3), "the JSON chunk's length"),
            (good[..10].to_vec(), "ends inside the 12-byte GLB header"),
        ] {
            let reason = reason(read(&bytes).expect_err(expected));
            assert!(reason.contains(expected), "{expected}: {reason}");
        }
        assert!(read(&good).is_ok());
    }

    #[test]
    fn non_finite_coordinates_are_refused_in_every_format() {
        let nan = glb(
            &triangle_json(POSITIONS, INDICES, ""),
            &triangle_bin(f32::NAN),
        );
        assert!(reason(read(&nan).unwrap_err()).contains("not a finite number"));
        let obj = b"v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
        // A binary STL (the ASCII reader refuses a non-finite number itself).
        let mut stl = vec![0u8; 80];
        stl.extend_from_slice(&1u32.to_le_bytes());
        for c in [
            0.0,
            0.0,
            1.0,
            f32::NAN,
            0.0,
            0.0,
            1.0,
            0.0,
            0.0,
            0.0,
            1.0,
            0.0,
        ] {
            stl.extend_from_slice(&f32::to_le_bytes(c));
        }
        stl.extend_from_slice(&[0, 0]);
        for (format, bytes) in [(MeshFormat::Obj, &obj[..]), (MeshFormat::Stl, &stl[..])] {
            match read_mesh_bytes(format, bytes) {
                Err(ImportError::Invalid { reason, .. }) => {
                    assert!(
                        reason.contains("not a finite number"),
                        "{format:?}: {reason}"
                    )
                }
                other => panic!("{format:?}: {other:?}"),
            }
        }
    }

    #[test]
    fn a_dxf_coordinate_beyond_f32_is_refused() {
        let face = |x: &str| {
            format!(
                "0\nSECTION\n2\nENTITIES\n0\n3DFACE\n8\n0\n10\n{x}\n20\n0\n30\n0\n\
                 11\n1\n21\n0\n31\n0\n12\n0\n22\n1\n32\n0\n13\n0\n23\n1\n33\n0\n\
                 0\nENDSEC\n0\nEOF\n"
            )
        };
        let ok = read_mesh_bytes(MeshFormat::Dxf, face("0").as_bytes()).unwrap();
        assert_eq!(ok.triangles.len(), 1);
        match read_mesh_bytes(MeshFormat::Dxf, face("1e300").as_bytes()) {
            Err(ImportError::Invalid {
                format: "DXF",
                reason,
            }) => {
                assert!(reason.contains("1e300"), "{reason}")
            }
            other => panic!("{other:?}"),
        }
    }
}
