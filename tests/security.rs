//! The daemon configured with `[tls]`, `[auth]` and `[limits]`, called by the `mocap` client:
//! TLS and mutual TLS with certificates made here, read-only and control tokens.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use common::Daemon;
use rcgen::{BasicConstraints, CertificateParams, CertifiedIssuer, IsCa, KeyPair};

const READ_TOKEN: &str = "read-token-0123456789abcdef";
const CONTROL_TOKEN: &str = "control-token-0123456789abcdef";

/// A CA, a server certificate for 127.0.0.1 and a client certificate, as PEM files in `dir`.
fn make_certificates(dir: &Path) {
    let ca_key = KeyPair::generate().unwrap();
    let mut ca_params = CertificateParams::new(Vec::<String>::new()).unwrap();
    ca_params.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
    let ca = CertifiedIssuer::self_signed(ca_params, ca_key).unwrap();
    let issue = |names: Vec<String>, file: &str| {
        let key = KeyPair::generate().unwrap();
        let cert = CertificateParams::new(names)
            .unwrap()
            .signed_by(&key, &ca)
            .unwrap();
        std::fs::write(dir.join(format!("{file}.pem")), cert.pem()).unwrap();
        std::fs::write(dir.join(format!("{file}.key")), key.serialize_pem()).unwrap();
    };
    issue(vec!["127.0.0.1".into(), "localhost".into()], "server");
    issue(vec!["client.example".into()], "client");
    std::fs::write(dir.join("ca.pem"), ca.pem()).unwrap();
    for file in ["server.key", "client.key"] {
        set_owner_only(&dir.join(file));
    }
}

fn set_owner_only(path: &Path) {
    use std::os::unix::fs::PermissionsExt as _;
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o600)).unwrap();
}

fn write_tokens(dir: &Path) {
    let tokens = dir.join("tokens");
    std::fs::write(
        &tokens,
        format!("# who may call what\nread {READ_TOKEN}\ncontrol {CONTROL_TOKEN}\n"),
    )
    .unwrap();
    set_owner_only(&tokens);
    for (file, token) in [("read.tok", READ_TOKEN), ("control.tok", CONTROL_TOKEN)] {
        std::fs::write(dir.join(file), format!("{token}\n")).unwrap();
    }
}

fn config(dir: &Path, mutual: bool) -> PathBuf {
    let client_ca = if mutual {
        format!("client_ca = \"{}\"\n", dir.join("ca.pem").display())
    } else {
        String::new()
    };
    let text = format!(
        "[tls]\ncert = \"{d}/server.pem\"\nkey = \"{d}/server.key\"\n{client_ca}\n\
         [auth]\ntokens_file = \"{d}/tokens\"\n\n\
         [[avatar]]\nid = 0\nrate_hz = 60\n\n[[source]]\nkind = \"simulated\"\navatar = 0\n",
        d = dir.display()
    );
    let path = dir.join("mocapd.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// `mocap --server URL ARGS` with the options given.
fn mocap(server: &str, options: &[&str], args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mocap"))
        .args(["--server", server])
        .args(options)
        .args(args)
        .output()
        .unwrap()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Waits until `mocap avatars` succeeds with these options.
fn wait_until_serving(server: &str, options: &[&str]) {
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        let out = mocap(server, options, &["avatars"]);
        if out.status.success() {
            return;
        }
        assert!(Instant::now() < deadline, "not serving: {}", stderr(&out));
        std::thread::sleep(Duration::from_millis(100));
    }
}

#[test]
fn tls_with_tokens_lets_each_role_do_what_it_may() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    make_certificates(d);
    write_tokens(d);
    let daemon = Daemon::spawn([Path::new("--config"), &config(d, false)]);
    let https = format!("https://{}", daemon.address);
    let ca = d.join("ca.pem");
    let ca = ca.to_str().unwrap();
    let read = d.join("read.tok");
    let control = d.join("control.tok");
    let with_read = ["--ca-cert", ca, "--token-file", read.to_str().unwrap()];
    let with_control = ["--ca-cert", ca, "--token-file", control.to_str().unwrap()];
    wait_until_serving(&https, &with_read);

    // No token, a wrong one: UNAUTHENTICATED.
    let out = mocap(&https, &["--ca-cert", ca], &["avatars"]);
    assert!(!out.status.success());
    assert!(
        stderr(&out).contains("Unauthenticated") || stderr(&out).contains("UNAUTHENTICATED"),
        "{}",
        stderr(&out)
    );
    let wrong = d.join("wrong.tok");
    std::fs::write(&wrong, "not-a-token-of-this-daemon-at-all\n").unwrap();
    let out = mocap(
        &https,
        &["--ca-cert", ca, "--token-file", wrong.to_str().unwrap()],
        &["avatars"],
    );
    assert!(!out.status.success());
    assert!(
        stderr(&out).to_lowercase().contains("unauthenticated"),
        "{}",
        stderr(&out)
    );

    // A read token reads but may not calibrate or reload.
    assert!(
        mocap(&https, &with_read, &["frame", "--avatar", "0"])
            .status
            .success()
    );
    for control_call in [&["calibrate", "--avatar", "0"][..], &["reload"][..]] {
        let out = mocap(&https, &with_read, control_call);
        assert!(!out.status.success());
        let message = stderr(&out).to_lowercase();
        assert!(message.contains("permission"), "{message}");
        assert!(message.contains("control"), "{message}");
    }
    // A control token gets through (the reload itself then runs).
    let out = mocap(&https, &with_control, &["reload"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(String::from_utf8_lossy(&out.stdout).contains("\"unchanged\":[0]"));

    // Plaintext to the TLS port gets nowhere.
    let out = mocap(
        &format!("http://{}", daemon.address),
        &["--token-file", read.to_str().unwrap()],
        &["avatars"],
    );
    assert!(!out.status.success());
}

#[test]
fn mutual_tls_needs_a_client_certificate_from_the_ca() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    make_certificates(d);
    write_tokens(d);
    let daemon = Daemon::spawn([Path::new("--config"), &config(d, true)]);
    let https = format!("https://{}", daemon.address);
    let path = |f: &str| d.join(f).to_str().unwrap().to_owned();
    let (ca, token, cert, key) = (
        path("ca.pem"),
        path("read.tok"),
        path("client.pem"),
        path("client.key"),
    );
    let with_cert = [
        "--ca-cert",
        &ca,
        "--token-file",
        &token,
        "--client-cert",
        &cert,
        "--client-key",
        &key,
    ];
    wait_until_serving(&https, &with_cert);
    let out = mocap(
        &https,
        &["--ca-cert", &ca, "--token-file", &token],
        &["avatars"],
    );
    assert!(!out.status.success(), "served without a client certificate");
}

#[test]
fn check_config_reads_the_named_files_and_names_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    make_certificates(d);
    write_tokens(d);
    let file = config(d, true);
    let check = || {
        Command::new(env!("CARGO_BIN_EXE_mocapd"))
            .args([Path::new("check-config"), &file])
            .output()
            .unwrap()
    };
    let out = check();
    assert!(out.status.success(), "{}", stderr(&out));

    std::fs::write(d.join("tokens"), "read s3cr3t\n").unwrap();
    let out = check();
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).contains("auth.tokens_file"),
        "{}",
        stderr(&out)
    );
    assert!(
        !stderr(&out).contains("s3cr3t"),
        "the token was echoed: {}",
        stderr(&out)
    );

    write_tokens(d);
    std::fs::write(d.join("server.pem"), "not a certificate").unwrap();
    let out = check();
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("tls.cert"), "{}", stderr(&out));

    std::fs::remove_file(d.join("ca.pem")).unwrap();
    make_certificates(d);
    std::fs::remove_file(d.join("ca.pem")).unwrap();
    let out = check();
    assert!(stderr(&out).contains("tls.client_ca"), "{}", stderr(&out));
}
