//! Mesh output shared by `demo`, `sphere` and `mesh`: the format chosen by
//! the extension of `-o` (checked before any work), `--color` turned into
//! vertex colours, and the non-PLY writers.

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use anyhow::{bail, Context};
use clap::ValueEnum;
use oramg::color;
use oramg::io::export::{write_mesh, ExportMesh, MeshFormat};

/// `--color` of the mesh-writing commands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ExportColor {
    /// The donut (motor position) of each vertex.
    Donut,
    /// Vertices of fine-mesh seam triangles against the rest.
    Seam,
    /// The sensor's reflectivity (ramped up to its 99th percentile).
    Reflectivity,
}

/// The format of `output`, refusing the options it cannot hold: `ply_only`
/// names the PLY-only options given (`--ascii`, `--vertex-ids`, …).
pub fn output_format(
    output: &Path,
    color: Option<ExportColor>,
    ply_only: &[(&str, bool)],
) -> anyhow::Result<MeshFormat> {
    let format = MeshFormat::from_path(output)?;
    if format != MeshFormat::Ply {
        if let Some((flag, _)) = ply_only.iter().find(|(_, given)| *given) {
            bail!(
                "{flag} is written to PLY only, but {} is {}",
                output.display(),
                format.name()
            );
        }
    }
    if color.is_some() && !format.has_vertex_colors() {
        bail!(
            "--color needs a format with vertex colours (.ply, .obj, .glb); {} is {}",
            output.display(),
            format.name()
        );
    }
    Ok(format)
}

/// What a command knows per vertex, for `--color`.
#[derive(Clone, Copy, Debug, Default)]
pub struct ColorSources<'a> {
    /// The donut of every vertex.
    pub donut: Option<&'a [u8]>,
    /// The reflectivity of every vertex.
    pub reflectivity: Option<&'a [u16]>,
}

/// The vertex colours of `choice`.
pub fn vertex_colors(
    choice: ExportColor,
    vertices: usize,
    triangles: &[[u32; 3]],
    first_seam: usize,
    sources: ColorSources<'_>,
    command: &str,
) -> anyhow::Result<Vec<[u8; 3]>> {
    Ok(match choice {
        ExportColor::Donut => match sources.donut {
            Some(d) => color::donut_vertex_colors(d),
            None => bail!("--color donut: {command} knows no donut per vertex"),
        },
        ExportColor::Seam => color::flag_vertex_colors(vertices, triangles, |k| k >= first_seam),
        ExportColor::Reflectivity => match sources.reflectivity {
            Some(r) => {
                let values: Vec<f64> = r.iter().map(|&x| f64::from(x)).collect();
                color::scalar_vertex_colors(&values, color::ramp_top(&values))
            }
            None => bail!("--color reflectivity: {command} has no reflectivity (a synthetic sphere returns none)"),
        },
    })
}

/// Writes `mesh` to `output` in `format` (not PLY: the commands write PLY
/// themselves, with their PLY-only extras).
pub fn write_other(output: &Path, format: MeshFormat, mesh: &ExportMesh<'_>) -> anyhow::Result<()> {
    let file =
        File::create(output).with_context(|| format!("cannot create {}", output.display()))?;
    write_mesh(BufWriter::new(file), format, mesh)
        .with_context(|| format!("writing {}", output.display()))
}
