//! The study report (figures, report.html, report.md) from the synthetic data set:
//! `cargo run --release -p jamflow-report --example study_report -- OUT_DIR`.

use std::path::PathBuf;

use jamflow_report::{write_report, ReportMeta, StudyFigureData};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "out/report".into()),
    );
    std::fs::create_dir_all(&out)?;
    std::fs::write(
        out.join("points.csv"),
        "r,phi0,p_jam\n2.4,0.3,0.5\n3.2,0.3,0\n",
    )?;
    let meta = ReportMeta {
        title: "jamflow study report (synthetic data)".into(),
        study: "Made-up numbers shaped like Sun et al. 2019, to show every figure.".into(),
        commands: vec!["cargo run --release -p jamflow-report --example study_report".into()],
        notes: vec!["Not simulation output.".into()],
        tables: vec![("sweep points".into(), "points.csv".into())],
    };
    let summary = write_report(&out, &StudyFigureData::example(), &meta)?;
    println!("{} files, drawn: {:?}", summary.files.len(), summary.drawn);
    for n in &summary.not_drawn {
        println!("not drawn: {}: {}", n.id, n.reason);
    }
    Ok(())
}
