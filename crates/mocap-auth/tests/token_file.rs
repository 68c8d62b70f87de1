//! The token file: format, refusals with file and line, roles, permissions.

use mocap_auth::{AuthError, Role, TokenFile, TokenSet};

const CONTROL: &str = "c0ntrol-token-0123456789abcdef";
const READ: &str = "read-token-0123456789abcdef";

fn line_error(text: &str) -> (usize, String) {
    match TokenSet::parse(text) {
        Err(AuthError::Line { line, reason, .. }) => (line, reason),
        other => panic!("expected a line error, got {other:?}"),
    }
}

#[test]
fn roles_comments_and_blank_lines() {
    let text = format!(
        "# operators\n\ncontrol {CONTROL}\n  # dashboards\nread\t{READ}\nro   ro-token-0123456789abcdef  \n"
    );
    let set = TokenSet::parse(&text).unwrap();
    assert_eq!(set.len(), 3);
    assert_eq!(set.role_of(CONTROL.as_bytes()), Some(Role::Control));
    assert_eq!(set.role_of(READ.as_bytes()), Some(Role::ReadOnly));
    assert_eq!(
        set.role_of(b"ro-token-0123456789abcdef"),
        Some(Role::ReadOnly)
    );
    assert!(Role::Control.may_control());
    assert!(!Role::ReadOnly.may_control());
}

#[test]
fn unknown_prefix_suffix_and_empty_tokens_have_no_role() {
    let set = TokenSet::parse(&format!("control {CONTROL}\nread {READ}\n")).unwrap();
    assert_eq!(set.role_of(b""), None);
    assert_eq!(set.role_of(&CONTROL.as_bytes()[..CONTROL.len() - 1]), None);
    assert_eq!(set.role_of(format!("{CONTROL}x").as_bytes()), None);
    assert_eq!(set.role_of(&[b'a'; 10_000]), None);
    // Zero padding must not let a padded token match.
    assert_eq!(set.role_of(format!("{CONTROL}\0").as_bytes()), None);
}

#[test]
fn debug_shows_counts_not_tokens() {
    let set = TokenSet::parse(&format!("control {CONTROL}\nread {READ}\n")).unwrap();
    let shown = format!("{set:?}");
    assert!(!shown.contains(CONTROL) && !shown.contains(READ), "{shown}");
    assert!(
        shown.contains("control: 1") && shown.contains("read: 1"),
        "{shown}"
    );
}

#[test]
fn short_token_is_refused_with_line_and_minimum() {
    let (line, reason) = line_error("# x\ncontrol short-token\n");
    assert_eq!(line, 2);
    assert!(reason.contains("at least 16"), "{reason}");
    assert!(
        !reason.contains("short-token"),
        "a token is never echoed: {reason}"
    );
}

#[test]
fn missing_token_unknown_role_and_extra_words_are_refused() {
    let (line, reason) = line_error("control\n");
    assert_eq!(line, 1);
    assert!(reason.contains("without a token"), "{reason}");

    let (line, reason) = line_error(&format!("\nadmin {CONTROL}\n"));
    assert_eq!(line, 2);
    assert!(
        reason.contains("`control`") && reason.contains("`read`"),
        "{reason}"
    );

    let (_, reason) = line_error(&format!("read {READ} extra\n"));
    assert!(reason.contains("ROLE TOKEN"), "{reason}");
}

#[test]
fn duplicate_token_is_refused_naming_both_lines() {
    let (line, reason) = line_error(&format!("control {CONTROL}\n\nread {CONTROL}\n"));
    assert_eq!(line, 3);
    assert!(reason.contains("line 1"), "{reason}");
    assert!(!reason.contains(CONTROL), "{reason}");
}

#[test]
fn empty_file_is_refused() {
    let err = TokenSet::parse("# nothing yet\n\n").unwrap_err();
    assert!(matches!(err, AuthError::Empty { .. }), "{err}");
    assert!(err.to_string().contains("control TOKEN"), "{err}");
}

#[test]
fn errors_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tokens");
    std::fs::write(&path, "read tooshort\n").unwrap();
    let err = TokenSet::from_file(&path).unwrap_err().to_string();
    assert!(
        err.contains(&path.display().to_string()) && err.contains("line 1"),
        "{err}"
    );

    let missing = dir.path().join("absent");
    let err = TokenSet::from_file(&missing).unwrap_err().to_string();
    assert!(err.contains("absent"), "{err}");
}

#[cfg(unix)]
#[test]
fn group_or_world_readable_file_gives_a_warning() {
    use std::os::unix::fs::PermissionsExt as _;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tokens");
    std::fs::write(&path, format!("control {CONTROL}\n")).unwrap();

    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o600)).unwrap();
    let file = TokenFile::load(&path).unwrap();
    assert!(file.warning.is_none());
    assert_eq!(file.tokens.role_of(CONTROL.as_bytes()), Some(Role::Control));

    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o644)).unwrap();
    let file = TokenFile::load(&path).unwrap();
    let warning = file.warning.unwrap();
    assert!(warning.contains("chmod 600"), "{warning}");
}
