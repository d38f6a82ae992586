"""The package as a ROS user builds and runs it: ``colcon build``, then what ``ros2 run`` finds.

One colcon build of a copy of the package into a temporary folder serves
every test here (about two seconds). The installed executables are run from
install/oeg_ros/lib/oeg_ros/ in the environment colcon's own
``local_setup.sh`` makes (there is no ``ros2`` CLI here), so they import the
installed copy and find their data through the ament index in share/.
The launch file is checked against the package it names: launch_ros cannot
be installed here, so it is imported with stand-ins that record its calls.
"""

from __future__ import annotations

import ast
import os
import shutil
import signal
import subprocess
import sys
import types
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml
from test_ros_support import Recorder, domain_id

ROOT = Path(__file__).resolve().parents[1]
PACKAGE_FILES = ("setup.py", "setup.cfg", "package.xml", "resource", "config", "data", "msg_schemas", "launch",
                 "oeg_ros")
NODES = ("explainer", "mock_human", "rover_executor", "recorder", "display")


def colcon() -> list[str]:
    exe = Path(sys.executable).parent / "colcon"
    if exe.is_file():
        return [str(exe)]
    found = shutil.which("colcon")
    if found is None:
        pytest.fail("colcon is not installed (requirements.txt pins colcon-core and colcon-ros)")
    return [found]


@pytest.fixture(scope="module")
def install(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Path, dict[str, str]]]:
    """Build a copy of the package with colcon; return (install prefix, environment of local_setup.sh)."""
    ws = tmp_path_factory.mktemp("colcon_ws")
    src = ws / "src" / "oeg_ros"
    src.mkdir(parents=True)
    for name in PACKAGE_FILES:
        (shutil.copytree if (ROOT / name).is_dir() else shutil.copy2)(
            ROOT / name, src / name, **({"ignore": shutil.ignore_patterns("__pycache__")} if (ROOT / name).is_dir()
                                        else {}))
    env = {k: v for k, v in os.environ.items() if not k.startswith(("AMENT_", "COLCON_"))}
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    res = subprocess.run([*colcon(), "--log-base", str(ws / "log"), "build", "--base-paths", str(ws / "src"),
                          "--build-base", str(ws / "build"), "--install-base", str(ws / "install"),
                          "--event-handlers", "console_direct-"],
                         cwd=ws, env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    # The environment a user gets from `. install/local_setup.sh`.
    dump = subprocess.run(["bash", "-c", f". {ws / 'install' / 'local_setup.sh'} && env -0"], env=env,
                          capture_output=True, timeout=60, check=True).stdout
    run_env = dict(item.split("=", 1) for item in dump.decode().split("\0") if "=" in item)
    run_env.update(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_LOG_DIR=str(ws / "ros_log"), PYTHONUNBUFFERED="1")
    run_env.pop("ROS_STATIC_PEERS", None)
    yield ws / "install", run_env


def installed(install: Path, *parts: str) -> Path:
    return install / "oeg_ros" / Path(*parts)


def test_the_install_holds_every_executable_where_ros2_run_looks_and_the_share_folder(install: Any) -> None:
    prefix, _ = install
    lib = installed(prefix, "lib", "oeg_ros")
    for node in (*NODES, "oeg"):
        assert (lib / node).is_file() and os.access(lib / node, os.X_OK), f"{node} not in {lib}"
    share = installed(prefix, "share", "oeg_ros")
    assert (share / "package.xml").is_file()
    assert sorted(p.name for p in (share / "config").iterdir()) == sorted(p.name for p in (ROOT / "config").iterdir())
    assert sorted(p.name for p in (share / "msg_schemas").glob("*.json")) == sorted(
        p.name for p in (ROOT / "msg_schemas").glob("*.json"))
    assert (share / "launch" / "demo.launch.py").is_file()
    assert (prefix / "oeg_ros" / "share" / "ament_index" / "resource_index" / "packages" / "oeg_ros").is_file()


def test_installed_code_finds_its_data_through_the_ament_index(install: Any) -> None:
    prefix, env = install
    probe = ("import oeg_ros, oeg_ros.protocol.messages as m, oeg_ros.resources as r;"
             "print(oeg_ros.__file__); print(r.demo_dir()); print(m.schema_dir())")
    out = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True, timeout=60, cwd=prefix)
    assert out.returncode == 0, out.stderr
    module, config, schemas = out.stdout.split()
    assert Path(module).is_relative_to(prefix), "the installed copy must shadow the source tree"
    share = installed(prefix, "share", "oeg_ros")
    assert (Path(config), Path(schemas)) == (share / "config", share / "msg_schemas")


@pytest.mark.ros
def test_each_installed_node_starts_and_stops_on_sigint(
    install: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    prefix, env = install
    domain = domain_id()
    env = dict(env, ROS_DOMAIN_ID=str(domain))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.setenv("ROS_LOG_DIR", str(tmp_path / "ros_log"))
    extra = {"recorder": ["-p", f"file:={tmp_path / 'run.mcap'}"], "rover_executor": ["-p", "step_duration_s:=0.0"],
             "display": ["-p", "port:=0"]}
    procs = {}
    rec = Recorder(domain)
    try:
        for node in NODES:
            with (tmp_path / f"{node}.log").open("w") as fh:
                cmd = [str(installed(prefix, "lib", "oeg_ros", node)), "--ros-args", *extra.get(node, [])]
                procs[node] = subprocess.Popen(cmd, env=env, stdout=fh, stderr=subprocess.STDOUT, text=True,
                                               start_new_session=True)
        # A node is up once its diagnostics arrive (every node publishes them once a second).
        rec.spin_until(lambda: set(NODES) <= set(rec.diag) or any(p.poll() is not None for p in procs.values()),
                       120, f"diagnostics of {NODES}")
        dead = {n: (tmp_path / f"{n}.log").read_text() for n, p in procs.items() if p.poll() is not None}
        assert dead == {}
        assert "differences between models" in (tmp_path / "explainer.log").read_text()
    finally:
        rec.close()
        for proc in procs.values():
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGINT)
        codes = {}
        for node, proc in procs.items():
            try:
                codes[node] = proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                codes[node] = proc.wait()
    assert all(code in (0, -signal.SIGINT) for code in codes.values()), codes
    assert (tmp_path / "run.mcap").stat().st_size > 0


def test_installed_nodes_given_a_bad_parameter_exit_with_the_documented_code(install: Any, tmp_path: Path) -> None:
    prefix, env = install
    env = dict(env, ROS_DOMAIN_ID=str(domain_id()))
    cases = {  # docs/ros.md, "Parameters": 2 usage, 3 bad model, 4 bad plan
        "explainer": (["-p", "strategy:=magic"], 2),
        "mock_human": (["-p", f"human_domain:={tmp_path / 'nope.pddl'}"], 3),
        "rover_executor": (["-p", f"plan_file:={tmp_path / 'nope.plan'}"], 4),
        "recorder": ([], 2),  # no file to record to
        "display": (["-p", "port:=70000"], 2),
    }
    procs = {node: subprocess.Popen([str(installed(prefix, "lib", "oeg_ros", node)), "--ros-args", *args], env=env,
                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for node, (args, _) in cases.items()}
    for node, proc in procs.items():
        out, err = proc.communicate(timeout=120)
        assert proc.returncode == cases[node][1], (node, out, err)
        assert "cannot start" in out + err and "Traceback" not in err, (node, err)


def test_setup_cfg_installs_scripts_where_ros2_run_looks() -> None:
    import configparser

    cfg = configparser.ConfigParser()
    cfg.read(ROOT / "setup.cfg")
    assert cfg["install"]["install_scripts"] == "$base/lib/oeg_ros"
    assert cfg["develop"]["script_dir"] == "$base/lib/oeg_ros"


# -- the launch file -------------------------------------------------------------------------------------


class Recorded:
    """A stand-in for a launch action or substitution: keeps its arguments."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.args, self.kwargs = args, kwargs


def stand_ins(share: Path) -> dict[str, types.ModuleType]:
    def module(name: str, **attrs: Any) -> types.ModuleType:
        m = types.ModuleType(name)
        m.__dict__.update(attrs)
        return m

    kinds = {n: type(n, (Recorded,), {}) for n in ("LaunchDescription", "DeclareLaunchArgument", "IfCondition",
                                                    "LaunchConfiguration", "PythonExpression", "Node")}
    return {
        "launch": module("launch", LaunchDescription=kinds["LaunchDescription"]),
        "launch.actions": module("launch.actions", DeclareLaunchArgument=kinds["DeclareLaunchArgument"]),
        "launch.conditions": module("launch.conditions", IfCondition=kinds["IfCondition"]),
        "launch.substitutions": module("launch.substitutions", LaunchConfiguration=kinds["LaunchConfiguration"],
                                       PythonExpression=kinds["PythonExpression"]),
        "launch_ros": module("launch_ros"),
        "launch_ros.actions": module("launch_ros.actions", Node=kinds["Node"]),
        "ament_index_python": module("ament_index_python"),
        "ament_index_python.packages": module("ament_index_python.packages",
                                              get_package_share_directory=lambda pkg: str(share)),
    }


def declared_parameters(node: str) -> set[str]:
    """Return the names a node declares: the table of oeg_ros/ros/params.py (test_params.py checks the nodes use it)."""
    from oeg_ros.ros import params

    return set(params.specs_of(node))


def entry_points() -> set[str]:
    tree = ast.parse((ROOT / "setup.py").read_text())
    for d in ast.walk(tree):
        if isinstance(d, ast.Dict):
            for k, v in zip(d.keys, d.values):
                if isinstance(k, ast.Constant) and k.value == "console_scripts":
                    return {ast.literal_eval(e).split("=")[0].strip() for e in v.elts}  # type: ignore[attr-defined]
    return set()


def test_the_launch_file_names_only_executables_parameters_and_files_the_package_installs(
    install: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    prefix, _ = install
    share = installed(prefix, "share", "oeg_ros")
    for name, mod in stand_ins(share).items():
        monkeypatch.setitem(sys.modules, name, mod)
    ns: dict[str, Any] = {}
    path = share / "launch" / "demo.launch.py"
    exec(compile(path.read_text(), str(path), "exec"), ns)  # noqa: S102 - the file under test
    desc = ns["generate_launch_description"]()
    actions = desc.args[0]
    nodes = [a for a in actions if type(a).__name__ == "Node"]
    declared = {a.args[0] for a in actions if type(a).__name__ == "DeclareLaunchArgument"}
    assert {n.kwargs["executable"] for n in nodes} == {"explainer", "mock_human", "rover_executor", "recorder"}
    assert {n.kwargs["package"] for n in nodes} == {"oeg_ros"}
    assert {n.kwargs["executable"] for n in nodes} <= entry_points()
    for n in nodes:
        exe = n.kwargs["executable"]
        files = [p for p in n.kwargs["parameters"] if isinstance(p, str)]
        assert files == [str(share / "config" / "params.yaml")] and Path(files[0]).is_file()
        params = yaml.safe_load(Path(files[0]).read_text())[n.kwargs["name"]]["ros__parameters"]
        overrides = {k for p in n.kwargs["parameters"] if isinstance(p, dict) for k in p}
        assert set(params) | overrides <= declared_parameters(exe), exe
        for p in n.kwargs["parameters"]:
            for v in (p.values() if isinstance(p, dict) else ()):
                if type(v).__name__ == "LaunchConfiguration":
                    assert v.args[0] in declared
    # The recorder runs only when record:= names a file.
    (rec,) = [n for n in nodes if n.kwargs["executable"] == "recorder"]
    assert type(rec.kwargs["condition"]).__name__ == "IfCondition"
    # The executor is last: it starts the plan once the others listen.
    assert nodes[-1].kwargs["executable"] == "rover_executor"
