#!/usr/bin/env python3
"""BehaviorTree.CPP conformance check for person-search trees.

Usage: conformance.py CASES.json

CASES.json is a list of {"xml": path, "scripts": {leaf name: [statuses]}, "max_ticks": N}.
For every case this script

1. checks the file's <TreeNodesModel>: every custom node used in the tree is declared, with a
   `type` on every port, and every attribute the tree uses is a declared port;
2. loads a copy of the tree without the custom nodes' port attributes into BehaviorTree.CPP 4
   (the PyPI package behaviortreepy; its simple registration declares no ports), registering
   WaitForPerson, SearchPath and ReturnTo as stateful actions that replay the scripted statuses
   by instance name;
3. ticks the tree until it stops returning RUNNING and records every leaf tick ("+name" when it
   started the leaf, "name" while running) and halt ("!name").

It prints a JSON list of {"status", "ticks", "trace", "model_errors"}; exit code 0 unless the
input is unreadable.
"""
import json
import sys
import xml.etree.ElementTree as ET

import behaviortreepy as bt

CUSTOM = ("WaitForPerson", "SearchPath", "ReturnTo")
BUILTIN = ("Sequence", "Fallback")


def check_models(root):
    errors = []
    models = {}
    tnm = root.findall("TreeNodesModel")
    if len(tnm) != 1:
        errors.append(f"expected one <TreeNodesModel>, found {len(tnm)}")
        return errors
    for m in tnm[0]:
        ports = {}
        for p in m:
            if p.tag in ("input_port", "output_port", "inout_port"):
                if not p.get("type"):
                    errors.append(f"{m.get('ID')}: port {p.get('name')} has no type")
                if not (p.text or "").strip():
                    errors.append(f"{m.get('ID')}: port {p.get('name')} has no description")
                ports[p.get("name")] = p.get("type")
        models[m.get("ID")] = ports
    for tree in root.findall("BehaviorTree"):
        for node in tree.iter():
            if node.tag in CUSTOM:
                if node.tag not in models:
                    errors.append(f"<{node.tag}> is not declared in <TreeNodesModel>")
                    continue
                for attr in node.attrib:
                    if attr != "name" and attr not in models[node.tag]:
                        errors.append(f"<{node.tag}> uses undeclared port {attr}")
            elif node.tag not in BUILTIN + ("BehaviorTree",):
                errors.append(f"unexpected node <{node.tag}>")
    return errors


def stripped(root):
    for tree in root.findall("BehaviorTree"):
        for node in tree.iter():
            if node.tag in CUSTOM:
                for attr in list(node.attrib):
                    if attr != "name":
                        del node.attrib[attr]
    for tnm in root.findall("TreeNodesModel"):
        root.remove(tnm)
    return ET.tostring(root, encoding="unicode")


def run_case(case):
    root = ET.parse(case["xml"]).getroot()
    model_errors = check_models(root)
    scripts = case["scripts"]
    used = {}
    trace = []

    def step(node, start):
        name = node.name()
        trace.append(("+" if start else "") + name)
        i = used.get(name, 0)
        used[name] = i + 1
        s = scripts.get(name, [])
        return getattr(bt.NodeStatus, s[i] if i < len(s) else "FAILURE")

    def halted(node):
        trace.append("!" + node.name())

    factory = bt.BehaviorTreeFactory()
    for t in CUSTOM:
        factory.register_simple_stateful_action(
            t, lambda n: step(n, True), lambda n: step(n, False), halted
        )
    tree = factory.create_tree_from_text(stripped(root))
    status = bt.NodeStatus.RUNNING
    ticks = 0
    while status == bt.NodeStatus.RUNNING and ticks < case.get("max_ticks", 1000):
        status = tree.tick_once()
        ticks += 1
    return {
        "status": str(status).split(".")[-1],
        "ticks": ticks,
        "trace": trace,
        "model_errors": model_errors,
    }


def main():
    with open(sys.argv[1], encoding="utf-8") as f:
        cases = json.load(f)
    print(json.dumps([run_case(c) for c in cases]))


if __name__ == "__main__":
    main()
