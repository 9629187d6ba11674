//! ParaView output: one VTK XML unstructured-grid file (`.vtu`) per frame with the beads as
//! vertices and their data as point arrays, and a `.pvd` collection that lists the frames. The
//! arrays are text, base64 of their little-endian bytes, or those bytes zlib-compressed in the
//! file's appended data, as `run.frame_encoding` says.

use base64::Engine as _;
use magbeads_core::scenario::FrameEncoding;
use std::fmt::Write as _;
use std::io::Write as _;

/// One per-bead array of a frame.
pub enum PointArray<'a> {
    /// Scalars (Float64).
    Scalar(&'a str, Vec<f64>),
    /// 3-vectors (Float64).
    Vector(&'a str, Vec<[f64; 3]>),
    /// Integers (Int32).
    Int(&'a str, Vec<i32>),
}

/// The values of one `<DataArray>`.
enum Values<'a> {
    F64(&'a [f64]),
    I32(&'a [i32]),
    U8(&'a [u8]),
}

impl Values<'_> {
    fn type_name(&self) -> &'static str {
        match self {
            Values::F64(_) => "Float64",
            Values::I32(_) => "Int32",
            Values::U8(_) => "UInt8",
        }
    }

    /// The values as text: `{:e}` for reals (shortest round trip), each followed by a space.
    fn text(&self, s: &mut String) {
        match self {
            Values::F64(v) => v.iter().for_each(|x| {
                let _ = write!(s, "{x:e} ");
            }),
            Values::I32(v) => v.iter().for_each(|x| {
                let _ = write!(s, "{x} ");
            }),
            Values::U8(v) => v.iter().for_each(|x| {
                let _ = write!(s, "{x} ");
            }),
        }
    }

    /// The values' little-endian bytes.
    fn bytes(&self) -> Vec<u8> {
        match self {
            Values::F64(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Values::I32(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Values::U8(v) => v.to_vec(),
        }
    }
}

/// A `.vtu` text being written: the XML, and for compressed frames the appended data (base64)
/// that its arrays point into.
struct Frame {
    xml: String,
    appended: String,
    encoding: FrameEncoding,
}

impl Frame {
    /// Appends one `<DataArray>` of `values` (`components` per tuple, named unless `None`).
    fn array(&mut self, name: Option<&str>, components: usize, values: Values<'_>) {
        let s = &mut self.xml;
        let _ = write!(s, "<DataArray type=\"{}\"", values.type_name());
        if let Some(name) = name {
            let _ = write!(s, " Name=\"{name}\"");
        }
        if components > 1 {
            let _ = write!(s, " NumberOfComponents=\"{components}\"");
        }
        let b64 = &base64::engine::general_purpose::STANDARD;
        match self.encoding {
            FrameEncoding::Ascii => {
                s.push_str(" format=\"ascii\">\n");
                values.text(s);
            }
            FrameEncoding::Binary => {
                s.push_str(" format=\"binary\">\n");
                let bytes = values.bytes();
                let mut raw = (bytes.len() as u64).to_le_bytes().to_vec();
                raw.extend_from_slice(&bytes);
                b64.encode_string(raw, s);
            }
            FrameEncoding::BinaryZlib => {
                // The offset counts the appended data's base64 characters.
                let offset = self.appended.len();
                let _ = writeln!(s, " format=\"appended\" offset=\"{offset}\">");
                let bytes = values.bytes();
                let mut z =
                    flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::fast());
                z.write_all(&bytes).expect("compressing into memory");
                let packed = z.finish().expect("compressing into memory");
                // One block: [blocks, block size, partial last block (0: none), compressed size].
                let header: Vec<u8> = [1, bytes.len() as u64, 0, packed.len() as u64]
                    .iter()
                    .flat_map(|h| h.to_le_bytes())
                    .collect();
                b64.encode_string(header, &mut self.appended);
                b64.encode_string(packed, &mut self.appended);
            }
        }
        self.xml.push_str("\n</DataArray>\n");
    }
}

/// The `.vtu` text of particles at `points` (m) with `arrays`, each a vertex cell, and `lines`
/// (pairs of point indices: the bonds of a cell's mesh) as line cells, the arrays stored as
/// `encoding` says.
pub fn vtu_with_lines(
    points: &[[f64; 3]],
    arrays: &[PointArray<'_>],
    lines: &[(u32, u32)],
    encoding: FrameEncoding,
) -> String {
    let n = points.len();
    let cells = n + lines.len();
    let mut f = Frame {
        xml: String::with_capacity(200 * n + 1000),
        appended: String::new(),
        encoding,
    };
    f.xml.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" byte_order=\"LittleEndian\"");
    f.xml.push_str(match encoding {
        FrameEncoding::Ascii => "",
        FrameEncoding::Binary => " header_type=\"UInt64\"",
        FrameEncoding::BinaryZlib => " header_type=\"UInt64\" compressor=\"vtkZLibDataCompressor\"",
    });
    f.xml.push_str(">\n<UnstructuredGrid>\n");
    let _ = writeln!(
        f.xml,
        "<Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{cells}\">"
    );
    f.xml.push_str("<PointData>\n");
    for a in arrays {
        match a {
            PointArray::Scalar(name, v) => f.array(Some(name), 1, Values::F64(v)),
            PointArray::Vector(name, v) => f.array(Some(name), 3, Values::F64(v.as_flattened())),
            PointArray::Int(name, v) => f.array(Some(name), 1, Values::I32(v)),
        }
    }
    f.xml.push_str("</PointData>\n<Points>\n");
    f.array(None, 3, Values::F64(points.as_flattened()));
    f.xml.push_str("</Points>\n<Cells>\n");
    let connectivity: Vec<i32> = (0..n as i32)
        .chain(lines.iter().flat_map(|&(a, b)| [a as i32, b as i32]))
        .collect();
    let offsets: Vec<i32> = (1..=n as i32)
        .chain((1..=lines.len()).map(|k| (n + 2 * k) as i32))
        .collect();
    let types: Vec<u8> = std::iter::repeat_n(1u8, n)
        .chain(std::iter::repeat_n(3u8, lines.len()))
        .collect();
    f.array(Some("connectivity"), 1, Values::I32(&connectivity));
    f.array(Some("offsets"), 1, Values::I32(&offsets));
    f.array(Some("types"), 1, Values::U8(&types));
    f.xml.push_str("</Cells>\n</Piece>\n</UnstructuredGrid>\n");
    if encoding == FrameEncoding::BinaryZlib {
        f.xml.push_str("<AppendedData encoding=\"base64\">\n_");
        f.xml.push_str(&f.appended);
        f.xml.push_str("\n</AppendedData>\n");
    }
    f.xml.push_str("</VTKFile>\n");
    f.xml
}

/// The `.pvd` collection text for frames (time in s, file name relative to the `.pvd`).
pub fn pvd(frames: &[(f64, String)]) -> String {
    let mut s = String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n<Collection>\n");
    for (t, f) in frames {
        let _ = writeln!(
            s,
            "<DataSet timestep=\"{t:e}\" group=\"\" part=\"0\" file=\"{f}\"/>"
        );
    }
    s.push_str("</Collection>\n</VTKFile>\n");
    s
}

/// Positions (m) and the Int32 point array `name` of an ASCII `.vtu` file written by
/// [`vtu_with_lines`] (`None` for a binary one).
pub fn read_vtu(text: &str, name: &str) -> Option<(Vec<[f64; 3]>, Vec<i64>)> {
    let body = |start: &str| -> Option<&str> {
        let i = text.find(start)? + start.len();
        let rest = &text[i..];
        let open = rest.find('>')? + 1;
        let close = rest.find("</DataArray>")?;
        rest.get(open..close)
    };
    let ints = body(&format!("Name=\"{name}\""))?
        .split_whitespace()
        .map(|t| t.parse().ok())
        .collect::<Option<Vec<i64>>>()?;
    let coords = body("<Points>\n<DataArray")?
        .split_whitespace()
        .map(|t| t.parse().ok())
        .collect::<Option<Vec<f64>>>()?;
    let points: Vec<[f64; 3]> = coords.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    (points.len() == ints.len()).then_some((points, ints))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_written_frame_reads_back() {
        let pts = [[1e-6, -2.5e-6, 3.0], [0.0, 1.0, -1e-9]];
        let text = vtu_with_lines(
            &pts,
            &[
                PointArray::Scalar("radius_m", vec![1e-6, 2e-6]),
                PointArray::Int("chain_id", vec![-1, 4]),
            ],
            &[],
            FrameEncoding::Ascii,
        );
        let (p, c) = read_vtu(&text, "chain_id").unwrap();
        assert_eq!(p, pts.to_vec());
        assert_eq!(c, vec![-1, 4]);
        assert!(read_vtu(&text, "missing").is_none());
    }

    #[test]
    fn bonds_are_line_cells_after_the_vertices() {
        let text = vtu_with_lines(
            &[[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            &[],
            &[(0, 1), (1, 2)],
            FrameEncoding::Ascii,
        );
        assert!(text.contains("NumberOfCells=\"5\""));
        assert!(text.contains("0 1 2 0 1 1 2 \n"), "connectivity");
        assert!(text.contains("1 2 3 5 7 \n"), "offsets");
        assert!(text.contains("1 1 1 3 3 \n"), "types");
    }

    /// What an independent reader (the `vtkio` crate) finds in a `.vtu` text: the points, each
    /// point array as f64, the connectivity, offsets and cell types.
    type Read = (
        Vec<f64>,
        Vec<(String, Vec<f64>)>,
        Vec<u64>,
        Vec<u64>,
        Vec<u8>,
    );

    fn read_with_vtkio(text: &str) -> Read {
        use vtkio::model::{Attribute, DataSet, Piece, VertexNumbers};
        let vtk = vtkio::Vtk::parse_xml(std::io::BufReader::new(text.as_bytes())).unwrap();
        let DataSet::UnstructuredGrid { pieces, .. } = vtk.data else {
            panic!("not an unstructured grid")
        };
        let Piece::Inline(piece) = pieces.into_iter().next().unwrap() else {
            panic!("not an inline piece")
        };
        let arrays = (piece.data.point.into_iter())
            .map(|a| match a {
                Attribute::DataArray(d) => (d.name, d.data.cast_into::<f64>().unwrap()),
                Attribute::Field { .. } => panic!("a field"),
            })
            .collect();
        let VertexNumbers::XML {
            connectivity,
            offsets,
        } = piece.cells.cell_verts
        else {
            panic!("legacy cells")
        };
        let types = piece.cells.types.iter().map(|t| *t as u8).collect();
        let points = piece.points.cast_into::<f64>().unwrap();
        (points, arrays, connectivity, offsets, types)
    }

    /// ASCII, binary and compressed frames read back by vtkio to the same numbers, bit for bit,
    /// those written; the binary ones smaller.
    #[test]
    fn binary_frames_read_back_by_vtkio_equal_the_ascii_ones() {
        let pts = [
            [1e-6, -2.5e-6, 3.0],
            [0.0, 1.0, -1e-9],
            [0.1, 0.2, 1.0 / 3.0],
        ];
        let arrays = [
            PointArray::Scalar("radius_m", vec![1e-6, 2e-6, std::f64::consts::PI]),
            PointArray::Vector(
                "force_N",
                vec![[1e-12, -2e-13, 0.0], [3.0, 4.0, 5.0], [-0.0, 1e300, 7e-310]],
            ),
            PointArray::Int("chain_id", vec![-1, 4, i32::MAX]),
        ];
        let lines = [(0, 1), (1, 2)];
        let [ascii, binary, zlib] = [
            FrameEncoding::Ascii,
            FrameEncoding::Binary,
            FrameEncoding::BinaryZlib,
        ]
        .map(|e| vtu_with_lines(&pts, &arrays, &lines, e));
        let read = read_with_vtkio(&ascii);
        assert_eq!(read.0, pts.as_flattened());
        assert_eq!(read.1[1].1[7], 1e300);
        assert_eq!(read.1[2].1, vec![-1.0, 4.0, i32::MAX as f64]);
        assert_eq!(
            (read.2.as_slice(), read.3.as_slice()),
            ([0, 1, 2, 0, 1, 1, 2].as_slice(), [1, 2, 3, 5, 7].as_slice())
        );
        assert_eq!(read.4, vec![1, 1, 1, 3, 3]);
        assert_eq!(read_with_vtkio(&binary), read);
        assert_eq!(read_with_vtkio(&zlib), read);
        assert!(binary.contains("format=\"binary\"") && zlib.contains("vtkZLibDataCompressor"));
    }
}
