//! Scene files: the shipped scenes parse; unknown keys, wrong types and out-of-range values
//! are rejected with the file, the line and the key.

use specimens::scene::{self, Step};
use std::path::Path;

fn err(text: &str) -> String {
    scene::parse(Path::new("bad.toml"), text)
        .expect_err("should be rejected")
        .to_string()
}

const BASE: &str = "[genesis]\nresolution = 5.0\n\n[[steps]]\nkind = \"genesis\"\n";

#[test]
fn shipped_scenes_parse() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let a10 = scene::load(&dir.join("brick-A10.toml")).expect("A10");
    assert_eq!(a10.genesis, specimens::BrickParams::default());
    let Step::Bond { variants, from } = &a10.steps[1] else {
        panic!("second step is the bonding");
    };
    assert_eq!(from.as_deref(), Some("iso"));
    let tags: Vec<_> = variants.iter().map(|v| v.tag.as_str()).collect();
    assert_eq!(tags, ["S0", "S10", "S20-COH"]);
    assert_eq!((variants[0].soft, variants[0].cut), (0.0, 1.0));
    assert_eq!((variants[1].soft, variants[1].cut), (10.0, 0.0));
    assert_eq!((variants[2].soft, variants[2].coh), (20.0, 1000e6));
    for v in variants {
        assert_eq!(
            (v.ten, v.emod, v.kratio, v.fric, v.gap),
            (20e6, 50e9, 2.5, 0.5, 0.0)
        );
    }
    let quick = scene::load(&dir.join("brick-quick.toml")).expect("quick");
    assert_eq!(quick.genesis.resolution, 5.0);
    assert_eq!(quick.name, "brick-quick");
}

#[test]
fn unknown_keys_name_file_line_and_key() {
    let e = err("[genesis]\nresolution = 5.0\nporosty = 0.3\n\n[[steps]]\nkind = \"genesis\"\n");
    assert!(e.starts_with("bad.toml: line 3, `porosty`"), "{e}");
    let e = err(&format!(
        "{BASE}\n[[steps]]\nkind = \"bond\"\nvariants = [\n  {{ tag = \"S0\" }},\n  {{ tag = \"S1\", sof = 1.0 }},\n]\n"
    ));
    assert!(e.contains("bad.toml: line 11, `sof`"), "{e}");
    let e = err(&format!("{BASE}bogus = 1\n"));
    assert!(
        e.contains("line 6, `bogus`") && e.contains("unknown field"),
        "{e}"
    );
    let e = err(&format!("{BASE}cycles = 10\n"));
    assert!(
        e.contains("line 6, `cycles`") && e.contains("not a key of a `genesis` step"),
        "{e}"
    );
    let e = err(&format!("{BASE}\n[[steps]]\nkind = \"dance\"\n"));
    assert!(e.contains("line 8") && e.contains("dance"), "{e}");
    let e = err("top = 1\n[[steps]]\nkind = \"genesis\"\n");
    assert!(e.contains("line 1, `top`"), "{e}");
}

#[test]
fn wrong_types_name_file_line_and_value() {
    let e = err("[genesis]\nresolution = \"five\"\n[[steps]]\nkind = \"genesis\"\n");
    assert!(
        e.starts_with("bad.toml: line 2") && e.contains("five"),
        "{e}"
    );
    let e = err(&format!(
        "{BASE}\n[[steps]]\nkind = \"cycle\"\ncycles = 1.5\n"
    ));
    assert!(e.contains("line 9") && e.contains("1.5"), "{e}");
    let e = err(&format!(
        "{BASE}\n[[steps]]\nkind = \"bond\"\nvariants = [ {{ tag = \"S0\", soft = true }} ]\n"
    ));
    assert!(e.contains("line 9") && e.contains("true"), "{e}");
}

#[test]
fn out_of_range_values_name_file_line_and_key() {
    let e = err("[genesis]\nresolution = 5.0\nporosity = 1.5\n[[steps]]\nkind = \"genesis\"\n");
    assert!(
        e.starts_with("bad.toml: line 3, `porosity`: 1.5 is out of range"),
        "{e}"
    );
    let e = err("[genesis]\ndamping = 1.0\n[[steps]]\nkind = \"genesis\"\n");
    assert!(e.contains("line 2, `damping`"), "{e}");
    let e = err(&format!(
        "{BASE}\n[[steps]]\nkind = \"bond\"\nvariants = [\n  {{ tag = \"S0\", cut = 2.0 }},\n]\n"
    ));
    assert!(
        e.contains("line 10, `cut`: 2 is out of range (allowed: [0, 1])"),
        "{e}"
    );
    let e = err(&format!(
        "{BASE}\n[[steps]]\nkind = \"bond\"\nvariants = [\n  {{ tag = \"S0\", ten_std = -1.0 }},\n]\n"
    ));
    assert!(e.contains("line 10, `ten_std`"), "{e}");
    let e = err(&format!(
        "{BASE}\n[[steps]]\nkind = \"bond\"\nvariants = [ {{ tag = \"A\" }}, {{ tag = \"A\" }} ]\n"
    ));
    assert!(e.contains("line 9, `tag`: duplicate"), "{e}");
    let e = err(&format!(
        "{BASE}\n[[steps]]\nkind = \"cycle\"\ncycles = 0\n"
    ));
    assert!(e.contains("line 9, `cycles`"), "{e}");
    let e = err(&format!("{BASE}state = \"a/b\"\n"));
    assert!(
        e.contains("line 6, `state`") && e.contains("not a valid name"),
        "{e}"
    );
    let e = err(&format!("{BASE}\n[[steps]]\nkind = \"save\"\n"));
    assert!(e.contains("line 8") && e.contains("needs `state`"), "{e}");
    let e = err("[output]\nhistory_every = 0\n[[steps]]\nkind = \"genesis\"\n");
    assert!(e.contains("line 2, `history_every`"), "{e}");
    // The figures' sign convention: tension positive unless asked, a boolean.
    let parse = |t: &str| scene::parse(Path::new("s.toml"), t);
    assert!(!parse(BASE).unwrap().output.compression_positive);
    let cp = parse(&format!("[output]\ncompression_positive = true\n{BASE}")).unwrap();
    assert!(cp.output.compression_positive);
    let e = err(&format!("[output]\ncompression_positive = 1\n{BASE}"));
    assert!(e.contains("line 2") && e.contains("bool"), "{e}");
    assert!(err("[genesis]\n").contains("steps"));
}

const BONDED: &str = "[genesis]\nresolution = 5.0\n\n[[steps]]\nkind = \"genesis\"\n\n[[steps]]\nkind = \"bond\"\nvariants = [{ tag = \"S0\" }]\n";

#[test]
fn lab_steps_parse_with_defaults_and_names() {
    use specimens::lab::LabTest;
    let text = format!(
        "{BONDED}\n[[steps]]\nkind = \"lab\"\ntest = \"tt\"\nfrom = \"bonded-S0\"\nrate = 0.1\n\n[[steps]]\nkind = \"lab\"\ntest = \"triax\"\nconfinement = -5e5\nservo_tolerance = 1e-4\nname = \"tx\"\n"
    );
    let sc = scene::parse(Path::new("ok.toml"), &text).expect("lab steps");
    let Step::Lab { from, spec, params } = &sc.steps[2] else {
        panic!("a lab step");
    };
    assert_eq!(from.as_deref(), Some("bonded-S0"));
    assert_eq!(
        (spec.test, spec.rate, spec.confinement),
        (LabTest::Tt, 0.1, None)
    );
    assert_eq!(
        (spec.name.as_str(), spec.variant.as_str()),
        ("tt-S0-r0.1", "S0")
    );
    assert_eq!(params, &specimens::lab::LabParams::default());
    let Step::Lab { from, spec, params } = &sc.steps[3] else {
        panic!("a lab step");
    };
    assert_eq!(from, &None);
    assert_eq!(
        (spec.name.as_str(), spec.variant.as_str()),
        ("tx", "current")
    );
    assert_eq!(
        (spec.confinement, params.servo_tolerance),
        (Some(-5e5), 1e-4)
    );
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    for (file, runs) in [
        ("doall-A10.toml", 11),
        ("doall-A10-S10.toml", 2),
        ("doall-A10-S20-COH.toml", 2),
    ] {
        let sc = scene::load(&dir.join(file)).expect(file);
        let labs = sc.steps.iter().filter(|s| s.kind() == "lab").count();
        assert_eq!(labs, runs, "{file}");
        assert_eq!(sc.genesis, specimens::BrickParams::default(), "{file}");
    }
}

#[test]
fn lab_step_errors_name_line_key_and_allowed_values() {
    let lab = |extra: &str| err(&format!("{BONDED}\n[[steps]]\nkind = \"lab\"\n{extra}"));
    let e = lab("test = \"ucs3\"\n");
    assert!(
        e.contains("line 13, `test`")
            && e.contains("\"ucs3\"")
            && e.contains("tt, tt2, ucs, ucs2, triax"),
        "{e}"
    );
    let e = lab("");
    assert!(e.contains("`kind`") && e.contains("needs `test`"), "{e}");
    let e = lab("test = \"triax\"\n");
    assert!(e.contains("needs `confinement`"), "{e}");
    let e = lab("test = \"triax\"\nconfinement = 1e5\n");
    assert!(
        e.contains("line 14, `confinement`") && e.contains("100000") && e.contains("< 0"),
        "{e}"
    );
    let e = lab("test = \"tt\"\nconfinement = -1e5\n");
    assert!(
        e.contains("`confinement`") && e.contains("only `triax`"),
        "{e}"
    );
    let e = lab("test = \"tt\"\nrate = 0.0\n");
    assert!(
        e.contains("line 14, `rate`") && e.contains("out of range"),
        "{e}"
    );
    let e = lab("test = \"tt2\"\nservo_ratio = 1e-3\n");
    assert!(
        e.contains("`servo_ratio`") && e.contains("only `triax`"),
        "{e}"
    );
    let e = lab("test = \"triax\"\nconfinement = -1e5\nservo_tolerance = 2.0\n");
    assert!(
        e.contains("line 15, `servo_tolerance`") && e.contains("[1e-12, 1]"),
        "{e}"
    );
    let e = lab("test = \"tt\"\nmax_cycles = 0\n");
    assert!(e.contains("`max_cycles`") && e.contains(">= 1"), "{e}");
    let e = lab("test = \"tt\"\nfrom = \"a/b\"\n");
    assert!(
        e.contains("`from`") && e.contains("not a valid name"),
        "{e}"
    );
    let e = lab("test = \"tt\"\ncycles = 5\n");
    assert!(
        e.contains("`cycles`") && e.contains("not a key of a `lab` step"),
        "{e}"
    );
    let e = lab("test = \"tt\"\n\n[[steps]]\nkind = \"lab\"\ntest = \"tt\"\n");
    assert!(e.contains("a second lab run named \"tt-current\""), "{e}");
}

#[test]
fn lab_jobs_and_seating_keys_are_checked() {
    use specimens::lab::Seating;
    let ok = scene::parse(
        Path::new("ok.toml"),
        &format!("jobs = 3\n{BONDED}\n[[steps]]\nkind = \"lab\"\ntest = \"ucs\"\nseating = \"touching\"\n"),
    )
    .expect("jobs and seating");
    assert_eq!(ok.jobs, Some(3));
    let Some(Step::Lab { params, .. }) = ok.steps.last() else {
        panic!("a lab step");
    };
    assert_eq!(params.seating, Seating::Touching);
    let plain = scene::parse(Path::new("ok.toml"), BASE).expect("no jobs key");
    assert_eq!(plain.jobs, None);
    for bad in ["0", "1025", "-2"] {
        let e = err(&format!("jobs = {bad}\n{BASE}"));
        assert!(
            e.contains("line 1, `jobs`") && e.contains(bad) && e.contains("[1, 1024]"),
            "{e}"
        );
    }
    let e = err(&format!("jobs = \"many\"\n{BASE}"));
    assert!(e.contains("line 1"), "{e}");
    let lab = |extra: &str| err(&format!("{BONDED}\n[[steps]]\nkind = \"lab\"\n{extra}"));
    let e = lab("test = \"ucs\"\nseating = \"glued\"\n");
    assert!(
        e.contains("line 14, `seating`")
            && e.contains("\"glued\"")
            && e.contains("ground-flat, touching"),
        "{e}"
    );
    let e = lab("test = \"ucs2\"\nseating = \"touching\"\n");
    assert!(e.contains("`seating`") && e.contains("only `ucs`"), "{e}");
}

#[test]
fn genesis_model_key_defaults_to_linear_and_reads_properties() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    for f in std::fs::read_dir(&dir).unwrap() {
        let p = f.unwrap().path();
        if p.extension().is_some_and(|e| e == "toml")
            && !specimens::blocks::scene::is_block_scene(&std::fs::read_to_string(&p).unwrap())
        {
            let sc = scene::load(&p).unwrap();
            // Every shipped scene keeps the built-in genesis law, run as before.
            assert!(sc.genesis_model.is_default_linear(), "{}", p.display());
        }
    }
    let text = "[genesis]\nresolution = 5.0\nmodel = \"hertz\"\n\n[genesis.properties]\nhz_emod = 1e9\nhz_poiss = 0.25\nrr = [1, 2, 3]\nflag = true\n\n[[steps]]\nkind = \"genesis\"\n";
    let sc = scene::parse(Path::new("h.toml"), text).unwrap();
    let g = &sc.genesis_model;
    assert_eq!(g.name, "hertz");
    assert!(!g.fric_given && !g.is_default_linear());
    use contact_api::PropertyValue::{Scalar, Vector};
    let props: Vec<_> = g
        .properties
        .iter()
        .map(|(k, v)| (k.as_str(), v.clone()))
        .collect();
    assert_eq!(
        props,
        [
            ("hz_emod", Scalar(1e9)),
            ("hz_poiss", Scalar(0.25)),
            ("rr", Vector([1.0, 2.0, 3.0])),
            ("flag", Scalar(1.0)),
        ]
    );
}

#[test]
fn genesis_model_errors_name_line_and_key() {
    // The linear law's deformability keys with another law.
    let e = err("[genesis]\nmodel = \"hertz\"\nemod = 1e8\n\n[[steps]]\nkind = \"genesis\"\n");
    assert!(
        e.contains("bad.toml: line 3, `emod`") && e.contains("[genesis.properties]"),
        "{e}"
    );
    let e = err("[genesis]\nmodel = \"Hertz Law\"\n\n[[steps]]\nkind = \"genesis\"\n");
    assert!(
        e.contains("line 2, `model`") && e.contains("not a model name"),
        "{e}"
    );
    let e = err(
        "[genesis]\nfric = 0.1\n\n[genesis.properties]\nfric = 0.2\n\n[[steps]]\nkind = \"genesis\"\n",
    );
    assert!(e.contains("`fric`") && e.contains("given twice"), "{e}");
    let e =
        err("[genesis]\n\n[genesis.properties]\nkn = \"stiff\"\n\n[[steps]]\nkind = \"genesis\"\n");
    assert!(
        e.contains("line 4, `kn`") && e.contains("not a number"),
        "{e}"
    );
}

#[test]
fn an_unregistered_genesis_model_fails_before_any_step() {
    let text = "[genesis]\nresolution = 5.0\nmodel = \"hertz\"\n\n[[steps]]\nkind = \"genesis\"\n";
    let sc = scene::parse(Path::new("h.toml"), text).unwrap();
    let out = std::env::temp_dir().join("bondlab-genesis-model-unknown");
    let e = scene::run_scene(&sc, &scene::RunOptions::new(&out), &mut scene::Quiet)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("h.toml: line 3, `model`") && e.contains("linear, softbond, springnetwork"),
        "{e}"
    );
    // A property the linear law does not have, named with its line.
    let text = "[genesis]\nresolution = 5.0\n\n[genesis.properties]\nhz_emod = 1e9\n\n[[steps]]\nkind = \"genesis\"\n";
    let sc = scene::parse(Path::new("l.toml"), text).unwrap();
    let e = scene::run_scene(&sc, &scene::RunOptions::new(&out), &mut scene::Quiet)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("l.toml: line 5, `hz_emod`") && e.contains("known:"),
        "{e}"
    );
    assert!(!out.join("iso.ckpt").exists());
}

#[test]
fn ucs_platens_scenes_and_moment_limit_keys() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    for r in [6, 10, 14] {
        for seed in [10001u64, 10002, 10003] {
            let file = format!("ucs-platens-r{r}-s{seed}.toml");
            let sc = scene::load(&dir.join(&file)).expect("ucs-platens scene");
            assert_eq!(
                (sc.genesis.resolution, sc.genesis.seed),
                (r as f64, seed),
                "{file}"
            );
            let labs: Vec<_> = sc
                .steps
                .iter()
                .filter_map(|s| match s {
                    Step::Lab { spec, params, .. } => Some((
                        spec.name.clone(),
                        params.platen_friction,
                        params.platen_bmul,
                        params.platen_tmul,
                    )),
                    _ => None,
                })
                .collect();
            assert_eq!(
                labs,
                [
                    ("ucs-S0".to_string(), None, None, None),
                    ("ucs-S0-mu0".to_string(), Some(0.0), None, None),
                    ("ucs-S0-bmul0-tmul0".to_string(), None, Some(0.0), Some(0.0)),
                    (
                        "ucs-S0-mu0-bmul0-tmul0".to_string(),
                        Some(0.0),
                        Some(0.0),
                        Some(0.0)
                    ),
                    ("ucs2-S0".to_string(), None, None, None),
                ],
                "{file}"
            );
        }
    }
    let lab = |extra: &str| err(&format!("{BONDED}\n[[steps]]\nkind = \"lab\"\n{extra}"));
    let e = lab("test = \"ucs2\"\nplaten_bmul = 0.0\n");
    assert!(
        e.contains("`platen_bmul`") && e.contains("only `ucs`"),
        "{e}"
    );
    let e = lab("test = \"ucs\"\nplaten_tmul = -1.0\n");
    assert!(e.contains("`platen_tmul`") && e.contains(">= 0"), "{e}");
}
