//! Readers for LAMMPS `atom_style sphere` data files and `dump custom` text dumps, so that
//! jamflow can start from the same initial state as LAMMPS (benchmarks, reference trajectory).

use jamflow_core::vec3::V3;

/// One atom of a data file.
#[derive(Debug, Clone, PartialEq)]
pub struct DataAtom {
    pub id: u64,
    pub atom_type: u32,
    pub diameter: f64,
    pub density: f64,
    pub x: V3,
    pub v: V3,
    pub omega: V3,
}

/// A parsed data file.
#[derive(Debug, Clone, PartialEq)]
pub struct DataFile {
    pub lo: V3,
    pub hi: V3,
    pub atoms: Vec<DataAtom>,
}

#[derive(Debug, thiserror::Error)]
#[error("LAMMPS file, line {line}: {msg}")]
pub struct LammpsError {
    pub line: usize,
    pub msg: String,
}

fn err(line: usize, msg: impl Into<String>) -> LammpsError {
    LammpsError {
        line,
        msg: msg.into(),
    }
}

fn num<T: std::str::FromStr>(s: &str, line: usize) -> Result<T, LammpsError> {
    s.parse::<T>()
        .map_err(|_| err(line, format!("cannot read number '{s}'")))
}

/// Parse a data file with an `Atoms # sphere` section (id type diameter density x y z [ix iy iz])
/// and an optional `Velocities` section (id vx vy vz wx wy wz).
pub fn parse_data(text: &str) -> Result<DataFile, LammpsError> {
    let mut lo = [0.0; 3];
    let mut hi = [0.0; 3];
    let mut natoms: Option<usize> = None;
    let mut atoms: Vec<DataAtom> = Vec::new();
    let mut section = "";
    let lines: Vec<&str> = text.lines().collect();
    for (ln, raw) in lines.iter().enumerate().skip(1) {
        let line_no = ln + 1;
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let head = raw.trim();
        if head.starts_with("Atoms") {
            section = "atoms";
            if let Some(style) = head.split('#').nth(1) {
                if style.trim() != "sphere" {
                    return Err(err(
                        line_no,
                        format!("atom style '{}' is not 'sphere'", style.trim()),
                    ));
                }
            }
            continue;
        }
        if head.starts_with("Velocities") {
            section = "vel";
            continue;
        }
        if ["Masses", "Pair Coeffs", "Bonds"]
            .iter()
            .any(|s| head.starts_with(s))
        {
            section = "skip";
            continue;
        }
        let tok: Vec<&str> = line.split_whitespace().collect();
        match section {
            "" => {
                if tok.len() >= 2 && tok[1] == "atoms" {
                    natoms = Some(num(tok[0], line_no)?);
                } else if tok.len() >= 4 && ["xlo", "ylo", "zlo"].contains(&tok[2]) {
                    let a = ["xlo", "ylo", "zlo"]
                        .iter()
                        .position(|s| *s == tok[2])
                        .unwrap();
                    lo[a] = num(tok[0], line_no)?;
                    hi[a] = num(tok[1], line_no)?;
                }
            }
            "atoms" => {
                if tok.len() < 7 {
                    return Err(err(
                        line_no,
                        "atom line needs: id type diameter density x y z",
                    ));
                }
                atoms.push(DataAtom {
                    id: num(tok[0], line_no)?,
                    atom_type: num(tok[1], line_no)?,
                    diameter: num(tok[2], line_no)?,
                    density: num(tok[3], line_no)?,
                    x: [
                        num(tok[4], line_no)?,
                        num(tok[5], line_no)?,
                        num(tok[6], line_no)?,
                    ],
                    v: [0.0; 3],
                    omega: [0.0; 3],
                });
            }
            "vel" => {
                if tok.len() < 7 {
                    return Err(err(line_no, "velocity line needs: id vx vy vz wx wy wz"));
                }
                let id: u64 = num(tok[0], line_no)?;
                let a = atoms
                    .iter_mut()
                    .find(|a| a.id == id)
                    .ok_or_else(|| err(line_no, format!("velocity for unknown atom {id}")))?;
                a.v = [
                    num(tok[1], line_no)?,
                    num(tok[2], line_no)?,
                    num(tok[3], line_no)?,
                ];
                a.omega = [
                    num(tok[4], line_no)?,
                    num(tok[5], line_no)?,
                    num(tok[6], line_no)?,
                ];
            }
            _ => {}
        }
    }
    if let Some(n) = natoms {
        if n != atoms.len() {
            return Err(err(
                0,
                format!("header says {n} atoms, Atoms section has {}", atoms.len()),
            ));
        }
    }
    Ok(DataFile { lo, hi, atoms })
}

/// One snapshot of a `dump custom` file: the column names and one row of values per atom.
#[derive(Debug, Clone)]
pub struct DumpFrame {
    pub step: u64,
    pub columns: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl DumpFrame {
    pub fn col(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }
}

/// Parse all frames of a text `dump custom` file.
pub fn parse_dump(text: &str) -> Result<Vec<DumpFrame>, LammpsError> {
    let lines: Vec<&str> = text.lines().collect();
    let mut frames = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        if lines[i].starts_with("ITEM: TIMESTEP") {
            let step: u64 = num(lines.get(i + 1).unwrap_or(&"").trim(), i + 2)?;
            let n: usize = num(lines.get(i + 3).unwrap_or(&"").trim(), i + 4)?;
            let hdr = lines
                .get(i + 8)
                .ok_or_else(|| err(i + 9, "missing ITEM: ATOMS"))?;
            let columns: Vec<String> = hdr
                .trim_start_matches("ITEM: ATOMS")
                .split_whitespace()
                .map(String::from)
                .collect();
            let mut rows = Vec::with_capacity(n);
            for k in 0..n {
                let ln = i + 9 + k;
                let l = lines.get(ln).ok_or_else(|| err(ln + 1, "dump truncated"))?;
                rows.push(
                    l.split_whitespace()
                        .map(|t| num::<f64>(t, ln + 1))
                        .collect::<Result<Vec<_>, _>>()?,
                );
            }
            frames.push(DumpFrame {
                step,
                columns,
                rows,
            });
            i += 9 + n;
        } else {
            i += 1;
        }
    }
    Ok(frames)
}
