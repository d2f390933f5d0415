//! The generated policy grants exactly the matrix: every (role, flow,
//! message, key) is evaluated against the JSON the router reads, the way
//! Zenoh's policy decision point does (deny by default; allowed when a rule
//! of the subject's policy names the flow and message and includes the key).

use serde_json::Value;
use strata_schemas::keys::{self, Id, PrimitiveTopic, RobotTopic};
use zenoh::key_expr::keyexpr;

use super::*;
use crate::matrix::{Topic, every_topic};

fn id(s: &str) -> Id {
    Id::new(s).unwrap()
}

fn strings(v: &Value) -> Vec<&str> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap())
        .collect()
}

/// Zenoh's decision for a client whose certificate names `cn`.
fn allowed(policy: &Value, cn: &str, flow: Flow, message: &str, key: &str) -> bool {
    let key = keyexpr::new(key).unwrap();
    let subjects: Vec<&str> = policy["subjects"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| strings(&s["cert_common_names"]).contains(&cn))
        .map(|s| s["id"].as_str().unwrap())
        .collect();
    let rule_ids: Vec<&str> = policy["policies"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| strings(&p["subjects"]).iter().any(|s| subjects.contains(s)))
        .flat_map(|p| strings(&p["rules"]))
        .collect();
    policy["rules"].as_array().unwrap().iter().any(|rule| {
        rule_ids.contains(&rule["id"].as_str().unwrap())
            && rule["permission"] == "allow"
            && strings(&rule["flows"]).contains(&flow.as_str())
            && strings(&rule["messages"]).contains(&message)
            && strings(&rule["key_exprs"])
                .iter()
                .any(|k| keyexpr::new(k).unwrap().includes(key))
    })
}

/// The messages each access needs, written out again here so that the
/// test does not read them from the code it checks.
fn expected_pairs(access: Access) -> &'static [(Flow, &'static str)] {
    use Flow::{Egress, Ingress};
    match access {
        Access::Put => &[(Ingress, "put")],
        Access::Subscribe => &[(Ingress, "declare_subscriber"), (Egress, "put")],
        Access::Query => &[(Ingress, "query"), (Egress, "reply")],
        Access::Answer => &[
            (Ingress, "declare_queryable"),
            (Ingress, "reply"),
            (Egress, "query"),
        ],
        Access::Token => &[(Ingress, "liveliness_token")],
        Access::Watch => &[
            (Ingress, "declare_liveliness_subscriber"),
            (Ingress, "liveliness_query"),
            (Egress, "liveliness_token"),
        ],
    }
}

/// A concrete key of `topic` for `robot` (the primitive `right_hand`).
fn concrete(topic: Topic, robot: &Id) -> String {
    match topic {
        Topic::Robot(t) => keys::Key::Robot {
            robot: robot.clone(),
            topic: t,
        }
        .to_string(),
        Topic::Primitive(t) => keys::Key::Primitive {
            robot: robot.clone(),
            primitive: id("right_hand"),
            topic: t,
        }
        .to_string(),
    }
}

fn expected(role: Role, flow: Flow, message: &str, topic: Topic, deployed: bool) -> bool {
    let discovery = flow == Flow::Egress && DISCOVERY_MESSAGES.contains(&message);
    discovery
        || GRANTS.iter().any(|g| {
            g.role == role
                && g.topics.contains(&topic)
                && (deployed || g.scope == Scope::EveryRobot)
                && expected_pairs(g.access).contains(&(flow, message))
        })
}

#[test]
fn the_policy_allows_exactly_the_matrix_for_every_role_message_flow_and_key() {
    let robots = [id("jvrc1"), id("talos")];
    let policy = access_control(&robots);
    let mut checked = 0;
    for role in Role::ALL {
        for (robot, deployed) in [(id("jvrc1"), true), (id("talos"), true), (id("g1"), false)] {
            for topic in every_topic() {
                let key = concrete(topic, &robot);
                for flow in Flow::ALL {
                    for message in ACL_MESSAGES {
                        assert_eq!(
                            allowed(&policy, role.name(), flow, message, &key),
                            expected(role, flow, message, topic, deployed),
                            "{} {} {message} {key}",
                            role.name(),
                            flow.as_str()
                        );
                        checked += 1;
                    }
                }
            }
        }
    }
    assert_eq!(checked, 5 * 3 * 16 * 2 * 9);
}

#[test]
fn spot_checks_of_the_matrix_against_the_generated_policy() {
    let policy = access_control(&[id("jvrc1")]);
    let can = |cn, flow, message, key| allowed(&policy, cn, flow, message, key);
    use Flow::{Egress, Ingress};
    let goal = "strata/jvrc1/primitives/right_hand/goal";
    assert!(can("operator", Ingress, "put", goal));
    assert!(!can("observer", Ingress, "put", goal));
    assert!(!can("observer", Ingress, "put", "strata/jvrc1/obstacles"));
    assert!(!can(
        "operator",
        Ingress,
        "put",
        "strata/jvrc1/primitives/right_hand/gains"
    ));
    assert!(!can("operator", Ingress, "query", "strata/jvrc1/behaviour"));
    assert!(!can("observer", Ingress, "query", "strata/jvrc1/behaviour"));
    assert!(!can("operator", Ingress, "query", "strata/jvrc1/actions"));
    assert!(can(
        "supervisor",
        Ingress,
        "query",
        "strata/jvrc1/behaviour"
    ));
    assert!(can("controller", Egress, "query", "strata/jvrc1/behaviour"));
    assert!(can("controller", Ingress, "put", "strata/jvrc1/command"));
    assert!(!can("driver", Ingress, "put", "strata/jvrc1/command"));
    assert!(!can("observer", Ingress, "put", "strata/jvrc1/state"));
    assert!(can("driver", Ingress, "put", "strata/jvrc1/state"));
    assert!(!can("controller", Ingress, "put", "strata/talos/command"));
    assert!(can(
        "controller",
        Ingress,
        "liveliness_token",
        "strata/jvrc1/alive"
    ));
    assert!(!can(
        "supervisor",
        Ingress,
        "liveliness_token",
        "strata/jvrc1/alive"
    ));
    assert!(can(
        "supervisor",
        Ingress,
        "declare_subscriber",
        "strata/*/events"
    ));
    assert!(can(
        "supervisor",
        Ingress,
        "declare_liveliness_subscriber",
        "strata/*/alive"
    ));
    assert!(!can(
        "operator",
        Ingress,
        "declare_subscriber",
        "strata/*/events"
    ));
    assert!(can(
        "operator",
        Ingress,
        "declare_subscriber",
        "strata/jvrc1/primitives/*/state"
    ));
    assert!(!can(
        "nobody",
        Ingress,
        "declare_subscriber",
        "strata/jvrc1/events"
    ));
    assert!(!can("observer", Ingress, "delete", "strata/jvrc1/events"));
}

#[test]
fn each_rule_names_only_zenoh_messages_and_flows_and_has_a_unique_id() {
    let policy = access_control(&[id("jvrc1")]);
    let mut ids = std::collections::HashSet::new();
    for rule in policy["rules"].as_array().unwrap() {
        assert!(ids.insert(rule["id"].as_str().unwrap()), "{rule}");
        for m in strings(&rule["messages"]) {
            assert!(ACL_MESSAGES.contains(&m), "{m}");
        }
        for f in strings(&rule["flows"]) {
            assert!(["ingress", "egress"].contains(&f), "{f}");
        }
        assert!(!strings(&rule["key_exprs"]).is_empty(), "{rule}");
    }
}

#[test]
fn the_supervisor_subscriptions_are_the_keys_the_supervisor_declares() {
    let policy = access_control(&[id("jvrc1")]);
    let sub = |key: &str| {
        allowed(
            &policy,
            "supervisor",
            Flow::Ingress,
            "declare_subscriber",
            key,
        )
    };
    assert!(sub(&keys::every_robot(RobotTopic::Events)));
    for topic in [PrimitiveTopic::Goal, PrimitiveTopic::State] {
        assert!(sub(&format!(
            "{}/*/primitives/*/{}",
            keys::ROOT,
            topic.as_str()
        )));
    }
    let watch = |m| {
        allowed(
            &policy,
            "supervisor",
            Flow::Ingress,
            m,
            &keys::every_robot(RobotTopic::Alive),
        )
    };
    assert!(watch("declare_liveliness_subscriber") && watch("liveliness_query"));
}
