//! Mesh exports chosen by the output file's extension: PLY (the project's
//! own writer, [`crate::io::ply`]), binary STL, Wavefront OBJ, DXF
//! (3DFACE entities) and glTF 2.0 binary (GLB) — what mine-planning
//! software and web viewers import.
//!
//! Coordinates are written as the mesh holds them: metres, Z up (the GLB
//! node turns Z up into glTF's Y up, the data stay as they are).
//! Triangles from `first_seam` on are the fine-mesh seams: a `seam` face
//! property in PLY, a `seam` group in OBJ, a `SEAM` layer in DXF; STL and
//! GLB have one kind of triangle. Vertex colours go into PLY, OBJ (`v x y z
//! r g b`) and GLB (`COLOR_0`); STL and DXF have no per-vertex colour.

pub(crate) mod dxf;
mod glb;
mod obj;
mod stl;

use std::io::{self, Write};
use std::path::Path;

use crate::io::ply::{write_ply, write_ply_flagged, FaceFlags, PlyFormat, VertexExtras};

pub use dxf::write_dxf;
pub use glb::write_glb;
pub use obj::write_obj;
pub use stl::write_stl;

/// A mesh file format, picked by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshFormat {
    /// Stanford PLY (`.ply`), binary little-endian unless asked for ASCII.
    Ply,
    /// Binary STL (`.stl`).
    Stl,
    /// Wavefront OBJ (`.obj`).
    Obj,
    /// AutoCAD DXF R12 (`.dxf`), one 3DFACE per triangle.
    Dxf,
    /// glTF 2.0 binary (`.glb`).
    Glb,
}

/// The extensions [`MeshFormat::from_path`] knows, for messages.
pub const SUPPORTED_EXTENSIONS: &str = ".ply, .stl, .obj, .dxf, .glb";

/// Why a mesh could not be exported.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExportError {
    /// The output's extension names no format this writer knows.
    #[error("cannot tell the mesh format of '{path}': the extension must be one of {SUPPORTED_EXTENSIONS}")]
    UnknownExtension {
        /// The path as given.
        path: String,
    },
    /// The mesh does not fit the format (a vertex list of the wrong length,
    /// an index past the vertices, more than the format can count).
    #[error("{0}")]
    Invalid(String),
    /// Writing failed.
    #[error("writing: {0}")]
    Io(#[from] io::Error),
}

impl MeshFormat {
    /// The format of `path` by its extension (case-insensitive); an unknown
    /// or missing extension is [`ExportError::UnknownExtension`].
    pub fn from_path(path: &Path) -> Result<Self, ExportError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        Ok(match ext.as_deref() {
            Some("ply") => MeshFormat::Ply,
            Some("stl") => MeshFormat::Stl,
            Some("obj") => MeshFormat::Obj,
            Some("dxf") => MeshFormat::Dxf,
            Some("glb") => MeshFormat::Glb,
            _ => {
                return Err(ExportError::UnknownExtension {
                    path: path.display().to_string(),
                })
            }
        })
    }

    /// Whether the format holds per-vertex colours.
    pub fn has_vertex_colors(self) -> bool {
        matches!(self, MeshFormat::Ply | MeshFormat::Obj | MeshFormat::Glb)
    }

    /// The format's usual name.
    pub fn name(self) -> &'static str {
        match self {
            MeshFormat::Ply => "PLY",
            MeshFormat::Stl => "STL",
            MeshFormat::Obj => "OBJ",
            MeshFormat::Dxf => "DXF",
            MeshFormat::Glb => "GLB",
        }
    }
}

/// The group (OBJ) and material (GLB) of a closed model's triangles
/// spanning a gallery end (DXF: the layer `GALLERY_END`).
pub const GROUP_GALLERY_END: &str = "gallery_end";

/// A triangle mesh to export.
#[derive(Clone, Copy, Debug)]
pub struct ExportMesh<'a> {
    /// Vertex positions, metres.
    pub vertices: &'a [[f32; 3]],
    /// Triangles (indices into `vertices`).
    pub triangles: &'a [[u32; 3]],
    /// Index of the first seam triangle (`triangles.len()` for none).
    pub first_seam: usize,
    /// Index of the first synthetic triangle, added by hole closing
    /// (`usize::MAX` or `triangles.len()` for none); the seams end there.
    /// PLY marks them by its `synthetic` face property, OBJ by the group
    /// `synthetic`, DXF by the layer `SYNTHETIC`, GLB by the primitive's
    /// `extras` (`oramg_first_synthetic`); binary STL has no per-face
    /// field readers agree on, so there they are only the file's last
    /// triangles.
    pub first_synthetic: usize,
    /// Index of the first synthetic triangle that spans a gallery end (at
    /// least `first_synthetic`; `usize::MAX` or `triangles.len()` for
    /// none). PLY gives them `synthetic` 2, OBJ the group `gallery_end`,
    /// DXF the layer `GALLERY_END`, GLB the material `gallery_end`; binary
    /// STL nothing.
    pub first_gallery_end: usize,
    /// One colour per vertex, where wanted.
    pub vertex_colors: Option<&'a [[u8; 3]]>,
    /// The traverse station each triangle comes from (a joined traverse
    /// model, `oramg traverse`), where wanted: PLY's face property
    /// `station`, OBJ's groups `station_K` (`station_K_synthetic`,
    /// `station_K_gallery_end`), DXF's layers `STATION_K` (`…_SYNTHETIC`,
    /// `…_GALLERY_END`); STL and GLB have none.
    pub station: Option<&'a [u32]>,
}

impl<'a> ExportMesh<'a> {
    /// A mesher's output: coarse triangles, the seams from `first_seam`
    /// on, nothing synthetic.
    pub fn scanned(
        vertices: &'a [[f32; 3]],
        triangles: &'a [[u32; 3]],
        first_seam: usize,
        vertex_colors: Option<&'a [[u8; 3]]>,
    ) -> Self {
        ExportMesh {
            vertices,
            triangles,
            first_seam,
            first_synthetic: usize::MAX,
            first_gallery_end: usize::MAX,
            vertex_colors,
            station: None,
        }
    }

    /// Checks what every writer relies on: indices within the vertices,
    /// one colour per vertex.
    pub fn check(&self) -> Result<(), ExportError> {
        let n = self.vertices.len();
        if let Some(c) = self.vertex_colors {
            if c.len() != n {
                return Err(ExportError::Invalid(format!(
                    "{} vertex colours for {n} vertices",
                    c.len()
                )));
            }
        }
        if let Some(s) = self.station {
            if s.len() != self.triangles.len() {
                return Err(ExportError::Invalid(format!(
                    "{} station numbers for {} triangles",
                    s.len(),
                    self.triangles.len()
                )));
            }
        }
        if let Some((k, &i)) = self
            .triangles
            .iter()
            .enumerate()
            .find_map(|(k, t)| t.iter().find(|&&i| i as usize >= n).map(|i| (k, i)))
        {
            return Err(ExportError::Invalid(format!(
                "triangle {k} refers to vertex {i}, but the mesh has {n} vertices"
            )));
        }
        Ok(())
    }

    /// Whether triangle `k` is a seam triangle.
    pub fn is_seam(&self, k: usize) -> bool {
        k >= self.first_seam && !self.is_synthetic(k)
    }

    /// Whether triangle `k` was added by hole closing.
    pub fn is_synthetic(&self, k: usize) -> bool {
        k >= self.first_synthetic
    }

    /// Whether triangle `k` spans a gallery end (added by hole closing
    /// across a drift running on beyond the scan).
    pub fn is_gallery_end(&self, k: usize) -> bool {
        k >= self.first_gallery_end.max(self.first_synthetic)
    }

    /// The name of triangle `k`'s group (OBJ; DXF upper-cases it): its
    /// kind (`coarse`, `seam`, `synthetic`, `gallery_end`), or with
    /// stations `station_K` and the kind after it where it is added.
    pub fn group_name(&self, k: usize) -> String {
        let kind = if self.is_gallery_end(k) {
            GROUP_GALLERY_END
        } else if self.is_synthetic(k) {
            "synthetic"
        } else if self.is_seam(k) {
            "seam"
        } else {
            "coarse"
        };
        match self.station.and_then(|s| s.get(k)) {
            Some(n) if kind == "coarse" || kind == "seam" => format!("station_{n}"),
            Some(n) => format!("station_{n}_{kind}"),
            None => kind.to_string(),
        }
    }

    /// Number of synthetic triangles.
    pub fn synthetic_count(&self) -> usize {
        self.triangles.len().saturating_sub(self.first_synthetic)
    }

    fn corners(&self, t: &[u32; 3]) -> [[f32; 3]; 3] {
        t.map(|i| self.vertices[i as usize])
    }
}

/// Writes `mesh` in `format` (PLY: binary little-endian with the seam
/// flags and, where given, `red green blue` per vertex).
pub fn write_mesh<W: Write>(
    out: W,
    format: MeshFormat,
    mesh: &ExportMesh<'_>,
) -> Result<(), ExportError> {
    mesh.check()?;
    match format {
        MeshFormat::Ply if mesh.synthetic_count() > 0 || mesh.station.is_some() => {
            let seam: Vec<bool> = (0..mesh.triangles.len()).map(|k| mesh.is_seam(k)).collect();
            let synthetic: Vec<bool> = (0..mesh.triangles.len())
                .map(|k| mesh.is_synthetic(k))
                .collect();
            let gallery_end: Vec<bool> = (0..mesh.triangles.len())
                .map(|k| mesh.is_gallery_end(k))
                .collect();
            write_ply_flagged(
                out,
                PlyFormat::BinaryLittleEndian,
                mesh.vertices,
                mesh.triangles,
                &FaceFlags {
                    seam: &seam,
                    synthetic: &synthetic,
                    gallery_end: &gallery_end,
                    station: mesh.station,
                },
                &VertexExtras {
                    colors: mesh.vertex_colors,
                    ..VertexExtras::default()
                },
            )?
        }
        MeshFormat::Ply => write_ply(
            out,
            PlyFormat::BinaryLittleEndian,
            mesh.vertices,
            mesh.triangles,
            mesh.first_seam,
            &VertexExtras {
                colors: mesh.vertex_colors,
                ..VertexExtras::default()
            },
        )?,
        MeshFormat::Stl => write_stl(out, mesh)?,
        MeshFormat::Obj => write_obj(out, mesh)?,
        MeshFormat::Dxf => write_dxf(out, mesh)?,
        MeshFormat::Glb => write_glb(out, mesh)?,
    }
    Ok(())
}

/// The unit normal of a triangle (zero for a degenerate one), in `f64`
/// and then rounded, so every writer gives the same normal.
fn unit_normal(c: [[f32; 3]; 3]) -> [f32; 3] {
    let [a, b, d] = c.map(|p| p.map(f64::from));
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let v = [d[0] - a[0], d[1] - a[1], d[2] - a[2]];
    let n = [
        u[1] * v[2] - u[2] * v[1],
        u[2] * v[0] - u[0] * v[2],
        u[0] * v[1] - u[1] * v[0],
    ];
    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    if len > 0.0 {
        n.map(|x| (x / len) as f32)
    } else {
        [0.0; 3]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_by_extension() {
        for (name, f) in [
            ("a.ply", MeshFormat::Ply),
            ("dir.x/b.STL", MeshFormat::Stl),
            ("c.Obj", MeshFormat::Obj),
            ("d.dxf", MeshFormat::Dxf),
            ("e.glb", MeshFormat::Glb),
        ] {
            assert_eq!(MeshFormat::from_path(Path::new(name)).unwrap(), f, "{name}");
        }
        for bad in ["mesh", "mesh.gltf", "mesh.ply.gz", ".ply/x", "x."] {
            let e = MeshFormat::from_path(Path::new(bad)).unwrap_err();
            let text = e.to_string();
            assert!(text.contains(SUPPORTED_EXTENSIONS), "{text}");
            assert!(text.contains(bad), "{text}");
        }
    }

    #[test]
    fn bad_meshes_are_refused_by_every_writer() {
        let v = [[0.0f32; 3]; 3];
        let colors = [[1u8; 3]; 2];
        for format in [
            MeshFormat::Ply,
            MeshFormat::Stl,
            MeshFormat::Obj,
            MeshFormat::Dxf,
            MeshFormat::Glb,
        ] {
            let mesh = ExportMesh {
                vertices: &v,
                triangles: &[[0, 1, 3]],
                first_seam: 1,
                first_synthetic: usize::MAX,
                first_gallery_end: usize::MAX,
                vertex_colors: None,
                station: None,
            };
            let mut out = Vec::new();
            assert!(matches!(
                write_mesh(&mut out, format, &mesh),
                Err(ExportError::Invalid(_))
            ));
            let mesh = ExportMesh {
                triangles: &[[0, 1, 2]],
                vertex_colors: Some(&colors),
                station: None,
                ..mesh
            };
            assert!(matches!(
                write_mesh(&mut out, format, &mesh),
                Err(ExportError::Invalid(_))
            ));
        }
    }

    #[test]
    fn normals_are_unit_or_zero() {
        let n = unit_normal([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 3.0, 0.0]]);
        assert_eq!(n, [0.0, 0.0, 1.0]);
        assert_eq!(unit_normal([[1.0; 3]; 3]), [0.0; 3]);
    }
}
