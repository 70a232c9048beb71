//! Every study figure from the synthetic data set, as PNG and SVG, for a look by eye:
//! `cargo run --release -p jamflow-report --example study_figures -- OUT_DIR`.

use std::path::PathBuf;

use jamflow_report::{study_figures, write_png, write_svg, StudyFigureData};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "out/study".into()),
    );
    for b in study_figures(&StudyFigureData::example()) {
        match b {
            Ok(f) => {
                write_png(&out.join(format!("{}.png", f.id)), &f.figure, 900, 600)?;
                write_svg(&out.join(format!("{}.svg", f.id)), &f.figure, 900, 600)?;
                println!("{}: {}", f.id, f.caption);
            }
            Err(n) => println!("{} not drawn: {}", n.id, n.reason),
        }
    }
    Ok(())
}
