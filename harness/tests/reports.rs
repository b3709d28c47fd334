//! Reports and protocols: CSV header and row counts, wide format, SVG output, atomic writes,
//! output-directory and protocol-name errors, a protocol run on a private test model.

mod common;

use common::{TestSpring, temp_dir};
use contact_api::{ContactGeometry, GapInterval, Method, PropertyValue};
use harness::driver::{ContactHistory, ContactSetup, DriverConfig, StopRule, run};
use harness::record::COLUMNS;
use harness::report::csv::{column_units, long_csv, wide_csv, write_long_csv};
use harness::report::plot::{PlotSpec, write_svg};
use harness::report::{summary, write_atomic};
use harness::verify::{Check, markdown_table, text_table};
use harness::{HarnessError, Segment, protocol_names, run_protocol};

const BOND: Method = Method::Bond {
    gap: GapInterval {
        low: f64::NEG_INFINITY,
        high: 0.0,
    },
};

fn three_contacts() -> Vec<ContactHistory> {
    let setups = ["c1", "c2", "c3"]
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let model = TestSpring {
                ften: 1.0 + i as f64,
                user_area: 1e-6,
                ..TestSpring::default()
            };
            ContactSetup::new(*l, model, ContactGeometry::balls(1e-3, 1e-3))
                .with_methods([BOND])
                .with_motion([Segment::open(100, 2.5e-2), Segment::close(20, 2.5e-2)])
        })
        .collect();
    let cfg = DriverConfig {
        dt: 1e-6,
        record_every: 10,
        ..DriverConfig::default()
    };
    run(&cfg, setups).unwrap().histories()
}

fn parse(bytes: &[u8]) -> (Vec<String>, Vec<csv::StringRecord>) {
    let mut rd = csv::Reader::from_reader(bytes);
    let header = rd.headers().unwrap().iter().map(str::to_string).collect();
    let rows = rd.records().map(Result::unwrap).collect();
    (header, rows)
}

#[test]
fn long_csv_has_the_documented_header_and_one_row_per_record() {
    let h = three_contacts();
    let (header, rows) = parse(&long_csv(&h).unwrap());
    let expected: Vec<String> = column_units().iter().map(|c| c.0.to_string()).collect();
    assert_eq!(header, expected);
    assert_eq!(header.len(), COLUMNS.len() + 3);
    for name in [
        "contact",
        "normal_displacement",
        "normal_stress",
        "normal_force",
        "shear_stress",
        "energy_strain",
        "work",
        "bond_status",
        "events",
    ] {
        assert!(header.iter().any(|h| h == name), "missing {name}");
    }
    // 0, 10, …, 120 → 13 records per contact.
    assert_eq!(rows.len(), 3 * 13);
    let stress_col = header.iter().position(|h| h == "normal_stress").unwrap();
    let force_col = header.iter().position(|h| h == "normal_force").unwrap();
    let r = &rows[5];
    let s: f64 = r[stress_col].parse().unwrap();
    let f: f64 = r[force_col].parse().unwrap();
    assert!((s - f / 1e-6).abs() <= 1e-9 * s.abs().max(1.0));
    assert_eq!(&rows[0][0], "c1");
    assert_eq!(&rows[13][0], "c2");
}

#[test]
fn wide_csv_has_one_column_per_contact() {
    let h = three_contacts();
    let (header, rows) = parse(&wide_csv(&h, "normal_displacement", "normal_stress").unwrap());
    assert_eq!(
        header,
        vec![
            "step",
            "normal_displacement",
            "normal_stress_c1",
            "normal_stress_c2",
            "normal_stress_c3"
        ]
    );
    assert_eq!(rows.len(), 13);
    let e = wide_csv(&h, "opening", "normal_stress").unwrap_err();
    assert!(matches!(e, HarnessError::UnknownColumn { .. }));
    assert!(e.to_string().contains("normal_displacement"), "{e}");
}

#[test]
fn svg_plot_is_written_and_not_empty() {
    let dir = temp_dir("svg");
    let path = dir.join("plot.svg");
    let spec = PlotSpec::new("three bonds", "normal_displacement", "normal_stress");
    write_svg(&path, &three_contacts(), &spec).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.len() > 1000, "svg too small: {} bytes", text.len());
    assert!(text.contains("<svg") && text.contains("polyline"));
    assert!(text.contains("normal stress (Pa)") && text.contains("c3"));
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn atomic_write_leaves_no_temporary_file_and_replaces_old_content() {
    let dir = temp_dir("atomic");
    let path = dir.join("a.csv");
    std::fs::write(&path, "old").unwrap();
    write_long_csv(&path, &three_contacts()).unwrap();
    write_atomic(&dir.join("b.txt"), b"hello").unwrap();
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, vec!["a.csv", "b.txt"]);
    assert!(
        std::fs::read_to_string(&path)
            .unwrap()
            .starts_with("contact,step,")
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn unusable_output_dir_is_a_clear_error() {
    let dir = temp_dir("baddir");
    let blocker = dir.join("file");
    std::fs::write(&blocker, "x").unwrap();
    let out = blocker.join("sub");
    let e = run_protocol::<TestSpring>("pull", &[], Some(&out)).unwrap_err();
    assert!(matches!(e, HarnessError::OutputDir { .. }), "{e}");
    assert!(e.to_string().contains("file/sub"), "{e}");
    let e = write_atomic(&out.join("x.csv"), b"1").unwrap_err();
    assert!(matches!(e, HarnessError::OutputDir { .. }), "{e}");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn unknown_protocol_lists_the_known_ones() {
    let e = run_protocol::<TestSpring>("tension-ish", &[], None).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("tension-ish"), "{msg}");
    for (name, _) in protocol_names() {
        assert!(msg.contains(name), "{msg}");
    }
}

#[test]
fn pull_on_a_bondable_model_breaks_writes_files_and_honours_overrides() {
    let dir = temp_dir("pull");
    let overrides = vec![("ften".to_string(), PropertyValue::Scalar(2.0))];
    let rep = run_protocol::<TestSpring>("pull", &overrides, Some(&dir)).unwrap();
    assert_eq!(rep.files.len(), 2);
    for f in &rep.files {
        assert!(std::fs::metadata(f).unwrap().len() > 100, "{}", f.display());
    }
    let h = &rep.histories[0];
    let b = h.peaks.breakage.expect("bond breaks");
    // ften 2 N, kn 1e6 N/m: breaks near 2e-6 m of opening; then 100 more steps.
    assert!(
        (b.normal_displacement - 2e-6).abs() <= 2e-8,
        "{}",
        b.normal_displacement
    );
    assert_eq!(h.steps, b.step + 100);
    assert!(
        rep.summary.contains("failure mode:           tension"),
        "{}",
        rep.summary
    );
    assert!(rep.render().contains("pull"));
    let bad = vec![("nope".to_string(), PropertyValue::Scalar(1.0))];
    let e = run_protocol::<TestSpring>("pull", &bad, None).unwrap_err();
    assert!(e.to_string().contains("nope"), "{e}");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn summary_reports_peaks_and_breakage() {
    let h = three_contacts();
    let s = summary::summarize(&h);
    assert_eq!(s.len(), 3);
    // Opening reaches 2.5 N of spring force: the 1 N and 2 N bonds break, the 3 N bond holds.
    assert_eq!(s[0].failure_mode, "tension");
    assert_eq!(s[1].failure_mode, "tension");
    assert_eq!(s[2].failure_mode, "none");
    let peak = s[1].peak_tension.unwrap();
    assert!(peak.force <= 2.0 && peak.force > 1.9, "{}", peak.force);
    let text = summary::render(&s);
    assert!(text.contains("contact `c3`") && text.contains("peak tensile force"));
}

#[test]
fn check_tables_render_pass_and_fail() {
    let checks = vec![
        Check::relative("a = b", 2.0, 2.0 + 1e-13, 1e-12),
        Check::scaled("zero force", 0.0, 1e-3, 10.0, 1e-6),
    ];
    assert!(checks[0].passed && !checks[1].passed);
    assert!((checks[1].deviation - 1e-4).abs() < 1e-18);
    let t = text_table(&checks);
    assert!(t.contains("pass") && t.contains("FAIL"));
    let m = markdown_table(&checks);
    assert_eq!(m.lines().count(), 4);
    assert!(!harness::verify::all_passed(&checks));
    let _ = StopRule::Never;
}

#[test]
fn set_arguments_parse_into_overrides() {
    let o =
        harness::parse_overrides(&["kn=2e6", "lin_mode = 1", "sn_tentab=[[0.5, 1e-6]]"]).unwrap();
    assert_eq!(o[0], ("kn".to_string(), PropertyValue::Scalar(2e6)));
    assert_eq!(o[1], ("lin_mode".to_string(), PropertyValue::Scalar(1.0)));
    assert_eq!(o[2].1, PropertyValue::Table(vec![[0.5, 1e-6]]));
    let e = harness::parse_overrides(&["kn"]).unwrap_err();
    assert!(e.to_string().contains("name=value"), "{e}");
    let e = harness::parse_overrides(&["kn=abc"]).unwrap_err();
    assert!(
        e.to_string().contains("kn") && e.to_string().contains("abc"),
        "{e}"
    );
}
