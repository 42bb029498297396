//! rmw_zenoh's names: the data key expression of a topic, the liveliness tokens of a node and
//! its publishers and subscribers, and the QoS field of a token (rmw_zenoh 0.2.5, `liveliness_utils.cpp`).
//!
//! ```text
//! data key:  <domain>/<topic without leading '/'>/<pkg>::msg::dds_::<Name>_/RIHS01_<hex>
//! node:      @ros2_lv/<domain>/<zid>/<node id>/<node id>/NN/<enclave>/<namespace>/<node>
//! publisher: @ros2_lv/<domain>/<zid>/<node id>/<entity id>/MP/<enclave>/<namespace>/<node>/
//!            <topic>/<type>/<hash>/<qos>
//! subscriber: the same with MS for MP
//! ```
//!
//! In a token every '/' inside a name is written '%' (so the root namespace `/` and the
//! default enclave `/` are `%`, and `/auvms/odom` is `%auvms%odom`); the data key keeps its
//! slashes. The QoS field is `rel:dur:hist,depth:deadline_s,deadline_ns:lifespan_s,
//! lifespan_ns:liveliness,lease_s,lease_ns`, a part left empty when it is rmw_zenoh's default
//! (reliable, volatile, keep last, depth 42, infinite durations, automatic liveliness).

use crate::Ros2Error;

/// The admin space of rmw_zenoh's liveliness tokens.
pub const ADMIN_SPACE: &str = "@ros2_lv";
/// The largest ROS domain id (the DDS port formula's limit, which ROS 2 keeps for every RMW).
pub const MAX_DOMAIN_ID: u32 = 232;

/// A ROS 2 node's identity: domain, namespace and name, checked against ROS 2's name rules.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeName {
    pub domain_id: u32,
    /// Absolute namespace: `/` or `/a/b` (no trailing '/').
    pub namespace: String,
    pub name: String,
    /// The security enclave; `/` when there is none.
    pub enclave: String,
}

fn is_name_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

/// Checks a ROS 2 name token: letters, digits and '_', not starting with a digit.
fn check_token(what: &'static str, full: &str, token: &str) -> Result<(), Ros2Error> {
    let bad = |reason: &str| Ros2Error::Name {
        what,
        name: full.to_owned(),
        reason: reason.to_owned(),
    };
    if token.is_empty() {
        return Err(bad("it has an empty part (\"//\", or a trailing '/')"));
    }
    if let Some(c) = token.chars().find(|c| !is_name_char(*c)) {
        return Err(bad(&format!("{c:?} is not allowed (letters, digits, '_')")));
    }
    if token.starts_with(|c: char| c.is_ascii_digit()) {
        return Err(bad("a part starts with a digit"));
    }
    Ok(())
}

impl NodeName {
    /// The node `name` in `namespace` (absolute: `/` or `/auvms`) of ROS domain `domain_id`.
    pub fn new(domain_id: u32, namespace: &str, name: &str) -> Result<Self, Ros2Error> {
        if domain_id > MAX_DOMAIN_ID {
            return Err(Ros2Error::DomainId(domain_id));
        }
        if !namespace.starts_with('/') {
            return Err(Ros2Error::Name {
                what: "namespace",
                name: namespace.to_owned(),
                reason: "it must start with '/'".to_owned(),
            });
        }
        if namespace != "/" {
            for part in namespace[1..].split('/') {
                check_token("namespace", namespace, part)?;
            }
        }
        check_token("node name", name, name)?;
        Ok(Self {
            domain_id,
            namespace: namespace.to_owned(),
            name: name.to_owned(),
            enclave: "/".to_owned(),
        })
    }

    /// The absolute name of the node's topic `topic` (relative, e.g. `joint_states`).
    pub fn topic(&self, topic: &str) -> Result<String, Ros2Error> {
        for part in topic.split('/') {
            check_token("topic", topic, part)?;
        }
        Ok(if self.namespace == "/" {
            format!("/{topic}")
        } else {
            format!("{}/{topic}", self.namespace)
        })
    }
}

/// One ROS 2 message type: its DDS-mangled name and its RIHS01 hash (REP 2011).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TypeInfo {
    /// `sensor_msgs/msg/JointState`, as ROS 2 tools name it.
    pub ros_name: &'static str,
    /// `sensor_msgs::msg::dds_::JointState_`, as rmw_zenoh puts it in keys.
    pub dds_name: &'static str,
    /// `RIHS01_` and 64 hex digits.
    pub hash: &'static str,
}

/// '/' inside a name written '%', as rmw_zenoh's tokens do.
pub fn mangle(name: &str) -> String {
    name.replace('/', "%")
}

/// The data key expression of `topic` (absolute) carrying `ty` in `domain_id`.
pub fn data_key(domain_id: u32, topic: &str, ty: &TypeInfo) -> String {
    let stripped = topic.trim_start_matches('/').trim_end_matches('/');
    format!("{domain_id}/{stripped}/{}/{}", ty.dds_name, ty.hash)
}

/// A publisher's QoS as this node offers it, and as its token spells it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    /// Best effort (rmw's 2) instead of reliable (1, rmw_zenoh's default).
    pub best_effort: bool,
    /// Keep-last depth (rmw_zenoh's default 42 is written as empty).
    pub depth: u32,
}

/// rmw_zenoh's default depth, written as an empty part.
const DEFAULT_DEPTH: u32 = 42;

impl Qos {
    /// The token's QoS field.
    pub fn field(&self) -> String {
        let reliability = if self.best_effort { "2" } else { "" };
        let depth = if self.depth == DEFAULT_DEPTH {
            String::new()
        } else {
            self.depth.to_string()
        };
        format!("{reliability}::,{depth}:,:,:,,")
    }
}

/// The liveliness token of the node `node` (node id `node_id`) of the session `zid`.
pub fn node_token(node: &NodeName, zid: &str, node_id: u32) -> String {
    format!(
        "{ADMIN_SPACE}/{}/{zid}/{node_id}/{node_id}/NN/{}/{}/{}",
        node.domain_id,
        mangle(&node.enclave),
        mangle(&node.namespace),
        mangle(&node.name)
    )
}

/// A function spelling an endpoint's liveliness token: [`publisher_token`] or
/// [`subscriber_token`].
pub type EndpointToken = fn(&NodeName, &str, u32, u32, &str, &TypeInfo, &Qos) -> String;

/// The liveliness token of a publisher (entity `entity_id`) of `node` on `topic` (absolute).
pub fn publisher_token(
    node: &NodeName,
    zid: &str,
    node_id: u32,
    entity_id: u32,
    topic: &str,
    ty: &TypeInfo,
    qos: &Qos,
) -> String {
    endpoint_token("MP", node, zid, (node_id, entity_id), topic, ty, qos)
}

/// The liveliness token of a subscriber (entity `entity_id`) of `node` on `topic`
/// (absolute): a publisher's, with the entity kind `MS`.
pub fn subscriber_token(
    node: &NodeName,
    zid: &str,
    node_id: u32,
    entity_id: u32,
    topic: &str,
    ty: &TypeInfo,
    qos: &Qos,
) -> String {
    endpoint_token("MS", node, zid, (node_id, entity_id), topic, ty, qos)
}

fn endpoint_token(
    kind: &str,
    node: &NodeName,
    zid: &str,
    (node_id, entity_id): (u32, u32),
    topic: &str,
    ty: &TypeInfo,
    qos: &Qos,
) -> String {
    format!(
        "{ADMIN_SPACE}/{}/{zid}/{node_id}/{entity_id}/{kind}/{}/{}/{}/{}/{}/{}/{}",
        node.domain_id,
        mangle(&node.enclave),
        mangle(&node.namespace),
        mangle(&node.name),
        mangle(topic),
        ty.dds_name,
        ty.hash,
        qos.field()
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::JOINT_STATE;

    fn node() -> NodeName {
        NodeName::new(7, "/auvms", "controller").unwrap()
    }

    #[test]
    fn the_data_key_has_domain_topic_type_and_hash() {
        let topic = node().topic("joint_states").unwrap();
        assert_eq!(topic, "/auvms/joint_states");
        assert_eq!(
            data_key(7, &topic, &JOINT_STATE),
            "7/auvms/joint_states/sensor_msgs::msg::dds_::JointState_/\
             RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"
        );
        let root = NodeName::new(0, "/", "n").unwrap();
        assert_eq!(root.topic("odom").unwrap(), "/odom");
    }

    #[test]
    fn tokens_mangle_slashes_and_spell_the_qos() {
        let n = node();
        assert_eq!(
            node_token(&n, "a1b2", 0),
            "@ros2_lv/7/a1b2/0/0/NN/%/%auvms/controller"
        );
        let qos = Qos {
            best_effort: true,
            depth: 10,
        };
        assert_eq!(qos.field(), "2::,10:,:,:,,");
        let token = publisher_token(&n, "a1b2", 0, 3, "/auvms/joint_states", &JOINT_STATE, &qos);
        let parts: Vec<&str> = token.split('/').collect();
        assert_eq!(parts.len(), 13, "{token}");
        assert_eq!(parts[5], "MP");
        assert_eq!(parts[9], "%auvms%joint_states");
        assert_eq!(parts[10], "sensor_msgs::msg::dds_::JointState_");
        assert_eq!(parts[11], JOINT_STATE.hash);
        assert_eq!(parts[12], "2::,10:,:,:,,");
        let sub = subscriber_token(&n, "a1b2", 0, 4, "/auvms/arm_reference", &JOINT_STATE, &qos);
        assert_eq!(
            sub,
            "@ros2_lv/7/a1b2/0/4/MS/%/%auvms/controller/%auvms%arm_reference/\
             sensor_msgs::msg::dds_::JointState_/"
                .to_owned()
                + JOINT_STATE.hash
                + "/2::,10:,:,:,,"
        );
        let default = Qos {
            best_effort: false,
            depth: 42,
        };
        assert_eq!(default.field(), "::,:,:,:,,");
    }

    #[test]
    fn bad_names_are_refused_by_name() {
        for (ns, name) in [
            ("auvms", "n"),
            ("/a//b", "n"),
            ("/a/", "n"),
            ("/a-b", "n"),
            ("/a", "1n"),
            ("/a", ""),
        ] {
            let error = NodeName::new(0, ns, name).unwrap_err().to_string();
            assert!(error.contains(ns) || error.contains(name), "{error}");
        }
        assert!(NodeName::new(233, "/", "n")
            .unwrap_err()
            .to_string()
            .contains("233"));
        assert!(node().topic("a/../b").is_err());
    }
}
