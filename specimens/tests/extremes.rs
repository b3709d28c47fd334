//! A tiny stability map (specimens::extremes) on the linear packing: a cell past the critical
//! timestep is stopped by the guard, never ends with NaN, and the JSON has exactly the
//! documented keys with null, not NaN, where a number does not apply. The whole map is
//! `bondlab verify --extremes`.

use specimens::extremes::{Knob, Outcome, SpecimenKind, run_cells, to_json};

#[test]
fn a_tiny_map_stops_the_past_critical_cell_and_writes_the_schema() {
    let sp = SpecimenKind::LinearPacking;
    // 5 times the stable estimate diverges within a guard interval or two; half of it is
    // stable; the length unit mm must agree with m within its round-off tolerance.
    let plan = [
        (sp, Knob::Timestep, 0.5),
        (sp, Knob::Timestep, 5.0),
        (sp, Knob::Unit, 1e-3),
    ];
    let cells = run_cells(&plan, |c| println!("{c:?}")).expect("the map runs");
    assert_eq!(cells.len(), 3);
    let (stable, past, mm) = (&cells[0], &cells[1], &cells[2]);
    assert_eq!(stable.outcome, Outcome::Stable, "{stable:?}");
    let e = stable.energy_error.unwrap();
    assert!(
        e.is_finite() && e <= stable.energy_allowed.unwrap(),
        "{stable:?}"
    );
    assert!(stable.result.unwrap().is_finite() && stable.result_error.is_some());

    assert_eq!(past.outcome, Outcome::Stopped, "{past:?}");
    assert!(
        past.note.contains("diverged") && past.note.contains("timestep"),
        "{}",
        past.note
    );
    assert!(past.result.is_none() && past.energy_error.is_none() && past.result_error.is_none());

    assert_eq!(mm.outcome, Outcome::Stable, "{mm:?}");
    let (err, tol) = (mm.result_error.unwrap(), mm.tolerance.unwrap());
    assert!(
        err.abs() <= tol,
        "mm vs m: {err:e} beyond the round-off tolerance {tol:e}"
    );

    let json: serde_json::Value = serde_json::from_str(&to_json(&cells)).unwrap();
    let rows = json["cells"].as_array().unwrap();
    assert_eq!(rows.len(), 3);
    for r in rows {
        let mut keys: Vec<&str> = r.as_object().unwrap().keys().map(|k| k.as_str()).collect();
        keys.sort_unstable();
        assert_eq!(
            keys,
            [
                "energy_error",
                "knob",
                "model",
                "outcome",
                "result_error",
                "specimen",
                "value",
                "wall_s"
            ]
        );
        assert_eq!(r["model"], "linear");
        assert!(r["wall_s"].as_f64().unwrap() >= 0.0);
    }
    assert_eq!(rows[1]["outcome"], "stopped");
    assert!(rows[1]["energy_error"].is_null() && rows[1]["result_error"].is_null());
    assert_eq!(rows[0]["outcome"], "stable");
    assert!(rows[0]["energy_error"].as_f64().unwrap().is_finite());
    assert!(!to_json(&cells).contains("NaN"));
}
