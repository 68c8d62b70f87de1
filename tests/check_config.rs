//! `mocapd check-config FILE`: validates without starting anything.

use std::path::Path;
use std::process::{Command, Output};

fn check(file: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mocapd"))
        .args([Path::new("check-config"), file])
        .output()
        .unwrap()
}

#[test]
fn the_annotated_example_in_contrib_is_valid() {
    let example = Path::new(env!("CARGO_MANIFEST_DIR")).join("contrib/mocapd.toml");
    let out = check(&example);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("valid"));
}

#[test]
fn an_invalid_value_is_named_with_its_key_and_what_is_allowed() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("bad.toml");
    std::fs::write(&file, "[[avatar]]\nid = 0\nrate_hz = 9000\n").unwrap();
    let out = check(&file);
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("avatar[0].rate_hz")
            && stderr.contains("9000")
            && stderr.contains("allowed"),
        "{stderr}"
    );
}

#[test]
fn an_unknown_key_and_a_missing_file_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("typo.toml");
    std::fs::write(&file, "lisen = \"127.0.0.1:1\"\n").unwrap();
    let out = check(&file);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("lisen"));

    let out = check(&dir.path().join("absent.toml"));
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read config"));
}
