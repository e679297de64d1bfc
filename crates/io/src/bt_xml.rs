//! BehaviorTree.CPP v4 XML (docs/formats.md §8): the exported person-search tree, with a
//! complete `<TreeNodesModel>` so that Groot2 opens it and BehaviorTree.CPP loads it.
//!
//! The document has the form
//!
//! ```xml
//! <?xml version="1.0" encoding="UTF-8"?>
//! <root BTCPP_format="4" main_tree_to_execute="PersonSearch">
//!   <BehaviorTree ID="PersonSearch">
//!     <Sequence name="PersonSearch">
//!       <Fallback name="FindPerson">
//!         <WaitForPerson name="W_0" place="P0" pose="1.000;2.000;0.0000" timeout="115.129"/>
//!         <SearchPath name="S_0_1" from="P0" to="P1" goal="4.000;2.000;0.0000"/>
//!       </Fallback>
//!       <ReturnTo name="R" goal="1.000;2.000;0.0000"/>
//!     </Sequence>
//!   </BehaviorTree>
//!   <TreeNodesModel> ... </TreeNodesModel>
//! </root>
//! ```
//!
//! Only the long-standing built-ins `Sequence` and `Fallback` are used. Output bytes are
//! deterministic: fixed attribute order, fixed number formats, two-space indentation.

use std::io::Cursor;

use person_search_core::planner::{Plan, Step};

use quick_xml::Reader;
use quick_xml::Writer;
use quick_xml::events::{BytesDecl, BytesEnd, BytesStart, BytesText, Event};
use thiserror::Error;

/// ID of the main tree.
pub const MAIN_TREE: &str = "PersonSearch";

/// A node of an exported tree.
#[derive(Debug, Clone, PartialEq)]
pub enum XmlNode {
    /// `<Sequence>`.
    Sequence {
        /// Optional `name` attribute.
        name: Option<String>,
        /// Children, ticked left to right.
        children: Vec<XmlNode>,
    },
    /// `<Fallback>`.
    Fallback {
        /// Optional `name` attribute.
        name: Option<String>,
        /// Children, ticked left to right.
        children: Vec<XmlNode>,
    },
    /// A custom leaf (`WaitForPerson`, `SearchPath`, `ReturnTo`) with its ports.
    Action {
        /// Registration ID (the tag name).
        id: String,
        /// Optional `name` attribute.
        name: Option<String>,
        /// Port values in declaration order.
        ports: Vec<(String, String)>,
    },
}

/// A port of a custom node model.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PortModel {
    /// Port name.
    pub name: &'static str,
    /// C++ type as BehaviorTree.CPP writes it.
    pub kind: &'static str,
    /// What the port means (units, format).
    pub doc: &'static str,
}

/// A custom node model in `<TreeNodesModel>`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeModel {
    /// Registration ID.
    pub id: &'static str,
    /// What the node does and returns.
    pub doc: &'static str,
    /// Input ports.
    pub ports: &'static [PortModel],
}

/// The three custom nodes of a person-search tree (docs/formats.md §8).
pub const NODE_MODELS: &[NodeModel] = &[
    NodeModel {
        id: "WaitForPerson",
        doc: "Wait at a place for a person to appear within the detection radius. SUCCESS when a \
              person is found (seen within the radius for 3 s), FAILURE when the timeout expires.",
        ports: &[
            PortModel {
                name: "place",
                kind: "std::string",
                doc: "Name of the place (P0 is the help location)",
            },
            PortModel {
                name: "pose",
                kind: "std::string",
                doc: "Waiting pose \"x;y;yaw\" in the map frame (m, m, rad)",
            },
            PortModel {
                name: "timeout",
                kind: "double",
                doc: "Give up after this many seconds (T' = -ln(1 - p')/mu_w)",
            },
        ],
    },
    NodeModel {
        id: "SearchPath",
        doc: "Drive from one place to the next while looking for people. SUCCESS when a person is \
              found on the way, FAILURE on arrival without one or when navigation fails.",
        ports: &[
            PortModel {
                name: "from",
                kind: "std::string",
                doc: "Name of the place the search starts from",
            },
            PortModel {
                name: "to",
                kind: "std::string",
                doc: "Name of the place the search drives to",
            },
            PortModel {
                name: "goal",
                kind: "std::string",
                doc: "Goal pose \"x;y;yaw\" in the map frame (m, m, rad)",
            },
        ],
    },
    NodeModel {
        id: "ReturnTo",
        doc: "Drive back to the help location with the person found. SUCCESS on arrival, FAILURE \
              when navigation fails.",
        ports: &[PortModel {
            name: "goal",
            kind: "std::string",
            doc: "Help location pose \"x;y;yaw\" in the map frame (m, m, rad)",
        }],
    },
];

/// Formats a pose port value `x;y;yaw` with fixed precision (mm and 0.1 mrad).
pub fn pose_value(x: f64, y: f64, yaw: f64) -> String {
    format!("{x:.3};{y:.3};{yaw:.4}")
}

/// The leaf name used in exported trees for a step (`W_P2`, `S_P0_P2`).
pub fn step_name(plan: &Plan, step: Step) -> String {
    let id = |k: usize| plan.actions.places[k].id.as_str();
    match step {
        Step::Wait { place } => format!("W_{}", id(place)),
        Step::Search { from, to } => format!("S_{}_{}", id(from), id(to)),
    }
}

/// Name of the return leaf.
pub const RETURN_NAME: &str = "R_P0";

/// The exported form of a plan's tree: `Sequence(Fallback(steps…), ReturnTo)` (docs/design.md §6, docs/formats.md §8;
/// the return is the plain single leaf: the robot drives back from wherever it found the
/// person). Waits face yaw 0; a search's goal faces along the path's last segment.
pub fn from_plan(plan: &Plan) -> XmlNode {
    let places = &plan.actions.places;
    let mut children = Vec::new();
    for &step in &plan.tree.steps {
        let name = Some(step_name(plan, step));
        match step {
            Step::Wait { place } => {
                let p = places[place].point;
                let w = &plan.actions.waits[place];
                children.push(XmlNode::Action {
                    id: "WaitForPerson".into(),
                    name,
                    ports: vec![
                        ("place".into(), places[place].id.clone()),
                        ("pose".into(), pose_value(p.x, p.y, 0.0)),
                        ("timeout".into(), format!("{:.3}", w.timeout)),
                    ],
                });
            }
            Step::Search { from, to } => {
                let pts = plan.actions.path(from, to);
                let goal = places[to].point;
                let yaw = match pts.as_slice() {
                    [.., a, b] => (b.y - a.y).atan2(b.x - a.x),
                    _ => 0.0,
                };
                children.push(XmlNode::Action {
                    id: "SearchPath".into(),
                    name,
                    ports: vec![
                        ("from".into(), places[from].id.clone()),
                        ("to".into(), places[to].id.clone()),
                        ("goal".into(), pose_value(goal.x, goal.y, yaw)),
                    ],
                });
            }
        }
    }
    let help = places[0].point;
    XmlNode::Sequence {
        name: Some("PersonSearch".into()),
        children: vec![
            XmlNode::Fallback {
                name: Some("FindPerson".into()),
                children,
            },
            XmlNode::Action {
                id: "ReturnTo".into(),
                name: Some(RETURN_NAME.into()),
                ports: vec![("goal".into(), pose_value(help.x, help.y, 0.0))],
            },
        ],
    }
}

/// Errors reading an exported tree back.
#[derive(Debug, Error)]
pub enum XmlError {
    /// Not well-formed XML.
    #[error("malformed XML: {0}")]
    Syntax(String),
    /// Well-formed, but not a person-search BehaviorTree.CPP v4 tree.
    #[error("not a person-search BehaviorTree.CPP v4 tree: {0}")]
    Structure(String),
}

/// Writes the tree as a BehaviorTree.CPP v4 document (UTF-8, deterministic bytes). `comment`,
/// when given, is written as an XML comment after the declaration (e.g. provenance).
pub fn write_tree(root: &XmlNode, comment: Option<&str>) -> Vec<u8> {
    let mut w = Writer::new_with_indent(Cursor::new(Vec::new()), b' ', 2);
    let r: Result<(), String> = (|| {
        w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))
            .map_err(|e| e.to_string())?;
        if let Some(c) = comment {
            // "--" is not allowed inside a comment.
            let safe = c.replace("--", "- -");
            w.write_event(Event::Comment(BytesText::from_escaped(format!(" {safe} "))))
                .map_err(|e| e.to_string())?;
        }
        let mut start = BytesStart::new("root");
        start.push_attribute(("BTCPP_format", "4"));
        start.push_attribute(("main_tree_to_execute", MAIN_TREE));
        w.write_event(Event::Start(start))
            .map_err(|e| e.to_string())?;
        let mut bt = BytesStart::new("BehaviorTree");
        bt.push_attribute(("ID", MAIN_TREE));
        w.write_event(Event::Start(bt)).map_err(|e| e.to_string())?;
        write_node(&mut w, root)?;
        w.write_event(Event::End(BytesEnd::new("BehaviorTree")))
            .map_err(|e| e.to_string())?;
        write_models(&mut w)?;
        w.write_event(Event::End(BytesEnd::new("root")))
            .map_err(|e| e.to_string())?;
        Ok(())
    })();
    // Writing to memory cannot fail.
    debug_assert!(r.is_ok(), "{r:?}");
    let mut bytes = w.into_inner().into_inner();
    bytes.push(b'\n');
    bytes
}

fn write_node(w: &mut Writer<Cursor<Vec<u8>>>, node: &XmlNode) -> Result<(), String> {
    match node {
        XmlNode::Sequence { name, children } | XmlNode::Fallback { name, children } => {
            let tag = if matches!(node, XmlNode::Sequence { .. }) {
                "Sequence"
            } else {
                "Fallback"
            };
            let mut s = BytesStart::new(tag);
            if let Some(n) = name {
                s.push_attribute(("name", n.as_str()));
            }
            w.write_event(Event::Start(s)).map_err(|e| e.to_string())?;
            for c in children {
                write_node(w, c)?;
            }
            w.write_event(Event::End(BytesEnd::new(tag)))
                .map_err(|e| e.to_string())?;
        }
        XmlNode::Action { id, name, ports } => {
            let mut s = BytesStart::new(id.as_str());
            if let Some(n) = name {
                s.push_attribute(("name", n.as_str()));
            }
            for (k, v) in ports {
                s.push_attribute((k.as_str(), v.as_str()));
            }
            w.write_event(Event::Empty(s)).map_err(|e| e.to_string())?;
        }
    }
    Ok(())
}

fn write_models(w: &mut Writer<Cursor<Vec<u8>>>) -> Result<(), String> {
    w.write_event(Event::Start(BytesStart::new("TreeNodesModel")))
        .map_err(|e| e.to_string())?;
    for m in NODE_MODELS {
        let mut s = BytesStart::new("Action");
        s.push_attribute(("ID", m.id));
        w.write_event(Event::Start(s)).map_err(|e| e.to_string())?;
        for p in m.ports {
            let mut ps = BytesStart::new("input_port");
            ps.push_attribute(("name", p.name));
            ps.push_attribute(("type", p.kind));
            w.write_event(Event::Start(ps)).map_err(|e| e.to_string())?;
            w.write_event(Event::Text(BytesText::new(p.doc)))
                .map_err(|e| e.to_string())?;
            w.write_event(Event::End(BytesEnd::new("input_port")))
                .map_err(|e| e.to_string())?;
        }
        w.write_event(Event::Start(BytesStart::new("description")))
            .map_err(|e| e.to_string())?;
        w.write_event(Event::Text(BytesText::new(m.doc)))
            .map_err(|e| e.to_string())?;
        w.write_event(Event::End(BytesEnd::new("description")))
            .map_err(|e| e.to_string())?;
        w.write_event(Event::End(BytesEnd::new("Action")))
            .map_err(|e| e.to_string())?;
    }
    w.write_event(Event::End(BytesEnd::new("TreeNodesModel")))
        .map_err(|e| e.to_string())?;
    Ok(())
}

/// A document read back: the main tree and the declared node models (ID → port names and
/// types).
#[derive(Debug, Clone, PartialEq)]
pub struct ReadTree {
    /// The `main_tree_to_execute` attribute.
    pub main_tree: String,
    /// The `BTCPP_format` attribute.
    pub format: String,
    /// The single child of the main `<BehaviorTree>`.
    pub root: XmlNode,
    /// `(ID, [(port name, type)])` from `<TreeNodesModel>`.
    pub models: Vec<(String, Vec<(String, String)>)>,
}

/// Reads a document written by [`write_tree`] (or any BehaviorTree.CPP v4 file made only of
/// Sequence, Fallback and custom leaves), checking the schematron rules our files rely on:
/// the format is 4, the main tree exists and has exactly one child, every custom node is
/// declared in the `TreeNodesModel` and uses only declared ports.
///
/// # Errors
/// [`XmlError`] saying what is wrong.
pub fn read_tree(text: &str) -> Result<ReadTree, XmlError> {
    let mut reader = Reader::from_str(text);
    reader.config_mut().trim_text(true);
    let mut format = None;
    let mut main = None;
    let mut trees: Vec<(String, Vec<XmlNode>)> = Vec::new();
    let mut models: Vec<(String, Vec<(String, String)>)> = Vec::new();
    // Stack of open control nodes (tag, name, children); None marks a BehaviorTree.
    let mut stack: Vec<(String, Option<String>, Vec<XmlNode>)> = Vec::new();
    let mut in_models = false;
    let mut model: Option<(String, Vec<(String, String)>)> = None;
    let syn = |e: quick_xml::Error| XmlError::Syntax(e.to_string());
    let attrs = |e: &BytesStart| -> Result<Vec<(String, String)>, XmlError> {
        let mut out = Vec::new();
        for a in e.attributes() {
            let a = a.map_err(|e| XmlError::Syntax(e.to_string()))?;
            let k = a.key.0.to_string();
            let v = a
                .normalized_value(quick_xml::XmlVersion::Explicit1_0)
                .map_err(|e| XmlError::Syntax(e.to_string()))?
                .into_owned();
            out.push((k, v));
        }
        Ok(out)
    };
    let get =
        |a: &[(String, String)], k: &str| a.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone());
    loop {
        let ev = reader.read_event().map_err(syn)?;
        let (empty, e) = match &ev {
            Event::Start(e) => (false, e.clone()),
            Event::Empty(e) => (true, e.clone()),
            Event::End(e) => {
                let tag = e.name().0.to_string();
                match tag.as_str() {
                    "TreeNodesModel" => in_models = false,
                    "Action" | "Condition" | "Control" | "Decorator" if in_models => {
                        if let Some(m) = model.take() {
                            models.push(m);
                        }
                    }
                    "Sequence" | "Fallback" if !in_models => {
                        let (t, name, children) = stack
                            .pop()
                            .ok_or_else(|| XmlError::Structure(format!("stray </{tag}>")))?;
                        let node = if t == "Sequence" {
                            XmlNode::Sequence { name, children }
                        } else {
                            XmlNode::Fallback { name, children }
                        };
                        push_child(&mut stack, node)?;
                    }
                    "BehaviorTree" => {
                        let (_, id, children) = stack
                            .pop()
                            .ok_or_else(|| XmlError::Structure("stray </BehaviorTree>".into()))?;
                        trees.push((id.unwrap_or_default(), children));
                    }
                    _ => {}
                }
                continue;
            }
            Event::Eof => break,
            _ => continue,
        };
        let tag = e.name().0.to_string();
        let a = attrs(&e)?;
        if in_models {
            match tag.as_str() {
                "Action" | "Condition" | "Control" | "Decorator" => {
                    let id = get(&a, "ID").ok_or_else(|| {
                        XmlError::Structure(format!("a <{tag}> model without ID"))
                    })?;
                    if empty {
                        models.push((id, Vec::new()));
                    } else {
                        model = Some((id, Vec::new()));
                    }
                }
                "input_port" | "output_port" | "inout_port" => {
                    let name = get(&a, "name")
                        .ok_or_else(|| XmlError::Structure("a port model without name".into()))?;
                    if let Some(m) = model.as_mut() {
                        m.1.push((name, get(&a, "type").unwrap_or_default()));
                    }
                }
                _ => {}
            }
            continue;
        }
        match tag.as_str() {
            "root" => {
                format = get(&a, "BTCPP_format");
                main = get(&a, "main_tree_to_execute");
            }
            "TreeNodesModel" => {
                if !models.is_empty() {
                    return Err(XmlError::Structure(
                        "only a single <TreeNodesModel> is supported".into(),
                    ));
                }
                in_models = !empty;
            }
            "BehaviorTree" => {
                stack.push(("BehaviorTree".into(), get(&a, "ID"), Vec::new()));
            }
            "Sequence" | "Fallback" => {
                let name = get(&a, "name");
                if empty {
                    return Err(XmlError::Structure(format!("<{tag}> without children")));
                }
                stack.push((tag, name, Vec::new()));
            }
            _ => {
                if stack.is_empty() {
                    return Err(XmlError::Structure(format!(
                        "<{tag}> outside a BehaviorTree"
                    )));
                }
                let name = get(&a, "name");
                let ports = a.into_iter().filter(|(k, _)| k != "name").collect();
                let node = XmlNode::Action {
                    id: tag.clone(),
                    name,
                    ports,
                };
                if !empty {
                    return Err(XmlError::Structure(format!(
                        "<{tag}> must have no children"
                    )));
                }
                push_child(&mut stack, node)?;
            }
        }
    }
    let format = format.ok_or_else(|| XmlError::Structure("no <root BTCPP_format>".into()))?;
    if format != "4" {
        return Err(XmlError::Structure(format!(
            "BTCPP_format is {format:?}, expected \"4\""
        )));
    }
    let main =
        main.ok_or_else(|| XmlError::Structure("no main_tree_to_execute attribute".into()))?;
    let (_, mut children) = trees
        .into_iter()
        .find(|(id, _)| *id == main)
        .ok_or_else(|| XmlError::Structure(format!("no <BehaviorTree ID={main:?}>")))?;
    if children.len() != 1 {
        return Err(XmlError::Structure(format!(
            "<BehaviorTree ID={main:?}> has {} children, expected exactly one",
            children.len()
        )));
    }
    let root = children.remove(0);
    check_declared(&root, &models)?;
    Ok(ReadTree {
        main_tree: main,
        format,
        root,
        models,
    })
}

fn push_child(
    stack: &mut [(String, Option<String>, Vec<XmlNode>)],
    node: XmlNode,
) -> Result<(), XmlError> {
    let top = stack
        .last_mut()
        .ok_or_else(|| XmlError::Structure("a node outside a BehaviorTree".into()))?;
    top.2.push(node);
    Ok(())
}

fn check_declared(
    node: &XmlNode,
    models: &[(String, Vec<(String, String)>)],
) -> Result<(), XmlError> {
    match node {
        XmlNode::Sequence { children, .. } | XmlNode::Fallback { children, .. } => {
            children.iter().try_for_each(|c| check_declared(c, models))
        }
        XmlNode::Action { id, ports, .. } => {
            let (_, declared) = models.iter().find(|(m, _)| m == id).ok_or_else(|| {
                XmlError::Structure(format!("<{id}> is not declared in <TreeNodesModel>"))
            })?;
            for (k, _) in ports {
                if !declared.iter().any(|(d, _)| d == k) {
                    return Err(XmlError::Structure(format!(
                        "<{id}> uses port {k:?}, which its model does not declare"
                    )));
                }
            }
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn leaf(id: &str, name: &str, ports: &[(&str, &str)]) -> XmlNode {
        XmlNode::Action {
            id: id.into(),
            name: Some(name.into()),
            ports: ports
                .iter()
                .map(|(k, v)| ((*k).to_string(), (*v).to_string()))
                .collect(),
        }
    }

    fn example() -> XmlNode {
        XmlNode::Sequence {
            name: Some("PersonSearch".into()),
            children: vec![
                XmlNode::Fallback {
                    name: Some("FindPerson".into()),
                    children: vec![
                        leaf(
                            "WaitForPerson",
                            "W_0",
                            &[
                                ("place", "P0"),
                                ("pose", &pose_value(1.0, 2.0, 0.0)),
                                ("timeout", "115.129"),
                            ],
                        ),
                        leaf(
                            "SearchPath",
                            "S_0_1",
                            &[
                                ("from", "P0"),
                                ("to", "P1 <&>"),
                                ("goal", "4.000;2.000;0.0000"),
                            ],
                        ),
                    ],
                },
                leaf("ReturnTo", "R", &[("goal", &pose_value(1.0, 2.0, 0.0))]),
            ],
        }
    }

    #[test]
    fn round_trip_and_rules() {
        let bytes = write_tree(&example(), Some("made by a test -- with dashes"));
        let text = String::from_utf8(bytes.clone()).unwrap();
        assert!(text.starts_with("<?xml version=\"1.0\" encoding=\"UTF-8\"?>"));
        assert!(text.contains("<root BTCPP_format=\"4\" main_tree_to_execute=\"PersonSearch\">"));
        assert!(text.contains("<TreeNodesModel>"));
        assert!(text.contains("P1 &lt;&amp;&gt;"));
        let back = read_tree(&text).unwrap();
        assert_eq!(back.root, example());
        assert_eq!(back.format, "4");
        assert_eq!(back.models.len(), 3);
        assert_eq!(
            back.models[0].1,
            vec![
                ("place".to_string(), "std::string".to_string()),
                ("pose".to_string(), "std::string".to_string()),
                ("timeout".to_string(), "double".to_string())
            ]
        );
        // Deterministic bytes.
        assert_eq!(
            write_tree(&example(), Some("made by a test -- with dashes")),
            bytes
        );
    }

    #[test]
    fn reader_refuses_what_btcpp_would() {
        let good = String::from_utf8(write_tree(&example(), None)).unwrap();
        let cases = [
            (
                good.replace("BTCPP_format=\"4\"", "BTCPP_format=\"3\""),
                "BTCPP_format",
            ),
            (
                good.replace(
                    "main_tree_to_execute=\"PersonSearch\"",
                    "main_tree_to_execute=\"X\"",
                ),
                "no <BehaviorTree",
            ),
            (
                good.replace("<ReturnTo name=\"R\"", "<ReturnTo name=\"R\" speed=\"1\""),
                "does not declare",
            ),
            (
                good.replace("<ReturnTo name=\"R\"", "<GoHome name=\"R\""),
                "not declared",
            ),
            (good.replace("</BehaviorTree>", ""), "malformed"),
        ];
        for (text, want) in cases {
            let err = read_tree(&text).unwrap_err().to_string();
            assert!(err.contains(want), "{err} lacks {want}");
        }
    }
}
