//! The binaries under test: a `mocapd` on a free loopback port, and processes that die with the
//! test.

#![allow(dead_code, reason = "not every test file uses every helper")]

use std::ffi::OsStr;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use mocap_proto::v1::{self as pb, inertial_mocap_client::InertialMocapClient};
use tonic::transport::Channel;

/// A gRPC client of the daemon.
pub(crate) type Client = InertialMocapClient<Channel>;

/// A child process killed when dropped.
pub(crate) struct Proc(pub(crate) Child);

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// A `mocapd` listening on a free loopback port.
pub(crate) struct Daemon {
    pub(crate) proc: Proc,
    pub(crate) address: String,
}

impl Daemon {
    /// `mocapd ARGS --listen 127.0.0.1:PORT`.
    pub(crate) fn spawn<I, S>(args: I) -> Self
    where
        I: IntoIterator<Item = S>,
        S: AsRef<OsStr>,
    {
        Self::spawn_with_env(args, std::iter::empty::<(&str, &str)>())
    }

    /// [`Daemon::spawn`] with extra environment variables.
    pub(crate) fn spawn_with_env<I, S, E, K, V>(args: I, env: E) -> Self
    where
        I: IntoIterator<Item = S>,
        S: AsRef<OsStr>,
        E: IntoIterator<Item = (K, V)>,
        K: AsRef<OsStr>,
        V: AsRef<OsStr>,
    {
        let mut command = Command::new(env!("CARGO_BIN_EXE_mocapd"));
        command.args(args).envs(env);
        Self::spawn_command(command)
    }

    /// [`Daemon::spawn_with_env`] with `WATCHDOG_PID` set to the daemon's own pid, as systemd
    /// sets it (a shell exports its pid, then becomes mocapd).
    pub(crate) fn spawn_under_watchdog<I, S, E, K, V>(args: I, env: E) -> Self
    where
        I: IntoIterator<Item = S>,
        S: AsRef<OsStr>,
        E: IntoIterator<Item = (K, V)>,
        K: AsRef<OsStr>,
        V: AsRef<OsStr>,
    {
        let mut command = Command::new("sh");
        command
            .args([
                "-c",
                "WATCHDOG_PID=$$ exec \"$0\" \"$@\"",
                env!("CARGO_BIN_EXE_mocapd"),
            ])
            .args(args)
            .envs(env);
        Self::spawn_command(command)
    }

    fn spawn_command(mut command: Command) -> Self {
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let address = format!("127.0.0.1:{port}");
        let child = command
            .args(["--listen", &address])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        Self {
            proc: Proc(child),
            address,
        }
    }

    /// A client, once avatar 0 holds frames.
    pub(crate) async fn client(&self) -> InertialMocapClient<Channel> {
        let deadline = Instant::now() + Duration::from_secs(20);
        loop {
            if let Ok(mut c) =
                InertialMocapClient::connect(format!("http://{}", self.address)).await
            {
                if let Ok(a) = c.get_avatar(pb::GetAvatarRequest { avatar_id: 0 }).await {
                    if a.into_inner().has_frames {
                        return c;
                    }
                }
            }
            assert!(Instant::now() < deadline, "mocapd did not come up");
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }

    /// Waits for the process to exit, at most `limit`; its exit status.
    pub(crate) async fn exited_within(&mut self, limit: Duration) -> std::process::ExitStatus {
        let deadline = Instant::now() + limit;
        loop {
            if let Some(status) = self.proc.0.try_wait().unwrap() {
                return status;
            }
            assert!(
                Instant::now() < deadline,
                "mocapd still running after {limit:?}"
            );
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }

    /// Sends a signal by name (TERM, INT, HUP).
    pub(crate) fn signal(&self, name: &str) {
        let status = Command::new("kill")
            .args([&format!("-{name}"), &self.proc.0.id().to_string()])
            .status()
            .unwrap();
        assert!(status.success());
    }
}
