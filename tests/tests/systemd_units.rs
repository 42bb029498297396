//! The shipped unit files: `systemd-analyze verify` accepts them, and each unit's `ExecStart`
//! starts, as shipped, the way systemd would start it (see [`start_unit`]), sends `READY=1`
//! and pings its watchdog.
//!
//! `verify`: the units name `/usr/local/bin/auvms-*`, which `verify` requires to exist, so they are
//! checked inside a scratch root holding the built binaries at those paths and the host's own
//! systemd units (for `sysinit.target` and friends). `verify` reports bad keys and values on
//! stderr but still exits 0, so stderr must be empty too.

use std::os::unix::net::UnixDatagram;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

const UNITS: [&str; 2] = ["auvms-plant.service", "auvms-controller.service"];
const BINARIES: [&str; 2] = ["auvms-plant", "auvms-controller"];

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_owned()
}

/// The directory holding the workspace's binaries for the profile these tests run in.
fn binary_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.parent().unwrap().parent().unwrap().to_owned()
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        let kind = entry.file_type().unwrap();
        if kind.is_dir() {
            copy_dir(&entry.path(), &target);
        } else if kind.is_symlink() {
            let link = std::fs::read_link(entry.path()).unwrap();
            let _ = std::os::unix::fs::symlink(link, &target);
        } else {
            std::fs::copy(entry.path(), &target).unwrap();
        }
    }
}

#[test]
fn systemd_analyze_verify_accepts_both_units() {
    let Ok(version) = Command::new("systemd-analyze").arg("--version").output() else {
        panic!("systemd-analyze is not installed (Debian: apt-get install systemd); .ci/run installs it");
    };
    assert!(version.status.success());

    let root = std::env::temp_dir().join(format!("auvms-unit-root-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let bin = root.join("usr/local/bin");
    std::fs::create_dir_all(&bin).unwrap();
    for name in BINARIES {
        let built = binary_dir().join(name);
        assert!(built.exists(), "{} not built", built.display());
        std::fs::copy(&built, bin.join(name)).unwrap();
    }
    copy_dir(
        Path::new("/usr/lib/systemd/system"),
        &root.join("usr/lib/systemd/system"),
    );
    let units = root.join("etc/systemd/system");
    std::fs::create_dir_all(&units).unwrap();
    for unit in UNITS {
        std::fs::copy(
            repo_root().join("deploy/systemd").join(unit),
            units.join(unit),
        )
        .unwrap();
    }

    let output = Command::new("systemd-analyze")
        .arg("verify")
        .arg(format!("--root={}", root.display()))
        .args(UNITS.map(|u| format!("/etc/systemd/system/{u}")))
        .output()
        .unwrap();
    let _ = std::fs::remove_dir_all(&root);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "verify failed: {stderr}");
    assert!(stderr.trim().is_empty(), "verify complained: {stderr}");
}

#[test]
fn units_keep_iceoryx2_shared_between_the_services() {
    for unit in UNITS {
        let text = std::fs::read_to_string(repo_root().join("deploy/systemd").join(unit)).unwrap();
        let active = |key: &str| text.lines().any(|l| l.trim_start().starts_with(key));
        for required in [
            "Type=notify",
            "WatchdogSec=",
            "User=",
            "LimitRTPRIO=",
            "LimitMEMLOCK=infinity",
            "CPUAffinity=",
            "RemoveIPC=no",
            "RuntimeDirectory=auvms",
            "RuntimeDirectoryPreserve=yes",
        ] {
            assert!(active(required), "{unit} lacks {required}");
        }
        for forbidden in ["PrivateTmp=", "PrivateDevices="] {
            assert!(!active(forbidden), "{unit} sets {forbidden}");
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Starting each unit's ExecStart the way systemd would.
// ---------------------------------------------------------------------------------------------

/// The user both units run as, created from the shipped sysusers.d file when missing.
const SERVICE_USER: &str = "auvms";
/// How long a unit may take from exec to `READY=1`.
const READY_TIMEOUT: Duration = Duration::from_secs(10);
/// Watchdog pings each unit must send after `READY=1` while its loop runs.
const MIN_WATCHDOG_PINGS: usize = 2;
/// Length of the plant's run in the start test, s (the shipped scenario runs 15 s).
const PLANT_RUN_S: f64 = 4.0;
/// The device the udev rule opens to the service group.
const CPU_DMA_LATENCY: &str = "/dev/cpu_dma_latency";
/// systemd's `PATH` for system services.
const SYSTEMD_PATH: &str = "/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin";
/// Paths of an installed deployment that the test maps into its staging root.
const INSTALLED_PREFIXES: [&str; 2] = ["/usr/local/bin/", "/etc/auvms/"];

/// Keys of `[Service]` the start test applies to the process it starts.
const EMULATED_KEYS: [&str; 14] = [
    "ExecStart",
    "User",
    "Group",
    "SupplementaryGroups",
    "AmbientCapabilities",
    "CPUAffinity",
    "WatchdogSec",
    "Environment",
    "NotifyAccess",
    "RuntimeDirectory",
    "RuntimeDirectoryPreserve",
    "StateDirectory",
    "NoNewPrivileges",
    "Type",
];
/// Keys that change nothing the start test could observe: restart policy, stop handling, and
/// sandboxing that only takes paths away the services never use (`ProtectSystem=full` makes
/// /usr and /etc read-only, `ProtectHome=` hides /home). Any other key fails the test until
/// it is emulated or listed here.
const IGNORED_KEYS: [&str; 7] = [
    "Restart",
    "RestartSec",
    "TimeoutStopSec",
    "KillSignal",
    "RemoveIPC",
    "ProtectSystem",
    "ProtectHome",
];

/// The `[Service]` section of a unit file as `(key, value)` pairs, in order.
fn service_section(text: &str) -> Vec<(String, String)> {
    let mut section = String::new();
    let mut entries = Vec::new();
    for line in text.lines().map(str::trim) {
        if line.is_empty() || line.starts_with('#') || line.starts_with(';') {
            continue;
        }
        if line.starts_with('[') {
            section = line.to_owned();
            continue;
        }
        if section == "[Service]" {
            let (key, value) = line
                .split_once('=')
                .unwrap_or_else(|| panic!("not a key=value line: {line}"));
            entries.push((key.trim().to_owned(), value.trim().to_owned()));
        }
    }
    entries
}

/// What the start test takes from a unit's `[Service]` section.
#[derive(Debug, Default)]
struct ServiceSettings {
    exec_start: Vec<String>,
    user: String,
    group: Option<String>,
    supplementary_groups: Vec<String>,
    /// `(resource, soft, hard)` from the `Limit*=` keys.
    limits: Vec<(libc::__rlimit_resource_t, libc::rlim_t, libc::rlim_t)>,
    cpu_affinity: Vec<usize>,
    ambient_capabilities: Vec<u32>,
    watchdog_usec: Option<u64>,
    environment: Vec<(String, String)>,
    runtime_directories: Vec<String>,
    state_directories: Vec<String>,
    no_new_privileges: bool,
}

impl ServiceSettings {
    fn parse(unit: &str, text: &str) -> Self {
        let mut settings = Self::default();
        for (key, value) in service_section(text) {
            let words = || value.split_whitespace().map(str::to_owned);
            match key.as_str() {
                "ExecStart" => {
                    assert!(
                        !value.contains(['"', '\'', '%', '$', '\\']) && !value.starts_with(['-', '@', '+', '!', ':']),
                        "{unit}: ExecStart with quoting, specifiers or prefixes is not emulated: {value}"
                    );
                    settings.exec_start = words().collect();
                }
                "User" => settings.user = value.clone(),
                "Group" => settings.group = Some(value.clone()),
                "SupplementaryGroups" => settings.supplementary_groups.extend(words()),
                "AmbientCapabilities" => settings
                    .ambient_capabilities
                    .extend(words().map(|name| capability_number(unit, &name))),
                "CPUAffinity" => settings.cpu_affinity.extend(cpu_list(unit, &value)),
                "WatchdogSec" => settings.watchdog_usec = Some(seconds_to_usec(unit, &value)),
                "Environment" => settings.environment.extend(words().map(|pair| {
                    let (k, v) = pair
                        .split_once('=')
                        .unwrap_or_else(|| panic!("{unit}: Environment={pair}"));
                    (k.to_owned(), v.to_owned())
                })),
                "RuntimeDirectory" => settings.runtime_directories.extend(words()),
                "StateDirectory" => settings.state_directories.extend(words()),
                "NoNewPrivileges" => settings.no_new_privileges = value == "true" || value == "yes",
                "NotifyAccess" => assert_eq!(value, "main", "{unit}: NotifyAccess"),
                "Type" => assert_eq!(value, "notify", "{unit}: Type"),
                "RuntimeDirectoryPreserve" => {}
                limit if limit.starts_with("Limit") => {
                    let (soft, hard) = value.split_once(':').unwrap_or((&value, &value));
                    settings.limits.push((
                        rlimit_resource(unit, limit),
                        rlimit_value(unit, soft),
                        rlimit_value(unit, hard),
                    ));
                }
                other => assert!(
                    IGNORED_KEYS.contains(&other) || EMULATED_KEYS.contains(&other),
                    "{unit}: [Service] {other}= is not emulated by the start test"
                ),
            }
        }
        assert!(!settings.exec_start.is_empty(), "{unit}: no ExecStart=");
        assert!(!settings.user.is_empty(), "{unit}: no User=");
        settings
    }
}

fn rlimit_resource(unit: &str, key: &str) -> libc::__rlimit_resource_t {
    match key {
        "LimitRTPRIO" => libc::RLIMIT_RTPRIO,
        "LimitMEMLOCK" => libc::RLIMIT_MEMLOCK,
        "LimitNOFILE" => libc::RLIMIT_NOFILE,
        "LimitCORE" => libc::RLIMIT_CORE,
        "LimitRTTIME" => libc::RLIMIT_RTTIME,
        "LimitSTACK" => libc::RLIMIT_STACK,
        other => panic!("{unit}: {other}= is not emulated by the start test"),
    }
}

/// `infinity`, a number, or a size with a K/M/G suffix (base 1024, as systemd reads them).
fn rlimit_value(unit: &str, text: &str) -> libc::rlim_t {
    if text == "infinity" {
        return libc::RLIM_INFINITY;
    }
    let (digits, scale) = match text.as_bytes().last() {
        Some(b'K') => (&text[..text.len() - 1], 1 << 10),
        Some(b'M') => (&text[..text.len() - 1], 1 << 20),
        Some(b'G') => (&text[..text.len() - 1], 1 << 30),
        _ => (text, 1),
    };
    let value: libc::rlim_t = digits
        .parse()
        .unwrap_or_else(|_| panic!("{unit}: limit value {text}"));
    value * scale
}

/// `0 2-3` style CPU lists (spaces or commas).
fn cpu_list(unit: &str, text: &str) -> Vec<usize> {
    let id = |s: &str| -> usize {
        s.parse()
            .unwrap_or_else(|_| panic!("{unit}: CPUAffinity={text}"))
    };
    let mut cpus = Vec::new();
    for item in text.split([' ', ',']).filter(|s| !s.is_empty()) {
        match item.split_once('-') {
            Some((from, to)) => cpus.extend(id(from)..=id(to)),
            None => cpus.push(id(item)),
        }
    }
    cpus
}

/// `2s`, `500ms`, `1min` or plain seconds, as microseconds.
fn seconds_to_usec(unit: &str, text: &str) -> u64 {
    let split = text
        .find(|c: char| !c.is_ascii_digit() && c != '.')
        .unwrap_or(text.len());
    let (number, suffix) = text.split_at(split);
    let number: f64 = number.parse().unwrap_or_else(|_| panic!("{unit}: {text}"));
    let scale = match suffix {
        "" | "s" | "sec" => 1e6,
        "ms" | "msec" => 1e3,
        "us" | "usec" => 1.0,
        "min" => 60e6,
        _ => panic!("{unit}: time span {text}"),
    };
    (number * scale).round() as u64
}

fn capability_number(unit: &str, name: &str) -> u32 {
    match name {
        "CAP_NET_ADMIN" => 12,
        "CAP_NET_RAW" => 13,
        "CAP_IPC_LOCK" => CAP_IPC_LOCK,
        "CAP_SYS_RAWIO" => 17,
        "CAP_SYS_NICE" => CAP_SYS_NICE,
        "CAP_SYS_RESOURCE" => CAP_SYS_RESOURCE,
        other => panic!("{unit}: capability {other} is not known to the start test"),
    }
}

/// A user as `getent passwd` and `id -G` report it.
#[derive(Debug, Clone)]
struct Account {
    name: String,
    uid: libc::uid_t,
    gid: libc::gid_t,
    home: String,
    shell: String,
    /// The groups `initgroups(3)` gives it: what systemd sets without SupplementaryGroups=.
    groups: Vec<libc::gid_t>,
}

fn getent(database: &str, key: &str) -> Option<Vec<String>> {
    let output = Command::new("getent").args([database, key]).output().ok()?;
    let line = String::from_utf8(output.stdout).ok()?;
    let line = line.lines().next()?;
    output
        .status
        .success()
        .then(|| line.split(':').map(str::to_owned).collect())
}

fn group_id(name: &str) -> libc::gid_t {
    let fields = getent("group", name).unwrap_or_else(|| panic!("no group {name}"));
    fields[2].parse().unwrap()
}

fn account(name: &str) -> Option<Account> {
    let fields = getent("passwd", name)?;
    let ids = Command::new("id").args(["-G", name]).output().ok()?;
    let groups = String::from_utf8_lossy(&ids.stdout)
        .split_whitespace()
        .filter_map(|g| g.parse().ok())
        .collect();
    Some(Account {
        name: name.to_owned(),
        uid: fields[2].parse().ok()?,
        gid: fields[3].parse().ok()?,
        home: fields[5].clone(),
        shell: fields[6].clone(),
        groups,
    })
}

/// The service user, created from `deploy/sysusers.d/auvms.conf` (as the install steps do)
/// when it does not exist yet.
fn ensure_service_user(name: &str) -> Account {
    if let Some(account) = account(name) {
        return account;
    }
    let sysusers = repo_root().join("deploy/sysusers.d/auvms.conf");
    let status = Command::new("systemd-sysusers").arg(&sysusers).status();
    if !matches!(status, Ok(s) if s.success()) {
        // No systemd-sysusers: the same user by hand.
        let status = Command::new("useradd")
            .args(["--system", "--user-group", "--no-create-home"])
            .args([
                "--home-dir",
                "/var/lib/auvms",
                "--shell",
                "/usr/sbin/nologin",
                name,
            ])
            .status()
            .expect("useradd runs");
        assert!(status.success(), "useradd {name} failed");
    }
    account(name).unwrap_or_else(|| panic!("{} did not create user {name}", sysusers.display()))
}

/// Whether the start tests can run here: they need root (to become the service user). In CI
/// (`CI=true`) they must run; elsewhere, as a normal user, they are skipped with a message.
fn running_as_root_or_skip(test: &str) -> bool {
    // SAFETY: geteuid has no preconditions and cannot fail.
    if unsafe { libc::geteuid() } == 0 {
        return true;
    }
    assert!(
        std::env::var("CI").as_deref() != Ok("true"),
        "{test} needs root in CI: it creates the `{SERVICE_USER}` user and starts the units as it"
    );
    eprintln!("skipping {test}: it needs root (it creates the `{SERVICE_USER}` user and starts the units as it)");
    false
}

/// Owner, group and mode of a file, put back when dropped.
struct RestoreOwnership {
    path: PathBuf,
    uid: u32,
    gid: u32,
    mode: u32,
}

impl RestoreOwnership {
    fn save(path: &Path) -> Self {
        use std::os::unix::fs::MetadataExt;
        let meta = std::fs::metadata(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        Self {
            path: path.to_owned(),
            uid: meta.uid(),
            gid: meta.gid(),
            mode: meta.mode() & 0o7777,
        }
    }

    fn set(&self, gid: u32, mode: u32) {
        use std::os::unix::fs::PermissionsExt;
        std::os::unix::fs::chown(&self.path, None, Some(gid)).unwrap();
        std::fs::set_permissions(&self.path, std::fs::Permissions::from_mode(mode)).unwrap();
    }
}

impl Drop for RestoreOwnership {
    fn drop(&mut self) {
        use std::os::unix::fs::PermissionsExt;
        let _ = std::os::unix::fs::chown(&self.path, Some(self.uid), Some(self.gid));
        let _ = std::fs::set_permissions(&self.path, std::fs::Permissions::from_mode(self.mode));
    }
}

/// Tests that change `/dev/cpu_dma_latency` take turns.
static DEVICE: Mutex<()> = Mutex::new(());

/// The `GROUP=` and `MODE=` the shipped udev rule gives `cpu_dma_latency`.
fn udev_rule_group_and_mode() -> (String, u32) {
    let path = repo_root().join("deploy/udev/99-auvms-cpu-dma-latency.rules");
    let text = std::fs::read_to_string(&path).unwrap();
    let rule = text
        .lines()
        .find(|l| !l.trim_start().starts_with('#') && l.contains("KERNEL==\"cpu_dma_latency\""))
        .unwrap_or_else(|| panic!("{}: no rule for cpu_dma_latency", path.display()));
    let assigned = |key: &str| -> String {
        let start = rule
            .find(&format!("{key}=\""))
            .unwrap_or_else(|| panic!("rule sets no {key}: {rule}"))
            + key.len()
            + 2;
        rule[start..].split('"').next().unwrap().to_owned()
    };
    let mode = u32::from_str_radix(&assigned("MODE"), 8).expect("MODE is octal");
    (assigned("GROUP"), mode)
}

/// A scratch deployment: the built binaries and the shipped configs at their installed paths
/// under `root`, the units' runtime and state directories, and the working directory each
/// service starts in.
struct Staging {
    base: PathBuf,
    root: PathBuf,
}

impl Staging {
    fn new(test: &str) -> Self {
        // Short: iceoryx2's unix sockets live under it and socket paths hold 108 bytes.
        let base = PathBuf::from(format!("/tmp/auvms-{test}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&base);
        let root = base.join("root");
        let bin = root.join("usr/local/bin");
        std::fs::create_dir_all(&bin).unwrap();
        for name in BINARIES {
            let built = binary_dir().join(name);
            assert!(built.exists(), "{} not built", built.display());
            std::fs::copy(&built, bin.join(name)).unwrap();
        }
        // The example configs, installed as /etc/auvms/{controller,plant}.toml.
        copy_dir(&repo_root().join("deploy/config"), &root.join("etc/auvms"));

        // iceoryx2 reads config/iceoryx2.toml in the working directory before the user's own
        // (~auvms/.config/iceoryx2/iceoryx2.toml in a deployment): the shipped file, with its
        // root-path inside the runtime directory mapped like the other paths.
        let shipped =
            std::fs::read_to_string(repo_root().join("deploy/iceoryx2/iceoryx2.toml")).unwrap();
        let mapped = shipped.replace("\"/run/", &format!("\"{}/run/", base.display()));
        assert_ne!(
            mapped, shipped,
            "the shipped iceoryx2 root-path is not under /run"
        );
        std::fs::create_dir_all(base.join("cwd/config")).unwrap();
        std::fs::write(base.join("cwd/config/iceoryx2.toml"), mapped).unwrap();
        Self { base, root }
    }

    /// `path` of an installed deployment, inside the staging root.
    fn map(&self, path: &str) -> String {
        if INSTALLED_PREFIXES.iter().any(|p| path.starts_with(p)) {
            let mapped = self.root.join(&path[1..]);
            assert!(
                mapped.exists(),
                "the units name {path}, which deploy/ does not ship"
            );
            mapped.display().to_string()
        } else {
            path.to_owned()
        }
    }

    /// systemd's `RuntimeDirectory=`/`StateDirectory=`: created and owned by the service user.
    fn service_directory(&self, kind: &str, name: &str, user: &Account) -> PathBuf {
        let dir = self.base.join(kind).join(name);
        std::fs::create_dir_all(&dir).unwrap();
        std::os::unix::fs::chown(&dir, Some(user.uid), Some(user.gid)).unwrap();
        dir
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.base);
    }
}

/// The `NOTIFY_SOCKET` of one unit, and what arrived on it.
struct NotifySocket {
    path: PathBuf,
    socket: UnixDatagram,
    messages: Vec<(Instant, String)>,
}

impl NotifySocket {
    fn bind(path: PathBuf) -> Self {
        use std::os::unix::fs::PermissionsExt;
        let _ = std::fs::remove_file(&path);
        let socket = UnixDatagram::bind(&path).unwrap();
        socket.set_nonblocking(true).unwrap();
        // Like /run/systemd/notify: any service user may send.
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o777)).unwrap();
        Self {
            path,
            socket,
            messages: Vec::new(),
        }
    }

    fn drain(&mut self) {
        let mut buffer = [0u8; 4096];
        while let Ok(n) = self.socket.recv(&mut buffer) {
            let text = String::from_utf8_lossy(&buffer[..n]).into_owned();
            for line in text.lines() {
                self.messages.push((Instant::now(), line.to_owned()));
            }
        }
    }

    fn count(&self, message: &str) -> usize {
        self.messages.iter().filter(|(_, m)| m == message).count()
    }

    /// Waits until `message` has arrived `n` times; panics with the unit's log otherwise.
    fn wait_for(&mut self, message: &str, n: usize, timeout: Duration, unit: &mut StartedUnit) {
        let start = Instant::now();
        loop {
            self.drain();
            if self.count(message) >= n {
                return;
            }
            if let Some(status) = unit.child.try_wait().ok().flatten() {
                panic!(
                    "{} exited ({status}) with {} of {n} {message}:\n{}",
                    unit.name,
                    self.count(message),
                    unit.log()
                );
            }
            assert!(
                start.elapsed() < timeout,
                "{}: {} of {n} {message} within {timeout:?}:\n{}",
                unit.name,
                self.count(message),
                unit.log()
            );
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

impl Drop for NotifySocket {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// A unit's main process, killed when dropped; stdout and stderr (the journal) in a file.
struct StartedUnit {
    name: String,
    child: Child,
    log_path: PathBuf,
    /// The capabilities it was started with: the unit's, or those standing in for a limit.
    capabilities: Vec<u32>,
}

impl StartedUnit {
    fn log(&self) -> String {
        std::fs::read_to_string(&self.log_path).unwrap_or_default()
    }

    fn wait_exit(&mut self, timeout: Duration) -> std::process::ExitStatus {
        let start = Instant::now();
        while start.elapsed() < timeout {
            if let Some(status) = self.child.try_wait().unwrap() {
                return status;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        panic!(
            "{} still running after {timeout:?}:\n{}",
            self.name,
            self.log()
        );
    }

    /// `/proc/<pid>/status` field `key` (`Uid`, `CapEff`, ...).
    fn status_field(&self, key: &str) -> String {
        let status = std::fs::read_to_string(format!("/proc/{}/status", self.child.id())).unwrap();
        status
            .lines()
            .find_map(|l| l.strip_prefix(&format!("{key}:")))
            .unwrap_or_else(|| panic!("no {key} in /proc/<pid>/status"))
            .trim()
            .to_owned()
    }
}

impl Drop for StartedUnit {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

const CAP_IPC_LOCK: u32 = 14;
const CAP_SYS_NICE: u32 = 23;
const CAP_SYS_RESOURCE: u32 = 24;

/// Whether this process holds capability `cap` (`CapEff` of /proc/self/status).
fn holds_capability(cap: u32) -> bool {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    let effective = status
        .lines()
        .find_map(|l| l.strip_prefix("CapEff:"))
        .and_then(|hex| u64::from_str_radix(hex.trim(), 16).ok())
        .unwrap_or(0);
    effective & (1 << cap) != 0
}

/// The rlimits and ambient capabilities a unit's process starts with.
///
/// systemd (PID 1, all capabilities) sets `Limit*=` as written. A test without
/// `CAP_SYS_RESOURCE` (containers drop it; this one's hard `RLIMIT_RTPRIO` is then 0) cannot
/// raise a hard limit: it sets what it can and, for the two limits the real-time set-up
/// depends on, grants the one capability that allows the same step instead, for that process
/// only: `CAP_SYS_NICE` for `LimitRTPRIO=` (SCHED_FIFO), `CAP_IPC_LOCK` for `LimitMEMLOCK=`
/// (mlockall). It says so on stderr. Any other limit out of reach fails the test.
fn limits_and_capabilities(
    unit: &str,
    settings: &ServiceSettings,
) -> (
    Vec<(libc::__rlimit_resource_t, libc::rlim_t, libc::rlim_t)>,
    Vec<u32>,
) {
    let mut capabilities = settings.ambient_capabilities.clone();
    if holds_capability(CAP_SYS_RESOURCE) {
        return (settings.limits.clone(), capabilities);
    }
    let mut limits = Vec::new();
    for &(resource, soft, hard) in &settings.limits {
        let mut current = libc::rlimit {
            rlim_cur: 0,
            rlim_max: 0,
        };
        // SAFETY: getrlimit writes one rlimit into a valid, owned struct.
        assert_eq!(unsafe { libc::getrlimit(resource, &mut current) }, 0);
        if hard <= current.rlim_max {
            limits.push((resource, soft, hard));
            continue;
        }
        let (key, substitute, cap_name) = match resource {
            libc::RLIMIT_RTPRIO => ("LimitRTPRIO", CAP_SYS_NICE, "CAP_SYS_NICE"),
            libc::RLIMIT_MEMLOCK => ("LimitMEMLOCK", CAP_IPC_LOCK, "CAP_IPC_LOCK"),
            other => panic!("{unit}: cannot raise rlimit {other} without CAP_SYS_RESOURCE"),
        };
        eprintln!(
            "{unit}: this test lacks CAP_SYS_RESOURCE, so {key}= cannot raise the hard limit \
             above {}; {cap_name} stands in for it",
            current.rlim_max
        );
        limits.push((resource, soft.min(current.rlim_max), current.rlim_max));
        if !capabilities.contains(&substitute) {
            capabilities.push(substitute);
        }
    }
    (limits, capabilities)
}

#[repr(C)]
struct CapHeader {
    version: u32,
    pid: libc::c_int,
}

#[repr(C)]
#[derive(Clone, Copy, Default)]
struct CapData {
    effective: u32,
    permitted: u32,
    inheritable: u32,
}

const LINUX_CAPABILITY_VERSION_3: u32 = 0x2008_0522;

/// Starts `settings.exec_start` (paths mapped into `staging`, then `extra_args`) the way systemd
/// starts a unit's main process: a clean environment with `NOTIFY_SOCKET`, `WATCHDOG_USEC` and
/// `WATCHDOG_PID`; the `Limit*=` rlimits and `CPUAffinity=` applied while still root; then the
/// unit's groups and user, its ambient capabilities (none otherwise: a root-to-user switch
/// drops them all) and `NoNewPrivileges=`; umask 0022; stdin from /dev/null.
fn start_unit(
    unit: &str,
    settings: &ServiceSettings,
    staging: &Staging,
    notify: &NotifySocket,
    extra_args: &[String],
) -> StartedUnit {
    use std::os::unix::process::CommandExt;

    let user =
        account(&settings.user).unwrap_or_else(|| panic!("{unit}: no user {}", settings.user));
    let gid = settings.group.as_deref().map_or(user.gid, group_id);
    let mut groups: Vec<libc::gid_t> = user.groups.clone();
    groups.extend(settings.supplementary_groups.iter().map(|g| group_id(g)));

    // SAFETY: an all-zero cpu_set_t is a valid empty set; CPU_SET writes one bit of it, for
    // ids checked below CPU_SETSIZE.
    let cpu_set = (!settings.cpu_affinity.is_empty()).then(|| unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        for &cpu in &settings.cpu_affinity {
            assert!(cpu < libc::CPU_SETSIZE as usize, "{unit}: CPU {cpu}");
            libc::CPU_SET(cpu, &mut set);
        }
        set
    });
    let (limits, capabilities) = limits_and_capabilities(unit, settings);
    let granted = capabilities.clone();
    let mut cap_data = [CapData::default(); 2];
    for &cap in &capabilities {
        let word = &mut cap_data[(cap / 32) as usize];
        let bit = 1u32 << (cap % 32);
        word.effective |= bit;
        word.permitted |= bit;
        word.inheritable |= bit;
    }
    let no_new_privileges = settings.no_new_privileges;
    let uid = user.uid;

    let mut env: Vec<(String, String)> = vec![
        ("PATH".into(), SYSTEMD_PATH.into()),
        ("HOME".into(), user.home.clone()),
        ("USER".into(), user.name.clone()),
        ("LOGNAME".into(), user.name.clone()),
        ("SHELL".into(), user.shell.clone()),
        ("NOTIFY_SOCKET".into(), notify.path.display().to_string()),
    ];
    if let Some(usec) = settings.watchdog_usec {
        env.push(("WATCHDOG_USEC".into(), usec.to_string()));
    }
    for (var, kind, dirs) in [
        ("RUNTIME_DIRECTORY", "run", &settings.runtime_directories),
        ("STATE_DIRECTORY", "state", &settings.state_directories),
    ] {
        let paths: Vec<String> = dirs
            .iter()
            .map(|d| {
                staging
                    .service_directory(kind, d, &user)
                    .display()
                    .to_string()
            })
            .collect();
        if !paths.is_empty() {
            env.push((var.into(), paths.join(":")));
        }
    }
    env.extend(settings.environment.iter().cloned());
    // Debugging aids only: how much iceoryx2 and the binaries log.
    for var in ["IOX2_LOG_LEVEL", "RUST_LOG"] {
        if let Ok(value) = std::env::var(var) {
            env.push((var.into(), value));
        }
    }

    let program = staging.map(&settings.exec_start[0]);
    let args: Vec<String> = settings.exec_start[1..]
        .iter()
        .map(|a| staging.map(a))
        .chain(extra_args.iter().cloned())
        .collect();
    let log_path = staging.base.join(format!("{unit}.log"));
    let log = std::fs::File::create(&log_path).unwrap();

    // systemd sets WATCHDOG_PID to the main process's pid, known only after the fork: a shell
    // exports its own pid and execs the service in its place, keeping that pid.
    let mut command = Command::new("/bin/sh");
    command
        .arg("-c")
        .arg("WATCHDOG_PID=$$; export WATCHDOG_PID; exec \"$0\" \"$@\"")
        .arg(&program)
        .args(&args)
        .env_clear()
        .envs(env)
        .current_dir(staging.base.join("cwd"))
        .stdin(Stdio::null())
        .stdout(log.try_clone().unwrap())
        .stderr(log);
    // SAFETY: the closure runs in the child between fork and exec. It only makes syscalls
    // (umask, setrlimit, sched_setaffinity, setgroups, setresgid, setresuid, prctl, capset)
    // on values prepared before the fork and owned by the closure, allocates nothing, takes no
    // lock, and reports failures as an `io::Error` built from errno, which does not allocate.
    // Everything is done here rather than with `CommandExt::uid`/`gid`, because std switches
    // the user before running this closure, and raising hard rlimits needs root.
    unsafe {
        command.pre_exec(move || {
            let check = |rc: libc::c_int| {
                if rc == 0 {
                    Ok(())
                } else {
                    Err(std::io::Error::last_os_error())
                }
            };
            libc::umask(0o022);
            for &(resource, soft, hard) in &limits {
                let limit = libc::rlimit {
                    rlim_cur: soft,
                    rlim_max: hard,
                };
                check(libc::setrlimit(resource, &limit))?;
            }
            if let Some(set) = &cpu_set {
                check(libc::sched_setaffinity(
                    0,
                    size_of::<libc::cpu_set_t>(),
                    set,
                ))?;
            }
            check(libc::setgroups(groups.len(), groups.as_ptr()))?;
            check(libc::setresgid(gid, gid, gid))?;
            if !capabilities.is_empty() {
                check(libc::prctl(libc::PR_SET_KEEPCAPS, 1, 0, 0, 0))?;
            }
            check(libc::setresuid(uid, uid, uid))?;
            if !capabilities.is_empty() {
                let mut header = CapHeader {
                    version: LINUX_CAPABILITY_VERSION_3,
                    pid: 0,
                };
                let rc = libc::syscall(libc::SYS_capset, &mut header, cap_data.as_ptr());
                check(rc as libc::c_int)?;
                for &cap in &capabilities {
                    check(libc::prctl(
                        libc::PR_CAP_AMBIENT,
                        libc::PR_CAP_AMBIENT_RAISE as libc::c_ulong,
                        cap as libc::c_ulong,
                        0,
                        0,
                    ))?;
                }
            }
            if no_new_privileges {
                check(libc::prctl(libc::PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0))?;
            }
            Ok(())
        });
    }
    let child = command
        .spawn()
        .unwrap_or_else(|e| panic!("{unit}: cannot start {program}: {e}"));
    StartedUnit {
        name: unit.to_owned(),
        child,
        log_path,
        capabilities: granted,
    }
}

fn read_unit(unit: &str) -> ServiceSettings {
    let text = std::fs::read_to_string(repo_root().join("deploy/systemd").join(unit)).unwrap();
    ServiceSettings::parse(unit, &text)
}

#[test]
fn units_grant_no_capabilities_only_rt_limits() {
    for unit in UNITS {
        let settings = read_unit(unit);
        assert!(
            settings.ambient_capabilities.is_empty(),
            "{unit}: LimitRTPRIO= and LimitMEMLOCK= are enough for SCHED_FIFO and mlockall"
        );
        assert_eq!(settings.user, SERVICE_USER, "{unit}");
        assert!(settings.no_new_privileges, "{unit}");
    }
}

#[test]
fn shipped_iceoryx2_config_roots_iceoryx2_in_the_units_runtime_directory() {
    use iceoryx2::prelude::SemanticString as _;
    let path = repo_root().join("deploy/iceoryx2/iceoryx2.toml");
    let file = iceoryx2::prelude::FilePath::new(path.to_str().unwrap().as_bytes()).unwrap();
    let config = iceoryx2::config::Config::from_file(&file)
        .unwrap_or_else(|e| panic!("{}: {e:?}", path.display()));
    let root = config.global.root_path().to_string();
    for unit in UNITS {
        let settings = read_unit(unit);
        assert!(
            settings
                .runtime_directories
                .iter()
                .any(|d| root.starts_with(&format!("/run/{d}/"))),
            "{unit}: iceoryx2's root-path {root} is not in its RuntimeDirectory="
        );
    }
}

#[test]
fn both_units_start_as_shipped_send_ready_and_ping_their_watchdogs() {
    let _machine = auvms_tests::machine_alone();
    const TEST: &str = "units";
    if !running_as_root_or_skip(TEST) {
        return;
    }
    let user = ensure_service_user(SERVICE_USER);
    let plant = read_unit("auvms-plant.service");
    let controller = read_unit("auvms-controller.service");
    let staging = Staging::new(TEST);
    let prefix = format!("test-{TEST}-{}", std::process::id());
    let output_dir = staging
        .base
        .join("state")
        .join(&controller.state_directories[0]);

    // The shipped udev rule's effect, for the length of the test (no udev daemon in CI).
    let _device_turn = DEVICE.lock().unwrap_or_else(|e| e.into_inner());
    let device = RestoreOwnership::save(Path::new(CPU_DMA_LATENCY));
    let (group, mode) = udev_rule_group_and_mode();
    device.set(group_id(&group), mode);

    // systemd's order: the plant first (Before=auvms-controller.service), then the controller.
    let mut plant_notify = NotifySocket::bind(staging.base.join("plant.notify"));
    let mut plant_unit = start_unit(
        "auvms-plant.service",
        &plant,
        &staging,
        &plant_notify,
        &[
            "--prefix".into(),
            prefix.clone(),
            "--duration-s".into(),
            PLANT_RUN_S.to_string(),
        ],
    );
    plant_notify.wait_for("READY=1", 1, READY_TIMEOUT, &mut plant_unit);

    let mut controller_notify = NotifySocket::bind(staging.base.join("controller.notify"));
    let mut controller_unit = start_unit(
        "auvms-controller.service",
        &controller,
        &staging,
        &controller_notify,
        &[
            "--prefix".into(),
            prefix.clone(),
            "--output-dir".into(),
            output_dir.display().to_string(),
        ],
    );
    controller_notify.wait_for("READY=1", 1, READY_TIMEOUT, &mut controller_unit);

    // Both run as the service user, with no capability but those the test had to grant.
    for unit in [&plant_unit, &controller_unit] {
        let uid = user.uid.to_string();
        let ids = unit.status_field("Uid");
        assert!(
            ids.split_whitespace().all(|id| id == uid),
            "{}: Uid {ids}",
            unit.name
        );
        let expected = unit.capabilities.iter().fold(0u64, |m, &c| m | 1 << c);
        assert_eq!(
            unit.status_field("CapEff"),
            format!("{expected:016x}"),
            "{}",
            unit.name
        );
    }

    let watchdog_wait = Duration::from_micros(plant.watchdog_usec.unwrap())
        * MIN_WATCHDOG_PINGS as u32
        + Duration::from_secs(1);
    plant_notify.wait_for(
        "WATCHDOG=1",
        MIN_WATCHDOG_PINGS,
        watchdog_wait,
        &mut plant_unit,
    );
    controller_notify.wait_for(
        "WATCHDOG=1",
        MIN_WATCHDOG_PINGS,
        watchdog_wait,
        &mut controller_unit,
    );

    // The plant's run ends; the controller served it and wrote its timing files.
    let status =
        plant_unit.wait_exit(Duration::from_secs_f64(PLANT_RUN_S) + Duration::from_secs(10));
    assert!(status.success(), "plant: {status}\n{}", plant_unit.log());
    let start = Instant::now();
    let timing = loop {
        let found = std::fs::read_dir(&output_dir)
            .into_iter()
            .flatten()
            .flatten()
            .map(|e| e.path().join("timing.json"))
            .find(|p| p.exists());
        if let Some(path) = found {
            break path;
        }
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "the controller wrote no run into {}:\n{}",
            output_dir.display(),
            controller_unit.log()
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    // SAFETY: kill(2) on our own child's pid; it has not been reaped yet.
    unsafe { libc::kill(controller_unit.child.id() as libc::pid_t, libc::SIGTERM) };
    let status = controller_unit.wait_exit(Duration::from_secs(5));
    assert!(
        status.success(),
        "controller: {status}\n{}",
        controller_unit.log()
    );

    // The real-time set-up was complete in both, under the unit's limits alone.
    for unit in [&plant_unit, &controller_unit] {
        let log = unit.log();
        assert!(
            log.contains("real-time set-up: SCHED_FIFO priority 80")
                && log.contains("mlockall on, cpu_dma_latency held at 0"),
            "{}: incomplete real-time set-up:\n{log}",
            unit.name
        );
        assert!(!log.contains("step skipped"), "{}:\n{log}", unit.name);
    }
    assert!(
        std::fs::read_to_string(&timing)
            .unwrap()
            .contains("round_trip"),
        "{}",
        timing.display()
    );
}

#[test]
fn without_the_udev_rule_the_controller_needs_require_cpu_dma_latency_false() {
    const TEST: &str = "nodma";
    if !running_as_root_or_skip(TEST) {
        return;
    }
    ensure_service_user(SERVICE_USER);
    let controller = read_unit("auvms-controller.service");
    let staging = Staging::new(TEST);
    let prefix = format!("test-{TEST}-{}", std::process::id());
    let output_dir = staging
        .base
        .join("state")
        .join(&controller.state_directories[0]);
    let args = [
        "--prefix".to_owned(),
        prefix,
        "--output-dir".to_owned(),
        output_dir.display().to_string(),
    ];

    // A host without the rule: the kernel's root:root 0600.
    let _device_turn = DEVICE.lock().unwrap_or_else(|e| e.into_inner());
    let device = RestoreOwnership::save(Path::new(CPU_DMA_LATENCY));
    device.set(0, 0o600);

    let notify = NotifySocket::bind(staging.base.join("refused.notify"));
    let mut refused = start_unit(
        "auvms-controller.service",
        &controller,
        &staging,
        &notify,
        &args,
    );
    let status = refused.wait_exit(READY_TIMEOUT);
    assert_eq!(status.code(), Some(2), "{}", refused.log());
    assert!(
        refused
            .log()
            .contains("/dev/cpu_dma_latency: Permission denied"),
        "{}",
        refused.log()
    );

    // The documented setting: the hold becomes a warning, the rest stays required.
    let config = staging.root.join("etc/auvms/controller.toml");
    let text = std::fs::read_to_string(&config).unwrap();
    let relaxed = text.replace(
        "require_cpu_dma_latency = true",
        "require_cpu_dma_latency = false",
    );
    assert_ne!(
        text, relaxed,
        "the shipped controller.toml does not set require_cpu_dma_latency"
    );
    std::fs::write(&config, relaxed).unwrap();
    let mut notify = NotifySocket::bind(staging.base.join("warned.notify"));
    let mut warned = start_unit(
        "auvms-controller.service",
        &controller,
        &staging,
        &notify,
        &args,
    );
    notify.wait_for("READY=1", 1, READY_TIMEOUT, &mut warned);
    let log = warned.log();
    assert!(
        log.contains("rt.require_cpu_dma_latency = false") && log.contains("Permission denied"),
        "{log}"
    );
    assert!(log.contains("cpu_dma_latency not held"), "{log}");
}
