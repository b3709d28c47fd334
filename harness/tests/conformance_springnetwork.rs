//! The conformance suite on the spring-network model, and its table edge cases through the
//! generic property interface.

use contact_api::{ContactError, ContactGeometry, ContactModel, PropertyValue};
use harness::conformance::{assert_conforms, builtin};
use models::SpringNetwork;

#[test]
fn springnetwork_conforms() {
    println!("{}", assert_conforms(&builtin::springnetwork()));
}

fn set(m: &mut SpringNetwork, name: &str, rows: Vec<[f64; 2]>) -> Result<(), ContactError> {
    m.set_property(name, &PropertyValue::Table(rows))
}

#[test]
fn table_edge_cases() {
    let g = ContactGeometry::faces(0.25, 0.5);
    let st = Default::default();
    for name in ["sn_tentab", "sn_cohtab"] {
        let mut m = SpringNetwork::default();
        // Empty table: accepted, reads back empty, no softening.
        set(&mut m, name, vec![]).unwrap();
        assert_eq!(
            m.property(&st, &g, name).unwrap(),
            PropertyValue::Table(vec![])
        );
        m.validate().unwrap();
        // One row.
        set(&mut m, name, vec![[0.5, 1e-6]]).unwrap();
        m.validate().unwrap();
        // Zero-length segments (vertical drops), including at distance 0.
        set(&mut m, name, vec![[0.8, 0.0], [0.8, 1e-6], [0.3, 1e-6]]).unwrap();
        m.validate().unwrap();
        let good = m.clone();
        // Rows out of order, a multiplier above 1, NaN, a negative distance: clear errors naming
        // the property, the model unchanged.
        for (rows, says) in [
            (vec![[0.5, 2e-6], [0.4, 1e-6]], "row 2"),
            (vec![[1.2, 1e-6]], "[0, 1]"),
            (vec![[f64::NAN, 1e-6]], "row 1"),
            (vec![[0.5, -1e-6]], "row 1"),
        ] {
            let e = set(&mut m, name, rows).unwrap_err();
            let text = e.to_string();
            assert!(text.contains(name) && text.contains(says), "{text}");
            assert!(matches!(e, ContactError::InvalidValue { .. }));
            assert_eq!(m, good);
        }
    }
    // The critical distance must lie beyond the table.
    let mut m = SpringNetwork::default();
    set(&mut m, "sn_tentab", vec![[0.5, 2e-6]]).unwrap();
    let e = m
        .set_property("sn_tendc", &PropertyValue::Scalar(1e-6))
        .unwrap_err();
    assert!(e.to_string().contains("sn_tendc"), "{e}");
}
