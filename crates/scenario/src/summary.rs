//! What a scenario reports: the figures every scenario shares (null where
//! one does not apply), its own figures, and the checks of its acceptance.

use std::fmt;

use serde::Serialize;
use serde_json::{Map, Value};

/// One acceptance check of a scenario.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Check {
    /// What is checked (`hand error below 1 cm at each target`).
    pub name: String,
    /// Whether it holds.
    pub passed: bool,
    /// The figure behind it, for a person.
    pub detail: String,
}

/// The summary of one run; `serde_json::to_string` gives the JSON object of
/// `strata scenario NAME --json`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ScenarioSummary {
    /// Scenario name.
    pub scenario: String,
    /// Whether every check of the scenario's acceptance holds.
    pub passed: bool,
    /// Base below half its start height, or a non-foot geometry touched the ground.
    pub fell: bool,
    /// Largest `max(lower - q, q - upper)` over the guarded joints (rad;
    /// `<= 0` inside the limits).
    pub max_joint_limit_violation: Option<f64>,
    /// Smallest distance robot to obstacles, or between link capsules (m).
    pub min_clearance: Option<f64>,
    /// The distance the constraint keeps (m).
    pub safety_distance: Option<f64>,
    /// Task error at the end (m).
    pub final_task_error: Option<f64>,
    /// Largest task error while tracking (m).
    pub max_task_error: Option<f64>,
    /// Seconds from the command to the first feasibility=false event.
    pub infeasible_event_after: Option<f64>,
    /// Simulated seconds.
    pub sim_seconds: f64,
    /// Simulated over wall-clock seconds (not reproducible).
    pub real_time_factor: f64,
    /// Largest horizontal displacement of a sole (m).
    pub max_foot_slip: f64,
    /// The acceptance checks.
    pub checks: Vec<Check>,
    /// The plot, when one was written.
    pub plot: Option<String>,
    /// Scenario-specific figures.
    #[serde(flatten)]
    pub figures: Map<String, Value>,
}

impl ScenarioSummary {
    /// An empty summary of `scenario` (not passed, nothing measured).
    pub fn new(scenario: &str) -> Self {
        ScenarioSummary {
            scenario: scenario.to_string(),
            passed: false,
            fell: false,
            max_joint_limit_violation: None,
            min_clearance: None,
            safety_distance: None,
            final_task_error: None,
            max_task_error: None,
            infeasible_event_after: None,
            sim_seconds: 0.0,
            real_time_factor: 0.0,
            max_foot_slip: 0.0,
            checks: Vec::new(),
            plot: None,
            figures: Map::new(),
        }
    }

    /// Adds a check; `passed` becomes the conjunction of all checks.
    pub fn check(&mut self, name: &str, passed: bool, detail: String) {
        self.checks.push(Check {
            name: name.to_string(),
            passed,
            detail,
        });
        self.passed = self.checks.iter().all(|c| c.passed);
    }

    /// Adds a scenario-specific figure (non-finite numbers become null).
    pub fn figure(&mut self, key: &str, value: impl Serialize) {
        let v = serde_json::to_value(value).unwrap_or(Value::Null);
        self.figures.insert(key.to_string(), v);
    }
}

fn opt(f: &mut fmt::Formatter<'_>, label: &str, v: Option<f64>, unit: &str) -> fmt::Result {
    match v {
        Some(x) => writeln!(f, "  {label:<28} {x:.4} {unit}"),
        None => Ok(()),
    }
}

impl fmt::Display for ScenarioSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let verdict = if self.passed { "PASSED" } else { "FAILED" };
        writeln!(f, "scenario {}: {verdict}", self.scenario)?;
        writeln!(
            f,
            "  {:<28} {:.2} s ({:.1}x real time)",
            "simulated", self.sim_seconds, self.real_time_factor
        )?;
        writeln!(
            f,
            "  {:<28} {}",
            "fell",
            if self.fell { "yes" } else { "no" }
        )?;
        writeln!(f, "  {:<28} {:.4} m", "max foot slip", self.max_foot_slip)?;
        opt(
            f,
            "max joint-limit violation",
            self.max_joint_limit_violation,
            "rad",
        )?;
        opt(f, "min clearance", self.min_clearance, "m")?;
        opt(f, "safety distance", self.safety_distance, "m")?;
        opt(f, "final task error", self.final_task_error, "m")?;
        opt(f, "max task error", self.max_task_error, "m")?;
        opt(
            f,
            "infeasible event after",
            self.infeasible_event_after,
            "s",
        )?;
        for (k, v) in &self.figures {
            if !v.is_array() && !v.is_object() {
                writeln!(f, "  {k:<28} {v}")?;
            }
        }
        for c in &self.checks {
            let mark = if c.passed { "ok  " } else { "FAIL" };
            writeln!(f, "  [{mark}] {}: {}", c.name, c.detail)?;
        }
        if let Some(p) = &self.plot {
            writeln!(f, "  plot: {p}")?;
        }
        Ok(())
    }
}
