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


def to_tree(h: Hierarchy) -> str:
    lines = [f"{h.name}  (simulator: {h.simulator_name})"]
    seen: set[str] = set()

    def walk(node: Node, prefix: str, binding: str, last: bool) -> None:
        branch = "└── " if last else "├── "
        lines.append(f"{prefix}{branch}{_label(node)}{binding}  [{_how(node)}]")
        if node.name in seen and node.children:
            lines.append(f"{prefix}{'    ' if last else '│   '}└── … (shown above)")
            return
        seen.add(node.name)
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
