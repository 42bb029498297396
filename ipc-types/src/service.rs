//! Service names.
//!
//! Every service of one deployment shares a prefix, so several deployments (or parallel tests)
//! on one machine never see each other: `{prefix}/plant/state`, `{prefix}/controller/command`,
//! `{prefix}/controller/telemetry`, and the event services that wake the peers.

/// Why a prefix is refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ServiceNameError {
    #[error(
        "service prefix is empty (allowed: 1 to {MAX_PREFIX_LEN} characters of [A-Za-z0-9_.-/])"
    )]
    Empty,
    #[error("service prefix {prefix:?} is longer than {MAX_PREFIX_LEN} characters")]
    TooLong { prefix: String },
    #[error("service prefix {prefix:?} contains {bad:?} (allowed: [A-Za-z0-9_.-/], not starting or ending with '/')")]
    BadCharacter { prefix: String, bad: char },
}

/// Longest accepted prefix; iceoryx2 service names are bounded, and the longest suffix below
/// must still fit.
pub const MAX_PREFIX_LEN: usize = 160;

/// The names of one deployment's services.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceNames {
    prefix: String,
}

impl ServiceNames {
    pub fn new(prefix: &str) -> Result<Self, ServiceNameError> {
        if prefix.is_empty() {
            return Err(ServiceNameError::Empty);
        }
        if prefix.len() > MAX_PREFIX_LEN {
            return Err(ServiceNameError::TooLong {
                prefix: prefix.to_owned(),
            });
        }
        let allowed = |c: char| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.' | '/');
        if let Some(bad) = prefix.chars().find(|&c| !allowed(c)) {
            return Err(ServiceNameError::BadCharacter {
                prefix: prefix.to_owned(),
                bad,
            });
        }
        if prefix.starts_with('/') || prefix.ends_with('/') {
            return Err(ServiceNameError::BadCharacter {
                prefix: prefix.to_owned(),
                bad: '/',
            });
        }
        Ok(Self {
            prefix: prefix.to_owned(),
        })
    }

    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// Publish-subscribe: [`crate::PlantState`], plant to controller.
    pub fn plant_state(&self) -> String {
        format!("{}/plant/state", self.prefix)
    }

    /// Event: the plant published a state.
    pub fn plant_state_event(&self) -> String {
        format!("{}/plant/state/event", self.prefix)
    }

    /// Publish-subscribe: [`crate::ControlCommand`], controller to plant.
    pub fn controller_command(&self) -> String {
        format!("{}/controller/command", self.prefix)
    }

    /// Event: the controller published a command.
    pub fn controller_command_event(&self) -> String {
        format!("{}/controller/command/event", self.prefix)
    }

    /// Request-response: [`crate::ControlRequest`] to the controller, [`crate::ControlResponse`]
    /// back (`auvms ctl`).
    pub fn controller_control(&self) -> String {
        format!("{}/controller/control", self.prefix)
    }

    /// Publish-subscribe: [`crate::Telemetry`], controller to recorders.
    pub fn controller_telemetry(&self) -> String {
        format!("{}/controller/telemetry", self.prefix)
    }

    /// Publish-subscribe: [`crate::ExternalReference`], a reference source (`auvms-ros2`) to
    /// the controller, latest value.
    pub fn controller_reference(&self) -> String {
        format!("{}/controller/reference", self.prefix)
    }
}

/// The prefix used when a config names none.
pub const DEFAULT_PREFIX: &str = "auvms";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_built_from_the_prefix() {
        let names = ServiceNames::new("test-42/a").unwrap();
        assert_eq!(names.plant_state(), "test-42/a/plant/state");
        assert_eq!(names.controller_command(), "test-42/a/controller/command");
        assert_eq!(
            names.controller_telemetry(),
            "test-42/a/controller/telemetry"
        );
        assert_ne!(names.plant_state_event(), names.plant_state());
        assert_eq!(names.controller_control(), "test-42/a/controller/control");
        assert_eq!(
            names.controller_reference(),
            "test-42/a/controller/reference"
        );
    }

    #[test]
    fn bad_prefixes_are_refused() {
        assert_eq!(ServiceNames::new(""), Err(ServiceNameError::Empty));
        assert!(matches!(
            ServiceNames::new("a b"),
            Err(ServiceNameError::BadCharacter { bad: ' ', .. })
        ));
        assert!(ServiceNames::new("/abs").is_err());
        assert!(ServiceNames::new(&"x".repeat(MAX_PREFIX_LEN + 1)).is_err());
    }
}
