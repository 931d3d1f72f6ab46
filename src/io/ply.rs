//! PLY (Stanford polygon file) writing and reading for triangle meshes.
//!
//! Written files have `float x y z` vertices and faces as
//! `list uchar uint vertex_indices` plus `uchar seam` (1 for a fine-mesh
//! seam triangle, 0 for a coarse one; a watertight model adds `uchar
//! synthetic`, 1 for a triangle added when closing holes), binary little-endian by default or
//! ASCII; MeshLab, CloudCompare and Blender open both. The reader accepts
//! ASCII and binary files of either endianness with any extra scalar
//! properties and other elements, as long as faces are triangles.

use std::io::{self, BufRead, Seek, SeekFrom, Write};

/// PLY body encoding.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlyFormat {
    /// `binary_little_endian 1.0` (compact, fast).
    BinaryLittleEndian,
    /// `ascii 1.0` (readable).
    Ascii,
}

/// Optional per-vertex properties written after `x y z`.
#[derive(Clone, Copy, Debug, Default)]
pub struct VertexExtras<'a> {
    /// `ushort reflectivity`, one per vertex.
    pub reflectivity: Option<&'a [u16]>,
    /// `uchar donut`, `ushort column`, `uchar beam`, one triple per vertex.
    pub ids: Option<&'a [(u8, u16, u8)]>,
    /// `uchar red`, `uchar green`, `uchar blue`, one colour per vertex
    /// (what viewers show as vertex colours).
    pub colors: Option<&'a [[u8; 3]]>,
}

/// The second return of a dual-return recording, written beside the mesh
/// of the first: `uint second_range_mm` per vertex (0: none) and the
/// second-return points as an element `second_return` of `float x y z`.
#[derive(Clone, Copy, Debug)]
pub struct SecondReturnPly<'a> {
    /// The second return's range at each vertex's pixel, mm.
    pub range_mm: &'a [u32],
    /// The second-return points.
    pub points: &'a [[f32; 3]],
}

/// Writes a triangle mesh as PLY; triangles from index `first_seam` on are
/// flagged as seam triangles (pass `triangles.len()` for none).
pub fn write_ply<W: Write>(
    out: W,
    format: PlyFormat,
    vertices: &[[f32; 3]],
    triangles: &[[u32; 3]],
    first_seam: usize,
    extras: &VertexExtras<'_>,
) -> io::Result<()> {
    write_ply_with_second_return(out, format, vertices, triangles, first_seam, extras, None)
}

/// [`write_ply`], with the second return of a dual-return recording where
/// given (`None` writes exactly what [`write_ply`] writes).
pub fn write_ply_with_second_return<W: Write>(
    out: W,
    format: PlyFormat,
    vertices: &[[f32; 3]],
    triangles: &[[u32; 3]],
    first_seam: usize,
    extras: &VertexExtras<'_>,
    second: Option<&SecondReturnPly<'_>>,
) -> io::Result<()> {
    write_ply_impl(
        out,
        format,
        vertices,
        triangles,
        &|k| k >= first_seam,
        None,
        extras,
        second,
        None,
    )
}

/// Per-face flags of a watertight model: `uchar seam` and `uchar synthetic`
/// (1 for a triangle added when closing holes, 2 for one of those that
/// spans a gallery end), one each per triangle.
#[derive(Clone, Copy, Debug)]
pub struct FaceFlags<'a> {
    /// Seam (fine-mesh) triangles.
    pub seam: &'a [bool],
    /// Triangles added when closing the mesh.
    pub synthetic: &'a [bool],
    /// Of those, the ones spanning a gallery end (a drift running on
    /// beyond the scan, closed across its rim).
    pub gallery_end: &'a [bool],
    /// Each triangle's traverse station, if any (a `uint station` face
    /// property after `synthetic`).
    pub station: Option<&'a [u32]>,
}

/// The `synthetic` face property's value of a triangle spanning a gallery
/// end (1: any other added triangle, 0: measured).
pub const SYNTHETIC_GALLERY_END: u8 = 2;

/// Writes a triangle mesh as PLY with per-face `seam` and `synthetic`
/// flags (after `uchar seam`, a `uchar synthetic` face property).
pub fn write_ply_flagged<W: Write>(
    out: W,
    format: PlyFormat,
    vertices: &[[f32; 3]],
    triangles: &[[u32; 3]],
    faces: &FaceFlags<'_>,
    extras: &VertexExtras<'_>,
) -> io::Result<()> {
    if faces.seam.len() != triangles.len()
        || faces.synthetic.len() != triangles.len()
        || faces.gallery_end.len() != triangles.len()
        || faces.station.is_some_and(|s| s.len() != triangles.len())
    {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            "face flags must have one entry per triangle",
        ));
    }
    let codes: Vec<u8> = faces
        .synthetic
        .iter()
        .zip(faces.gallery_end)
        .map(|(&s, &e)| {
            if e {
                SYNTHETIC_GALLERY_END
            } else {
                u8::from(s)
            }
        })
        .collect();
    write_ply_impl(
        out,
        format,
        vertices,
        triangles,
        &|k| faces.seam[k],
        Some(&codes),
        extras,
        None,
        faces.station,
    )
}

#[allow(clippy::too_many_arguments)]
fn write_ply_impl<W: Write>(
    mut out: W,
    format: PlyFormat,
    vertices: &[[f32; 3]],
    triangles: &[[u32; 3]],
    is_seam: &dyn Fn(usize) -> bool,
    synthetic: Option<&[u8]>,
    extras: &VertexExtras<'_>,
    second: Option<&SecondReturnPly<'_>>,
    station: Option<&[u32]>,
) -> io::Result<()> {
    let n = vertices.len();
    if extras.reflectivity.is_some_and(|r| r.len() != n)
        || extras.ids.is_some_and(|i| i.len() != n)
        || extras.colors.is_some_and(|c| c.len() != n)
        || second.is_some_and(|s| s.range_mm.len() != n)
    {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            "vertex extras must have one entry per vertex",
        ));
    }
    let mut props = String::new();
    if extras.reflectivity.is_some() {
        props.push_str("property ushort reflectivity\n");
    }
    if extras.ids.is_some() {
        props.push_str("property uchar donut\nproperty ushort column\nproperty uchar beam\n");
    }
    if extras.colors.is_some() {
        props.push_str("property uchar red\nproperty uchar green\nproperty uchar blue\n");
    }
    if second.is_some() {
        props.push_str("property uint second_range_mm\n");
    }
    let second_element = match second {
        Some(s) => format!(
            "element second_return {}\nproperty float x\nproperty float y\nproperty float z\n",
            s.points.len()
        ),
        None => String::new(),
    };
    let mut synthetic_property = if synthetic.is_some() {
        "property uchar synthetic\n".to_string()
    } else {
        String::new()
    };
    if station.is_some() {
        synthetic_property.push_str("property uint station\n");
    }
    let name = match format {
        PlyFormat::BinaryLittleEndian => "binary_little_endian",
        PlyFormat::Ascii => "ascii",
    };
    write!(
        out,
        "ply\nformat {name} 1.0\ncomment generated by oramg {}\nelement vertex {}\n\
         property float x\nproperty float y\nproperty float z\n{props}element face {}\n\
         property list uchar uint vertex_indices\nproperty uchar seam\n{synthetic_property}{second_element}end_header\n",
        env!("CARGO_PKG_VERSION"),
        vertices.len(),
        triangles.len()
    )?;
    match format {
        PlyFormat::BinaryLittleEndian => {
            let mut buf = Vec::with_capacity(vertices.len() * 18);
            for (k, v) in vertices.iter().enumerate() {
                for c in v {
                    buf.extend_from_slice(&c.to_le_bytes());
                }
                if let Some(r) = extras.reflectivity {
                    buf.extend_from_slice(&r[k].to_le_bytes());
                }
                if let Some(ids) = extras.ids {
                    let (d, c, b) = ids[k];
                    buf.push(d);
                    buf.extend_from_slice(&c.to_le_bytes());
                    buf.push(b);
                }
                if let Some(colors) = extras.colors {
                    buf.extend_from_slice(&colors[k]);
                }
                if let Some(s) = second {
                    buf.extend_from_slice(&s.range_mm[k].to_le_bytes());
                }
            }
            out.write_all(&buf)?;
            buf.clear();
            buf.reserve(triangles.len() * 14);
            for (k, t) in triangles.iter().enumerate() {
                buf.push(3);
                for i in t {
                    buf.extend_from_slice(&i.to_le_bytes());
                }
                buf.push(u8::from(is_seam(k)));
                if let Some(s) = synthetic {
                    buf.push(s[k]);
                }
                if let Some(s) = station {
                    buf.extend_from_slice(&s[k].to_le_bytes());
                }
            }
            out.write_all(&buf)?;
            if let Some(s) = second {
                buf.clear();
                for v in s.points {
                    for c in v {
                        buf.extend_from_slice(&c.to_le_bytes());
                    }
                }
                out.write_all(&buf)?;
            }
        }
        PlyFormat::Ascii => {
            for (k, v) in vertices.iter().enumerate() {
                write!(out, "{} {} {}", v[0], v[1], v[2])?;
                if let Some(r) = extras.reflectivity {
                    write!(out, " {}", r[k])?;
                }
                if let Some(ids) = extras.ids {
                    let (d, c, b) = ids[k];
                    write!(out, " {d} {c} {b}")?;
                }
                if let Some(colors) = extras.colors {
                    let [r, g, b] = colors[k];
                    write!(out, " {r} {g} {b}")?;
                }
                if let Some(s) = second {
                    write!(out, " {}", s.range_mm[k])?;
                }
                writeln!(out)?;
            }
            for (k, t) in triangles.iter().enumerate() {
                let seam = u8::from(is_seam(k));
                write!(out, "3 {} {} {} {seam}", t[0], t[1], t[2])?;
                if let Some(s) = synthetic {
                    write!(out, " {}", s[k])?;
                }
                if let Some(s) = station {
                    write!(out, " {}", s[k])?;
                }
                writeln!(out)?;
            }
            if let Some(s) = second {
                for v in s.points {
                    writeln!(out, "{} {} {}", v[0], v[1], v[2])?;
                }
            }
        }
    }
    out.flush()
}

/// Why a PLY file could not be read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlyError {
    /// Reading failed.
    #[error("reading PLY: {0}")]
    Io(io::Error),
    /// The header is malformed or uses something unsupported.
    #[error("PLY header: {0}")]
    Header(String),
    /// An element is declared twice (`vertex` or `face`).
    #[error("PLY header: element '{0}' is declared twice")]
    DuplicateElement(String),
    /// An element has no properties (its rows could not be read).
    #[error("PLY header: element '{0}' has no properties")]
    NoProperties(String),
    /// The header declares more elements than the file's bytes can hold.
    #[error(
        "PLY header: {count} '{element}' elements need at least {needed} bytes, \
         but the body has {available}"
    )]
    CountsExceedFile {
        /// The first element that does not fit.
        element: String,
        /// Its declared count.
        count: u64,
        /// Bytes the elements up to and including it need at least.
        needed: u128,
        /// Bytes after the header.
        available: u64,
    },
    /// The body ends before all declared elements were read.
    #[error("PLY body: the file ends before all elements were read")]
    Truncated,
    /// A vertex coordinate is NaN or infinite.
    #[error("PLY body: vertex {vertex} has a non-finite coordinate")]
    NonFiniteCoordinate {
        /// The vertex.
        vertex: usize,
    },
    /// The body holds a malformed value.
    #[error("PLY body: {0}")]
    Body(String),
}

impl From<io::Error> for PlyError {
    fn from(e: io::Error) -> Self {
        if e.kind() == io::ErrorKind::UnexpectedEof {
            PlyError::Truncated
        } else {
            PlyError::Io(e)
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &str) -> Option<Self> {
        Some(match name {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }
    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }
}

#[derive(Clone, Debug)]
enum Property {
    Scalar(String, Scalar),
    List(String, Scalar, Scalar),
}

#[derive(Clone, Debug)]
struct Element {
    name: String,
    count: u64,
    properties: Vec<Property>,
}

impl Element {
    /// The fewest body bytes one row can take: its scalars and list counts
    /// in binary (lists may be empty), one value and a line end in ASCII.
    fn min_row_bytes(&self, encoding: Encoding) -> u128 {
        match encoding {
            Encoding::Ascii => 2,
            Encoding::Little | Encoding::Big => self
                .properties
                .iter()
                .map(|p| match p {
                    Property::Scalar(_, ty) | Property::List(_, ty, _) => ty.size() as u128,
                })
                .sum(),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Encoding {
    Ascii,
    Little,
    Big,
}

/// A mesh read from PLY: positions and triangles.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlyMesh {
    /// Vertex positions.
    pub vertices: Vec<[f32; 3]>,
    /// Triangles.
    pub triangles: Vec<[u32; 3]>,
    /// Per triangle: whether it is a seam triangle, if the file says.
    pub seam: Option<Vec<bool>>,
    /// Per triangle: whether it was added when closing holes (the
    /// `synthetic` face property), if the file says.
    pub synthetic: Option<Vec<bool>>,
    /// Per triangle: whether it spans a gallery end (`synthetic` 2 in
    /// PLY; the OBJ group, DXF layer or GLB material `gallery_end`), where
    /// the file can say (wherever it says `synthetic`).
    pub gallery_end: Option<Vec<bool>>,
    /// The vertex element's other scalar properties (all but `x y z`), by
    /// name, one value per vertex: `reflectivity`, `donut`, `red`, …
    pub vertex_scalars: Vec<NamedValues>,
    /// The face element's scalar properties (`seam`, `synthetic`, …), one
    /// value per triangle.
    pub face_scalars: Vec<NamedValues>,
}

/// One scalar property of a PLY element, a value per row.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NamedValues {
    /// The property's name.
    pub name: String,
    /// Its value in each row.
    pub values: Vec<f64>,
}

impl PlyMesh {
    /// The values of vertex property `name`, if the file has it.
    pub fn vertex_scalar(&self, name: &str) -> Option<&[f64]> {
        self.vertex_scalars
            .iter()
            .find(|p| p.name == name)
            .map(|p| &p.values[..])
    }

    /// The values of face property `name`, if the file has it.
    pub fn face_scalar(&self, name: &str) -> Option<&[f64]> {
        self.face_scalars
            .iter()
            .find(|p| p.name == name)
            .map(|p| &p.values[..])
    }
}

struct Body<'a, R: BufRead> {
    input: &'a mut R,
    encoding: Encoding,
    tokens: std::vec::IntoIter<String>,
}

impl<R: BufRead> Body<'_, R> {
    fn token(&mut self) -> Result<String, PlyError> {
        loop {
            if let Some(t) = self.tokens.next() {
                return Ok(t);
            }
            let mut line = String::new();
            if self.input.read_line(&mut line)? == 0 {
                return Err(PlyError::Truncated);
            }
            self.tokens = line
                .split_whitespace()
                .map(str::to_owned)
                .collect::<Vec<_>>()
                .into_iter();
        }
    }

    fn value(&mut self, ty: Scalar) -> Result<f64, PlyError> {
        if self.encoding == Encoding::Ascii {
            let t = self.token()?;
            return t
                .parse::<f64>()
                .map_err(|_| PlyError::Body(format!("'{t}' is not a number")));
        }
        let mut b = [0u8; 8];
        let n = ty.size();
        self.input.read_exact(&mut b[..n])?;
        if self.encoding == Encoding::Big {
            b[..n].reverse();
        }
        Ok(match ty {
            Scalar::I8 => f64::from(b[0] as i8),
            Scalar::U8 => f64::from(b[0]),
            Scalar::I16 => f64::from(i16::from_le_bytes([b[0], b[1]])),
            Scalar::U16 => f64::from(u16::from_le_bytes([b[0], b[1]])),
            Scalar::I32 => f64::from(i32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Scalar::U32 => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Scalar::F32 => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Scalar::F64 => f64::from_le_bytes(b),
        })
    }
}

fn header_line<R: BufRead>(input: &mut R) -> Result<String, PlyError> {
    let mut line = String::new();
    // A header line longer than this is not a PLY header (and must not be
    // buffered whole).
    const MAX_HEADER_LINE: u64 = 4096;
    if io::Read::take(&mut *input, MAX_HEADER_LINE)
        .read_line(&mut line)
        .map_err(|e| match e.kind() {
            io::ErrorKind::InvalidData => PlyError::Header("the header is not text".into()),
            _ => PlyError::Io(e),
        })?
        == 0
    {
        return Err(PlyError::Header("missing end_header".into()));
    }
    if !line.ends_with('\n') && line.len() as u64 == MAX_HEADER_LINE {
        return Err(PlyError::Header(format!(
            "a header line is longer than {MAX_HEADER_LINE} bytes"
        )));
    }
    Ok(line.trim_end_matches(['\r', '\n']).to_owned())
}

/// The parsed header: encoding and elements, in file order.
fn read_header<R: BufRead>(input: &mut R) -> Result<(Encoding, Vec<Element>), PlyError> {
    if header_line(input)? != "ply" {
        return Err(PlyError::Header(
            "not a PLY file (first line is not 'ply')".into(),
        ));
    }
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        let line = header_line(input)?;
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            ["end_header"] => break,
            [] | ["comment", ..] | ["obj_info", ..] => {}
            ["format", f, _] => {
                encoding = Some(match *f {
                    "ascii" => Encoding::Ascii,
                    "binary_little_endian" => Encoding::Little,
                    "binary_big_endian" => Encoding::Big,
                    other => return Err(PlyError::Header(format!("unknown format '{other}'"))),
                })
            }
            ["element", name, count] => {
                // The mesh elements are read into one place each: a second
                // one would silently merge or replace the first.
                if matches!(*name, "vertex" | "face") && elements.iter().any(|e| e.name == *name) {
                    return Err(PlyError::DuplicateElement((*name).to_owned()));
                }
                elements.push(Element {
                    name: (*name).to_owned(),
                    count: count
                        .parse()
                        .map_err(|_| PlyError::Header(format!("bad element count '{count}'")))?,
                    properties: Vec::new(),
                })
            }
            ["property", "list", count_ty, item_ty, name] => {
                let (Some(c), Some(i)) = (Scalar::parse(count_ty), Scalar::parse(item_ty)) else {
                    return Err(PlyError::Header(format!("unknown type in '{line}'")));
                };
                elements
                    .last_mut()
                    .ok_or_else(|| PlyError::Header("property before any element".into()))?
                    .properties
                    .push(Property::List((*name).to_owned(), c, i));
            }
            ["property", ty, name] => {
                let ty = Scalar::parse(ty)
                    .ok_or_else(|| PlyError::Header(format!("unknown type in '{line}'")))?;
                elements
                    .last_mut()
                    .ok_or_else(|| PlyError::Header("property before any element".into()))?
                    .properties
                    .push(Property::Scalar((*name).to_owned(), ty));
            }
            _ => {
                return Err(PlyError::Header(format!(
                    "cannot parse header line '{line}'"
                )))
            }
        }
    }
    let encoding = encoding.ok_or_else(|| PlyError::Header("missing format line".into()))?;
    if let Some(e) = elements
        .iter()
        .find(|e| e.properties.is_empty() && e.count > 0)
    {
        return Err(PlyError::NoProperties(e.name.clone()));
    }
    if let Some(vertex) = elements.iter().find(|e| e.name == "vertex") {
        for axis in ["x", "y", "z"] {
            if !vertex
                .properties
                .iter()
                .any(|p| matches!(p, Property::Scalar(n, _) if n == axis))
            {
                return Err(PlyError::Header("vertex element lacks x, y or z".into()));
            }
        }
    }
    if let Some(face) = elements.iter().find(|e| e.name == "face") {
        // Exactly one index list: a face row is one triangle, and its seam
        // flag (if any) belongs to that triangle.
        let lists = face
            .properties
            .iter()
            .filter(|p| {
                matches!(p, Property::List(n, ..) if n == "vertex_indices" || n == "vertex_index")
            })
            .count();
        if lists != 1 {
            return Err(PlyError::Header(format!(
                "face element has {lists} vertex_indices lists, not 1"
            )));
        }
    }
    Ok((encoding, elements))
}

/// Checks that the declared elements fit in `available` body bytes, so
/// nothing is allocated for rows the file cannot hold.
fn check_counts(encoding: Encoding, elements: &[Element], available: u64) -> Result<(), PlyError> {
    let mut needed: u128 = 0;
    for e in elements {
        needed =
            needed.saturating_add(u128::from(e.count).saturating_mul(e.min_row_bytes(encoding)));
        if needed > u128::from(available) {
            return Err(PlyError::CountsExceedFile {
                element: e.name.clone(),
                count: e.count,
                needed,
                available,
            });
        }
    }
    Ok(())
}

/// Reads a triangle mesh from PLY. The element counts are checked against
/// the file's size before anything is allocated for them (hence `Seek`:
/// the size is where the end is); see [`read_ply_bytes`] for a buffer.
pub fn read_ply<R: BufRead + Seek>(mut input: R) -> Result<PlyMesh, PlyError> {
    let (encoding, elements) = read_header(&mut input)?;
    let body_start = input.stream_position()?;
    let end = input.seek(SeekFrom::End(0))?;
    input.seek(SeekFrom::Start(body_start))?;
    check_counts(encoding, &elements, end.saturating_sub(body_start))?;
    let mut body = Body {
        input: &mut input,
        encoding,
        tokens: Vec::new().into_iter(),
    };
    let mut mesh = PlyMesh::default();
    for element in &elements {
        // Fits in memory: the count is bounded by the file's size.
        let count = usize::try_from(element.count)
            .map_err(|_| PlyError::Header(format!("too many '{}' elements", element.name)))?;
        let xyz: Vec<Option<usize>> = ["x", "y", "z"]
            .iter()
            .map(|axis| {
                element
                    .properties
                    .iter()
                    .position(|p| matches!(p, Property::Scalar(n, _) if n == axis))
            })
            .collect();
        // The header check made sure a vertex element has all three.
        let is_vertex = element.name == "vertex";
        let is_face = element.name == "face";
        let seam_property = element
            .properties
            .iter()
            .position(|p| matches!(p, Property::Scalar(n, _) if n == "seam"));
        if is_face && seam_property.is_some() {
            mesh.seam = Some(Vec::with_capacity(count));
        }
        let synthetic_property = element
            .properties
            .iter()
            .position(|p| matches!(p, Property::Scalar(n, _) if n == "synthetic"));
        if is_face && synthetic_property.is_some() {
            mesh.synthetic = Some(Vec::with_capacity(count));
            mesh.gallery_end = Some(Vec::with_capacity(count));
        }
        // Where each scalar property's values go: the list of this element's
        // kept scalars (every one but the coordinates), in property order.
        let mut kept: Vec<Option<usize>> = vec![None; element.properties.len()];
        let mut scalars: Vec<NamedValues> = Vec::new();
        if is_vertex || is_face {
            for (k, p) in element.properties.iter().enumerate() {
                if let Property::Scalar(name, _) = p {
                    if is_vertex && xyz.contains(&Some(k)) {
                        continue;
                    }
                    kept[k] = Some(scalars.len());
                    scalars.push(NamedValues {
                        name: name.clone(),
                        values: Vec::with_capacity(count),
                    });
                }
            }
        }
        if is_vertex {
            mesh.vertices.reserve_exact(count);
        }
        if is_face {
            mesh.triangles.reserve_exact(count);
        }
        for row in 0..count {
            let mut position = [0f32; 3];
            for (k, property) in element.properties.iter().enumerate() {
                match property {
                    Property::Scalar(_, ty) => {
                        let v = body.value(*ty)?;
                        if let Some(slot) = kept[k] {
                            scalars[slot].values.push(v);
                        }
                        if is_face && seam_property == Some(k) {
                            if let Some(flags) = mesh.seam.as_mut() {
                                flags.push(v != 0.0);
                            }
                        }
                        if is_face && synthetic_property == Some(k) {
                            if let Some(flags) = mesh.synthetic.as_mut() {
                                flags.push(v != 0.0);
                            }
                            if let Some(flags) = mesh.gallery_end.as_mut() {
                                flags.push(v == f64::from(SYNTHETIC_GALLERY_END));
                            }
                        }
                        if is_vertex {
                            if let Some(axis) = xyz.iter().position(|&p| p == Some(k)) {
                                // Finite in f64 but beyond f32 is not a
                                // coordinate either.
                                let c = v as f32;
                                if !c.is_finite() {
                                    return Err(PlyError::NonFiniteCoordinate { vertex: row });
                                }
                                position[axis] = c;
                            }
                        }
                    }
                    Property::List(name, count_ty, item_ty) => {
                        let n = body.value(*count_ty)?;
                        let wanted =
                            is_face && (name == "vertex_indices" || name == "vertex_index");
                        if wanted && n != 3.0 {
                            return Err(PlyError::Body(format!(
                                "face {row} has {n} vertices; only triangles are supported"
                            )));
                        }
                        if !(0.0..=1e9).contains(&n) || n.fract() != 0.0 {
                            return Err(PlyError::Body(format!("bad list length {n}")));
                        }
                        let mut tri = [0u32; 3];
                        for slot in 0..n as usize {
                            let v = body.value(*item_ty)?;
                            if !wanted {
                                continue; // other lists are read past, not kept
                            }
                            if !(0.0..=f64::from(u32::MAX)).contains(&v) || v.fract() != 0.0 {
                                return Err(PlyError::Body(format!(
                                    "face {row}: bad vertex index {v}"
                                )));
                            }
                            // `wanted` implies n == 3, so `slot` is in bounds.
                            if let Some(t) = tri.get_mut(slot) {
                                *t = v as u32;
                            }
                        }
                        if wanted {
                            mesh.triangles.push(tri);
                        }
                    }
                }
            }
            if is_vertex {
                mesh.vertices.push(position);
            }
        }
        if is_vertex {
            mesh.vertex_scalars = scalars;
        } else if is_face {
            mesh.face_scalars = scalars;
        }
    }
    // Elements may come in any order: the indices are checked once all
    // vertices are in, so no accepted mesh refers to a vertex it lacks.
    let n = mesh.vertices.len();
    if let Some((k, &i)) = mesh
        .triangles
        .iter()
        .enumerate()
        .find_map(|(k, t)| t.iter().find(|&&i| i as usize >= n).map(|i| (k, i)))
    {
        return Err(PlyError::Body(format!(
            "face {k} refers to vertex {i}, but the file has {n} vertices"
        )));
    }
    Ok(mesh)
}

/// [`read_ply`] on a file held in memory.
pub fn read_ply_bytes(bytes: &[u8]) -> Result<PlyMesh, PlyError> {
    read_ply(io::Cursor::new(bytes))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
        (
            vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.5, -2.25]],
            vec![[0, 1, 2], [2, 1, 0]],
        )
    }

    #[test]
    fn round_trips_both_formats() {
        let (v, t) = sample();
        for format in [PlyFormat::BinaryLittleEndian, PlyFormat::Ascii] {
            let mut bytes = Vec::new();
            write_ply(&mut bytes, format, &v, &t, 1, &VertexExtras::default()).unwrap();
            let mesh = read_ply_bytes(&bytes).unwrap();
            assert_eq!(mesh.vertices, v);
            assert_eq!(mesh.triangles, t);
            assert_eq!(mesh.seam, Some(vec![false, true]));
        }
        let mut bytes = Vec::new();
        write_ply(
            &mut bytes,
            PlyFormat::BinaryLittleEndian,
            &v,
            &t,
            2,
            &VertexExtras::default(),
        )
        .unwrap();
        let header_end = bytes
            .windows(11)
            .position(|w| w == b"end_header\n")
            .unwrap()
            + 11;
        assert_eq!(bytes.len() - header_end, 3 * 12 + 2 * 14);
    }

    #[test]
    fn synthetic_flags_round_trip() {
        let (v, t) = sample();
        for end in [false, true] {
            let faces = FaceFlags {
                seam: &[true, false],
                synthetic: &[false, true],
                gallery_end: &[false, end],
                station: None,
            };
            for format in [PlyFormat::BinaryLittleEndian, PlyFormat::Ascii] {
                let mut bytes = Vec::new();
                write_ply_flagged(&mut bytes, format, &v, &t, &faces, &VertexExtras::default())
                    .unwrap();
                let text = String::from_utf8_lossy(&bytes);
                assert!(text.contains("property uchar seam\nproperty uchar synthetic\nend_header"));
                if format == PlyFormat::Ascii {
                    // The second triangle's flags: not a seam, added (2
                    // across a gallery end).
                    let code = if end { "0 2\n" } else { "0 1\n" };
                    assert!(text.ends_with(code), "{text}");
                }
                let mesh = read_ply_bytes(&bytes).unwrap();
                assert_eq!(mesh.vertices, v);
                assert_eq!(mesh.triangles, t);
                assert_eq!(mesh.seam, Some(vec![true, false]));
                assert_eq!(mesh.synthetic, Some(vec![false, true]));
                assert_eq!(mesh.gallery_end, Some(vec![false, end]));
            }
        }
        let short = FaceFlags {
            seam: &[true],
            synthetic: &[false, true],
            gallery_end: &[false, false],
            station: None,
        };
        let mut bytes = Vec::new();
        assert!(write_ply_flagged(
            &mut bytes,
            PlyFormat::Ascii,
            &v,
            &t,
            &short,
            &VertexExtras::default()
        )
        .is_err());
        // Files without the property say nothing about it.
        let mut bytes = Vec::new();
        write_ply(
            &mut bytes,
            PlyFormat::Ascii,
            &v,
            &t,
            1,
            &VertexExtras::default(),
        )
        .unwrap();
        assert_eq!(read_ply_bytes(&bytes).unwrap().synthetic, None);
    }

    #[test]
    fn writes_vertex_extras_that_read_back_around() {
        let (v, t) = sample();
        let refl = [10u16, 20, 30];
        let ids = [(0u8, 5u16, 1u8), (1, 1023, 15), (5, 0, 63)];
        let extras = VertexExtras {
            reflectivity: Some(&refl),
            ids: Some(&ids),
            colors: None,
        };
        for format in [PlyFormat::BinaryLittleEndian, PlyFormat::Ascii] {
            let mut bytes = Vec::new();
            write_ply(&mut bytes, format, &v, &t, 2, &extras).unwrap();
            let text = String::from_utf8_lossy(&bytes);
            assert!(text.contains("property ushort reflectivity\nproperty uchar donut"));
            let mesh = read_ply_bytes(&bytes).unwrap();
            assert_eq!(mesh.vertices, v);
            assert_eq!(mesh.triangles, t);
        }
        let mut bytes = Vec::new();
        let short = VertexExtras {
            reflectivity: Some(&refl[..2]),
            ..VertexExtras::default()
        };
        assert!(write_ply(&mut bytes, PlyFormat::Ascii, &v, &t, 2, &short).is_err());
    }

    #[test]
    fn reads_foreign_layouts() {
        let text =
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty double z\nproperty uchar red\n\
                    property double x\nproperty double y\nelement face 1\n\
                    property list uchar int vertex_index\nend_header\n\
                    3 255 1 2\n0 0 0 0\n1 0 5 5\n3 0 2 1\n";
        let mesh = read_ply_bytes(text.as_bytes()).unwrap();
        assert_eq!(mesh.vertices[0], [1.0, 2.0, 3.0]);
        assert_eq!(mesh.vertices[2], [5.0, 5.0, 1.0]);
        assert_eq!(mesh.triangles, vec![[0, 2, 1]]);
        assert_eq!(mesh.seam, None);
    }

    #[test]
    fn rejects_bad_files() {
        assert!(matches!(
            read_ply_bytes(
                b"obj
"
            ),
            Err(PlyError::Header(_))
        ));
        let quad = "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n\
                    property float z\nelement face 1\nproperty list uchar int vertex_indices\n\
                    end_header\n4 0 1 2 3\n";
        assert!(matches!(
            read_ply_bytes(quad.as_bytes()),
            Err(PlyError::Body(_))
        ));
        let (v, t) = sample();
        let mut bytes = Vec::new();
        write_ply(
            &mut bytes,
            PlyFormat::BinaryLittleEndian,
            &v,
            &t,
            2,
            &VertexExtras::default(),
        )
        .unwrap();
        bytes.truncate(bytes.len() - 5);
        // Still room for the smallest rows (empty lists): read, then short.
        assert!(matches!(read_ply_bytes(&bytes), Err(PlyError::Truncated)));
        // Counts that fit the size, values that do not parse to the end.
        let short = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n\
                     property float z\nend_header\n0 0 0 1 1\n";
        assert!(matches!(
            read_ply_bytes(short.as_bytes()),
            Err(PlyError::Truncated)
        ));
        let no_format = "ply\nelement vertex 0\nend_header\n";
        assert!(matches!(
            read_ply_bytes(no_format.as_bytes()),
            Err(PlyError::Header(_))
        ));
    }

    const XYZ: &str = "property float x\nproperty float y\nproperty float z\n";

    #[test]
    fn headers_lying_about_their_counts_are_refused_before_allocating() {
        // Binary: 99999999999999 faces of at least 1 + 1 bytes each.
        let mut bytes = format!(
            "ply\nformat binary_little_endian 1.0\nelement vertex 1\n{XYZ}element face 99999999999999\n\
             property list uchar uint vertex_indices\nproperty uchar seam\nend_header\n"
        )
        .into_bytes();
        bytes.extend_from_slice(&[0u8; 12]);
        match read_ply_bytes(&bytes) {
            Err(PlyError::CountsExceedFile {
                element,
                count,
                needed,
                available,
            }) => {
                assert_eq!(element, "face");
                assert_eq!(count, 99_999_999_999_999);
                assert_eq!(needed, 12 + 2 * 99_999_999_999_999);
                assert_eq!(available, 12);
            }
            other => panic!("{other:?}"),
        }
        // A count beyond u64 is a header error, not a wrap-around.
        let text = format!(
            "ply\nformat ascii 1.0\nelement vertex 99999999999999999999999\n{XYZ}end_header\n"
        );
        assert!(matches!(
            read_ply_bytes(text.as_bytes()),
            Err(PlyError::Header(_))
        ));
        // ASCII: at least two bytes per row ("0\n"): 3 rows fit 6 bytes, 4 do not.
        for (rows, fits) in [(3, true), (4, false)] {
            let text = format!(
                "ply\nformat ascii 1.0\nelement vertex 0\n{XYZ}element note {rows}\nproperty uchar n\n\
                 end_header\n1\n2\n3\n"
            );
            let got = read_ply_bytes(text.as_bytes());
            if fits {
                assert_eq!(got.unwrap().vertices.len(), 0);
            } else {
                assert!(
                    matches!(got, Err(PlyError::CountsExceedFile { .. })),
                    "{got:?}"
                );
            }
        }
        // Through a file as the CLI reads it.
        let dir = std::env::temp_dir().join(format!("oramg-ply-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("lying.ply");
        std::fs::write(&path, &bytes).unwrap();
        let file = io::BufReader::new(std::fs::File::open(&path).unwrap());
        assert!(matches!(
            read_ply(file),
            Err(PlyError::CountsExceedFile { .. })
        ));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn malformed_structures_are_typed_errors() {
        let two_faces = format!(
            "ply\nformat ascii 1.0\nelement vertex 3\n{XYZ}element face 1\n\
             property list uchar int vertex_indices\nelement face 1\n\
             property list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 2 1\n"
        );
        assert!(matches!(
            read_ply_bytes(two_faces.as_bytes()),
            Err(PlyError::DuplicateElement(e)) if e == "face"
        ));
        let empty = format!(
            "ply\nformat binary_little_endian 1.0\nelement vertex 1\n{XYZ}element blob 1000000\nend_header\n"
        );
        assert!(matches!(
            read_ply_bytes(empty.as_bytes()),
            Err(PlyError::NoProperties(e)) if e == "blob"
        ));
        for bad in ["nan", "inf", "-inf", "1e39"] {
            let text = format!(
                "ply\nformat ascii 1.0\nelement vertex 2\n{XYZ}end_header\n0 0 0\n1 {bad} 0\n"
            );
            assert!(
                matches!(
                    read_ply_bytes(text.as_bytes()),
                    Err(PlyError::NonFiniteCoordinate { vertex: 1 })
                ),
                "{bad}"
            );
        }
        let (mut v, t) = sample();
        v[2][1] = f32::NAN;
        let mut bytes = Vec::new();
        write_ply(
            &mut bytes,
            PlyFormat::BinaryLittleEndian,
            &v,
            &t,
            2,
            &VertexExtras::default(),
        )
        .unwrap();
        assert!(matches!(
            read_ply_bytes(&bytes),
            Err(PlyError::NonFiniteCoordinate { vertex: 2 })
        ));
        let long = format!("ply\ncomment {}\n", "x".repeat(10_000));
        assert!(matches!(
            read_ply_bytes(long.as_bytes()),
            Err(PlyError::Header(_))
        ));
    }

    #[test]
    fn big_endian_files_read() {
        let mut bytes =
            format!("ply\nformat binary_big_endian 1.0\nelement vertex 1\n{XYZ}end_header\n")
                .into_bytes();
        for c in [1.5f32, -2.0, 0.25] {
            bytes.extend_from_slice(&c.to_be_bytes());
        }
        assert_eq!(
            read_ply_bytes(&bytes).unwrap().vertices,
            vec![[1.5, -2.0, 0.25]]
        );
    }
}
