//! The router's access-control policy, made from the role matrix
//! ([`crate::matrix::GRANTS`]).
//!
//! Zenoh 1.10's router checks each message of a client's session twice:
//! `ingress` as it arrives from the client, `egress` as it leaves towards a
//! client, each against the rules of that client's subject (here the
//! common name of its certificate). A rule allows a message when one of its
//! key expressions includes the message's (a subscription on
//! `strata/jvrc1/primitives/*/goal` needs a rule including that wildcard).
//! Each access of the matrix is the messages of [`messages`] on its keys;
//! every role also gets [`DISCOVERY_MESSAGES`] in egress on `strata/**`.

use serde_json::{Value, json};
use strata_schemas::keys::{self, Id};

use crate::matrix::{Access, GRANTS, Grant, Role, Scope};

/// The direction of a message through the router, seen from a client.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Flow {
    /// From the client into the router.
    Ingress,
    /// From the router to the client.
    Egress,
}

impl Flow {
    /// Both flows.
    pub const ALL: [Flow; 2] = [Flow::Ingress, Flow::Egress];

    /// Zenoh's name of the flow.
    pub fn as_str(self) -> &'static str {
        match self {
            Flow::Ingress => "ingress",
            Flow::Egress => "egress",
        }
    }
}

/// Every message kind a Zenoh 1.10 access-control rule can name.
pub const ACL_MESSAGES: [&str; 9] = [
    "put",
    "delete",
    "declare_subscriber",
    "query",
    "reply",
    "declare_queryable",
    "liveliness_token",
    "declare_liveliness_subscriber",
    "liveliness_query",
];

/// What every role receives in egress on `strata/**`: the subscriber and
/// queryable declarations the router sends a client's publishers and
/// queriers. They carry the subscriber's or queryable's own key (the
/// supervisor's `strata/*/events`) and no data, and a client that has
/// none does not send its puts and queries at all.
pub const DISCOVERY_MESSAGES: [&str; 2] = ["declare_subscriber", "declare_queryable"];

/// The Zenoh messages an access needs, in one flow. Deletes are never
/// allowed: Strata does not use them.
pub fn messages(access: Access, flow: Flow) -> &'static [&'static str] {
    match (access, flow) {
        (Access::Put, Flow::Ingress) => &["put"],
        (Access::Subscribe, Flow::Ingress) => &["declare_subscriber"],
        (Access::Subscribe, Flow::Egress) => &["put"],
        (Access::Query, Flow::Ingress) => &["query"],
        (Access::Query, Flow::Egress) => &["reply"],
        (Access::Answer, Flow::Ingress) => &["declare_queryable", "reply"],
        (Access::Answer, Flow::Egress) => &["query"],
        (Access::Token, Flow::Ingress) => &["liveliness_token"],
        (Access::Watch, Flow::Ingress) => &["declare_liveliness_subscriber", "liveliness_query"],
        (Access::Watch, Flow::Egress) => &["liveliness_token"],
        (Access::Put | Access::Token, Flow::Egress) => &[],
    }
}

/// The key expressions of a grant for the deployment's robots.
pub fn key_exprs(grant: &Grant, robots: &[Id]) -> Vec<String> {
    match grant.scope {
        Scope::EachRobot => robots
            .iter()
            .flat_map(|robot| grant.topics.iter().map(move |t| t.key(robot)))
            .collect(),
        Scope::EveryRobot => grant.topics.iter().map(|t| t.every_robot_key()).collect(),
    }
}

/// The id of the rule of `grant` in `flow`: `controller_put_each_robot_ingress`.
fn rule_id(grant: &Grant, flow: Flow) -> String {
    let scope = match grant.scope {
        Scope::EachRobot => "each_robot",
        Scope::EveryRobot => "every_robot",
    };
    format!(
        "{}_{}_{scope}_{}",
        grant.role.name(),
        grant.access.word(),
        flow.as_str()
    )
}

/// The id of the discovery rule ([`DISCOVERY_MESSAGES`]).
const DISCOVERY_RULE: &str = "discovery_egress";

/// The `access_control` section of the router's configuration: deny by
/// default, one subject per role (its certificate's common name), one
/// policy per role with the rules of its grants for `robots`.
pub fn access_control(robots: &[Id]) -> Value {
    let mut rules = vec![json!({
        "id": DISCOVERY_RULE,
        "permission": "allow",
        "flows": [Flow::Egress.as_str()],
        "messages": DISCOVERY_MESSAGES,
        "key_exprs": [format!("{}/**", keys::ROOT)],
    })];
    let mut policies = Vec::new();
    for role in Role::ALL {
        let mut role_rules = vec![DISCOVERY_RULE.to_string()];
        for grant in GRANTS.iter().filter(|g| g.role == role) {
            for flow in Flow::ALL {
                let messages = messages(grant.access, flow);
                if messages.is_empty() {
                    continue;
                }
                let id = rule_id(grant, flow);
                rules.push(json!({
                    "id": id,
                    "permission": "allow",
                    "flows": [flow.as_str()],
                    "messages": messages,
                    "key_exprs": key_exprs(grant, robots),
                }));
                role_rules.push(id);
            }
        }
        policies.push(json!({
            "id": role.name(),
            "rules": role_rules,
            "subjects": [role.name()],
        }));
    }
    let subjects: Vec<Value> = Role::ALL
        .iter()
        .map(|role| json!({"id": role.name(), "cert_common_names": [role.name()]}))
        .collect();
    json!({
        "enabled": true,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    })
}

#[cfg(test)]
mod tests;
