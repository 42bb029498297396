//! systemd's service notification protocol (`sd_notify(3)`), spoken directly over the
//! `NOTIFY_SOCKET` datagram socket so the daemon needs no libsystemd.
//!
//! `READY=1` is sent once the real-time set-up and the iceoryx2 ports are up; `WATCHDOG=1` is
//! sent by a [`Watchdog`] thread only while the control loop's tick counter advances, so a
//! stalled loop stops the pings and systemd (`WatchdogSec=`) restarts the service. The
//! real-time thread itself never touches the socket: it only bumps an atomic counter.

use std::io;
use std::os::unix::net::{SocketAddr, UnixDatagram};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

/// A connection to the service manager, or nothing when not started by one.
#[derive(Debug)]
pub struct SystemdNotifier {
    target: Option<(UnixDatagram, SocketAddr)>,
}

impl SystemdNotifier {
    /// Reads `NOTIFY_SOCKET`; without it (not started by systemd) every call is a no-op.
    /// A leading `@` names a socket in the abstract namespace, as systemd uses.
    pub fn from_env() -> io::Result<Self> {
        let Some(path) = std::env::var_os("NOTIFY_SOCKET") else {
            return Ok(Self { target: None });
        };
        let path = path.to_string_lossy().into_owned();
        let address = match path.strip_prefix('@') {
            Some(name) => {
                use std::os::linux::net::SocketAddrExt;
                SocketAddr::from_abstract_name(name.as_bytes())?
            }
            None => SocketAddr::from_pathname(&path)?,
        };
        Ok(Self {
            target: Some((UnixDatagram::unbound()?, address)),
        })
    }

    /// Whether a service manager is listening.
    pub fn is_enabled(&self) -> bool {
        self.target.is_some()
    }

    /// Sends one notification (`KEY=value` lines).
    pub fn notify(&self, state: &str) -> io::Result<()> {
        match &self.target {
            Some((socket, address)) => socket.send_to_addr(state.as_bytes(), address).map(|_| ()),
            None => Ok(()),
        }
    }

    pub fn ready(&self) -> io::Result<()> {
        self.notify("READY=1")
    }

    pub fn stopping(&self) -> io::Result<()> {
        self.notify("STOPPING=1")
    }

    pub fn watchdog(&self) -> io::Result<()> {
        self.notify("WATCHDOG=1")
    }

    pub fn status(&self, text: &str) -> io::Result<()> {
        self.notify(&format!("STATUS={text}"))
    }
}

/// The watchdog period systemd asks for (`WATCHDOG_USEC`, for this process if `WATCHDOG_PID`
/// is set), or `None` when there is no watchdog.
pub fn watchdog_period() -> Option<Duration> {
    if let Some(pid) = std::env::var_os("WATCHDOG_PID") {
        if pid.to_string_lossy().parse::<u32>().ok() != Some(std::process::id()) {
            return None;
        }
    }
    let usec: u64 = std::env::var("WATCHDOG_USEC").ok()?.parse().ok()?;
    (usec > 0).then(|| Duration::from_micros(usec))
}

/// A thread that sends `WATCHDOG=1` every half period while `progress` (the loop's tick
/// counter) has advanced since the last ping, and stays silent while it has not.
pub struct Watchdog {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Watchdog {
    pub fn spawn(
        notifier: SystemdNotifier,
        progress: Arc<AtomicU64>,
        period: Duration,
    ) -> io::Result<Self> {
        let stop = Arc::new(AtomicBool::new(false));
        let stop_flag = Arc::clone(&stop);
        let interval = period / 2;
        // Read before the thread starts, so an advance right after `spawn` is not missed.
        let mut last = progress.load(Ordering::Relaxed);
        let thread = std::thread::Builder::new()
            .name("watchdog".into())
            .spawn(move || {
                super::rt_setup::demote_current_thread();
                while !stop_flag.load(Ordering::Relaxed) {
                    std::thread::sleep(interval);
                    let now = progress.load(Ordering::Relaxed);
                    if now != last {
                        // A lost ping only shortens systemd's patience; nothing to recover.
                        let _ = notifier.watchdog();
                        last = now;
                    }
                }
            })?;
        Ok(Self {
            stop,
            thread: Some(thread),
        })
    }
}

impl Drop for Watchdog {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// Sends `READY=1` (if systemd started this process; call it once the RT set-up and the ports
/// are up) and starts the watchdog thread when `WatchdogSec=` is set; it pings only while
/// `progress` advances. Failures are logged, never fatal: the loop matters more than the
/// service manager's view of it. Keep the watchdog alive as long as the loop runs.
pub fn announce_ready(progress: &Arc<AtomicU64>) -> Option<Watchdog> {
    let notifier = SystemdNotifier::from_env()
        .map_err(|e| tracing::warn!("NOTIFY_SOCKET unusable, no systemd notifications: {e}"))
        .ok()?;
    if !notifier.is_enabled() {
        return None;
    }
    if let Err(e) = notifier.ready() {
        tracing::warn!("cannot send READY=1: {e}");
    }
    let period = watchdog_period()?;
    Watchdog::spawn(notifier, Arc::clone(progress), period)
        .map_err(|e| tracing::warn!("cannot start the watchdog thread: {e}"))
        .ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn listener() -> (UnixDatagram, std::path::PathBuf) {
        let path = std::env::temp_dir().join(format!(
            "auvms-notify-{}-{:?}.sock",
            std::process::id(),
            std::thread::current().id()
        ));
        let _ = std::fs::remove_file(&path);
        let socket = UnixDatagram::bind(&path).unwrap();
        socket
            .set_read_timeout(Some(Duration::from_secs(2)))
            .unwrap();
        (socket, path)
    }

    fn receive(socket: &UnixDatagram) -> String {
        let mut buffer = [0u8; 256];
        let n = socket.recv(&mut buffer).unwrap();
        String::from_utf8_lossy(&buffer[..n]).into_owned()
    }

    #[test]
    fn watchdog_pings_only_while_the_loop_advances() {
        let (socket, path) = listener();
        let address = SocketAddr::from_pathname(&path).unwrap();
        let notifier = SystemdNotifier {
            target: Some((UnixDatagram::unbound().unwrap(), address)),
        };
        notifier.ready().unwrap();
        assert_eq!(receive(&socket), "READY=1");

        let progress = Arc::new(AtomicU64::new(0));
        let watchdog =
            Watchdog::spawn(notifier, Arc::clone(&progress), Duration::from_millis(40)).unwrap();
        for tick in 1..=3 {
            progress.store(tick, Ordering::Relaxed);
            assert_eq!(receive(&socket), "WATCHDOG=1");
        }
        // The loop stalls: no more pings.
        socket
            .set_read_timeout(Some(Duration::from_millis(200)))
            .unwrap();
        let mut buffer = [0u8; 64];
        // At most one ping can already be on its way for the last advance.
        let _ = socket.recv(&mut buffer);
        assert!(socket.recv(&mut buffer).is_err(), "pinged while stalled");
        drop(watchdog);
        let _ = std::fs::remove_file(&path);
    }
}
