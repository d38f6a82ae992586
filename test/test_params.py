"""The one table of node parameters (ros/params.py) and of topic QoS (ros/qos.py), and what must agree with them.

config/params.yaml, the launch file and docs/ros.md are read as a user
reads them and compared with the tables; the nodes' sources are read with
:mod:`ast` so that no node declares or reads a parameter outside the table.
One test declares a node's parameters through rclpy and reads them back.
"""

from __future__ import annotations

import ast
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml
from test_ros_support import domain_id

from oeg_ros.core.errors import UsageError
from oeg_ros.ros import params
from oeg_ros.ros.qos import TOPIC_QOS

ROOT = Path(__file__).resolve().parents[1]
ROS_MD = ROOT / "docs" / "ros.md"


def table_rows(text: str, header: str) -> list[list[str]]:
    """Return the cells of every row of the Markdown table whose header row starts with ``| header |``."""
    rows: list[list[str]] = []
    inside = False
    for line in text.splitlines():
        if line.startswith(f"| {header} |"):
            inside = True
            continue
        if inside and not line.startswith("|"):
            inside = False
        if inside and not line.startswith("| ---"):
            rows.append([c.strip() for c in line.strip().strip("|").split("|")])
    return rows


# -- the table itself -------------------------------------------------------------------------------------------


def test_no_node_has_two_parameters_of_one_name_and_every_node_has_parameters() -> None:
    for node in params.NODES:
        names = [s.name for s in params.PARAMS if node in s.nodes]
        assert len(names) == len(set(names)), node
        assert "autostart" in names
    for spec in params.PARAMS:
        assert set(spec.nodes) <= set(params.NODES), spec.name
        assert spec.meaning and spec.nodes


def test_a_float_parameter_takes_an_integer_and_a_bad_choice_names_the_parameter() -> None:
    spec = params.specs_of(params.EXECUTOR)["step_duration_s"]
    assert spec.check(0) == 0.0 and isinstance(spec.check(0), float)
    with pytest.raises(UsageError, match="step_duration_s must be a number"):
        spec.check("fast")
    with pytest.raises(UsageError, match="step_duration_s must be a number"):
        spec.check(True)
    with pytest.raises(UsageError, match="explicability must be one of tie-robust, plan, not 'loose'"):
        params.specs_of(params.EXPLAINER)["explicability"].check("loose")
    with pytest.raises(UsageError, match="parameter missions must be a int"):
        params.specs_of(params.EXECUTOR)["missions"].check(False)


def test_a_demo_file_default_is_found_in_the_shipped_scenario() -> None:
    path = Path(str(params.default(params.EXPLAINER, "robot_domain")))
    assert path.name == "demo_robot_domain.pddl" and path.is_file()


# -- what must agree with it -----------------------------------------------------------------------------------


def test_params_yaml_lists_every_parameter_but_the_model_files_with_the_tables_default() -> None:
    sections = yaml.safe_load((ROOT / "config" / "params.yaml").read_text())
    assert set(sections) == set(params.NODES)
    for node in params.NODES:
        given = sections[node]["ros__parameters"]
        specs = params.specs_of(node)
        assert set(given) == {n for n, s in specs.items() if not s.demo}, node
        for name, value in given.items():
            assert specs[name].check(value) == specs[name].default, (node, name, value)


def launch_nodes() -> tuple[dict[str, str], list[tuple[str, set[str]]]]:
    """Return the launch file's arguments (name -> default) and, per Node, its name and the parameters it sets."""
    tree = ast.parse((ROOT / "launch" / "demo.launch.py").read_text())
    arguments: dict[str, str] = {}
    nodes: list[tuple[str, set[str]]] = []
    for call in ast.walk(tree):
        if not isinstance(call, ast.Call) or not isinstance(call.func, ast.Name):
            continue
        kw = {k.arg: k.value for k in call.keywords}
        if call.func.id == "DeclareLaunchArgument":
            arguments[ast.literal_eval(call.args[0])] = ast.literal_eval(kw["default_value"])
        elif call.func.id == "Node":
            given = {ast.literal_eval(k) for p in kw["parameters"].elts if isinstance(p, ast.Dict)  # type: ignore[attr-defined]
                     for k in p.keys if k is not None}
            nodes.append((ast.literal_eval(kw["name"]), given))
    return arguments, nodes


def test_the_launch_file_sets_only_parameters_of_the_table_and_its_defaults_are_the_tables() -> None:
    arguments, nodes = launch_nodes()
    assert nodes
    for name, given in nodes:
        assert given <= set(params.specs_of(name)), name
    # A launch argument that stands for a parameter defaults to the parameter's default.
    assert arguments["strategy"] == params.default(params.EXPLAINER, "strategy")
    assert arguments["record"] == params.default(params.RECORDER, "file")


def test_docs_ros_md_documents_every_parameter_with_its_nodes_type_and_default() -> None:
    rows = table_rows(ROS_MD.read_text(), "parameter")
    documented = {}
    for name, nodes, kind, shown, meaning in rows:
        names = frozenset(params.NODES) if nodes == "all" else frozenset(n.strip() for n in nodes.split(","))
        documented[(name.strip("`"), names)] = (kind, shown, meaning)
    expected = {(s.name, frozenset(s.nodes)): s for s in params.PARAMS}
    assert set(documented) == set(expected), set(documented) ^ set(expected)
    for key, spec in expected.items():
        kind, shown, meaning = documented[key]
        assert (kind, shown) == (spec.type.__name__, f"`{spec.shown_default()}`"), key
        assert meaning, key


def test_every_parameter_the_docs_set_on_a_command_line_exists() -> None:
    names = {s.name for s in params.PARAMS}
    texts = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    for path in texts:
        for name in re.findall(r"-p (\w+):=", path.read_text()):
            assert name in names, (path.name, name)


def test_docs_ros_md_gives_every_topic_the_qos_of_the_table() -> None:
    rows = table_rows(ROS_MD.read_text(), "topic")
    documented = {row[0].strip("`"): row[3] for row in rows}
    assert set(documented) == set(TOPIC_QOS)
    for topic, qos in TOPIC_QOS.items():
        assert documented[topic] == qos.describe(), topic


# -- the nodes use the table -------------------------------------------------------------------------------------


def test_no_node_declares_or_reads_a_parameter_outside_the_table() -> None:
    names = {s.name for s in params.PARAMS}
    for path in sorted((ROOT / "oeg_ros" / "ros").glob("*.py")):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
                if node.func.attr == "declare_parameter":
                    assert path.name == "common.py", f"{path.name} declares a parameter itself"
                if node.func.attr == "param" and node.args and isinstance(node.args[0], ast.Constant):
                    assert node.args[0].value in names, (path.name, node.args[0].value)
            # par["name"], par = self.params()
            if (isinstance(node, ast.Subscript) and isinstance(node.value, ast.Name) and node.value.id == "par"
                    and isinstance(node.slice, ast.Constant) and isinstance(node.slice.value, str)
                    and path.name != "demo.py"):
                assert node.slice.value in names, (path.name, node.slice.value)


@pytest.fixture
def context() -> Iterator[Any]:
    """An rclpy context of its own, on a domain of this test."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id())
    yield ctx
    rclpy.shutdown(context=ctx)


def bare_node(kind: str, context: Any, **overrides: Any) -> Any:
    from rclpy.parameter import Parameter

    from oeg_ros.ros.common import JsonNode

    return JsonNode(kind, context=context, parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()])


def test_a_node_declares_its_parameters_read_only_with_the_tables_meaning(context: Any) -> None:
    from rclpy.parameter import Parameter

    node = bare_node(params.EXECUTOR, context, step_duration_s=0, missions=3)
    try:
        values = node.params()
        specs = params.specs_of(params.EXECUTOR)
        assert set(values) == set(specs)
        assert values["step_duration_s"] == 0.0 and isinstance(values["step_duration_s"], float)
        assert values["missions"] == 3
        assert values["planner_timeout_s"] == 60.0 and values["robot_domain"].endswith("demo_robot_domain.pddl")
        for desc in node.describe_parameters(list(specs)):
            assert desc.read_only and desc.description == specs[desc.name].description()
        assert not node.set_parameters([Parameter("missions", value=5)])[0].successful
    finally:
        node.destroy_node()


def test_a_bad_choice_stops_a_node_with_a_usage_error(context: Any) -> None:
    node = bare_node(params.HUMAN, context, source="ros1")
    try:
        with pytest.raises(UsageError, match="source must be one of oeg, plansys2, not 'ros1'"):
            node.params()
    finally:
        node.destroy_node()
