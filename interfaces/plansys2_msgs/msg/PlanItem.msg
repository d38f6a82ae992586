# One action of a PlanSys2 plan (plansys2_msgs/msg/PlanItem, PlanSys2 jazzy-devel):
# start time and duration in seconds, the action as PDDL text "(move r2d2 wp1 wp2)".
float32 time
string action
float32 duration
