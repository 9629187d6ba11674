//! ParaView output: one VTK XML unstructured-grid file (`.vtu`, ASCII) per frame with the beads as
//! vertices and their data as point arrays, and a `.pvd` collection that lists the frames.

use std::fmt::Write as _;

/// One per-bead array of a frame.
pub enum PointArray<'a> {
    /// Scalars (Float64).
    Scalar(&'a str, Vec<f64>),
    /// 3-vectors (Float64).
    Vector(&'a str, Vec<[f64; 3]>),
    /// Integers (Int32).
    Int(&'a str, Vec<i32>),
}

/// The `.vtu` text of particles at `points` (m) with `arrays`, each a vertex cell, and `lines`
/// (pairs of point indices: the bonds of a cell's mesh) as line cells.
pub fn vtu_with_lines(
    points: &[[f64; 3]],
    arrays: &[PointArray<'_>],
    lines: &[(u32, u32)],
) -> String {
    let n = points.len();
    let cells = n + lines.len();
    let mut s = String::with_capacity(200 * n + 1000);
    s.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" byte_order=\"LittleEndian\">\n<UnstructuredGrid>\n");
    let _ = writeln!(
        s,
        "<Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{cells}\">"
    );
    s.push_str("<PointData>\n");
    for a in arrays {
        match a {
            PointArray::Scalar(name, v) => {
                let _ = writeln!(
                    s,
                    "<DataArray type=\"Float64\" Name=\"{name}\" format=\"ascii\">"
                );
                for x in v {
                    let _ = write!(s, "{x:e} ");
                }
            }
            PointArray::Vector(name, v) => {
                let _ = writeln!(s, "<DataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"3\" format=\"ascii\">");
                for x in v {
                    let _ = write!(s, "{:e} {:e} {:e} ", x[0], x[1], x[2]);
                }
            }
            PointArray::Int(name, v) => {
                let _ = writeln!(
                    s,
                    "<DataArray type=\"Int32\" Name=\"{name}\" format=\"ascii\">"
                );
                for x in v {
                    let _ = write!(s, "{x} ");
                }
            }
        }
        s.push_str("\n</DataArray>\n");
    }
    s.push_str("</PointData>\n<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n");
    for p in points {
        let _ = write!(s, "{:e} {:e} {:e} ", p[0], p[1], p[2]);
    }
    s.push_str("\n</DataArray>\n</Points>\n<Cells>\n<DataArray type=\"Int32\" Name=\"connectivity\" format=\"ascii\">\n");
    for i in 0..n {
        let _ = write!(s, "{i} ");
    }
    for (a, b) in lines {
        let _ = write!(s, "{a} {b} ");
    }
    s.push_str("\n</DataArray>\n<DataArray type=\"Int32\" Name=\"offsets\" format=\"ascii\">\n");
    for i in 0..n {
        let _ = write!(s, "{} ", i + 1);
    }
    for k in 0..lines.len() {
        let _ = write!(s, "{} ", n + 2 * (k + 1));
    }
    s.push_str("\n</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n");
    for _ in 0..n {
        s.push_str("1 ");
    }
    for _ in lines {
        s.push_str("3 ");
    }
    s.push_str("\n</DataArray>\n</Cells>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
    s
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

/// Positions (m) and the Int32 point array `name` of a `.vtu` file written by `vtu`.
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
        );
        assert!(text.contains("NumberOfCells=\"5\""));
        assert!(text.contains("0 1 2 0 1 1 2 \n"), "connectivity");
        assert!(text.contains("1 2 3 5 7 \n"), "offsets");
        assert!(text.contains("1 1 1 3 3 \n"), "types");
    }
}
