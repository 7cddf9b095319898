"""Text and Graphviz views of a hierarchy (``hrlkit show``)."""

from __future__ import annotations

from .hierarchy import Hierarchy, Node


def _label(node: Node) -> str:
    params = f"({', '.join(node.params)})" if node.params else ""
    return node.name + params


def _how(node: Node) -> str:
    if node.kind == "primitive":
        return "primitive"
    if node.kind == "behaviour":
        return f"hard-coded: {type(node.behaviour).__name__}" if node.behaviour is not None else "hard-coded"
    return f"learned: {node.learner_name}"


def _text(value: object) -> str:
    """A termination or abstraction as the file writes it: an expression, a list of names, or {name, params}."""
    if isinstance(value, list):
        return "[" + ", ".join(map(str, value)) + "]"
    if isinstance(value, dict):
        params = value.get("params") or {}
        inner = ", ".join(f"{k}={v}" for k, v in params.items())
        return f"{value.get('name')}({inner})"
    return " ".join(str(value).split())


def details(h: Hierarchy, node: Node) -> list[str]:
    """What the file says a task is: its doc, when it ends, what it sees (the default: everything)."""
    spec = h.raw["tasks"].get(node.name, {}) if isinstance(h.raw.get("tasks"), dict) else {}
    out = []
    if node.doc:
        out.append(" ".join(node.doc.split()))
    if "termination" in spec:
        out.append(f"ends when: {_text(spec['termination'])}")
    if node.kind != "behaviour" or "abstraction" in spec:
        out.append(f"abstraction: {_text(spec['abstraction']) if 'abstraction' in spec else 'everything'}")
    return out


def to_tree(h: Hierarchy) -> str:
    lines = [f"{h.name}  (simulator: {h.simulator_name})"]
    seen: set[str] = set()

    def walk(node: Node, prefix: str, binding: str, last: bool) -> None:
        branch = "└── " if last else "├── "
        how = _how(node)
        if node.kind == "primitive":  # one line: what it does and what its value sees
            how += "; " + "; ".join(details(h, node))
        lines.append(f"{prefix}{branch}{_label(node)}{binding}  [{how}]")
        inner = prefix + ("    " if last else "│   ")
        if node.name in seen and node.children:
            lines.append(f"{inner}└── … (shown above)")
            return
        first = node.name not in seen
        seen.add(node.name)
        if first and node.kind != "primitive":
            bar = "│ " if node.children else "  "
            lines.extend(f"{inner}{bar} {line}" for line in details(h, node))
        kids = node.children
        for i, spec in enumerate(kids):
            raw = h.raw["tasks"][node.name]["children"][spec.slot]
            bind = ""
            if isinstance(raw, dict) and raw.get("bind"):
                bind = " with " + ", ".join(
                    f"{k}={v if not isinstance(v, dict) else 'each of ' + str(v.get('domain'))}"
                    for k, v in raw["bind"].items()
                )
            walk(spec.node, prefix + ("    " if last else "│   "), bind, i == len(kids) - 1)

    walk(h.root, "", "", True)
    return "\n".join(lines)


def to_dot(h: Hierarchy) -> str:
    """Graphviz dot: composite learned tasks bold boxes, hard-coded dashed, primitives ellipses."""
    out = [f'digraph "{h.name}" {{', "  rankdir=TB;", '  node [fontname="Helvetica"];']
    for node in h.nodes.values():
        if node.kind == "primitive":
            style = "shape=ellipse"
        elif node.kind == "behaviour":
            style = "shape=box, style=dashed"
        else:
            style = "shape=box, style=bold"
        out.append(f'  "{node.name}" [label="{_label(node)}\\n{_how(node)}", {style}];')
    for node in h.nodes.values():
        for spec in node.children:
            raw = h.raw["tasks"][node.name]["children"][spec.slot]
            label = ""
            if isinstance(raw, dict) and raw.get("bind"):
                label = ", ".join(
                    f"{k}={v if not isinstance(v, dict) else v.get('domain')}" for k, v in raw["bind"].items()
                )
            attr = f' [label="{label}"]' if label else ""
            out.append(f'  "{node.name}" -> "{spec.node.name}"{attr};')
    out.append("}")
    return "\n".join(out)
