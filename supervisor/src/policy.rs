//! Infeasibility policies (issue #6): what the supervisor does when a
//! primitive of the active behaviour becomes infeasible (a `feasibility`
//! event, or a state publication whose `feasible` flag dropped).
//!
//! - `halt`: every task of the behaviour with a position readout gets a
//!   goal at its current position (the operating coordinates of its latest
//!   state publication) and zero velocity;
//! - `retreat`: the primitive gets back the last goal under which it was
//!   feasible (or, when none was seen, `halt` for that primitive alone);
//! - `switch`: the fallback behaviour is activated;
//! - `notify`: nothing but the `policy` event.
//!
//! `decide` is pure; the reaction time (event receipt to action sent) is
//! recorded in [`crate::reaction::ReactionStats`].

use strata_behaviours::{KindMsgExt, row_labels};
use strata_schemas::{BehaviourSpec, CategoryMsg, GoalMsg, KindMsg, Policy, PrimitiveStateMsg};

use crate::robots::Live;

/// What to send.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Action {
    /// Put these goals, by primitive.
    Goals(Vec<(String, GoalMsg)>),
    /// Activate this behaviour of the library.
    Switch(String),
    /// Send nothing.
    Nothing,
}

/// A policy's decision.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Decision {
    /// The behaviour it applies to.
    pub behaviour: String,
    /// The policy that applies.
    pub policy: Policy,
    /// What to send.
    pub action: Action,
    /// For the `policy` event: what was done.
    pub detail: String,
}

/// The decision for `primitive` becoming infeasible; `None` when it is not
/// part of the active behaviour (or none is known).
pub(crate) fn decide(live: &Live, primitive: &str) -> Option<Decision> {
    let active = live.active.as_ref()?;
    let (policy, fallback) = active.policy_for(primitive)?;
    let (action, detail) = match policy {
        Policy::Notify => (Action::Nothing, format!("{primitive} is infeasible")),
        Policy::Switch => match fallback {
            Some(f) => (Action::Switch(f.to_string()), format!("switched to {f}")),
            None => (Action::Nothing, "no fallback behaviour".to_string()),
        },
        Policy::Halt => halt(active, live, |_| true),
        Policy::Retreat => {
            let target = live
                .primitives
                .get(primitive)
                .and_then(|t| t.feasible_goal.clone());
            match target {
                Some(goal) => {
                    let detail = format!("{primitive} restored to {}", describe(&goal));
                    (Action::Goals(vec![(primitive.to_string(), goal)]), detail)
                }
                None => {
                    let (action, detail) = halt(active, live, |p| p == primitive);
                    (action, format!("no feasible goal seen; {detail}"))
                }
            }
        }
    };
    Some(Decision {
        behaviour: active.name.clone(),
        policy,
        action,
        detail,
    })
}

/// Goals at the current position for the tasks of `spec` that `pick` selects.
fn halt(spec: &BehaviourSpec, live: &Live, pick: impl Fn(&str) -> bool) -> (Action, String) {
    let goals: Vec<(String, GoalMsg)> = spec
        .levels
        .iter()
        .filter(|l| matches!(l.category, CategoryMsg::Task | CategoryMsg::Balance))
        .flat_map(|l| &l.primitives)
        .filter(|p| pick(&p.name))
        .filter_map(|p| {
            let track = live.primitives.get(&p.name)?;
            let goal = hold_goal(&p.kind, track.state.as_ref()?, track.goal.as_ref())?;
            Some((p.name.clone(), goal))
        })
        .collect();
    if goals.is_empty() {
        return (Action::Nothing, "no task position to hold".to_string());
    }
    let detail = goals
        .iter()
        .map(|(p, g)| format!("{p} held at {}", describe(g)))
        .collect::<Vec<_>>()
        .join(", ");
    (Action::Goals(goals), detail)
}

/// The goal that holds a point task where its state says it is: the
/// controlled linear rows from the readout, the others from the goal in
/// force (they are not controlled), zero velocity. `None` for kinds without
/// a position goal and for a primitive blended out.
pub(crate) fn hold_goal(
    kind: &KindMsg,
    state: &PrimitiveStateMsg,
    current: Option<&GoalMsg>,
) -> Option<GoalMsg> {
    if !matches!(
        kind,
        KindMsg::Position { .. } | KindMsg::Pose { .. } | KindMsg::CenterOfMass { .. }
    ) {
        return None;
    }
    let labels = row_labels(&kind.to_kind().ok()?)?;
    if state.rows == 0 || state.position.len() != labels.len() {
        return None;
    }
    let mut position = current.and_then(|g| g.position).unwrap_or_default();
    let mut any = false;
    for (label, x) in labels.iter().zip(&state.position) {
        let axis = match label.as_str() {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            _ => continue,
        };
        position[axis] = *x;
        any = true;
    }
    any.then(|| GoalMsg {
        position: Some(position),
        velocity: Some(vec![0.0; 3]),
        ..GoalMsg::default()
    })
}

fn describe(goal: &GoalMsg) -> String {
    serde_json::to_string(goal).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use strata_testkit::net::task_state;

    use super::*;
    use crate::robots::PrimitiveTrack;

    fn spec(policy: &str) -> BehaviourSpec {
        strata_schemas::from_json(&format!(
            r#"{{"name":"reach","policy":"{policy}","fallback":"stand","levels":[
              {{"name":"balance","category":"balance","primitives":[
                {{"name":"com","kind":{{"type":"center_of_mass","axes":[true,true,false]}}}}]}},
              {{"name":"tasks","category":"task","primitives":[
                {{"name":"right_hand","kind":{{"type":"pose","frame":"r_wrist"}}}},
                {{"name":"head","kind":{{"type":"orientation","frame":"NECK_P_S"}}}}]}}]}}"#
        ))
        .unwrap()
    }

    fn live(policy: &str) -> Live {
        let mut live = Live {
            active: Some(spec(policy)),
            ..Live::default()
        };
        let hand = PrimitiveTrack {
            state: Some(task_state(
                "right_hand",
                vec![0.3, -0.2, 1.0, 0.0, 0.0, 0.0],
                true,
            )),
            ..PrimitiveTrack::default()
        };
        let com = PrimitiveTrack {
            state: Some(task_state("com", vec![0.01, 0.02], true)),
            goal: Some(GoalMsg {
                position: Some([0.0, 0.0, 0.7]),
                ..GoalMsg::default()
            }),
            ..PrimitiveTrack::default()
        };
        live.primitives.insert("right_hand".into(), hand);
        live.primitives.insert("com".into(), com);
        live
    }

    #[test]
    fn halt_holds_every_task_at_its_readout() {
        let d = decide(&live("halt"), "right_hand").unwrap();
        assert_eq!(d.policy, Policy::Halt);
        let Action::Goals(goals) = d.action else {
            panic!("{:?}", d.action)
        };
        let positions: Vec<_> = goals
            .iter()
            .map(|(p, g)| (p.as_str(), g.position))
            .collect();
        assert_eq!(
            positions,
            [
                ("com", Some([0.01, 0.02, 0.7])),
                ("right_hand", Some([0.3, -0.2, 1.0]))
            ]
        );
    }

    #[test]
    fn retreat_restores_the_last_feasible_goal() {
        let mut l = live("retreat");
        let g = GoalMsg {
            position: Some([0.3, -0.3, 0.9]),
            ..GoalMsg::default()
        };
        l.primitives.get_mut("right_hand").unwrap().feasible_goal = Some(g.clone());
        let d = decide(&l, "right_hand").unwrap();
        assert_eq!(d.action, Action::Goals(vec![("right_hand".into(), g)]));
    }

    #[test]
    fn retreat_without_a_feasible_goal_holds_the_primitive_alone() {
        let d = decide(&live("retreat"), "right_hand").unwrap();
        let Action::Goals(goals) = d.action else {
            panic!("{:?}", d.action)
        };
        assert_eq!(goals.len(), 1);
        assert_eq!(goals[0].0, "right_hand");
    }

    #[test]
    fn switch_names_the_fallback_and_notify_sends_nothing() {
        let d = decide(&live("switch"), "head").unwrap();
        assert_eq!(d.action, Action::Switch("stand".into()));
        let d = decide(&live("notify"), "head").unwrap();
        assert_eq!(d.action, Action::Nothing);
    }

    #[test]
    fn a_primitive_outside_the_active_behaviour_gets_no_decision() {
        assert_eq!(decide(&live("halt"), "left_hand"), None);
        assert_eq!(decide(&Live::default(), "right_hand"), None);
    }
}
