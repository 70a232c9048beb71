//! A CSV file read for display in the report page (header row plus the first rows).

use std::path::Path;

/// Rows shown per table at most; the rest is left to the linked file.
pub(crate) const MAX_ROWS: usize = 200;

/// A table read from CSV: the header, up to [`MAX_ROWS`] rows and the total row count.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub(crate) struct CsvTable {
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
    pub total_rows: usize,
}

/// Read `path` (comma-separated, first row = header); `Err` says why it could not be read.
pub(crate) fn read_csv_table(path: &Path) -> Result<CsvTable, String> {
    let mut rdr = csv::ReaderBuilder::new()
        .flexible(true)
        .from_path(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let header = rdr
        .headers()
        .map_err(|e| format!("{}: {e}", path.display()))?
        .iter()
        .map(str::to_string)
        .collect();
    let mut table = CsvTable {
        header,
        ..CsvTable::default()
    };
    for rec in rdr.records() {
        let rec = rec.map_err(|e| format!("{}: {e}", path.display()))?;
        table.total_rows += 1;
        if table.rows.len() < MAX_ROWS {
            table.rows.push(rec.iter().map(str::to_string).collect());
        }
    }
    Ok(table)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_header_rows_and_counts_beyond_the_limit() {
        let dir = std::env::temp_dir().join(format!("jamflow-csv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("t.csv");
        let mut s = String::from("r,phi0,note\n");
        for i in 0..(MAX_ROWS + 5) {
            s.push_str(&format!("{i},0.{i},\"a, b\"\n"));
        }
        std::fs::write(&p, s).unwrap();
        let t = read_csv_table(&p).unwrap();
        assert_eq!(t.header, vec!["r", "phi0", "note"]);
        assert_eq!((t.rows.len(), t.total_rows), (MAX_ROWS, MAX_ROWS + 5));
        assert_eq!(t.rows[0][2], "a, b");
        assert!(read_csv_table(&dir.join("missing.csv"))
            .unwrap_err()
            .contains("missing.csv"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
