"""Every parameter of every oeg_ros node, in one table: name, default (and so type), meaning, nodes.

The nodes declare from it (:meth:`oeg_ros.ros.common.JsonNode.params`, read
only, with the meaning as the descriptor's description); config/params.yaml,
the launch file and docs/ros.md are checked against it by
``test/test_params.py``, and ``oeg demo`` takes its defaults from it where
they are the same. Adding a parameter is one line here (then the tests ask
for it in params.yaml and the docs). The table is plain frozen values and
this module imports no rclpy, so the ``oeg`` command can read it without ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from oeg_ros.core.errors import UsageError
from oeg_ros.core.explicability import MODES
from oeg_ros.human.speech import OUTPUTS
from oeg_ros.human.web import QUESTIONS_PER_S
from oeg_ros.planners.pddl_io import PLANNERS
from oeg_ros.protocol.answers import QUESTION_BUDGET_S
from oeg_ros.protocol.session import NODE_STRATEGIES
from oeg_ros.resources import demo_dir
from oeg_ros.ros.qos import ACTION_EXECUTION_INFO, EXECUTING_PLAN, EXECUTION_TRACE

Value = bool | int | float | str

EXECUTOR, EXPLAINER, HUMAN = "rover_executor", "explainer", "mock_human"
BRIDGE, SIM, RECORDER, DISPLAY = "plansys2_bridge", "plansys2_executor_sim", "recorder", "display"
NODES = (EXECUTOR, EXPLAINER, HUMAN, BRIDGE, SIM, RECORDER, DISPLAY)
MODELS = (EXECUTOR, EXPLAINER, HUMAN, BRIDGE, SIM)  # the nodes that read M^R and call a planner
EXPLAINERS = (EXPLAINER, BRIDGE)
HUMANS = (EXPLAINER, HUMAN, BRIDGE)  # the nodes that read M^H
SOURCES = ("oeg", "plansys2")  # whose executor the mock human watches


@dataclass(frozen=True)
class ParamSpec:
    """One parameter as the nodes in ``nodes`` declare it.

    ``demo``: the default is this file of the shipped demo scenario (found at
    run time, so it is left out of params.yaml). ``choices``: the values it
    accepts, checked when the node starts (strategy and planner are checked
    where they are used, whose errors name the choices too). A float parameter also accepts an
    integer (``step_duration_s:=0``).
    """

    name: str
    default: Value
    meaning: str
    nodes: tuple[str, ...]
    choices: tuple[str, ...] = ()
    demo: str = ""
    read_only: bool = True

    @property
    def type(self) -> type:
        return type(self.default)

    def default_value(self) -> Value:
        return str(demo_dir() / self.demo) if self.demo else self.default

    def shown_default(self) -> str:
        """The default as the docs write it: ``config/<file>`` for a demo file, ``""`` for an empty string."""
        if self.demo:
            return f"config/{self.demo}"
        if isinstance(self.default, bool):
            return str(self.default).lower()
        return '""' if self.default == "" else str(self.default)

    def description(self) -> str:
        extra = f" (one of: {', '.join(self.choices)})" if self.choices else ""
        return self.meaning + extra

    def check(self, value: object) -> Value:
        """Return ``value`` as this parameter's type; UsageError naming the parameter when it is not one."""
        if self.type is float:
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
                raise UsageError(f"parameter {self.name} must be a number, not {value!r}")
            return float(value)
        if not isinstance(value, self.type) or (self.type is int and isinstance(value, bool)):
            raise UsageError(f"parameter {self.name} must be a {self.type.__name__}, not {value!r}")
        if self.choices and value not in self.choices:
            raise UsageError(f"{self.name} must be one of {', '.join(self.choices)}, not {value!r}")
        return value  # type: ignore[return-value]


P = ParamSpec
PARAMS: tuple[ParamSpec, ...] = (
    # -- the models and the planner ---------------------------------------------------------------------
    P("robot_domain", "", "PDDL domain of the robot model M^R (the mock human takes the vocabulary of "
      "explanations from it)", MODELS, demo="demo_robot_domain.pddl"),
    P("robot_problem", "", "PDDL problem of M^R", MODELS, demo="demo_problem.pddl"),
    P("human_domain", "", "PDDL domain of the human model M^H", HUMANS, demo="demo_human_domain.pddl"),
    P("human_problem", "", "PDDL problem of M^H; empty: the robot's", HUMANS),
    P("planner", PLANNERS[0], f"optimal planner: {' or '.join(PLANNERS)}", MODELS),
    P("planner_timeout_s", 60.0, "seconds per planner call; on a timeout the explainer clears the step with a "
      "fallback explanation", MODELS),
    P("explicability", MODES[0], "when a step is explicable (docs/semantics.md)", HUMANS, choices=MODES),
    # -- the explainers -------------------------------------------------------------------------------------
    P("strategy", "oeg", f"explanation strategy: {', '.join(NODE_STRATEGIES)}", EXPLAINERS),
    P("phrases", "auto", "YAML narration phrases (the explanations' words, the steps' words on /plan, and the "
      "mock human's words for PlanSys2's steps); auto: "
      "the demo's on the demo robot model, else the lexicon inferred from the domain; empty: the inferred lexicon",
      (*EXPLAINERS, EXECUTOR, HUMAN)),
    P("follow_run", "", "executor run to follow (the run id of its plan_ids); empty: the run of the first plan "
      "adopted; '*': any run, the latest plan takes over", (EXPLAINER, HUMAN)),
    P("timeline_file", "", "append the scan's work intervals as JSON lines (empty: off; oeg demo --timeline "
      "draws them)", (EXPLAINER,)),
    P("max_wait_s", 0.0, "longest wait of a PENDING step for its check; past it the step is cleared with a safe "
      "explanation, not minimal (docs/deadlines.md); 0: no bound", (EXPLAINER,)),
    P("question_budget_s", QUESTION_BUDGET_S, "planner seconds one why-not answer may take; past them the answer "
      "says it is not sure", (EXPLAINER,)),
    # -- rover_executor -------------------------------------------------------------------------------------
    P("plan_file", "", "IPC plan to run, checked valid and optimal in M^R; empty: an optimal plan of M^R",
      (EXECUTOR,)),
    P("step_duration_s", 1.0, "simulated seconds per step (tests use 0)", (EXECUTOR,)),
    P("wait_for_explainer", True, "wait for clearance on /explainer/status before each step", (EXECUTOR,)),
    P("clearance_timeout_s", 120.0, "longest wait for a clearance; then the step runs anyway, logged and counted "
      "on /diagnostics", (EXECUTOR,)),
    P("announce_period_s", 1.0, "re-announce a PENDING step this often while waiting (a restarted explainer "
      "picks it up)", (EXECUTOR,)),
    P("fail_at_step", -1, "inject one failure at this step of the first plan, then replan (-1: off)",
      (EXECUTOR, SIM)),
    P("fail_every", 0, "a step fails every this many executed steps (0: off; oeg soak)", (EXECUTOR,)),
    P("missions", 1, "run the mission this many times, each from the initial state", (EXECUTOR,)),
    P("min_subscribers", 0, "start once /plan_step and /plan have this many subscribers (or after "
      "discovery_timeout_s)", (EXECUTOR,)),
    P("discovery_timeout_s", 30.0, "longest wait, in seconds, for min_subscribers", (EXECUTOR, SIM)),
    P("timeline_file", "", "append every step event (announce, clear, start, finish) as JSON lines (empty: "
      "off; oeg demo --timeline sets it)", (EXECUTOR,)),
    # -- mock_human -----------------------------------------------------------------------------------------
    P("transcript", False, "print what the person experiences on stdout (oeg demo sets it)", (HUMAN,)),
    P("explanation_wait_s", 10.0, "longest wait for a message another one overtook (e.g. the explanation the "
      "executor says was given for a step)", (HUMAN,)),
    P("source", SOURCES[0], "whose executor to watch: oeg (rover_executor's /plan, /plan_step) or plansys2 "
      "(PlanSys2's executing_plan, action_execution_info)", (HUMAN,), choices=SOURCES),
    # -- plansys2_bridge ------------------------------------------------------------------------------------
    P("executing_plan_topic", EXECUTING_PLAN, "PlanSys2's plan topic", (BRIDGE,)),
    P("action_execution_info_topic", ACTION_EXECUTION_INFO, "PlanSys2's progress topic", (BRIDGE,)),
    P("warm_up", True, "solve M^R and M^H from their initial states at start (the first questions of any "
      "plan's scan), so the first explanations are not late", (BRIDGE,)),
    P("execution_trace_topic", EXECUTION_TRACE, "PlanSys2's execution trace (plansys2_msgs/ExecutionEvent)",
      (BRIDGE,)),
    P("event_wait_s", 2.0, "tell a wait once it is this long", (BRIDGE,)),
    P("event_shift_s", 1.0, "tell a shift of the plan of at least this much", (BRIDGE,)),
    P("event_trace_wait_s", 2.0, "with a trace, wait this long for its word on a failure that "
      "action_execution_info reported", (BRIDGE,)),
    P("event_max_age_s", 60.0, "events older than this are not told", (BRIDGE,)),
    # -- plansys2_executor_sim ------------------------------------------------------------------------------
    P("plan_file", "", "plan to run, any plan valid in M^R; empty: an optimal plan", (SIM,)),
    P("step_duration_s", 1.0, "how long each step really takes (0: at once)", (SIM,)),
    P("planned_step_s", 1.0, "each step's duration in the published plan", (SIM,)),
    P("start_delay_s", 0.0, "seconds from publishing the plan to its first action", (SIM,)),
    P("fail_reason", "its performer gave up (injected failure)", "why the injected failure failed (the trace's "
      "FAILURE detail)", (SIM,)),
    P("wait_at_step", -1, "this step of the first plan waits wait_s for its at start requirements before it "
      "starts (-1: off)", (SIM,)),
    P("wait_s", 3.0, "how long that step waits", (SIM,)),
    P("trace", True, "publish the execution trace (false: a PlanSys2 from before it)", (SIM,)),
    P("min_subscribers", 0, "start once action_execution_info has this many subscribers (or after "
      "discovery_timeout_s)", (SIM,)),
    # -- recorder -------------------------------------------------------------------------------------------
    P("file", "", "MCAP file to write (required; overwritten); oeg replay FILE prints its transcript",
      (RECORDER,)),
    P("diagnostics", True, "also record /diagnostics", (RECORDER,)),
    P("stop_on_summary", False, "finish the file and exit once the mock human's summary is recorded",
      (RECORDER,)),
    # -- display --------------------------------------------------------------------------------------------
    P("host", "127.0.0.1", "address the web page is served on (127.0.0.1: this machine only)", (DISPLAY,)),
    P("port", 8040, "TCP port of the web page (0: any free port, logged)", (DISPLAY,)),
    P("allowed_hosts", "", "more host names the page may be opened by (comma-separated; the host and localhost "
      "names always are)", (DISPLAY,)),
    P("token", "", "the page's token, at least 16 characters (empty: one is made when the host is not loopback, "
      "and logged in the URL)", (DISPLAY,)),
    P("questions_per_s", QUESTIONS_PER_S, "questions one page may ask per second", (DISPLAY,)),
    P("hold_s", 5.0, "longest wait to show a running step whose explanation has not arrived", (DISPLAY,)),
    P("speak", False, "say each explanation (and answer) with espeak-ng", (DISPLAY,)),
    P("speech_output", "auto", "auto writes WAV files when there is no audio device", (DISPLAY,),
      choices=OUTPUTS),
    P("speech_dir", "", "folder of the WAV files; empty: <tmp>/oeg_ros_speech", (DISPLAY,)),
    # -- every node -----------------------------------------------------------------------------------------
    P("autostart", True, "configure and activate at start (false: wait for a lifecycle manager to call "
      "~/change_state)", NODES),
)


def specs_of(node: str) -> dict[str, ParamSpec]:
    """Return the parameters of ``node`` (its default name, e.g. ``rover_executor``) by name."""
    out = {s.name: s for s in PARAMS if node in s.nodes}
    if not out:
        raise KeyError(f"no parameters for node {node!r}; known: {', '.join(NODES)}")
    return out


def default(node: str, name: str) -> Value:
    """The default of one parameter of one node (``oeg demo`` uses it for its own options)."""
    return specs_of(node)[name].default_value()
