//! The conformance suite of bondlab on the Hertz–Mindlin model: the same properties every
//! built-in model passes (static contract, force-free open contact, Coulomb envelope,
//! objectivity, action–reaction, energy balance, dashpot energy, save/restore, extreme
//! inputs).

use harness::conformance::{Outcome, assert_conforms, property_names};
use hertz_mindlin::conformance_subject;

#[test]
fn hertz_passes_the_conformance_suite() {
    let report = assert_conforms(&conformance_subject());
    // Every property of the suite ran: none may be skipped for this subject (it declares
    // moments and a dashpot hook, and has no bond, so nothing is out of its scope).
    assert_eq!(report.results.len(), property_names().len());
    for r in &report.results {
        assert!(
            !matches!(r.outcome, Outcome::Skipped(_)),
            "{} was skipped: {:?}",
            r.name,
            r.outcome
        );
        assert!(r.cases_run > 0, "{} ran no case", r.name);
    }
}
