# The plan PlanSys2's executor runs (plansys2_msgs/msg/Plan, PlanSys2 jazzy-devel).
plansys2_msgs/PlanItem[] items
