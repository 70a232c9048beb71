//! Result files: VTK rectilinear grids (`.vtr`, ASCII XML) with a `.pvd` time series that
//! ParaView opens, a CSV of y–z plane averages along x, and `summary.json`.
//! Every file is written through `jamflow_core::atomic_write_with`.

use std::io::Write;
use std::path::{Path, PathBuf};

use jamflow_core::atomic_write_with;

use crate::FluidSolver;

/// Writes a `.vtr` per frame into `dir` and keeps `dir/<stem>.pvd` up to date.
#[derive(Debug, Clone)]
pub struct VtkSeries {
    dir: PathBuf,
    stem: String,
    frames: Vec<(f64, String)>,
}

fn write_array<W: Write>(
    w: &mut W,
    name: &str,
    ncomp: usize,
    vals: impl Iterator<Item = f64>,
) -> std::io::Result<()> {
    writeln!(w, "<DataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"{ncomp}\" format=\"ascii\">")?;
    for (i, v) in vals.enumerate() {
        write!(w, "{v:.9e}")?;
        w.write_all(if i % 9 == 8 { b"\n" } else { b" " })?;
    }
    writeln!(w, "\n</DataArray>")
}

/// Write one `.vtr` file of the cell fields: p, U (cell-centred), phi_f, cut_fraction, and the
/// coupling force density.
pub fn write_vtr(path: &Path, s: &FluidSolver) -> std::io::Result<()> {
    let g = *s.grid();
    let nc = g.ncells();
    atomic_write_with(path, |w| {
        writeln!(w, "<?xml version=\"1.0\"?>")?;
        writeln!(
            w,
            "<VTKFile type=\"RectilinearGrid\" version=\"0.1\" byte_order=\"LittleEndian\">"
        )?;
        let ext = format!("0 {} 0 {} 0 {}", g.n[0], g.n[1], g.n[2]);
        writeln!(
            w,
            "<RectilinearGrid WholeExtent=\"{ext}\">\n<Piece Extent=\"{ext}\">"
        )?;
        writeln!(w, "<CellData Scalars=\"p\" Vectors=\"U\">")?;
        write_array(w, "p", 1, s.pressure().iter().copied())?;
        write_array(w, "U", 3, (0..nc).flat_map(|c| s.cell_velocity(c)))?;
        write_array(w, "phi_f", 1, s.inputs().phi_f.iter().copied())?;
        write_array(w, "cut_fraction", 1, s.cut_fraction().iter().copied())?;
        let f = &s.inputs().force;
        write_array(
            w,
            "force_density",
            3,
            (0..nc).flat_map(|c| [f[0][c], f[1][c], f[2][c]]),
        )?;
        writeln!(w, "</CellData>\n<Coordinates>")?;
        for (a, name) in ["x", "y", "z"].iter().enumerate() {
            write_array(
                w,
                name,
                1,
                (0..=g.n[a]).map(|i| g.origin[a] + i as f64 * g.h[a]),
            )?;
        }
        writeln!(
            w,
            "</Coordinates>\n</Piece>\n</RectilinearGrid>\n</VTKFile>"
        )
    })
}

impl VtkSeries {
    pub fn new(dir: impl Into<PathBuf>, stem: &str) -> Self {
        VtkSeries {
            dir: dir.into(),
            stem: stem.to_string(),
            frames: Vec::new(),
        }
    }

    /// Write the current state as a new frame and rewrite the `.pvd` index.
    pub fn write_frame(&mut self, s: &FluidSolver) -> std::io::Result<PathBuf> {
        let name = format!("{}_{:06}.vtr", self.stem, s.step_count());
        let path = self.dir.join(&name);
        write_vtr(&path, s)?;
        self.frames.push((s.time(), name));
        let pvd = self.dir.join(format!("{}.pvd", self.stem));
        let frames = self.frames.clone();
        atomic_write_with(&pvd, |w| {
            writeln!(w, "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>")?;
            for (t, f) in &frames {
                writeln!(
                    w,
                    "<DataSet timestep=\"{t:.9e}\" group=\"\" part=\"0\" file=\"{f}\"/>"
                )?;
            }
            writeln!(w, "</Collection>\n</VTKFile>")
        })?;
        Ok(path)
    }
}

/// CSV of the y–z plane averages along x (volume-fraction weighted): `x_m,p_pa,ux_m_s,phi_f`.
pub fn write_plane_averages(path: &Path, s: &FluidSolver) -> std::io::Result<()> {
    let rows = s.plane_averages();
    atomic_write_with(path, |w| {
        writeln!(w, "x_m,p_pa,ux_m_s,phi_f")?;
        for r in &rows {
            writeln!(w, "{:.9e},{:.9e},{:.9e},{:.9e}", r[0], r[1], r[2], r[3])?;
        }
        Ok(())
    })
}

/// `summary.json` with any serialisable value.
pub fn write_summary<T: serde::Serialize>(path: &Path, v: &T) -> std::io::Result<()> {
    let text = serde_json::to_string_pretty(v).map_err(std::io::Error::other)?;
    jamflow_core::atomic_write(path, text.as_bytes())
}
