# Parameters of the oeg_ros nodes:
#   ros2 run oeg_ros explainer --ros-args --params-file config/params.yaml
# Model files left out default to the shipped demo scenario (config/demo_*);
# set robot_domain, robot_problem, human_domain, human_problem to use others.
# All parameters are read once at start-up (read-only). Every one but the
# model files is listed here with its default; the table they come from is oeg_ros/ros/params.py
# (test/test_params.py keeps this file, the launch file and docs/ros.md equal to it).

rover_executor:
  ros__parameters:
    plan_file: ""               # IPC plan to run; empty: an optimal plan of M^R
    planner: symk               # symk or fd (optimal planners)
    planner_timeout_s: 60.0
    step_duration_s: 1.0        # simulated seconds per step (tests use 0)
    wait_for_explainer: true    # wait for clearance on /explainer/status before each step
    clearance_timeout_s: 120.0  # then execute anyway, log it and count it on /diagnostics
    announce_period_s: 1.0      # re-announce a PENDING step this often while waiting
    fail_at_step: -1            # inject one failure at this step of the first plan (-1: off)
    fail_every: 0               # a step fails every this many steps (0: off; oeg soak)
    missions: 1                 # run the mission this many times, each from the initial state
    min_subscribers: 0          # start once /plan_step and /plan have this many subscribers ...
    discovery_timeout_s: 30.0   # ... or after this long
    timeline_file: ""           # append every step event as JSON lines (oeg demo --timeline); "": off
    phrases: auto               # the steps' words on /plan (docs/lexicon.md); auto as the explainer's
    autostart: true             # configure and activate at once (false: wait for a lifecycle manager)

explainer:
  ros__parameters:
    human_problem: ""           # empty: the robot's problem
    strategy: oeg               # oeg, oeg-minimal, mce, mme or none
    explicability: tie-robust   # tie-robust or plan (docs/semantics.md)
    planner: symk
    planner_timeout_s: 60.0     # on a timeout the step is cleared with a fallback explanation
    phrases: auto               # narration phrases; auto: the demo's on the demo model; "": the inferred lexicon
    follow_run: ""              # executor run to follow; "": the first plan's; "*": any (docs/ros.md)
    timeline_file: ""           # append the scan's work intervals as JSON lines; "": off
    question_budget_s: 30.0     # planner seconds one why-not answer may take; then "not sure"
    max_wait_s: 0.0             # longest wait of a step for its check, then a safe explanation (docs/deadlines.md); 0: none
    autostart: true

mock_human:
  ros__parameters:
    human_problem: ""
    explicability: tie-robust
    planner: symk
    planner_timeout_s: 60.0
    transcript: false           # print what the person experiences on stdout (oeg demo sets it)
    explanation_wait_s: 10.0    # longest wait for an explanation overtaken by its step
    follow_run: ""              # executor run to follow; "": the first plan's; "*": any
    phrases: auto               # words for PlanSys2's steps in the transcript (as the explainer's)
    autostart: true
    source: oeg                 # oeg (rover_executor's topics) or plansys2 (PlanSys2's executor's)

plansys2_bridge:                # the explainer for PlanSys2's executor (docs/plansys2.md)
  ros__parameters:
    human_problem: ""
    strategy: oeg
    explicability: tie-robust
    planner: symk
    planner_timeout_s: 60.0
    phrases: auto
    executing_plan_topic: executing_plan
    action_execution_info_topic: action_execution_info
    warm_up: true               # solve M^R and M^H from I at start, before the first plan
    execution_trace_topic: executor/execution_trace   # PlanSys2's trace (docs/events.md)
    event_wait_s: 2.0           # tell a wait once it is this long
    event_shift_s: 1.0          # tell a shift of the plan of at least this much
    event_trace_wait_s: 2.0     # wait this long for the trace's word on a failure action_execution_info reported
    event_max_age_s: 60.0       # events older than this are not told
    autostart: true

plansys2_executor_sim:          # a simulated PlanSys2 executor: publishes its topics, waits for nobody
  ros__parameters:
    plan_file: ""               # any plan valid in M^R; empty: an optimal plan
    planner: symk
    planner_timeout_s: 60.0
    step_duration_s: 1.0        # how long each step really takes
    planned_step_s: 1.0         # each step's duration in the published plan
    start_delay_s: 0.0          # from publishing the plan to its first action
    fail_at_step: -1            # fail this step of the first plan, then replan
    fail_reason: its performer gave up (injected failure)   # the trace's FAILURE detail
    wait_at_step: -1            # this step of the first plan waits wait_s before it starts (-1: off)
    wait_s: 3.0                 # how long that step waits
    trace: true                 # publish the execution trace (false: a PlanSys2 from before it)
    min_subscribers: 0          # start once action_execution_info has this many subscribers ...
    discovery_timeout_s: 30.0   # ... or after this long
    autostart: true

recorder:
  ros__parameters:
    file: ""                    # MCAP file to write (required); oeg replay FILE prints its transcript
    diagnostics: true           # also record /diagnostics
    stop_on_summary: false      # finish the file and exit once the mock human's summary is recorded
    autostart: true

display:
  ros__parameters:
    host: 127.0.0.1             # address of the web page (127.0.0.1: this machine only)
    port: 8040                  # http://127.0.0.1:8040/ (0: any free port, logged)
    allowed_hosts: ""           # more host names the page may be opened by (comma-separated)
    token: ""                   # the page's token (empty: one is made off loopback, logged in the URL)
    questions_per_s: 2.0        # questions one page may ask per second (after a small burst)
    hold_s: 5.0                 # longest wait to show a running step before its explanation arrived
    speak: false                # say each explanation (and answer) with espeak-ng
    speech_output: auto         # auto, audio or wav (auto: WAV files when there is no audio device)
    speech_dir: ""              # folder of the WAV files; empty: <tmp>/oeg_ros_speech
    autostart: true
