//! `plan.json` (`"schema": "person-search/plan/1"`, docs/formats.md §7): everything a plan was made of
//! and what the engines predict for it.
//!
//! The `tree` member is the tree JSON of docs/formats.md §6 (`sequence` / `fallback` / `action`), each
//! leaf with its SBT tuple (`p_success`, `mu`, `nu`) and its parameters (`kind`, places,
//! timeout, path length, …). The return leaf after the Fallback carries `routes`: one entry per
//! Fallback child with the return distance and tuple that follow that child's success (docs/sbt-math.md §10);
//! its own tuple is that of the success-weighted mean return distance, so that a reader that
//! ignores `routes` still sees a sensible plain tree. `person-search analyze` honours `routes`.
//!
//! The leaves' tuples are what the `dtmc` engines analyse; `true_laws` holds what the exact
//! `schedule` engine analyses: every Fallback child's and every routed return's true law on the
//! time grid (per-step success and failure probabilities), so that `person-search analyze
//! plan.json --engine schedule` reproduces `exact` from the file alone.

use person_search_core::actions::StepLaw;
use person_search_core::actions::{ActionParams, ReturnAction, Tuple};
use person_search_core::planner::candidates::PathStats;
use person_search_core::planner::opt::OptStats;
use person_search_core::planner::{Plan, Step, Timings};
use person_search_sbt::Analysis;
use serde::Serialize;
use serde_json::{Value, json};

use crate::bt_xml::{RETURN_NAME, step_name};

/// The plan file's schema id.
pub const PLAN_SCHEMA: &str = "person-search/plan/1";

/// A predicted curve and its summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PredictionJson {
    /// `dtmc`, `schedule`, …
    pub engine: String,
    /// t_k = kΔt.
    pub t: Vec<f64>,
    /// p_s,T(t_k).
    pub p_success: Vec<f64>,
    /// p_f,T(t_k).
    pub p_failure: Vec<f64>,
    /// p_s,T(t_max).
    pub p_success_at_t_max: f64,
    /// μ_T⁻¹ in seconds (`null` when the tree cannot succeed).
    pub mean_time_to_success: Option<f64>,
}

impl PredictionJson {
    /// The JSON form of an engine's analysis.
    pub fn new(analysis: &Analysis) -> Self {
        let c = &analysis.curves;
        Self {
            engine: analysis.engine.name().to_string(),
            t: c.times(),
            p_success: c.p_success().to_vec(),
            p_failure: c.p_failure().to_vec(),
            p_success_at_t_max: c.final_success(),
            mean_time_to_success: analysis.mean_time_to_success(),
        }
    }
}

/// A point as `{x, y}`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct XyJson {
    /// x in metres.
    pub x: f64,
    /// y in metres.
    pub y: f64,
}

/// A place.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlaceJson {
    /// `P0`, `P1`, …
    pub id: String,
    /// x in metres.
    pub x: f64,
    /// y in metres.
    pub y: f64,
    /// Admissible rate λ of its model cell (events per second).
    pub rate: f64,
    /// Path distance from the help location (m).
    pub distance: f64,
}

/// Where the inputs came from (for provenance).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InputsJson {
    /// The map YAML.
    pub map: String,
    /// The model JSON.
    pub model: String,
    /// The configuration file, if any.
    pub config: Option<String>,
    /// The seed.
    pub seed: u64,
    /// Robot radius used for the planning space (m).
    pub robot_radius: f64,
}

/// The whole `plan.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanJson {
    /// [`PLAN_SCHEMA`].
    pub schema: &'static str,
    /// Strategy id.
    pub strategy: String,
    /// The help location used (snapped to free space).
    pub help_location: XyJson,
    /// The help location as requested.
    pub help_location_requested: XyJson,
    /// The model's time bin.
    pub time_bin: usize,
    /// Places, P0 first.
    pub places: Vec<PlaceJson>,
    /// Visiting order of the places considered (their ids).
    pub order: Vec<String>,
    /// The tree (docs/formats.md §6 form with parameters).
    pub tree: Value,
    /// The true laws on the time grid of the tree's Fallback children and of their routed
    /// returns (see [`true_laws_json`]).
    pub true_laws: Value,
    /// The strategy engine's prediction.
    pub prediction: PredictionJson,
    /// The exact (`schedule`) prediction of the same tree.
    pub exact: PredictionJson,
    /// Number of candidate trees compared.
    pub candidates: usize,
    /// Warnings.
    pub warnings: Vec<String>,
    /// Wall-clock times (ms).
    pub timings_ms: Timings,
    /// `psbt-opt` only: the objective, deadline, budget, trees scored and the improvement
    /// over PSBT under the objective (absent for the other strategies).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub optimiser: Option<OptStats>,
    /// The parameters used.
    pub parameters: Value,
    /// Provenance.
    pub inputs: InputsJson,
}

fn tuple_fields(t: &Tuple) -> Value {
    json!({"p_success": t.p_success, "mu": t.mu, "nu": t.nu})
}

fn merge(mut a: Value, b: Value) -> Value {
    if let (Value::Object(a), Value::Object(b)) = (&mut a, b) {
        a.extend(b);
    }
    a
}

/// The return leaf as a tree-JSON node: a condition for a return of length 0, else an action.
fn return_leaf(name: &str, distance: f64, params: &ActionParams) -> Value {
    let r = ReturnAction { distance };
    let t = r.tuple(params);
    if r.is_instant() {
        json!({"type": "condition", "name": name, "p_success": 1.0})
    } else {
        merge(json!({"type": "action", "name": name}), tuple_fields(&t))
    }
}

/// The tree JSON of a plan (see the module documentation).
pub fn tree_json(plan: &Plan) -> Value {
    let params = plan.actions.params();
    let places = &plan.actions.places;
    let mut children = Vec::new();
    let mut routes = Vec::new();
    let mut stats = PathStats::root();
    let (mut weighted, mut weight) = (0.0, 0.0);
    for (i, (&step, spec)) in plan.tree.steps.iter().zip(plan.child_specs()).enumerate() {
        let name = step_name(plan, step);
        let (leaf, ret) = match step {
            Step::Wait { place } => {
                let w = &plan.actions.waits[place];
                let leaf = merge(
                    json!({"type": "action", "name": name}),
                    merge(
                        tuple_fields(&spec.tuple),
                        json!({
                            "kind": "wait", "place": places[place].id,
                            "x": w.at.x, "y": w.at.y, "mu_w": w.mu_w, "timeout": w.timeout,
                            "return_distance": w.return_distance,
                        }),
                    ),
                );
                (leaf, w.return_distance)
            }
            Step::Search { from, to } => {
                let s = plan.actions.search(from, to);
                let leaf = merge(
                    json!({"type": "action", "name": name}),
                    merge(
                        tuple_fields(&spec.tuple),
                        json!({
                            "kind": "search", "from": places[from].id, "to": places[to].id,
                            "length": s.length, "duration": s.duration(params),
                            "return_distance": s.return_distance,
                            "valid": plan.actions.analysed_search(i == 0, from, to).is_valid(params),
                            "validity_bound": s.validity_bound(params),
                        }),
                    ),
                );
                (leaf, s.return_distance)
            }
        };
        // Success probability through this child, for the mean return distance.
        let before = stats.p_success();
        stats = stats.push(&spec);
        let p = stats.p_success() - before;
        weighted += p * ret;
        weight += p;
        routes.push(merge(
            json!({"after": name, "distance": ret}),
            tuple_fields(&spec.ret_tuple),
        ));
        children.push(leaf);
    }
    let mean_return = if weight > 0.0 { weighted / weight } else { 0.0 };
    let mut ret = return_leaf(RETURN_NAME, mean_return, params);
    if let Value::Object(m) = &mut ret {
        m.insert("kind".into(), json!("return"));
        m.insert("distance".into(), json!(mean_return));
        m.insert("routes".into(), Value::Array(routes));
    }
    json!({
        "type": "sequence",
        "name": "PersonSearch",
        "children": [
            {"type": "fallback", "name": "FindPerson", "children": children},
            ret,
        ],
    })
}

fn step_law_json(law: &StepLaw) -> Value {
    json!({"success_pmf": law.success, "failure_pmf": law.failure})
}

/// The true laws of a plan's tree: `{"dt", "children": [...], "returns": [...]}`, one entry per
/// Fallback child in order and one per routed return (the return after that child's success),
/// each `{"success_pmf", "failure_pmf"}`: the probabilities that the action ends with that
/// outcome in step d, i.e. in (t_{d−1}, t_d] of its local time, t_d = d·dt (d = 0: at once).
pub fn true_laws_json(plan: &Plan) -> Value {
    let specs = plan.child_specs();
    json!({
        "dt": plan.actions.params().dt,
        "children": specs.iter().map(|c| step_law_json(&c.law)).collect::<Vec<_>>(),
        "returns": specs.iter().map(|c| step_law_json(&c.ret_law)).collect::<Vec<_>>(),
    })
}

/// Builds `plan.json`.
pub fn plan_json(
    plan: &Plan,
    prediction: &Analysis,
    exact: &Analysis,
    parameters: Value,
    inputs: InputsJson,
) -> PlanJson {
    let places = plan
        .actions
        .places
        .iter()
        .map(|p| PlaceJson {
            id: p.id.clone(),
            x: p.point.x,
            y: p.point.y,
            rate: p.rate,
            distance: p.distance,
        })
        .collect();
    PlanJson {
        schema: PLAN_SCHEMA,
        strategy: plan.strategy.id().to_string(),
        help_location: XyJson {
            x: plan.help.x,
            y: plan.help.y,
        },
        help_location_requested: XyJson {
            x: plan.requested_help.x,
            y: plan.requested_help.y,
        },
        time_bin: plan.bin,
        places,
        order: plan
            .order
            .iter()
            .map(|&k| plan.actions.places[k].id.clone())
            .collect(),
        tree: tree_json(plan),
        true_laws: true_laws_json(plan),
        prediction: PredictionJson::new(prediction),
        exact: PredictionJson::new(exact),
        candidates: plan.candidates,
        warnings: plan.warnings.clone(),
        timings_ms: plan.timings,
        optimiser: plan.optimiser.clone(),
        parameters,
        inputs,
    }
}
