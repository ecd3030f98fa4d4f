//! The URDF loader on arbitrary and mutated input: it never panics, and every
//! rejection is a `SimError::Urdf` naming the source (the file, or `<string>`); a robot it
//! accepts can be given to `Arm::new`, which accepts it or names an `arm.` key.
//!
//! - proptest: arbitrary text, and the UR5's URDF with random edits (values replaced by
//!   out-of-range and non-finite numbers, tags cut, lines repeated, the file truncated);
//! - bolero: the fuzz target `fuzz_urdf_loader`, a bounded random run under `cargo test`
//!   (about one second) and coverage-guided under `cargo bolero test` (see the README).

mod fuzz_support;

use proptest::prelude::*;
use rhi_sim::SimError;
use rhi_sim::robot::urdf::{self, STRING_SOURCE};
use rhi_sim::robot::{Arm, ArmConfig, ChainSpec, UR5_URDF};
use std::path::Path;

/// Loads `text` and checks the contract; returns whether it was accepted.
fn check(text: &str) -> bool {
    match urdf::load_str(text, &ChainSpec::default()) {
        Ok((robot, _report)) => {
            match Arm::new(robot, ArmConfig::default()) {
                Ok(_) => {}
                Err(SimError::Config { key, .. }) => {
                    assert!(key.starts_with("arm."), "Arm::new error key {key:?}");
                }
                Err(other) => panic!("Arm::new: unexpected error {other:?}"),
            }
            true
        }
        Err(SimError::Urdf { path, element, .. }) => {
            assert_eq!(path, Path::new(STRING_SOURCE));
            assert!(!element.is_empty(), "the error names an element");
            false
        }
        Err(other) => panic!("load_str: expected SimError::Urdf, got {other:?}"),
    }
}

/// One edit: (operation, position, argument), as the fuzz target reads them.
fn edits() -> impl Strategy<Value = Vec<(u8, u16, u8)>> {
    prop::collection::vec((any::<u8>(), any::<u16>(), any::<u8>()), 1..12)
}

fn edited(seed: &str, edits: &[(u8, u16, u8)]) -> String {
    let mut doc = seed.as_bytes().to_vec();
    for &(op, pos, arg) in edits {
        fuzz_support::apply(&mut doc, op, pos, arg);
    }
    String::from_utf8_lossy(&doc).into_owned()
}

#[test]
fn the_seed_document_loads() {
    assert!(check(UR5_URDF));
}

/// Found by `arbitrary_text_is_rejected_naming_the_source`: a tag never closed whose text
/// ends in a multi-byte character panicked ("byte index is not a char boundary") in the
/// locator of XML nesting errors.
#[test]
fn an_unclosed_tag_ending_in_a_multibyte_character_is_an_error() {
    assert!(!check("<robot name=\"r\"><link a=\"ਉ"));
    assert!(!check("<aਉ"));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_text_is_rejected_naming_the_source(text in "\\PC{0,300}") {
        check(&text);
    }

    #[test]
    fn arbitrary_xml_is_rejected_naming_the_source(
        body in prop::collection::vec(
            prop_oneof![
                Just("<robot name=\"r\">".to_owned()),
                Just("</robot>".to_owned()),
                Just("<link name=\"a\"/>".to_owned()),
                Just("<link name=\"b\"><inertial><mass value=\"-1\"/></inertial></link>".to_owned()),
                "<joint name=\"j\" type=\"(revolute|fixed|prismatic|planar|bogus)\"><parent link=\"a\"/><child link=\"b\"/></joint>",
                "<limit lower=\"-?[0-9]{1,3}\" upper=\"(nan|inf|[0-9])\" effort=\"1\" velocity=\"1\"/>",
                "<origin xyz=\"[0-9 .e-]{0,12}\" rpy=\"0 0 0\"/>",
                "\\PC{0,10}",
            ],
            0..10,
        )
    ) {
        check(&body.concat());
    }

    #[test]
    fn the_ur5_with_random_edits_loads_or_names_the_element(edits in edits()) {
        check(&edited(UR5_URDF, &edits));
    }
}

/// An error of a file names the file.
#[test]
fn a_mutated_file_is_rejected_naming_the_file() {
    let dir = std::env::temp_dir().join(format!("rhi-urdf-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("robot.urdf");
    let cut = &UR5_URDF[..UR5_URDF.len() / 2];
    std::fs::write(&path, cut).unwrap();
    match urdf::load_file(&path, &ChainSpec::default()) {
        Err(SimError::Urdf { path: p, .. }) => assert_eq!(p, path),
        other => panic!("expected SimError::Urdf naming the file, got {other:?}"),
    }
    // Not UTF-8: an I/O error naming the file, not a panic.
    std::fs::write(&path, [0xff, 0xfe, 0x00, 0x3c]).unwrap();
    match urdf::load_file(&path, &ChainSpec::default()) {
        Err(SimError::Io { path: p, .. }) => assert_eq!(p, path),
        other => panic!("expected SimError::Io naming the file, got {other:?}"),
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The fuzz target: see `fuzz_support`. Bounded under `cargo test` (bolero's default of
/// one second of random inputs, or `BOLERO_RANDOM_ITERATIONS`).
#[test]
fn fuzz_urdf_loader() {
    bolero::check!().for_each(|input: &[u8]| {
        check(&fuzz_support::document(UR5_URDF, input));
    });
}
