//! VTK XML PolyData (`.vtp`, ASCII) particle frames and ParaView `.pvd` time series, written
//! atomically. Points carry any number of scalar (1 component) or vector (3 component) arrays.
//! Optional line cells (e.g. force chains between particle centres) carry their own cell arrays.

use jamflow_core::atomic_write_with;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// A named point or cell array.
pub enum Array<'a> {
    Scalar(&'a str, &'a [f64]),
    Vector(&'a str, &'a [[f64; 3]]),
    Int(&'a str, &'a [i64]),
}

impl Array<'_> {
    fn name(&self) -> &str {
        match self {
            Array::Scalar(n, _) | Array::Vector(n, _) | Array::Int(n, _) => n,
        }
    }
    fn len(&self) -> usize {
        match self {
            Array::Scalar(_, v) => v.len(),
            Array::Vector(_, v) => v.len(),
            Array::Int(_, v) => v.len(),
        }
    }
    fn write(&self, w: &mut impl Write) -> io::Result<()> {
        match self {
            Array::Scalar(n, v) => {
                writeln!(
                    w,
                    "        <DataArray type=\"Float64\" Name=\"{n}\" format=\"ascii\">"
                )?;
                for x in v.iter() {
                    writeln!(w, "{x:e}")?;
                }
            }
            Array::Vector(n, v) => {
                writeln!(w, "        <DataArray type=\"Float64\" Name=\"{n}\" NumberOfComponents=\"3\" format=\"ascii\">")?;
                for x in v.iter() {
                    writeln!(w, "{:e} {:e} {:e}", x[0], x[1], x[2])?;
                }
            }
            Array::Int(n, v) => {
                writeln!(
                    w,
                    "        <DataArray type=\"Int64\" Name=\"{n}\" format=\"ascii\">"
                )?;
                for x in v.iter() {
                    writeln!(w, "{x}")?;
                }
            }
        }
        writeln!(w, "        </DataArray>")
    }
}

/// Write a PolyData file with one vertex per point and optional line cells (pairs of point
/// indices) with their own cell arrays.
pub fn write_polydata(
    path: &Path,
    points: &[[f64; 3]],
    point_data: &[Array],
    lines: &[(usize, usize)],
    line_data: &[Array],
) -> io::Result<()> {
    for a in point_data {
        if a.len() != points.len() {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "point array {} has {} values for {} points",
                    a.name(),
                    a.len(),
                    points.len()
                ),
            ));
        }
    }
    for a in line_data {
        if a.len() != lines.len() {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "line array {} has {} values for {} lines",
                    a.name(),
                    a.len(),
                    lines.len()
                ),
            ));
        }
    }
    let n = points.len();
    atomic_write_with(path, |w| {
        writeln!(w, "<?xml version=\"1.0\"?>")?;
        writeln!(w, "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">")?;
        writeln!(w, "  <PolyData>")?;
        writeln!(w, "    <Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"{}\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">", lines.len())?;
        writeln!(w, "      <Points>")?;
        writeln!(w, "        <DataArray type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\" format=\"ascii\">")?;
        for p in points {
            writeln!(w, "{:e} {:e} {:e}", p[0], p[1], p[2])?;
        }
        writeln!(w, "        </DataArray>")?;
        writeln!(w, "      </Points>")?;
        if !point_data.is_empty() {
            writeln!(w, "      <PointData>")?;
            for a in point_data {
                a.write(w)?;
            }
            writeln!(w, "      </PointData>")?;
        }
        if !line_data.is_empty() {
            // cell data order: verts first, then lines; pad the vertex cells with zeros
            writeln!(w, "      <CellData>")?;
            for a in line_data {
                let padded: Vec<f64>;
                let padded_v: Vec<[f64; 3]>;
                let padded_i: Vec<i64>;
                let arr = match a {
                    Array::Scalar(nm, v) => {
                        padded = std::iter::repeat_n(0.0, n)
                            .chain(v.iter().copied())
                            .collect();
                        Array::Scalar(nm, &padded)
                    }
                    Array::Vector(nm, v) => {
                        padded_v = std::iter::repeat_n([0.0; 3], n)
                            .chain(v.iter().copied())
                            .collect();
                        Array::Vector(nm, &padded_v)
                    }
                    Array::Int(nm, v) => {
                        padded_i = std::iter::repeat_n(0, n).chain(v.iter().copied()).collect();
                        Array::Int(nm, &padded_i)
                    }
                };
                arr.write(w)?;
            }
            writeln!(w, "      </CellData>")?;
        }
        writeln!(w, "      <Verts>")?;
        writeln!(
            w,
            "        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">"
        )?;
        for i in 0..n {
            writeln!(w, "{i}")?;
        }
        writeln!(w, "        </DataArray>")?;
        writeln!(
            w,
            "        <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">"
        )?;
        for i in 0..n {
            writeln!(w, "{}", i + 1)?;
        }
        writeln!(w, "        </DataArray>")?;
        writeln!(w, "      </Verts>")?;
        if !lines.is_empty() {
            writeln!(w, "      <Lines>")?;
            writeln!(
                w,
                "        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">"
            )?;
            for (a, b) in lines {
                writeln!(w, "{a} {b}")?;
            }
            writeln!(w, "        </DataArray>")?;
            writeln!(
                w,
                "        <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">"
            )?;
            for k in 0..lines.len() {
                writeln!(w, "{}", 2 * (k + 1))?;
            }
            writeln!(w, "        </DataArray>")?;
            writeln!(w, "      </Lines>")?;
        }
        writeln!(w, "    </Piece>")?;
        writeln!(w, "  </PolyData>")?;
        writeln!(w, "</VTKFile>")
    })
}

/// A ParaView `.pvd` collection: (time, file relative to the .pvd) entries, rewritten atomically
/// each time a frame is added.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct PvdSeries {
    pub entries: Vec<(f64, String)>,
}

impl PvdSeries {
    pub fn add(&mut self, time: f64, file: String) {
        self.entries.push((time, file));
    }

    pub fn write(&self, path: &Path) -> io::Result<()> {
        atomic_write_with(path, |w| {
            writeln!(w, "<?xml version=\"1.0\"?>")?;
            writeln!(
                w,
                "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">"
            )?;
            writeln!(w, "  <Collection>")?;
            for (t, f) in &self.entries {
                writeln!(
                    w,
                    "    <DataSet timestep=\"{t:e}\" group=\"\" part=\"0\" file=\"{f}\"/>"
                )?;
            }
            writeln!(w, "  </Collection>")?;
            writeln!(w, "</VTKFile>")
        })
    }
}

/// File name of frame `k` inside `dir`.
pub fn frame_path(dir: &Path, stem: &str, k: usize) -> PathBuf {
    dir.join(format!("{stem}_{k:06}.vtp"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polydata_has_matching_counts_and_is_well_formed() {
        let dir = std::env::temp_dir().join(format!("jamflow-vtk-{}", std::process::id()));
        let p = dir.join("a.vtp");
        let pts = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
        write_polydata(
            &p,
            &pts,
            &[
                Array::Scalar("radius", &[0.5, 0.5]),
                Array::Vector("v", &[[1.0, 0.0, 0.0]; 2]),
            ],
            &[(0, 1)],
            &[Array::Scalar("force", &[2.0])],
        )
        .unwrap();
        let t = std::fs::read_to_string(&p).unwrap();
        assert!(t.contains("NumberOfPoints=\"2\"") && t.contains("NumberOfLines=\"1\""));
        assert_eq!(
            t.matches("<DataArray").count(),
            t.matches("</DataArray>").count()
        );
        assert!(write_polydata(&p, &pts, &[Array::Scalar("radius", &[0.5])], &[], &[]).is_err());
        let mut s = PvdSeries::default();
        s.add(0.0, "a.vtp".into());
        s.write(&dir.join("a.pvd")).unwrap();
        assert!(std::fs::read_to_string(dir.join("a.pvd"))
            .unwrap()
            .contains("file=\"a.vtp\""));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
