# One event of PlanSys2's execution trace (plansys2_msgs/msg/ExecutionEvent, published by the
# executor's ExecutionTrace on executor/execution_trace): what the executor did, and why.
# Same constants, fields and types as PlanSys2's file (test/data/plansys2/upstream_msg/), so the
# type hash is the same; the comments are ours.
uint8 PLAN_START=1
uint8 WAIT=2
uint8 PERFORM=3
uint8 START=4
uint8 END=5
uint8 SHIFT=6
uint8 FAILURE=7
uint8 VIOLATION=8
uint8 REPLAN=9
uint8 PLAN_END=10

uint8 type
# numbers the events of one executor, across its plans
uint64 sequence
builtin_interfaces/Time stamp
# seconds since the plan started (its start moved by late actions)
float64 plan_time

# PlanSys2's action id "(move r1 kitchen hall):3000"; empty for the whole plan
string action
# START and END: when the plan said this happens
float64 planned_time
# how much the late actions before this one moved the plan
float64 shift
# why: what it waits for, which performer, what failed...
string detail
