//! The study figures and the report page, from the synthetic data set and from partial or empty
//! data: every builder draws, missing data give a reason, the HTML page is self-contained and
//! lists every figure, writes are atomic.

use std::fs;
use std::path::{Path, PathBuf};

use jamflow_report::study_figures::*;
use jamflow_report::{
    study_figures, write_png, write_report, write_svg, MeanSd, PointRow, ReportMeta, SiloRow,
    StudyFigureData,
};

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("jamflow-study-{name}-{}", std::process::id()));
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).unwrap();
    d
}

const IDS: [&str; 17] = [
    "fig05",
    "fig06",
    "fig07a",
    "fig07b",
    "fig08a",
    "fig08b",
    "fig09a",
    "fig09b",
    "fig10",
    "fig13",
    "fig13b",
    "fig14",
    "fig15",
    "fig17",
    "fig19",
    "silo_discharged",
    "silo_pjam",
];

#[test]
fn every_builder_draws_from_the_synthetic_data() {
    let dir = scratch("all");
    let built = study_figures(&StudyFigureData::example());
    let ids: Vec<String> = built
        .iter()
        .map(|b| match b {
            Ok(f) => f.id.clone(),
            Err(n) => panic!("{} not drawn: {}", n.id, n.reason),
        })
        .collect();
    assert_eq!(ids, IDS);
    for f in built.into_iter().map(Result::unwrap) {
        let fig = &f.figure;
        assert!(!f.caption.is_empty() && !fig.title.is_empty(), "{}", f.id);
        assert!(
            !fig.x_label.is_empty() && !fig.y_label.is_empty(),
            "{}",
            f.id
        );
        assert!(
            !fig.series.is_empty() || fig.map.is_some(),
            "{} has data",
            f.id
        );
        write_png(&dir.join(format!("{}.png", f.id)), fig, 900, 600).unwrap();
        write_svg(&dir.join(format!("{}.svg", f.id)), fig, 900, 600).unwrap();
    }
}

#[test]
fn axis_labels_carry_units() {
    let d = StudyFigureData::example();
    let label = |b: Built| {
        let f = b.unwrap().figure;
        (f.x_label, f.y_label)
    };
    assert!(label(fig08b_rate_vs_phi(&d)).1.contains("(1/s)"));
    assert!(label(fig15_rate_max_vs_ub(&d)).0.contains("(m/s)"));
    assert!(label(fig19_stress_profiles(&d)).0.contains("(mm)"));
    assert!(label(fig19_stress_profiles(&d)).1.contains("(Pa)"));
    assert!(label(fig09b_rate_max_vs_x(&d)).0.contains("(1/mm)"));
}

#[test]
fn missing_data_give_not_drawn_with_a_reason() {
    let built = study_figures(&StudyFigureData::default());
    assert_eq!(built.len(), IDS.len());
    for (b, id) in built.iter().zip(IDS) {
        let n = b.as_ref().expect_err(id);
        assert_eq!(n.id, id);
        assert!(n.reason.len() > 8, "{id}: {:?}", n.reason);
    }
    // only silo data: only the silo figures
    let silo = StudyFigureData {
        silo: vec![SiloRow {
            r: 4.8,
            n_trials: 5,
            n_jammed: 2,
            p_jam: 0.4,
            p_lo: 0.1,
            p_hi: 0.8,
            discharged: Some(MeanSd {
                mean: 300.0,
                sd: 50.0,
            }),
        }],
        ..StudyFigureData::default()
    };
    let drawn: Vec<String> = study_figures(&silo)
        .into_iter()
        .filter_map(Result::ok)
        .map(|f| f.id)
        .collect();
    assert_eq!(drawn, ["silo_discharged", "silo_pjam"]);
    // one U_b only: the U_b figures say why they are missing
    let one_ub = StudyFigureData {
        points: vec![PointRow {
            r: 2.4,
            phi0: 0.3,
            ub: 0.1,
            n_trials: 10,
            ..PointRow::default()
        }],
        ..StudyFigureData::default()
    };
    let n = fig13_pjam_vs_phi_by_ub(&one_ub).unwrap_err();
    assert!(n.reason.contains("two or more U_b"), "{}", n.reason);
    let n = fig07a_pjam_map(&one_ub).unwrap_err();
    assert!(n.reason.contains("two φ0"), "{}", n.reason);
}

#[test]
fn studies_are_told_apart_by_ub_and_r() {
    let d = StudyFigureData::example();
    // φ0–R study: the U_b with most R (0.1), one curve per R
    let f06 = fig06_pjam_vs_phi(&d).unwrap();
    assert_eq!(f06.figure.series.len(), 6);
    assert!(f06.caption.contains("U_b = 0.1 m/s"), "{}", f06.caption);
    // U_b study: R = 2.4, one curve per U_b, φ0 ≤ 0.4
    let f13 = fig13_pjam_vs_phi_by_ub(&d).unwrap();
    assert_eq!(f13.figure.series.len(), 6);
    assert!(f13.caption.contains("R = 2.4"));
    assert!(f13.figure.series[0]
        .points
        .iter()
        .all(|p| p.0 <= 0.4 + 1e-12));
    // an explicit U_b overrides the choice
    let at_02 = StudyFigureData {
        plane_ub: Some(0.2),
        ..d.clone()
    };
    let f = fig06_pjam_vs_phi(&at_02).unwrap();
    assert_eq!(f.figure.series.len(), 1, "only R = 2.4 was run at 0.2 m/s");
    // dn/dt_max: vs R at 0.2 m/s, vs U_b at R = 2.4
    assert_eq!(fig09a_rate_max_vs_r(&d).unwrap().figure.series.len(), 1);
    assert_eq!(fig15_rate_max_vs_ub(&d).unwrap().figure.series.len(), 1);
}

#[test]
fn map_cells_hold_their_points_and_lines_overlay() {
    let d = StudyFigureData::example();
    let f = fig07a_pjam_map(&d).unwrap().figure;
    let map = f.map.as_ref().unwrap();
    assert_eq!(map.dims(), (12, 6));
    assert_eq!(map.range, Some((0.0, 1.0)));
    let p = d
        .points
        .iter()
        .find(|p| p.ub == 0.1 && p.r == 2.4 && (p.phi0 - 0.3).abs() < 1e-9)
        .unwrap();
    // R = 2.4 is the 4th R, φ0 = 0.3 the 6th φ0
    assert_eq!(map.values[3 * 12 + 5], p.p_jam);
    let names: Vec<&str> = f.series.iter().map(|s| s.label.as_str()).collect();
    assert_eq!(names, ["φ_threshold", "φ_critical"], "only the rows per R");
    assert!(f.series.iter().all(|s| s.x_err.is_some()), "bars along φ0");
}

#[test]
fn fits_are_drawn_as_dashed_lines() {
    let d = StudyFigureData::example();
    let f = fig05_np_vs_r(&d).unwrap().figure;
    let dashed = f
        .series
        .iter()
        .filter(|s| s.style == jamflow_report::Style::Dashed)
        .count();
    assert_eq!(dashed, 2, "one fit per φ0");
    // the fit line follows ln N_p = a R + b
    let fit = &d.np_fits[0];
    let line = &f.series[1].points;
    for &(r, y) in line {
        assert!((y - (fit.slope * r + fit.intercept)).abs() < 1e-9);
    }
    let f9 = fig09b_rate_max_vs_x(&d).unwrap();
    let fit = f9.figure.series.last().unwrap();
    assert_eq!(fit.style, jamflow_report::Style::Dashed);
    assert_eq!(fit.points[0], (0.0, 0.0), "through the origin");
    let silo = silo_pjam_vs_r(&d).unwrap().figure;
    let spans: Vec<(f64, f64)> = silo.x_spans.iter().map(|s| (s.lo, s.hi)).collect();
    assert_eq!(spans[0], SILO_PAPER_BRACKET);
    assert!((spans[1].0 - 4.91).abs() < 1e-12 && (spans[1].1 - 4.97).abs() < 1e-12);
}

/// Every file under `dir`, recursively.
fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}

fn meta() -> ReportMeta {
    ReportMeta {
        title: "Study <A> & B".into(),
        study: "Synthetic.".into(),
        commands: vec!["jamflow sweep studies/case1.toml".into()],
        notes: vec!["a note".into()],
        tables: vec![
            ("points".into(), "points.csv".into()),
            ("absent".into(), "nope.csv".into()),
        ],
    }
}

#[test]
fn report_page_is_self_contained_and_lists_every_figure() {
    let dir = scratch("page");
    fs::write(dir.join("points.csv"), "r,phi0,p_jam\n2.4,0.3,<0.5>\n").unwrap();
    let mut data = StudyFigureData::example();
    data.stress.clear(); // one figure not drawn
    let summary = write_report(&dir, &data, &meta()).unwrap();
    assert_eq!(summary.drawn.len(), IDS.len() - 1);
    assert_eq!(summary.not_drawn.len(), 1);
    assert_eq!(summary.not_drawn[0].id, "fig19");
    assert_eq!(summary.files.len(), 2 * summary.drawn.len() + 2);
    for f in &summary.files {
        assert!(f.is_file(), "{} written", f.display());
    }
    let html = fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>"));
    assert!(html.contains("<title>Study &lt;A&gt; &amp; B</title>"));
    // self-contained: nothing is loaded from anywhere
    assert!(!html.contains("src="), "no src attribute at all");
    assert!(!html.contains("<link") && !html.contains("<script"));
    let urls = html.matches("http").count();
    let ns = html.matches("xmlns=\"http://www.w3.org/2000/svg\"").count();
    assert_eq!(urls, ns, "the only URLs are SVG namespace names");
    for id in &summary.drawn {
        assert!(
            html.contains(&format!("<figure id=\"{id}\">")),
            "{id} inlined"
        );
        assert!(
            html.contains(&format!("href=\"figures/{id}.svg\"")),
            "{id} linked"
        );
    }
    assert_eq!(html.matches("<svg ").count(), summary.drawn.len());
    assert!(
        html.contains("<b>fig19</b>: no contact-stress profiles"),
        "not drawn + why"
    );
    assert!(
        html.contains("<td>&lt;0.5&gt;</td>"),
        "table rendered, escaped"
    );
    assert!(html.contains("nope.csv") && html.contains("class=\"missing\""));
    assert!(html.contains("jamflow sweep studies/case1.toml") && html.contains("a note"));
    let md = fs::read_to_string(dir.join("report.md")).unwrap();
    for id in &summary.drawn {
        assert!(
            md.contains(&format!("(figures/{id}.png)")),
            "{id} in report.md"
        );
    }
    assert!(md.contains("- fig19: no contact-stress profiles"));
    assert!(md.contains("[points](points.csv)"));
}

#[test]
fn report_writes_leave_no_temporary_files() {
    let dir = scratch("atomic");
    write_report(&dir, &StudyFigureData::example(), &ReportMeta::default()).unwrap();
    // a second run over the same folder replaces the files
    let summary = write_report(&dir, &StudyFigureData::example(), &ReportMeta::default()).unwrap();
    let files = walk(&dir);
    assert_eq!(files.len(), summary.files.len());
    for f in files {
        let name = f.file_name().unwrap().to_string_lossy().into_owned();
        assert!(
            !name.starts_with('.') && !name.ends_with(".tmp"),
            "left over: {name}"
        );
    }
}

#[test]
fn report_of_no_data_still_writes_the_page() {
    let dir = scratch("empty");
    let summary = write_report(&dir, &StudyFigureData::default(), &ReportMeta::default()).unwrap();
    assert!(summary.drawn.is_empty());
    assert_eq!(summary.not_drawn.len(), IDS.len());
    let html = fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(html.contains("No figure could be drawn."));
    for id in IDS {
        assert!(
            html.contains(&format!("<b>{id}</b>")),
            "{id} listed as not drawn"
        );
    }
}
