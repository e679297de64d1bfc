//! The tree JSON of docs/formats.md §6, read and written.
//!
//! ```json
//! {"type": "sequence", "children": [
//!   {"type": "fallback", "children": [
//!     {"type": "action", "name": "A1", "p_success": 0.8, "mu": 0.1, "nu": 0.5},
//!     {"type": "condition", "name": "C", "p_success": 0.5}]}]}
//! ```
//!
//! - Control nodes: `type` (`"sequence"` or `"fallback"`), `children` (a non-empty array) and
//!   an optional `name` (accepted and not kept); any other key is an error.
//! - Actions: `type: "action"`, `name`, optional `law` (`"exponential"` (default),
//!   `"deterministic"`, `"hybrid-success"`, `"hybrid-failure"`, or the extension `"grid"`),
//!   `p_success`, optional `p_failure` (checked against `p_success`), `mu`, `nu`:
//!   - exponential and deterministic: `p_success` required; `mu` required unless
//!     `p_success` = 0, `nu` required unless `p_success` = 1 (deterministic durations are 1/μ
//!     and 1/ν);
//!   - hybrid-failure (success at hazard μ, failure exactly at 1/ν) and hybrid-success
//!     (success exactly at 1/μ, failure at hazard ν): `mu` and `nu` required; `p_success` is
//!     implied (1 − e^{−μ/ν}, resp. e^{−ν/μ}) and, if given, must agree within 1e-9;
//!   - grid: `dt`, `success_pmf` and `failure_pmf` (probabilities at t_d = d·dt), optional
//!     `mu`/`nu` to set the SBT tuple (otherwise the law's own conditional means).
//! - Conditions: `type: "condition"`, `name`, `p_success`.
//! - Leaves may carry any other keys (the planner puts its parameters there); they are kept in
//!   [`JsonLeaf::extra`] and written back.
//!
//! Every error names the JSON path of the offending value, e.g.
//! `children[0].children[1].p_success: expected a probability in [0, 1], found 1.2`.

use serde::Serialize;
use serde::ser::{SerializeMap, Serializer};
use serde_json::{Map, Value};

use crate::error::{Result, SbtError};
use crate::kernel::Kernel;
use crate::law::{
    Condition, Deterministic, Exponential, GridLaw, HybridFailure, HybridSuccess, Law, LeafLaw,
    Outcome,
};
use crate::tree::Tree;
use crate::tuple::{Tuple, check_probability, check_sum};

/// Deepest nesting of control nodes accepted in tree JSON (serde_json's own recursion limit
/// stops documents nested beyond about 63 levels before this).
pub const MAX_JSON_DEPTH: usize = 50;

/// Tolerance of an implied `p_success` given alongside the rates of a hybrid or grid law.
pub const IMPLIED_PROBABILITY_TOLERANCE: f64 = 1e-9;

/// A leaf read from tree JSON: its name, law, and any extra keys.
#[derive(Debug, Clone, PartialEq)]
pub struct JsonLeaf {
    /// The leaf's `name`.
    pub name: String,
    /// The leaf's law (a condition is [`Law::Condition`]).
    pub law: Law,
    /// Keys besides the known ones, kept as they were.
    pub extra: Map<String, Value>,
}

impl JsonLeaf {
    /// A leaf with no extra keys.
    pub fn new(name: impl Into<String>, law: impl Into<Law>) -> Self {
        Self {
            name: name.into(),
            law: law.into(),
            extra: Map::new(),
        }
    }
}

impl LeafLaw for JsonLeaf {
    fn tuple(&self) -> Tuple {
        self.law.tuple()
    }
    fn true_tuple(&self) -> Tuple {
        self.law.true_tuple()
    }
    fn kernel(&self, dt: f64, horizon: usize) -> Result<Kernel> {
        self.law.kernel(dt, horizon)
    }
    fn sample<R: rand::Rng + ?Sized>(&self, rng: &mut R) -> (Outcome, f64) {
        self.law.sample(rng)
    }
}

/// The keys a leaf object may have besides its extras.
const LEAF_KEYS: [&str; 10] = [
    "type",
    "name",
    "law",
    "p_success",
    "p_failure",
    "mu",
    "nu",
    "dt",
    "success_pmf",
    "failure_pmf",
];

/// The path of a key inside the node at `path`.
fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_owned()
    } else {
        format!("{path}.{key}")
    }
}

fn err(path: impl Into<String>, message: impl Into<String>) -> SbtError {
    SbtError::Json {
        path: path.into(),
        message: message.into(),
    }
}

/// A short description of a JSON value for messages.
fn describe(v: &Value) -> String {
    match v {
        Value::Null => "null".to_owned(),
        Value::Bool(b) => format!("a boolean ({b})"),
        Value::Number(n) => format!("the number {n}"),
        Value::String(s) => {
            let mut t: String = s.chars().take(40).collect();
            if t.len() < s.len() {
                t.push('…');
            }
            format!("the string {t:?}")
        }
        Value::Array(_) => "an array".to_owned(),
        Value::Object(_) => "an object".to_owned(),
    }
}

/// Maps a parameter error of a law constructor to the JSON path of that parameter.
fn at_node(path: &str, e: SbtError) -> SbtError {
    match e {
        SbtError::Parameter { name, message } => err(join(path, name), message),
        SbtError::Kernel(message) => err(path, message),
        other => err(path, other.to_string()),
    }
}

/// Parses tree JSON text.
///
/// # Errors
/// [`SbtError::Json`] with the path of the first offending value, or the JSON syntax error.
pub fn parse_tree(text: &str) -> Result<Tree<JsonLeaf>> {
    let value: Value =
        serde_json::from_str(text).map_err(|e| err("", format!("invalid JSON: {e}")))?;
    tree_from_value(&value)
}

/// Reads a tree from a parsed JSON value.
///
/// # Errors
/// [`SbtError::Json`] with the path of the first offending value.
pub fn tree_from_value(value: &Value) -> Result<Tree<JsonLeaf>> {
    node(value, "", 0)
}

fn node(v: &Value, path: &str, depth: usize) -> Result<Tree<JsonLeaf>> {
    let Value::Object(obj) = v else {
        return Err(err(
            path,
            format!(
                "expected a tree node (a JSON object), found {}",
                describe(v)
            ),
        ));
    };
    let ty = match obj.get("type") {
        None => {
            return Err(err(
                join(path, "type"),
                "missing (expected \"sequence\", \"fallback\", \"action\" or \"condition\")",
            ));
        }
        Some(Value::String(s)) => s.as_str(),
        Some(other) => {
            return Err(err(
                join(path, "type"),
                format!("expected a string, found {}", describe(other)),
            ));
        }
    };
    match ty {
        "sequence" | "fallback" => control(obj, ty, path, depth),
        "action" => Ok(Tree::Leaf(action(obj, path)?)),
        "condition" => Ok(Tree::Leaf(condition(obj, path)?)),
        other => Err(err(
            join(path, "type"),
            format!(
                "expected \"sequence\", \"fallback\", \"action\" or \"condition\", found {other:?}"
            ),
        )),
    }
}

fn control(obj: &Map<String, Value>, ty: &str, path: &str, depth: usize) -> Result<Tree<JsonLeaf>> {
    if depth >= MAX_JSON_DEPTH {
        return Err(err(
            path,
            format!("control nodes nested deeper than {MAX_JSON_DEPTH} levels"),
        ));
    }
    for key in obj.keys() {
        if !matches!(key.as_str(), "type" | "children" | "name") {
            return Err(err(
                join(path, key),
                format!("unknown key on a {ty} node (expected type, children and name)"),
            ));
        }
    }
    if let Some(n) = obj.get("name")
        && !n.is_string()
    {
        return Err(err(
            join(path, "name"),
            format!("expected a string, found {}", describe(n)),
        ));
    }
    let children = match obj.get("children") {
        None => {
            return Err(err(
                join(path, "children"),
                format!("missing (a {ty} node needs an array of child nodes)"),
            ));
        }
        Some(Value::Array(a)) => a,
        Some(other) => {
            return Err(err(
                join(path, "children"),
                format!(
                    "expected an array of child nodes, found {}",
                    describe(other)
                ),
            ));
        }
    };
    if children.is_empty() {
        return Err(err(
            join(path, "children"),
            format!("a {ty} node needs at least one child"),
        ));
    }
    let mut out = Vec::with_capacity(children.len());
    for (i, c) in children.iter().enumerate() {
        out.push(node(c, &join(path, &format!("children[{i}]")), depth + 1)?);
    }
    Ok(if ty == "sequence" {
        Tree::Sequence(out)
    } else {
        Tree::Fallback(out)
    })
}

fn name(obj: &Map<String, Value>, path: &str) -> Result<String> {
    match obj.get("name") {
        Some(Value::String(s)) => Ok(s.clone()),
        None => Err(err(join(path, "name"), "missing (expected a string)")),
        Some(other) => Err(err(
            join(path, "name"),
            format!("expected a string, found {}", describe(other)),
        )),
    }
}

fn number(obj: &Map<String, Value>, key: &str, path: &str) -> Result<Option<f64>> {
    match obj.get(key) {
        None => Ok(None),
        Some(Value::Number(n)) => n
            .as_f64()
            .filter(|x| x.is_finite())
            .map(Some)
            .ok_or_else(|| {
                err(
                    join(path, key),
                    format!("expected a finite number, found {n}"),
                )
            }),
        Some(other) => Err(err(
            join(path, key),
            format!("expected a number, found {}", describe(other)),
        )),
    }
}

fn required(v: Option<f64>, key: &str, path: &str, why: &str) -> Result<f64> {
    v.ok_or_else(|| err(join(path, key), format!("missing ({why})")))
}

fn probability_array(obj: &Map<String, Value>, key: &str, path: &str) -> Result<Vec<f64>> {
    let p = join(path, key);
    let a = match obj.get(key) {
        None => {
            return Err(err(
                p,
                "missing (an array of probabilities, one per grid step)",
            ));
        }
        Some(Value::Array(a)) => a,
        Some(other) => {
            return Err(err(
                p,
                format!(
                    "expected an array of probabilities, found {}",
                    describe(other)
                ),
            ));
        }
    };
    a.iter()
        .enumerate()
        .map(|(i, v)| match v.as_f64() {
            Some(x) if x.is_finite() && x >= 0.0 => Ok(x),
            Some(x) => Err(err(
                format!("{p}[{i}]"),
                format!("expected a probability >= 0, found {x}"),
            )),
            None => Err(err(
                format!("{p}[{i}]"),
                format!("expected a number, found {}", describe(v)),
            )),
        })
        .collect()
}

/// Rejects keys that the given law does not use.
fn forbid(obj: &Map<String, Value>, keys: &[&str], path: &str, what: &str) -> Result<()> {
    for k in keys {
        if obj.contains_key(*k) {
            return Err(err(join(path, k), format!("not allowed {what}")));
        }
    }
    Ok(())
}

fn extras(obj: &Map<String, Value>) -> Map<String, Value> {
    obj.iter()
        .filter(|(k, _)| !LEAF_KEYS.contains(&k.as_str()))
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect()
}

fn check_implied(
    given: Option<f64>,
    implied: f64,
    path: &str,
    law: &str,
    formula: &str,
) -> Result<()> {
    if let Some(p) = given {
        check_probability("p_success", p).map_err(|e| at_node(path, e))?;
        if (p - implied).abs() > IMPLIED_PROBABILITY_TOLERANCE {
            return Err(err(
                join(path, "p_success"),
                format!(
                    "inconsistent with mu and nu for law {law:?}: expected {formula} = {implied}, \
                     found {p}"
                ),
            ));
        }
    }
    Ok(())
}

fn action(obj: &Map<String, Value>, path: &str) -> Result<JsonLeaf> {
    if obj.contains_key("children") {
        return Err(err(
            join(path, "children"),
            "not allowed on an action (only sequence and fallback nodes have children)",
        ));
    }
    let name = name(obj, path)?;
    let law_name = match obj.get("law") {
        None => "exponential",
        Some(Value::String(s)) => s.as_str(),
        Some(other) => {
            return Err(err(
                join(path, "law"),
                format!("expected a string, found {}", describe(other)),
            ));
        }
    };
    let p_s = number(obj, "p_success", path)?;
    let p_f = number(obj, "p_failure", path)?;
    let mu = number(obj, "mu", path)?;
    let nu = number(obj, "nu", path)?;
    let grid_keys = ["dt", "success_pmf", "failure_pmf"];
    let not_grid = "unless law is \"grid\"";
    let law: Law = match law_name {
        "exponential" | "deterministic" => {
            forbid(obj, &grid_keys, path, not_grid)?;
            let p = required(p_s, "p_success", path, "a probability in [0, 1]")?;
            check_probability("p_success", p).map_err(|e| at_node(path, e))?;
            if law_name == "exponential" {
                Exponential::new(p, mu, nu)
                    .map_err(|e| at_node(path, e))?
                    .into()
            } else {
                Deterministic::new(p, mu, nu)
                    .map_err(|e| at_node(path, e))?
                    .into()
            }
        }
        "hybrid-failure" | "hybrid-success" => {
            forbid(obj, &grid_keys, path, not_grid)?;
            let why = format!("a positive rate, required for law {law_name:?}");
            let mu = required(mu, "mu", path, &why)?;
            let nu = required(nu, "nu", path, &why)?;
            if law_name == "hybrid-failure" {
                let l = HybridFailure::new(mu, nu).map_err(|e| at_node(path, e))?;
                check_implied(p_s, l.p_success(), path, law_name, "1 - exp(-mu/nu)")?;
                l.into()
            } else {
                let l = HybridSuccess::new(mu, nu).map_err(|e| at_node(path, e))?;
                check_implied(p_s, l.p_success(), path, law_name, "exp(-nu/mu)")?;
                l.into()
            }
        }
        "grid" => {
            let dt = required(
                number(obj, "dt", path)?,
                "dt",
                path,
                "the grid step in seconds",
            )?;
            if dt <= 0.0 {
                return Err(err(
                    join(path, "dt"),
                    format!("expected a positive number of seconds, found {dt}"),
                ));
            }
            let s = probability_array(obj, "success_pmf", path)?;
            let f = probability_array(obj, "failure_pmf", path)?;
            let g = GridLaw::from_pmfs(dt, s, f).map_err(|e| at_node(path, e))?;
            let own = g.own_tuple();
            check_implied(
                p_s,
                own.p_success(),
                path,
                law_name,
                "the sum of success_pmf",
            )?;
            if mu.is_some() || nu.is_some() {
                let t = Tuple::new(own.p_success(), own.p_failure(), mu, nu)
                    .map_err(|e| at_node(path, e))?;
                g.with_tuple(t).into()
            } else {
                g.into()
            }
        }
        other => {
            return Err(err(
                join(path, "law"),
                format!(
                    "expected \"exponential\", \"deterministic\", \"hybrid-success\", \
                     \"hybrid-failure\" or \"grid\", found {other:?}"
                ),
            ));
        }
    };
    if let Some(pf) = p_f {
        check_probability("p_failure", pf).map_err(|e| at_node(path, e))?;
        check_sum(law.tuple().p_success(), pf).map_err(|e| at_node(path, e))?;
    }
    Ok(JsonLeaf {
        name,
        law,
        extra: extras(obj),
    })
}

fn condition(obj: &Map<String, Value>, path: &str) -> Result<JsonLeaf> {
    if obj.contains_key("children") {
        return Err(err(
            join(path, "children"),
            "not allowed on a condition (only sequence and fallback nodes have children)",
        ));
    }
    let name = name(obj, path)?;
    forbid(
        obj,
        &["law", "mu", "nu", "dt", "success_pmf", "failure_pmf"],
        path,
        "on a condition (conditions take no time)",
    )?;
    let p = required(
        number(obj, "p_success", path)?,
        "p_success",
        path,
        "a probability in [0, 1]",
    )?;
    let c = Condition::new(p).map_err(|e| at_node(path, e))?;
    if let Some(pf) = number(obj, "p_failure", path)? {
        check_probability("p_failure", pf).map_err(|e| at_node(path, e))?;
        check_sum(p, pf).map_err(|e| at_node(path, e))?;
    }
    Ok(JsonLeaf {
        name,
        law: c.into(),
        extra: extras(obj),
    })
}

/// The fields of a leaf in writing order: `type`, `name`, `law` (unless exponential),
/// `p_success`, `mu`, `nu`, the grid fields, then the extra keys.
pub fn leaf_fields(leaf: &JsonLeaf) -> Vec<(String, Value)> {
    let mut out: Vec<(String, Value)> = Vec::new();
    let mut put = |k: &str, v: Value| out.push((k.to_owned(), v));
    let num = |x: f64| Value::from(x);
    let is_condition = leaf.law.is_condition();
    put(
        "type",
        Value::from(if is_condition { "condition" } else { "action" }),
    );
    put("name", Value::from(leaf.name.clone()));
    match &leaf.law {
        Law::Exponential(l) => {
            put("p_success", num(l.p_success()));
            if let Some(m) = l.mu() {
                put("mu", num(m));
            }
            if let Some(n) = l.nu() {
                put("nu", num(n));
            }
        }
        Law::Deterministic(l) => {
            put("law", Value::from("deterministic"));
            put("p_success", num(l.p_success()));
            if let Some(m) = l.mu() {
                put("mu", num(m));
            }
            if let Some(n) = l.nu() {
                put("nu", num(n));
            }
        }
        Law::HybridFailure(l) => {
            put("law", Value::from("hybrid-failure"));
            put("p_success", num(l.p_success()));
            put("mu", num(l.mu()));
            put("nu", num(l.nu()));
        }
        Law::HybridSuccess(l) => {
            put("law", Value::from("hybrid-success"));
            put("p_success", num(l.p_success()));
            put("mu", num(l.mu()));
            put("nu", num(l.nu()));
        }
        Law::Condition(c) => put("p_success", num(c.p_success())),
        Law::Grid(g) => {
            put("law", Value::from("grid"));
            put("p_success", num(g.own_tuple().p_success()));
            if g.has_explicit_tuple() {
                let t = g.tuple();
                if let Some(m) = t.mu() {
                    put("mu", num(m));
                }
                if let Some(n) = t.nu() {
                    put("nu", num(n));
                }
            }
            put("dt", num(g.dt()));
            put("success_pmf", Value::from(g.success().to_vec()));
            put("failure_pmf", Value::from(g.failure().to_vec()));
        }
    }
    for (k, v) in &leaf.extra {
        out.push((k.clone(), v.clone()));
    }
    out
}

/// A tree serialised as tree JSON, with `leaf` giving each leaf's fields in order.
///
/// Control nodes are written as `{"type": ..., "children": [...]}`; the key order is fixed
/// whatever serde_json's map features, so the same tree always gives the same bytes. Use it as a
/// field of a larger `Serialize` document (the planner's `plan.json`).
pub struct TreeJson<'a, L, F> {
    tree: &'a Tree<L>,
    leaf: &'a F,
}

impl<'a, L, F> TreeJson<'a, L, F>
where
    F: Fn(&L) -> Vec<(String, Value)>,
{
    /// Wraps a tree and its leaf writer.
    pub fn new(tree: &'a Tree<L>, leaf: &'a F) -> Self {
        Self { tree, leaf }
    }
}

impl<L, F> Serialize for TreeJson<'_, L, F>
where
    F: Fn(&L) -> Vec<(String, Value)>,
{
    fn serialize<S: Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        match self.tree {
            Tree::Leaf(l) => {
                let fields = (self.leaf)(l);
                let mut m = serializer.serialize_map(Some(fields.len()))?;
                for (k, v) in &fields {
                    m.serialize_entry(k, v)?;
                }
                m.end()
            }
            Tree::Sequence(c) | Tree::Fallback(c) => {
                let kind = if matches!(self.tree, Tree::Sequence(_)) {
                    "sequence"
                } else {
                    "fallback"
                };
                let children: Vec<TreeJson<'_, L, F>> = c
                    .iter()
                    .map(|t| TreeJson {
                        tree: t,
                        leaf: self.leaf,
                    })
                    .collect();
                let mut m = serializer.serialize_map(Some(2))?;
                m.serialize_entry("type", kind)?;
                m.serialize_entry("children", &children)?;
                m.end()
            }
        }
    }
}

/// The tree as pretty-printed tree JSON text, with a final newline.
///
/// # Errors
/// [`SbtError::Json`] if serialisation fails (it does not for trees built by this crate).
pub fn tree_to_string(tree: &Tree<JsonLeaf>) -> Result<String> {
    let f = leaf_fields;
    let mut s = serde_json::to_string_pretty(&TreeJson::new(tree, &f))
        .map_err(|e| err("", format!("cannot encode JSON: {e}")))?;
    s.push('\n');
    Ok(s)
}

/// The tree as a JSON value.
///
/// # Errors
/// [`SbtError::Json`] if serialisation fails (it does not for trees built by this crate).
pub fn tree_to_value(tree: &Tree<JsonLeaf>) -> Result<Value> {
    let f = leaf_fields;
    serde_json::to_value(TreeJson::new(tree, &f))
        .map_err(|e| err("", format!("cannot encode JSON: {e}")))
}
