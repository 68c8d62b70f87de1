//! The systemd service manager protocol (`sd_notify(3)`): readiness, status, watchdog and
//! stopping, sent to `$NOTIFY_SOCKET` when the daemon runs under a `Type=notify` unit. Without
//! that variable every call is a no-op.

use std::time::Duration;

use sd_notify::NotifyState;

/// The daemon's link to the service manager.
#[derive(Debug, Clone)]
pub struct ServiceNotifier {
    enabled: bool,
    watchdog: Option<Duration>,
}

impl ServiceNotifier {
    /// Reads `$NOTIFY_SOCKET` and `$WATCHDOG_USEC` (checked against `$WATCHDOG_PID`).
    #[must_use]
    pub fn from_env() -> Self {
        let mut usec = 0u64;
        let watchdog = sd_notify::watchdog_enabled(false, &mut usec)
            .then(|| Duration::from_micros(usec))
            .filter(|d| !d.is_zero());
        Self {
            enabled: std::env::var_os("NOTIFY_SOCKET").is_some(),
            watchdog,
        }
    }

    /// The watchdog interval the manager expects, if it set one.
    #[must_use]
    pub fn watchdog_interval(&self) -> Option<Duration> {
        self.watchdog
    }

    fn send(&self, states: &[NotifyState<'_>]) {
        if !self.enabled {
            return;
        }
        if let Err(e) = sd_notify::notify(false, states) {
            tracing::warn!(error = %e, "cannot notify the service manager");
        }
    }

    /// Startup is complete: sources started and the gRPC port listening.
    pub fn ready(&self, status: &str) {
        self.send(&[NotifyState::Ready, NotifyState::Status(status)]);
    }

    /// A one-line status for `systemctl status`.
    pub fn status(&self, status: &str) {
        self.send(&[NotifyState::Status(status)]);
    }

    /// The daemon is alive.
    pub fn watchdog(&self) {
        self.send(&[NotifyState::Watchdog]);
    }

    /// A configuration reload has begun; `ready` follows when it is done.
    pub fn reloading(&self) {
        // Type=notify-reload wants the time of the reload with it; plain Type=notify ignores it.
        match NotifyState::monotonic_usec_now() {
            Ok(now) => self.send(&[NotifyState::Reloading, now]),
            Err(_) => self.send(&[NotifyState::Reloading]),
        }
    }

    /// Shutdown has begun.
    pub fn stopping(&self) {
        self.send(&[NotifyState::Stopping]);
    }
}
