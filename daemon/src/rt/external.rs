//! A reference from outside the controller (`reference_source = "external"`): the newest
//! [`ExternalReference`] a reference source (`auvms-ros2`) publishes, checked, held and
//! approached at a bounded rate.
//!
//! ```text
//! every tick, before the law steps:
//!     offer:   the newest message, if one came: refused when its header is another build's,
//!              a channel it sets is not finite or lies beyond [external_reference]'s bounds
//!              (counted `rejected`), or it is older than `stale_after_ms` already (`late`);
//!              else its channels become the target (`accepted`), Euler angles unwrapped to
//!              the turn nearest the setpoint
//!     advance: the setpoint moves towards the target by at most `max_rate[i]` per second on
//!              each channel; its velocity is that step over the period, its acceleration zero
//!     stale:   no accepted message for `stale_after_ms`: the target is held, the tick counted
//!              `stale_ticks`, the first such tick an entry (`stale_entries`)
//! ```
//!
//! A run starts with the target and the setpoint at the run's first measured state, so that
//! before any reference arrives the controller holds the vehicle where it was. Nothing here
//! allocates, logs or reads a clock: the loop hands in the time and posts what is to be logged.

use auvms_config::{check_range, ConfigError};
use auvms_control::reference::ReferenceSample;
use ipc_types::{ExternalReference, HeaderError, ALL_FRESH, CHANNELS};
use serde::{Deserialize, Serialize};

/// The bounds, rates and staleness of an external reference (`[external_reference]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExternalReferenceConfig {
    /// No accepted reference for this long: the last one is held and counted stale; a
    /// message older than this when it arrives is dropped (`late`). Default 500; allowed
    /// [10, 60000] ms.
    pub stale_after_ms: u64,
    /// The setpoint's fastest approach to a new reference per channel: m/s for x, y, z; rad/s
    /// for the Euler angles and the joints. Allowed (0, 10] each.
    pub max_rate: [f64; CHANNELS],
    /// The box a hull position must lie in, NED m (x, y, z). Allowed: finite, min < max.
    pub position_min_m: [f64; 3],
    pub position_max_m: [f64; 3],
    /// The largest roll and pitch, `|phi|`, `|theta|` rad. Allowed (0, 1.5].
    pub max_tilt_rad: f64,
    /// The arm's joint limits, rad (the nominal model states none). Allowed: finite,
    /// min < max.
    pub joint_min_rad: [f64; 3],
    pub joint_max_rad: [f64; 3],
}

impl Default for ExternalReferenceConfig {
    fn default() -> Self {
        Self {
            stale_after_ms: 500,
            max_rate: [0.2, 0.2, 0.2, 0.1, 0.1, 0.3, 0.3, 0.3, 0.3],
            position_min_m: [-100.0, -100.0, -100.0],
            position_max_m: [100.0, 100.0, 100.0],
            max_tilt_rad: 0.5,
            joint_min_rad: [-std::f64::consts::PI; 3],
            joint_max_rad: [std::f64::consts::PI; 3],
        }
    }
}

fn check_interval(
    table: &str,
    name: &str,
    min: &[f64; 3],
    max: &[f64; 3],
) -> Result<(), ConfigError> {
    for i in 0..3 {
        check_range(
            &format!("{table}.{name}_min{}[{i}]", unit(name)),
            min[i],
            -1e6,
            1e6,
        )?;
        if !(max[i].is_finite() && max[i] > min[i] && max[i] <= 1e6) {
            return Err(ConfigError::invalid(
                format!("{table}.{name}_max{}[{i}]", unit(name)),
                max[i],
                format!(
                    "allowed: a finite number above {name}_min{}[{i}] = {}",
                    unit(name),
                    min[i]
                ),
            ));
        }
    }
    Ok(())
}

fn unit(name: &str) -> &'static str {
    if name == "position" {
        "_m"
    } else {
        "_rad"
    }
}

impl ExternalReferenceConfig {
    /// Every key in range; the error names `table.key[i]`, the value and the range.
    pub fn validate(&self, table: &str) -> Result<(), ConfigError> {
        check_range(
            &format!("{table}.stale_after_ms"),
            self.stale_after_ms as f64,
            10.0,
            60_000.0,
        )?;
        for (i, &rate) in self.max_rate.iter().enumerate() {
            auvms_config::check_positive(&format!("{table}.max_rate[{i}]"), rate, 10.0)?;
        }
        auvms_config::check_positive(&format!("{table}.max_tilt_rad"), self.max_tilt_rad, 1.5)?;
        check_interval(
            table,
            "position",
            &self.position_min_m,
            &self.position_max_m,
        )?;
        check_interval(table, "joint", &self.joint_min_rad, &self.joint_max_rad)
    }
}

/// Why a reference message was refused.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum ReferenceRejection {
    #[error(transparent)]
    Header(#[from] HeaderError),
    #[error("channel mask {0:#x} names channels beyond the nine")]
    Mask(u32),
    #[error("channel {channel} is not finite")]
    NonFinite { channel: usize },
    #[error("channel {channel} = {value} lies outside [{min}, {max}]")]
    OutOfBounds {
        channel: usize,
        value: f64,
        min: f64,
        max: f64,
    },
}

/// What became of a message offered.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Offer {
    Accepted,
    Rejected(ReferenceRejection),
    /// Older than `stale_after_ms` when it came, `age_ns` old.
    Late {
        age_ns: u64,
    },
}

/// An external reference's counts over a run (`summary.json`, `external_reference`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct ReferenceCounters {
    /// Messages taken as the target.
    pub accepted: u64,
    /// Messages refused (another build's header, a non-finite value, beyond the bounds).
    pub rejected: u64,
    /// Messages older than `stale_after_ms` when they came, dropped.
    pub late: u64,
    /// Ticks on which no reference had been accepted for `stale_after_ms` (before the first
    /// one too): the target held.
    pub stale_ticks: u64,
    /// Times the reference went stale after having been fresh.
    pub stale_entries: u64,
    /// What the publisher last reported dropping itself (bad encoding, wrong frame, ...),
    /// counted since it started.
    pub dropped_at_source: u64,
}

/// The wrap of `angle` into `(-pi, pi]`.
fn wrap_pi(angle: f64) -> f64 {
    let turn = std::f64::consts::TAU;
    let wrapped = angle - turn * (angle / turn).round();
    if wrapped <= -std::f64::consts::PI {
        wrapped + turn
    } else {
        wrapped
    }
}

/// The tracker of an external reference: target, rate-limited setpoint, staleness.
#[derive(Debug, Clone)]
pub struct ExternalSetpoint {
    config: ExternalReferenceConfig,
    stale_ns: u64,
    /// The setpoint's largest step per tick, per channel.
    max_step: [f64; CHANNELS],
    period_s: f64,
    target: [f64; CHANNELS],
    sample: ReferenceSample,
    /// Publish time of the last accepted message.
    last_accepted_ns: Option<u64>,
    stale: bool,
}

impl ExternalSetpoint {
    /// A tracker of `config` on a loop of `period_ns`.
    pub fn new(config: &ExternalReferenceConfig, period_ns: u64) -> Self {
        let period_s = period_ns as f64 * 1e-9;
        Self {
            config: config.clone(),
            stale_ns: config.stale_after_ms * 1_000_000,
            max_step: std::array::from_fn(|i| config.max_rate[i] * period_s),
            period_s,
            target: [0.0; CHANNELS],
            sample: ReferenceSample::default(),
            last_accepted_ns: None,
            stale: true,
        }
    }

    /// A run starts at the measured `q`: target and setpoint there, at rest, stale until a
    /// reference comes.
    pub fn start_run(&mut self, q: &[f64; CHANNELS]) {
        self.target = *q;
        self.sample = ReferenceSample {
            pos: *q,
            ..ReferenceSample::default()
        };
        self.last_accepted_ns = None;
        self.stale = true;
    }

    /// The bounds of channel `i`, if it has any (yaw has none: it is unwrapped).
    fn bounds(&self, i: usize) -> Option<(f64, f64)> {
        let c = &self.config;
        match i {
            0..3 => Some((c.position_min_m[i], c.position_max_m[i])),
            3 | 4 => Some((-c.max_tilt_rad, c.max_tilt_rad)),
            6..CHANNELS => Some((c.joint_min_rad[i - 6], c.joint_max_rad[i - 6])),
            _ => None,
        }
    }

    fn check(&self, message: &ExternalReference) -> Result<(), ReferenceRejection> {
        message.header.check::<ExternalReference>()?;
        if message.channel_mask & !ALL_FRESH != 0 {
            return Err(ReferenceRejection::Mask(message.channel_mask));
        }
        for (channel, &value) in message.q.iter().enumerate() {
            if message.channel_mask & (1 << channel) == 0 {
                continue;
            }
            if !value.is_finite() {
                return Err(ReferenceRejection::NonFinite { channel });
            }
            match self.bounds(channel) {
                Some((min, max)) if !(min..=max).contains(&value) => {
                    return Err(ReferenceRejection::OutOfBounds {
                        channel,
                        value,
                        min,
                        max,
                    })
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// Takes `message`, received at `now_ns` (`CLOCK_MONOTONIC`), counting what became of it.
    pub fn offer(
        &mut self,
        message: &ExternalReference,
        now_ns: u64,
        counters: &mut ReferenceCounters,
    ) -> Offer {
        if message.header.check::<ExternalReference>().is_ok() {
            counters.dropped_at_source = message.dropped_at_source;
        }
        if let Err(rejection) = self.check(message) {
            counters.rejected += 1;
            return Offer::Rejected(rejection);
        }
        let age_ns = now_ns.saturating_sub(message.header.publish_time_ns);
        if age_ns > self.stale_ns {
            counters.late += 1;
            return Offer::Late { age_ns };
        }
        for (i, target) in self.target.iter_mut().enumerate() {
            if message.channel_mask & (1 << i) == 0 {
                continue;
            }
            *target = if (3..6).contains(&i) {
                // The turn nearest the setpoint: a heading of -179 deg after +179 deg is a
                // 2 deg turn, not 358.
                self.sample.pos[i] + wrap_pi(message.q[i] - self.sample.pos[i])
            } else {
                message.q[i]
            };
        }
        counters.accepted += 1;
        self.last_accepted_ns = Some(message.header.publish_time_ns);
        Offer::Accepted
    }

    /// The tick at `now_ns`: the setpoint one bounded step nearer the target; counts a stale
    /// tick. Returns the reference the law tracks, and whether the reference went stale at
    /// this tick.
    pub fn advance(
        &mut self,
        now_ns: u64,
        counters: &mut ReferenceCounters,
    ) -> (ReferenceSample, bool) {
        let stale = self
            .last_accepted_ns
            .is_none_or(|at| now_ns.saturating_sub(at) > self.stale_ns);
        let entered = stale && !self.stale;
        if stale {
            counters.stale_ticks += 1;
        }
        if entered {
            counters.stale_entries += 1;
        }
        self.stale = stale;
        for i in 0..CHANNELS {
            let step =
                (self.target[i] - self.sample.pos[i]).clamp(-self.max_step[i], self.max_step[i]);
            self.sample.pos[i] += step;
            self.sample.vel[i] = step / self.period_s;
            self.sample.acc[i] = 0.0;
        }
        (self.sample, entered)
    }

    /// `stale_after_ms`, for the log.
    pub fn stale_after_ms(&self) -> u64 {
        self.config.stale_after_ms
    }

    /// The target the setpoint moves towards.
    pub fn target(&self) -> &[f64; CHANNELS] {
        &self.target
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PERIOD_NS: u64 = 1_000_000;
    const MS: u64 = 1_000_000;

    fn tracker() -> ExternalSetpoint {
        let mut t = ExternalSetpoint::new(&ExternalReferenceConfig::default(), PERIOD_NS);
        t.start_run(&[0.0, 0.0, 1.0, 0.0, 0.0, 3.0, 0.1, 0.2, 0.3]);
        t
    }

    fn hull(q: [f64; 6], at_ns: u64) -> ExternalReference {
        let mut full = [0.0; CHANNELS];
        full[..6].copy_from_slice(&q);
        ExternalReference::new(7, 1, at_ns, full, 0b11_1111)
    }

    #[test]
    fn before_any_reference_the_first_state_is_held_and_counted_stale() {
        let mut t = tracker();
        let mut c = ReferenceCounters::default();
        for k in 0..5 {
            let (r, entered) = t.advance(k * MS, &mut c);
            assert_eq!(r.pos, [0.0, 0.0, 1.0, 0.0, 0.0, 3.0, 0.1, 0.2, 0.3]);
            assert_eq!(r.vel, [0.0; CHANNELS]);
            assert!(!entered, "stale from the start is no entry");
        }
        assert_eq!(c.stale_ticks, 5);
        assert_eq!(c.stale_entries, 0);
    }

    #[test]
    fn a_step_is_approached_at_the_channels_rate_and_then_held() {
        let mut t = tracker();
        let mut c = ReferenceCounters::default();
        assert_eq!(
            t.offer(&hull([1.0, -0.0001, 1.0, 0.0, 0.0, 3.0], 0), 0, &mut c),
            Offer::Accepted
        );
        let (r, _) = t.advance(MS, &mut c);
        // 0.2 m/s for 1 ms on x; y's small step is taken whole; the arm is held.
        assert!((r.pos[0] - 2e-4).abs() < 1e-15 && (r.vel[0] - 0.2).abs() < 1e-9);
        assert!((r.pos[1] + 0.0001).abs() < 1e-15);
        assert_eq!(&r.pos[6..], &[0.1, 0.2, 0.3]);
        let mut last = r;
        for k in 2..=6000 {
            last = t.advance(k * MS, &mut c).0;
        }
        assert!((last.pos[0] - 1.0).abs() < 1e-12 && last.vel[0] == 0.0);
        assert_eq!(c.accepted, 1);
    }

    #[test]
    fn bad_messages_are_counted_and_the_target_is_held() {
        let mut t = tracker();
        let mut c = ReferenceCounters::default();
        t.offer(&hull([2.0, 0.0, 1.0, 0.0, 0.0, 3.0], 0), 0, &mut c);
        let nan = hull([f64::NAN, 0.0, 1.0, 0.0, 0.0, 3.0], 0);
        assert_eq!(
            t.offer(&nan, 0, &mut c),
            Offer::Rejected(ReferenceRejection::NonFinite { channel: 0 })
        );
        let deep = hull([2.0, 0.0, 150.0, 0.0, 0.0, 3.0], 0);
        assert!(matches!(
            t.offer(&deep, 0, &mut c),
            Offer::Rejected(ReferenceRejection::OutOfBounds { channel: 2, .. })
        ));
        let rolled = hull([2.0, 0.0, 1.0, 0.6, 0.0, 3.0], 0);
        assert!(matches!(
            t.offer(&rolled, 0, &mut c),
            Offer::Rejected(ReferenceRejection::OutOfBounds { channel: 3, .. })
        ));
        let mut foreign = hull([2.0, 0.0, 1.0, 0.0, 0.0, 3.0], 0);
        foreign.header.protocol_version += 1;
        assert!(matches!(
            t.offer(&foreign, 0, &mut c),
            Offer::Rejected(ReferenceRejection::Header(_))
        ));
        let mut wide = hull([2.0, 0.0, 1.0, 0.0, 0.0, 3.0], 0);
        wide.channel_mask = 1 << 9;
        assert!(matches!(
            t.offer(&wide, 0, &mut c),
            Offer::Rejected(ReferenceRejection::Mask(_))
        ));
        let mut arm = ExternalReference::new(7, 2, 0, [0.0; CHANNELS], 0b1_1100_0000);
        arm.q[7] = 4.0;
        // What the publisher dropped itself is taken from any message of this build.
        arm.dropped_at_source = 4;
        assert!(matches!(
            t.offer(&arm, 0, &mut c),
            Offer::Rejected(ReferenceRejection::OutOfBounds { channel: 7, .. })
        ));
        assert_eq!((c.accepted, c.rejected, c.dropped_at_source), (1, 6, 4));
        assert_eq!(t.target()[0], 2.0);
        assert_eq!(t.target()[2], 1.0);
    }

    #[test]
    fn a_message_older_than_the_stale_time_is_dropped_as_late() {
        let mut t = tracker();
        let mut c = ReferenceCounters::default();
        let old = hull([2.0, 0.0, 1.0, 0.0, 0.0, 3.0], 0);
        assert_eq!(
            t.offer(&old, 501 * MS, &mut c),
            Offer::Late { age_ns: 501 * MS }
        );
        assert_eq!((c.late, c.accepted), (1, 0));
        assert_eq!(t.target()[0], 0.0);
    }

    #[test]
    fn the_reference_goes_stale_once_messages_stop_and_is_held() {
        let mut t = tracker();
        let mut c = ReferenceCounters::default();
        t.offer(
            &hull([0.05, 0.0, 1.0, 0.0, 0.0, 3.0], 10 * MS),
            10 * MS,
            &mut c,
        );
        let mut entries = 0;
        for k in 11..=1000 {
            let (r, entered) = t.advance(k * MS, &mut c);
            entries += u32::from(entered);
            if k > 600 {
                assert_eq!(r.pos[0], 0.05, "held at tick {k}");
            }
        }
        // Fresh up to 510 ms (500 ms after the message), stale from 511 on.
        assert_eq!(c.stale_ticks, 1000 - 510);
        assert_eq!((entries, c.stale_entries), (1, 1));
    }

    #[test]
    fn headings_are_unwrapped_to_the_nearest_turn() {
        let mut t = tracker();
        let mut c = ReferenceCounters::default();
        // Setpoint heading 3.0 rad; -3.0 rad is 0.28 rad further on, not 6 rad back.
        t.offer(&hull([0.0, 0.0, 1.0, 0.0, 0.0, -3.0], 0), 0, &mut c);
        let expected = 3.0 + (std::f64::consts::TAU - 6.0);
        assert!(
            (t.target()[5] - expected).abs() < 1e-12,
            "{}",
            t.target()[5]
        );
        let (r, _) = t.advance(MS, &mut c);
        assert!(r.pos[5] > 3.0, "turning the short way: {}", r.pos[5]);
        assert_eq!(wrap_pi(std::f64::consts::PI), std::f64::consts::PI);
        assert_eq!(wrap_pi(-std::f64::consts::PI), std::f64::consts::PI);
    }

    #[test]
    fn keys_out_of_range_are_named_with_their_range() {
        let mut bad = ExternalReferenceConfig::default();
        bad.max_rate[4] = 0.0;
        let error = bad.validate("external_reference").unwrap_err().to_string();
        assert!(error.contains("external_reference.max_rate[4]"), "{error}");
        let mut flipped = ExternalReferenceConfig::default();
        flipped.position_max_m[2] = -200.0;
        let error = flipped
            .validate("external_reference")
            .unwrap_err()
            .to_string();
        assert!(
            error.contains("external_reference.position_max_m[2]") && error.contains("-100"),
            "{error}"
        );
        let slow = ExternalReferenceConfig {
            stale_after_ms: 5,
            ..ExternalReferenceConfig::default()
        };
        let error = slow.validate("external_reference").unwrap_err().to_string();
        assert!(
            error.contains("stale_after_ms") && error.contains("[10, 60000]"),
            "{error}"
        );
        assert!(ExternalReferenceConfig::default()
            .validate("external_reference")
            .is_ok());
    }
}
