//! The control service of a running controller, `{prefix}/controller/control` (iceoryx2
//! request-response): an operator asks for its status, switches its law, or sets one of a few
//! live settings (`auvms ctl`). One fixed-size request, one fixed-size response, no heap.

use iceoryx2::prelude::ZeroCopySend;

use crate::messages::Header;

/// A control law, as the wire names it (the controller's `ControllerKind`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum LawId {
    Fsmadrc = 0,
    Smadrc = 1,
    Ladrc = 2,
    Pid = 3,
    Cflc = 4,
    CtPid = 5,
}

impl LawId {
    pub const ALL: [LawId; 6] = [
        Self::Fsmadrc,
        Self::Smadrc,
        Self::Ladrc,
        Self::Pid,
        Self::Cflc,
        Self::CtPid,
    ];

    pub fn from_u32(value: u32) -> Option<Self> {
        Self::ALL.into_iter().find(|l| *l as u32 == value)
    }

    /// The name used in configs, telemetry and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Fsmadrc => "fsmadrc",
            Self::Smadrc => "smadrc",
            Self::Ladrc => "ladrc",
            Self::Pid => "pid",
            Self::Cflc => "cflc",
            Self::CtPid => "ctpid",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|l| l.name() == name)
    }
}

/// What a request asks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum ControlOp {
    /// Report only.
    Status = 0,
    /// Switch to `law` (bumpless, at the next fresh state).
    Switch = 1,
    /// Set the live setting `key` to `value`.
    Set = 2,
}

impl ControlOp {
    pub fn from_u32(value: u32) -> Option<Self> {
        [Self::Status, Self::Switch, Self::Set]
            .into_iter()
            .find(|op| *op as u32 == value)
    }
}

/// How a request went.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum ControlStatus {
    Ok = 0,
    /// No law of that id; nothing changed.
    UnknownLaw = 1,
    /// No live setting of that name; nothing changed.
    UnknownKey = 2,
    /// The value is out of the setting's range; nothing changed.
    BadValue = 3,
    /// The operation or the message is not understood; nothing changed.
    BadRequest = 4,
}

impl ControlStatus {
    pub fn from_u32(value: u32) -> Option<Self> {
        [
            Self::Ok,
            Self::UnknownLaw,
            Self::UnknownKey,
            Self::BadValue,
            Self::BadRequest,
        ]
        .into_iter()
        .find(|s| *s as u32 == value)
    }
}

/// Longest setting name.
pub const KEY_LEN: usize = 32;
/// Longest message text in a response.
pub const MESSAGE_LEN: usize = 160;

/// Text in a fixed zero-padded buffer: the first `N` bytes of `text`, cut at a character
/// boundary.
pub fn fixed_text<const N: usize>(text: &str) -> [u8; N] {
    let mut out = [0u8; N];
    let mut end = text.len().min(N);
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    out[..end].copy_from_slice(&text.as_bytes()[..end]);
    out
}

/// The text in a zero-padded buffer (up to the first zero; invalid UTF-8 cut off).
pub fn text_of(bytes: &[u8]) -> &str {
    let end = bytes.iter().position(|&b| b == 0).unwrap_or(bytes.len());
    match std::str::from_utf8(&bytes[..end]) {
        Ok(text) => text,
        Err(e) => std::str::from_utf8(&bytes[..e.valid_up_to()]).unwrap_or_default(),
    }
}

/// A request to the controller.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("auvms::ControlRequest.v5")]
#[repr(C)]
pub struct ControlRequest {
    /// `run_id` 0 (a request belongs to no run); `seq` numbers the client's requests.
    pub header: Header,
    /// [`ControlOp`] as `u32`.
    pub op: u32,
    /// [`LawId`] as `u32`, for [`ControlOp::Switch`].
    pub law: u32,
    /// The setting's name, zero-padded, for [`ControlOp::Set`].
    pub key: [u8; KEY_LEN],
    /// The setting's new value, for [`ControlOp::Set`].
    pub value: f64,
}

impl Default for ControlRequest {
    fn default() -> Self {
        Self {
            header: Header::new::<Self>(0, 0, 0),
            op: ControlOp::Status as u32,
            law: 0,
            key: [0; KEY_LEN],
            value: 0.0,
        }
    }
}

impl ControlRequest {
    pub fn status(seq: u64) -> Self {
        Self {
            header: Header::new::<Self>(0, seq, 0),
            ..Self::default()
        }
    }

    pub fn switch(seq: u64, law: LawId) -> Self {
        Self {
            op: ControlOp::Switch as u32,
            law: law as u32,
            ..Self::status(seq)
        }
    }

    pub fn set(seq: u64, key: &str, value: f64) -> Self {
        Self {
            op: ControlOp::Set as u32,
            key: fixed_text(key),
            value,
            ..Self::status(seq)
        }
    }
}

/// The controller's answer: how the request went and where the controller stands after it.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("auvms::ControlResponse.v5")]
#[repr(C)]
pub struct ControlResponse {
    /// `run_id` of the run being served (0 between runs); `seq` echoes the request's.
    pub header: Header,
    /// [`ControlStatus`] as `u32`.
    pub status: u32,
    /// The law that runs after this request ([`LawId`] as `u32`; after a switch, the law
    /// that takes over at the next fresh state).
    pub law: u32,
    /// 1 while a run is being served.
    pub live: u32,
    /// 1 while the controller is SAFE.
    pub safe: u32,
    /// The controller's tick within the run.
    pub tick: u64,
    /// Law switches that took effect so far in the run.
    pub law_switches: u64,
    /// The live setting `stale_after_ticks`.
    pub stale_after_ticks: u64,
    /// The run's counters so far (as in the run's `summary.json`).
    pub ticks: u64,
    pub missed_deadlines: u64,
    pub stale_ticks: u64,
    pub safe_ticks: u64,
    pub safe_entries: u64,
    pub rejected_states: u64,
    pub clamped_commands: u64,
    pub non_finite_commands: u64,
    /// What happened, or what was wrong, as zero-padded UTF-8.
    pub message: [u8; MESSAGE_LEN],
}

impl Default for ControlResponse {
    fn default() -> Self {
        Self {
            header: Header::new::<Self>(0, 0, 0),
            status: ControlStatus::Ok as u32,
            law: 0,
            live: 0,
            safe: 0,
            tick: 0,
            law_switches: 0,
            stale_after_ticks: 0,
            ticks: 0,
            missed_deadlines: 0,
            stale_ticks: 0,
            safe_ticks: 0,
            safe_entries: 0,
            rejected_states: 0,
            clamped_commands: 0,
            non_finite_commands: 0,
            message: [0; MESSAGE_LEN],
        }
    }
}

impl ControlResponse {
    pub fn message(&self) -> &str {
        text_of(&self.message)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_round_trips_and_is_cut_at_a_character_boundary() {
        let buffer: [u8; 8] = fixed_text("stale_after_ticks");
        assert_eq!(text_of(&buffer), "stale_af");
        let buffer: [u8; 4] = fixed_text("aé€");
        assert_eq!(text_of(&buffer), "aé");
    }

    #[test]
    fn laws_are_named_both_ways() {
        for law in LawId::ALL {
            assert_eq!(LawId::from_name(law.name()), Some(law));
            assert_eq!(LawId::from_u32(law as u32), Some(law));
        }
        assert_eq!(LawId::from_name("pd"), None);
    }
}
